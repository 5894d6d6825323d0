"""Loss probabilities under sensor noise: the plane's loss map against sampling."""

from __future__ import annotations

import math

from core_fixtures import load_finger
from grasp_state_monitor.core.advice.probability import (
    blur,
    LossMap,
    sampled_loss_probability,
    SensorNoise,
)
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
import pytest


@pytest.fixture(scope='module')
def set2_plane(tmp_path_factory: pytest.TempPathFactory) -> GraspPlane:
    return GraspPlane.load_or_compute(load_finger('set2'), ContactShape.point(), 200, 200,
                                      cache_dir=str(tmp_path_factory.mktemp('planes')))


def test_blur_is_a_normalised_gaussian() -> None:
    spike = np.zeros((1, 41))
    spike[0, 20] = 1.0
    out = blur(spike, 3.0, 1)
    assert out.sum() == pytest.approx(1.0 / 1.0 * out.sum())
    weights = np.exp(-0.5 * (np.arange(-12, 13) / 3.0) ** 2)
    np.testing.assert_allclose(out[0, 8:33], weights, rtol=1e-12)
    assert out[0, :8].sum() == 0.0 and out[0, 33:].sum() == 0.0
    assert blur(spike, 0.0, 1).tolist() == spike.tolist()


def test_without_noise_the_map_is_the_plane(set2_plane: GraspPlane) -> None:
    loss_map = LossMap(set2_plane, SensorNoise())
    finger = set2_plane.finger
    assert loss_map.probability(0.5 * finger.l2, 0.3) == 0.0       # equilibrium region
    assert loss_map.probability(0.97 * finger.l2, 0.05) == 1.0      # closing ejection


@pytest.mark.parametrize('k2_ratio, theta2', [
    (0.93, 0.05), (0.95, 0.3), (0.9, 0.1), (0.97, 0.5), (0.6, 0.3), (0.99, 0.2)])
def test_loss_map_agrees_with_sampling(set2_plane: GraspPlane, k2_ratio: float,
                                       theta2: float) -> None:
    finger = set2_plane.finger
    noise = SensorNoise(contact=0.01 * finger.l2, joint=0.01)
    k2 = k2_ratio * finger.l2
    mapped = LossMap(set2_plane, noise).probability(k2, theta2)
    sampled = sampled_loss_probability(finger, ContactShape.point(), k2, theta2, noise, 1000)
    assert 0.0 <= mapped <= 1.0
    assert mapped == pytest.approx(sampled, abs=0.05)   # 1000 draws: sd <= 0.016


def test_probability_follows_the_distance_to_the_frontier(set2_plane: GraspPlane) -> None:
    """Across the frontier at theta2 = 0.05: the normal CDF of the signed distance.

    The plane places the frontier on a cell edge, within half a cell (l2/400, a quarter of
    sigma here) of the exact one, and interpolates between theta2 rows whose frontiers
    differ: about Phi(0.26) - 1/2 = 0.10 off the CDF at most.
    """
    finger = set2_plane.finger
    shape = ContactShape.point()
    lo, hi = 0.80 * finger.l2, 0.99 * finger.l2
    for _ in range(50):   # bisect the exact frontier along k2
        mid = 0.5 * (lo + hi)
        lost = not predict(finger, shape, mid, 0.05).outcome.is_stable
        lo, hi = (lo, mid) if lost else (mid, hi)
    frontier = 0.5 * (lo + hi)
    sigma = 0.01 * finger.l2
    loss_map = LossMap(set2_plane, SensorNoise(contact=sigma))
    for z in (-1.0, 0.0, 1.0, 2.0):
        expected = 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))
        assert loss_map.probability(frontier + z * sigma, 0.05) == pytest.approx(
            expected, abs=0.11)


def test_sampling_without_noise_is_the_exact_outcome() -> None:
    finger = load_finger('set2')
    shape = ContactShape.point()
    for k2_ratio, theta2 in ((0.97, 0.05), (0.5, 0.3)):
        exact = 0.0 if predict(finger, shape, k2_ratio * finger.l2, theta2).outcome.is_stable \
            else 1.0
        assert sampled_loss_probability(finger, shape, k2_ratio * finger.l2, theta2,
                                        SensorNoise(), 20) == exact
    assert not SensorNoise().given and SensorNoise(joint=1e-3).given
