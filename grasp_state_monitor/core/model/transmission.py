"""Transmission factor R(theta2) of two-phalanx underactuated fingers.

The transmission matrix of paper eq. 9 is ``T = [[1, R], [0, 1]]``: the actuator torque Ta
produces the joint torques ``tau = T^-T [Ta, T2] = [Ta, T2 - R Ta]``. Three architectures
are provided:

* :class:`LinkageTransmission`, the four-bar linkage of paper Fig. 4 (Table 1 sets 1-2),
  ``R = -h / (h + l1)`` (paper eq. 3);
* :class:`TendonTransmission`, the pulley-tendon finger, ``R = -r2 / r1`` (paper eq. 4);
* :class:`TableTransmission`, any other architecture described by R sampled over theta2.

Lengths are in metres (or any consistent unit), angles in radians.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
import math
from typing import Any, Protocol

from grasp_state_monitor.errors import FingerConfigError
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'LinkageTransmission',
    'TableTransmission',
    'TendonTransmission',
    'Transmission',
]

FloatArray = NDArray[np.float64]


class Transmission(Protocol):
    """What a finger needs from its transmission."""

    @property
    def kind(self) -> str:
        """The transmission's type: 'linkage', 'tendon' or 'table' (read-only)."""
        ...

    def R(self, theta2: ArrayLike) -> FloatArray:  # noqa: N802 (paper symbol)
        """Transmission factor at the distal joint angles ``theta2`` (rad)."""
        ...

    def R_at(self, theta2: float) -> float:  # noqa: N802 (paper symbol)
        """Transmission factor at one angle ``theta2`` (rad), with ``math`` (hot paths)."""
        ...

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping this transmission is built from."""
        ...

    def check(self, theta2_min: float, theta2_max: float) -> None:
        """Raise :class:`FingerConfigError` if the joint range cannot be served."""
        ...


@dataclass(frozen=True)
class TendonTransmission:
    """Pulley-tendon transmission: ``R = -r2 / r1`` (paper eq. 4).

    Attributes:
        r1: Radius of the proximal pulley (m), > 0.
        r2: Radius of the distal pulley (m), > 0.
    """

    r1: float
    r2: float
    kind: str = 'tendon'

    def R(self, theta2: ArrayLike) -> FloatArray:  # noqa: N802 (paper symbol)
        """Return ``-r2 / r1`` with the shape of ``theta2``.

        >>> TendonTransmission(1.0, 0.5).R([0.0, 1.0]).tolist()
        [-0.5, -0.5]
        """
        return np.full(np.shape(theta2), -self.r2 / self.r1)

    def R_at(self, theta2: float) -> float:  # noqa: N802 (paper symbol)
        """Return ``-r2 / r1`` (scalar)."""
        return -self.r2 / self.r1

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping of this transmission."""
        return {'type': 'tendon', 'r1': self.r1, 'r2': self.r2}

    def check(self, theta2_min: float, theta2_max: float) -> None:
        """Accept any joint range: a tendon always transmits."""


@dataclass(frozen=True)
class LinkageTransmission:
    """Four-bar linkage transmission of paper Fig. 4.

    Convention (shared/DESIGN.md sect. 1, reproduces the paper's numbers): in the frame of the
    proximal phalanx, O = (0, 0) and O1 = (l1, 0). Link c is fixed to the distal phalanx at
    the angle -psi: ``P2 = O1 + c (cos(theta2 - psi), sin(theta2 - psi))``. P1 is the
    intersection of the circle (O, a) and the circle (P2, b) on the side obtained by rotating
    the unit vector O->P2 by -90 degrees. h is the directed distance from O1 to the
    intersection of the lines (O O1) and (P1 P2), positive beyond O1, and
    ``R = -h / (h + l1)`` (paper eq. 3).

    Attributes:
        l1: Length of the proximal phalanx (m).
        a: Input link length |O P1| (m).
        b: Coupler length |P1 P2| (m).
        c: Distal link length |O1 P2| (m).
        psi: Angle of link c on the distal phalanx (rad).
    """

    l1: float
    a: float
    b: float
    c: float
    psi: float
    kind: str = 'linkage'

    def joints(self, theta2: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return ``(P1, P2, y0)``: the moving joints and the half-chord of the circles.

        ``P1`` and ``P2`` have shape ``theta2.shape + (2,)``; ``y0 <= 0`` where the linkage
        cannot be assembled.
        """
        th = np.asarray(theta2, dtype=float)
        phi = th - self.psi
        p2x = self.l1 + self.c * np.cos(phi)
        p2y = self.c * np.sin(phi)
        s2 = p2x * p2x + p2y * p2y
        s = np.sqrt(s2)
        x0 = (self.a * self.a - self.b * self.b + s2) / (2.0 * s)
        y0sq = self.a * self.a - x0 * x0
        y0 = np.sqrt(np.maximum(y0sq, 0.0))
        ux, uy = p2x / s, p2y / s
        p1x = x0 * ux + y0 * uy
        p1y = x0 * uy - y0 * ux
        return (
            np.stack([p1x, p1y], axis=-1),
            np.stack([p2x, p2y], axis=-1),
            np.where(y0sq > 0.0, y0, -np.sqrt(-np.minimum(y0sq, 0.0))),
        )

    def R(self, theta2: ArrayLike) -> FloatArray:  # noqa: N802 (paper symbol)
        """Transmission factor ``R = -h / (h + l1)`` (paper eq. 3).

        Computed as ``R = l1 (P2y - P1y) / (P1 x P2) - 1``, which equals eq. 3 and stays
        finite when (P1 P2) is parallel to (O O1) (h infinite, R = -1).

        >>> import math
        >>> round(float(LinkageTransmission(1.0, 1.0, 1.0, 1 / 3, math.pi / 2).R(0.0)), 4)
        -0.2861
        """
        th = np.asarray(theta2, dtype=float)
        phi = th - self.psi
        p2x = self.l1 + self.c * np.cos(phi)
        p2y = self.c * np.sin(phi)
        s2 = p2x * p2x + p2y * p2y
        x0 = (self.a * self.a - self.b * self.b + s2) / 2.0
        # P1 = (x0 u + y0 (uy, -ux)) with u = P2 / s; work with s-scaled quantities.
        y0s = np.sqrt(np.maximum(self.a * self.a * s2 - x0 * x0, 0.0))
        p1y = (x0 * p2y - y0s * p2x) / s2
        cross = y0s  # P1 x P2 = s * y0 = y0s
        with np.errstate(divide='ignore', invalid='ignore'):
            return self.l1 * (p2y - p1y) / cross - 1.0

    def R_at(self, theta2: float) -> float:  # noqa: N802 (paper symbol)
        """Scalar :meth:`R` with ``math`` (NaN where the linkage does not assemble)."""
        phi = theta2 - self.psi
        p2x = self.l1 + self.c * math.cos(phi)
        p2y = self.c * math.sin(phi)
        s2 = p2x * p2x + p2y * p2y
        x0 = (self.a * self.a - self.b * self.b + s2) / 2.0
        y0sq = self.a * self.a * s2 - x0 * x0
        if not y0sq > 0.0:
            return math.nan
        y0s = math.sqrt(y0sq)
        p1y = (x0 * p2y - y0s * p2x) / s2
        return self.l1 * (p2y - p1y) / y0s - 1.0

    def h(self, theta2: ArrayLike) -> FloatArray:
        """Directed distance h from O1 to (O O1) x (P1 P2), positive beyond O1 (m)."""
        r = self.R(theta2)
        with np.errstate(divide='ignore', invalid='ignore'):
            return -r * self.l1 / (1.0 + r)

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping of this transmission."""
        return {'type': 'linkage', 'a': self.a, 'b': self.b, 'c': self.c, 'psi': self.psi}

    def check(self, theta2_min: float, theta2_max: float) -> None:
        """Check that the linkage assembles, away from toggle, over the joint range.

        |O P2| must stay strictly between |a - b| and a + b.

        Raises:
            FingerConfigError: naming the first angle where the loop does not close.
        """
        th = np.linspace(theta2_min, theta2_max, 2001)
        # |O P2| is extreme at theta2 - psi = 0 (max) and pi (min): include those angles.
        crit = self.psi + np.pi * np.arange(-3, 4)
        th = np.sort(np.concatenate([th, crit[(crit > theta2_min) & (crit < theta2_max)]]))
        phi = th - self.psi
        s = np.hypot(self.l1 + self.c * np.cos(phi), self.c * np.sin(phi))
        lo, hi = abs(self.a - self.b), self.a + self.b
        far = s >= hi
        near = s <= lo
        if far.any():
            i = int(np.argmax(s))
            rule = f'>= a + b = {hi:.4g}'
        elif near.any():
            i = int(np.argmin(s))
            rule = f'<= |a - b| = {lo:.4g}'
        else:
            return
        raise FingerConfigError(
            f'transmission: linkage cannot be assembled at theta2 = {th[i]:.2f} rad: '
            f'|O P2| = {s[i]:.4g} {rule}'
        )


@dataclass(frozen=True)
class TableTransmission:
    """Transmission factor sampled over theta2 and interpolated linearly.

    Describes any architecture (gears, multiple pulleys, measured data) by its R(theta2).

    Attributes:
        theta2_samples: Strictly increasing distal joint angles (rad).
        R_samples: Transmission factor at those angles (unitless).
    """

    theta2_samples: tuple[float, ...]
    R_samples: tuple[float, ...]
    kind: str = 'table'

    def R(self, theta2: ArrayLike) -> FloatArray:  # noqa: N802 (paper symbol)
        """Return R interpolated linearly at ``theta2`` (rad).

        >>> TableTransmission((0.0, 1.0), (-0.2, -0.4)).R(0.5).item()
        -0.30000000000000004
        """
        r: FloatArray = np.interp(np.asarray(theta2, dtype=float), self.theta2_samples,
                                  self.R_samples)
        return r

    def R_at(self, theta2: float) -> float:  # noqa: N802 (paper symbol)
        """Scalar :meth:`R` (linear interpolation, clamped at the table's ends)."""
        th, r = self.theta2_samples, self.R_samples
        if theta2 <= th[0]:
            return r[0]
        if theta2 >= th[-1]:
            return r[-1]
        i = bisect.bisect_right(th, theta2)
        t = (theta2 - th[i - 1]) / (th[i] - th[i - 1])
        return r[i - 1] + t * (r[i] - r[i - 1])

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping of this transmission."""
        return {
            'type': 'table',
            'theta2_samples': list(self.theta2_samples),
            'R_samples': list(self.R_samples),
        }

    def check(self, theta2_min: float, theta2_max: float) -> None:
        """Check that the table covers the joint range.

        Raises:
            FingerConfigError: if the joint range reaches outside the sampled angles.
        """
        lo, hi = self.theta2_samples[0], self.theta2_samples[-1]
        if theta2_min < lo - 1e-12 or theta2_max > hi + 1e-12:
            raise FingerConfigError(
                f'transmission.theta2_samples: must cover the joint range '
                f'[{theta2_min:.4g}, {theta2_max:.4g}] rad (table spans [{lo:.4g}, {hi:.4g}])'
            )
