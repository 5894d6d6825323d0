"""Sliding of the finger on a fixed object with the distal contact only (paper sect. 4.1).

When the proximal contact is lost the finger keeps one degree of freedom: it slides along a
*contact trajectory* of the grasp-state plane (paper eq. 14 for a point, eq. 16-17 for a
circle of radius Rc). The object is fixed in space, so the contact centre C (the contact
point itself, or the circle's centre) is fixed in the ground frame. In the frame of the
proximal phalanx, ``C = dc (cos beta, sin beta)`` and ``theta1 = phi - beta`` with phi
constant, so every trajectory is ``dc = const`` and beta is a parameter without turning points
(shared/DESIGN.md sect. 1).

Direction of motion (DESIGN.md sect. 1): the admissible joint velocity is ``w ~ (k2, -m)``
and the actuation power along it is ``k1 k2 f1``, so theta1 has the sign of f1 and beta moves
against it. The state comes to rest where f1 changes sign (the attractive equilibrium
locus), inside the friction band, or on a joint limit; it is lost when k2 reaches l2
(ejection), when f2 < 0 (hyperflexion/hyperextension) or at a spring degeneracy (eq. 15).

This module holds the numerical machinery: the trajectory family, the event test at sampled
states, the vectorised classification of many states at once through a table of
trajectories, and the exact march of one state. Units: metres (or the finger's unit),
radians, N m.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math

from grasp_state_monitor.finger import Finger
from grasp_state_monitor.outcome import Outcome
import numpy as np
from numpy.typing import NDArray

__all__ = [
    'EVENT_BASE',
    'EVENT_DEGENERATE',
    'EVENT_EQUILIBRIUM',
    'EVENT_EXIT',
    'EVENT_FRICTION',
    'EVENT_LIMIT',
    'EVENT_LOST',
    'ContactFamily',
    'classify_states',
    'event_outcome',
    'event_outcome_codes',
    'march_state',
    'theta2_direction',
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Events that end a slide, in increasing priority when several hold at one sample.
EVENT_NONE = 0
EVENT_FRICTION = 1      # enters the friction band (sect. 4.2.2)
EVENT_DEGENERATE = 2    # Ta (1 + R) - T2 <= 0: spring degeneracy (eq. 15)
EVENT_LOST = 3          # f2 <= 0: hyperflexion / hyperextension
EVENT_BASE = 4          # k2 reaches 0: the object reaches the distal joint
EVENT_LIMIT = 5         # theta2 reaches a joint limit
EVENT_EQUILIBRIUM = 6   # f1 changes sign: attractive equilibrium locus (eq. 6)
EVENT_EXIT = 7          # k2 reaches l2: the contact leaves the fingertip

_TABLE_SAMPLES = 8193
_REFINE_SAMPLES = 64     # sub-samples of a fast interval in march_state
_FAST_THETA2 = 0.02      # rad: theta2 change between samples that calls for sub-samples
_POLISH = 2              # regula falsi steps on the margin of the event found


_EVENT_OUTCOME = {
    EVENT_FRICTION: Outcome.STABLE_FRICTION,
    EVENT_DEGENERATE: Outcome.DEGENERATE,
    EVENT_LOST: Outcome.DISTAL_CONTACT_LOST,
    # The object reaches the distal joint and then rests against both phalanges.
    EVENT_BASE: Outcome.STABLE_TWO_CONTACT,
    EVENT_LIMIT: Outcome.STABLE_JOINT_LIMIT,
    EVENT_EQUILIBRIUM: Outcome.STABLE_EQUILIBRIUM,
}


def event_outcome(event: int, theta2_direction: int) -> Outcome:
    """Outcome for an event code; ``theta2_direction`` (+1 flexing) labels the ejections."""
    if event == EVENT_EXIT:
        return Outcome.EJECTION_CLOSING if theta2_direction > 0 else Outcome.EJECTION_OPENING
    return _EVENT_OUTCOME[event]


_OUTCOME_TABLE = np.array([_EVENT_OUTCOME.get(e, Outcome.EJECTION_OPENING).code
                           for e in range(EVENT_EXIT + 1)], dtype=np.uint8)


def event_outcome_codes(event: IntArray, theta2_direction: NDArray[np.int8]
                        ) -> NDArray[np.uint8]:
    """Vectorised :func:`event_outcome`, as :attr:`Outcome.code` values."""
    codes = _OUTCOME_TABLE[event]
    codes[(event == EVENT_EXIT) & (theta2_direction > 0)] = Outcome.EJECTION_CLOSING.code
    return codes


@dataclass(frozen=True)
class ContactFamily:
    """Contact trajectories of a point (``radius = 0``) or a circle of radius Rc.

    Attributes:
        l1: Proximal phalanx length (m).
        radius: Circle radius Rc (m), 0 for a point.
    """

    l1: float
    radius: float = 0.0

    def to_param(self, k2: FloatArray, theta2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return ``(dc, beta)`` of the states ``(k2, theta2)`` (m, rad).

        ``dc`` is constant along a trajectory: for a point it is the distance d of eq. 14,
        ``dc^2 = l1^2 + k2^2 + 2 l1 k2 cos theta2``; for a circle it is the distance from O
        to the centre, eq. 16.
        """
        c, s = np.cos(theta2), np.sin(theta2)
        cx = self.l1 + k2 * c - self.radius * s
        cy = k2 * s + self.radius * c
        return np.hypot(cx, cy), np.arctan2(cy, cx)

    def to_state(self, dc: FloatArray, beta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return ``(k2, theta2)`` on trajectory ``dc`` at parameter ``beta`` (m, rad).

        ``k2`` is negative where the contact would lie behind the distal joint.
        """
        wx = dc * np.cos(beta) - self.l1
        wy = dc * np.sin(beta)
        if self.radius == 0.0:
            return np.hypot(wx, wy), np.arctan2(wy, wx)
        w2 = wx * wx + wy * wy - self.radius * self.radius
        k2 = np.sign(w2) * np.sqrt(np.abs(w2))
        theta2 = np.arctan2(wy, wx) - np.arctan2(self.radius, np.maximum(k2, 0.0))
        return k2, (theta2 + math.pi) % (2 * math.pi) - math.pi

    def state_at(self, dc: float, beta: float) -> tuple[float, float]:
        """Scalar :meth:`to_state` with ``math``, for the hot path of one live state."""
        wx = dc * math.cos(beta) - self.l1
        wy = dc * math.sin(beta)
        if self.radius == 0.0:
            return math.hypot(wx, wy), math.atan2(wy, wx)
        w2 = wx * wx + wy * wy - self.radius * self.radius
        k2 = math.copysign(math.sqrt(abs(w2)), w2)
        theta2 = math.atan2(wy, wx) - math.atan2(self.radius, max(k2, 0.0))
        return k2, (theta2 + math.pi) % (2 * math.pi) - math.pi

    def beta_limit(self, dc: float, l2: float) -> float:
        """Scalar :meth:`beta_max` with ``math``."""
        if dc <= 0.0:
            return 0.0
        cos_b = (dc * dc + self.l1 ** 2 - l2 * l2 - self.radius ** 2) / (2 * dc * self.l1)
        return math.acos(min(max(cos_b, -1.0), 1.0))

    def beta_max(self, dc: FloatArray, l2: float) -> FloatArray:
        """Largest |beta| (rad) for which trajectory ``dc`` stays on the phalanx, k2 <= l2."""
        with np.errstate(divide='ignore', invalid='ignore'):
            cos_b = (dc * dc + self.l1 ** 2 - l2 * l2 - self.radius ** 2) / (2 * dc * self.l1)
        return np.arccos(np.clip(np.nan_to_num(cos_b, nan=1.0), -1.0, 1.0))


@functools.lru_cache(maxsize=64)
def _r_table(finger: Finger) -> tuple[FloatArray, FloatArray]:
    """R sampled densely over the joint range, for fast interpolation on the hot paths."""
    th = np.linspace(finger.theta2_min, finger.theta2_max, _TABLE_SAMPLES)
    return th, finger.R(th)


def _events(finger: Finger, k2: FloatArray, theta2: FloatArray, torque: float,
            exact: bool = False) -> tuple[NDArray[np.int8], FloatArray]:
    """Event code and ``g = k1 k2 f1`` at sampled states (see the EVENT_* constants)."""
    code, g, _ = _events_full(finger, k2, theta2, torque, exact)
    return code, g


def _events_full(finger: Finger, k2: FloatArray, theta2: FloatArray, torque: float,
                 exact: bool = False) -> tuple[NDArray[np.int8], FloatArray, FloatArray]:
    """Event code, g, and the margin of the event that ends the motion at each sample.

    The margin is a function that is positive before the sample's event and <= 0 at it, so
    that an event between two samples can be located by linear interpolation.
    """
    if exact:
        r = finger.R(theta2)
    else:
        th_tab, r_tab = _r_table(finger)
        r = np.interp(theta2, th_tab, r_tab)
    t2 = -finger.spring.stiffness * (theta2 - finger.spring.rest_angle)
    n = t2 - r * torque                       # k2 f2 (paper eq. 10 with the spring)
    d = torque * (1.0 + r) - t2               # zero at a spring degeneracy (eq. 15)
    g = k2 * d - finger.l1 * np.cos(theta2) * n   # k1 k2 f1 at mu = 0 (eq. 1-2)
    code = np.zeros(np.shape(g), dtype=np.int8)
    margin = np.abs(g)
    if finger.friction > 0.0:
        band = finger.l1 * finger.friction * np.abs(np.sin(theta2)) * n
        margin = margin - band
        code[margin <= 0.0] = EVENT_FRICTION
    inside = np.minimum(theta2 - finger.theta2_min, finger.theta2_max - theta2)
    for ev, test in ((EVENT_DEGENERATE, d), (EVENT_LOST, n), (EVENT_BASE, k2),
                     (EVENT_LIMIT, inside)):
        hit = test <= 0.0
        code[hit] = ev
        margin = np.where(hit, test, margin)
    return code, g, margin


def _wrapped(dtheta: FloatArray) -> FloatArray:
    return (dtheta + math.pi) % (2 * math.pi) - math.pi


def classify_states(finger: Finger, family: ContactFamily, k2: FloatArray, theta2: FloatArray,
                    torque: float | None = None, trajectories: int = 800,
                    samples: int = 1024) -> tuple[IntArray, NDArray[np.int8]]:
    """Classify many distal-only states at once.

    Every state lies on one trajectory of the family. The event codes are computed once on a
    table of ``trajectories`` x ``samples`` states (O(trajectories x samples)); each state is
    then mapped to its nearest trajectory and position, and the first event in its direction
    of motion is read from cumulative index tables (O(states)). Near a frontier the answer may
    differ from the exact march of :func:`march_state` by about one table step.

    Args:
        finger: The finger.
        family: Contact trajectory family (point or circle).
        k2: Distal contact locations (m), any shape.
        theta2: Distal joint angles (rad), same shape.
        torque: Actuation torque Ta (N m); the finger's configured Ta if None.
        trajectories: Number of trajectories in the table.
        samples: Samples of beta along each trajectory.

    Returns:
        ``(event, theta2_direction)``: the EVENT_* code that ends each state's motion
        (EVENT_EXIT: the contact leaves the fingertip) and the sign of d theta2/dt at that
        event (meaningful for EVENT_EXIT: +1 closing, -1 opening).
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    k2 = np.asarray(k2, dtype=float)
    theta2 = np.asarray(theta2, dtype=float)
    start_code, g0 = _events(finger, k2, theta2, ta)
    dc, beta = family.to_param(k2, theta2)

    # Trajectory table.
    lo, hi = float(dc.min()), float(dc.max())
    span = max(hi - lo, 1e-12 * max(hi, 1.0))
    dcs = np.linspace(lo, lo + span, trajectories)
    bmax = family.beta_max(dcs, finger.l2)
    u = np.linspace(-1.0, 1.0, samples)
    betas = bmax[:, None] * u[None, :]
    tk2, tth = family.to_state(dcs[:, None], betas)
    code, g = _events(finger, tk2, tth, ta)
    # A jump of theta2 across +-pi means the joint went round: treat as a joint limit.
    jump = np.abs(np.diff(tth, axis=1)) > math.pi
    code[:, 1:][jump] = EVENT_LIMIT

    cols = np.arange(samples)
    big = samples  # "no event before the + end"
    plus_stop = (code != EVENT_NONE) | (g >= 0.0)
    minus_stop = (code != EVENT_NONE) | (g <= 0.0)
    nxt = np.where(plus_stop, cols, big)
    nxt = np.minimum.accumulate(nxt[:, ::-1], axis=1)[:, ::-1]
    prv = np.where(minus_stop, cols, -1)
    prv = np.maximum.accumulate(prv, axis=1)

    # theta2 direction at each end of each trajectory (for the ejection label).
    end_dir_plus = np.sign(_wrapped(tth[:, -1] - tth[:, -2]))
    end_dir_minus = np.sign(_wrapped(tth[:, 0] - tth[:, 1]))

    # Map the states onto the table.
    j = np.clip(np.rint((dc - lo) / span * (trajectories - 1)).astype(np.int64), 0,
                trajectories - 1)
    with np.errstate(divide='ignore', invalid='ignore'):
        pos = (np.nan_to_num(beta / bmax[j], nan=0.0) + 1.0) * 0.5 * (samples - 1)
    pos = np.clip(pos, 0.0, samples - 1)
    i_lo = np.floor(pos).astype(np.int64)
    i_hi = np.minimum(i_lo + 1, samples - 1)
    moving_plus = g0 < 0.0  # beta increases when f1 < 0

    k_plus = nxt[j, i_hi]
    k_minus = prv[j, i_lo]
    k = np.where(moving_plus, k_plus, k_minus)
    exit_ = np.where(moving_plus, k_plus >= big, k_minus < 0)
    kk = np.clip(k, 0, samples - 1)
    hit = code[j, kk]
    event = np.where(hit != EVENT_NONE, hit, EVENT_EQUILIBRIUM).astype(np.int64)
    event = np.where(exit_, EVENT_EXIT, event)
    direction = np.where(moving_plus, end_dir_plus[j], end_dir_minus[j]).astype(np.int8)

    # The start state itself may already be an end.
    at_rest = (start_code != EVENT_NONE) | (g0 == 0.0)
    event = np.where(at_rest, np.where(start_code != EVENT_NONE, start_code,
                                       EVENT_EQUILIBRIUM), event)
    # A start on a joint limit only rests there if the motion pushes into the limit.
    if np.any(start_code == EVENT_LIMIT):
        sdir = _theta2_direction(family, dc, beta, np.where(moving_plus, 1.0, -1.0))
        inward = ((theta2 <= finger.theta2_min) & (sdir > 0)) | (
            (theta2 >= finger.theta2_max) & (sdir < 0))
        redo = (start_code == EVENT_LIMIT) & inward
        if np.any(redo):
            for i in np.flatnonzero(redo):
                m = march_state(finger, family, float(k2.flat[i]), float(theta2.flat[i]), ta)
                event.flat[i] = m.event
                direction.flat[i] = m.theta2_direction
    return event, direction


def _theta2_direction(family: ContactFamily, dc: FloatArray, beta: FloatArray,
                      beta_direction: FloatArray) -> FloatArray:
    """Sign of d theta2/dt for states moving with the given sign of d beta/dt."""
    eps = 1e-7
    _, a = family.to_state(dc, beta - eps)
    _, b = family.to_state(dc, beta + eps)
    return np.sign(_wrapped(b - a)) * beta_direction


def theta2_direction(finger: Finger, family: ContactFamily, k2: FloatArray,
                     theta2: FloatArray, torque: float | None = None) -> FloatArray:
    """Sign of d theta2/dt at the start of the slide (+1 flexing, -1 extending, 0 at rest)."""
    ta = finger.actuator.torque if torque is None else float(torque)
    k2 = np.asarray(k2, dtype=float)
    theta2 = np.asarray(theta2, dtype=float)
    _, g = _events(finger, k2, theta2, ta)
    dc, beta = family.to_param(k2, theta2)
    return _theta2_direction(family, dc, beta, -np.sign(g))


@dataclass(frozen=True)
class March:
    """Exact end of one slide.

    Attributes:
        event: EVENT_* code that ends the motion.
        final_k2: Contact location at the end (m).
        final_theta2: Distal joint angle at the end (rad).
        travel: |change of beta| = |change of theta1| until the end (rad).
        beta_direction: Sign of d beta/dt (-sign f1); 0 at rest.
        theta2_direction: Sign of d theta2/dt at the end (+1 closing), 0 at rest.
    """

    event: int
    final_k2: float
    final_theta2: float
    travel: float
    beta_direction: int
    theta2_direction: int


def march_state(finger: Finger, family: ContactFamily, k2: float, theta2: float,
                torque: float | None = None, samples: int = 256) -> March:
    """March one distal-only state along its own trajectory to its end.

    The trajectory is sampled from the state to the fingertip in the direction of motion
    (``samples`` points). In the first interval where the motion stops (sub-sampled where
    theta2 moves fast, near the distal joint), the event whose margin is crossed first is
    chosen by linear interpolation of each margin, and its crossing is polished by regula
    falsi. This is the exact prediction of one live state; it does not use any precomputed
    grid. Units: m, rad, N m.
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    th_tab, r_tab = _r_table(finger)
    l1, l2, mu = finger.l1, finger.l2, finger.friction
    kk, rest = finger.spring.stiffness, finger.spring.rest_angle
    tmin, tmax = finger.theta2_min, finger.theta2_max

    def margins(k: float, th: float, sb: float) -> tuple[float, list[float]]:
        r = float(np.interp(th, th_tab, r_tab))
        t2 = -kk * (th - rest)
        n = t2 - r * ta
        d = ta * (1.0 + r) - t2
        g = k * d - l1 * math.cos(th) * n
        band = l1 * mu * abs(math.sin(th)) * n if mu > 0.0 else -math.inf
        # Margins, index = EVENT_* code (positive: not reached). Moving with d beta/dt of
        # sign sb, g has the sign of -sb until the locus; the friction band is entered where
        # -sb g falls to the band's half-width. Both margins are smooth along the slide.
        return g, [math.inf, -sb * g - band, d, n, k, min(th - tmin, tmax - th), -sb * g]

    g0, _ = margins(k2, theta2, 1.0)
    sb = -1.0 if g0 > 0.0 else 1.0
    _, m0 = margins(k2, theta2, sb)
    rc = family.radius
    cx = l1 + k2 * math.cos(theta2) - rc * math.sin(theta2)
    cy = k2 * math.sin(theta2) + rc * math.cos(theta2)
    dc, beta0 = math.hypot(cx, cy), math.atan2(cy, cx)
    start = next((ev for ev in (EVENT_LIMIT, EVENT_BASE, EVENT_LOST, EVENT_DEGENERATE,
                                EVENT_FRICTION) if m0[ev] <= 0.0), EVENT_NONE)
    if g0 == 0.0 or start not in (EVENT_NONE, EVENT_LIMIT):
        return March(start or EVENT_EQUILIBRIUM, k2, theta2, 0.0, 0, 0)
    end = sb * family.beta_limit(dc, l2)
    betas = beta0 + (end - beta0) * _unit_samples(samples)
    k2s, ths = family.to_state(dc, betas)
    if start == EVENT_LIMIT:
        # Resting on a limit unless the motion leads back into the joint range.
        step = ths[1] - theta2
        if not ((theta2 <= tmin and step > 0.0) or (theta2 >= tmax and step < 0.0)):
            return March(EVENT_LIMIT, k2, theta2, 0.0, 0, 0)
    r = np.interp(ths, th_tab, r_tab)
    t2 = kk * (rest - ths)
    n = t2 - r * ta
    d = (1.0 + r) * ta - t2
    g = k2s * d - l1 * np.cos(ths) * n
    stop = (g * sb >= 0.0) | (n <= 0.0) | (d <= 0.0) | (k2s <= 0.0) | (ths <= tmin) | (
        ths >= tmax)
    if mu > 0.0:
        stop |= np.abs(g) <= l1 * mu * np.abs(np.sin(ths)) * n
    if tmax - tmin > math.pi:  # a range this wide may wrap round at +-pi
        stop[1:] |= np.abs(np.diff(ths)) > math.pi
    stop[0] = False
    k = int(stop.argmax())
    if not stop[k]:
        dth = _wrapped(ths[-1] - ths[-2])
        if dth == 0.0:  # starting at the fingertip: no samples to difference
            dth = float(_theta2_direction(family, np.array(dc), np.array(end), np.array(sb)))
        return March(EVENT_EXIT, l2, float(ths[-1]), abs(end - beta0), int(sb),
                     1 if dth > 0 else -1)
    ba, bb = float(betas[k - 1]), float(betas[k])
    ka, kb = float(k2s[k - 1]), float(k2s[k])
    ta_, tb = float(ths[k - 1]), float(ths[k])
    if abs(_wrapped(tb - ta_)) > _FAST_THETA2:
        # theta2 moves fast here (near the distal joint): find the first stopping sub-sample.
        sub = ba + (bb - ba) * _unit_samples(_REFINE_SAMPLES)
        sk2, sth = family.to_state(dc, sub)
        r = np.interp(sth, th_tab, r_tab)
        t2 = kk * (rest - sth)
        n = t2 - r * ta
        d = (1.0 + r) * ta - t2
        g = sk2 * d - l1 * np.cos(sth) * n
        sub_stop = (g * sb >= 0.0) | (n <= 0.0) | (d <= 0.0) | (sk2 <= 0.0) | (sth <= tmin) | (
            sth >= tmax)
        if mu > 0.0:
            sub_stop |= np.abs(g) <= l1 * mu * np.abs(np.sin(sth)) * n
        sub_stop[1:] |= np.abs(np.diff(sth)) > math.pi
        sub_stop[0] = False
        q = int(sub_stop.argmax()) if sub_stop.any() else _REFINE_SAMPLES - 1
        ba, bb = float(sub[q - 1]), float(sub[q])
        ka, kb = float(sk2[q - 1]), float(sk2[q])
        ta_, tb = float(sth[q - 1]), float(sth[q])
    dth = _wrapped(tb - ta_)
    if abs(tb - ta_) > math.pi:
        # Went round +-pi between two samples: the joint limit there.
        ev, b, fk2, fth = EVENT_LIMIT, bb, kb, math.copysign(math.pi, ta_)
    else:
        # The first of the events crossed in the interval, by linear interpolation of each
        # margin (several events may lie between two samples).
        _, ma = margins(ka, ta_, sb)
        _, mb = margins(kb, tb, sb)

        def fraction(e: int) -> float:
            fa, fb = ma[e], mb[e]
            return min(max(fa / (fa - fb), 0.0), 1.0) if fa != fb else 1.0

        crossed = [e for e in (EVENT_LIMIT, EVENT_BASE, EVENT_LOST, EVENT_DEGENERATE,
                               EVENT_FRICTION, EVENT_EQUILIBRIUM) if mb[e] <= 0.0]
        ev = min(crossed, key=fraction) if crossed else EVENT_EQUILIBRIUM
        b = ba + (fraction(ev) if crossed else 1.0) * (bb - ba)
        fk2, fth = family.state_at(dc, b)
        fa, fb = ma[ev], mb[ev]
        for _ in range(_POLISH if crossed else 0):  # regula falsi on the event's margin
            fm = margins(fk2, fth, sb)[1][ev]
            if fm == 0.0 or not fa > 0.0 >= fb:
                break
            ba, fa, bb, fb = (b, fm, bb, fb) if fm > 0.0 else (ba, fa, b, fm)
            b = ba + fa / (fa - fb) * (bb - ba)
            fk2, fth = family.state_at(dc, b)
    if ev == EVENT_LIMIT:  # on the limit it reached
        fth = tmin if abs(fth - tmin) <= abs(fth - tmax) else tmax
    return March(ev, fk2, fth, abs(b - beta0), int(sb), 1 if dth > 0 else -1)


@functools.lru_cache(maxsize=8)
def _unit_samples(samples: int) -> FloatArray:
    return np.linspace(0.0, 1.0, samples)
