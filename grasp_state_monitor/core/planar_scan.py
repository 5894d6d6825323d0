"""The margins of a planar slide at one point: the first samples of the fast march, in floats.

:meth:`~grasp_state_monitor.core.planar_kernel.PreparedPlanar.slide` samples the contact
trajectory at :data:`~grasp_state_monitor.core.planar_kernel.SAMPLES` points and stops at
the first interval where a margin is reached. Most slides of a crank finger stop within the
first few samples (the 2F-85: half of them within 11 of 64), where one array evaluation of
all samples (about 90 numpy calls on 64 values) costs more than evaluating the first ones
one by one. :func:`scan` walks the samples in order with the closure of :func:`sampler`:
one element of :meth:`~grasp_state_monitor.core.planar_kernel.PreparedPlanar.margins` in
Python floats, the same formulas in the same order, numpy's complex products and quotients
written out on their parts. numpy's vector loops fuse some of those products (FMA), so a
margin may differ from the array's in its last bits; the events, and the ends to the
Illinois iteration's tolerance, are the same (test/core/test_planar_scan.py). A sample that
would divide by zero, and a slide that does not stop within :data:`SCAN_SAMPLES` samples,
are left to the array evaluation.

:func:`point_margins` gives the margins that locate the event (``margins_at``,
``margin_at``) with the finger's constants bound once: the same operations, the same values.

Units: m, rad, N m.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from typing import Any, Literal, Protocol

import numpy as np

__all__ = ['SCAN_SAMPLES', 'CrankPoint', 'Hit', 'Path', 'PointMargins', 'Prepared', 'RowMargin',
           'Sampler', 'crank_point', 'point_margins', 'sampler', 'scan']

#: A trajectory at one torque: (dc (m), family radius (m), phi (rad), Ta (N m)).
Path = tuple[float, float, float, float]

#: ``crank(theta1, phi2)``: ``(theta_a, ga1, ga2, gamma)`` of a crank at one state (rad).
CrankPoint = Callable[[float, float], tuple[float, float, float, float]]
#: ``sample(beta, path, sb)``: ``(reached, margins)`` at one beta (see :func:`sampler`), or
#: None where a step divides by zero.
Sampler = Callable[[float, Path, float], tuple[bool, list[float]] | None]
#: ``(theta_a, ga1, ga2, gamma or the stop's margin)`` of the transmission at one state.
_Chain = tuple[float, float, float, float]


class Prepared(Protocol):
    """The constants of a finger these functions read: a ``PreparedPlanar`` (m, rad, N m).

    The crank's (from ``c_rot`` on) exist only for a crank transmission.
    """

    l1: float
    start: float
    ang2: float
    wrap: bool
    crank: bool
    k1s: float
    r1s: float
    k2s: float
    r2s: float
    mu: float
    off2: float
    t1min: float
    t1max: float
    t2half: float
    t2mid: float
    input_half: float
    input_mid: float
    c_rot: complex
    c: float
    psi_c: float
    ax: float
    ay: float
    a2: float
    ab: float
    half_ab: float
    branch: float
    neg_branch: float
    stop_half: float
    stop_mid: float
    crank_at: CrankPoint
    sample: Sampler

    def state(self, beta: float, path: Path) -> tuple[float, float, float, float]:
        """``(theta1, k2, theta2, phi2)`` at one position beta (rad) of the path."""

    def _table(self, th1: Any, th2: Any) -> list[Any]:
        """``[theta_a, ga1, ga2]`` of the gradient table, bilinearly."""


#: Samples (the first is the state) that :func:`scan` evaluates before it leaves the rest to
#: the array evaluation.
SCAN_SAMPLES = 64
#: ``(k, betas, margins)``: the first interval (samples k - 1, k) where a margin is reached,
#: with the positions (rad) and margins of samples ``max(k - 2, 0)..k``.
Hit = tuple[int, list[float], list[list[float]]]


def scan(p: Prepared, path: Path, sb: float, beta0: float, span: float,
         unit: list[float], srow: int) -> Hit | Literal[False] | None:
    """Find the first interval of the samples ``beta0 + span unit[i]`` where a margin is reached.

    A margin is reached where it is not > 0 (NaN, where the chain does not assemble,
    included), as in the array march; ``srow`` (the row of the start event, or -1) counts
    as not reached at the state. Returns the :data:`Hit`, False if no margin is reached on
    the first :data:`SCAN_SAMPLES` samples and they are all the samples, or None if the
    array evaluation has to decide (a sample divides by zero, or the slide goes on past
    :data:`SCAN_SAMPLES`).
    """
    sample = p.sample
    # The margins of the last three samples; the state's (None) is evaluated if needed.
    window: list[list[float] | None] = [None]
    for k in range(1, min(len(unit), SCAN_SAMPLES)):
        out = sample(beta0 + span * unit[k], path, sb)
        if out is None:
            return None
        window = [*window[-2:], out[1]]
        if out[0]:
            betas = [beta0 + span * u for u in unit[max(k - 2, 0):k + 1]]
            return _with_state(sample, k, betas, window, path, sb, srow)
    return False if len(unit) <= SCAN_SAMPLES else None


def _with_state(sample: Sampler, k: int, betas: list[float], window: list[list[float] | None],
                path: Path, sb: float, srow: int) -> Hit | None:
    """Return the :data:`Hit` at sample k (``betas`` from sample ``max(k - 2, 0)``).

    The state's margins (k <= 2) are evaluated here.
    """
    if window[0] is None:
        first = sample(betas[0], path, sb)
        if first is None:
            return None
        window[0] = first[1]
        if srow >= 0:
            first[1][srow] = math.inf
    return k, betas, window  # type: ignore[return-value]


def sampler(p: Prepared) -> Sampler:
    """Return ``sample(beta, path, sb)``: the margins of the 8 events at one beta (rad).

    For a crank finger; ``sample`` returns ``(reached, margins)``, ``margins`` one element of
    ``PreparedPlanar.margins`` in floats and ``reached`` whether one of them is not > 0:
    the contact of the object's family on the distal surface, ``w = dc e^{i beta} - l1``,
    ``k2 = sqrt(|w|^2 - rad^2)``, ``e^{i phi2} = w (k2 - i rad) / |w|^2`` (``w / k2`` for a
    point); the crank's closed-form loop closure (:func:`_crank_parts`); the equilibrium of the
    distal joint (paper eq. 6: ``g = k2 (tau1 - tau2) - l1 cos(phi2) tau2``) and the
    friction band (paper eq. 11). None where a step divides by zero. The finger's constants
    are bound once, as locals of the closure.
    """
    l1, start, ang2, wrap = p.l1, p.start, p.ang2, p.wrap
    crank = _crank_parts(p)
    k1s, r1s, k2s, r2s, mu, off2 = p.k1s, p.r1s, p.k2s, p.r2s, p.mu, p.off2
    t2half, t2mid, input_half, input_mid = p.t2half, p.t2mid, p.input_half, p.input_mid
    stop_half, stop_mid = p.stop_half, p.stop_mid
    cos, sin, atan2, sqrt, pi = math.cos, math.sin, math.atan2, math.sqrt, math.pi

    def sample(beta: float, path: Path, sb: float) -> tuple[bool, list[float]] | None:
        dc, rad, phi, ta = path
        wr, wi = cos(beta) * dc - l1, sin(beta) * dc
        w2 = wr * wr + wi * wi
        if rad == 0.0:
            k2 = sqrt(w2)
            base = k2 - start if start else k2
            zr, zi, den = wr, wi, k2
        else:
            q = w2 - rad * rad
            k2 = sqrt(q) if q > 0.0 else (q if q != q else 0.0)    # sqrt(max(q, 0))
            base = k2 - start if start else q
            zr, zi, den = wr * k2 + wi * rad, wi * k2 - wr * rad, w2
        if den == 0.0:
            return None
        th2 = atan2(zi, zr) - ang2
        if wrap:
            th2 = (th2 + pi) % (2.0 * pi) - pi
        inv = 1.0 / den
        e2r, e2i = zr * inv, zi * inv
        th1 = phi - beta
        chain = crank(th1, e2r, e2i)
        if chain is None:
            return None
        theta_a, ga1, ga2, gamma = chain
        tau1, tau2 = ta * ga1, ta * ga2
        if k1s:
            tau1 = tau1 + k1s * (r1s - th1)
        if k2s:
            tau2 = tau2 + k2s * (r2s - th2)
        d = tau1 - tau2
        g = k2 * d - l1 * e2r * tau2
        limit, stop, travel = (t2half - abs(th2 - t2mid), stop_half - abs(gamma - stop_mid),
                               input_half - abs(theta_a - input_mid))
        friction = abs(g) - mu * abs(off2 * d + l1 * e2i * tau2) if mu > 0.0 else 1.0
        if sb >= 0.0:
            g = -g
        return (not (limit > 0.0 and base > 0.0 and tau2 > 0.0 and d > 0.0 and friction > 0.0
                     and stop > 0.0 and travel > 0.0 and g > 0.0),
                [limit, base, tau2, d, friction, stop, travel, g])

    return sample


def _crank_parts(p: Prepared) -> Callable[[float, float, float], _Chain | None]:
    """Return ``(theta_a, ga1, ga2, gamma)`` of the crank at one state, as ``_crank_complex``.

    ``crank(theta1, cos phi2, sin phi2)``. With ``w = C - A``: ``P1 - A = w (x - i ny)``,
    ``x = (a^2 - b^2) / (2 |w|^2) + 1/2``, ``ny = -branch sqrt(a^2 / |w|^2 - x^2)`` (NaN
    where the chain does not assemble); the gradients ``ga_i = (C - Q_i) x v / (ny |w|^2)``
    with ``v = C - P1`` (Q_1 = O, Q_2 = D). None where ``|w|`` or ``ny`` is 0.
    """
    l1, ax, ay, a2, half_ab, neg_branch = p.l1, p.ax, p.ay, p.a2, p.half_ab, p.neg_branch
    cr, ci = p.c_rot.real, p.c_rot.imag
    cos, sin, atan2, sqrt, nan = math.cos, math.sin, math.atan2, math.sqrt, math.nan

    def crank(th1: float, e2r: float, e2i: float) -> tuple[float, float, float, float] | None:
        c1, s1 = cos(th1), sin(th1)
        tr, ti = cr * c1 - ci * s1, cr * s1 + ci * c1          # c_rot e^{i theta1}
        cdr, cdi = tr * e2r - ti * e2i, tr * e2i + ti * e2r     # C - D
        cx, cy = l1 * c1 + cdr, l1 * s1 + cdi                  # C - O
        war, wai = cx - ax, cy - ay                             # C - A
        s2 = war * war + wai * wai
        if s2 == 0.0:
            return None
        x = half_ab / s2 + 0.5
        ysq = a2 / s2 - x * x
        if not ysq > 0.0:
            return None if ysq == 0.0 else (nan, nan, nan, nan)
        ny = neg_branch * sqrt(ysq)
        rr, ri = war * x + wai * ny, wai * x - war * ny         # P1 - A
        vr, vi = war - rr, wai - ri                             # C - P1
        den = ny * s2
        return (atan2(ri, rr), (cx * vi - cy * vr) / den, (cdr * vi - cdi * vr) / den,
                atan2(den, x * s2 - a2))

    return crank


def crank_point(p: Prepared) -> CrankPoint:
    """Return ``(theta_a, ga1, ga2, gamma)`` of the crank, in closed form; NaN off assembly.

    ``crank(theta1, phi2)`` with ``phi2 = theta2 + angle2``. With ``w = C - A``, ``P1 - A =
    X w + Y z x w`` where ``X = (a^2 - b^2 + |w|^2) / (2 |w|^2)`` and ``Y = branch sqrt(a^2 /
    |w|^2 - X^2)``; then ``(P1 - A) x (C - P1) = -Y |w|^2`` and ``(P1 - A) . (C - P1) = X
    |w|^2 - a^2``, the gradients ``ga_i = (C - Q_i) x (C - P1) / ((P1 - A) x (C - P1))``.
    """
    c, psi_c, l1, ax, ay, ab, a2, branch = (p.c, p.psi_c, p.l1, p.ax, p.ay, p.ab, p.a2,
                                            p.branch)
    cos, sin, atan2, sqrt, nan = math.cos, math.sin, math.atan2, math.sqrt, math.nan

    def crank(th1: float, phi2: float) -> tuple[float, float, float, float]:
        u = th1 + phi2 - psi_c
        cdx, cdy = c * cos(u), c * sin(u)                          # C - D
        cx, cy = l1 * cos(th1) + cdx, l1 * sin(th1) + cdy          # C - O
        wx, wy = cx - ax, cy - ay                                  # C - A
        s2 = wx * wx + wy * wy
        x = (ab + s2) / (2.0 * s2)
        ysq = a2 / s2 - x * x
        if not ysq > 0.0:
            return nan, nan, nan, nan
        y = branch * sqrt(ysq)
        rx, ry = x * wx - y * wy, x * wy + y * wx                  # P1 - A
        vx, vy = wx - rx, wy - ry                                  # C - P1
        den = -y * s2
        return (atan2(ry, rx), (cx * vy - cy * vx) / den, (cdx * vy - cdy * vx) / den,
                atan2(den, x * s2 - a2))

    return crank


#: ``margin(beta, path, sb, row)``: the margin of ``EVENTS[row]`` at one beta, NaN as 0.
RowMargin = Callable[[float, 'Path', float, int], float]
#: ``margins(beta, path, sb)``: the margins of the 8 events at one beta, NaN as 0.
PointMargins = Callable[[float, 'Path', float], list[float]]


def point_margins(p: Prepared) -> tuple[PointMargins, RowMargin]:
    """Return ``(margins_at, margin_at)``: the margins of the 8 events at one beta of a path.

    ``margins_at(beta, path, sb)`` is the list of :data:`~grasp_state_monitor.core.
    planar_kernel.EVENTS`' margins, ``margin_at(beta, path, sb, row)`` the one of a row,
    evaluated alone; NaN counts as 0 (the theta limits and the pad excepted, which are
    finite). Math functions on :meth:`~grasp_state_monitor.core.planar_kernel.PreparedPlanar.
    state` and the transmission at the point (:func:`_point_chain`), with the finger's
    constants bound once: the theta limits (row 0) and the pad (1) from the state, the
    transmission stop (5) and input limit (6) from the transmission, the joint torques (2, 3),
    the friction band (4, paper eq. 11) and the equilibrium (7, paper eq. 6) from the balance.
    """
    state, chain, cos, sin = p.state, _point_chain(p), math.cos, math.sin
    t1min, t1max, t2half, t2mid, start = p.t1min, p.t1max, p.t2half, p.t2mid, p.start
    k1s, r1s, k2s, r2s, mu, off2, l1 = p.k1s, p.r1s, p.k2s, p.r2s, p.mu, p.off2, p.l1
    input_half, input_mid = p.input_half, p.input_mid

    def balance(ta: float, th1: float, k2: float, th2: float, phi2: float, ga1: float,
                ga2: float) -> tuple[float, float, float, float]:
        """``(tau2, tau1 - tau2, g, friction margin)`` (paper eqs. 6 and 11)."""
        tau2 = ta * ga2 + k2s * (r2s - th2)
        d = ta * ga1 + k1s * (r1s - th1) - tau2
        g = k2 * d - l1 * cos(phi2) * tau2
        return tau2, d, g, (abs(g) - mu * abs(off2 * d + l1 * sin(phi2) * tau2)
                            if mu > 0.0 else 1.0)

    def margins_at(beta: float, path: Path, sb: float) -> list[float]:
        th1, k2, th2, phi2 = state(beta, path)
        theta_a, ga1, ga2, stop = chain(th1, th2, phi2)
        tau2, d, g, friction = balance(path[3], th1, k2, th2, phi2, ga1, ga2)
        out = [min(th1 - t1min, t1max - th1, t2half - abs(th2 - t2mid)), k2 - start, tau2, d,
               friction, stop, input_half - abs(theta_a - input_mid), -sb * g]
        return [0.0 if m != m else m for m in out]

    def margin_at(beta: float, path: Path, sb: float, row: int) -> float:
        th1, k2, th2, phi2 = state(beta, path)
        if row == 0:
            return min(th1 - t1min, t1max - th1, t2half - abs(th2 - t2mid))
        if row == 1:
            return k2 - start
        theta_a, ga1, ga2, stop = chain(th1, th2, phi2)
        if row == 5:
            value = stop
        elif row == 6:
            value = input_half - abs(theta_a - input_mid)
        else:
            tau2, d, g, friction = balance(path[3], th1, k2, th2, phi2, ga1, ga2)
            value = (tau2, d, friction)[row - 2] if row < 7 else -sb * g
        return 0.0 if value != value else value

    return margins_at, margin_at


def _point_chain(p: Prepared) -> Callable[[float, float, float], _Chain]:
    """Return ``chain(theta1, theta2, phi2)``: ``(theta_a, ga1, ga2, stop margin)`` at a state.

    A crank's closed form (:func:`crank_point`, the stop's margin ``half - |gamma - mid|``),
    or the gradient table's bilinear interpolation (no stop: ``inf``).
    """
    if not p.crank:
        table = p._table

        def interpolated(th1: float, th2: float, phi2: float
                         ) -> tuple[float, float, float, float]:
            t = table(np.array([th1]), np.array([th2]))
            return float(t[0][0]), float(t[1][0]), float(t[2][0]), math.inf

        return interpolated
    crank, stop_half, stop_mid = p.crank_at, p.stop_half, p.stop_mid

    def closed(th1: float, th2: float, phi2: float) -> tuple[float, float, float, float]:
        theta_a, ga1, ga2, gamma = crank(th1, phi2)
        return theta_a, ga1, ga2, stop_half - abs(gamma - stop_mid)

    return closed
