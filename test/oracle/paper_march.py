"""Reference oracle: the paper's finger's sliding march in Python, as the package had it.

This is the march that predicted the paper's fingers before the compiled march
(``grasp_state_monitor/core/march/kernel.py``) replaced it: the trajectory sampled at 256
points from the state to the fingertip (sub-sampled where theta2 moves fast), the first
event by linear interpolation of every margin, polished by two regula falsi steps, with R
read from an 8193-sample table; and the plane's classification through a table of
trajectories. The tests hold the compiled march and the compiled plane to it, outcome for
outcome, with the stated float tolerances (test/oracle/test_oracle_paper.py). It is kept
unchanged but for what the package no longer provides (the trajectory family is the
package's; the kept-march memo is gone).

Sliding of the finger on a fixed object with the distal contact only (paper sect. 4.1):
every trajectory is ``dc = const`` with beta a parameter without turning points
(shared/DESIGN.md sect. 1); theta1 has the sign of f1 and beta moves against it. Units:
metres (or the finger's unit), radians, N m.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
import functools
import math
from typing import TypeVar

from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
import numpy as np
from numpy.typing import NDArray

__all__ = ['EVENT_BASE', 'EVENT_DEGENERATE', 'EVENT_EQUILIBRIUM', 'EVENT_EXIT', 'EVENT_FRICTION',
           'EVENT_LIMIT', 'EVENT_LOST', 'EVENT_NONE', 'ContactFamily', 'March', 'classify_states',
           'event_outcome', 'event_outcome_codes', 'march_state', 'theta2_direction']

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: One angle (float) or an array of them.
_Angles = TypeVar('_Angles', float, FloatArray)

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
_PROBE_SAMPLES = 17      # first samples of a march, evaluated before the rest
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


def _wrapped(dtheta: _Angles) -> _Angles:
    """Wrap angle differences (rad) into [-pi, pi)."""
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
    table = _Table.of(finger, family, dc, ta, trajectories, samples)
    j, i_lo, i_hi = table.index(dc, beta)
    moving_plus = g0 < 0.0  # beta increases when f1 < 0
    event, direction = table.first_events(j, i_lo, i_hi, moving_plus)
    event = _resting_starts(event, start_code, g0)
    if np.any(start_code == EVENT_LIMIT):
        _limit_starts(finger, family, k2, theta2, ta, (dc, beta, moving_plus), start_code,
                      (event, direction))
    return event, direction


@dataclass(frozen=True)
class _Table:
    """The trajectory table of :func:`classify_states`: event codes along trajectories.

    Attributes:
        lo: Smallest trajectory parameter dc of the states (m).
        span: Range of dc covered (m, > 0).
        bmax: Largest |beta| of each trajectory on the phalanx (rad).
        code: EVENT_* code at each (trajectory, sample).
        nxt: Index of the first stop at or after each sample (beta increasing; ``samples``:
            none before the end).
        prv: Index of the last stop at or before each sample (beta decreasing; -1: none).
        end_plus: Sign of d theta2 at the + end of each trajectory.
        end_minus: Sign of d theta2 at the - end of each trajectory.
    """

    lo: float
    span: float
    bmax: FloatArray
    code: NDArray[np.int8]
    nxt: IntArray
    prv: IntArray
    end_plus: FloatArray
    end_minus: FloatArray

    @classmethod
    def of(cls, finger: Finger, family: ContactFamily, dc: FloatArray, ta: float,
           trajectories: int, samples: int) -> _Table:
        """Tabulate ``trajectories`` x ``samples`` states spanning the states' ``dc``."""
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
        nxt, prv = _stop_indices(code, g)
        # theta2 direction at each end of each trajectory (for the ejection label).
        end_plus = np.sign(_wrapped(tth[:, -1] - tth[:, -2]))
        end_minus = np.sign(_wrapped(tth[:, 0] - tth[:, 1]))
        return cls(lo, span, bmax, code, nxt, prv, end_plus, end_minus)

    @property
    def samples(self) -> int:
        """Number of samples along each trajectory."""
        return int(self.code.shape[1])

    def index(self, dc: FloatArray, beta: FloatArray) -> tuple[IntArray, IntArray, IntArray]:
        """Return the nearest trajectory of each state and the samples either side of it."""
        trajectories, samples = self.code.shape
        j = np.clip(np.rint((dc - self.lo) / self.span * (trajectories - 1)).astype(np.int64),
                    0, trajectories - 1)
        with np.errstate(divide='ignore', invalid='ignore'):
            pos = (np.nan_to_num(beta / self.bmax[j], nan=0.0) + 1.0) * 0.5 * (samples - 1)
        pos = np.clip(pos, 0.0, samples - 1)
        i_lo = np.floor(pos).astype(np.int64)
        i_hi = np.minimum(i_lo + 1, samples - 1)
        return j, i_lo, i_hi

    def first_events(self, j: IntArray, i_lo: IntArray, i_hi: IntArray,
                     moving_plus: NDArray[np.bool_]) -> tuple[IntArray, NDArray[np.int8]]:
        """Return the first event in each state's direction of motion and d theta2's sign."""
        samples = self.samples
        k_plus = self.nxt[j, i_hi]
        k_minus = self.prv[j, i_lo]
        k = np.where(moving_plus, k_plus, k_minus)
        exit_ = np.where(moving_plus, k_plus >= samples, k_minus < 0)
        kk = np.clip(k, 0, samples - 1)
        hit = self.code[j, kk]
        event = np.where(hit != EVENT_NONE, hit, EVENT_EQUILIBRIUM).astype(np.int64)
        event = np.where(exit_, EVENT_EXIT, event)
        direction = np.where(moving_plus, self.end_plus[j],
                             self.end_minus[j]).astype(np.int8)
        return event, direction


def _stop_indices(code: NDArray[np.int8], g: FloatArray) -> tuple[IntArray, IntArray]:
    """Return the next stop at or after, and the last at or before, each table sample.

    A sample stops a motion with beta increasing where it has an event or g >= 0, with beta
    decreasing where it has an event or g <= 0. No stop: ``samples`` (after), -1 (before).
    """
    samples = code.shape[1]
    cols = np.arange(samples)
    plus_stop = (code != EVENT_NONE) | (g >= 0.0)
    minus_stop = (code != EVENT_NONE) | (g <= 0.0)
    nxt = np.where(plus_stop, cols, samples)
    nxt = np.minimum.accumulate(nxt[:, ::-1], axis=1)[:, ::-1]
    prv = np.where(minus_stop, cols, -1)
    prv = np.maximum.accumulate(prv, axis=1)
    return nxt, prv


def _resting_starts(event: IntArray, start_code: NDArray[np.int8],
                    g0: FloatArray) -> IntArray:
    """Return ``event`` with the states that are already an end given their own event."""
    at_rest = (start_code != EVENT_NONE) | (g0 == 0.0)
    return np.where(at_rest, np.where(start_code != EVENT_NONE, start_code,
                                      EVENT_EQUILIBRIUM), event)


def _limit_starts(finger: Finger, family: ContactFamily, k2: FloatArray, theta2: FloatArray,
                  ta: float, motion: tuple[FloatArray, FloatArray, NDArray[np.bool_]],
                  start_code: NDArray[np.int8],
                  out: tuple[IntArray, NDArray[np.int8]]) -> None:
    """March the starts on a joint limit whose motion leaves it; write them into ``out``.

    A start on a joint limit only rests there if the motion pushes into the limit.
    ``motion``: the states' (dc, beta, beta increasing); ``out``: (event, direction).
    """
    dc, beta, moving_plus = motion
    event, direction = out
    sdir = _theta2_direction(family, dc, beta, np.where(moving_plus, 1.0, -1.0))
    inward = ((theta2 <= finger.theta2_min) & (sdir > 0)) | (
        (theta2 >= finger.theta2_max) & (sdir < 0))
    redo = (start_code == EVENT_LIMIT) & inward
    if np.any(redo):
        for i in np.flatnonzero(redo):
            m = march_state(finger, family, float(k2.flat[i]), float(theta2.flat[i]), ta)
            event.flat[i] = m.event
            direction.flat[i] = m.theta2_direction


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
    slide = _Slide(finger, ta)
    begin = slide.start(family, k2, theta2)
    if isinstance(begin, March):
        return begin
    return slide.march(family, k2, theta2, begin, samples)[0]


try:  # the compiled kernel of np.interp, without its wrapper's checks (same values)
    from numpy._core.multiarray import interp as _interp
except ImportError:  # pragma: no cover - other numpy layouts
    _interp = np.interp

_START_EVENTS = (EVENT_LIMIT, EVENT_BASE, EVENT_LOST, EVENT_DEGENERATE, EVENT_FRICTION)
_CROSS_EVENTS = (*_START_EVENTS, EVENT_EQUILIBRIUM)


@functools.lru_cache(maxsize=64)
def _r_lists(finger: Finger) -> tuple[list[float], list[float]]:
    th, r = _r_table(finger)
    return th.tolist(), r.tolist()


class _Slide:
    """The march of :func:`march_state` for one finger at one actuation torque ``ta``."""

    __slots__ = ('kk', 'l1', 'l2', 'mu', 'n_tab', 'r_list', 'r_tab', 'rest', 'ta', 'th_list',
                 'th_tab', 'tmax', 'tmin', 'wide')

    def __init__(self, finger: Finger, ta: float) -> None:
        self.ta = ta
        self.th_tab, self.r_tab = _r_table(finger)
        self.th_list, self.r_list = _r_lists(finger)
        self.n_tab = len(self.th_list)
        self.l1, self.l2, self.mu = finger.l1, finger.l2, finger.friction
        self.kk, self.rest = finger.spring.stiffness, finger.spring.rest_angle
        self.tmin, self.tmax = finger.theta2_min, finger.theta2_max
        self.wide = self.tmax - self.tmin > math.pi  # a range this wide may wrap at +-pi

    def r_at(self, th: float) -> float:
        """``float(np.interp(th, th_tab, r_tab))``, value for value, without numpy."""
        xs, ys, n = self.th_list, self.r_list, self.n_tab
        if th != th:
            return th
        if th < xs[0]:
            return ys[0]
        if th > xs[n - 1]:
            return ys[n - 1]
        j = bisect.bisect_right(xs, th) - 1
        if j == n - 1 or xs[j] == th:
            return ys[j]
        slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
        r = slope * (th - xs[j]) + ys[j]
        if r != r:
            r = slope * (th - xs[j + 1]) + ys[j + 1]
            if r != r and ys[j] == ys[j + 1]:
                r = ys[j]
        return r

    def terms(self, k: float, th: float) -> tuple[float, float, float]:
        """Return ``(n, d, g)`` at one state (k2 = k, theta2 = th), the terms of every test.

        ``n = T2 - R Ta`` (f2 <= 0 where n <= 0), ``d = Ta (1 + R) - T2`` (spring degeneracy,
        eq. 15, where d <= 0) and ``g = k d - l1 cos(theta2) n``, which changes sign on the
        equilibrium locus (eq. 6) and has the sign of -d beta/dt of the motion.
        """
        ta = self.ta
        r = self.r_at(th)
        t2 = -self.kk * (th - self.rest)
        n = t2 - r * ta
        d = ta * (1.0 + r) - t2
        return n, d, k * d - self.l1 * math.cos(th) * n

    def margins(self, k: float, th: float, sb: float) -> list[float]:
        """Margins of the events at one state, index = EVENT_* code (positive: not reached).

        Moving with d beta/dt of sign sb, g has the sign of -sb until the locus; the friction
        band is entered where -sb g falls to the band's half-width. Both margins are smooth
        along the slide.
        """
        n, d, g = self.terms(k, th)
        mu = self.mu
        band = self.l1 * mu * abs(math.sin(th)) * n if mu > 0.0 else -math.inf
        return [math.inf, -sb * g - band, d, n, k, min(th - self.tmin, self.tmax - th), -sb * g]

    def start(self, family: ContactFamily, k2: float, theta2: float
              ) -> March | tuple[float, float, float, int]:
        """Run the march's start test: a :class:`March` at rest, else (sb, dc, beta0, start).

        ``sb`` is the sign of d beta/dt, ``(dc, beta0)`` the state's trajectory parameters
        and ``start`` EVENT_LIMIT for a state on a joint limit (it may move away), else
        EVENT_NONE.
        """
        n, d, g0 = self.terms(k2, theta2)
        sb = -1.0 if g0 > 0.0 else 1.0
        inside = min(theta2 - self.tmin, self.tmax - theta2)
        if inside <= 0.0:
            start = EVENT_LIMIT
        elif k2 <= 0.0:
            start = EVENT_BASE
        elif n <= 0.0:
            start = EVENT_LOST
        elif d <= 0.0:
            start = EVENT_DEGENERATE
        elif self.mu > 0.0 and -sb * g0 - self.l1 * self.mu * abs(math.sin(theta2)) * n <= 0.0:
            start = EVENT_FRICTION
        else:
            start = EVENT_NONE
        if g0 == 0.0 or start not in (EVENT_NONE, EVENT_LIMIT):
            return March(start or EVENT_EQUILIBRIUM, k2, theta2, 0.0, 0, 0)
        rc = family.radius
        cx = self.l1 + k2 * math.cos(theta2) - rc * math.sin(theta2)
        cy = k2 * math.sin(theta2) + rc * math.cos(theta2)
        return sb, math.hypot(cx, cy), math.atan2(cy, cx), start

    def _stops(self, family: ContactFamily, dc: float, sb: float, betas: FloatArray
               ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """States and stop flags of trajectory samples (the first sample is never a stop)."""
        ta, l1 = self.ta, self.l1
        k2s, ths = family.to_state(dc, betas)
        r = _interp(ths, self.th_tab, self.r_tab, None, None)
        if self.kk == 0.0:
            # No spring: T2 is +-0, so n = -(R Ta) and d = (1 + R) Ta exactly (up to the sign
            # of a zero, which no test below sees).
            rt = r * ta
            d = (1.0 + r) * ta
            g = k2s * d + l1 * np.cos(ths) * rt
            stop = rt >= 0.0
            n = -rt if self.mu > 0.0 else rt
        else:
            t2 = self.kk * (self.rest - ths)
            n = t2 - r * ta
            d = (1.0 + r) * ta - t2
            g = k2s * d - l1 * np.cos(ths) * n
            stop = n <= 0.0
        # g * sb >= 0 with sb = +-1, exactly.
        stop |= (g >= 0.0) if sb > 0.0 else (g <= 0.0)
        stop |= d <= 0.0
        stop |= k2s <= 0.0
        stop |= ths <= self.tmin
        stop |= ths >= self.tmax
        if self.mu > 0.0:
            stop |= np.abs(g) <= l1 * self.mu * np.abs(np.sin(ths)) * n
        return k2s, ths, stop

    def _first_stop(self, family: ContactFamily, dc: float, sb: float, betas: FloatArray
                    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], int]:
        """:meth:`_stops` of the samples, with a wrap at +-pi as a stop, and the first stop."""
        k2s, ths, stop = self._stops(family, dc, sb, betas)
        if self.wide:
            stop[1:] |= np.abs(np.diff(ths)) > math.pi
        stop[0] = False
        return k2s, ths, stop, int(stop.argmax())

    def march(self, family: ContactFamily, k2: float, theta2: float,
              begin: tuple[float, float, float, int], samples: int) -> tuple[March, float]:
        """March a state that :meth:`start` found moving; also return the event's beta."""
        sb, dc, beta0, start = begin
        tmin, tmax = self.tmin, self.tmax
        end = sb * family.beta_limit(dc, self.l2)
        unit = _unit_samples(samples)
        span = end - beta0
        if start == EVENT_LIMIT:
            # Resting on a limit unless the motion leads back into the joint range (the
            # first sample after the state says which way theta2 goes).
            step = family.to_state(dc, beta0 + span * unit[1:2])[1][0] - theta2
            if not ((theta2 <= tmin and step > 0.0) or (theta2 >= tmax and step < 0.0)):
                return March(EVENT_LIMIT, k2, theta2, 0.0, 0, 0), beta0
        # Most live states stop within the first samples (a resting finger jitters about its
        # equilibrium): evaluate those first and the rest of the grid only if none stops.
        # Elementwise, the probe computes exactly the values of the full grid's first samples.
        probe = min(_PROBE_SAMPLES, len(unit))
        betas = beta0 + span * unit[:probe]
        k2s, ths, stop, k = self._first_stop(family, dc, sb, betas)
        if not stop[k] and probe < len(unit):
            betas = beta0 + span * unit
            k2s, ths, stop, k = self._first_stop(family, dc, sb, betas)
        if not stop[k]:
            dth = _wrapped(ths[-1] - ths[-2])
            if dth == 0.0:  # starting at the fingertip: no samples to difference
                dth = float(_theta2_direction(family, np.array(dc), np.array(end),
                                              np.array(sb)))
            return March(EVENT_EXIT, self.l2, float(ths[-1]), abs(end - beta0), int(sb),
                         1 if dth > 0 else -1), end
        return self._event(family, dc, sb, beta0, betas, k2s, ths, k)

    def _event(self, family: ContactFamily, dc: float, sb: float, beta0: float,
               betas: FloatArray, k2s: FloatArray, ths: FloatArray, k: int
               ) -> tuple[March, float]:
        """Locate the event between samples k - 1 and k (the first stop)."""
        tmin, tmax = self.tmin, self.tmax
        ba, bb = float(betas[k - 1]), float(betas[k])
        ka, kb = float(k2s[k - 1]), float(k2s[k])
        ta_, tb = float(ths[k - 1]), float(ths[k])
        if abs(_wrapped(tb - ta_)) > _FAST_THETA2:
            # theta2 moves fast here (near the distal joint): find the first stopping sub-sample.
            sub = ba + (bb - ba) * _unit_samples(_REFINE_SAMPLES)
            sk2, sth, sub_stop, q = self._first_stop(family, dc, sb, sub)
            if not sub_stop[q]:
                q = _REFINE_SAMPLES - 1
            ba, bb = float(sub[q - 1]), float(sub[q])
            ka, kb = float(sk2[q - 1]), float(sk2[q])
            ta_, tb = float(sth[q - 1]), float(sth[q])
        dth = _wrapped(tb - ta_)
        if abs(tb - ta_) > math.pi:
            # Went round +-pi between two samples: the joint limit there.
            ev, b, fk2, fth = EVENT_LIMIT, bb, kb, math.copysign(math.pi, ta_)
        else:
            # The first of the events crossed in the interval, by linear interpolation of
            # each margin (several events may lie between two samples).
            ma = self.margins(ka, ta_, sb)
            mb = self.margins(kb, tb, sb)

            def fraction(e: int) -> float:
                fa, fb = ma[e], mb[e]
                return min(max(fa / (fa - fb), 0.0), 1.0) if fa != fb else 1.0

            crossed = [e for e in _CROSS_EVENTS if mb[e] <= 0.0]
            ev = min(crossed, key=fraction) if crossed else EVENT_EQUILIBRIUM
            b = ba + (fraction(ev) if crossed else 1.0) * (bb - ba)
            fk2, fth = family.state_at(dc, b)
            fa, fb = ma[ev], mb[ev]
            for _ in range(_POLISH if crossed else 0):  # regula falsi on the event's margin
                fm = self.margins(fk2, fth, sb)[ev]
                if fm == 0.0 or not fa > 0.0 >= fb:
                    break
                ba, fa, bb, fb = (b, fm, bb, fb) if fm > 0.0 else (ba, fa, b, fm)
                b = ba + fa / (fa - fb) * (bb - ba)
                fk2, fth = family.state_at(dc, b)
        if ev == EVENT_LIMIT:  # on the limit it reached
            fth = tmin if abs(fth - tmin) <= abs(fth - tmax) else tmax
        return March(ev, fk2, fth, abs(b - beta0), int(sb), 1 if dth > 0 else -1), b


@functools.lru_cache(maxsize=8)
def _unit_samples(samples: int) -> FloatArray:
    return np.linspace(0.0, 1.0, samples)
