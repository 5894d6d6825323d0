"""Contact forces and equilibrium locus of a two-phalanx underactuated finger.

Implements paper eq. 1-2 in closed form, with spring and friction (shared/DESIGN.md sect. 1)::

    f = J^-T T^-T t,   t = [Ta, T2],   T = [[1, R], [0, 1]],
    J = [[k1, 0], [m, k2]],   m = k2 + l1 (cos theta2 + mu sin theta2)
    f2 = (T2 - R Ta) / k2,    f1 = (k2 Ta - m (T2 - R Ta)) / (k1 k2)

and the equilibrium locus ``e(theta2)`` (f1 = 0 with the distal contact only, eq. 6-8
generalised for the spring and friction), the spring-degeneracy angles (eq. 15) and the
hyperflexion/hyperextension angles (f2 = 0).

Units: lengths in metres (or the finger's unit), angles in radians, torques in N m, forces in
N (torque unit / length unit). All functions broadcast over numpy arrays.
"""

from __future__ import annotations

from collections.abc import Callable
import math

from grasp_state_monitor.core.finger import Finger
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'contact_forces',
    'contact_forces_at',
    'degeneracy_angles',
    'distal_force_numerator',
    'distal_loss_angles',
    'equilibrium_denominator',
    'equilibrium_locus',
    'find_roots',
    'joint_torques',
    'proximal_force_numerator',
]

FloatArray = NDArray[np.float64]


def _torque(finger: Finger, torque: float | None) -> float:
    return finger.actuator.torque if torque is None else float(torque)


def joint_torques(finger: Finger, theta2: ArrayLike,
                  torque: float | None = None) -> tuple[FloatArray, FloatArray]:
    """Joint torques ``tau = T^-T t = [Ta, T2 - R Ta]`` (N m) (paper eq. 1, 9).

    Args:
        finger: The finger.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the finger's configured Ta if None.
    """
    ta = _torque(finger, torque)
    th = np.asarray(theta2, dtype=float)
    return np.full(th.shape, ta), distal_force_numerator(finger, th, ta)


def distal_force_numerator(finger: Finger, theta2: ArrayLike,
                           torque: float | None = None) -> FloatArray:
    """``N = T2 - R Ta = k2 f2`` (N m): the sign of the distal force f2 (paper eq. 10)."""
    ta = _torque(finger, torque)
    th = np.asarray(theta2, dtype=float)
    return finger.spring.torque(th) - finger.R(th) * ta


def equilibrium_denominator(finger: Finger, theta2: ArrayLike,
                            torque: float | None = None) -> FloatArray:
    """``D = Ta (1 + R) - T2`` (N m); ``D = 0`` is the spring degeneracy of paper eq. 15."""
    ta = _torque(finger, torque)
    th = np.asarray(theta2, dtype=float)
    return ta * (1.0 + finger.R(th)) - finger.spring.torque(th)


def proximal_force_numerator(finger: Finger, k2: ArrayLike, theta2: ArrayLike,
                             mu: ArrayLike = 0.0, torque: float | None = None) -> FloatArray:
    """``g = k1 k2 f1 = k2 D - l1 (cos theta2 + mu sin theta2) N`` (N m^2).

    Has the sign of f1 for any k1 > 0, k2 > 0, so the grasp-state plane does not depend on k1
    (paper sect. 3.1).
    """
    th = np.asarray(theta2, dtype=float)
    ta = _torque(finger, torque)
    r = finger.R(th)
    t2 = finger.spring.torque(th)
    n = t2 - r * ta
    d = ta * (1.0 + r) - t2
    g: FloatArray = np.asarray(k2) * d - finger.l1 * (np.cos(th) + np.asarray(mu) * np.sin(th)) * n
    return g


def contact_forces(finger: Finger, k1: ArrayLike, k2: ArrayLike, theta2: ArrayLike,
                   mu: ArrayLike = 0.0,
                   torque: float | None = None) -> tuple[FloatArray, FloatArray]:
    """Phalanx contact forces ``(f1, f2)`` (paper eq. 1-2; eq. 10 without spring/friction).

    Args:
        finger: The finger.
        k1: Proximal contact location from O (m), > 0.
        k2: Distal contact location from O1 (m), > 0.
        theta2: Distal joint angle (rad).
        mu: Signed friction ratio ft2 / f2 at the distal contact, |mu| <= mu_s.
        torque: Actuation torque Ta (N m); the finger's configured Ta if None.

    Returns:
        Normal forces on the proximal and distal phalanges (N), broadcast together.

    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> [round(float(x), 6) for x in contact_forces(f, 0.5, 0.5, 0.0)]
    [-1.0, 1.0]
    """
    th = np.asarray(theta2, dtype=float)
    k1a = np.asarray(k1, dtype=float)
    k2a = np.asarray(k2, dtype=float)
    ta = _torque(finger, torque)
    n = distal_force_numerator(finger, th, ta)
    m = k2a + finger.l1 * (np.cos(th) + np.asarray(mu) * np.sin(th))
    with np.errstate(divide='ignore', invalid='ignore'):
        f2 = n / k2a
        f1 = (k2a * ta - m * n) / (k1a * k2a)
    return f1, f2


def contact_forces_at(finger: Finger, k1: float, k2: float, theta2: float, mu: float = 0.0,
                      torque: float | None = None) -> tuple[float, float]:
    """Scalar :func:`contact_forces` with ``math`` for one live state (paper eq. 1-2).

    Same arguments and units as :func:`contact_forces`; k1 and k2 must be > 0.

    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> contact_forces_at(f, 0.5, 0.5, 0.0)
    (-1.0, 1.0)
    """
    ta = _torque(finger, torque)
    n = finger.spring.stiffness * (finger.spring.rest_angle - theta2) - finger.R_at(theta2) * ta
    m = k2 + finger.l1 * (math.cos(theta2) + mu * math.sin(theta2))
    return (k2 * ta - m * n) / (k1 * k2), n / k2


def equilibrium_locus(finger: Finger, theta2: ArrayLike, mu: ArrayLike = 0.0,
                      torque: float | None = None) -> FloatArray:
    """Equilibrium contact location ``e(theta2)`` (m) with the distal contact only.

    ``e = l1 (cos theta2 + mu sin theta2) (T2 - R Ta) / (Ta (1 + R) - T2)``, the solution of
    f1 = 0; it reduces to paper eq. 6 without spring, to eq. 7 for linkages and eq. 8 for
    tendons. Where the denominator vanishes (spring degeneracy, eq. 15) the value is ``inf``.
    Values outside ``(0, l2]`` are not on the phalanx.
    """
    th = np.asarray(theta2, dtype=float)
    ta = _torque(finger, torque)
    n = distal_force_numerator(finger, th, ta)
    d = equilibrium_denominator(finger, th, ta)
    with np.errstate(divide='ignore', invalid='ignore'):
        e = finger.l1 * (np.cos(th) + np.asarray(mu) * np.sin(th)) * n / d
    return np.where(d == 0.0, np.inf, e)


def find_roots(values: FloatArray, grid: FloatArray) -> FloatArray:
    """Zeros of a function sampled on ``grid``, located by linear interpolation.

    A sample that is exactly zero counts once; sign changes between samples are interpolated.
    """
    v = np.asarray(values, dtype=float)
    x = np.asarray(grid, dtype=float)
    s = np.sign(v)
    exact = x[s == 0]
    i = np.nonzero(s[:-1] * s[1:] < 0)[0]
    t = v[i] / (v[i] - v[i + 1])
    return np.sort(np.concatenate([exact, x[i] + t * (x[i + 1] - x[i])]))


def _refined_roots(fn: Callable[[FloatArray], FloatArray], lo: float, hi: float,
                   samples: int = 4097) -> FloatArray:
    grid = np.linspace(lo, hi, samples)
    roots = find_roots(fn(grid), grid)
    if roots.size == 0:
        return roots
    # Polish with a few vectorised bisection steps on the bracketing interval.
    step = (hi - lo) / (samples - 1)
    a = np.maximum(roots - step, lo)
    b = np.minimum(roots + step, hi)
    fa = fn(a)
    for _ in range(40):
        mid = 0.5 * (a + b)
        fm = fn(mid)
        left = np.sign(fm) == np.sign(fa)
        a = np.where(left, mid, a)
        fa = np.where(left, fm, fa)
        b = np.where(left, b, mid)
    return 0.5 * (a + b)


def degeneracy_angles(finger: Finger, torque: float | None = None,
                      theta2_range: tuple[float, float] | None = None) -> FloatArray:
    """Angles (rad) where the spring degenerates the grasp: ``T2 / Ta = 1 + R`` (eq. 15).

    There the equilibrium locus goes to infinity. A finger is non-degenerate when no such
    angle lies in its joint range (the default search range).
    """
    lo, hi = theta2_range or (finger.theta2_min, finger.theta2_max)
    return _refined_roots(lambda th: equilibrium_denominator(finger, th, torque), lo, hi)


def distal_loss_angles(finger: Finger, torque: float | None = None,
                       theta2_range: tuple[float, float] = (-math.pi, math.pi)) -> FloatArray:
    """Angles (rad) where f2 changes sign: the hyperflexion/hyperextension limits.

    By default the whole circle is searched (paper Fig. 5), not only the joint range.
    A linkage that does not assemble somewhere in the range yields no root there.
    """
    def n(th: FloatArray) -> FloatArray:
        with np.errstate(invalid='ignore'):
            return np.nan_to_num(distal_force_numerator(finger, th, torque), nan=0.0)
    return _refined_roots(n, *theta2_range)
