"""Fast exact march of a planar finger's distal-only state: the hot path of ``predict_planar``.

:func:`fast_march` returns what the reference :func:`~grasp_state_monitor.core.planar_sliding.
planar_march` returns, in about 1/300 of its time (the 2F-85, frictionless). It follows the
same slide (the contact trajectory of the fixed object, theta1 and theta2 moving together,
see :mod:`~grasp_state_monitor.core.planar_sliding`) and the same events with the same
margins, and differs only in how they are located:

* the finger's constants are prepared once (:func:`prepared`, kept on the finger object);
* the loop closure of a crank is solved in closed form on complex numbers (``P1 - A = (C -
  A) (x0 + i y0) / |C - A|``, the gradient ``ga_i = (C - Q_i) x v / ((P1 - A) x v)`` with
  ``v = C - P1``, the coupler angle ``arg(conj(P1 - A) v)``); a gradient table is
  interpolated bilinearly from arrays;
* the trajectory is sampled at :data:`SAMPLES` points (the reference: 512), a crank's one
  by one in floats up to the first that stops (:mod:`~grasp_state_monitor.core.
  planar_scan`; half the 2F-85's slides stop within 11 samples), a table's as arrays
  (:meth:`PreparedPlanar.margins`, also :func:`classify_many`'s evaluation of many states);
* the events crossed in the first interval that stops are located by the Illinois variant
  of regula falsi on scalar evaluations (the reference: 48 bisections on arrays), to
  :data:`BETA_TOLERANCE`.

Where an event's margin dips below zero and back between two of the :data:`SAMPLES` samples
the reference (with 512 samples) may see it and this march not; test/core/test_planar_kernel
.py measures the agreement on dense random states of the Robotiq 2F-85 and of the other
planar fingers of the tests.

Units: m, rad, N m.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from grasp_state_monitor.core.planar import (
    CrankTransmission,
    GradientTableTransmission,
    LIMIT_TOLERANCE,
    PlanarFinger,
)
from grasp_state_monitor.core.planar_scan import (
    compiled,
    crank_point,
    Hit,
    Path,
    point_margins,
    scan,
)
from grasp_state_monitor.core.planar_sliding import EVENT_INPUT_LIMIT, EVENT_STOP
from grasp_state_monitor.core.sliding import (
    EVENT_BASE,
    EVENT_DEGENERATE,
    EVENT_EQUILIBRIUM,
    EVENT_EXIT,
    EVENT_FRICTION,
    EVENT_LIMIT,
    EVENT_LOST,
)
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['BETA_TOLERANCE', 'CHUNK', 'SAMPLES', 'PreparedPlanar', 'classify_many', 'fast_march',
           'prepared']

FloatArray = NDArray[np.float64]

#: Samples of the trajectory from the state to the fingertip.
SAMPLES = 64
#: The Illinois iteration stops when a step moves beta by at most this much (rad).
BETA_TOLERANCE = 1e-11
#: Step (as a fraction of the span to the fingertip) of the reference march's first sample,
#: which decides whether a state on a limit moves away from it.
_FIRST_STEP = 1.0 / 511.0
_ILLINOIS = 60


#: Row of each event in the margin arrays, in the order of priority of the reference march.
EVENTS = (EVENT_LIMIT, EVENT_BASE, EVENT_LOST, EVENT_DEGENERATE, EVENT_FRICTION,
          EVENT_STOP, EVENT_INPUT_LIMIT, EVENT_EQUILIBRIUM)
_ROW = {e: i for i, e in enumerate(EVENTS)}
_START_SLACK = tuple(LIMIT_TOLERANCE if e in (EVENT_STOP, EVENT_INPUT_LIMIT) else 0.0
                     for e in EVENTS)
#: (event, row, slack) of the start test, in the order of priority.
_START_TESTS = tuple((e, row, _START_SLACK[row]) for row, e in enumerate(EVENTS[:-1]))


class PreparedPlanar:
    """The constants of one planar finger that every march uses (see the module docstring).

    Build it with :func:`prepared`; it holds no state between calls.
    """

    def __init__(self, finger: PlanarFinger) -> None:
        self.finger = finger
        f = finger
        self.l1, self.l2, self.mu = f.l1, f.l2, f.friction
        self.off2, self.ang2 = f.distal_surface.offset, f.distal_surface.angle
        self.start = f.distal_surface.start
        self.k1s, self.r1s = f.proximal_spring.stiffness, f.proximal_spring.rest_angle
        self.k2s, self.r2s = f.distal_spring.stiffness, f.distal_spring.rest_angle
        self.t1min, self.t1max = f.theta1_min, f.theta1_max
        self.t2min, self.t2max = f.theta2_min, f.theta2_max
        tr = f.transmission
        self.t2mid, self.t2half = _mid_half(f.theta2_min, f.theta2_max)
        self.input_mid, self.input_half = _mid_half(tr.input_min, tr.input_max)
        # theta2 = phi2 - angle2 needs wrapping only if it can leave (-pi, pi] near the range.
        self.wrap = (f.theta2_min + self.ang2 < 1.0 - math.pi
                     or f.theta2_max + self.ang2 > math.pi - 1.0)
        self.crank = isinstance(tr, CrankTransmission)
        if isinstance(tr, CrankTransmission):
            self.ax, self.ay = tr.pivot_x, tr.pivot_y
            self.a2, self.c = tr.a * tr.a, tr.c
            self.ab = tr.a * tr.a - tr.b * tr.b
            self.branch = tr.branch
            self.psi_c = self.ang2 + tr.psi          # C - D is at theta1 + phi2 - psi_c
            self.c_rot = tr.c * complex(math.cos(self.psi_c), -math.sin(self.psi_c))
            self.pivot = complex(tr.pivot_x, tr.pivot_y)
            self.half_ab = 0.5 * self.ab
            self.neg_branch = -tr.branch
            self.stop_mid, self.stop_half = _mid_half(tr.stop_min, tr.stop_max)
            self.crank_at = crank_point(self)
            self.sample, self.walker = compiled(self)
        else:
            self._prepare_table(tr)
        #: ``margins_at(beta, path, sb)``, ``margin_at(beta, path, sb, row)``: the margins of
        #: :data:`EVENTS` at one position beta (rad), NaN as 0 (:func:`~grasp_state_monitor.
        #: core.planar_scan.point_margins`).
        self.margins_at, self.margin_at = point_margins(self)

    def _prepare_table(self, tr: GradientTableTransmission) -> None:
        x, y = np.asarray(tr.theta1_samples), np.asarray(tr.theta2_samples)
        self.tx, self.ty = x, y
        shape = (x.size, y.size)
        self.tables = [np.asarray(v, dtype=float).reshape(shape)
                       for v in (tr.theta_a_samples, tr.ga1_samples, tr.ga2_samples)]

    # -- margins ---------------------------------------------------------------------------

    def margins(self, beta: FloatArray, path: Any, sb: Any) -> FloatArray:
        """Margins of :data:`EVENTS` at the positions ``beta`` (rad), ``(*beta.shape, 8)``.

        ``path = (dc, family radius, phi, Ta)``; dc, phi and sb (the sign of d beta/dt, a
        float) may be arrays that broadcast with beta (:func:`classify_many`). Where the
        chain does not assemble the margins of the transmission are NaN: the march counts
        a margin that is not > 0 as reached, as the reference does. A two-sided limit's
        margin is written ``half - |x - mid|``, the reference's ``min(x - lo, hi - x)``.
        """
        dc, rad, phi, ta = path
        l1 = self.l1
        shape = np.shape(beta * dc)
        out = np.empty((*shape, len(EVENTS)))
        # Complex numbers for the planar points: w = C_object - O1 in the proximal frame.
        w = np.empty(shape, dtype=complex)
        np.cos(beta, out=w.real)
        np.sin(beta, out=w.imag)
        w *= dc
        w -= l1
        w2 = (w * w.conjugate()).real
        if rad == 0.0:
            k2 = np.sqrt(w2)
            out[..., 1] = k2 - self.start if self.start else k2
            z = w
        else:
            q = w2 - rad * rad
            k2 = np.sqrt(np.maximum(q, 0.0))
            # Of the sign of k2 - start (the march takes its values from margin_at).
            out[..., 1] = k2 - self.start if self.start else q
            z = w * (k2 - 1j * rad)
        phi2 = np.arctan2(z.imag, z.real)
        # |z| = |w|^2 on the phalanx (k2 >= 0): e2 = e^{i phi2}.
        e2 = z / (w2 if rad else k2)
        th2 = phi2 - self.ang2
        if self.wrap:
            th2 = (th2 + math.pi) % (2.0 * math.pi) - math.pi
        th1 = phi - beta
        if self.crank:
            theta_a, ga1, ga2, gamma = self._crank_complex(th1, e2)
            out[..., 5] = self.stop_half - np.abs(gamma - self.stop_mid)
        else:
            theta_a, ga1, ga2 = self._table(th1, th2)
            out[..., 5] = np.inf
        tau1, tau2 = ta * ga1, ta * ga2
        if self.k1s:
            tau1 = tau1 + self.k1s * (self.r1s - th1)
        if self.k2s:
            tau2 = tau2 + self.k2s * (self.r2s - th2)
        d = tau1 - tau2
        g = k2 * d - l1 * e2.real * tau2
        # theta1 = phi - beta moves monotonically: its limits end the span (see march).
        out[..., 0] = self.t2half - np.abs(th2 - self.t2mid)
        out[..., 2] = tau2
        out[..., 3] = d
        if self.mu > 0.0:
            out[..., 4] = np.abs(g) - self.mu * np.abs(self.off2 * d + l1 * e2.imag * tau2)
        else:
            out[..., 4] = 1.0
        out[..., 6] = self.input_half - np.abs(theta_a - self.input_mid)
        if isinstance(sb, float):
            out[..., 7] = g if sb < 0.0 else -g
        else:
            out[..., 7] = -sb * g
        return out

    def _crank_complex(self, th1: FloatArray, e2: Any) -> tuple[Any, Any, Any, Any]:
        """Return the crank's closed form on arrays, the planar points as complex numbers.

        ``e2 = e^{i phi2}``; the formulas are those of
        :func:`~grasp_state_monitor.core.planar_scan.crank_point`.
        """
        e1 = np.empty(th1.shape, dtype=complex)
        np.cos(th1, out=e1.real)
        np.sin(th1, out=e1.imag)
        cd = (self.c_rot * e1) * e2                 # C - D = c e^{i(theta1 + phi2 - psi_c)}
        c = self.l1 * e1 + cd                       # C - O
        wa = c - self.pivot                         # C - A
        s2 = (wa * wa.conjugate()).real
        x = self.half_ab / s2 + 0.5
        with np.errstate(invalid='ignore'):
            ny = self.neg_branch * np.sqrt(self.a2 / s2 - x * x)   # NaN off assembly
        r = wa * (x - 1j * ny)                      # P1 - A
        v = wa - r                                  # C - P1
        den = ny * s2                               # (P1 - A) x (C - P1)
        ga1 = (c.conjugate() * v).imag / den
        ga2 = (cd.conjugate() * v).imag / den
        return (np.arctan2(r.imag, r.real), ga1, ga2,
                np.arctan2(den, x * s2 - self.a2))

    def _table(self, th1: FloatArray, th2: FloatArray) -> list[FloatArray]:
        """``[theta_a, ga1, ga2]`` of the gradient table, bilinearly (as the transmission)."""
        x, y = self.tx, self.ty
        i = np.clip(np.searchsorted(x, th1) - 1, 0, x.size - 2)
        j = np.clip(np.searchsorted(y, th2) - 1, 0, y.size - 2)
        u = np.clip((th1 - x[i]) / (x[i + 1] - x[i]), 0.0, 1.0)
        v = np.clip((th2 - y[j]) / (y[j + 1] - y[j]), 0.0, 1.0)
        return [(1 - u) * (1 - v) * g[i, j] + u * (1 - v) * g[i + 1, j]
                + (1 - u) * v * g[i, j + 1] + u * v * g[i + 1, j + 1] for g in self.tables]

    def state(self, beta: float, path: Path) -> tuple[float, float, float, float]:
        """``(theta1, k2, theta2, phi2)`` at one position beta (rad) of the path."""
        dc, rad, phi, _ = path
        wx, wy = dc * math.cos(beta) - self.l1, dc * math.sin(beta)
        if rad == 0.0:
            k2, phi2 = math.hypot(wx, wy), math.atan2(wy, wx)
        else:
            q = wx * wx + wy * wy - rad * rad
            k2 = math.copysign(math.sqrt(abs(q)), q)
            phi2 = math.atan2(wy, wx) - math.atan2(rad, max(k2, 0.0))
        th2 = phi2 - self.ang2
        if self.wrap:
            th2 = (th2 + math.pi) % (2.0 * math.pi) - math.pi
        return phi - beta, k2, th2, phi2

    def transmission_at(self, theta1: float, theta2: float) -> tuple[float, float, float]:
        """``(theta_a, ga1, ga2)`` at one state (rad), in closed form or from the table."""
        if self.crank:
            theta_a, ga1, ga2, _ = self.crank_at(theta1, theta2 + self.ang2)
            return theta_a, ga1, ga2
        t = self._table(np.array([theta1]), np.array([theta2]))
        return float(t[0][0]), float(t[1][0]), float(t[2][0])

    # -- the march -------------------------------------------------------------------------

    def crossing(self, path: Path, sb: float, row: int, lo: float, hi: float, mlo: float,
                 mhi: float, guess: float | None = None) -> float:
        """Return the beta in [lo, hi] where the margin of ``EVENTS[row]`` falls to 0 (Illinois).

        ``mlo > 0 >= mhi`` are the margins at lo and hi (NaN counts as 0); ``guess``, a
        first estimate inside the bracket (from three samples), replaces the first secant
        step. The iteration stops when a step moves beta by at most
        :data:`BETA_TOLERANCE`, or on a zero.
        """
        if mhi != mhi:
            mhi = 0.0
        side = 0
        x = hi
        margin_at = self.margin_at
        for _ in range(_ILLINOIS):
            if mlo == mhi:
                break
            new = hi - mhi * (hi - lo) / (mhi - mlo)
            if guess is not None:
                new, guess = guess, None
            if not min(lo, hi) < new < max(lo, hi):
                new = 0.5 * (lo + hi)
            step, x = abs(new - x), new
            m = margin_at(x, path, sb, row)
            if m > 0.0:
                lo, mlo = x, m
                if side == -1:
                    mhi *= 0.5
                side = -1
            else:
                hi, mhi = x, m
                if side == 1:
                    mlo *= 0.5
                side = 1
            if step <= BETA_TOLERANCE or m == 0.0:
                break
        return x

    def march(self, theta1: float, k2: float, theta2: float, ta: float,
              radius: float) -> tuple[int, float, float, float, float, int, int]:
        """See :func:`fast_march`."""
        begin = self.begin(theta1, k2, theta2, ta, radius)
        if len(begin) == 7:
            return begin
        return self.slide(theta1, k2, theta2, begin)

    def begin(self, theta1: float, k2: float, theta2: float, ta: float, radius: float
              ) -> tuple[Any, ...]:
        """Run the march's start test (rad, m, N m, m).

        Returns the march's result (7 fields, see :func:`fast_march`) for a state at rest,
        else ``(path, beta0, sb, start, m0)``: the state's trajectory (:data:`Path`), its
        position beta0 (rad) on it, the sign sb of d beta/dt, the event it starts on
        (EVENT_LIMIT, EVENT_STOP, EVENT_INPUT_LIMIT; 0 for none) and its margins, for
        :meth:`slide`.
        """
        rad, l1 = self.off2 + radius, self.l1
        # Trajectory parameters of the state (ContactFamily.to_param at theta2 + angle2).
        phi2 = theta2 + self.ang2
        cx = l1 + k2 * math.cos(phi2) - rad * math.sin(phi2)
        cy = k2 * math.sin(phi2) + rad * math.cos(phi2)
        dc, beta0 = math.hypot(cx, cy), math.atan2(cy, cx)
        path = (dc, rad, theta1 + beta0, ta)
        m0 = self.margins_at(beta0, path, 1.0)
        g0 = -m0[7]
        sb = -1.0 if g0 > 0.0 else 1.0
        start = _start_event(m0)
        if g0 == 0.0 or start not in (0, EVENT_LIMIT, EVENT_STOP, EVENT_INPUT_LIMIT):
            return (start or EVENT_EQUILIBRIUM, theta1, k2, theta2, 0.0, 0, 0)
        return path, beta0, sb, start, m0

    def slide(self, theta1: float, k2: float, theta2: float,
              begin: tuple[Path, float, float, int, list[float]]
              ) -> tuple[int, float, float, float, float, int, int]:
        """March a moving state from its :meth:`begin` to the end (see :func:`fast_march`).

        The samples are walked one by one (:func:`~grasp_state_monitor.core.planar_scan.
        scan`, a crank) or evaluated as arrays (:meth:`margins`); the events reached in the
        first interval that stops are located by :meth:`crossing`.
        """
        path, beta0, sb, start, m0 = begin
        end, last = self._span_end(path, beta0, sb)
        span = end - beta0
        srow = _ROW.get(start, -1)
        if start:
            # On a limit or the stop: at rest there unless the motion leaves it.
            first = self.margin_at(beta0 + span * _FIRST_STEP, path, sb, srow)
            if first <= m0[srow]:
                return (start, theta1, k2, theta2, 0.0, 0, 0)
        hit = scan(self, path, sb, beta0, span, _UNIT, srow) if self.crank else None
        if hit is None:
            hit = self._array_hit(path, sb, beta0, span, srow)
        if hit is False:
            return self._finish(path, last, end, sb, theta1)
        event, beta = self._first_event(path, sb, *hit)
        return self._finish(path, event, beta, sb, theta1)

    def _span_end(self, path: Path, beta0: float, sb: float) -> tuple[float, int]:
        """Return the beta (rad) where the slide leaves the span, and the event it ends on.

        The fingertip (k2 = l2, law of cosines in the triangle of O1, the distal joint and
        the object's centre: EVENT_EXIT), or where theta1 = phi - beta reaches its limit in
        the direction of motion, if that comes first (EVENT_LIMIT).
        """
        dc, rad, phi, _ = path
        l1 = self.l1
        if dc <= 0.0:
            end = 0.0
        else:
            cos_b = (dc * dc + l1 * l1 - self.l2 * self.l2 - rad * rad) / (2 * dc * l1)
            end = sb * math.acos(min(max(cos_b, -1.0), 1.0))
        cut = phi - (self.t1min if sb > 0.0 else self.t1max)
        if sb * (cut - beta0) > 0.0 and sb * (cut - end) < 0.0:
            return cut, EVENT_LIMIT
        return end, EVENT_EXIT

    def _array_hit(self, path: Path, sb: float, beta0: float, span: float, srow: int
                   ) -> Hit | Literal[False]:
        """:func:`~grasp_state_monitor.core.planar_scan.scan` on the arrays of :meth:`margins`.

        Returns the first interval that stops as a :data:`~grasp_state_monitor.core.
        planar_scan.Hit`, or False if the slide crosses no event on the span.
        """
        betas = beta0 + span * _UNIT
        m = self.margins(betas, path, sb)
        if srow >= 0:
            m[0, srow] = math.inf
        reached = ~(m[1:] > 0.0)
        first_hit = int(reached.argmax())
        if not reached.flat[first_hit]:
            return False
        k = first_hit // len(EVENTS) + 1
        lo = max(k - 2, 0)
        return k, betas[lo:k + 1].tolist(), m[lo:k + 1].tolist()

    def _first_event(self, path: Path, sb: float, k: int, betas: list[float],
                     margins: list[list[float]]) -> tuple[int, float]:
        """Return the first event crossed in the interval of a :data:`Hit`, and its beta.

        Each event reached at sample k is located in (beta_{k-1}, beta_k] by
        :meth:`crossing`, started from the inverse quadratic through the last three samples
        (k >= 2); the one met first in the direction of motion wins, the first in
        :data:`EVENTS` on a tie.
        """
        lo, hi = betas[-2], betas[-1]
        best_event, best = 0, math.inf
        for row, mhi in enumerate(margins[-1]):
            if mhi > 0.0:
                continue
            mlo = margins[-2][row]
            guess = None
            if row == 1:   # the samples hold k2^2 - radius^2 signed: k2 itself
                mlo, mhi = self.margin_at(lo, path, sb, 1), self.margin_at(hi, path, sb, 1)
            elif k >= 2:
                guess = _inverse_quadratic(betas, [m[row] for m in margins])
            beta = self.crossing(path, sb, row, lo, hi, mlo, mhi, guess)
            if sb * beta < best:
                best_event, best = EVENTS[row], sb * beta
        return best_event, sb * best

    def _finish(self, path: Path, event: int, beta: float, sb: float, theta1: float
                ) -> tuple[int, float, float, float, float, int, int]:
        th1, k2, th2, _ = self.state(beta, path)
        th2b = self.state(beta - sb * 1e-7, path)[2]
        direction = 1 if th2 - th2b > 0.0 else -1
        return (event, th1, k2, th2, abs(th1 - theta1), int(-sb), direction)


def _start_event(m0: list[float]) -> int:
    """Return the first event of :data:`EVENTS` (equilibrium aside) a state starts on, or 0."""
    for event, row, slack in _START_TESTS:
        if m0[row] <= slack:
            return event
    return 0


def _inverse_quadratic(betas: list[float], margin: list[float]) -> float | None:
    """Root estimate of the margin between the last two of three samples (beta, margin).

    Inverse quadratic interpolation (beta as a quadratic in the margin); None if the three
    margins are not distinct and finite or the estimate leaves the interval.
    """
    x0, x1, x2 = betas
    f0, f1, f2 = margin
    if not (math.isfinite(f0) and math.isfinite(f2)) or f0 in (f1, f2) or f1 == f2:
        return None
    x = (x0 * f1 * f2 / ((f0 - f1) * (f0 - f2)) + x1 * f0 * f2 / ((f1 - f0) * (f1 - f2))
         + x2 * f0 * f1 / ((f2 - f0) * (f2 - f1)))
    return x if min(x1, x2) < x < max(x1, x2) else None


def _mid_half(lo: float, hi: float) -> tuple[float, float]:
    """Middle and half-width of [lo, hi]; a one-sided or no limit keeps its bound.

    ``half - |x - mid|`` is then ``min(x - lo, hi - x)`` (within rounding), ``x - lo`` or
    ``hi - x`` for a one-sided limit (a bound 2000 rad away stands for the missing one), and
    ``inf`` without limits.
    """
    if math.isinf(lo) and math.isinf(hi):
        return 0.0, math.inf
    lo = lo if math.isfinite(lo) else hi - 2e3
    hi = hi if math.isfinite(hi) else lo + 2e3
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def prepared(finger: PlanarFinger) -> PreparedPlanar:
    """Return the finger's :class:`PreparedPlanar`, built on first use and kept on it."""
    cached = finger.__dict__.get('_prepared_planar')
    if cached is None:
        cached = PreparedPlanar(finger)
        object.__setattr__(finger, '_prepared_planar', cached)
    return cached


def fast_march(finger: PlanarFinger, theta1: float, k2: float, theta2: float,
               torque: float | None = None, radius: float = 0.0
               ) -> tuple[int, float, float, float, float, int, int]:
    """March one distal-only state; the fields of a ``PlanarMarch``, as a tuple.

    Returns ``(event, final_theta1, final_k2, final_theta2, travel, theta1_direction,
    theta2_direction)``: what the reference march's slide gives (arguments as
    :func:`~grasp_state_monitor.core.planar_sliding.planar_march`: rad, m, N m).
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    return prepared(finger).march(float(theta1), float(k2), float(theta2), ta, float(radius))


_UNIT = np.linspace(0.0, 1.0, SAMPLES)

#: States classified together by :func:`classify_many` (bounds the memory: about 4 MB of
#: margins per 1000 states).
CHUNK = 2048
_NO_START = len(EVENTS) - 1
_SCALAR_STARTS = np.array([e in (EVENT_LIMIT, EVENT_STOP, EVENT_INPUT_LIMIT) for e in EVENTS])
_EVENT_CODES = np.array((*EVENTS, 0))


def classify_many(finger: PlanarFinger, theta1: ArrayLike, k2: ArrayLike, theta2: ArrayLike,
                  torque: float | None = None, radius: float = 0.0
                  ) -> tuple[NDArray[np.int64], NDArray[np.int8]]:
    """Return the ends of many distal-only states at once, as :meth:`PreparedPlanar.march`.

    The states are marched together on the same samples as one march each
    (:data:`SAMPLES`, the theta1 limit ending the span); the ends that need the event's
    exact place (two events crossed between the same samples, an end on the input's travel
    limit, which :func:`~grasp_state_monitor.core.planar_sliding.input_limit_end` resolves)
    and the states that start on a limit or the stop are marched one by one.

    Args:
        finger: The planar finger.
        theta1: Proximal joint angles (rad), any shape.
        k2: Distal contact locations (m), same shape.
        theta2: Distal joint angles (rad), same shape.
        torque: Actuation torque Ta (N m); the configured Ta if None.
        radius: Radius of a circular object (m); 0 for a point.

    Returns:
        ``(event, theta2_direction)`` arrays of the states' shape: the EVENT_* code that
        ends each slide (input limit resolved) and the sign of d theta2/dt at its end.
    """
    from grasp_state_monitor.core.planar_sliding import input_limit_end

    ta = finger.actuator.torque if torque is None else float(torque)
    p = prepared(finger)
    states = (np.asarray(v, dtype=float) for v in (theta1, k2, theta2))
    t1, kk, t2 = np.broadcast_arrays(*states)
    shape = t1.shape
    t1, kk, t2 = t1.ravel(), kk.ravel(), t2.ravel()
    event = np.zeros(t1.size, dtype=np.int64)
    direction = np.zeros(t1.size, dtype=np.int8)
    for lo in range(0, t1.size, CHUNK):
        part = slice(lo, lo + CHUNK)
        event[part], direction[part] = _classify_chunk(p, t1[part], kk[part], t2[part], ta,
                                                       float(radius))
    for i in np.flatnonzero(event == EVENT_INPUT_LIMIT).tolist():
        m = p.march(float(t1[i]), float(kk[i]), float(t2[i]), ta, float(radius))
        event[i] = input_limit_end(finger, ta, m[1], m[2], m[3], p.transmission_at(m[1], m[3]))
    return event.reshape(shape), direction.reshape(shape)


def _classify_chunk(p: PreparedPlanar, t1: FloatArray, k2: FloatArray, t2: FloatArray,
                    ta: float, radius: float) -> tuple[NDArray[np.int64], NDArray[np.int8]]:
    """:func:`classify_many` of one chunk (input limit not yet resolved)."""
    rad, l1 = p.off2 + radius, p.l1
    phi2 = t2 + p.ang2
    cx = l1 + k2 * np.cos(phi2) - rad * np.sin(phi2)
    cy = k2 * np.sin(phi2) + rad * np.cos(phi2)
    dc, beta0 = np.hypot(cx, cy), np.arctan2(cy, cx)
    phi = t1 + beta0
    with np.errstate(invalid='ignore', divide='ignore'):
        m0 = p.margins(beta0, (dc, rad, phi, ta), 1.0)
    m0[..., 1] = k2 - p.start                         # as the scalar start test
    g0 = -m0[:, 7]
    sb = np.where(g0 > 0.0, -1.0, 1.0)
    hit0 = ~(m0[:, :-1] > np.array(_START_SLACK[:-1]))
    start = np.where(hit0.any(axis=1), hit0.argmax(axis=1), _NO_START)
    event = np.where(start < _NO_START, _EVENT_CODES[start], EVENT_EQUILIBRIUM)
    direction = np.zeros(t1.size, dtype=np.int8)
    scalar = (g0 != 0.0) & _SCALAR_STARTS[np.minimum(start, _NO_START - 1)] & (start < _NO_START)
    moving = (g0 != 0.0) & (start == _NO_START)
    # The span to the fingertip, cut at the theta1 limit.
    with np.errstate(invalid='ignore', divide='ignore'):
        cos_b = (dc * dc + l1 * l1 - p.l2 * p.l2 - rad * rad) / (2 * dc * l1)
    end = np.where(dc > 0.0, sb * np.arccos(np.clip(np.nan_to_num(cos_b, nan=1.0), -1, 1)), 0)
    cut = phi - np.where(sb > 0.0, p.t1min, p.t1max)
    cuts = (sb * (cut - beta0) > 0.0) & (sb * (cut - end) < 0.0)
    end = np.where(cuts, cut, end)
    idx = np.flatnonzero(moving)
    if idx.size:
        betas = beta0[idx, None] + (end - beta0)[idx, None] * _UNIT[None, :]
        with np.errstate(invalid='ignore', divide='ignore'):
            m = p.margins(betas, (dc[idx, None], rad, phi[idx, None], ta), sb[idx, None])
        reached = np.asarray(~(m[:, 1:] > 0.0))           # (n, SAMPLES - 1, 8)
        any_row = np.asarray(reached.any(axis=2))
        k = any_row.argmax(axis=1)
        stopped = any_row[np.arange(idx.size), k]
        crossed = reached[np.arange(idx.size), k]         # (n, 8)
        single = crossed.sum(axis=1) == 1
        last = np.where(cuts[idx], EVENT_LIMIT, EVENT_EXIT)
        event[idx] = np.where(stopped, _EVENT_CODES[crossed.argmax(axis=1)], last)
        scalar[idx] |= stopped & ~single
        direction[idx] = _end_direction(p, dc[idx], rad, end[idx], sb[idx])
    for i in np.flatnonzero(scalar).tolist():
        e, *_, d = p.march(float(t1[i]), float(k2[i]), float(t2[i]), ta, radius)
        event[i], direction[i] = e, d
    return event, direction


def _end_direction(p: PreparedPlanar, dc: FloatArray, rad: float, end: FloatArray,
                   sb: FloatArray) -> NDArray[np.int8]:
    """Sign of d theta2/dt at the end of the span, as :meth:`PreparedPlanar._finish`."""
    def theta2(beta: FloatArray) -> FloatArray:
        wx, wy = dc * np.cos(beta) - p.l1, dc * np.sin(beta)
        if rad == 0.0:
            return np.arctan2(wy, wx)
        q = wx * wx + wy * wy - rad * rad
        k2 = np.sign(q) * np.sqrt(np.abs(q))
        return np.arctan2(wy, wx) - np.arctan2(rad, np.maximum(k2, 0.0))

    return np.where(theta2(end) - theta2(end - sb * 1e-7) > 0.0, 1, -1).astype(np.int8)
