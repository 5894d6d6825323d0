"""Reference oracle: the planar finger's march in Python, as the package had it.

This was the package's reference march of planar fingers (512 samples of the trajectory,
then 48 bisections of every event crossed in the first interval that stops), against which
its fast march was tested; the compiled march (``grasp_state_monitor/core/march/kernel.py``)
is now held to it (test/oracle/test_oracle_planar.py). Kept unchanged but for its imports.

Reference march of a distal-only state of a planar finger along its contact trajectory.

The generalisation of :func:`~grasp_state_monitor.core.sliding.march_state` to a
:class:`~grasp_state_monitor.core.model.planar.PlanarFinger`, where the transmission depends on
theta1 as well: the state marches (theta1, theta2) together. The object is fixed, so the
state stays on one trajectory of :meth:`PlanarFinger.contact_family` (dc fixed) and
``theta1 = phi - beta`` with phi fixed (shared/DESIGN.md sect. 1).

Direction of motion: the admissible joint velocity keeps the distal contact,
``J21 w1 + J22 w2 = 0``, so ``w ~ (J22, -J21)`` and the actuation power along it is
``tau . w = J11 J22 f1``: theta1 has the sign of f1 and beta moves against it, as for the
paper's finger. With ``D = tau1 - tau2`` and ``N = tau2`` (N = J22 f2) the sign of f1 is the
sign of ``g = J22 D - l1 cos(phi2) N`` (mu = 0, ``phi2 = theta2 + angle2``); a friction ratio
mu changes g by ``-mu (offset2 D + l1 sin(phi2) N)``, so the friction band is
``|g| <= mu_s |offset2 D + l1 sin(phi2) N|`` (paper sect. 4.2.2 with offset pads).

Events, each with a margin that is positive before it: the sliding events of
:mod:`~grasp_state_monitor.core.sliding` (friction band, spring degeneracy ``D <= 0``,
``f2 <= 0``, ``k2 <= 0``, a joint limit of theta1 or theta2, the equilibrium locus, the
fingertip ``k2 = l2``) and two of the transmission: :data:`EVENT_STOP` (the coupler reaches
its stop; the finger then rests there) and :data:`EVENT_INPUT_LIMIT` (the input reaches the
end of its travel, see below). This is a reference implementation (sampling, then bisection
of every event crossed in the first interval that stops: 2-20 ms a state here);
:mod:`~grasp_state_monitor.core.planar_kernel` gives the same answers fast.

**The input at the end of its travel.** A slide that reaches the input's travel limit rests
there or lets go, by the locked finger's static balance (:func:`input_limit_end`; the
derivation is the package's, in ``grasp_state_monitor/core/march/kernel.py``).

Units: m, rad, N m.
"""

from __future__ import annotations

import dataclasses
import math

from grasp_state_monitor.core.march.prediction import March
from grasp_state_monitor.core.model.planar import LIMIT_TOLERANCE, PlanarFinger
import numpy as np
from numpy.typing import NDArray
from oracle.paper_march import (
    EVENT_BASE,
    EVENT_DEGENERATE,
    EVENT_EQUILIBRIUM,
    EVENT_EXIT,
    EVENT_FRICTION,
    EVENT_LIMIT,
    EVENT_LOST,
)

__all__ = ['EVENT_INPUT_LIMIT', 'EVENT_STOP', 'PlanarMarch', 'input_limit_end', 'planar_march']

FloatArray = NDArray[np.float64]

EVENT_STOP = 8          # the coupler reaches its stop in the transmission
EVENT_INPUT_LIMIT = 9   # the actuated input reaches the end of its travel

#: Events tested at every sample, in the order of priority at the start (that of
#: :func:`~grasp_state_monitor.core.sliding.march_state`, then the transmission's).
_EVENTS = (EVENT_LIMIT, EVENT_BASE, EVENT_LOST, EVENT_DEGENERATE, EVENT_FRICTION,
           EVENT_STOP, EVENT_INPUT_LIMIT, EVENT_EQUILIBRIUM)
_BISECTIONS = 48


#: The end of a slide: the package's result type (the same fields as the oracle had).
PlanarMarch = March


class _Path:
    """One trajectory (dc, phi = theta1 + beta) of a finger at one torque, and its margins."""

    def __init__(self, finger: PlanarFinger, ta: float, radius: float, theta1: float,
                 k2: float, theta2: float) -> None:
        self.finger, self.ta, self.radius = finger, ta, radius
        dc, beta = finger.trajectory(k2, theta2, radius)
        self.dc, self.beta0 = float(dc), float(beta)
        self.phi = theta1 + self.beta0

    def state(self, beta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return ``(theta1, k2, theta2)`` at the trajectory positions ``beta`` (rad)."""
        k2, th2 = self.finger.trajectory_state(self.dc, beta, self.radius)
        return self.phi - beta, k2, th2

    def terms(self, th1: FloatArray, k2: FloatArray,
              th2: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Return ``(N, D, g, band)`` (see the module docstring) at the states given."""
        f = self.finger
        tau1, tau2 = f.joint_torques(th1, th2, self.ta)
        s2 = f.distal_surface
        phi2 = th2 + s2.angle
        d = tau1 - tau2
        g = k2 * d - f.l1 * np.cos(phi2) * tau2
        band = f.friction * np.abs(s2.offset * d + f.l1 * np.sin(phi2) * tau2)
        return tau2, d, g, band

    def margins(self, beta: FloatArray, sb: float) -> dict[int, FloatArray]:
        """Margin of every event at the positions ``beta``; NaN (no assembly) counts as 0."""
        f = self.finger
        th1, k2, th2 = self.state(beta)
        n, d, g, band = self.terms(th1, k2, th2)
        limit = np.minimum(np.minimum(th1 - f.theta1_min, f.theta1_max - th1),
                           np.minimum(th2 - f.theta2_min, f.theta2_max - th2))
        out = {EVENT_FRICTION: np.abs(g) - band if f.friction > 0.0 else np.full_like(g, 1.0),
               EVENT_DEGENERATE: d, EVENT_LOST: n, EVENT_BASE: k2 - f.distal_surface.start,
               EVENT_LIMIT: limit,
               EVENT_STOP: f.stop_margin(th1, th2), EVENT_INPUT_LIMIT: f.input_margin(th1, th2),
               EVENT_EQUILIBRIUM: -sb * g}
        return {e: np.nan_to_num(np.asarray(m, dtype=float), nan=0.0) for e, m in out.items()}


def _start_event(margins: dict[int, FloatArray]) -> int:
    """Event the start state already satisfies (the equilibrium excepted), else 0.

    The transmission's limits count within :data:`~grasp_state_monitor.core.model.planar.
    LIMIT_TOLERANCE` (a state resting on the stop computes its margin to rounding).
    """
    def reached(event: int) -> bool:
        slack = LIMIT_TOLERANCE if event in (EVENT_STOP, EVENT_INPUT_LIMIT) else 0.0
        return bool(margins[event][0] <= slack)

    return next((e for e in _EVENTS[:-1] if reached(e)), 0)


def _crossings(path: _Path, sb: float, events: list[int], lo: float,
               hi: float) -> dict[int, float]:
    """Bisect, for every event at once, the beta in [lo, hi] where its margin falls to 0."""
    a = np.full(len(events), lo)
    b = np.full(len(events), hi)
    rows = np.arange(len(events))
    for _ in range(_BISECTIONS):
        mid = 0.5 * (a + b)
        margins = path.margins(mid, sb)
        before = np.array([margins[e][i] for i, e in zip(rows, events, strict=True)]) > 0.0
        a = np.where(before, mid, a)
        b = np.where(before, b, mid)
    return dict(zip(events, b.tolist(), strict=True))


def _finish(path: _Path, event: int, beta: float, sb: float, theta1: float) -> PlanarMarch:
    th1, k2, th2 = (float(v) for v in path.state(np.array(beta)))
    eps = 1e-7
    _, _, th2b = path.state(np.array(beta - sb * eps))
    direction = 1 if th2 - float(th2b) > 0.0 else -1
    return PlanarMarch(event, th1, k2, th2, abs(th1 - theta1), int(-sb), direction)


def input_limit_end(finger: PlanarFinger, ta: float, theta1: float, k2: float,
                    theta2: float, transmission: tuple[float, float, float] | None = None
                    ) -> int:
    """End of a slide on the input's travel limit: rest or contact lost (module docstring).

    Args:
        finger: The planar finger.
        ta: Actuation torque Ta on the input (N m).
        theta1: Proximal joint angle on the limit (rad).
        k2: Distal contact location (m).
        theta2: Distal joint angle (rad).
        transmission: ``(theta_a, ga1, ga2)`` at the state if known (rad, unitless).

    Returns:
        :data:`EVENT_INPUT_LIMIT` if the locked finger rests against the object,
        :data:`~grasp_state_monitor.core.sliding.EVENT_LOST` if its springs pull it off.
    """
    if transmission is None:
        theta_a = float(finger.theta_a(theta1, theta2))
        ga1, ga2 = (float(v) for v in finger.gradient(theta1, theta2))
    else:
        theta_a, ga1, ga2 = transmission
    s1, s2 = finger.proximal_spring, finger.distal_spring
    t1 = -s1.stiffness * (theta1 - s1.rest_angle)
    t2 = -s2.stiffness * (theta2 - s2.rest_angle)
    tr = finger.transmission
    upper = tr.input_max - theta_a <= theta_a - tr.input_min
    surface = finger.distal_surface
    phi = theta2 + surface.angle
    mus = (0.0, -finger.friction, finger.friction) if finger.friction > 0.0 else (0.0,)
    for mu in mus:
        j22 = k2 - mu * surface.offset          # PlanarFinger.jacobian
        j21 = j22 + finger.l1 * (math.cos(phi) + mu * math.sin(phi))
        det = ga1 * j22 - ga2 * j21
        if det == 0.0:
            continue
        f2 = (ga1 * t2 - ga2 * t1) / det
        reaction = (j21 * t2 - j22 * t1) / det - ta
        if f2 >= 0.0 and (reaction <= 0.0 if upper else reaction >= 0.0):
            return EVENT_INPUT_LIMIT
    return EVENT_LOST


def _resolved(finger: PlanarFinger, ta: float, m: PlanarMarch) -> PlanarMarch:
    """Resolve an end of the march on the input limit by :func:`input_limit_end`."""
    if m.event != EVENT_INPUT_LIMIT:
        return m
    event = input_limit_end(finger, ta, m.final_theta1, m.final_k2, m.final_theta2)
    return m if event == m.event else dataclasses.replace(m, event=event)


def planar_march(finger: PlanarFinger, theta1: float, k2: float, theta2: float,
                 torque: float | None = None, radius: float = 0.0,
                 samples: int = 512) -> PlanarMarch:
    """March one distal-only state of a planar finger to the end of its slide.

    Args:
        finger: The planar finger.
        theta1: Proximal joint angle (rad).
        k2: Distal contact location (m), along the distal contact surface.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta on the input (N m); the configured Ta if None.
        radius: Radius of a circular object (m); 0 for a point.
        samples: Samples of the trajectory to the fingertip before bisection.
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    return _resolved(finger, ta, _slide(finger, ta, theta1, k2, theta2, radius, samples))


def _slide(finger: PlanarFinger, ta: float, theta1: float, k2: float, theta2: float,
           radius: float, samples: int) -> PlanarMarch:
    """Slide as :func:`planar_march` does, its end on the input limit not yet resolved."""
    path = _Path(finger, ta, radius, theta1, k2, theta2)
    _, _, g0, _ = path.terms(np.array(theta1), np.array(k2), np.array(theta2))
    sb = -1.0 if float(g0) > 0.0 else 1.0
    start = _start_event(path.margins(np.array([path.beta0]), sb))
    if float(g0) == 0.0 or start not in (0, EVENT_LIMIT, EVENT_STOP, EVENT_INPUT_LIMIT):
        return PlanarMarch(start or EVENT_EQUILIBRIUM, theta1, k2, theta2, 0.0, 0, 0)
    end = sb * path.finger.contact_family(radius).beta_limit(path.dc, finger.l2)
    betas = path.beta0 + (end - path.beta0) * np.linspace(0.0, 1.0, samples)
    margins = path.margins(betas, sb)
    if start:
        # On a limit or the stop: at rest there unless the motion leaves it.
        if margins[start][1] <= margins[start][0]:
            return PlanarMarch(start, theta1, k2, theta2, 0.0, 0, 0)
        margins[start][0] = math.inf
    hits = np.zeros(samples, dtype=bool)
    for event in _EVENTS:
        hits[1:] |= margins[event][1:] <= 0.0
    if not hits.any():
        return _finish(path, EVENT_EXIT, float(end), sb, theta1)
    k = int(np.argmax(hits))
    crossed = [e for e in _EVENTS if margins[e][k] <= 0.0]
    crossings = _crossings(path, sb, crossed, float(betas[k - 1]), float(betas[k]))
    event = min(crossings, key=lambda e: sb * crossings[e])
    return _finish(path, event, crossings[event], sb, theta1)
