"""The bridge's calibrated maps between register counts and SI values, as tables.

A map is a table of (count, value) pairs, increasing in both, interpolated linearly between
them and clamped at its ends (:class:`TableMap`). The bridge has three:

* position: gPO / rPR (0-255) <-> the driver angle (rad); default the linear 0-255 <->
  0-0.8 rad of the 2F-85's driver range, replaceable by a measured table;
* force: rFR (0-255) <-> the driver's stall torque (N m), the torque it holds once it stalls
  on an object (the paper's Ta); its inverse turns the guard's effort command into rFR;
* current: gCU (0-255) <-> the driver torque (N m), for the effort of ``/joint_states``.

``docs/robotiq_bridge.md`` says how to measure them on a gripper. Counts are register
values, angles rad, torques N m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import itertools

from grasp_state_monitor.errors import GraspStateError
import numpy as np

__all__ = ['MapError', 'TableMap']


class MapError(GraspStateError, ValueError):
    """A map's table breaks a rule; the message says which."""


@dataclass(frozen=True)
class TableMap:
    """A piecewise-linear, increasing map from register counts to values (module docstring).

    Attributes:
        counts: Register values, increasing, within 0-255 (at least two).
        values: The SI values at those counts, increasing.
    """

    counts: tuple[float, ...]
    values: tuple[float, ...]

    @classmethod
    def of(cls, counts: Sequence[float], values: Sequence[float]) -> TableMap:
        """Return the map of two equally long tables, checked.

        >>> round(TableMap.of([0, 255], [0.0, 0.8]).value(128), 6)
        0.401569

        Raises:
            MapError: for tables of unequal length, fewer than two points, counts outside
                0-255, or a table that does not increase.
        """
        if len(counts) != len(values):
            raise MapError(f'{len(counts)} counts but {len(values)} values')
        if len(counts) < 2:
            raise MapError(f'needs at least two points (got {len(counts)})')
        if min(counts) < 0 or max(counts) > 255:
            raise MapError(f'counts must lie in 0-255 (got {min(counts):g}-{max(counts):g})')
        if any(b <= a for a, b in itertools.pairwise(counts)) or any(
                b <= a for a, b in itertools.pairwise(values)):
            raise MapError('counts and values must both increase')
        return cls(tuple(float(c) for c in counts), tuple(float(v) for v in values))

    @property
    def lowest(self) -> float:
        """The value at the first count."""
        return self.values[0]

    @property
    def highest(self) -> float:
        """The value at the last count."""
        return self.values[-1]

    def value(self, count: float) -> float:
        """Return the value of a register count, clamped to the table."""
        return float(np.interp(count, self.counts, self.values))

    def count(self, value: float) -> int:
        """Return the register count of a value: the inverse, rounded, clamped to the table.

        >>> TableMap.of([0, 255], [0.2128, 2.5]).count(1.0)
        88
        >>> TableMap.of([0, 255], [0.2128, 2.5]).count(-1.0)
        0
        """
        return round(float(np.interp(value, self.values, self.counts)))
