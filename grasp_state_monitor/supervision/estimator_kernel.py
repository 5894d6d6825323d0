"""The estimator's compiled steps: a pad frame to its contact, a fit on a curve's table.

A finger read from its actuator angle and a tactile pad
(:mod:`~grasp_state_monitor.supervision.estimator`) runs two steps on every sample: the
pad's frame to its contact (:func:`~grasp_state_monitor.supervision.tactile.pad_contact`)
and the observer's fit on the contact trajectory (:meth:`~grasp_state_monitor.supervision.
curves.Curve.fit`). Both are written here once more in numba (``njit``, ``cache=True``,
``error_model='numpy'``, ``nogil=True``, no fast-math: IEEE arithmetic in the order of the
Python code, so the same floats), each one call with plain numbers and a float64 array in
and a tuple of floats out, no Python object per frame. The Python versions stay the
reference that the tests hold these to, value for value.

The configuration's part is packed once (:func:`pad_params`, :func:`curve_table`: read-only
C-contiguous float64 arrays), so that a frame passes its taxels and a flag, a fit its
numbers. numba is imported on the first call (:mod:`~grasp_state_monitor.core.march.
loading`). :data:`EXPORTS` gives each function that Python calls its one numba signature
(the ahead-of-time build); the callers pass exactly those types.

Units: m, rad, N (a taxel count is ``force_scale`` N).
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import Any

from grasp_state_monitor.core.march.loading import Kernel
import numpy as np
from numpy.typing import NDArray

#: numba on demand: the functions below become numba's dispatchers on the first call of any.
njit = Kernel(globals()).njit

__all__ = ['EXPORTS', 'PAD_OK', 'PAD_SATURATED', 'PAD_TWO_CONTACTS', 'PAIR_STEPS', 'S_FIELDS',
           'contact_step', 'curve_fit', 'curve_table', 'pad_frame', 'pad_params',
           'sigma_states', 'warm_up']

#: The functions that Python calls, with numba's type of their result and the kinds of their
#: arguments (:func:`~grasp_state_monitor.core.march.aot.numba_signature`): what the
#: ahead-of-time extension exports.
EXPORTS: dict[str, tuple[str, str]] = {
    'pad_frame': ('UniTuple(float64, 6)', 'i8[:] i8 b1 f8[:] b1'),
    'curve_fit': ('UniTuple(float64, 10)', 'f8[:,:] i8 f8 f8 f8 f8'),
    'sigma_states': ('UniTuple(int64, 2)', 'f8 f8 f8 f8 f8 f8 f8[:] f8[:,:]! f8[:,:]!'),
    'contact_step': ('UniTuple(float64, 16)', 'f8[:,:] i8' + ' f8' * 12),
}

#: :func:`pad_frame`'s status: a contact (or none), a saturated taxel, two separated blobs.
PAD_OK, PAD_SATURATED, PAD_TWO_CONTACTS = 0.0, 1.0, 2.0
#: Positions in :func:`pad_params`'s array (the rows' centres follow).
(P_COLUMNS, P_SCALE, P_ON, P_OFF, P_SATURATION, P_FLOOR, P_SIGMA, P_PITCH,
 P_SPREAD) = range(9)
PARAMS = 9
#: Bisection steps of a pad's location from two rows (``tactile.pair_location``, and
#: :func:`_pair_offset` here): a row's width over 2^32, about 1e-12 m.
PAIR_STEPS = 32
#: Rows of :func:`curve_table`'s array.
C_TA, C_T1, C_T2, C_K2, C_MARGIN = range(5)
#: Positions in :func:`sigma_states`'s ``bounds``.
S_FIELDS = ('theta1_min', 'theta1_max', 'theta2_min', 'theta2_max', 'l2', 'k1', 'torque',
            'spread', 'weight')
(S_T1MIN, S_T1MAX, S_T2MIN, S_T2MAX, S_L2, S_K1, S_TORQUE, S_SPREAD, S_WEIGHT) = range(9)


def pad_params(rows: tuple[float, ...], columns: int, force_scale: float, threshold_on: float,
               threshold_off: float, saturation: int, blob_floor: float,
               interpolation_sigma: float, pitch: float, spread: float
               ) -> NDArray[np.float64]:
    """Return a pad's geometry as :func:`pad_frame` reads it (read-only float64; m, N)."""
    out = np.array([columns, force_scale, threshold_on, threshold_off, saturation, blob_floor,
                    interpolation_sigma, pitch, spread, *rows], dtype=np.float64)
    out.setflags(write=False)
    return out


def curve_table(columns: Sequence[Sequence[float] | NDArray[np.float64]]
                ) -> NDArray[np.float64]:
    """Return a curve's table (theta_a, theta1, theta2, k2, margin per sample; rad, m).

    Read-only, C-contiguous, one row per quantity, as :func:`curve_fit` reads it.
    """
    out = np.ascontiguousarray(np.array(columns, dtype=np.float64))
    out.setflags(write=False)
    return out


@njit(cache=True, error_model='numpy', nogil=True)
def _py_max(a: float, b: float) -> float:  # pragma: no cover
    """Python's ``max(a, b)`` of two floats: b only if b > a (NaN as Python has it)."""
    return b if b > a else a


@njit(cache=True, error_model='numpy', nogil=True)
def _py_min(a: float, b: float) -> float:  # pragma: no cover
    """Python's ``min(a, b)`` of two floats: b only if b < a."""
    return b if b < a else a


@njit(cache=True, error_model='numpy', nogil=True)
def _normal_cdf(z: float) -> float:  # pragma: no cover
    """``tactile._normal_cdf``."""
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


@njit(cache=True, error_model='numpy', nogil=True)
def _pair_ratio(u: float, half: float, spread: float) -> float:  # pragma: no cover
    """``tactile._pair_ratio``, step for step."""
    at = _normal_cdf(-u / spread)
    near = at - _normal_cdf((-2.0 * half - u) / spread)
    if not near > 0.0:
        return math.inf
    return (_normal_cdf((2.0 * half - u) / spread) - at) / near


@njit(cache=True, error_model='numpy', nogil=True)
def _pair_offset(ratio: float, half: float, spread: float) -> float:  # pragma: no cover
    """``tactile._pair_offset``, step for step."""
    lo = 0.0
    hi = 2.0 * half
    if not _pair_ratio(hi, half, spread) > ratio:
        return hi
    for _ in range(PAIR_STEPS):
        mid = 0.5 * (lo + hi)
        if _pair_ratio(mid, half, spread) < ratio:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True, error_model='numpy', nogil=True)
def _pair_location(peak: float, near: float, peak_force: float, near_force: float,
                   spread: float) -> float:  # pragma: no cover
    """``tactile.pair_location``, step for step."""
    half = 0.5 * abs(peak - near)
    toward = 1.0 if peak > near else -1.0
    return near + toward * (half + _pair_offset(peak_force / near_force, half, spread))


@njit(cache=True, error_model='numpy', nogil=True)
def _end_row_location(end: float, near: float, params: Any
                      ) -> tuple[float, float]:  # pragma: no cover
    """``tactile.end_row_location``, step for step."""
    half = 0.5 * abs(end - near)
    toward = 1.0 if end > near else -1.0
    floor = params[P_FLOOR]
    offset = (_pair_offset(1.0 / floor, half, params[P_SPREAD]) if floor > 0.0
              else 2.0 * half)
    width = 2.0 * half - offset
    return (near + toward * (half + offset + 0.5 * width),
            _py_max(width / math.sqrt(12.0), params[P_SIGMA]))


@njit(cache=True, error_model='numpy', nogil=True)
def _location(profile: Any, floor: float, peak: int, lit_count: int,
              params: Any) -> tuple[float, float]:  # pragma: no cover
    """Location (m) and deviation (m) of one blob: ``tactile._location``, step for step."""
    nrows = profile.size
    base = PARAMS
    end = nrows - 1
    if lit_count == 1:
        if (peak == 0 or peak == end) and end > 0:
            near = 1 if peak == 0 else end - 1
            return _end_row_location(params[base + peak], params[base + near], params)
        return params[base + peak], params[P_PITCH] / math.sqrt(12.0)
    below = peak > 0 and profile[peak - 1] > floor
    above = peak < end and profile[peak + 1] > floor
    if below and above:
        lo = math.log(profile[peak - 1])
        mid = math.log(profile[peak])
        hi = math.log(profile[peak + 1])
        curvature = lo - 2.0 * mid + hi
        if curvature < 0.0:
            shift = _py_min(_py_max(0.5 * (lo - hi) / curvature, -0.5), 0.5)
            here = params[base + peak]
            if shift >= 0.0:
                return here + shift * (params[base + peak + 1] - here), params[P_SIGMA]
            return here + shift * (here - params[base + peak - 1]), params[P_SIGMA]
    elif below or above:
        near = peak - 1 if below else peak + 1
        return (_pair_location(params[base + peak], params[base + near], profile[peak],
                               profile[near], params[P_SPREAD]), params[P_SIGMA])
    num = 0.0
    den = 0.0
    for r in range(nrows):
        w = profile[r] if profile[r] > floor else 0.0
        num += w * params[base + r]
        den += w
    return num / den, params[P_SIGMA]


@njit(cache=True, error_model='numpy', nogil=True)
def _count(words: Any, i: int, big_endian: bool) -> int:  # pragma: no cover
    """Return the i-th unsigned 16-bit count of a frame's bytes, in its byte order.

    ``words``: the bytes read as little-endian 64-bit words (four counts a word).
    """
    v = (words[i >> 2] >> (16 * (i & 3))) & 0xFFFF
    return ((v & 0xFF) << 8) | (v >> 8) if big_endian else v


@njit(cache=True, error_model='numpy', nogil=True)
def pad_frame(words: Any, size: int, big_endian: bool, params: Any, was_present: bool
              ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
    """One frame's contact: ``tactile.pad_contact`` on a checked frame's bytes, in one call.

    ``words``: the frame's bytes (its ``size`` row-major uint16 counts, big-endian if
    ``big_endian``) read as little-endian int64 words, zero-padded to a whole word.
    Returns ``(status, present, x (m), force (N), sigma (m), detail)``: status
    :data:`PAD_OK` (present 1 or 0; x, sigma NaN without a contact),
    :data:`PAD_SATURATED` (detail: the row-major index of the first largest count) or
    :data:`PAD_TWO_CONTACTS` (detail: the lit rows, bit i for row i).
    """
    nan = math.nan
    columns = int(params[P_COLUMNS])
    nrows = size // columns
    top_count = 0
    top_index = 0
    for i in range(size):
        count = _count(words, i, big_endian)
        if count > top_count:
            top_count, top_index = count, i
    if top_count >= params[P_SATURATION]:
        return PAD_SATURATED, 0.0, nan, nan, nan, float(top_index)
    scale = params[P_SCALE]
    profile = np.empty(nrows)
    force = 0.0
    for r in range(nrows):
        total = 0
        for c in range(columns):
            total += _count(words, r * columns + c, big_endian)
        profile[r] = scale * float(total)
        force += profile[r]
    threshold = params[P_OFF] if was_present else params[P_ON]
    if not force >= threshold:
        return PAD_OK, 0.0, nan, force, nan, 0.0
    peak = 0
    for r in range(1, nrows):
        if profile[r] > profile[peak]:
            peak = r
    floor = params[P_FLOOR] * profile[peak]
    first, last, lit_count, mask = -1, -1, 0, 0
    for r in range(nrows):
        if profile[r] > floor:
            if first < 0:
                first = r
            last, lit_count, mask = r, lit_count + 1, mask | (1 << r)
    if last - first + 1 != lit_count:
        return PAD_TWO_CONTACTS, 0.0, nan, force, nan, float(mask)
    x, sigma = _location(profile, floor, peak, lit_count, params)
    return PAD_OK, 1.0, x, force, sigma, 0.0


@njit(cache=True, error_model='numpy', nogil=True)
def _cost(table: Any, i: int, theta_a: float, wa: float, x: float, wx: float,
          located: bool) -> float:  # pragma: no cover
    """Squared normalised misfit of sample i: theta_a's, and the location's if located."""
    da = (table[C_TA, i] - theta_a) * wa
    if not located:
        return da * da + 0.0
    dx = (table[C_K2, i] - x) * wx
    return da * da + dx * dx


@njit(cache=True, error_model='numpy', nogil=True)
def curve_fit(table: Any, start: int, theta_a: float, sigma_a: float, x: float,
              sigma_x: float) -> tuple[float, float, float, float, float, float, float,
                                       float, float, float]:  # pragma: no cover
    """``Curve.fit`` on a curve's table from sample ``start``, in one call.

    Returns ``(theta1, theta2, k2, misfit, sigma_theta1, sigma_theta2, sigma_k2, edge,
    margin, index)`` (rad, m; edge 1 or 0, index the sample the walk ended on).
    """
    n = table.shape[1]
    wa = 1.0 / sigma_a
    located = x == x
    wx = 1.0 / sigma_x if located else 0.0
    i = start
    here = _cost(table, i, theta_a, wa, x, wx, located)
    while i > 0:
        c = _cost(table, i - 1, theta_a, wa, x, wx, located)
        if not c < here:
            break
        i, here = i - 1, c
    while i < n - 1:
        c = _cost(table, i + 1, theta_a, wa, x, wx, located)
        if not c < here:
            break
        i, here = i + 1, c
    if n < 3:
        return (table[C_T1, i], table[C_T2, i], table[C_K2, i], here, 0.0, 0.0, 0.0, 1.0,
                table[C_MARGIN, i], float(i))
    j = min(max(i, 1), n - 2)
    c0 = _cost(table, j - 1, theta_a, wa, x, wx, located)
    c2 = _cost(table, j + 1, theta_a, wa, x, wx, located)
    c1 = here if j == i else _cost(table, j, theta_a, wa, x, wx, located)
    curvature = c0 - 2.0 * c1 + c2
    u = _py_min(_py_max(0.5 * (c0 - c2) / curvature, -1.0), 1.0) if curvature > 0.0 else 0.0
    spread = math.sqrt(2.0 / curvature) if curvature > 0.0 else float(n)
    lo, hi = (j - 1, j) if u < 0.0 else (j, j + 1)
    w = u + 1.0 if u < 0.0 else u
    misfit = c1 - 0.25 * (c0 - c2) * u if curvature > 0.0 else here
    out = np.empty(5)
    for row in range(5):
        out[row] = table[row, lo] + w * (table[row, hi] - table[row, lo])
    return (out[C_T1], out[C_T2], out[C_K2], _py_max(misfit, 0.0),
            0.5 * abs(table[C_T1, j + 1] - table[C_T1, j - 1]) * spread,
            0.5 * abs(table[C_T2, j + 1] - table[C_T2, j - 1]) * spread,
            0.5 * abs(table[C_K2, j + 1] - table[C_K2, j - 1]) * spread,
            1.0 if i == 0 or i == n - 1 else 0.0, out[C_MARGIN], float(i))


@njit(cache=True, error_model='numpy', nogil=True)
def contact_step(table: Any, start: int, theta_a: float, sigma_a: float, x: float,
                 sigma_x: float, spread_at: float, spread1: float, spread2: float,
                 spread_k2: float, model_var: float, gate: float, l2: float,
                 repropagate: float) -> tuple[float, ...]:  # pragma: no cover
    """Step the observer on a contact trajectory: the fit, its deviations, the residual.

    ``JointObserver._in_contact_reference`` from the fit to the deviations, in one call:
    :func:`curve_fit`'s ten values, then ``(sigma_theta1, sigma_theta2, sigma_k2,
    residual, moving, fresh)``. ``spread1``, ``spread2``, ``spread_k2`` are the perturbed
    trajectories' variances (rad^2, rad^2, m^2) propagated at theta1 = ``spread_at``;
    ``fresh`` is 0 when the fit lies ``repropagate`` (rad) or more from it (the deviations
    are then those of the old spread: propagate it anew and call again).
    """
    t1, t2, k2, misfit, d1, d2, dk, edge, margin, index = curve_fit(
        table, start, theta_a, sigma_a, x, sigma_x)
    fresh = 1.0 if abs(t1 - spread_at) < repropagate else 0.0
    v1 = d1 * d1 + model_var + spread1
    v2 = d2 * d2 + model_var + spread2
    vk = dk * dk + spread_k2
    residual = math.sqrt(misfit)
    moving = 0.0
    if residual > gate:
        gap = abs(x - k2)
        turn = (gap / l2) ** 2
        v1, v2, vk = v1 + turn, v2 + turn, vk + gap * gap
        moving = 1.0
    return (t1, t2, k2, misfit, d1, d2, dk, edge, margin, index, math.sqrt(v1),
            math.sqrt(v2), math.sqrt(vk), residual, moving, fresh)


@njit(cache=True, error_model='numpy', nogil=True)
def sigma_states(theta1: float, theta2: float, k2: float, sigma1: float, sigma2: float,
                 sigma_k2: float, bounds: Any, points: Any,
                 march: Any) -> tuple[int, int]:  # pragma: no cover
    """Make the off-centre sigma points of a state, and the march's inputs on the pad.

    ``estimated_loss.sigma_points`` and the clamping of the monitor's prediction of them in
    one call: for each coordinate with a positive deviation, in order, the state moved by
    + and - ``bounds[S_SPREAD]`` deviations, each of weight ``bounds[S_WEIGHT]``.
    ``bounds`` (:data:`S_FIELDS`) also holds theta1's and theta2's ranges (rad), l2 (m), k1
    (m, NaN: none) and Ta (N m). Writes each point's weight and whether its contact lies
    on the pad (k2 in (0, l2]) into ``points`` (rows 0, 1), and the march's columns of the
    points on the pad (k1, k2, theta1 and theta2 within their ranges, Ta) into ``march``
    (rows 0-4). Returns (points, points on the pad).
    """
    spread, weight = bounds[S_SPREAD], bounds[S_WEIGHT]
    n = 0
    m = 0
    for i in range(3):
        d = sigma1 if i == 0 else (sigma2 if i == 1 else sigma_k2)
        if not d > 0.0:
            continue
        for sign in (1.0, -1.0):
            t1, t2, x = theta1, theta2, k2
            if i == 0:
                t1 += sign * spread * d
            elif i == 1:
                t2 += sign * spread * d
            else:
                x += sign * spread * d
            on = 0.0 < x <= bounds[S_L2]
            points[0, n] = weight
            points[1, n] = 1.0 if on else 0.0
            n += 1
            if on:
                march[0, m] = bounds[S_K1]
                march[1, m] = x
                march[2, m] = _py_min(_py_max(t1, bounds[S_T1MIN]), bounds[S_T1MAX])
                march[3, m] = _py_min(_py_max(t2, bounds[S_T2MIN]), bounds[S_T2MAX])
                march[4, m] = bounds[S_TORQUE]
                m += 1
    return n, m


def warm_up() -> None:
    """Load (or compile) the functions before the first sample: each called once.

    With the types of its signature in :data:`EXPORTS` (about 20 ms from numba's cache; the
    first process after an install compiles, a few seconds). The monitor's model build
    calls it for a finger read from its actuator and pad, before any sample arrives.
    """
    params = pad_params((0.01, 0.02), 1, 1e-3, 0.2, 0.1, 65535, 0.05, 3e-4, 0.01, 0.002)
    pad_frame(np.frombuffer(bytes(8), dtype='<i8'), 2, False, params, False)
    table = curve_table([[0.0, 1.0, 2.0]] * 5)
    curve_fit(table, 1, 0.5, 1e-3, math.nan, 1.0)
    contact_step(table, 1, 0.5, 1e-3, 1.0, 1e-3, math.nan, 0.0, 0.0, 0.0, 1e-6, 3.0, 0.05,
                 2e-3)
    sigma_states(0.5, 0.1, 0.02, 1e-3, 1e-3, 1e-4, np.zeros(len(S_FIELDS)),
                 np.zeros((2, 6)), np.zeros((5, 6)))
