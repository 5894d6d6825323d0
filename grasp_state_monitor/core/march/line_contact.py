"""Line contact through its two vertices (paper sect. 4.3.1, cases (a)-(f)).

A flat edge of length L lies along the distal phalanx from vertex 1 (nearer the distal
joint, at k2) to vertex 2 (at k2 + L). A line contact has no mobility, so if it is unstable
the finger keeps contact with a vertex, and each vertex behaves as a point contact. The
paper's rules, as implemented here:

* ``BOTH_UNSTABLE`` (case b): both vertices are unstable; the object is lost even if the line
  crosses the equilibrium curve. The outcome is that of vertex 2.
* ``OPPOSITE`` (cases c and, with two stable vertices, the stable linear grasp): the two
  vertices would move theta2 in opposite directions, so each brings the phalanx back onto
  the line: the line contact is held where it is.
* ``SAME_DIRECTION`` (cases a, e, f): both vertices move theta2 the same way; the phalanx
  pivots off the line and contact remains on vertex 2 (the distal one), whose outcome is
  the grasp's, stable (a, e) or not (f: closing ejection).
* ``BEYOND_TIP`` (case d): vertex 2 lies beyond the fingertip, so only vertex 1 and the tip
  touch the line: the line is held if vertex 1 is stable, else vertex 1's outcome holds.

The rules are the compiled march's (:func:`~grasp_state_monitor.core.march.kernel.
line_rule`), which the exact prediction and the precomputed plane apply; :func:`line_decision`
applies them to arrays.
"""

from __future__ import annotations

import enum

from grasp_state_monitor.core.march import kernel
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['HELD', 'VERTEX1', 'VERTEX2', 'LineRule', 'line_decision']

#: Which contact decides the outcome.
HELD, VERTEX1, VERTEX2 = kernel.HELD, kernel.VERTEX1, kernel.VERTEX2


class LineRule(enum.StrEnum):
    """Which rule of paper sect. 4.3.1 decided a line contact."""

    BOTH_UNSTABLE = 'BOTH_UNSTABLE'
    OPPOSITE = 'OPPOSITE'
    SAME_DIRECTION = 'SAME_DIRECTION'
    BEYOND_TIP = 'BEYOND_TIP'


_RULES = tuple(LineRule)


def line_decision(v1_stable: ArrayLike, v1_direction: ArrayLike, v2_on_phalanx: ArrayLike,
                  v2_stable: ArrayLike, v2_direction: ArrayLike
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Apply the line-contact rules to vertex outcomes (arrays broadcast together).

    Args:
        v1_stable: Whether vertex 1, as a point contact, ends stable.
        v1_direction: Sign of d theta2/dt of vertex 1 at the start (0 at rest).
        v2_on_phalanx: Whether vertex 2 (k2 + L) lies on the phalanx (k2 + L <= l2).
        v2_stable: Whether vertex 2 ends stable (ignored where it is off the phalanx).
        v2_direction: Sign of d theta2/dt of vertex 2 at the start.

    Returns:
        ``(decider, rule)``: HELD, VERTEX1 or VERTEX2 per state, and the index of the
        :class:`LineRule` that applied (``list(LineRule)[rule]``).

    >>> d, r = line_decision(True, 1, True, False, 1)   # case (f): same direction
    >>> int(d), list(LineRule)[int(r)]
    (2, <LineRule.SAME_DIRECTION: 'SAME_DIRECTION'>)
    """
    arrays = np.broadcast_arrays(np.asarray(v1_stable, dtype=bool),
                                 np.asarray(v1_direction, dtype=np.int64),
                                 np.asarray(v2_on_phalanx, dtype=bool),
                                 np.asarray(v2_stable, dtype=bool),
                                 np.asarray(v2_direction, dtype=np.int64))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a.ravel()) for a in arrays]
    rule = np.empty(flat[0].size, dtype=np.int64)
    decider = np.empty(flat[0].size, dtype=np.int64)
    kernel.line_rules(flat[0], flat[1], flat[2], flat[3], flat[4], rule, decider)
    return decider.reshape(shape), rule.reshape(shape)
