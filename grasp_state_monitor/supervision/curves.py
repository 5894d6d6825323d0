"""The one-parameter curves on which an under-sensed finger moves, as look-up tables.

A finger whose actuator angle theta_a alone is measured has two joints: one more equation
fixes them, and each mode of the finger gives one. Along each, the state is a function of
theta_a, tabulated once and then read in scalar arithmetic (a few microseconds):

* :func:`precontact_curve`, before contact: the mode that holds the finger rigid while it
  closes in free space, a transmission stop (the 2F-85's coupler on its stop: the spring
  keeps it there), or a joint limit that a spring's preload holds (a tendon finger's distal
  joint on its extension limit). theta1 and theta2 are then functions of theta_a.
* :func:`contact_curve`, after the first contact: the object is fixed (the paper's sliding
  analysis), so the pad point under the contact (for a cylinder, the object's centre at its
  radius) stays fixed in the palm and the finger moves along the contact trajectory through
  it (paper eq. 14 for a point, eq. 16-17 for a circle; :meth:`PlanarFinger.trajectory`),
  on which theta_a fixes the place: theta1, theta2 and the contact location k2 follow.

:class:`Curve` holds a table ``theta_a -> (theta1, theta2, k2)`` over a contiguous stretch
of reachable states and reads it near the last place read (so that a curve on which
theta_a turns back is followed continuously). PlanarFinger names used: ``theta_a``,
``reachable``, ``trajectory``, ``trajectory_state``, ``stop_margin``, ``input_margin``,
``transmission`` (its coupler angle and stop), the joint ranges. Units: rad, m.
"""

from __future__ import annotations

from bisect import bisect_right
import functools
import math
from typing import Any, NamedTuple

from grasp_state_monitor.core.model.planar import CrankTransmission, PlanarFinger
from grasp_state_monitor.supervision import estimator_kernel as kernel
import numpy as np
from numpy.typing import NDArray

__all__ = ['PRECONTACT_MODES', 'SAMPLES', 'Curve', 'Fit', 'contact_curve', 'contact_curves',
           'level_theta2', 'precontact_curve', 'precontact_theta2', 'solve_theta2']

FloatArray = NDArray[np.float64]

#: How a finger is held rigid before contact: its coupler on the transmission's upper stop,
#: or its distal joint on its lower or upper limit.
PRECONTACT_MODES = ('coupler_stop', 'theta2_min', 'theta2_max')
#: Samples of a curve's table over the proximal joint range.
SAMPLES = 1201
#: Bisection steps of the pre-contact theta2 (the joint range over 2^48: far below 1e-9 rad).
_BISECTIONS = 48
#: theta2 samples on which the pre-contact mode's crossing is bracketed first.
_SCAN = 65


def precontact_theta2(finger: PlanarFinger, precontact: str,
                      theta1: FloatArray) -> FloatArray:
    """theta2 (rad) of the pre-contact mode at each theta1 (rad); NaN where it cannot hold.

    ``coupler_stop``: the coupler angle at the transmission's ``stop_max``, solved by
    bisection over the distal joint range (NaN where the stop is not met inside it).

    Raises:
        ValueError: for an unknown mode, or a coupler stop on a finger without one.
    """
    if precontact == 'theta2_min':
        return np.full_like(theta1, finger.theta2_min)
    if precontact == 'theta2_max':
        return np.full_like(theta1, finger.theta2_max)
    tr = finger.transmission
    if precontact != 'coupler_stop':
        raise ValueError(f"precontact: must be one of {', '.join(PRECONTACT_MODES)} "
                         f'(got {precontact!r})')
    if not isinstance(tr, CrankTransmission) or not math.isfinite(tr.stop_max):
        raise ValueError('precontact: coupler_stop needs a crank transmission with stop_max')

    def gap(t2: FloatArray) -> FloatArray:
        return np.asarray(tr.coupler_angle(theta1, t2), dtype=float) - tr.stop_max

    return solve_theta2(finger, theta1, gap)


def level_theta2(finger: PlanarFinger, theta1: FloatArray, theta_a: float) -> FloatArray:
    """theta2 (rad) at each theta1 (rad) where the input angle is ``theta_a`` (rad), or NaN.

    The level set of the measured actuator angle: the states a flexed finger may be in.
    """
    def gap(t2: FloatArray) -> FloatArray:
        return np.asarray(finger.theta_a(theta1, t2), dtype=float) - theta_a

    return solve_theta2(finger, theta1, gap)


def solve_theta2(finger: PlanarFinger, theta1: FloatArray, gap: Any) -> FloatArray:
    """theta2 (rad) of the first root of ``gap(theta2)`` over the distal range, per theta1.

    Bracketed on a scan (:func:`_bracket`), then bisected; NaN where there is no root.
    """
    lo, hi, ok = _bracket(gap, theta1, finger.theta2_min, finger.theta2_max)
    glo = gap(lo)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        gm = gap(mid)
        same = np.sign(gm) == np.sign(glo)
        lo, glo = np.where(same, mid, lo), np.where(same, gm, glo)
        hi = np.where(same, hi, mid)
    return np.where(ok, 0.5 * (lo + hi), np.nan)


def _bracket(gap: Any, theta1: FloatArray, low: float, high: float
             ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Bracket the first sign change of ``gap(theta2)`` over [low, high] at each theta1.

    Scanned on :data:`_SCAN` theta2 samples (the chain may not assemble at either end).
    Returns ``(lo, hi, found)``.
    """
    grid = np.linspace(low, high, _SCAN)
    values = np.stack([gap(np.full_like(theta1, g)) for g in grid], axis=1)
    with np.errstate(invalid='ignore'):
        change = (np.isfinite(values[:, :-1]) & np.isfinite(values[:, 1:])
                  & (np.sign(values[:, :-1]) != np.sign(values[:, 1:])))
    found = change.any(axis=1)
    first = np.argmax(change, axis=1)
    return grid[first], grid[first + 1], found


class Fit(NamedTuple):
    """The state on a curve that best fits the measurements (:meth:`Curve.fit`).

    Attributes:
        theta1: Proximal angle (rad).
        theta2: Distal angle (rad).
        k2: Contact location (m).
        misfit: Squared normalised misfit of the measurements at the fit (chi-square, one
            degree of freedom with both measurements).
        sigma: One-sigma deviations of (theta1, theta2, k2) along the curve (rad, rad, m).
        edge: Whether the fit lies at an end of the curve's stretch (a limit, or the pad's
            end).
        margin: Distance (rad) of the fit to the nearer of the transmission's stops and the
            input's travel limits (``inf`` on a curve built without them).
    """

    theta1: float
    theta2: float
    k2: float
    misfit: float
    sigma: tuple[float, float, float]
    edge: bool
    margin: float = math.inf


class _Row:
    """A row of a curve's table as a list, made on its first read and kept on the curve."""

    def __init__(self, row: int) -> None:
        self.row = row
        self.name = ''

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, curve: Any, owner: type | None = None) -> list[float]:
        values: list[float] = curve.table[self.row].tolist()
        curve.__dict__[self.name] = values     # the curve's own attribute from now on
        return values


class Curve:
    """A table ``theta_a -> (theta1, theta2, k2)`` along one mode's curve, read locally.

    Args:
        theta_a: Input angle at each sample (rad), NaN where the chain does not assemble.
        theta1: Proximal angle at each sample (rad).
        theta2: Distal angle at each sample (rad).
        k2: Contact location at each sample (m); NaN before contact.
        start: Index of the sample to read first (the curve's stretch is the run of finite,
            reachable samples around it).
        usable: Which samples are reachable.
        margin: Distance (rad) of each sample to the nearer stop or travel limit (None:
            ``inf``), tabulated so that a fit reads it without a call into the model.

    Attributes:
        table: The stretch's samples (read-only, C-contiguous): theta_a, theta1, theta2,
            k2 and the margin, one row each (rad, m), as the compiled fit reads them.
        index: The sample the next fit walks from (the last one fitted).
    """

    def __init__(self, theta_a: FloatArray, theta1: FloatArray, theta2: FloatArray,
                 k2: FloatArray, start: int, usable: NDArray[np.bool_],
                 margin: FloatArray | None = None) -> None:
        good = usable & np.isfinite(theta_a)
        if not good[start]:
            near = np.nonzero(good)[0]
            if near.size == 0:
                raise ValueError('no reachable state on the curve')
            start = int(near[np.argmin(np.abs(near - start))])
        # The run of good samples around start: between the bad ones on either side.
        bad = np.flatnonzero(~good)
        j = int(np.searchsorted(bad, start))
        lo = int(bad[j - 1]) + 1 if j > 0 else 0
        hi = int(bad[j]) - 1 if j < bad.size else good.size - 1
        part = slice(lo, hi + 1)
        self.table = kernel.curve_table([
            theta_a[part], theta1[part], theta2[part], k2[part],
            margin[part] if margin is not None else np.full(hi + 1 - lo, math.inf)])
        self.index = start - lo
        self.size = int(self.table.shape[1])

    # The samples as lists, for the scalar reads in Python (made on the first read: a
    # contact trajectory that only the compiled fit reads never needs them).
    _ta = _Row(kernel.C_TA)
    _t1 = _Row(kernel.C_T1)
    _t2 = _Row(kernel.C_T2)
    _k2 = _Row(kernel.C_K2)
    _margin = _Row(kernel.C_MARGIN)

    @functools.cached_property
    def _zeros(self) -> list[float]:
        return [0.0] * self.size

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest theta_a (rad) on the curve's stretch."""
        return min(self._ta), max(self._ta)

    def read(self, theta_a: float) -> tuple[float, float, float]:
        """Interpolated state ``(theta1, theta2, excess)`` at ``theta_a`` (rad).

        For a curve whose theta_a rises with the samples (a pre-contact mode). ``excess``
        is how far (rad) theta_a lies beyond the curve's ends (0 inside; the state is then
        held at the end).
        """
        ta = self._ta
        n = self.size
        if n == 1 or theta_a <= ta[0]:
            return self._t1[0], self._t2[0], theta_a - ta[0] if n > 1 else 0.0
        if theta_a >= ta[-1]:
            return self._t1[-1], self._t2[-1], theta_a - ta[-1]
        i = bisect_right(ta, theta_a) - 1
        a, b = ta[i], ta[i + 1]
        u = (theta_a - a) / (b - a) if b > a else 0.0
        return (self._t1[i] + u * (self._t1[i + 1] - self._t1[i]),
                self._t2[i] + u * (self._t2[i + 1] - self._t2[i]), 0.0)

    def fit(self, theta_a: float, sigma_a: float, x: float, sigma_x: float) -> Fit:
        """Return :meth:`fit_reference`'s fit, in one compiled call.

        :func:`~grasp_state_monitor.supervision.estimator_kernel.curve_fit` on the curve's
        table: the same fit, value for value, and the same place to walk on from.
        """
        t1, t2, k2, misfit, s1, s2, sk, edge, margin, i = kernel.curve_fit(
            self.table, self.index, theta_a, sigma_a, x, sigma_x)
        self.index = int(i)
        return Fit(t1, t2, k2, misfit, (s1, s2, sk), edge > 0.0, margin)

    def fit_reference(self, theta_a: float, sigma_a: float, x: float, sigma_x: float) -> Fit:
        """Return the state on the curve that best fits theta_a (rad) and the pad's x (m).

        Least squares of the two measurements, with deviations ``sigma_a`` (rad) and
        ``sigma_x`` (m) (x NaN: theta_a alone), over the curve's one parameter: found by
        walking downhill from the last place fitted (so that the fit follows the curve
        continuously), refined by a parabola through the three samples around the least
        misfit, whose curvature gives the fit's deviation along the curve. The squared
        normalised misfits are written out in scalar arithmetic (a fit is a hot path).
        """
        n = self.size
        ta, wa = self._ta, 1.0 / sigma_a
        if x != x:   # theta_a alone: the location's term is 0 (zeros at weight 0)
            k2, x, wx = self._zeros, 0.0, 0.0
        else:
            k2, wx = self._k2, 1.0 / sigma_x
        i = self.index
        da, dx = (ta[i] - theta_a) * wa, (k2[i] - x) * wx
        here = da * da + dx * dx
        while i > 0:
            da, dx = (ta[i - 1] - theta_a) * wa, (k2[i - 1] - x) * wx
            c = da * da + dx * dx
            if not c < here:
                break
            i, here = i - 1, c
        while i < n - 1:
            da, dx = (ta[i + 1] - theta_a) * wa, (k2[i + 1] - x) * wx
            c = da * da + dx * dx
            if not c < here:
                break
            i, here = i + 1, c
        self.index = i
        if n < 3:
            return Fit(self._t1[i], self._t2[i], self._k2[i], here, (0.0, 0.0, 0.0), True,
                       self._margin[i])
        j = min(max(i, 1), n - 2)
        da, dx = (ta[j - 1] - theta_a) * wa, (k2[j - 1] - x) * wx
        c0 = da * da + dx * dx
        da, dx = (ta[j + 1] - theta_a) * wa, (k2[j + 1] - x) * wx
        c2 = da * da + dx * dx
        if j == i:
            c1 = here
        else:
            da, dx = (ta[j] - theta_a) * wa, (k2[j] - x) * wx
            c1 = da * da + dx * dx
        return self._refined(i, j, (c0, c1, c2), here)

    def _refined(self, i: int, j: int, costs: tuple[float, float, float], here: float) -> Fit:
        """Return the fit at the vertex of the parabola through samples j - 1, j, j + 1's costs."""
        c0, c1, c2 = costs
        n = self.size
        curvature = c0 - 2.0 * c1 + c2
        u = min(max(0.5 * (c0 - c2) / curvature, -1.0), 1.0) if curvature > 0.0 else 0.0
        spread = math.sqrt(2.0 / curvature) if curvature > 0.0 else float(n)
        lo, hi = (j - 1, j) if u < 0.0 else (j, j + 1)
        w = u + 1.0 if u < 0.0 else u
        t1, t2, k2, margin = self._t1, self._t2, self._k2, self._margin
        misfit = c1 - 0.25 * (c0 - c2) * u if curvature > 0.0 else here
        return Fit(t1[lo] + w * (t1[hi] - t1[lo]), t2[lo] + w * (t2[hi] - t2[lo]),
                   k2[lo] + w * (k2[hi] - k2[lo]), max(misfit, 0.0),
                   (0.5 * abs(t1[j + 1] - t1[j - 1]) * spread,
                    0.5 * abs(t2[j + 1] - t2[j - 1]) * spread,
                    0.5 * abs(k2[j + 1] - k2[j - 1]) * spread),
                   i in (0, n - 1), margin[lo] + w * (margin[hi] - margin[lo]))


def precontact_curve(finger: PlanarFinger, precontact: str, samples: int = SAMPLES) -> Curve:
    """Return the pre-contact mode's curve over the proximal joint range (see the module).

    Its k2 is NaN (no contact). Read from the middle of the range first.
    """
    t1 = np.linspace(finger.theta1_min, finger.theta1_max, samples)
    t2 = precontact_theta2(finger, precontact, t1)
    with np.errstate(invalid='ignore'):
        ta = np.asarray(finger.theta_a(t1, t2), dtype=float)
        usable = np.isfinite(t2) & np.isfinite(ta)
    return _sorted_curve(ta, t1, t2, usable)


def _sorted_curve(ta: FloatArray, t1: FloatArray, t2: FloatArray,
                  usable: NDArray[np.bool_]) -> Curve:
    """Return a curve whose theta_a rises with the samples (a pre-contact mode)."""
    order = np.argsort(np.where(usable, ta, np.inf), kind='stable')
    keep = order[usable[order]]
    ta, t1, t2 = ta[keep], t1[keep], t2[keep]
    return Curve(ta, t1, t2, np.full_like(ta, np.nan), ta.size // 2, np.ones(ta.size, bool))


def contact_curve(finger: PlanarFinger, radius: float, theta1: float, k2: float,
                  theta2: float, samples: int = SAMPLES) -> Curve:
    """Return the contact trajectory through a state (theta1, k2, theta2) (rad, m, rad).

    The object (a point, or a circle of ``radius`` m) is fixed where the state puts it; the
    trajectory is sampled over the proximal joint range (``theta1 = phi - beta``, phi
    fixed) and kept where the state is reachable and the contact lies on the pad (from
    the distal surface's start to l2). Read from the given state first.

    Raises:
        ValueError: if no reachable state lies on it.
    """
    curve = contact_curves(finger, radius, [(theta1, k2, theta2, samples)])[0]
    if curve is None:
        raise ValueError('no reachable state on the curve')
    return curve


@functools.lru_cache(maxsize=16)
def _grid(low: float, high: float, sizes: tuple[int, ...]) -> FloatArray:
    """Return the theta1 samples (rad) of trajectories of ``sizes`` samples over [low, high].

    One array (read-only), made once for a finger's range and an onset's tables.
    """
    out = np.concatenate([np.linspace(low, high, n) for n in sizes])
    out.setflags(write=False)
    return out


def contact_curves(finger: PlanarFinger, radius: float,
                   states: list[tuple[float, float, float, int]]) -> list[Curve | None]:
    """Return :func:`contact_curve` of each ``(theta1, k2, theta2, samples)``, in one pass.

    The trajectories' samples are built in one array (one construction of the chain for
    all: a contact onset's nominal and perturbed trajectories); None for a trajectory
    without a reachable state.
    """
    theta1, k2, theta2 = (np.array([st[i] for st in states], dtype=float) for i in range(3))
    sizes = [st[3] for st in states]
    dc, beta0 = finger.trajectory(k2, theta2, radius)
    phi = theta1 + np.asarray(beta0, dtype=float)
    t1 = _grid(finger.theta1_min, finger.theta1_max, tuple(sizes))
    k2s, t2s = finger.trajectory_state(np.repeat(dc, sizes), np.repeat(phi, sizes) - t1,
                                       radius)
    k2s, t2s = np.asarray(k2s, dtype=float), np.asarray(t2s, dtype=float)
    ta, input_margin, stop_margin, reachable = finger.limits(t1, t2s)
    with np.errstate(invalid='ignore'):
        usable = reachable & np.isfinite(k2s) & (k2s >= 0.0) & (k2s <= finger.l2)
    margin = np.minimum(stop_margin, input_margin)
    out: list[Curve | None] = []
    lo = 0
    for st, n in zip(states, sizes, strict=True):
        part = slice(lo, lo + n)
        lo += n
        start = int(np.argmin(np.abs(t1[part] - st[0])))
        try:
            out.append(Curve(ta[part], t1[part], t2s[part], k2s[part], start, usable[part],
                             margin[part]))
        except ValueError:
            out.append(None)
    return out
