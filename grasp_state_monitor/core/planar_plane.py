"""The grasp-state plane of a planar finger at one theta1 slice.

The paper's plane (Figs. 9-12, :class:`~grasp_state_monitor.core.plane.GraspPlane`) is one
raster over (k2, theta2) because its finger's transmission does not depend on theta1. A
:class:`~grasp_state_monitor.core.planar.PlanarFinger`'s does (the Robotiq 2F-85's input
gradient changes with theta1), and its slides move theta1 and theta2 together, so its plane
is a family of slices: :func:`planar_plane` computes the slice at a given theta1, the
outcome of a distal-only contact starting at each (k2, theta2) with the proximal joint at
that theta1. The node's image and the command line show the slice of the live theta1 (or
the one the user names).

API::

    plane = planar_plane(finger, theta1, radius=0.0, torque=None,
                         k2_steps=200, theta2_steps=200)
    plane.outcome      # (theta2_steps, k2_steps) Outcome codes, as GraspPlane.outcome
    plane.reachable    # same shape: inside the joint ranges, the input travel, the stop,
                       # and on the distal surface (k2 >= its start)
    plane.lookup(k2, theta2) -> Outcome

The grid is GraspPlane's: cell-centred, ``k2/l2 = (i + 1/2) / N``, ``theta2 = theta2_min +
(j + 1/2) (theta2_max - theta2_min) / M``, arrays indexed ``[theta2 index, k2 index]``.
Cells outside the reachable set hold :data:`UNREACHABLE` (not an outcome code). Outcomes are
those of :func:`~grasp_state_monitor.core.planar_prediction.predict_planar` cell for cell
(:func:`~grasp_state_monitor.core.planar_kernel.classify_many`). Units: m, rad, N m.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.planar_kernel import classify_many
from grasp_state_monitor.core.planar_sliding import EVENT_INPUT_LIMIT, EVENT_STOP
from grasp_state_monitor.core.sliding import EVENT_BASE, EVENT_EXIT, event_outcome_codes
from grasp_state_monitor.errors import GraspStateError
import numpy as np
from numpy.typing import NDArray

__all__ = ['UNREACHABLE', 'PlanarPlane', 'PlanarPlaneError', 'planar_plane']

FloatArray = NDArray[np.float64]
#: Raster value of a cell outside the reachable set (no outcome).
UNREACHABLE = 255


class PlanarPlaneError(GraspStateError, ValueError):
    """A planar plane cannot be computed with the arguments given (the message names one)."""


@dataclass(frozen=True)
class PlanarPlane:
    """One theta1 slice of a planar finger's grasp-state plane (module docstring).

    Attributes:
        finger: The planar finger.
        theta1: The slice's proximal joint angle (rad).
        radius: Object radius (m); 0 for a point.
        torque: Actuation torque Ta on the input (N m).
        k2_over_l2: Grid of k2 / l2, shape (N,).
        theta2: Grid of theta2 (rad), shape (M,).
        outcome: Outcome codes (:attr:`Outcome.code`), :data:`UNREACHABLE` outside the
            reachable set, shape (M, N).
        reachable: Whether each cell is reachable (joint ranges, input travel, stop) and on
            the distal surface (k2 >= its start), shape (M, N).
        equilibrium: Equilibrium locus e / l2 at this theta1 over ``theta2`` (mu = 0), NaN
            where undefined, shape (M,).
    """

    finger: PlanarFinger
    theta1: float
    radius: float
    torque: float
    k2_over_l2: FloatArray
    theta2: FloatArray
    outcome: NDArray[np.uint8]
    reachable: NDArray[np.bool_]
    equilibrium: FloatArray

    def lookup(self, k2: float, theta2: float) -> Outcome | None:
        """Outcome of the cell holding (k2 (m), theta2 (rad)), clamped; None if unreachable."""
        n, m = self.k2_over_l2.size, self.theta2.size
        f = self.finger
        i = int((theta2 - f.theta2_min) / (f.theta2_max - f.theta2_min) * m)
        j = int(k2 / f.l2 * n)
        code = int(self.outcome[min(max(i, 0), m - 1), min(max(j, 0), n - 1)])
        return None if code == UNREACHABLE else Outcome.from_code(code)

    def fractions(self) -> dict[str, float]:
        """Fraction of the reachable cells in each outcome (every outcome listed)."""
        codes = self.outcome[self.reachable]
        counts = np.bincount(codes.astype(np.int64), minlength=len(Outcome))
        total = max(float(codes.size), 1.0)
        return {o.value: float(counts[o.code]) / total for o in Outcome}


def outcome_codes(event: NDArray[np.int64], direction: NDArray[np.int8]) -> NDArray[np.uint8]:
    """Outcome codes of planar march ends (the transmission's events included)."""
    paper = np.where((event == EVENT_STOP) | (event == EVENT_INPUT_LIMIT), EVENT_EXIT, event)
    codes = event_outcome_codes(paper, direction)
    codes[event == EVENT_STOP] = Outcome.STABLE_TRANSMISSION_STOP.code
    codes[event == EVENT_INPUT_LIMIT] = Outcome.STABLE_INPUT_LIMIT.code
    return codes


def planar_plane(finger: PlanarFinger, theta1: float, radius: float = 0.0,
                 torque: float | None = None, k2_steps: int = 200,
                 theta2_steps: int = 200) -> PlanarPlane:
    """Compute the theta1 slice of a planar finger's plane (see the module docstring).

    Args:
        finger: The planar finger.
        theta1: Proximal joint angle of the slice (rad), within the finger's theta1 range.
        radius: Radius of a circular object (m), >= 0; 0 for a point.
        torque: Actuation torque Ta on the input (N m); the configured Ta if None.
        k2_steps: Grid cells along k2 / l2 (>= 2).
        theta2_steps: Grid cells along theta2 (>= 2).

    Raises:
        PlanarPlaneError: naming the argument that is out of range.
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    for name, value in (('k2_steps', k2_steps), ('theta2_steps', theta2_steps)):
        if int(value) != value or value < 2:
            raise PlanarPlaneError(f'{name}: must be an integer >= 2 (got {value!r})')
    if not (math.isfinite(theta1) and finger.theta1_min <= theta1 <= finger.theta1_max):
        raise PlanarPlaneError(f'theta1: must lie in [{finger.theta1_min:.4g}, '
                               f'{finger.theta1_max:.4g}] rad (got {theta1!r})')
    if not (math.isfinite(radius) and radius >= 0.0):
        raise PlanarPlaneError(f'radius: must be >= 0 (got {radius!r})')
    if not (math.isfinite(ta) and ta > 0.0):
        raise PlanarPlaneError(f'torque: must be > 0 (got {ta!r})')
    u = (np.arange(k2_steps) + 0.5) / k2_steps
    span = finger.theta2_max - finger.theta2_min
    th2 = np.asarray(finger.theta2_min + (np.arange(theta2_steps) + 0.5) * (span / theta2_steps),
                     dtype=np.float64)
    kk, tt = np.meshgrid(u * finger.l2, th2)
    reachable = finger.reachable(np.full(tt.shape, float(theta1)), tt) & (
        kk >= finger.distal_surface.start)
    outcome = np.full(tt.shape, UNREACHABLE, dtype=np.uint8)
    event, direction = classify_many(finger, float(theta1), kk[reachable], tt[reachable], ta,
                                     radius)
    codes = outcome_codes(event, direction)
    if finger.distal_surface.start > 0.0:   # below the surface's start: it leaves it
        codes[event == EVENT_BASE] = Outcome.DISTAL_CONTACT_LOST.code
    outcome[reachable] = codes
    with np.errstate(invalid='ignore', divide='ignore'):
        e = finger.equilibrium_locus(float(theta1), th2, torque=ta) / finger.l2
    return PlanarPlane(finger, float(theta1), float(radius), ta, u, th2, outcome, reachable,
                       np.asarray(np.where(np.isfinite(e), e, np.nan), dtype=np.float64))
