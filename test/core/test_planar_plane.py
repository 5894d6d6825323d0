"""The theta1 slices of a planar finger's plane: predict_planar cell for cell."""


from core_fixtures import robotiq
from grasp_state_monitor.core.march.prediction import predict_planar
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.slices import planar_plane, PlanarPlaneError, UNREACHABLE
import numpy as np
import pytest


@pytest.mark.parametrize(('theta1', 'friction', 'radius'),
                         [(0.0, 0.0, 0.0), (0.3, 0.0, 0.01), (0.6, 0.6, 0.002)])
def test_slice_cells_are_the_exact_predictions(theta1, friction, radius):
    finger = robotiq(friction)
    plane = planar_plane(finger, theta1, radius=radius, torque=0.5, k2_steps=40,
                         theta2_steps=40)
    assert plane.outcome.shape == (40, 40)
    reach = finger.reachable(np.full(40, theta1), plane.theta2)
    on_pad = plane.k2_over_l2 * finger.l2 >= finger.distal_surface.start
    assert finger.distal_surface.start > 0.0 and not on_pad.all()
    assert (plane.reachable == reach[:, None] & on_pad[None, :]).all()
    assert (plane.outcome[~plane.reachable] == UNREACHABLE).all()
    rng = np.random.default_rng(1)
    cells = np.argwhere(plane.reachable)
    for i, j in cells[rng.choice(len(cells), 60, replace=False)]:
        want = predict_planar(finger, theta1, plane.k2_over_l2[j] * finger.l2,
                              plane.theta2[i], torque=0.5, radius=radius).outcome
        assert plane.outcome[i, j] == want.code, (i, j)
        assert plane.lookup(plane.k2_over_l2[j] * finger.l2, plane.theta2[i]) == want
    assert sum(plane.fractions().values()) == pytest.approx(1.0)


def test_slices_differ_with_theta1():
    """The 2F-85's plane depends on theta1: the stop and the input travel move."""
    finger = robotiq(0.0)
    low, high = (planar_plane(finger, t, torque=0.5, k2_steps=30, theta2_steps=30)
                 for t in (0.0, 0.6))
    assert low.reachable.sum() > high.reachable.sum()
    assert high.fractions()[Outcome.STABLE_INPUT_LIMIT.value] > (
        low.fractions()[Outcome.STABLE_INPUT_LIMIT.value])
    assert not np.allclose(low.equilibrium, high.equilibrium, equal_nan=True)


def test_no_slide_of_the_frictionless_2f85_reaches_the_fingertip():
    """No ejection at any slice and torque: the locus stays inside the pad (e < 0.79 l2)."""
    finger = robotiq(0.0)
    for ta in (0.05, 0.5, 2.5):
        for theta1 in (-0.25, 0.2, 0.7):
            plane = planar_plane(finger, theta1, torque=ta, k2_steps=30, theta2_steps=30)
            codes = set(np.unique(plane.outcome[plane.reachable]).tolist())
            assert not codes & {Outcome.EJECTION_CLOSING.code, Outcome.EJECTION_OPENING.code}
            assert np.nanmax(plane.equilibrium[plane.reachable.any(axis=1)]) < 0.79


@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'theta1': 2.0}, 'theta1: must lie in'),
    ({'k2_steps': 1}, 'k2_steps: must be an integer >= 2'),
    ({'radius': -1.0}, 'radius: must be >= 0'),
    ({'torque': 0.0}, 'torque: must be > 0'),
])
def test_bad_arguments_are_named(kwargs, message):
    args = {'theta1': 0.2, **kwargs}
    with pytest.raises(PlanarPlaneError, match=message):
        planar_plane(robotiq(0.0), **args)
