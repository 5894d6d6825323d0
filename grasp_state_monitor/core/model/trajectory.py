"""Contact trajectories with the distal contact only: the object is fixed (paper sect. 4.1).

When the proximal contact is lost the finger keeps one degree of freedom: it slides along a
*contact trajectory* of the grasp-state plane (paper eq. 14 for a point, eq. 16-17 for a
circle of radius Rc). The object is fixed in space, so the contact centre C (the contact
point itself, or the circle's centre) is fixed in the ground frame. In the frame of the
proximal phalanx, ``C = dc (cos beta, sin beta)`` and ``theta1 = phi - beta`` with phi
constant, so every trajectory is ``dc = const`` and beta is a parameter without turning points
(shared/DESIGN.md sect. 1). A planar finger's offset, inclined pad is the family of a circle
of radius ``offset + Rc`` at the shifted angle ``theta2 + angle``
(:meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.contact_family`).

Units: metres (or the finger's unit), radians.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['ContactFamily']

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ContactFamily:
    """Contact trajectories of a point (``radius = 0``) or a circle of radius Rc.

    Attributes:
        l1: Proximal phalanx length (m).
        radius: Circle radius Rc (m), 0 for a point.
    """

    l1: float
    radius: float = 0.0

    def to_param(self, k2: FloatArray, theta2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return ``(dc, beta)`` of the states ``(k2, theta2)`` (m, rad).

        ``dc`` is constant along a trajectory: for a point it is the distance d of eq. 14,
        ``dc^2 = l1^2 + k2^2 + 2 l1 k2 cos theta2``; for a circle it is the distance from O
        to the centre, eq. 16.
        """
        c, s = np.cos(theta2), np.sin(theta2)
        cx = self.l1 + k2 * c - self.radius * s
        cy = k2 * s + self.radius * c
        return np.hypot(cx, cy), np.arctan2(cy, cx)

    def point_param(self, k2: float, theta2: float) -> tuple[float, float]:
        """Return ``(dc, beta)`` of one state ``(k2, theta2)`` (m, rad), as floats.

        :meth:`to_param` of a single state, value for value (the same operations and
        ufuncs), without its arrays: about a third of its time on one state.
        """
        c, s = float(np.cos(theta2)), float(np.sin(theta2))
        cx = self.l1 + k2 * c - self.radius * s
        cy = k2 * s + self.radius * c
        return float(np.hypot(cx, cy)), float(np.arctan2(cy, cx))

    def to_state(self, dc: FloatArray | float, beta: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
        """Return ``(k2, theta2)`` on trajectory ``dc`` at parameter ``beta`` (m, rad).

        ``k2`` is negative where the contact would lie behind the distal joint.
        """
        wx = dc * np.cos(beta) - self.l1
        wy = dc * np.sin(beta)
        if self.radius == 0.0:
            return np.hypot(wx, wy), np.arctan2(wy, wx)
        w2 = wx * wx + wy * wy - self.radius * self.radius
        k2 = np.sign(w2) * np.sqrt(np.abs(w2))
        theta2 = np.arctan2(wy, wx) - np.arctan2(self.radius, np.maximum(k2, 0.0))
        return k2, (theta2 + math.pi) % (2 * math.pi) - math.pi

    def state_at(self, dc: float, beta: float) -> tuple[float, float]:
        """Scalar :meth:`to_state` with ``math``, for the hot path of one live state."""
        wx = dc * math.cos(beta) - self.l1
        wy = dc * math.sin(beta)
        if self.radius == 0.0:
            return math.hypot(wx, wy), math.atan2(wy, wx)
        w2 = wx * wx + wy * wy - self.radius * self.radius
        k2 = math.copysign(math.sqrt(abs(w2)), w2)
        theta2 = math.atan2(wy, wx) - math.atan2(self.radius, max(k2, 0.0))
        return k2, (theta2 + math.pi) % (2 * math.pi) - math.pi

    def beta_limit(self, dc: float, l2: float) -> float:
        """Scalar :meth:`beta_max` with ``math``."""
        if dc <= 0.0:
            return 0.0
        cos_b = (dc * dc + self.l1 ** 2 - l2 * l2 - self.radius ** 2) / (2 * dc * self.l1)
        return math.acos(min(max(cos_b, -1.0), 1.0))

    def beta_max(self, dc: FloatArray, l2: float) -> FloatArray:
        """Largest |beta| (rad) for which trajectory ``dc`` stays on the phalanx, k2 <= l2."""
        with np.errstate(divide='ignore', invalid='ignore'):
            cos_b = (dc * dc + self.l1 ** 2 - l2 * l2 - self.radius ** 2) / (2 * dc * self.l1)
        return np.arccos(np.clip(np.nan_to_num(cos_b, nan=1.0), -1.0, 1.0))
