"""Where the 2F-85's two pads meet: the pad's force by one contact and by two, against MuJoCo's.

On a run of the TSF-85 catalogue (:mod:`~grasp_state_monitor.validation.tsf85`) where the
object and the other finger's pad both press the pad, :func:`balance` puts MuJoCo's two
forces next to balances of the finger, all on MuJoCo's own joint angles, contact location
and Ta (from gCU):

* the monitor's one-contact statics, ``f2 = tau2 / J22`` (paper eq. 1-2);
* :func:`~grasp_state_monitor.core.model.mirror.wall_balance`: the object and the other pad,
  a frictionless wall in the mirror plane at this pad's tip;
* the same balance with the other pad where MuJoCo has it (:func:`other_pad_wall`, the other
  finger's pad surface as the wall, at this pad's end nearest it);
* and with the other pad where the other finger's own observer puts it
  (:func:`other_finger_estimates`: the estimator of ``config/robotiq_2f85_tsf85.yaml`` fed
  the other finger's frames, IMU and the shared driver; :func:`mirrored_wall`): what a
  monitor that observed both fingers would use.

``python bench/tsf85_pads_statics.py`` prints them for a catalogue
(docs/robotiq_2f85_tsf85_agreement.md). Forces N, lengths m, angles rad.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from grasp_state_monitor.core.model.mirror import MirrorPlane, pad_end_gap, wall_balance
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.sim.sensed_grasp import SensedRun
from grasp_state_monitor.supervision.tactile import PadGeometry
from grasp_state_monitor.validation.tsf85 import (
    _replay,
    EPOCH_S,
    estimated_samples,
    TORQUE_PER_COUNT,
)
import numpy as np

__all__ = ['ESTIMATED_CONFIG', 'PadsBalance', 'balance', 'last_both', 'mirrored_wall',
           'other_finger_estimates', 'other_pad_wall', 'pressure_near']

#: The observer's configuration, run on the other finger's records.
ESTIMATED_CONFIG = 'config/robotiq_2f85_tsf85.yaml'
_NAN4 = (math.nan, math.nan, math.nan, math.nan)


class PadsBalance(NamedTuple):
    """MuJoCo's forces on the pad and the balances at one sample (N, m, s).

    The ``other_*`` fields: the other pad where MuJoCo has it; the ``estimated_*`` ones:
    where the other finger's observer puts it (NaN without its estimate).
    """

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
    """f2 of the two-contact balance, the other pad in the mirror plane (N)."""
    pads_force: float
    """w, the other pad's force of that balance (N)."""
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
    estimated_gap: float = math.nan
    """:attr:`other_gap` with the other pad where its observer puts it (m)."""
    estimated_along: float = math.nan
    """:attr:`other_along` likewise (m)."""
    estimated_object_force: float = math.nan
    """f2 of the balance with that pad (N)."""
    estimated_pads_force: float = math.nan
    """w of that balance (N)."""
    estimated_pressure: float = math.nan
    """The force (N) on the other pad's taxel rows within a row's pitch of
    :attr:`estimated_along`: what the other pad measures where this one would touch it."""


def last_both(run: SensedRun) -> int | None:
    """Return the last sample where the object and the other pad both press the pad, or None."""
    both = np.flatnonzero((run.force > 0.0) & (run.pads_force > 0.0) & np.isfinite(run.k2))
    return int(both[-1]) if both.size else None


def _wall(point: np.ndarray, direction: np.ndarray
          ) -> tuple[MirrorPlane, np.ndarray, np.ndarray]:
    """Return a pad surface (point, unit direction) as a wall, its normal towards the origin."""
    normal = np.array([-direction[1], direction[0]])
    if float(normal @ point) > 0.0:      # towards this finger's proximal joint: -point
        normal = -normal
    return (MirrorPlane(float(normal[0]), float(normal[1]), float(-(normal @ point))), point,
            direction)


def other_pad_wall(run: SensedRun, j: int) -> tuple[MirrorPlane, np.ndarray, np.ndarray]:
    """Return the other pad's surface at sample ``j`` as a wall, with its point and direction.

    The line of :attr:`SensedRun.other_pad` in this finger's palm frame, its normal towards
    this finger's proximal joint (the plane's origin, on its own side): ``(wall, point (m),
    unit direction)``.
    """
    return _wall(run.other_pad[j, :2], run.other_pad[j, 2:])


def mirrored_wall(planar: PlanarFinger, plane: MirrorPlane, theta1: float, theta2: float
                  ) -> tuple[MirrorPlane, np.ndarray, np.ndarray]:
    """Return the other finger's pad at its (theta1, theta2) (rad) as a wall in this frame.

    The other finger is this one's mirror image about the hand's mid-plane, so its pad
    surface, computed in its own palm frame, is reflected about ``plane`` into this one's.
    """
    n = np.array([plane.normal_x, plane.normal_y])

    def reflected(k: float) -> np.ndarray:
        p = np.array([float(v) for v in planar.contact_point(2, k, theta1, theta2)])
        return p - 2.0 * (float(n @ p) + plane.distance) * n

    point = reflected(0.0)
    direction = reflected(planar.l2) - point
    return _wall(point, direction / np.linalg.norm(direction))


def other_finger_estimates(run: SensedRun) -> dict[float, tuple[float, float]]:
    """Return the other finger's estimated (theta1, theta2) (rad) by sample time (s).

    Its observer (:data:`ESTIMATED_CONFIG`) fed what the other finger reports
    (:meth:`SensedRun.other_finger`: the shared driver at gPO, gCU, its pad's frames and
    IMU); samples without an estimate are left out.
    """
    _, reports = _replay(ESTIMATED_CONFIG, run.start,
                         estimated_samples(run.other_finger(), True))
    return {round(r.stamp_s - EPOCH_S, 9): (r.theta1, r.theta2) for r in reports
            if math.isfinite(r.theta1) and math.isfinite(r.theta2)}


def pressure_near(frame: np.ndarray, k: float, pad: PadGeometry | None = None) -> float:
    """Return the force (N) of a pad's frame on its rows within one pitch of ``k`` (m).

    ``frame``: taxel counts, rows x columns (:attr:`PadGeometry.rows`, row 0 the inner
    end; the TSF-85's default geometry if ``pad`` is None); the pitch is the rows' mean
    spacing.
    """
    pad = PadGeometry() if pad is None else pad
    rows = np.asarray(pad.rows)
    pitch = float(np.mean(np.diff(rows)))
    near = np.abs(rows - k) <= pitch
    return float(frame[near].sum()) * pad.force_scale


def _against(planar: PlanarFinger, theta1: float, theta2: float, k2: float, ta: float,
             wall: tuple[MirrorPlane, np.ndarray, np.ndarray]
             ) -> tuple[float, float, float, float]:
    """Return (gap, along, f2, w) of this pad against the pad surface ``wall`` (m, N)."""
    plane, point, direction = wall
    gap, end = pad_end_gap(planar, plane, theta1, theta2)
    at = np.array([float(v) for v in planar.contact_point(2, end, theta1, theta2)])
    f2, w = wall_balance(planar, plane, theta1, theta2, k2, end, ta)
    return gap, float(direction @ (at - point)), f2, w


def balance(planar: PlanarFinger, plane: MirrorPlane, run: SensedRun, j: int,
            estimated: tuple[float, float] | None = None) -> PadsBalance:
    """Return MuJoCo's forces and the balances of the finger at sample ``j`` of ``run``.

    ``estimated``: the other finger's estimated (theta1, theta2) (rad) at that sample
    (:func:`other_finger_estimates`), for the ``estimated_*`` fields.
    """
    pm, dm = planar.proximal_map, planar.distal_map
    theta1 = pm.sign * float(run.joints[j, 0]) + pm.offset
    theta2 = dm.sign * float(run.joints[j, 1]) + dm.offset
    ta = float(run.current[j]) * TORQUE_PER_COUNT
    k2 = float(run.k2[j])
    one = float(planar.contact_forces(0.0, k2, theta1, theta2, torque=ta)[1])
    f2, w = wall_balance(planar, plane, theta1, theta2, k2, planar.l2, ta)
    other = _against(planar, theta1, theta2, k2, ta, other_pad_wall(run, j))
    mine = _NAN4 if estimated is None else _against(
        planar, theta1, theta2, k2, ta, mirrored_wall(planar, plane, *estimated))
    felt = math.nan if estimated is None else pressure_near(run.other_frames[j], mine[1])
    return PadsBalance(float(run.t[j]), k2, float(run.force[j]), float(run.pads_force[j]), one,
                       f2, w, pad_end_gap(planar, plane, theta1, theta2)[0], other[0],
                       other[1], other[2], other[3], estimated_gap=mine[0],
                       estimated_along=mine[1], estimated_object_force=mine[2],
                       estimated_pads_force=mine[3], estimated_pressure=felt)
