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

__all__ = ['ContactShape']

_SHAPES = ('point', 'circle', 'line')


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
