"""General planar two-phalanx finger: any actuated crank, springs at both joints, offset pads.

The paper's finger (:class:`~grasp_state_monitor.core.model.finger.Finger`) has its actuated link
pivoting on the proximal joint axis, so that its transmission matrix (paper eq. 9) is
``T = [[1, R(theta2)], [0, 1]]`` and the joint torques are ``tau = T^-T t = [Ta, T2 - R Ta]``.
A :class:`PlanarFinger` drops that assumption.

**How eq. 9 generalises.** Let ``theta_a(theta1, theta2)`` be the angle of the actuated input
(the crank, in the palm frame) that closes the loop of the transmission at the joint angles
(theta1, theta2). Virtual work of the actuator, ``Ta d theta_a = tau . d theta``, gives::

    tau = Ta grad theta_a(theta1, theta2) + [T1(theta1), T2(theta2)]
        = Ta [ga1, ga2] + [T1, T2],   ga1 = d theta_a / d theta1,  ga2 = d theta_a / d theta2

with the spring torques ``Ti = -Ki (theta_i - theta_i,rest)`` at either joint. This is
``tau = T^-T t`` with ``t = [Ta, T2]`` (plus T1 on the first row) for the matrix
``T = [[1 / ga1, -ga2 / ga1], [0, 1]]``. The paper's coaxial four-bar is the case
``ga1 = 1``, ``ga2 = -R(theta2)``: the package's R (paper eq. 3, negative for the Table 1
linkages) is *minus* the input's rate per unit theta2, so ``tau = [Ta, T2 - R Ta]`` again.
At a fixed theta1 a planar finger without proximal spring is the paper's finger with the
torque ``ga1 Ta`` and the transmission factor ``R = -ga2 / ga1``
(:meth:`PlanarFinger.transmission_factor`); both now depend on theta1.

**Frames and conventions.** Palm frame: origin at the proximal joint O (MuJoCo's E), x axis
along O->O1 when theta1 = 0, angles counter-clockwise; positive theta1, theta2 flex the
finger (the object lies on the +y side of each phalanx). The distal frame is the proximal
frame at theta2 = 0 carried to O1 (D). Joint coordinates q of a robot map to the paper's
angles by ``theta = sign q + offset`` (:class:`JointMap`).

**Transmission.** :class:`CrankTransmission` is a planar closed chain: a crank of length
``a`` pivoting on the palm at ``(pivot_x, pivot_y)`` (not necessarily O), a coupler ``b``
from the crank's tip P1 to the point C fixed on the distal phalanx,
``C = O1 + c (cos(theta1 + theta2 - psi), sin(theta1 + theta2 - psi))`` (the paper's P2,
same ``c``, ``psi``). It may carry a stop on the coupler's angle relative to the crank
(the Robotiq 2F-85's pre-shaping stop) and the input's own travel limits.
:class:`GradientTableTransmission` gives ``theta_a`` and its gradient sampled over
(theta1, theta2) for any other architecture (tendons with varying moment arms, measured
data).

**Contact surfaces.** The contact surface of each phalanx is a straight line in that
phalanx's frame, at the signed distance ``offset`` from the joint axis (positive on the
object side) and inclined by ``angle`` to the phalanx's x axis. A contact location ``k`` is
measured along it from the surface's point nearest the joint axis, towards the tip; the
distal surface ends at ``k2 = l2``.

**Mapping.** :meth:`PlanarFinger.from_mapping` reads the ``model`` entry of a finger file
(``config/robotiq_2f85.yaml``); every field but ``l1``, ``l2`` and the transmission's
geometry has a default::

    l1: 0.0575                      # |O O1| (m)
    l2: 0.0445                      # end of the distal contact surface, as k2 (m)
    transmission: {type: crank, pivot_x: 0.0, pivot_y: 0.0, a: 0.05, b: 0.05, c: 0.0167,
                   psi: 1.5708, branch: -1, input_min: -3, input_max: 3,
                   stop_min: -1.57, stop_max: 0.0}
    # or {type: gradient_table, theta1_samples, theta2_samples, theta_a_samples,
    #     ga1_samples, ga2_samples (row-major by theta1), input_min, input_max}
    springs: {proximal: {stiffness: 0.05, rest_angle: 2.62}, distal: {stiffness: 0.0}}
    surfaces: {proximal: {offset: 0.0, angle: 0.0}, distal: {offset: 0.0075, angle: 0.7}}
    friction: 0.0
    theta1_min: 0.0                 # rad; theta1_max, theta2_min, theta2_max likewise
    actuator: {torque: 0.2, torque_min: 0.05, torque_max: 0.5}   # N m on the input
    joint_map: {proximal: {sign: 1, offset: 0.0}, distal: {...}, input: {...}}

Units: metres, radians, N m, N. Every rule broken raises
:class:`~grasp_state_monitor.errors.FingerConfigError` naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import itertools
import math
from typing import Any

from grasp_state_monitor.core.model.finger import _actuator, _Fields, Actuator, Finger, Spring
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.model.transmission import (
    LinkageTransmission,
    TableTransmission,
    Transmission,
)
from grasp_state_monitor.errors import FingerConfigError
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'LIMIT_TOLERANCE',
    'CoaxialTransmission',
    'ContactSurface',
    'CrankTransmission',
    'GradientTableTransmission',
    'JointMap',
    'JointSpring',
    'PlanarFinger',
    'as_planar',
    'cross2',
]

FloatArray = NDArray[np.float64]

#: Rounding (rad) within which a state on the input's travel limit or on the stop counts as
#: reachable: a parameter file's 10 significant digits move the coupler angle of a state
#: resting on the stop by about 1e-9 rad.
LIMIT_TOLERANCE = 1e-8


def cross2(ux: ArrayLike, uy: ArrayLike, vx: ArrayLike, vy: ArrayLike) -> FloatArray:
    """Planar cross product ``u x v = ux vy - uy vx`` (broadcast).

    >>> cross2(1.0, 0.0, 0.0, 1.0).item()
    1.0
    """
    return np.asarray(ux) * np.asarray(vy) - np.asarray(uy) * np.asarray(vx)


@dataclass(frozen=True)
class JointSpring:
    """Torsion spring at one joint: ``T = -K (theta - theta_rest)`` (N m), positive flexing.

    A rest angle outside the joint range is a preload.

    Attributes:
        stiffness: K (N m/rad), >= 0; zero means no spring.
        rest_angle: theta_rest (rad).
    """

    stiffness: float = 0.0
    rest_angle: float = 0.0

    def torque(self, theta: ArrayLike) -> FloatArray:
        """Return the spring's torque, in N m, at the joint angle ``theta`` (rad).

        >>> JointSpring(0.05, 2.62).torque(0.0).item()
        0.131
        """
        return -self.stiffness * (np.asarray(theta, dtype=float) - self.rest_angle)


@dataclass(frozen=True)
class ContactSurface:
    """Straight contact surface of one phalanx, in that phalanx's frame.

    The point at location ``k`` (m) is ``offset n + k u`` with ``u = (cos angle, sin angle)``
    and the outward normal ``n = (-sin angle, cos angle)``.

    Attributes:
        offset: Signed distance from the joint axis to the surface (m), positive on the
            object side.
        angle: Inclination of the surface to the phalanx's x axis (rad).
        start: Location k (m) where the surface begins, >= 0 (the Robotiq 2F-85's pad
            begins 7.0 mm from the point nearest the distal joint); a distal contact that
            slides below it leaves the surface (0: the surface reaches that point).
    """

    offset: float = 0.0
    angle: float = 0.0
    start: float = 0.0

    def point(self, k: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Contact point ``(x, y)`` (m) at location ``k`` (m), in the phalanx frame."""
        k = np.asarray(k, dtype=float)
        c, s = math.cos(self.angle), math.sin(self.angle)
        return self.offset * -s + k * c, self.offset * c + k * s


@dataclass(frozen=True)
class JointMap:
    """Map from a robot joint coordinate q to the paper's angle: ``theta = sign q + offset``.

    Attributes:
        sign: +1 or -1.
        offset: Angle (rad) at q = 0.
    """

    sign: float = 1.0
    offset: float = 0.0

    def angle(self, q: ArrayLike) -> FloatArray:
        """Return the paper's angle of the joint coordinate ``q`` (both in rad)."""
        return self.sign * np.asarray(q, dtype=float) + self.offset

    def joint(self, theta: ArrayLike) -> FloatArray:
        """Joint coordinate (rad) of the paper angle ``theta`` (rad)."""
        return self.sign * (np.asarray(theta, dtype=float) - self.offset)

    def torque(self, effort: ArrayLike) -> FloatArray:
        """Torque (N m) about the paper angle of a joint effort (N m): ``sign effort``.

        The effort of the input joint is the live Ta; virtual work ``T d theta = effort d q``
        with ``d theta = sign d q`` gives ``T = sign effort``.

        >>> JointMap(-1.0, 0.2).torque(0.5).item()
        -0.5
        """
        return self.sign * np.asarray(effort, dtype=float)


# -- transmissions ---------------------------------------------------------------------------


@dataclass(frozen=True)
class CrankTransmission:
    """Planar closed chain: crank A-P1 on the palm, coupler P1-C, C fixed on the distal phalanx.

    Loop closure: ``|C(theta1, theta2) - P1(theta_a)| = b`` with ``P1 = A + a e(theta_a)``.
    P1 lies on the side of the line A->C obtained by rotating A->C by ``branch`` x 90 degrees
    (-1 is the paper's convention, shared/DESIGN.md sect. 1). With the pivot at O this is
    :class:`~grasp_state_monitor.core.model.transmission.LinkageTransmission`.

    Attributes:
        l1: Proximal phalanx length |O O1| (m).
        pivot_x: Crank pivot A, palm frame x (m).
        pivot_y: Crank pivot A, palm frame y (m).
        a: Crank length |A P1| (m).
        b: Coupler length |P1 C| (m).
        c: Attachment distance |O1 C| on the distal phalanx (m).
        psi: Attachment angle: C is at ``-psi`` from the distal x axis (rad).
        branch: -1 or +1, the assembly branch.
        input_min: Lower travel limit of theta_a (rad, palm frame).
        input_max: Upper travel limit of theta_a (rad).
        stop_min: Lower limit of the coupler angle gamma (rad), see :meth:`coupler_angle`.
        stop_max: Upper limit of gamma (rad).
    """

    l1: float
    pivot_x: float
    pivot_y: float
    a: float
    b: float
    c: float
    psi: float
    branch: float = -1.0
    input_min: float = -math.inf
    input_max: float = math.inf
    stop_min: float = -math.inf
    stop_max: float = math.inf
    kind: str = 'crank'

    def points(self, theta1: ArrayLike, theta2: ArrayLike
               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Return ``(D, C, P1, y0sq, s)``: O1, C and P1 as arrays ``(..., 2)`` in the palm frame.

        ``y0sq <= 0`` where the chain does not assemble (then P1 is on the line A C);
        ``s = |A C|`` (m).
        """
        t1, t2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        dx, dy = self.l1 * np.cos(t1), self.l1 * np.sin(t1)
        phi = t1 + t2 - self.psi
        cx, cy = dx + self.c * np.cos(phi), dy + self.c * np.sin(phi)
        wx, wy = cx - self.pivot_x, cy - self.pivot_y
        s = np.hypot(wx, wy)
        with np.errstate(divide='ignore', invalid='ignore'):
            x0 = (self.a * self.a - self.b * self.b + s * s) / (2.0 * s)
            ux, uy = wx / s, wy / s
        y0sq = self.a * self.a - x0 * x0
        y0 = self.branch * np.sqrt(np.maximum(y0sq, 0.0))
        p1x = self.pivot_x + x0 * ux - y0 * uy
        p1y = self.pivot_y + x0 * uy + y0 * ux
        return (np.stack([dx, dy], -1), np.stack([cx, cy], -1), np.stack([p1x, p1y], -1),
                y0sq, s)

    def theta_a(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Return the input angle that closes the loop, in rad within (-pi, pi]; NaN if none."""
        _, _, p1, y0sq, _ = self.points(theta1, theta2)
        return self._crank_angle(p1, y0sq)

    def _crank_angle(self, p1: FloatArray, y0sq: FloatArray) -> FloatArray:
        """Return theta_a (rad) of the crank pin P1 of :meth:`points`, NaN off assembly."""
        th = np.arctan2(p1[..., 1] - self.pivot_y, p1[..., 0] - self.pivot_x)
        return np.where(y0sq > 0.0, th, np.nan)

    def gradient(self, theta1: ArrayLike, theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(d theta_a/d theta1, d theta_a/d theta2)`` by implicit differentiation.

        Differentiating ``|C - P1|^2 = b^2`` with ``dC/d theta1 = z x (C - O)``,
        ``dC/d theta2 = z x (C - O1)`` and ``dP1/d theta_a = z x (P1 - A)`` gives
        ``d theta_a/d theta_i = (C - Q_i) x (C - P1) / ((P1 - A) x (C - P1))`` with
        ``Q_1 = O``, ``Q_2 = O1``: the ratio of the moments of the coupler's line of force
        about the joint and about the crank pivot. Infinite at the toggle (crank and
        coupler aligned). For ``A = O``, ``ga1 = 1`` and ``ga2 = -R`` (paper eq. 3, 9).
        """
        d, c, p1, y0sq, _ = self.points(theta1, theta2)
        vx, vy = c[..., 0] - p1[..., 0], c[..., 1] - p1[..., 1]
        den = cross2(p1[..., 0] - self.pivot_x, p1[..., 1] - self.pivot_y, vx, vy)
        n1 = cross2(c[..., 0], c[..., 1], vx, vy)
        n2 = cross2(c[..., 0] - d[..., 0], c[..., 1] - d[..., 1], vx, vy)
        bad = ~(y0sq > 0.0)
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(bad, np.nan, n1 / den), np.where(bad, np.nan, n2 / den)

    def gradient_at(self, theta1: float, theta2: float) -> tuple[float, float]:
        """:meth:`gradient` at one state, in scalar arithmetic (NaN off assembly).

        The same construction as :meth:`points` and :meth:`gradient` (the cross-product
        ratios of eq. 9 generalised), without numpy's per-call overhead.

        >>> t = CrankTransmission(0.05, 0.0, 0.0, 0.02, 0.05, 0.02, 1.0)
        >>> ga = t.gradient_at(0.3, 0.4)
        >>> all(abs(u - float(v)) < 1e-12 for u, v in zip(ga, t.gradient(0.3, 0.4)))
        True
        """
        dx, dy = self.l1 * math.cos(theta1), self.l1 * math.sin(theta1)
        phi = theta1 + theta2 - self.psi
        cx, cy = dx + self.c * math.cos(phi), dy + self.c * math.sin(phi)
        wx, wy = cx - self.pivot_x, cy - self.pivot_y
        s = math.hypot(wx, wy)
        if s == 0.0:
            return math.nan, math.nan
        x0 = (self.a * self.a - self.b * self.b + s * s) / (2.0 * s)
        y0sq = self.a * self.a - x0 * x0
        if not y0sq > 0.0:
            return math.nan, math.nan
        ux, uy = wx / s, wy / s
        y0 = self.branch * math.sqrt(y0sq)
        p1x = self.pivot_x + x0 * ux - y0 * uy
        p1y = self.pivot_y + x0 * uy + y0 * ux
        vx, vy = cx - p1x, cy - p1y
        den = (p1x - self.pivot_x) * vy - (p1y - self.pivot_y) * vx
        n1 = cx * vy - cy * vx
        n2 = (cx - dx) * vy - (cy - dy) * vx
        if den == 0.0:
            return math.copysign(math.inf, n1), math.copysign(math.inf, n2)
        return n1 / den, n2 / den

    def coupler_angle(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Coupler angle gamma (rad): direction of P1->C minus theta_a, in (-pi, pi].

        The transmission's stop holds ``stop_min <= gamma <= stop_max``.
        """
        return self.angles(theta1, theta2)[1]

    def angles(self, theta1: ArrayLike, theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Return ``(theta_a, gamma)`` (rad): :meth:`theta_a` and :meth:`coupler_angle` at once.

        One construction of the chain; NaN where it does not assemble.
        """
        _, c, p1, y0sq, _ = self.points(theta1, theta2)
        crank = self._crank_angle(p1, y0sq)
        coupler = np.arctan2(c[..., 1] - p1[..., 1], c[..., 0] - p1[..., 0])
        return crank, _wrap(coupler - crank)

    def coupler_angle_gradient(self, theta1: ArrayLike,
                               theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(d gamma/d theta1, d gamma/d theta2)`` of :meth:`coupler_angle` (unitless).

        With ``v = C - P1`` (``|v| = b``), ``d gamma/d theta_i = v x dv/d theta_i / b^2 -
        ga_i`` and ``dv/d theta_i = z x (C - Q_i) - ga_i z x (P1 - A)`` (``Q_1 = O``,
        ``Q_2 = O1``). While the coupler rests on its stop, the finger moves only along
        ``grad gamma . d theta = 0``: one degree of freedom (the 2F-85's parallel pinch).
        """
        d, c, p1, _, _ = self.points(theta1, theta2)
        ga = self.gradient(theta1, theta2)
        vx, vy = c[..., 0] - p1[..., 0], c[..., 1] - p1[..., 1]
        rx, ry = p1[..., 0] - self.pivot_x, p1[..., 1] - self.pivot_y
        out = []
        joints: tuple[tuple[Any, Any], ...] = ((0.0, 0.0), (d[..., 0], d[..., 1]))
        for (qx, qy), g in zip(joints, ga, strict=True):
            # z x (x, y) = (-y, x)
            dvx = -(c[..., 1] - qy) + g * ry
            dvy = (c[..., 0] - qx) - g * rx
            out.append(cross2(vx, vy, dvx, dvy) / (vx * vx + vy * vy) - g)
        return out[0], out[1]

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping of this transmission (infinite limits left out)."""
        out: dict[str, Any] = {'type': 'crank', 'pivot_x': self.pivot_x,
                               'pivot_y': self.pivot_y, 'a': self.a, 'b': self.b,
                               'c': self.c, 'psi': self.psi, 'branch': int(self.branch)}
        for key in ('input_min', 'input_max', 'stop_min', 'stop_max'):
            if math.isfinite(getattr(self, key)):
                out[key] = getattr(self, key)
        return out


@dataclass(frozen=True)
class GradientTableTransmission:
    """theta_a and its gradient sampled on a (theta1, theta2) grid, interpolated bilinearly.

    The 2-D tables are row-major flat lists (one row per theta1 sample), so that they fit a
    ROS double array. There is no internal stop: describe the stop's effect in the table.

    Attributes:
        theta1_samples: Strictly increasing theta1 samples (rad), at least 2.
        theta2_samples: Strictly increasing theta2 samples (rad), at least 2.
        theta_a_samples: theta_a at the grid nodes (rad).
        ga1_samples: d theta_a / d theta1 at the grid nodes.
        ga2_samples: d theta_a / d theta2 at the grid nodes.
        input_min: Lower travel limit of theta_a (rad).
        input_max: Upper travel limit of theta_a (rad).
    """

    theta1_samples: tuple[float, ...]
    theta2_samples: tuple[float, ...]
    theta_a_samples: tuple[float, ...]
    ga1_samples: tuple[float, ...]
    ga2_samples: tuple[float, ...]
    input_min: float = -math.inf
    input_max: float = math.inf
    kind: str = 'gradient_table'

    def _interp(self, values: tuple[float, ...], theta1: ArrayLike,
                theta2: ArrayLike) -> FloatArray:
        x, y = np.asarray(self.theta1_samples), np.asarray(self.theta2_samples)
        grid = np.asarray(values, dtype=float).reshape(x.size, y.size)
        t1, t2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        i = np.clip(np.searchsorted(x, t1) - 1, 0, x.size - 2)
        j = np.clip(np.searchsorted(y, t2) - 1, 0, y.size - 2)
        u = np.clip((t1 - x[i]) / (x[i + 1] - x[i]), 0.0, 1.0)
        v = np.clip((t2 - y[j]) / (y[j + 1] - y[j]), 0.0, 1.0)
        return ((1 - u) * (1 - v) * grid[i, j] + u * (1 - v) * grid[i + 1, j]
                + (1 - u) * v * grid[i, j + 1] + u * v * grid[i + 1, j + 1])

    def theta_a(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Return the input angle, in rad, interpolated (clamped at the table's edges)."""
        return self._interp(self.theta_a_samples, theta1, theta2)

    def gradient(self, theta1: ArrayLike, theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(d theta_a/d theta1, d theta_a/d theta2)``, interpolated from the tables."""
        return (self._interp(self.ga1_samples, theta1, theta2),
                self._interp(self.ga2_samples, theta1, theta2))

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping of this transmission (infinite limits left out)."""
        out: dict[str, Any] = {
            'type': 'gradient_table',
            'theta1_samples': list(self.theta1_samples),
            'theta2_samples': list(self.theta2_samples),
            'theta_a_samples': list(self.theta_a_samples),
            'ga1_samples': list(self.ga1_samples),
            'ga2_samples': list(self.ga2_samples),
        }
        for key in ('input_min', 'input_max'):
            if math.isfinite(getattr(self, key)):
                out[key] = getattr(self, key)
        return out


@dataclass(frozen=True)
class CoaxialTransmission:
    """The paper's transmission as a planar one: the input pivots on the proximal axis.

    The paper's fingers (Table 1: a four-bar linkage, a tendon, any R(theta2) table) have an
    input coaxial with the proximal joint, so that ``theta_a = theta1 + alpha(theta2)`` with
    ``d alpha / d theta2 = -R(theta2)``: ``ga1 = 1`` and ``ga2 = -R`` (paper eq. 3, 4, 9),
    whatever theta1. R is the paper transmission's own (``factor``), exact at every theta2:
    no table is interpolated in between. There is no input travel limit and no stop.

    Attributes:
        factor: The paper's transmission, R(theta2) (paper eq. 3 or 4, or a table).
        input_min: Lower travel limit of theta_a (rad): none.
        input_max: Upper travel limit of theta_a (rad): none.
    """

    factor: Transmission
    input_min: float = -math.inf
    input_max: float = math.inf
    kind: str = 'coaxial'

    def alpha(self, theta2: ArrayLike) -> FloatArray:
        """Return ``theta_a - theta1`` (rad), the integral of -R from theta2 = 0.

        For a linkage the angle of the input link O P1 in the proximal frame (paper Fig. 4);
        for a tendon ``(r2 / r1) theta2``; for a table the integral of its linear
        interpolation (R held beyond its ends).
        """
        tr = self.factor
        th = np.asarray(theta2, dtype=float)
        if isinstance(tr, LinkageTransmission):
            p1 = tr.joints(th)[0]
            return np.arctan2(p1[..., 1], p1[..., 0])
        if isinstance(tr, TableTransmission):
            return -_table_integral(tr, th)
        return -tr.R(th) * th

    def theta_a(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Return the input angle ``theta1 + alpha(theta2)`` (rad)."""
        return np.asarray(theta1, dtype=float) + self.alpha(theta2)

    def gradient(self, theta1: ArrayLike, theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(d theta_a/d theta1, d theta_a/d theta2) = (1, -R(theta2))`` (paper eq. 9)."""
        t1, t2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        return np.ones(t1.shape), -self.factor.R(t2)

    def gradient_at(self, theta1: float, theta2: float) -> tuple[float, float]:
        """:meth:`gradient` at one state, as floats: ``(1, -R(theta2))``.

        >>> from grasp_state_monitor.core.model.transmission import TendonTransmission
        >>> CoaxialTransmission(TendonTransmission(1.0, 0.5)).gradient_at(0.3, 0.2)
        (1.0, 0.5)
        """
        return 1.0, -self.factor.R_at(theta2)

    def to_mapping(self) -> dict[str, Any]:
        """Return the paper transmission's mapping under ``type: coaxial`` (for digests)."""
        return {'type': 'coaxial', 'factor': self.factor.to_mapping()}


def _table_integral(tr: TableTransmission, theta2: FloatArray) -> FloatArray:
    """Integral (rad) from 0 to theta2 of R interpolated linearly (held beyond the ends)."""
    x = np.asarray(tr.theta2_samples, dtype=float)
    r = np.asarray(tr.R_samples, dtype=float)
    # Extend the table far beyond its ends with R held, then integrate the interpolant.
    x = np.concatenate([[min(x[0], 0.0) - 10.0], x, [max(x[-1], 0.0) + 10.0]])
    r = np.concatenate([r[:1], r, r[-1:]])
    nodes = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(x))])

    def primitive(t: FloatArray) -> FloatArray:
        j = np.clip(np.searchsorted(x, t, side='right') - 1, 0, x.size - 2)
        h = t - x[j]
        slope = (r[j + 1] - r[j]) / (x[j + 1] - x[j])
        out: FloatArray = nodes[j] + h * (r[j] + 0.5 * slope * h)
        return out

    return primitive(theta2) - primitive(np.zeros(()))


PlanarTransmission = CrankTransmission | GradientTableTransmission | CoaxialTransmission


def _wrap(angle: FloatArray) -> FloatArray:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# -- the finger ------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanarFinger:
    """A planar two-phalanx underactuated finger with a general transmission.

    Build it with :meth:`from_mapping` (validated) or :meth:`from_finger` (the paper's
    finger, exactly); the dataclass constructor performs no validation.

    Attributes:
        l1: Proximal phalanx length |O O1| (m).
        l2: End of the distal contact surface, as a contact location k2 (m).
        transmission: theta_a(theta1, theta2) and its gradient.
        proximal_spring: Spring at the proximal joint (T1).
        distal_spring: Spring at the distal joint (T2); a
            :class:`~grasp_state_monitor.core.model.finger.Spring` (the paper's, with the ranges
            the advisor may recommend within) for the paper's finger.
        proximal_surface: Contact surface of the proximal phalanx.
        distal_surface: Contact surface of the distal phalanx.
        friction: Static friction coefficient mu_s at the distal contact, >= 0.
        theta1_min: Lower limit of theta1 (rad).
        theta1_max: Upper limit of theta1 (rad).
        theta2_min: Lower limit of theta2 (rad).
        theta2_max: Upper limit of theta2 (rad).
        actuator: Actuation torque Ta on the input (N m) and its limits.
        proximal_map: Robot joint coordinate -> theta1.
        distal_map: Robot joint coordinate -> theta2.
        input_map: Robot input joint coordinate -> theta_a.
    """

    l1: float
    l2: float
    transmission: PlanarTransmission
    proximal_spring: JointSpring = JointSpring()
    distal_spring: JointSpring | Spring = JointSpring()
    proximal_surface: ContactSurface = ContactSurface()
    distal_surface: ContactSurface = ContactSurface()
    friction: float = 0.0
    theta1_min: float = 0.0
    theta1_max: float = math.pi / 2
    theta2_min: float = 0.0
    theta2_max: float = math.pi / 2
    actuator: Actuator = field(default_factory=Actuator)
    proximal_map: JointMap = JointMap()
    distal_map: JointMap = JointMap()
    input_map: JointMap = JointMap()

    # -- construction ----------------------------------------------------------------------

    @classmethod
    def from_mapping(cls, mapping: Any) -> PlanarFinger:
        """Build and validate a planar finger from a plain mapping (see the module docstring).

        Raises:
            FingerConfigError: naming the field and the rule broken.
        """
        m = _Fields(mapping, '')
        l1, l2 = m.number('l1', gt=0.0), m.number('l2', gt=0.0)
        limits = [_joint_range(m, f'theta{i}') for i in (1, 2)]
        friction = m.number('friction', default=0.0, ge=0.0)
        transmission = _planar_transmission(m.sub('transmission', required=True), l1)
        springs, surfaces, maps = m.sub('springs'), m.sub('surfaces'), m.sub('joint_map')
        spring1, spring2 = _joint_spring(springs.sub('proximal')), _joint_spring(
            springs.sub('distal'))
        springs.reject_unknown()
        surface1, surface2 = (_surface(surfaces.sub(w)) for w in ('proximal', 'distal'))
        surfaces.reject_unknown()
        if not surface2.start < l2:   # the distal contact surface runs from start to l2
            raise FingerConfigError(f'surfaces.distal.start: must be < l2 = {l2:g} (got '
                                    f'{surface2.start:g})')
        jmaps = [_joint_map(maps.sub(w)) for w in ('proximal', 'distal', 'input')]
        maps.reject_unknown()
        actuator = _actuator(m.sub('actuator'))
        m.reject_unknown()
        finger = cls(l1, l2, transmission, spring1, spring2, surface1, surface2, friction,
                     *limits[0], *limits[1], actuator, *jmaps)
        _check_transmission(finger)
        return finger

    @classmethod
    def from_finger(cls, finger: Finger, theta1_min: float = -math.inf,
                    theta1_max: float = math.inf) -> PlanarFinger:
        """Describe the paper's finger as a planar finger, exactly.

        Its transmission is the paper's R(theta2) on an input coaxial with the proximal
        joint (:class:`CoaxialTransmission`: ``ga1 = 1``, ``ga2 = -R``, paper eq. 9), its
        spring (with the advisor's ranges) is at the distal joint, and theta1 has no limits
        unless given: the paper's analysis does not depend on theta1 (paper sect. 3.1).
        """
        return cls(finger.l1, finger.l2, CoaxialTransmission(finger.transmission),
                   JointSpring(), finger.spring,
                   friction=finger.friction, theta1_min=theta1_min, theta1_max=theta1_max,
                   theta2_min=finger.theta2_min, theta2_max=finger.theta2_max,
                   actuator=finger.actuator)

    @property
    def theta1_free(self) -> bool:
        """Whether no answer depends on theta1: a coaxial input, no proximal spring or limit."""
        return (isinstance(self.transmission, CoaxialTransmission)
                and self.proximal_spring.stiffness == 0.0
                and self.theta1_min == -math.inf and self.theta1_max == math.inf)

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping that :meth:`from_mapping` rebuilds this finger from."""
        def spring(s: JointSpring | Spring) -> dict[str, float]:
            return {'stiffness': s.stiffness, 'rest_angle': s.rest_angle}

        def surface(s: ContactSurface) -> dict[str, float]:
            out = {'offset': s.offset, 'angle': s.angle}
            if s.start:
                out['start'] = s.start
            return out

        def jmap(j: JointMap) -> dict[str, float]:
            return {'sign': int(j.sign), 'offset': j.offset}

        return {
            'l1': self.l1, 'l2': self.l2,
            'transmission': self.transmission.to_mapping(),
            'springs': {'proximal': spring(self.proximal_spring),
                        'distal': spring(self.distal_spring)},
            'surfaces': {'proximal': surface(self.proximal_surface),
                         'distal': surface(self.distal_surface)},
            'friction': self.friction,
            'theta1_min': self.theta1_min, 'theta1_max': self.theta1_max,
            'theta2_min': self.theta2_min, 'theta2_max': self.theta2_max,
            'actuator': {'torque': self.actuator.torque,
                         'torque_min': self.actuator.torque_min,
                         'torque_max': self.actuator.torque_max},
            'joint_map': {'proximal': jmap(self.proximal_map), 'distal': jmap(self.distal_map),
                          'input': jmap(self.input_map)},
        }

    # -- transmission and joint torques ----------------------------------------------------

    def theta_a(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Return the input angle of the loop closure, in rad, at (theta1, theta2) (rad)."""
        return self.transmission.theta_a(theta1, theta2)

    def gradient(self, theta1: ArrayLike, theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(d theta_a/d theta1, d theta_a/d theta2)``, the generalised eq. 9 (unitless)."""
        return self.transmission.gradient(theta1, theta2)

    def transmission_factor(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Equivalent paper transmission factor ``R = -ga2 / ga1`` at (theta1, theta2).

        Equals :meth:`Finger.R` for a coaxial crank (paper eq. 3).
        """
        ga1, ga2 = self.gradient(theta1, theta2)
        with np.errstate(divide='ignore', invalid='ignore'):
            return -ga2 / ga1

    def joint_torques(self, theta1: ArrayLike, theta2: ArrayLike,
                      torque: float | None = None) -> tuple[FloatArray, FloatArray]:
        """Joint torques ``tau = Ta grad theta_a + [T1, T2]`` (N m), by virtual work.

        The generalisation of ``tau = T^-T t = [Ta, T2 - R Ta]`` (paper eq. 1, 9).

        Args:
            theta1: Proximal joint angle (rad).
            theta2: Distal joint angle (rad).
            torque: Actuation torque Ta on the input (N m); the configured Ta if None.
        """
        ta = self.actuator.torque if torque is None else float(torque)
        ga1, ga2 = self.gradient(theta1, theta2)
        tau1, tau2 = ta * ga1, ta * ga2
        if self.proximal_spring.stiffness != 0.0:
            tau1 = tau1 + self.proximal_spring.torque(theta1)
        if self.distal_spring.stiffness != 0.0:
            tau2 = tau2 + self.distal_spring.torque(theta2)
        return tau1, tau2

    # -- statics ---------------------------------------------------------------------------

    def jacobian(self, k1: ArrayLike, k2: ArrayLike, theta2: ArrayLike, mu: ArrayLike = 0.0,
                 mu1: ArrayLike = 0.0) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Entries ``(J11, J21, J22)`` of ``J = [[J11, 0], [J21, J22]]``, ``tau = J^T f``.

        By virtual work of the contact forces ``f_i (n_i + mu_i u_i)`` at the points
        ``offset_i n_i + k_i u_i`` of the surfaces (paper eq. 1-2 with offset pads)::

            J11 = k1 - mu1 offset1
            J22 = k2 - mu offset2
            J21 = J22 + l1 (cos(theta2 + angle2) + mu sin(theta2 + angle2))

        A normal force's moment arm about its joint is k itself (k is measured from the
        surface's point nearest the axis); the offset enters through the tangential
        (friction) force. For zero offsets and angles this is the paper's J.

        Args:
            k1: Proximal contact location (m).
            k2: Distal contact location (m).
            theta2: Distal joint angle (rad).
            mu: Signed friction ratio ft2 / f2 at the distal contact.
            mu1: Signed friction ratio ft1 / f1 at the proximal contact.
        """
        s1, s2 = self.proximal_surface, self.distal_surface
        phi = np.asarray(theta2, dtype=float)
        if s2.angle != 0.0:
            phi = phi + s2.angle
        k1a, k2a = np.asarray(k1, dtype=float), np.asarray(k2, dtype=float)
        if np.ndim(mu) == 0 and mu == 0.0:   # frictionless: the offset does not enter
            j22 = k2a
            j21 = j22 + self.l1 * np.cos(phi)
        else:
            mu = np.asarray(mu, dtype=float)
            j22 = k2a - mu * s2.offset
            j21 = j22 + self.l1 * (np.cos(phi) + mu * np.sin(phi))
        j11 = k1a if np.ndim(mu1) == 0 and mu1 == 0.0 else k1a - np.asarray(mu1) * s1.offset
        return j11, j21, j22

    def contact_forces(self, k1: ArrayLike, k2: ArrayLike, theta1: ArrayLike,
                       theta2: ArrayLike, mu: ArrayLike = 0.0, torque: float | None = None,
                       mu1: ArrayLike = 0.0) -> tuple[FloatArray, FloatArray]:
        """Return the normal contact forces ``(f1, f2) = J^-T tau`` (N), in closed form.

        ``f2 = tau2 / J22`` and ``f1 = (tau1 J22 - J21 tau2) / (J11 J22)`` with tau from
        :meth:`joint_torques` and J from :meth:`jacobian`; paper eq. 1-2 (eq. 10 without
        spring and friction). Arguments as there (m, rad, N m).
        """
        tau1, tau2 = self.joint_torques(theta1, theta2, torque)
        j11, j21, j22 = self.jacobian(k1, k2, theta2, mu, mu1)
        with np.errstate(divide='ignore', invalid='ignore'):
            return (tau1 * j22 - j21 * tau2) / (j11 * j22), tau2 / j22

    def contact_forces_at(self, k1: float, k2: float, theta1: float, theta2: float,
                          torque: float | None = None) -> tuple[float, float]:
        """:meth:`contact_forces` of one frictionless state, as floats (N).

        The live path's scalar fast path (a crank or coaxial transmission in scalar
        arithmetic, no numpy call): ``f2 = tau2 / J22``,
        ``f1 = (tau1 J22 - J21 tau2) / (J11 J22)`` with
        ``tau = Ta grad theta_a + [T1, T2]`` (paper eq. 1-2, 9 generalised). Other
        transmissions take the array path. NaN where the chain does not assemble; a zero
        moment arm gives inf or NaN as the array path does. Units m, rad, N m.
        """
        t = self.transmission
        if isinstance(t, GradientTableTransmission):
            a1, a2 = self.contact_forces(k1, k2, theta1, theta2, torque=torque)
            return float(a1), float(a2)
        ta = self.actuator.torque if torque is None else float(torque)
        ga1, ga2 = t.gradient_at(theta1, theta2)
        p, d = self.proximal_spring, self.distal_spring
        tau1 = ta * ga1 - p.stiffness * (theta1 - p.rest_angle)
        tau2 = ta * ga2 - d.stiffness * (theta2 - d.rest_angle)
        j22 = float(k2)
        j21 = j22 + self.l1 * math.cos(theta2 + self.distal_surface.angle)
        j11 = float(k1)
        with np.errstate(divide='ignore', invalid='ignore'):
            # numpy float64 division: inf / NaN at a zero arm, as the array path gives.
            f2 = np.float64(tau2) / j22
            f1 = np.float64(tau1 * j22 - j21 * tau2) / (j11 * j22)
        return float(f1), float(f2)

    def equilibrium_locus(self, theta1: ArrayLike, theta2: ArrayLike, mu: ArrayLike = 0.0,
                          torque: float | None = None) -> FloatArray:
        """Equilibrium contact location k2 = e(theta1, theta2) (m), distal contact only.

        The solution of f1 = 0: ``e = mu offset2 + l1 (cos phi + mu sin phi) tau2 /
        (tau1 - tau2)``, ``phi = theta2 + angle2``; for the paper's finger
        ``e = l1 (cos theta2 + mu sin theta2) (T2 - R Ta) / (Ta (1 + R) - T2)`` (eq. 6-8).
        ``inf`` where ``tau1 = tau2`` (the spring degeneracy of eq. 15).
        """
        tau1, tau2 = self.joint_torques(theta1, theta2, torque)
        s2 = self.distal_surface
        phi = np.asarray(theta2, dtype=float) + s2.angle
        mu = np.asarray(mu, dtype=float)
        den = tau1 - tau2
        with np.errstate(divide='ignore', invalid='ignore'):
            e = mu * s2.offset + self.l1 * (np.cos(phi) + mu * np.sin(phi)) * tau2 / den
        return np.where(den == 0.0, np.inf, e)

    def contact_point(self, phalanx: int, k: ArrayLike, theta1: ArrayLike,
                      theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Palm-frame point ``(x, y)`` (m) of the contact at location k (m) on phalanx 1 or 2."""
        t1 = np.asarray(theta1, dtype=float)
        if phalanx == 1:
            px, py = self.proximal_surface.point(k)
            angle, ox, oy = t1, 0.0, 0.0
        else:
            px, py = self.distal_surface.point(k)
            angle = t1 + np.asarray(theta2, dtype=float)
            ox, oy = self.l1 * np.cos(t1), self.l1 * np.sin(t1)
        c, s = np.cos(angle), np.sin(angle)
        return ox + c * px - s * py, oy + s * px + c * py

    # -- contact trajectories --------------------------------------------------------------

    def contact_family(self, radius: float = 0.0) -> ContactFamily:
        """Distal-only contact trajectories of a fixed point (radius 0) or circle (m).

        A point on the offset, inclined distal surface sits at
        ``(l1, 0) + Rot(theta2 + angle2) (k2, offset2)`` in the proximal frame: the paper's
        circle contact (eq. 16-17) of radius ``offset2 + radius`` at the shifted angle
        ``theta2 + angle2``. So the returned family takes and gives ``theta2 + angle2``
        (:meth:`trajectory` and :meth:`trajectory_state` do the shift); along a trajectory
        ``theta1 = phi - beta`` with phi fixed, as for the paper's finger.
        """
        return ContactFamily(self.l1, self.distal_surface.offset + radius)

    def trajectory(self, k2: ArrayLike, theta2: ArrayLike,
                   radius: float = 0.0) -> tuple[FloatArray, FloatArray]:
        """Return ``(dc, beta)`` of a distal state: its path, in m, and its place on it, in rad."""
        phi = np.asarray(theta2, dtype=float) + self.distal_surface.angle
        return self.contact_family(radius).to_param(np.asarray(k2, dtype=float), phi)

    def point_trajectory(self, k2: float, theta2: float, radius: float = 0.0
                         ) -> tuple[float, float]:
        """Return :meth:`trajectory` of one state (m, rad) as floats, value for value."""
        return self.contact_family(radius).point_param(k2, theta2 + self.distal_surface.angle)

    def trajectory_state(self, dc: ArrayLike, beta: ArrayLike,
                         radius: float = 0.0) -> tuple[FloatArray, FloatArray]:
        """Return ``(k2, theta2)`` (m, rad) at position ``beta`` of trajectory ``dc``."""
        k2, phi = self.contact_family(radius).to_state(np.asarray(dc, dtype=float),
                                                       np.asarray(beta, dtype=float))
        return k2, _wrap(phi - self.distal_surface.angle)

    # -- limits ----------------------------------------------------------------------------

    def input_margin(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Distance (rad) of theta_a to its nearer travel limit; < 0 beyond the travel."""
        return self._input_margin(self.theta_a(theta1, theta2))

    def _input_margin(self, theta_a: FloatArray) -> FloatArray:
        tr = self.transmission
        return np.minimum(theta_a - tr.input_min, tr.input_max - theta_a)

    def stop_margin(self, theta1: ArrayLike, theta2: ArrayLike) -> FloatArray:
        """Distance (rad) of the coupler angle to its nearer stop; ``inf`` without a stop."""
        tr = self.transmission
        if not isinstance(tr, CrankTransmission):
            return np.full(np.broadcast(np.asarray(theta1), np.asarray(theta2)).shape, np.inf)
        return self._stop_margin(tr.coupler_angle(theta1, theta2))

    def _stop_margin(self, gamma: FloatArray) -> FloatArray:
        tr = self.transmission
        assert isinstance(tr, CrankTransmission)
        return np.minimum(gamma - tr.stop_min, tr.stop_max - gamma)

    def reachable(self, theta1: ArrayLike, theta2: ArrayLike) -> NDArray[np.bool_]:
        """Whether (theta1, theta2) is inside the joint limits, the input travel and the stop."""
        return self.limits(theta1, theta2)[3]

    def limits(self, theta1: ArrayLike, theta2: ArrayLike
               ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """Return ``(theta_a, input margin, stop margin, reachable)`` in one construction.

        :meth:`theta_a`, :meth:`input_margin`, :meth:`stop_margin` and :meth:`reachable` at
        (theta1, theta2) (rad), the chain built once (a table of states costs one pass).
        """
        t1, t2 = np.asarray(theta1, dtype=float), np.asarray(theta2, dtype=float)
        tr = self.transmission
        with np.errstate(invalid='ignore'):
            if isinstance(tr, CrankTransmission):
                th, gamma = tr.angles(t1, t2)
                stop = self._stop_margin(gamma)
            else:
                th = self.theta_a(t1, t2)
                stop = np.full(np.broadcast(t1, t2).shape, np.inf)
            margin = self._input_margin(th)
            inside = ((t1 >= self.theta1_min) & (t1 <= self.theta1_max)
                      & (t2 >= self.theta2_min) & (t2 <= self.theta2_max))
            return (th, margin, stop, inside & (margin >= -LIMIT_TOLERANCE)
                    & (stop >= -LIMIT_TOLERANCE))


# -- validation ------------------------------------------------------------------------------

_PLANAR_TRANSMISSION_KEYS = {
    'crank': ('pivot_x', 'pivot_y', 'a', 'b', 'c', 'psi', 'branch', 'input_min', 'input_max',
              'stop_min', 'stop_max'),
    'gradient_table': ('theta1_samples', 'theta2_samples', 'theta_a_samples', 'ga1_samples',
                       'ga2_samples', 'input_min', 'input_max'),
}

#: Samples per joint of the grid on which :meth:`PlanarFinger.from_mapping` checks the chain.
CHECK_SAMPLES = 121


def _joint_range(m: _Fields, name: str) -> tuple[float, float]:
    lo = m.number(f'{name}_min', default=0.0, ge=-math.pi, le=math.pi)
    hi = m.number(f'{name}_max', default=math.pi / 2, ge=-math.pi, le=math.pi)
    if not lo < hi:
        raise FingerConfigError(f'{name}_min: must be < {name}_max (got {lo:.4g} >= {hi:.4g})')
    return lo, hi


def _sign(m: _Fields, key: str, default: float) -> float:
    value = m.number(key, default=default)
    if value not in (-1.0, 1.0):
        raise FingerConfigError(f'{m.name(key)}: must be -1 or 1 (got {value:g})')
    return value


def _limits(m: _Fields, name: str) -> tuple[float, float]:
    lo = -math.inf if m.get(f'{name}_min', None) is None else m.number(f'{name}_min')
    hi = math.inf if m.get(f'{name}_max', None) is None else m.number(f'{name}_max')
    if not lo < hi:
        raise FingerConfigError(
            f"{m.name(name + '_min')}: must be < {name}_max (got {lo:.4g} >= {hi:.4g})")
    return lo, hi


def _planar_transmission(m: _Fields, l1: float) -> PlanarTransmission:
    kind = m.text('type')
    if kind not in _PLANAR_TRANSMISSION_KEYS:
        raise FingerConfigError(
            f"{m.name('type')}: must be one of crank, gradient_table (got {kind!r})")
    # Fields of the other types may be present (ROS declares them all) and are ignored, as
    # are those of the paper finger's tendon and R table.
    others = (*(k for t, keys in _PLANAR_TRANSMISSION_KEYS.items() if t != kind
                for k in keys), 'r1', 'r2', 'R_samples')
    result: PlanarTransmission
    if kind == 'crank':
        result = CrankTransmission(
            l1, m.number('pivot_x'), m.number('pivot_y'), m.number('a', gt=0.0),
            m.number('b', gt=0.0), m.number('c', gt=0.0),
            m.number('psi', ge=-2 * math.pi, le=2 * math.pi), _sign(m, 'branch', -1.0),
            *_limits(m, 'input'), *_limits(m, 'stop'))
    else:
        result = _gradient_table(m)
    m.reject_unknown(others)
    return result


def _increasing(m: _Fields, key: str) -> tuple[float, ...]:
    values = m.numbers(key)
    if len(values) < 2 or any(b <= a for a, b in itertools.pairwise(values)):
        raise FingerConfigError(
            f'{m.name(key)}: must be at least 2 strictly increasing angles (rad)')
    return values


def _gradient_table(m: _Fields) -> GradientTableTransmission:
    th1, th2 = _increasing(m, 'theta1_samples'), _increasing(m, 'theta2_samples')
    tables = []
    for key in ('theta_a_samples', 'ga1_samples', 'ga2_samples'):
        values = m.numbers(key)
        if len(values) != len(th1) * len(th2):
            raise FingerConfigError(
                f'{m.name(key)}: needs len(theta1_samples) x len(theta2_samples) = '
                f'{len(th1) * len(th2)} values, row-major by theta1 (got {len(values)})')
        tables.append(values)
    theta_a, ga1, ga2 = tables
    input_min, input_max = _limits(m, 'input')
    return GradientTableTransmission(th1, th2, theta_a, ga1, ga2, input_min, input_max)


def _joint_spring(m: _Fields) -> JointSpring:
    spring = JointSpring(m.number('stiffness', default=0.0, ge=0.0),
                         m.number('rest_angle', default=0.0))
    m.reject_unknown()
    return spring


def _surface(m: _Fields) -> ContactSurface:
    offset = m.number('offset', default=0.0)
    angle = m.number('angle', default=0.0)
    if not abs(angle) < math.pi / 2:
        raise FingerConfigError(
            f"{m.name('angle')}: must lie within (-pi/2, pi/2) so that the surface faces "
            f'the object side (got {angle:.4g})')
    start = m.number('start', default=0.0, ge=0.0)
    m.reject_unknown()
    return ContactSurface(offset, angle, start)


def _joint_map(m: _Fields) -> JointMap:
    jmap = JointMap(_sign(m, 'sign', 1.0), m.number('offset', default=0.0))
    m.reject_unknown()
    return jmap


def _check_transmission(finger: PlanarFinger) -> None:
    """Check the chain over the joint box: it assembles, its gradient is finite where reachable.

    A crank without input travel limits and stop must assemble over the whole joint box (as
    the paper's linkage, :meth:`LinkageTransmission.check`); with them, the states where it
    does not assemble are unreachable, but some state must be reachable.
    """
    tr = finger.transmission
    t1, t2 = np.meshgrid(np.linspace(finger.theta1_min, finger.theta1_max, CHECK_SAMPLES),
                         np.linspace(finger.theta2_min, finger.theta2_max, CHECK_SAMPLES),
                         indexing='ij')
    if isinstance(tr, CrankTransmission):
        _check_assembly(tr, t1, t2)
    elif isinstance(tr, GradientTableTransmission):
        _check_table_covers(finger, tr)
    reachable = finger.reachable(t1, t2)
    if not reachable.any():
        raise FingerConfigError(
            'transmission: no state of the joint ranges is reachable within the input travel '
            '[input_min, input_max] and the stop [stop_min, stop_max]')
    ga1, ga2 = finger.gradient(t1, t2)
    bad = reachable & ~(np.isfinite(ga1) & np.isfinite(ga2))
    if bad.any():
        i = np.unravel_index(int(np.argmax(bad)), bad.shape)
        raise FingerConfigError(
            f'transmission: d theta_a / d theta is not finite (toggle) at theta1 = '
            f'{t1[i]:.3f}, theta2 = {t2[i]:.3f} rad, inside the reachable range')


def _check_assembly(tr: CrankTransmission, t1: FloatArray, t2: FloatArray) -> None:
    limited = any(math.isfinite(v) for v in (tr.input_min, tr.input_max, tr.stop_min,
                                             tr.stop_max))
    _, _, _, y0sq, s = tr.points(t1, t2)
    bad = ~(y0sq > 0.0)
    if bad.any() and not limited:
        i = np.unravel_index(int(np.argmax(bad)), bad.shape)
        raise FingerConfigError(
            f'transmission: crank chain cannot be assembled at theta1 = {t1[i]:.3f}, '
            f'theta2 = {t2[i]:.3f} rad: |A C| = {s[i]:.4g} must lie strictly within '
            f'(|a - b|, a + b) = ({abs(tr.a - tr.b):.4g}, {tr.a + tr.b:.4g})')


def _check_table_covers(finger: PlanarFinger, tr: GradientTableTransmission) -> None:
    for i, samples in ((1, tr.theta1_samples), (2, tr.theta2_samples)):
        lo, hi = getattr(finger, f'theta{i}_min'), getattr(finger, f'theta{i}_max')
        if lo < samples[0] - 1e-12 or hi > samples[-1] + 1e-12:
            raise FingerConfigError(
                f'transmission.theta{i}_samples: must cover the joint range [{lo:.4g}, '
                f'{hi:.4g}] rad (table spans [{samples[0]:.4g}, {samples[-1]:.4g}])')


def as_planar(finger: Finger | PlanarFinger) -> PlanarFinger:
    """Return the one model of a finger: a planar finger, or the paper's as a planar one.

    The paper's finger's model is its exact :meth:`PlanarFinger.from_finger`, built once
    and kept on the finger object.

    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> as_planar(f) is as_planar(f), as_planar(f).theta1_free
    (True, True)
    """
    if isinstance(finger, PlanarFinger):
        return finger
    kept: PlanarFinger | None = finger.__dict__.get('_planar_model')
    if kept is None:
        kept = PlanarFinger.from_finger(finger)
        object.__setattr__(finger, '_planar_model', kept)
    return kept
