"""Local shape of the object at the distal contact (paper sect. 4.3).

* ``point``: a single contact point (an edge or a thin rod), paper eq. 14;
* ``circle``: a circular contact of radius Rc (a cylinder), paper eq. 16-17;
* ``line``: a flat edge of length L lying along the distal phalanx, studied through its two
  vertices (paper sect. 4.3.1). For a line, the contact location k2 is the vertex nearer the
  distal joint; the segment spans ``[k2, k2 + L]`` along the phalanx.

Lengths are in the units of the finger description (metres for a real finger).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.errors import FingerConfigError

__all__ = ['MAX_SIZE_OVER_L2', 'ContactShape']

_SHAPES = ('point', 'circle', 'line')
#: Largest circle radius Rc or line length L, in distal phalanx lengths l2. A circle of
#: 1e4 l2 already gives the plane of a flat (its outcomes no longer change with Rc), and from
#: about 1e8 l2 the cancellation |W|^2 - Rc^2 of paper eq. 16-17 leaves no significant digit
#: of k2 (and Rc^2 overflows above 1.3e154). A line longer than l2 reaches past the tip
#: whatever its length.
MAX_SIZE_OVER_L2 = 1e4


@dataclass(frozen=True)
class ContactShape:
    """Local object geometry at the distal contact.

    Attributes:
        kind: ``'point'``, ``'circle'`` or ``'line'``.
        radius: Circle radius Rc (m); 0 for the other kinds.
        length: Line length L (m); 0 for the other kinds.
    """

    kind: str = 'point'
    radius: float = 0.0
    length: float = 0.0

    @classmethod
    def point(cls) -> ContactShape:
        """Return a point contact."""
        return cls('point')

    @classmethod
    def circle(cls, radius: float) -> ContactShape:
        """Return a circular contact of radius ``radius`` (m), > 0."""
        return cls.from_mapping({'shape': 'circle', 'radius': radius})

    @classmethod
    def line(cls, length: float) -> ContactShape:
        """Return a line contact of length ``length`` (m), > 0."""
        return cls.from_mapping({'shape': 'line', 'length': length})

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ContactShape:
        """Build a shape from ``{'shape': ..., 'radius': ..., 'length': ...}``.

        Keys that the chosen shape does not use are ignored (ROS declares them all).

        Raises:
            FingerConfigError: naming the field and the rule broken.

        >>> ContactShape.from_mapping({'shape': 'circle', 'radius': 0.01})
        ContactShape(kind='circle', radius=0.01, length=0.0)
        """
        if not isinstance(mapping, Mapping):
            raise FingerConfigError('contact: must be a mapping')
        unknown = sorted(set(mapping) - {'shape', 'radius', 'length'})
        if unknown:
            raise FingerConfigError(
                f'contact.{unknown[0]}: unknown field (expected one of: length, radius, shape)'
            )
        kind = mapping.get('shape', 'point')
        if kind not in _SHAPES:
            raise FingerConfigError(
                f'contact.shape: must be one of point, circle, line (got {kind!r})'
            )
        if kind == 'point':
            return cls('point')
        key = 'radius' if kind == 'circle' else 'length'
        value = mapping.get(key)
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or value <= 0.0):
            raise FingerConfigError(
                f'contact.{key}: must be a finite number > 0 for a {kind} contact (got {value!r})'
            )
        if kind == 'circle':
            return cls('circle', radius=float(value))
        return cls('line', length=float(value))

    def check_size(self, l2: float) -> None:
        """Check the shape against a finger of distal phalanx length ``l2`` (m).

        Raises:
            FingerConfigError: if the radius or length exceeds :data:`MAX_SIZE_OVER_L2` l2.

        >>> ContactShape.circle(1.0).check_size(0.04)  # 1 m <= 1e4 x 0.04 m
        """
        if self.kind == 'point':
            return
        key, value = ('radius', self.radius) if self.kind == 'circle' else ('length', self.length)
        limit = MAX_SIZE_OVER_L2 * l2
        if not value <= limit:
            raise FingerConfigError(
                f'contact.{key}: must be <= {MAX_SIZE_OVER_L2:g} l2 = {limit:g} for this finger '
                f'(got {value:g})'
            )

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping of this shape."""
        return {'shape': self.kind, 'radius': self.radius, 'length': self.length}

    def __str__(self) -> str:
        """Describe the shape in words."""
        if self.kind == 'circle':
            return f'circle (Rc = {self.radius:g})'
        if self.kind == 'line':
            return f'line (L = {self.length:g})'
        return 'point'
