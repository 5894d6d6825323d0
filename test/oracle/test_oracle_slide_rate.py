"""The compiled slide rate (the time to event's motion model) is the numpy oracle's.

:func:`grasp_state_monitor.core.advice.motion.beta_rate` (compiled,
:func:`~grasp_state_monitor.core.march.kernel.slide_rates`) against the package's former
numpy rate (:mod:`oracle.slide_rate`) on random states of the paper's fingers (with their
springs and friction) and of planar fingers (the 2F-85 with and without friction, random
cranks with springs, offset and inclined pads), points and circles, over a stretch of each
state's trajectory (k2 > 0).
"""

import math

from core_fixtures import load_finger, modified
from grasp_state_monitor.core.advice.motion import beta_rate, Damping
from grasp_state_monitor.core.model.planar import as_planar
import numpy as np
from oracle.slide_rate import beta_rate as oracle_rate
from oracle.test_oracle_planar import FINGERS as PLANAR
from oracle.test_oracle_planar import random_states
import pytest

#: The two rates agree to rounding (relative to the largest rate of the stretch).
RATE_TOLERANCE = 1e-9

PAPER = {
    'set1': lambda: load_finger('set1'),
    'set2': lambda: load_finger('set2'),
    'set2_friction': lambda: modified(load_finger('set2'), friction=0.4),
    'soft_gripper': lambda: load_finger('soft_gripper'),
}
PLANAR_NAMES = ('robotiq_frictionless', 'robotiq_friction', 'offset_crank', 'random_crank_1',
                'random_crank_2')
FINGERS = {**PAPER, **{k: PLANAR[k] for k in PLANAR_NAMES}}


def _states(name, finger, count=40):
    """(theta1, k2, theta2, Ta, radius) of the finger: random reachable ones."""
    if name in PAPER:
        rng = np.random.default_rng(3)
        return [(float(rng.uniform(-1.0, 1.0)), float(rng.uniform(0.05, 0.95)) * finger.l2,
                 float(rng.uniform(finger.theta2_min, finger.theta2_max)),
                 float(rng.uniform(0.2, 2.0)), float(rng.choice([0.0, 0.1])) * finger.l2)
                for _ in range(count)]
    return random_states(finger, count, seed=11)


@pytest.mark.parametrize('name', list(FINGERS))
def test_compiled_slide_rate_is_the_oracles(name):
    finger = FINGERS[name]()
    model = as_planar(finger)
    damping = Damping(0.02, 0.003)
    compared = 0
    for th1, k2, th2, ta, radius in _states(name, finger):
        family = model.contact_family(radius)
        dc, beta = (float(v) for v in model.trajectory(k2, th2, radius))
        if not math.isfinite(dc):
            continue
        betas = beta + np.linspace(-0.05, 0.05, 11)
        # Only where the contact is on the pad's side of the joint (k2 > 0): the slide stops
        # at the base (k2 = 0), beyond which the two continue the trajectory differently.
        betas = betas[model.trajectory_state(dc, betas, radius)[0] > 0.0]
        phi = th1 + beta
        want = oracle_rate(finger, family, dc, betas, ta, damping, phi)
        got = beta_rate(finger, family, dc, betas, ta, damping, phi)
        finite = np.isfinite(want)
        assert np.array_equal(finite, np.isfinite(got)), (th1, k2, th2, ta, radius)
        scale = float(np.max(np.abs(want[finite]), initial=1.0))
        np.testing.assert_allclose(got[finite], want[finite], rtol=0.0,
                                   atol=RATE_TOLERANCE * scale)
        compared += int(finite.sum())
    assert compared > 200


def test_the_rate_has_the_shape_of_its_betas():
    finger = load_finger('set2')
    family = as_planar(finger).contact_family()
    grid = np.full((2, 3), 0.4)
    assert beta_rate(finger, family, 1.2, grid, 1.0, Damping(0.01)).shape == (2, 3)
    assert beta_rate(finger, family, 1.2, np.array([0.4]), 1.0, Damping(0.01))[0] == (
        beta_rate(finger, family, 1.2, grid, 1.0, Damping(0.01))[1, 2])
