"""A finger as the compiled march reads it: one float vector of constants and tables.

:func:`vector` lays out a :class:`~grasp_state_monitor.core.model.planar.PlanarFinger` (the one
model; the paper's finger is one with a coaxial transmission) at the positions of
:mod:`~grasp_state_monitor.core.march.kernel`, and keeps the vector on the finger object.
Units: m, rad, N m.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.march import kernel as k
from grasp_state_monitor.core.model.planar import (
    CoaxialTransmission,
    CrankTransmission,
    GradientTableTransmission,
    LIMIT_TOLERANCE,
    PlanarFinger,
)
from grasp_state_monitor.core.model.transmission import (
    LinkageTransmission,
    TableTransmission,
    TendonTransmission,
)
import numpy as np
from numpy.typing import NDArray

__all__ = ['vector']

FloatArray = NDArray[np.float64]


def _wraps(finger: PlanarFinger) -> bool:
    """Whether theta2 = phi2 - angle2 must be wrapped into (-pi, pi] near the joint range."""
    ang2 = finger.distal_surface.angle
    return ang2 != 0.0 and (finger.theta2_min + ang2 < 1.0 - math.pi
                            or finger.theta2_max + ang2 > math.pi - 1.0)


def _crank(c: FloatArray, tr: CrankTransmission, ang2: float) -> None:
    psi_c = ang2 + tr.psi   # C - D lies at theta1 + phi2 - psi_c
    c[k.KIND] = k.KIND_CRANK
    c[k.AX], c[k.AY] = tr.pivot_x, tr.pivot_y
    c[k.A2], c[k.HALF_AB] = tr.a * tr.a, 0.5 * (tr.a * tr.a - tr.b * tr.b)
    c[k.NEG_BRANCH] = -tr.branch
    rot = tr.c * complex(math.cos(psi_c), -math.sin(psi_c))
    c[k.CR], c[k.CI] = rot.real, rot.imag
    c[k.STOP_MIN], c[k.STOP_MAX] = tr.stop_min, tr.stop_max
    c[k.HAS_STOP] = float(math.isfinite(tr.stop_min) or math.isfinite(tr.stop_max))


def _tables(c: FloatArray, x1: FloatArray, x2: FloatArray, z: list[FloatArray]) -> FloatArray:
    c[k.N1], c[k.N2] = x1.size, x2.size
    return np.concatenate([c, x1, x2, *(np.ravel(v) for v in z)])


def _coaxial(c: FloatArray, tr: CoaxialTransmission, l1: float) -> FloatArray:
    factor = tr.factor
    if isinstance(factor, LinkageTransmission):
        c[k.KIND] = k.KIND_LINKAGE
        if factor.l1 != l1:
            raise ValueError(f'linkage transmission of l1 = {factor.l1} on a finger of '
                             f'l1 = {l1}')
        c[k.LA], c[k.LB], c[k.LC], c[k.LPSI] = factor.a, factor.b, factor.c, factor.psi
        return c
    if isinstance(factor, TendonTransmission):
        c[k.KIND], c[k.RCONST] = k.KIND_TENDON, factor.R_at(0.0)
        return c
    assert isinstance(factor, TableTransmission)
    c[k.KIND] = k.KIND_RTABLE
    return _tables(c, np.zeros(1), np.asarray(factor.theta2_samples, dtype=np.float64),
                   [np.asarray(factor.R_samples, dtype=np.float64)])


def _build(finger: PlanarFinger) -> FloatArray:
    """Lay out the finger's constants and tables (see the module docstring)."""
    c = np.zeros(k.HEADER)
    surface = finger.distal_surface
    c[k.L1], c[k.L2], c[k.START] = finger.l1, finger.l2, surface.start
    c[k.ANG2], c[k.OFF2], c[k.WRAP] = surface.angle, surface.offset, float(_wraps(finger))
    c[k.MU] = finger.friction
    c[k.K1S], c[k.R1S] = finger.proximal_spring.stiffness, finger.proximal_spring.rest_angle
    c[k.K2S], c[k.R2S] = finger.distal_spring.stiffness, finger.distal_spring.rest_angle
    c[k.T1MIN], c[k.T1MAX] = finger.theta1_min, finger.theta1_max
    c[k.T2MIN], c[k.T2MAX] = finger.theta2_min, finger.theta2_max
    c[k.STOP_MIN], c[k.STOP_MAX] = -math.inf, math.inf
    c[k.LIMIT_TOL] = LIMIT_TOLERANCE
    tr = finger.transmission
    c[k.INPUT_MIN], c[k.INPUT_MAX] = tr.input_min, tr.input_max
    c[k.HAS_INPUT] = float(math.isfinite(tr.input_min) or math.isfinite(tr.input_max))
    if isinstance(tr, CrankTransmission):
        _crank(c, tr, surface.angle)
        return c
    if isinstance(tr, CoaxialTransmission):
        return _coaxial(c, tr, finger.l1)
    assert isinstance(tr, GradientTableTransmission)
    c[k.KIND] = k.KIND_TABLE
    x1, x2 = np.asarray(tr.theta1_samples, float), np.asarray(tr.theta2_samples, float)
    return _tables(c, x1, x2, [np.asarray(v, dtype=float) for v in
                               (tr.theta_a_samples, tr.ga1_samples, tr.ga2_samples)])


def vector(finger: PlanarFinger) -> FloatArray:
    """Return the finger's vector for the compiled march, built on first use and kept on it.

    >>> from grasp_state_monitor.core.model.finger import Finger
    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> float(vector(PlanarFinger.from_finger(f))[k.RCONST])
    -0.5
    """
    kept: FloatArray | None = finger.__dict__.get('_march_vector')
    if kept is None:
        kept = _build(finger)
        kept.setflags(write=False)
        object.__setattr__(finger, '_march_vector', kept)
    return kept
