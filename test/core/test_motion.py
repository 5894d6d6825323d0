"""The damped quasi-static motion along a contact trajectory: rates, slide times, the clock."""

from __future__ import annotations

import math

from core_fixtures import load_finger, modified
from grasp_state_monitor.core.advice.motion import beta_rate, Damping, slide_time, SlideClock
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.sim.scenarios import get_scenario
from grasp_state_monitor.sim.simulate import simulate
import numpy as np
import pytest

#: The MuJoCo finger's damping in the Table 1 fingers' unit (2e-3 N m s at l1 = 0.05 m,
#: torques scaled by 0.05 m per unit): joints, and 5 % of it at a linkage's input link.
JOINT, INPUT = 0.04, 0.002


def by_hand(finger, k2: float, theta2: float, ta: float, c: float, ca: float) -> float:
    """Return d theta1/dt of a point contact from the geometry alone (not the family).

    The contact point P = (l1 + k2 cos theta2, k2 sin theta2) in the proximal frame is fixed
    in the ground: |P| stays constant (which gives k2(theta2)) and theta1 + polar(P) too.
    """
    def along(th2: float) -> tuple[float, float]:
        # |P|^2 = l1^2 + k^2 + 2 l1 k cos th2 = d^2: the k2 of the same trajectory at th2.
        d2 = finger.l1 ** 2 + k2 ** 2 + 2 * finger.l1 * k2 * math.cos(theta2)
        b = finger.l1 * math.cos(th2)
        k = -b + math.sqrt(b * b - finger.l1 ** 2 + d2)
        return k, math.atan2(k * math.sin(th2), finger.l1 + k * math.cos(th2))

    h = 1e-6
    (_, a_hi), (_, a_lo) = along(theta2 + h), along(theta2 - h)
    dtheta1 = -(a_hi - a_lo) / (2 * h)          # theta1 = const - polar angle
    r = finger.R_at(theta2)
    t2 = -finger.spring.stiffness * (theta2 - finger.spring.rest_angle)
    # Per unit theta2: q' = (dtheta1, 1); the input angle d theta_a = d theta1 - R d theta2.
    da = dtheta1 - r
    force = ta * da + t2
    damping = c * (dtheta1 ** 2 + 1) + ca * da ** 2
    return dtheta1 * force / damping


@pytest.mark.parametrize('name, k2_ratio, theta2', [
    ('set2', 0.9, 0.35), ('set1', 0.3, 0.5), ('soft_gripper', 0.9, 0.2),
    ('example_finger', 0.5, 0.8)])
def test_rate_equals_the_geometry_by_hand(name: str, k2_ratio: float, theta2: float) -> None:
    rough = load_finger(name)
    finger = modified(rough, friction=0.0)
    family = ContactFamily(finger.l1)
    k2 = k2_ratio * finger.l2
    dc, beta = family.to_param(np.array(k2), np.array(theta2))
    ta = finger.actuator.torque

    def rate(f) -> float:
        return -beta_rate(f, family, float(dc), np.array([float(beta)]), ta,
                          Damping(JOINT, INPUT))[0]

    expected = by_hand(finger, k2, theta2, ta, JOINT, INPUT)
    assert expected != 0.0
    assert rate(finger) == pytest.approx(expected, rel=1e-5)
    if rough.friction > 0.0:   # friction only slows the slide
        assert 0.0 <= rate(rough) / expected < 1.0


def test_rate_follows_mujoco_along_a_closing_ejection() -> None:
    """Check MuJoCo's d theta1/dt against the model's at the measured states (within 2 %)."""
    scenario = get_scenario('set2_closing_ejection')
    s = simulate(scenario, rate=200.0).samples
    finger = load_finger('set2')
    family = ContactFamily(finger.l1)
    rates = []
    for i in range(2, len(s), 5):
        if not s.k2[i] < 0.995 * finger.l2:
            break
        dc, beta = family.to_param(np.array(s.k2[i]), np.array(s.theta2[i]))
        model = -beta_rate(finger, family, float(dc), np.array([float(beta)]), 1.0,
                           Damping(JOINT, INPUT))[0]
        assert model == pytest.approx(s.omega1[i], rel=0.02)
        rates.append(model)
    assert len(rates) >= 8
    # It slows by more than 3x along the slide: no constant rate fits it.
    assert rates[0] < 3 * rates[-1] < 0.0


def test_slide_time_of_a_constant_rate_and_its_end_rules() -> None:
    finger = load_finger('set2')
    family = ContactFamily(finger.l1)
    k2, theta2 = 0.9 * finger.l2, 0.35
    p = predict(finger, ContactShape.point(), k2, theta2)
    assert p.outcome is Outcome.EJECTION_CLOSING
    dc, beta = (float(v) for v in family.to_param(np.array(k2), np.array(theta2)))
    direction = -p.theta1_direction
    dist, times = slide_time(finger, family, dc, beta, direction, p.travel, 0.0, 1.0,
                             Damping(JOINT, INPUT))
    assert dist[0] == 0.0 and dist[-1] == pytest.approx(p.travel)
    assert np.all(np.diff(times) > 0.0)
    # Halving the damping halves every time; doubling Ta (no spring) too.
    _, half = slide_time(finger, family, dc, beta, direction, p.travel, 0.0, 1.0,
                         Damping(JOINT / 2, INPUT / 2))
    _, fast = slide_time(finger, family, dc, beta, direction, p.travel, 0.0, 2.0,
                         Damping(JOINT, INPUT))
    np.testing.assert_allclose(half, times / 2, rtol=1e-12)
    np.testing.assert_allclose(fast, times / 2, rtol=1e-12)
    # MuJoCo loses the object 0.258 s after this start (test_sim's scenario).
    assert times[-1] == pytest.approx(0.258, rel=0.08)


def test_clock_reuses_the_slide_and_agrees_with_a_fresh_one() -> None:
    finger = load_finger('set2')
    shape = ContactShape.point()
    family = ContactFamily(finger.l1)
    clock = SlideClock(finger, shape, Damping(JOINT, INPUT))
    k2, theta2 = 0.9 * finger.l2, 0.35
    p0 = predict(finger, shape, k2, theta2)
    t0 = clock.time_to_event(k2, theta2, 1.0, p0, 0.02)
    dc, beta = (float(v) for v in family.to_param(np.array(k2), np.array(theta2)))
    later = beta - p0.theta1_direction * 0.5 * p0.travel   # half way along the slide
    k2b, th2b = family.state_at(dc, later)
    p1 = predict(finger, shape, k2b, th2b)
    t1 = clock.time_to_event(k2b, th2b, 1.0, p1, 0.02)
    assert clock.sampled == 1                        # answered from the kept slide
    fresh = SlideClock(finger, shape, Damping(JOINT, INPUT))
    assert fresh.time_to_event(k2b, th2b, 1.0, p1, 0.02) == pytest.approx(t1, rel=2e-3)
    assert 0.0 < t1 < t0
    # A stable end is reached rest_travel before it; at rest there is nothing left.
    k2s, th2s = 0.3 * finger.l2, 0.5
    stable = predict(finger, shape, k2s, th2s)
    assert stable.outcome is Outcome.STABLE_EQUILIBRIUM
    with_rest = clock.time_to_event(k2s, th2s, 1.0, stable, 0.02)
    longer = SlideClock(finger, shape, Damping(JOINT, INPUT)).time_to_event(
        k2s, th2s, 1.0, stable, 0.005)
    assert 0.0 < with_rest < longer < math.inf
    assert clock.time_to_event(k2s, th2s, 1.0, stable, stable.travel) == 0.0


def test_damping_known() -> None:
    assert not Damping().known
    assert Damping(0.0, 1e-4).known and Damping(1e-3).known


@pytest.mark.parametrize('name, k2_ratio, theta2', [
    ('set2', 0.9, 0.35), ('set1', 0.3, 0.5), ('soft_gripper', 0.9, 0.2)])
def test_a_coaxial_planar_finger_slides_as_the_paper_finger(name: str, k2_ratio: float,
                                                            theta2: float) -> None:
    """The planar rate (generalised eq. 9) of the paper's finger as a crank is the paper's."""
    from grasp_state_monitor.core.model.planar import PlanarFinger

    finger = modified(load_finger(name), friction=0.0)
    planar = PlanarFinger.from_finger(finger, -math.pi / 2, math.pi / 2)
    family = ContactFamily(finger.l1)
    k2 = k2_ratio * finger.l2
    dc, beta = (float(v) for v in family.to_param(np.array(k2), np.array(theta2)))
    betas = beta + np.linspace(-0.05, 0.05, 5)
    theta1 = 0.2
    damping = Damping(JOINT, INPUT)
    paper = beta_rate(finger, family, dc, betas, 1.0, damping)
    plane = beta_rate(planar, planar.contact_family(0.0), dc, betas, 1.0, damping,
                      theta1 + beta)
    assert plane == pytest.approx(paper, rel=1e-6)
    clock = SlideClock(planar, ContactShape.point(), damping)
    pred = predict(finger, ContactShape.point(), k2, theta2)
    expected = SlideClock(finger, ContactShape.point(), damping).time_to_event(
        k2, theta2, 1.0, pred, 0.02)
    assert clock.time_to_event(k2, theta2, 1.0, pred, 0.02, theta1) == pytest.approx(
        expected, rel=1e-6)
