"""The peel that ends a slide on the input's travel limit: the time to event's second phase.

:func:`grasp_state_monitor.core.march.kernel.peel_time` against an independent computation
of the same motion (the locked-input motion integrated in time by scipy from the finger's
numpy transmission and the pad's and the object's positions, not from the kernel's
derivatives), against MuJoCo's own peel of the 2F-85's catalogue start, and in the clock.
"""

from __future__ import annotations

import math

from core_fixtures import robotiq
from grasp_state_monitor.core.advice.motion import Damping, peel_time, SlideClock
from grasp_state_monitor.core.march import kernel
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.outcome import Outcome
import numpy as np
import pytest
from scipy.integrate import solve_ivp

#: The catalogue's ``robotiq_2f85_input_limit_peeled`` start: theta1, k2, theta2, Ta and the
#: cylinder's radius (rad, m, rad, N m, m).
PEELED = (0.2255, 0.0330, 0.6349, 0.5, 0.01)
#: Its neighbour that slides to the equilibrium locus (a stable end: no peel).
RESTING = (0.2255, 0.0310, 0.6049, 0.5, 0.01)
#: MuJoCo's damping on the chain's joints at Ta = 0.5 N m (sim.gripper_runs), N m s/rad.
MUJOCO_DAMPING = 0.05
#: A separation of the order of MuJoCo's pad penetration where the driver reaches its limit.
SEPARATION = 2e-5


def _end(finger, start):
    """Return the prediction of a start and the proximal angle where its slide ends."""
    th1, k2, th2, ta, radius = start
    p = predict(finger, ContactShape.circle(radius), k2, th2, ta, th1)
    return p, th1 + p.theta1_direction * p.travel


def _positions(finger, th1: float, th2: float):
    """Palm-frame distal joint D, pad direction e, pad normal n (the pad's own geometry)."""
    surface = finger.distal_surface
    d = np.array([finger.l1 * math.cos(th1), finger.l1 * math.sin(th1)])
    a = th1 + th2 + surface.angle
    return d, np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])


def oracle_peel(finger, th1: float, k2: float, th2: float, radius: float, joint: float,
                separation: float) -> float:
    """Time (s) until the pad has left the fixed object by ``separation``, by scipy.

    The object's centre is placed from the end state; the finger then moves along
    ``u = +-(ga2, -ga1)`` (the numpy transmission's gradient) at ``dq/dt = u (T . u) /
    (joint |u|^2)``, and the gap is measured from the positions at every instant.
    """
    offset = finger.distal_surface.offset
    d, e, n = _positions(finger, th1, th2)
    centre = d + offset * n + k2 * e + radius * n
    spring = finger.proximal_spring

    def gap(q) -> float:
        dq, _, nq = _positions(finger, q[0], q[1])
        return float((centre - dq) @ nq) - offset - radius

    def rhs(_t, q):
        ga1, ga2 = (float(v) for v in finger.transmission.gradient(q[0], q[1]))
        u = np.array([ga2, -ga1])
        force = -spring.stiffness * (q[0] - spring.rest_angle) * u[0]
        if force < 0.0:
            u, force = -u, -force
        return u * force / (joint * float(u @ u))

    def reached(_t, q) -> float:
        return gap(q) - separation

    reached.terminal = True  # type: ignore[attr-defined]
    out = solve_ivp(rhs, (0.0, 1.0), [th1, th2], events=reached, rtol=1e-10, atol=1e-13)
    return float(out.t_events[0][0])


def test_the_peeled_start_ends_on_the_input_limit_and_is_lost() -> None:
    finger = robotiq(0.0)
    p, th1 = _end(finger, PEELED)
    assert p.outcome is Outcome.DISTAL_CONTACT_LOST
    assert abs(float(finger.input_margin(th1, p.final_theta2))) < 1e-8


@pytest.mark.parametrize('separation', [5e-6, SEPARATION, 1e-4])
@pytest.mark.parametrize('joint', [0.01, MUJOCO_DAMPING])
def test_peel_time_is_the_integrated_locked_motion(separation: float, joint: float) -> None:
    finger = robotiq(0.0)
    p, th1 = _end(finger, PEELED)
    radius = PEELED[4]
    mine = kernel.peel_time(vector(finger), th1, p.final_k2, p.final_theta2,
                            finger.distal_surface.offset + radius, joint, separation)
    theirs = oracle_peel(finger, th1, p.final_k2, p.final_theta2, radius, joint, separation)
    assert theirs > 0.0
    assert mine == pytest.approx(theirs, rel=1e-4)


def test_peel_time_scales_with_the_joint_damping_and_is_zero_off_the_limit() -> None:
    finger = robotiq(0.0)
    c = vector(finger)
    p, th1 = _end(finger, PEELED)
    rad = finger.distal_surface.offset + PEELED[4]
    t1 = kernel.peel_time(c, th1, p.final_k2, p.final_theta2, rad, 0.01, SEPARATION)
    t5 = kernel.peel_time(c, th1, p.final_k2, p.final_theta2, rad, 0.05, SEPARATION)
    assert t5 == pytest.approx(5.0 * t1, rel=1e-12)
    assert kernel.peel_time(c, th1, p.final_k2, p.final_theta2, rad, 0.05, 0.0) == 0.0
    # The start itself is not on the limit (theta_a 0.046 rad short of it).
    assert kernel.peel_time(c, PEELED[0], PEELED[1], PEELED[2], rad, 0.05, SEPARATION) == 0.0


def test_clock_adds_the_peel_to_a_loss_on_the_limit_only() -> None:
    finger = robotiq(0.0)
    damping = Damping(0.05, 0.16)
    shape = ContactShape.circle(PEELED[4])
    rigid, soft = SlideClock(finger, shape, damping), SlideClock(
        finger, shape, damping, separation=SEPARATION)
    p, th1_end = _end(finger, PEELED)
    th1, k2, th2, ta, radius = PEELED
    peel = peel_time(finger, finger.contact_family(radius), damping, SEPARATION, th1_end, p)
    before = rigid.time_to_event(k2, th2, ta, p, 0.01, th1)
    after = soft.time_to_event(k2, th2, ta, p, 0.01, th1)
    assert peel == pytest.approx(oracle_peel(finger, th1_end, p.final_k2, p.final_theta2,
                                             radius, 0.05, SEPARATION), rel=1e-4)
    assert after - before == pytest.approx(peel, rel=1e-9)
    # A later state of the same slide reads the kept table: the peel is still in it.
    q, _ = _end(finger, (th1, k2, th2, ta, radius))
    assert soft.time_to_event(k2, th2, ta, q, 0.01, th1) == pytest.approx(after, rel=1e-12)
    # A slide to the equilibrium locus has no peel.
    r, _ = _end(finger, RESTING)
    assert r.outcome.is_stable
    rest = RESTING
    assert soft.time_to_event(rest[1], rest[2], ta, r, 0.01, rest[0]) == pytest.approx(
        rigid.time_to_event(rest[1], rest[2], ta, r, 0.01, rest[0]), rel=1e-12)


def test_peel_time_follows_mujocos_peel_of_the_2f85() -> None:
    """The model's peel against MuJoCo's time from the driver's limit to the loss.

    The locked motion starts from MuJoCo's state where the driver reaches its limit (the
    model's theta_a there is 1.6 mrad short of its limit: the limit test of peel_time is
    not used), with MuJoCo's joint damping and its pad penetration there as the separation:
    MuJoCo's loss is the pad leaving the cylinder by it, the contact mid-pad (k2 28 mm).
    """
    from grasp_state_monitor.sim.gripper_runs import GripperStart, pad_gap, run_gripper

    start = GripperStart(PEELED[0], PEELED[1], PEELED[2], PEELED[3], PEELED[4], 'cylinder')
    run = run_gripper(start, rate=5000.0)
    assert run.outcome == 'DISTAL_CONTACT_LOST' and run.time_lost is not None
    s = run.samples
    i = int(np.flatnonzero(s.actuator_position >= 0.8)[0])
    pressed = -pad_gap(start, s.theta1[i], s.theta2[i])
    assert 1e-5 < pressed < 4e-5
    finger = robotiq(0.0)
    model = kernel.locked_peel(vector(finger), float(s.theta1[i]), float(s.k2[i]),
                               float(s.theta2[i]), finger.distal_surface.offset + PEELED[4],
                               MUJOCO_DAMPING, pressed)
    mujoco_peel = run.time_lost - float(s.t[i])
    assert 1e-3 < mujoco_peel < 6e-3
    assert model == pytest.approx(mujoco_peel, rel=0.25)
