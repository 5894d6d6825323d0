"""Contact forces and equilibrium locus of a two-phalanx underactuated finger.

Implements paper eq. 1-2 in closed form, with springs and friction (shared/DESIGN.md sect. 1)::

    f = J^-T tau,   tau = Ta grad theta_a + [T1, T2],
    J = [[k1, 0], [m, k2]],   m = k2 + l1 (cos theta2 + mu sin theta2)
    f2 = (T2 - R Ta) / k2,    f1 = (k2 Ta - m (T2 - R Ta)) / (k1 k2)

for the paper's finger (``grad theta_a = (1, -R)``, paper eq. 9: ``tau = [Ta, T2 - R Ta]``),
and the equilibrium locus ``e(theta2)`` (f1 = 0 with the distal contact only, eq. 6-8
generalised for the spring and friction), the spring-degeneracy angles (eq. 15) and the
hyperflexion/hyperextension angles (f2 = 0).

Every function takes the paper's :class:`~grasp_state_monitor.core.model.finger.Finger` or
a :class:`~grasp_state_monitor.core.model.planar.PlanarFinger` and evaluates the one model's
statics (:meth:`PlanarFinger.joint_torques`, :meth:`PlanarFinger.contact_forces`,
:meth:`PlanarFinger.equilibrium_locus`) at ``theta1`` (0 by default: the paper's finger does
not depend on it).

Units: lengths in metres (or the finger's unit), angles in radians, torques in N m, forces in
N (torque unit / length unit). All functions broadcast over numpy arrays.
"""

from __future__ import annotations

from collections.abc import Callable
import math

from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar, PlanarFinger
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
#: A finger of either description.
AnyFinger = Finger | PlanarFinger


def joint_torques(finger: AnyFinger, theta2: ArrayLike, torque: float | None = None,
                  theta1: ArrayLike = 0.0) -> tuple[FloatArray, FloatArray]:
    """Joint torques ``tau = T^-T t = [Ta, T2 - R Ta]`` (N m) (paper eq. 1, 9).

    The generalisation by virtual work, ``tau = Ta grad theta_a + [T1, T2]``, for a planar
    finger (:meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.joint_torques`).

    Args:
        finger: The finger.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the finger's configured Ta if None.
        theta1: Proximal joint angle (rad).
    """
    tau1, tau2 = as_planar(finger).joint_torques(theta1, theta2, torque)
    return np.asarray(tau1, dtype=float), np.asarray(tau2, dtype=float)


def distal_force_numerator(finger: AnyFinger, theta2: ArrayLike, torque: float | None = None,
                           theta1: ArrayLike = 0.0) -> FloatArray:
    """``N = tau2 = T2 - R Ta = k2 f2`` (N m): the sign of the distal force f2 (paper eq. 10)."""
    return joint_torques(finger, theta2, torque, theta1)[1]


def equilibrium_denominator(finger: AnyFinger, theta2: ArrayLike,
                            torque: float | None = None,
                            theta1: ArrayLike = 0.0) -> FloatArray:
    """``D = tau1 - tau2 = Ta (1 + R) - T2`` (N m), zero at a spring degeneracy (eq. 15)."""
    tau1, tau2 = joint_torques(finger, theta2, torque, theta1)
    return tau1 - tau2


def proximal_force_numerator(finger: AnyFinger, k2: ArrayLike, theta2: ArrayLike,
                             mu: ArrayLike = 0.0, torque: float | None = None,
                             theta1: ArrayLike = 0.0) -> FloatArray:
    """``g = k1 k2 f1 = k2 D - l1 (cos theta2 + mu sin theta2) N`` (N m^2).

    Has the sign of f1 for any k1 > 0, k2 > 0, so the grasp-state plane does not depend on k1
    (paper sect. 3.1). On an offset, inclined pad ``g = J22 D - l1 (cos phi2 + mu sin phi2)
    N`` with ``J22 = k2 - mu offset2`` and ``phi2 = theta2 + angle2``
    (:meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.jacobian`).
    """
    model = as_planar(finger)
    tau1, tau2 = model.joint_torques(theta1, theta2, torque)
    surface = model.distal_surface
    phi = np.asarray(theta2, dtype=float) + surface.angle
    mu = np.asarray(mu, dtype=float)
    g: FloatArray = ((np.asarray(k2) - mu * surface.offset) * (tau1 - tau2)
                     - model.l1 * (np.cos(phi) + mu * np.sin(phi)) * tau2)
    return g


def contact_forces(finger: AnyFinger, k1: ArrayLike, k2: ArrayLike, theta2: ArrayLike,
                   mu: ArrayLike = 0.0, torque: float | None = None,
                   theta1: ArrayLike = 0.0) -> tuple[FloatArray, FloatArray]:
    """Phalanx contact forces ``(f1, f2)`` (paper eq. 1-2; eq. 10 without spring/friction).

    Args:
        finger: The finger.
        k1: Proximal contact location from O (m), > 0.
        k2: Distal contact location from O1 (m), > 0.
        theta2: Distal joint angle (rad).
        mu: Signed friction ratio ft2 / f2 at the distal contact, |mu| <= mu_s.
        torque: Actuation torque Ta (N m); the finger's configured Ta if None.
        theta1: Proximal joint angle (rad).

    Returns:
        Normal forces on the proximal and distal phalanges (N), broadcast together.

    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> [round(float(x), 6) for x in contact_forces(f, 0.5, 0.5, 0.0)]
    [-1.0, 1.0]
    """
    f1, f2 = as_planar(finger).contact_forces(k1, k2, theta1, theta2, mu, torque)
    return np.asarray(f1, dtype=float), np.asarray(f2, dtype=float)


def contact_forces_at(finger: AnyFinger, k1: float, k2: float, theta2: float,
                      mu: float = 0.0, torque: float | None = None,
                      theta1: float = 0.0) -> tuple[float, float]:
    """Scalar :func:`contact_forces` for one live state (paper eq. 1-2), as floats.

    Same arguments and units as :func:`contact_forces`; k1 and k2 must be > 0.

    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> contact_forces_at(f, 0.5, 0.5, 0.0)
    (-1.0, 1.0)
    """
    model = as_planar(finger)
    if mu == 0.0:
        return model.contact_forces_at(k1, k2, theta1, theta2, torque)
    f1, f2 = model.contact_forces(k1, k2, theta1, theta2, mu, torque)
    return float(f1), float(f2)


def equilibrium_locus(finger: AnyFinger, theta2: ArrayLike, mu: ArrayLike = 0.0,
                      torque: float | None = None, theta1: ArrayLike = 0.0) -> FloatArray:
    """Equilibrium contact location ``e(theta2)`` (m) with the distal contact only.

    ``e = l1 (cos theta2 + mu sin theta2) (T2 - R Ta) / (Ta (1 + R) - T2)``, the solution of
    f1 = 0; it reduces to paper eq. 6 without spring, to eq. 7 for linkages and eq. 8 for
    tendons (:meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.equilibrium_locus`
    for offset pads). Where the denominator vanishes (spring degeneracy, eq. 15) the value
    is ``inf``. Values outside ``(0, l2]`` are not on the phalanx.
    """
    return np.asarray(as_planar(finger).equilibrium_locus(theta1, theta2, mu, torque),
                      dtype=float)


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


def degeneracy_angles(finger: AnyFinger, torque: float | None = None,
                      theta2_range: tuple[float, float] | None = None) -> FloatArray:
    """Angles (rad) where the spring degenerates the grasp: ``T2 / Ta = 1 + R`` (eq. 15).

    There the equilibrium locus goes to infinity. A finger is non-degenerate when no such
    angle lies in its joint range (the default search range).
    """
    lo, hi = theta2_range or (finger.theta2_min, finger.theta2_max)
    return _refined_roots(lambda th: equilibrium_denominator(finger, th, torque), lo, hi)


def distal_loss_angles(finger: AnyFinger, torque: float | None = None,
                       theta2_range: tuple[float, float] = (-math.pi, math.pi)) -> FloatArray:
    """Angles (rad) where f2 changes sign: the hyperflexion/hyperextension limits.

    By default the whole circle is searched (paper Fig. 5), not only the joint range.
    A linkage that does not assemble somewhere in the range yields no root there.
    """
    def n(th: FloatArray) -> FloatArray:
        with np.errstate(invalid='ignore'):
            return np.nan_to_num(distal_force_numerator(finger, th, torque), nan=0.0)
    return _refined_roots(n, *theta2_range)
