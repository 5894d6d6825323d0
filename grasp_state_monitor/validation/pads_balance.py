"""Where the 2F-85's two pads meet: the pad's force by one contact and by two, against MuJoCo's.

On a run of the TSF-85 catalogue (:mod:`~grasp_state_monitor.validation.tsf85`) where the
object and the other finger's pad both press the pad, :func:`balance` puts MuJoCo's two
forces next to two balances of the finger, both on MuJoCo's own joint angles, contact
location and Ta (from gCU):

* the monitor's one-contact statics, ``f2 = tau2 / J22`` (paper eq. 1-2);
* :func:`~grasp_state_monitor.core.model.mirror.wall_balance`: the object and the other pad,
  a frictionless wall in the mirror plane at this pad's tip;
* the same balance with the other pad where MuJoCo has it (:func:`other_pad_wall`, the other
  finger's pad surface as the wall, at this pad's end nearest it): what a monitor that
  observed both fingers would use.

``python bench/tsf85_pads_statics.py`` prints them for a catalogue
(docs/robotiq_2f85_tsf85_agreement.md). Forces N, lengths m.
"""

from __future__ import annotations

from typing import NamedTuple

from grasp_state_monitor.core.model.mirror import MirrorPlane, pad_end_gap, wall_balance
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.sim.sensed_grasp import SensedRun
from grasp_state_monitor.validation.tsf85 import TORQUE_PER_COUNT
import numpy as np

__all__ = ['PadsBalance', 'balance', 'last_both', 'other_pad_wall']


class PadsBalance(NamedTuple):
    """MuJoCo's forces on the pad and the two balances at one sample (N, m, s)."""

    t: float
    """The sample's time (s)."""
    k2: float
    """MuJoCo's contact location (m)."""
    mujoco_object: float
    """MuJoCo's normal force of the object on the pad (N)."""
    mujoco_pads: float
    """MuJoCo's normal force of the other pad on this one (N)."""
    one_contact: float
    """f2 of the one-contact statics (N)."""
    object_force: float
    """f2 of the two-contact balance (N)."""
    pads_force: float
    """w, the other pad's force of the two-contact balance (N)."""
    gap: float
    """The gap (m) of the pad's end nearest the mirror plane (negative past it)."""
    other_gap: float
    """The gap (m) of the pad's end nearest the other pad's surface (MuJoCo's)."""
    other_along: float
    """Where (m) that end lies along the other pad's surface (its k)."""
    other_object_force: float
    """f2 of the balance with the other pad where MuJoCo has it (N)."""
    other_pads_force: float
    """w of that balance (N)."""


def last_both(run: SensedRun) -> int | None:
    """Return the last sample where the object and the other pad both press the pad, or None."""
    both = np.flatnonzero((run.force > 0.0) & (run.pads_force > 0.0) & np.isfinite(run.k2))
    return int(both[-1]) if both.size else None


def other_pad_wall(run: SensedRun, j: int) -> tuple[MirrorPlane, np.ndarray, np.ndarray]:
    """Return the other pad's surface at sample ``j`` as a wall, with its point and direction.

    The line of :attr:`SensedRun.other_pad` in this finger's palm frame, its normal towards
    this finger's proximal joint (the plane's origin, on its own side): ``(wall, point (m),
    unit direction)``.
    """
    point, direction = run.other_pad[j, :2], run.other_pad[j, 2:]
    normal = np.array([-direction[1], direction[0]])
    if float(normal @ point) > 0.0:      # towards the origin: -point
        normal = -normal
    return (MirrorPlane(float(normal[0]), float(normal[1]), float(-(normal @ point))), point,
            direction)


def balance(planar: PlanarFinger, plane: MirrorPlane, run: SensedRun, j: int) -> PadsBalance:
    """Return MuJoCo's forces and both balances of the finger at sample ``j`` of ``run``."""
    pm, dm = planar.proximal_map, planar.distal_map
    theta1 = pm.sign * float(run.joints[j, 0]) + pm.offset
    theta2 = dm.sign * float(run.joints[j, 1]) + dm.offset
    ta = float(run.current[j]) * TORQUE_PER_COUNT
    k2 = float(run.k2[j])
    one = float(planar.contact_forces(0.0, k2, theta1, theta2, torque=ta)[1])
    f2, w = wall_balance(planar, plane, theta1, theta2, k2, planar.l2, ta)
    wall, point, direction = other_pad_wall(run, j)
    other_gap, end = pad_end_gap(planar, wall, theta1, theta2)
    at = np.array([float(v) for v in planar.contact_point(2, end, theta1, theta2)])
    f2_other, w_other = wall_balance(planar, wall, theta1, theta2, k2, end, ta)
    return PadsBalance(float(run.t[j]), k2, float(run.force[j]), float(run.pads_force[j]), one,
                       f2, w, pad_end_gap(planar, plane, theta1, theta2)[0], other_gap,
                       float(direction @ (at - point)), f2_other, w_other)
