"""The hand's mirror plane: where a finger's pad meets the opposing finger's pad.

A parallel gripper such as the Robotiq 2F-85 has two fingers that are mirror images of each
other about the hand's mid-plane, driven by one motor. Closed on nothing, both fingers reach
the mid-plane together and their pads press on each other there. By the symmetry, the other
pad acts on this one as a frictionless wall in the mid-plane: the forces of the two pads on
each other are opposite (Newton) and mirror images (symmetry), so their component along the
plane vanishes. A tactile pad reports that wall as a contact, although no object is there.

In the finger's palm frame (the plane of :class:`~grasp_state_monitor.core.model.planar.
PlanarFinger`) the mid-plane is the line ``n . p + d = 0``, ``n`` a unit normal pointing to
the finger's side and ``d > 0`` its distance from the proximal joint axis. The distal pad's
surface is straight, so of all its points the one nearest the mid-plane is one of its ends
(where it begins, ``start``, or its tip, ``l2``): that is where the pads meet first.
:func:`pad_end_gap` gives that end and its distance to the plane, :func:`pads_touch` whether
a contact is the other pad, and :func:`wall_balance` the forces of an object and of the
other pad on one distal pad, by the virtual work of both contacts. Lengths m, angles rad,
forces N, torques N m.

Example (the 2F-85's right finger as in ``config/robotiq_2f85.yaml``: open, its pad lies
42.7 mm from the mid-plane; closed on nothing, its tip is on it):

    >>> from grasp_state_monitor.core.model.planar import (
    ...     CoaxialTransmission, ContactSurface, PlanarFinger)
    >>> from grasp_state_monitor.core.model.transmission import TendonTransmission
    >>> plane = MirrorPlane.from_values([0.64360, -0.76536, 0.0132])
    >>> finger = PlanarFinger(0.05749, 0.04452,
    ...                       CoaxialTransmission(TendonTransmission(0.01, 0.01)),
    ...                       distal_surface=ContactSurface(0.0075, 0.6992, 0.00702))
    >>> round(pad_end_gap(finger, plane, 0.0, 0.0)[0], 4)
    0.0427
    >>> gap, end = pad_end_gap(finger, plane, 0.779, -0.753)
    >>> round(gap * 1e3, 2), end
    (-0.04, 0.04452)
    >>> round(pads_touch(finger, plane, 0.779, -0.753, 0.0418, 0.0015, 0.003) * 1e3, 2)
    -0.04
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

from grasp_state_monitor.core.model.planar import PlanarFinger

__all__ = ['MirrorPlane', 'pad_end_gap', 'pads_touch', 'point_gap', 'wall_balance']


@dataclass(frozen=True)
class MirrorPlane:
    """The hand's mid-plane in a finger's palm frame: the line ``n . p + d = 0``.

    Attributes:
        normal_x: x of the unit normal, towards the finger.
        normal_y: y of the unit normal.
        distance: Distance (m) of the proximal joint axis from the plane, > 0.
    """

    normal_x: float
    normal_y: float
    distance: float

    @classmethod
    def from_values(cls, values: Sequence[float]) -> MirrorPlane:
        """Return the plane of ``[n_x, n_y, d]``, the normal normalised (m).

        Raises:
            ValueError: unless there are three finite values, a normal of nonzero length and
                ``d > 0`` (the finger's joint lies on its own side of the plane).
        """
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise ValueError(f'needs three finite values [n_x, n_y, d] (got {list(values)})')
        nx, ny, d = (float(v) for v in values)
        length = math.hypot(nx, ny)
        if length == 0.0:
            raise ValueError('the normal (n_x, n_y) must not be zero')
        if not d > 0.0:
            raise ValueError(f'd must be > 0 m, the joint on its own side (got {d})')
        return cls(nx / length, ny / length, d)

    def gap(self, x: float, y: float) -> float:
        """Return the signed distance (m) of the palm-frame point (x, y) (m) from the plane.

        Positive on the finger's side.
        """
        return self.normal_x * x + self.normal_y * y + self.distance


def point_gap(finger: PlanarFinger, plane: MirrorPlane, theta1: float, theta2: float,
              k: float) -> float:
    """Return the signed distance (m) of the distal pad's point at ``k`` (m) from the plane.

    Negative past it. The point is that of
    :meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.contact_point`, in scalars:
    the distal joint plus ``offset`` along the surface's normal and ``k`` along it, the
    surface at ``theta1 + theta2 + angle``. Angles in rad.
    """
    at, along = _surface_gap(finger, plane, theta1, theta2)
    return at + k * along


def _surface_gap(finger: PlanarFinger, plane: MirrorPlane, theta1: float,
                 theta2: float) -> tuple[float, float]:
    """Return the gap (m) of the distal surface's point at k = 0 and its change per metre."""
    surface = finger.distal_surface
    phi = theta1 + theta2 + surface.angle
    c, s = math.cos(phi), math.sin(phi)
    nx, ny = plane.normal_x, plane.normal_y
    x = finger.l1 * math.cos(theta1) - surface.offset * s
    y = finger.l1 * math.sin(theta1) + surface.offset * c
    return nx * x + ny * y + plane.distance, nx * c + ny * s


def pad_end_gap(finger: PlanarFinger, plane: MirrorPlane, theta1: float,
                theta2: float) -> tuple[float, float]:
    """Return ``(gap (m), k (m))`` of the distal pad's end nearest the plane.

    The ends are the surface's ``start`` and its tip ``l2`` (module docstring); the gap is
    the signed distance of that end from the plane, negative past it. Angles in rad.
    """
    at, along = _surface_gap(finger, plane, theta1, theta2)
    start, tip = finger.distal_surface.start, finger.l2
    return (at + tip * along, tip) if along < 0.0 else (at + start * along, start)


def pads_touch(finger: PlanarFinger, plane: MirrorPlane, theta1: float, theta2: float,
               k2: float, gap: float, span: float) -> float:
    """Return the pad end's gap (m) if the distal contact at ``k2`` (m) is the other pad, else NaN.

    It is when the pad's end nearest the plane lies within ``gap`` (m) of it, or past it
    (:func:`pad_end_gap`), and the contact lies within ``span`` (m) of that end, where the
    pads meet first. A contact elsewhere on the pad is taken for an object: with the end
    past the plane, the mirror pads cross where the pad crosses it, but so does a thin
    object pinched between pads whose tips touch. Angles in rad.
    """
    end_gap, end = pad_end_gap(finger, plane, theta1, theta2)
    return end_gap if end_gap <= gap and abs(k2 - end) <= span else math.nan


def _gap_gradient(finger: PlanarFinger, plane: MirrorPlane, theta1: float, theta2: float,
                  k: float) -> tuple[float, float]:
    """Return ``(d gap/d theta1, d gap/d theta2)`` (m/rad) of the distal pad's point at ``k``.

    The derivatives of :func:`point_gap`: the point is ``l1 (cos theta1, sin theta1) +
    offset v + k u``, u and v the surface's direction and normal at ``theta1 + theta2 +
    angle``.
    """
    surface = finger.distal_surface
    phi = theta1 + theta2 + surface.angle
    c, s = math.cos(phi), math.sin(phi)
    nx, ny = plane.normal_x, plane.normal_y
    d2 = nx * (-surface.offset * c - k * s) + ny * (-surface.offset * s + k * c)
    return nx * -finger.l1 * math.sin(theta1) + ny * finger.l1 * math.cos(theta1) + d2, d2


def wall_balance(finger: PlanarFinger, plane: MirrorPlane, theta1: float, theta2: float,
                 k2: float, k_wall: float, torque: float | None = None) -> tuple[float, float]:
    """Return ``(f2, w)`` (N): the object's force at ``k2``, the other pad's at ``k_wall``.

    A distal pad touching a fixed object at ``k2`` (m) and the other finger's pad at
    ``k_wall`` (m) (no proximal contact) cannot move: the virtual work of both contacts
    balances the joint torques ``tau`` of
    :meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.joint_torques` (paper eq. 1-2
    with a second distal contact), two equations for the two forces::

        tau1 = J21 f2 + Jw1 w,   tau2 = J22 f2 + Jw2 w

    with the object's ``J21``, ``J22`` of
    :meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.jacobian` (frictionless) and
    the other pad's ``Jw = -d gap/d theta``: the other pad is the frictionless wall of the
    mirror plane (module docstring), its force along the plane's normal. A negative ``w``:
    the pads would part, and the finger is that of one contact; a negative ``f2`` with a
    positive ``w``: the other pad pushes this one off the object. NaN where the two
    contacts do not hold the finger (the same moment arms). Angles rad, Ta in N m (the
    configured Ta if None).

    Example: a state on the equilibrium locus (f1 = 0) needs no second contact, ``w`` = 0,
    and the object's force is that of one contact:

        >>> from grasp_state_monitor.core.model.planar import CoaxialTransmission, PlanarFinger
        >>> from grasp_state_monitor.core.model.transmission import TendonTransmission
        >>> finger = PlanarFinger(0.1, 0.1, CoaxialTransmission(TendonTransmission(0.01, 0.005)))
        >>> plane = MirrorPlane.from_values([0.0, -1.0, 0.12])
        >>> k2 = float(finger.equilibrium_locus(0.4, 0.5, torque=1.0))
        >>> round(k2, 4)
        0.0878
        >>> [round(f, 2) + 0.0 for f in wall_balance(finger, plane, 0.4, 0.5, k2, 0.1, 1.0)]
        [5.7, 0.0]
        >>> round(float(finger.contact_forces(0.0, k2, 0.4, 0.5, torque=1.0)[1]), 2)
        5.7
    """
    tau1, tau2 = (float(t) for t in finger.joint_torques(theta1, theta2, torque))
    _, j21, j22 = (float(j) for j in finger.jacobian(0.0, k2, theta2))
    g1, g2 = _gap_gradient(finger, plane, theta1, theta2, k_wall)
    jw1, jw2 = -g1, -g2
    det = j21 * jw2 - j22 * jw1
    if det == 0.0 or not math.isfinite(det):
        return math.nan, math.nan
    return (tau1 * jw2 - jw1 * tau2) / det, (j21 * tau2 - j22 * tau1) / det
