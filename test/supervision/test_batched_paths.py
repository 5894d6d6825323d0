"""The observer's and the loss probability's batched paths give the one-by-one answers."""

import math

from grasp_state_monitor.core.march.prediction import forces_and_prediction, outcomes
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.supervision.curves import (
    contact_curve,
    contact_curves,
    precontact_curve,
)
from grasp_state_monitor.supervision.parameters import config_from_files
import numpy as np
import pytest


@pytest.fixture(scope='module')
def f2f85() -> PlanarFinger:
    return config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0].planar


def test_limits_are_theta_a_the_margins_and_reachable_of_one_construction(f2f85) -> None:
    rng = np.random.default_rng(3)
    t1 = rng.uniform(f2f85.theta1_min - 0.2, f2f85.theta1_max + 0.2, 400)
    t2 = rng.uniform(f2f85.theta2_min - 0.5, f2f85.theta2_max + 0.5, 400)
    ta, margin, stop, ok = f2f85.limits(t1, t2)
    np.testing.assert_array_equal(ta, f2f85.theta_a(t1, t2))
    np.testing.assert_array_equal(margin, f2f85.input_margin(t1, t2))
    np.testing.assert_array_equal(stop, f2f85.stop_margin(t1, t2))
    np.testing.assert_array_equal(ok, f2f85.reachable(t1, t2))
    assert 0 < ok.sum() < ok.size and np.isnan(ta).any()     # both kinds of states met


@pytest.mark.parametrize('radius', [0.0, 0.01])
def test_curves_built_together_read_as_curves_built_alone(f2f85, radius) -> None:
    rigid = precontact_curve(f2f85, 'coupler_stop')
    states = []
    for theta_a, k2, n in ((0.3, 0.02, 601), (0.3, 0.0203, 151), (0.6, 0.04, 151)):
        t1, t2, _ = rigid.read(theta_a)
        states.append((t1, k2, t2, n))
    together = contact_curves(f2f85, radius, states)
    for st, curve in zip(states, together, strict=True):
        alone = contact_curve(f2f85, radius, *st[:3], samples=st[3])
        assert curve is not None and curve.size == alone.size and curve.bounds == alone.bounds
        for ta in np.linspace(*alone.bounds, 7):
            assert curve.fit(ta, 1e-3, math.nan, math.nan) == alone.fit(ta, 1e-3, math.nan,
                                                                        math.nan)
            assert curve.fit(ta, 1e-3, 0.02, 3e-4) == alone.fit(ta, 1e-3, 0.02, 3e-4)


def test_a_trajectory_without_a_reachable_state_is_none_among_the_others(f2f85) -> None:
    found = contact_curves(f2f85, 0.0, [(0.5, 0.02, -0.3, 151), (0.3, 0.02, 3.0, 151)])
    assert found[0] is not None and found[1] is None
    with pytest.raises(ValueError, match='no reachable state'):
        contact_curve(f2f85, 0.0, 0.3, 0.02, 3.0, 151)


@pytest.mark.parametrize('shape', [ContactShape.point(), ContactShape.circle(0.01)])
@pytest.mark.parametrize('k1', [None, 0.02])
def test_outcomes_of_many_states_are_those_of_each_state(f2f85, shape, k1) -> None:
    rng = np.random.default_rng(5)
    states = [(float(rng.uniform(0.0, 1.0)), float(rng.uniform(-0.6, 0.6)),
               float(rng.uniform(0.005, f2f85.l2))) for _ in range(40)]
    for torque in (0.3, 2.0):
        many = outcomes(f2f85, shape, k1, states, torque)
        one = [forces_and_prediction(f2f85, shape, k1, k2, t1, t2, torque)[2].outcome
               for t1, t2, k2 in states]
        assert many == one and len(set(one)) > 1
