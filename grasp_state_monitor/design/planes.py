"""The design tool's one adapter to the plane code: planes, forces and linkage points.

Everything the design tool needs from the plane code goes through this module, so that a
change of the core's module names is a change here only. It calls the public API:

* :meth:`~grasp_state_monitor.core.plane.plane.GraspPlane.compute` and
  :meth:`~grasp_state_monitor.core.plane.plane.GraspPlane.lookup` (the paper's finger),
  :func:`~grasp_state_monitor.core.plane.slices.slice_plane` with
  :func:`~grasp_state_monitor.core.plane.slices.reference_theta1` (a planar finger's theta1
  slices); of a plane it reads ``outcome``, ``f2``, ``k2_over_l2``, ``theta2``, ``torque``
  and ``fractions()``;
* :func:`~grasp_state_monitor.core.model.statics.contact_forces` and
  :meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.contact_forces` (the two-contact
  forces over k1);
* :meth:`~grasp_state_monitor.core.model.finger.Finger.R` and
  :meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.transmission_factor`;
* the linkage's joints: :meth:`LinkageTransmission.joints
  <grasp_state_monitor.core.model.transmission.LinkageTransmission.joints>` and
  :meth:`CrankTransmission.points
  <grasp_state_monitor.core.model.planar.CrankTransmission.points>`.

A :class:`PlaneSample` holds one plane (a planar finger has one per theta1 slice) with the
arrays the objectives of :mod:`grasp_state_monitor.core.design` take. Units: m, rad, N.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

from grasp_state_monitor.core.model.planar import CrankTransmission
from grasp_state_monitor.core.model.statics import contact_forces
from grasp_state_monitor.core.model.transmission import LinkageTransmission
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.core.plane.slices import reference_theta1, slice_plane
from grasp_state_monitor.supervision.supervisor import FingerSettings
import numpy as np
from numpy.typing import NDArray

__all__ = ['PlaneSample', 'finger_planes', 'linkage_joints', 'outcome_fractions',
           'predicted_outcomes',
           'slice_angles', 'transmission_factor']

FloatArray = NDArray[np.float64]
#: theta2 samples (over the joint range) of the transmission factor and the linkage angle.
CURVE_SAMPLES = 721


@dataclass(frozen=True)
class PlaneSample:
    """One plane of a design with its two-contact forces.

    Attributes:
        plane: The grasp-state plane (a planar finger's slice at ``theta1``).
        theta1: The slice's theta1 (rad); NaN for the paper's finger.
        f1: Proximal force (N) over (k1, theta2, k2): shape (K, M, N).
        f2: Distal force (N) over the same states, shape (K, M, N).
    """

    plane: GraspPlane
    theta1: float
    f1: FloatArray
    f2: FloatArray

    @property
    def theta2_range(self) -> tuple[float, float]:
        """The plane's joint range (theta2_min, theta2_max) (rad)."""
        return self.plane.finger.theta2_min, self.plane.finger.theta2_max


def slice_angles(settings: FingerSettings, slices: int) -> list[float]:
    """theta1 (rad) of a design's planes: NaN for the paper's finger.

    A planar finger: the reference theta1 (the middle of the range) for one slice, else
    ``slices`` angles evenly over the proximal joint range, its limits included.
    """
    planar = settings.planar
    if planar is None:
        return [math.nan]
    if slices <= 1:
        return [reference_theta1(planar)]
    return [float(t) for t in np.linspace(planar.theta1_min, planar.theta1_max, slices)]


def finger_planes(settings: FingerSettings, steps: int, slices: int = 3,
                  k1_steps: int = 10) -> list[PlaneSample]:
    """Compute a design's planes (``steps`` x ``steps``) and its two-contact forces.

    Args:
        settings: The finger, as the node's parameters build it.
        steps: Grid cells along k2/l2 and along theta2.
        slices: theta1 slices of a planar finger (:func:`slice_angles`).
        k1_steps: Cells along k1 over (0, l1] of the two-contact forces (cell-centred).
    """
    out = []
    for theta1 in slice_angles(settings, slices):
        if settings.planar is None:
            plane = GraspPlane.compute(settings.finger, settings.shape, steps, steps)
        else:
            plane = slice_plane(settings.planar, settings.shape, theta1, steps, steps)
        f1, f2 = _two_contact_forces(settings, plane, theta1, k1_steps)
        out.append(PlaneSample(plane, theta1, f1, f2))
    return out


def _two_contact_forces(settings: FingerSettings, plane: GraspPlane, theta1: float,
                        k1_steps: int) -> tuple[FloatArray, FloatArray]:
    """f1, f2 (N) over k1 (cell-centred on (0, l1]) x the plane's (theta2, k2) grid."""
    finger = settings.finger
    k1 = ((np.arange(k1_steps) + 0.5) / k1_steps * finger.l1)[:, None, None]
    k2 = (plane.k2_over_l2 * finger.l2)[None, None, :]
    th = plane.theta2[None, :, None]
    if settings.planar is None:
        f1, f2 = contact_forces(finger, k1, k2, th, torque=plane.torque)
    else:
        f1, f2 = settings.planar.contact_forces(k1, k2, theta1, th)
    shape = (k1_steps, plane.theta2.size, plane.k2_over_l2.size)
    return (np.broadcast_to(np.asarray(f1, dtype=float), shape),
            np.broadcast_to(np.asarray(f2, dtype=float), shape))


def _curve(settings: FingerSettings) -> FloatArray:
    finger = settings.finger
    return np.linspace(finger.theta2_min, finger.theta2_max, CURVE_SAMPLES)


def transmission_factor(settings: FingerSettings, theta1: float) -> FloatArray:
    """R over the joint range (paper eq. 3, 4 or the generalised eq. 9 at ``theta1`` rad)."""
    th = _curve(settings)
    if settings.planar is None:
        return np.asarray(settings.finger.R(th), dtype=float)
    return np.asarray(settings.planar.transmission_factor(theta1, th), dtype=float)


def linkage_joints(settings: FingerSettings,
                   theta1: float) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """Return the four-bar's (O1, P2, P1) over the joint range, shape (S, 2) each; None if none.

    O1 is the distal joint, P2 the coupler's joint on the distal link (C of a crank), P1 the
    coupler's joint on the input link. A tendon or an R table has no linkage: None.
    """
    th = _curve(settings)
    planar = settings.planar
    if planar is not None:
        if not isinstance(planar.transmission, CrankTransmission):
            return None
        o1, c, p1, _, _ = planar.transmission.points(np.full_like(th, theta1), th)
        return o1, c, p1
    transmission = settings.finger.transmission
    if not isinstance(transmission, LinkageTransmission):
        return None
    p1, p2, _ = transmission.joints(th)
    o1 = np.broadcast_to(np.array([settings.finger.l1, 0.0]), p1.shape)
    return o1, p2, p1


def predicted_outcomes(settings: FingerSettings, starts: Sequence[tuple[float, float]],
                       steps: int = 200) -> list[Outcome]:
    """Return the plane's outcome (``steps`` x ``steps``) of each start (k2/l2, theta2 rad).

    A planar finger's starts are looked up on its reference slice.
    """
    plane = finger_planes(settings, steps, slices=1, k1_steps=1)[0].plane
    return [plane.lookup(u * settings.finger.l2, th) for u, th in starts]


def outcome_fractions(samples: Sequence[PlaneSample]) -> dict[str, float]:
    """Return the share of the planes' cells in each outcome (mean over the planes)."""
    shares = [s.plane.fractions() for s in samples]
    return {o.value: sum(f[o.value] for f in shares) / len(shares) for o in Outcome}
