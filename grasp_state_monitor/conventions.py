"""Definitions that floors which must not import each other agree on.

Floor 0 of the package, beside :mod:`~grasp_state_monitor.errors`: it imports nothing. The
MuJoCo judge (:mod:`grasp_state_monitor.sim`, which never imports the core) and the monitor's
analysis (:mod:`grasp_state_monitor.supervision.analysis`) each implement their own test of
the loss of the object, one on the simulated contacts and one on the recorded contact
stream. Both take the definition of a loss from here, so that the ground truth and the
observation of a bag are measured with the same rule:

* the distal contact reaches the fingertip (contact location k2 >= l2), or
* the distal contact is absent for at least :data:`LOSS_HOLD_S` after it was present.
"""

from __future__ import annotations

__all__ = ['LOSS_HOLD_S']

#: The object counts as lost when the distal contact is absent for at least this long (s)
#: after it was present.
LOSS_HOLD_S = 0.05
