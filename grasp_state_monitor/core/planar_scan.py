"""The margins of a planar slide at one point: the first samples of the fast march, in floats.

:meth:`~grasp_state_monitor.core.planar_kernel.PreparedPlanar.slide` samples the contact
trajectory at :data:`~grasp_state_monitor.core.planar_kernel.SAMPLES` points and stops at
the first interval where a margin is reached. Most slides of a crank finger stop within the
first few samples (the 2F-85: half of them within 11 of 64), where one array evaluation of
all samples (about 90 numpy calls on 64 values) costs more than evaluating the first ones
one by one. :func:`scan` walks the samples in order, compiled
(:func:`~grasp_state_monitor.core.planar_walk.walk`; :func:`compiled` binds it): one
element of :meth:`~grasp_state_monitor.core.planar_kernel.PreparedPlanar.margins` in floats,
the same formulas in the same order, numpy's complex products and quotients written out on
their parts. numpy's vector loops fuse some of those products (FMA), so a margin may differ
from the array's in its last bits; the events, and the ends to the Illinois iteration's
tolerance, are the same (test/core/test_planar_scan.py). A sample that would divide by zero,
and a slide that does not stop within :data:`SCAN_SAMPLES` samples, are left to the array
evaluation.

:func:`point_margins` gives the margins that locate the event (``margins_at``,
``margin_at``) with the finger's constants bound once: the same operations, the same values.

Units: m, rad, N m.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ['SCAN_SAMPLES', 'CrankPoint', 'Hit', 'Path', 'PointMargins', 'Prepared', 'RowMargin',
           'Sampler', 'Walker', 'compiled', 'crank_point', 'point_margins', 'scan']

#: A trajectory at one torque: (dc (m), family radius (m), phi (rad), Ta (N m)).
Path = tuple[float, float, float, float]

#: ``crank(theta1, phi2)``: ``(theta_a, ga1, ga2, gamma)`` of a crank at one state (rad).
CrankPoint = Callable[[float, float], tuple[float, float, float, float]]
#: ``sample(beta, path, sb)``: ``(reached, margins)`` at one beta (see :func:`compiled`), or
#: None where a step divides by zero.
Sampler = Callable[[float, Path, float], tuple[bool, list[float]] | None]
#: ``walk(path, sb, beta0, span, unit, count, window)``: see :func:`compiled`.
Walker = Callable[[Path, float, float, float, NDArray[np.float64], int, NDArray[np.float64]],
                  int]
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
    walker: Walker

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
         unit: NDArray[np.float64], srow: int) -> Hit | Literal[False] | None:
    """Find the first interval of the samples ``beta0 + span unit[i]`` where a margin is reached.

    A margin is reached where it is not > 0 (NaN, where the chain does not assemble,
    included), as in the array march; ``srow`` (the row of the start event, or -1) counts
    as not reached at the state. Returns the :data:`Hit`, False if no margin is reached on
    the first :data:`SCAN_SAMPLES` samples and they are all the samples, or None if the
    array evaluation has to decide (a sample divides by zero, or the slide goes on past
    :data:`SCAN_SAMPLES`). The samples are walked by the compiled
    :func:`~grasp_state_monitor.core.planar_walk.walk`.
    """
    window = np.empty((3, 8))
    k = p.walker(path, sb, beta0, span, unit, min(len(unit), SCAN_SAMPLES), window)
    if k < 0:
        return None
    if k == 0:
        return False if len(unit) <= SCAN_SAMPLES else None
    lo = max(k - 2, 0)
    betas: list[float] = (beta0 + span * unit[lo:k + 1]).tolist()
    rows = [window[j % 3].tolist() for j in range(max(lo, 1), k + 1)]
    if lo == 0:   # the state's margins, which the walk does not evaluate
        first = p.sample(betas[0], path, sb)
        if first is None:
            return None
        if srow >= 0:
            first[1][srow] = math.inf
        rows.insert(0, first[1])
    return k, betas, rows


def compiled(p: Prepared) -> tuple[Sampler, Walker]:
    """Return ``(sample, walk)`` of a crank finger, compiled, with its constants bound once.

    ``sample(beta, path, sb)`` returns ``(reached, margins)``, ``margins`` one element of
    ``PreparedPlanar.margins`` in floats and ``reached`` whether one of them is not > 0, or
    None where a step divides by zero (:func:`~grasp_state_monitor.core.planar_walk.
    margins_into`: the formulas are there). ``walk(path, sb, beta0, span, unit, count,
    window)`` returns the index of the first of samples 1..count-1 (at ``beta0 + span
    unit[k]``) that reaches a margin, 0 for none, -1 where one divides by zero, with the
    margins of sample k in ``window[k % 3]`` (:func:`~grasp_state_monitor.core.planar_walk.
    walk`). Both are compiled (or loaded from numba's cache) here, when the finger is
    prepared, not in its first prediction.
    """
    from grasp_state_monitor.core import planar_walk

    margins_into, walk = planar_walk.margins_into, planar_walk.walk
    constants = planar_walk.constants(p)
    reached, divides = planar_walk.REACHED, planar_walk.DIVIDES_BY_ZERO
    margins_into(constants, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, np.empty(8))
    walk(constants, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, np.zeros(2), 1, np.empty((3, 8)))

    def sample(beta: float, path: Path, sb: float) -> tuple[bool, list[float]] | None:
        out = np.empty(8)
        status = margins_into(constants, beta, *path, sb, out)
        if status == divides:
            return None
        return status == reached, out.tolist()

    def run(path: Path, sb: float, beta0: float, span: float, unit: NDArray[np.float64],
            count: int, window: NDArray[np.float64]) -> int:
        dc, rad, phi, ta = path
        return int(walk(constants, dc, rad, phi, ta, sb, beta0, span, unit, count, window))

    return sample, run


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
