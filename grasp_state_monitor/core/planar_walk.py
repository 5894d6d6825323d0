"""The margins of a crank finger's slide sample by sample, compiled with numba.

One sample of the fast planar march (:mod:`~grasp_state_monitor.core.planar_scan`) is a
few dozen float operations: the contact of the object's family on the distal surface, the
crank's closed-form loop closure, the joint torques by virtual work and the balance of the
distal joint (paper eq. 6) with its friction band (paper eq. 11). In Python each costs
several microseconds of interpreter; compiled (numba's ``njit``, no fast-math, so no
operation is reordered or fused) the walk over the samples of a slide costs a few percent
of that. Each margin is the float that the same formulas give in Python: the marches of
54 000 states of six fingers ended bit for bit where the interpreted walk had ended them
(test/core/test_planar_scan.py checks the samples against the array evaluation).

The compiled code is cached next to this file (``cache=True``): the first process compiles
it (about a second), the next ones load it. This module imports numba; :mod:`~grasp_state_
monitor.core.planar_scan` imports it on the first crank finger it prepares, so that fingers
of the paper's transmission never load numba.

Units: m, rad, N m.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit
import numpy as np
from numpy.typing import NDArray

__all__ = ['CONSTANTS', 'DIVIDES_BY_ZERO', 'REACHED', 'constants', 'contact', 'crank',
           'margins_into', 'walk']

#: The finger's constants that :func:`margins_into` reads, in the order of :func:`constants`
#: (attributes of a ``PreparedPlanar``; ``cr``, ``ci`` are the parts of ``c_rot``).
CONSTANTS = ('l1', 'start', 'ang2', 'wrap', 'ax', 'ay', 'a2', 'half_ab', 'neg_branch', 'cr',
             'ci', 'k1s', 'r1s', 'k2s', 'r2s', 'mu', 'off2', 't2half', 't2mid', 'input_half',
             'input_mid', 'stop_half', 'stop_mid')
#: :func:`margins_into`'s status when a margin is reached (not > 0) at the sample.
REACHED = 1
#: :func:`margins_into`'s status when a step of the sample divides by zero.
DIVIDES_BY_ZERO = -1


def constants(p: Any) -> NDArray[np.float64]:
    """Return the :data:`CONSTANTS` of a prepared crank finger as one float array."""
    values = {'cr': p.c_rot.real, 'ci': p.c_rot.imag, 'wrap': float(p.wrap)}
    return np.array([values[name] if name in values else getattr(p, name)
                     for name in CONSTANTS], dtype=np.float64)


#: Positions in :func:`constants` (numba reads module integers as compile-time constants).
(L1, START, ANG2, WRAP, AX, AY, A2, HALF_AB, NEG_BRANCH, CR, CI, K1S, R1S, K2S, R2S, MU, OFF2,
 T2HALF, T2MID, INPUT_HALF, INPUT_MID, STOP_HALF, STOP_MID) = range(len(CONSTANTS))


@njit(cache=True)
def contact(c: Any, beta: float, dc: float, rad: float
            ) -> tuple[bool, float, float, float, float, float]:  # pragma: no cover
    """``(ok, k2, pad margin, theta2, cos phi2, sin phi2)`` of the family's contact at beta.

    The object's family touches the distal surface at ``w = dc e^{i beta} - l1``: ``k2 =
    sqrt(|w|^2 - rad^2)``, ``e^{i phi2} = w (k2 - i rad) / |w|^2`` (``w / k2`` for a point).
    The pad's margin is ``k2 - start``, or without a pad start ``k2`` (``k2^2 - rad^2``
    signed, for a circle). ``ok`` is False where a step divides by zero.
    """
    start = c[START]
    wr, wi = math.cos(beta) * dc - c[L1], math.sin(beta) * dc
    w2 = wr * wr + wi * wi
    if rad == 0.0:
        k2 = math.sqrt(w2)
        base = k2 - start if start != 0.0 else k2
        zr, zi, den = wr, wi, k2
    else:
        q = w2 - rad * rad
        k2 = math.sqrt(q) if q > 0.0 else (q if q != q else 0.0)    # sqrt(max(q, 0))
        base = k2 - start if start != 0.0 else q
        zr, zi, den = wr * k2 + wi * rad, wi * k2 - wr * rad, w2
    if den == 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    th2 = math.atan2(zi, zr) - c[ANG2]
    if c[WRAP] != 0.0:
        th2 = (th2 + math.pi) % (2.0 * math.pi) - math.pi
    inv = 1.0 / den
    return True, k2, base, th2, zr * inv, zi * inv


@njit(cache=True)
def crank(c: Any, th1: float, e2r: float, e2i: float
          ) -> tuple[bool, float, float, float, float]:  # pragma: no cover
    """``(ok, theta_a, ga1, ga2, gamma)`` of the crank at theta1 and ``e^{i phi2}`` (rad).

    With ``C - D = c_rot e^{i (theta1 + phi2)}`` and ``w = C - A``: ``P1 - A = w (x - i
    ny)``, ``x = (a^2 - b^2) / (2 |w|^2) + 1/2``, ``ny = -branch sqrt(a^2 / |w|^2 - x^2)``
    (NaN where the chain does not assemble), the input's gradients (virtual work) ``ga_i =
    (C - Q_i) x v / (ny |w|^2)`` with ``v = C - P1`` (Q_1 = O, Q_2 = D). ``ok`` is False
    where ``|w|`` or ``ny`` is 0.
    """
    l1, a2 = c[L1], c[A2]
    c1, s1 = math.cos(th1), math.sin(th1)
    tr, ti = c[CR] * c1 - c[CI] * s1, c[CR] * s1 + c[CI] * c1
    cdr, cdi = tr * e2r - ti * e2i, tr * e2i + ti * e2r     # C - D
    cx, cy = l1 * c1 + cdr, l1 * s1 + cdi                  # C - O
    war, wai = cx - c[AX], cy - c[AY]                       # C - A
    s2 = war * war + wai * wai
    if s2 == 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    x = c[HALF_AB] / s2 + 0.5
    ysq = a2 / s2 - x * x
    if ysq == 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    if not ysq > 0.0:
        return True, math.nan, math.nan, math.nan, math.nan
    ny = c[NEG_BRANCH] * math.sqrt(ysq)
    rr, ri = war * x + wai * ny, wai * x - war * ny         # P1 - A
    vr, vi = war - rr, wai - ri                             # C - P1
    dd = ny * s2
    return (True, math.atan2(ri, rr), (cx * vi - cy * vr) / dd, (cdr * vi - cdi * vr) / dd,
            math.atan2(dd, x * s2 - a2))


@njit(cache=True)
def margins_into(c: Any, beta: float, dc: float, rad: float, phi: float, ta: float,
                 sb: float, out: Any) -> int:  # pragma: no cover - compiled
    """Write the margins of the 8 events at one beta (rad) into ``out``; return the status.

    ``c`` holds :func:`constants`, ``(dc, rad, phi, ta)`` is the trajectory (m, m, rad,
    N m) and ``sb`` the sign of d beta/dt: the :func:`contact` and the :func:`crank` at
    theta1 = phi - beta, the joint torques ``tau_i = Ta ga_i`` plus the springs, the distal
    balance ``g = k2 (tau1 - tau2) - l1 cos(phi2) tau2`` (paper eq. 6) and the friction band
    (paper eq. 11); the limits of theta2, the transmission stop and the input's travel.

    Returns :data:`REACHED` if a margin is not > 0, 0 if none is, :data:`DIVIDES_BY_ZERO` (and
    ``out`` unchanged) where a step divides by zero.
    """
    ok, k2, base, th2, e2r, e2i = contact(c, beta, dc, rad)
    if not ok:
        return DIVIDES_BY_ZERO
    th1 = phi - beta
    ok, theta_a, ga1, ga2, gamma = crank(c, th1, e2r, e2i)
    if not ok:
        return DIVIDES_BY_ZERO
    tau1, tau2 = ta * ga1, ta * ga2
    if c[K1S] != 0.0:
        tau1 = tau1 + c[K1S] * (c[R1S] - th1)
    if c[K2S] != 0.0:
        tau2 = tau2 + c[K2S] * (c[R2S] - th2)
    d = tau1 - tau2
    g = k2 * d - c[L1] * e2r * tau2
    mu = c[MU]
    friction = abs(g) - mu * abs(c[OFF2] * d + c[L1] * e2i * tau2) if mu > 0.0 else 1.0
    if sb >= 0.0:
        g = -g
    limit = c[T2HALF] - abs(th2 - c[T2MID])
    stop = c[STOP_HALF] - abs(gamma - c[STOP_MID])
    travel = c[INPUT_HALF] - abs(theta_a - c[INPUT_MID])
    out[0], out[1], out[2], out[3] = limit, base, tau2, d
    out[4], out[5], out[6], out[7] = friction, stop, travel, g
    if (limit > 0.0 and base > 0.0 and tau2 > 0.0 and d > 0.0 and friction > 0.0
            and stop > 0.0 and travel > 0.0 and g > 0.0):
        return 0
    return REACHED


@njit(cache=True)
def walk(c: Any, dc: float, rad: float, phi: float, ta: float, sb: float, beta0: float,
         span: float, unit: Any, count: int, window: Any) -> int:  # pragma: no cover
    """Walk samples 1..count-1 at ``beta0 + span unit[k]``; return the first that is reached.

    The margins of sample k go to ``window[k % 3]`` (so the last three are kept). Returns
    the sample's index, 0 if none of them reaches a margin, or -1 where one divides by zero.
    """
    for k in range(1, count):
        status = margins_into(c, beta0 + span * unit[k], dc, rad, phi, ta, sb, window[k % 3])
        if status == REACHED:
            return k
        if status == DIVIDES_BY_ZERO:
            return -1
    return 0
