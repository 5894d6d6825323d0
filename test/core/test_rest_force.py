"""The forces of a distal-only state at rest: on the 2F-85's stop or travel end, or by friction.

The compiled balance (``kernel.rest_forces`` through ``prediction.rest_force``) is held to a
numpy solve of the same virtual-work balance built from the finger's own Python API: the
joint torques, the contact Jacobian and the analytic gradient of what the limit limits
(``CrankTransmission.coupler_angle_gradient``, the transmission's ``gradient``), with the
limit's reaction as the second unknown; held by friction, to scipy's root of the balance in
the friction ratio. The paper fingers' rests on a joint limit are held to MuJoCo's force in
``test/replay/test_replay.py``.
"""

from __future__ import annotations

import math

from core_fixtures import robotiq
from grasp_state_monitor.core.march.prediction import (
    forces_and_prediction,
    HELD_AT_REST,
    Prediction,
    rest_force,
)
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.curves import level_theta2
import numpy as np
import pytest
from scipy.optimize import brentq

STOP = Outcome.STABLE_TRANSMISSION_STOP
INPUT = Outcome.STABLE_INPUT_LIMIT


def _on_stop(finger, theta1: float) -> float:
    """theta2 (rad) where the coupler rests on its upper stop at theta1."""
    t = finger.transmission
    return brentq(lambda x: float(t.coupler_angle(theta1, x)) - t.stop_max, -0.6, 0.2,
                  xtol=1e-15)


def _on_input_limit(finger, theta1: float) -> float:
    """theta2 (rad) where the input sits on its upper travel limit at theta1."""
    return float(level_theta2(finger, np.array([theta1]), finger.transmission.input_max)[0])


def _solved(finger, outcome: Outcome, theta1: float, k2: float, theta2: float, ta: float,
            mu: float) -> tuple[float, float]:
    """(f2, reaction) of ``tau + lambda n = f2 (J21, J22)`` by numpy (the module docstring)."""
    tau = np.array([float(x) for x in finger.joint_torques(theta1, theta2, ta)])
    t = finger.transmission
    grad = t.coupler_angle_gradient if outcome is STOP else t.gradient
    n = np.array([float(x) for x in grad(theta1, theta2)])
    _, j21, j22 = (float(x) for x in finger.jacobian(0.0, k2, theta2, mu))
    f2, reaction = np.linalg.solve(np.array([[j21, -n[0]], [j22, -n[1]]]), tau)
    return float(f2), float(reaction)


def _prediction(outcome: Outcome, k2: float, theta2: float) -> Prediction:
    return Prediction(outcome, k2, theta2, 0.0, 0)


@pytest.mark.parametrize('outcome, theta1', [(STOP, 0.0), (STOP, 0.3), (STOP, 0.5),
                                             (INPUT, 0.5), (INPUT, 0.7)])
def test_a_frictionless_rest_is_the_balance_with_the_limits_reaction(outcome, theta1):
    finger = robotiq(0.0)
    theta2 = (_on_stop if outcome is STOP else _on_input_limit)(finger, theta1)
    rests = 0
    for k2 in (0.3 * finger.l2, 0.6 * finger.l2, 0.9 * finger.l2):
        for ta in (0.3, 1.25, 2.5):
            expected, reaction = _solved(finger, outcome, theta1, k2, theta2, ta, 0.0)
            got = rest_force(finger, _prediction(outcome, k2, theta2), theta1, ta, -1.0)
            if expected >= 0.0 and reaction <= 0.0:   # the upper end pushes back: lambda <= 0
                assert got == pytest.approx(expected, rel=1e-7), (k2, ta)
                rests += 1
            else:                                     # no rest there: the finger leaves it
                assert math.isnan(got), (k2, ta, expected, reaction)
    assert 3 <= rests < 9


def test_the_rest_differs_from_the_free_finger_where_the_limit_takes_torque():
    finger = robotiq(0.0)
    theta1 = 0.5
    theta2 = _on_input_limit(finger, theta1)
    k2, ta = 0.3 * finger.l2, 2.0
    _, free, _ = forces_and_prediction(finger, ContactShape.point(), None, k2, theta1, theta2,
                                       ta)
    held = rest_force(finger, _prediction(INPUT, k2, theta2), theta1, ta, -1.0)
    expected, reaction = _solved(finger, INPUT, theta1, k2, theta2, ta, 0.0)
    # The travel end takes all but the springs' share of Ta: f2 no longer grows with Ta.
    assert held == pytest.approx(expected, rel=1e-9) and reaction < -1.0
    assert held < 0.5 * free
    assert rest_force(finger, _prediction(INPUT, k2, theta2), theta1, 2 * ta, -1.0) == (
        pytest.approx(held, rel=1e-9))


def _band_order(slide: float, mu_s: float) -> list[float]:
    if slide == 0.0:
        return [0.0, -mu_s, mu_s]
    lead = math.copysign(mu_s, slide)
    return [lead, 0.0, -lead]


@pytest.mark.parametrize('slide', [-1.0, 1.0, 0.0])
def test_with_friction_the_band_end_that_resisted_the_slide_comes_first(slide):
    finger = robotiq(0.6)
    picked = []
    for theta1, k2, ta in [(0.1, 0.9, 2.5), (0.0, 0.6, 1.25), (0.3, 0.9, 2.5), (0.5, 0.6, 2.5)]:
        theta2 = _on_stop(finger, theta1)
        solves = [(mu, *_solved(finger, STOP, theta1, k2 * finger.l2, theta2, ta, mu))
                  for mu in _band_order(slide, 0.6)]
        first = next((mu, f2) for mu, f2, reaction in solves if f2 >= 0.0 and reaction <= 0.0)
        got = rest_force(finger, _prediction(STOP, k2 * finger.l2, theta2), theta1, ta, slide)
        assert got == pytest.approx(first[1], rel=1e-7), (theta1, k2, ta)
        picked.append(first[0])
    # The lead end of the band is a rest in some of these states: the order matters.
    assert picked.count(_band_order(slide, 0.6)[0]) >= 1


def test_the_end_state_is_where_the_slide_stops_not_where_it_starts():
    finger = robotiq(0.0)
    theta1, travel = 0.1, 0.01
    theta2 = _on_stop(finger, theta1)
    k2, ta = 0.9 * finger.l2, 2.5
    # A slide that closes theta1 by the travel to the stop: the balance is the end's.
    moved = Prediction(STOP, k2, theta2, travel, 1)
    expected, _ = _solved(finger, STOP, theta1, k2, theta2, ta, 0.0)
    assert rest_force(finger, moved, theta1 - travel, ta, 1.0) == pytest.approx(expected,
                                                                                rel=1e-7)


def test_other_ends_have_no_rest_force():
    finger = robotiq(0.0)
    assert set(HELD_AT_REST) == {STOP, INPUT, Outcome.STABLE_JOINT_LIMIT,
                                 Outcome.STABLE_FRICTION}
    for outcome in Outcome:
        if outcome not in HELD_AT_REST:
            assert math.isnan(rest_force(finger, _prediction(outcome, 0.02, 0.0), 0.3, 1.0,
                                         -1.0))


def test_a_rest_held_by_friction_carries_the_ratio_that_balances_it():
    finger = robotiq(0.6)
    held = nan_count = 0
    for theta1 in (0.1, 0.3, 0.5):
        for theta2 in (-0.3, 0.0, 0.3):
            for k2 in (0.3 * finger.l2, 0.6 * finger.l2, 0.9 * finger.l2):
                ta = 1.25
                tau = [float(x) for x in finger.joint_torques(theta1, theta2, ta)]

                def imbalance(mu, k2=k2, theta2=theta2, tau=tau):
                    _, j21, j22 = (float(x) for x in finger.jacobian(0.0, k2, theta2, mu))
                    return tau[0] * j22 - tau[1] * j21

                got = rest_force(finger, _prediction(Outcome.STABLE_FRICTION, k2, theta2),
                                 theta1, ta, 1.0)
                if imbalance(-0.6) * imbalance(0.6) > 0.0:    # no ratio in the band holds it
                    assert math.isnan(got)
                    nan_count += 1
                    continue
                mu = brentq(imbalance, -0.6, 0.6, xtol=1e-15)
                _, _, j22 = (float(x) for x in finger.jacobian(0.0, k2, theta2, mu))
                expected = tau[1] / j22
                if expected < 0.0:
                    assert math.isnan(got)
                    continue
                assert got == pytest.approx(expected, rel=1e-9), (theta1, theta2, k2)
                held += 1
    assert held >= 3 and nan_count >= 3
    # Frictionless, no ratio but 0: only a state on the equilibrium locus would rest.
    assert math.isnan(rest_force(robotiq(0.0), _prediction(Outcome.STABLE_FRICTION, 0.02, 0.0),
                                 0.3, 1.25, 1.0))
