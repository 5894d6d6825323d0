"""Definitions that floors which must not import each other agree on.

Floor 0 of the package, beside :mod:`~grasp_state_monitor.errors`: it imports nothing. The
MuJoCo judge (:mod:`grasp_state_monitor.sim`, which never imports the core) and the monitor's
analysis (:mod:`grasp_state_monitor.supervision.analysis`) each implement their own test of
the loss of the object, one on the simulated contacts and one on the recorded contact
stream. Both take the definition of a loss from here, so that the ground truth and the
observation of a bag are measured with the same rule:

* the distal contact reaches the fingertip (contact location k2 >= l2), or
* the distal contact is absent for at least :data:`LOSS_HOLD_S` after it was present.

The ends of a grasp (:data:`GRASP_ENDS`) are named here too: the segmentation of a bag into
grasps (:mod:`grasp_state_monitor.supervision.grasps`) gives them from the recorded signals,
and the simulator's recordings of several grasps (:mod:`grasp_state_monitor.sim.shift`)
state them from what MuJoCo did.
"""

from __future__ import annotations

__all__ = ['BAG_END', 'GRASP_ENDS', 'LOSS_ENDS', 'LOSS_HOLD_S', 'LOST_SEPARATED', 'LOST_TIP',
           'RELEASED']

#: The object counts as lost when the distal contact is absent for at least this long (s)
#: after it was present.
LOSS_HOLD_S = 0.05

#: A grasp ended by the hand: the finger opened while the contact was inside the phalanx.
RELEASED = 'released'
#: A grasp lost at the fingertip: the distal contact left at the tip.
LOST_TIP = 'lost_tip'
#: A grasp lost while the finger kept closing: the contact disappeared away from the tip.
LOST_SEPARATED = 'lost_separated'
#: A grasp still going on where the recording ends.
BAG_END = 'bag_end'
#: Every end of a grasp, in this order.
GRASP_ENDS = (RELEASED, LOST_TIP, LOST_SEPARATED, BAG_END)
#: The ends that lose the object.
LOSS_ENDS = frozenset({LOST_TIP, LOST_SEPARATED})
