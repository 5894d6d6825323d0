"""The slide's inertia in the time to event, against scipy's integration of the same motion.

The oracle integrates ``I beta'' + C beta' = Q`` in time (scipy's ``solve_ivp``) along the
2F-85's contact trajectory, with the chain's slopes ``d(theta1, theta2, theta_a)/d beta``
differenced from the finger's numpy trajectory and transmission and ``Q`` from the torques'
virtual work (``Ta theta_a' - K1 (theta1 - rest1) theta1' - K2 (theta2 - rest2) theta2'``),
not from the kernel. The fit of :func:`~grasp_state_monitor.supervision.calibration.
fit_motion` is checked on slides the oracle made with a known damping and inertia.
"""

from __future__ import annotations

import math

from core_fixtures import robotiq
from grasp_state_monitor.core.advice.motion import Damping, Inertia, SlideClock
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.calibration import fit_motion, ObservedSlide, slide_path
import numpy as np
import pytest
from scipy.integrate import solve_ivp

#: The catalogue's ``robotiq_2f85_input_limit_peeled`` start: theta1, k2, theta2, Ta and the
#: cylinder's radius (rad, m, rad, N m, m); lost on the driver's limit.
PEELED = (0.2255, 0.0330, 0.6349, 0.5, 0.01)
#: MuJoCo's damping at Ta = 0.5 N m (N m s/rad) and the Menagerie's armatures (kg m^2).
MUJOCO = Damping(0.05, 0.05)
ARMATURE = Inertia(0.001, 0.005)
STEP = 1e-6


def _slopes(finger, dc: float, phi: float, beta: float, radius: float) -> np.ndarray:
    """d(theta1, theta2, theta_a)/d beta on trajectory (dc, phi), by central differences."""
    ends = []
    for b in (beta - STEP, beta + STEP):
        _, th2 = finger.trajectory_state(dc, b, radius)
        theta_a = finger.transmission.angles(phi - b, float(th2))[0]
        ends.append((phi - b, float(th2), float(theta_a)))
    return (np.array(ends[1]) - np.array(ends[0])) / (2.0 * STEP)


def oracle(finger, start, damping: Damping, inertia: Inertia, rate1: float,
           samples: np.ndarray | None = None):
    """Return the time (s) to the predicted end from theta1's rate ``rate1`` (rad/s) by scipy.

    With ``samples`` (s), also (beta, theta1, k2, theta2) at those times.
    """
    th1, k2, th2, ta, radius = start
    p = predict(finger, ContactShape.circle(radius), k2, th2, ta, th1)
    dc, beta0 = (float(v) for v in finger.trajectory(k2, th2, radius))
    phi = th1 + beta0
    sb = -p.theta1_direction
    end = beta0 + sb * p.travel
    k1s, k2s = finger.proximal_spring, finger.distal_spring

    def rhs(_t: float, y: list[float]) -> list[float]:
        d1, d2, da = _slopes(finger, dc, phi, y[0], radius)
        _, theta2 = finger.trajectory_state(dc, y[0], radius)
        force = (ta * da - k1s.stiffness * (phi - y[0] - k1s.rest_angle) * d1
                 - k2s.stiffness * (float(theta2) - k2s.rest_angle) * d2)
        mass = inertia.joint * (d1 * d1 + d2 * d2) + inertia.actuator * da * da
        drag = damping.joint * (d1 * d1 + d2 * d2) + damping.actuator * da * da
        return [y[1], (force - drag * y[1]) / mass]

    def reached(_t: float, y: list[float]) -> float:
        return (y[0] - end) * sb

    reached.terminal = True  # type: ignore[attr-defined]
    out = solve_ivp(rhs, (0.0, 2.0), [beta0, -rate1], events=reached, rtol=1e-9, atol=1e-12,
                    dense_output=True)
    total = float(out.t_events[0][0])
    if samples is None:
        return p, total
    beta = out.sol(samples)[0]
    k2s_, th2s = finger.trajectory_state(dc, beta, radius)
    return p, total, (beta, phi - beta, np.asarray(k2s_), np.asarray(th2s))


def _clock_time(finger, start, damping: Damping, inertia: Inertia, rate1: float) -> float:
    th1, k2, th2, ta, radius = start
    p = predict(finger, ContactShape.circle(radius), k2, th2, ta, th1)
    clock = SlideClock(finger, ContactShape.circle(radius), damping, inertia=inertia)
    return clock.time_to_event(k2, th2, ta, p, 0.0, th1, rate1)


@pytest.mark.parametrize('rate1', [0.0, 0.5, 2.5])
def test_the_clock_with_inertia_is_scipys_integration_of_the_motion(rate1: float) -> None:
    """From rest, slower than and faster than the slide's quasi-static rate (2-3 rad/s)."""
    finger = robotiq(0.0)
    p, expected = oracle(finger, PEELED, MUJOCO, ARMATURE, rate1)
    assert p.outcome is Outcome.DISTAL_CONTACT_LOST and p.theta1_direction == 1
    mine = _clock_time(finger, PEELED, MUJOCO, ARMATURE, rate1)
    assert mine == pytest.approx(expected, rel=1e-3)


def test_the_inertia_delays_a_slide_from_rest_by_about_its_time_constant() -> None:
    """From rest the inertia adds about tau = I/C (33-39 ms measured in MuJoCo) to 31 ms."""
    finger = robotiq(0.0)
    quasi = _clock_time(finger, PEELED, MUJOCO, Inertia(), 0.0)
    inertial = _clock_time(finger, PEELED, MUJOCO, ARMATURE, 0.0)
    assert 0.025 < quasi < 0.035
    assert 0.02 < inertial - quasi < 0.06


def test_no_inertia_is_the_quasi_static_clock_exactly_and_a_small_one_tends_to_it() -> None:
    finger = robotiq(0.0)
    quasi = _clock_time(finger, PEELED, MUJOCO, Inertia(), math.nan)
    th1, k2, th2, ta, radius = PEELED
    p = predict(finger, ContactShape.circle(radius), k2, th2, ta, th1)
    plain = SlideClock(finger, ContactShape.circle(radius), MUJOCO).time_to_event(
        k2, th2, ta, p, 0.0, th1)
    assert quasi == plain
    # A tiny inertia started at the quasi-static rate (rate unknown): the trapezoidal times.
    tiny = _clock_time(finger, PEELED, MUJOCO, Inertia(1e-9, 1e-9), math.nan)
    assert tiny == pytest.approx(quasi, rel=1e-4)


def test_fit_motion_recovers_the_damping_and_inertia_of_scipys_slides() -> None:
    """Slides made by the oracle at MuJoCo's damping with inertia = 0.04 s x damping."""
    finger = robotiq(0.0)
    shape = ContactShape.circle(PEELED[4])
    truth = Damping(0.05, 0.02)
    tau = 0.04
    inertia = Inertia(tau * truth.joint, tau * truth.actuator)
    paths = []
    for dk, dth in ((0.0, 0.0), (-0.002, 0.03), (0.002, 0.03), (0.002, -0.03)):
        start = (PEELED[0], PEELED[1] + dk, PEELED[2] + dth, PEELED[3], PEELED[4])
        _, total = oracle(finger, start, truth, inertia, 0.0)
        t = np.linspace(0.0, 0.9 * total, 30)
        _, _, (_, th1, k2, th2) = oracle(finger, start, truth, inertia, 0.0, t)
        slide = ObservedSlide('right', t, th1, k2, th2, PEELED[3], 'DISTAL_CONTACT_LOST',
                              0.0, (0.0, 0.0), None, rate=0.0)
        paths.append(slide_path(finger, shape, slide))
    damping, fitted, rms, quasi = fit_motion(paths)
    assert rms < 0.1 * quasi and rms < 5e-4
    assert fitted.joint / damping.joint == pytest.approx(tau, rel=0.2)
    # The split of the damping is not fixed by the timing; the time of a slide is.
    _, expected = oracle(finger, PEELED, truth, inertia, 0.0)
    mine = _clock_time(finger, PEELED, damping, fitted, 0.0)
    assert mine == pytest.approx(expected, rel=0.02)
