"""The 2F-85 with TSF-85 pads: the monitor fed what the gripper reports against the truth.

Each grasp of the catalogue (:func:`catalogue`) starts open and closes under the position
servo onto a fixed object (:func:`~grasp_state_monitor.sim.sensed_grasp.run_sensed_grasp`:
the unmodified Menagerie 2F-85, a simulated TSF-85 and gPO). The same supervisor the node
and the replay run is fed twice (:func:`compare`), through the replay's
:class:`~grasp_state_monitor.replay.bag_replay.BagReplay`:

* **true**: ``config/robotiq_2f85.yaml``, the three joint angles and the distal contact
  location as MuJoCo knows them;
* **estimated**: ``config/robotiq_2f85_tsf85.yaml``, the driver joint alone at gPO's
  resolution and the pad's pressure frames, through the observer.

Both take Ta from gCU (0.0125 N m a count: the simulated motor's current map; the estimated
side through ``estimator.effort_to_torque``), and both use the object's shape and the pads'
friction. Compared: the final predicted outcomes, the first warning of a loss against
MuJoCo's loss (the last touch of a contact that never came back), the lead time, and the
estimate's error of theta1, theta2 and k2 in the encompassing phases (the coupler more than
:data:`ENCOMPASSING_MARGIN` off its stop, the pad in contact). Units: m, rad, N m, s.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
import functools
import math
from typing import Any

from grasp_state_monitor.bags.reader import (
    ContactSample,
    ImuSample,
    JointSample,
    Sample,
    TactileSample,
)
from grasp_state_monitor.replay.bag_replay import BagReplay, FingerSummary
from grasp_state_monitor.sim.robotiq_servo import CURRENT_COUNTS_PER_NM
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedRun, SensedStart
from grasp_state_monitor.sim.tsf85 import ACCEL_COUNTS_PER_M_S2, GYRO_COUNTS_PER_RAD_S
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import FingerReport, Supervisor
import numpy as np

__all__ = [
    'ENCOMPASSING_MARGIN',
    'EPOCH_S',
    'Comparison',
    'bag_messages',
    'catalogue',
    'compare',
    'estimated_samples',
    'met',
    'near_closure_catalogue',
    'rest_forces',
    'summarise',
    'true_samples',
]

#: Offset (s) of the stamps from the simulation's clock, so that no stamp is 0.
EPOCH_S = 1.0
#: Coupler angle (rad) off its stop beyond which the finger is in an encompassing phase.
ENCOMPASSING_MARGIN = 0.01
#: Joints of the true side: the spring link, the follower and the driver.
JOINTS = ('right_spring_link_joint', 'right_follower_joint', 'right_driver_joint')
#: N m of driver torque per gCU count.
TORQUE_PER_COUNT = 1.0 / CURRENT_COUNTS_PER_NM
FINGER = 'right'


def catalogue(count: int = 80, seed: int = 7, near_closure: int = 0) -> list[SensedStart]:
    """Return ``count`` seeded grasps from open, then ``near_closure`` more (module docstring).

    Over the whole pad (k2 from 0.2 to 0.95 l2 at first contact), first contacts at driver
    angles 0.05-0.75 rad, a 1 mm sphere or a 10 mm cylinder in turn, frictionless and with
    the pads' 0.6 in turn, force limits over rFR 0-255 (0.21-2.5 N m), the servo's speeds;
    every fifth grasp a fast closing (the target at the goal at once). Then
    (:func:`near_closure_catalogue`) the first contacts near full closure where the
    Menagerie model loses objects or lets a contact go and come back.
    """
    return _spread(count, seed) + near_closure_catalogue(near_closure, seed + 1)


def near_closure_catalogue(count: int, seed: int = 8) -> list[SensedStart]:
    """Return ``count`` grasps met near full closure (driver 0.70-0.78 rad at the contact).

    In turn: a fast closing over the pad (k2 0.3-0.95 l2; a sphere or a cylinder, force
    limits rFR 100-255), where the model loses the object for good (measured: an impact at
    the input's travel end that separates the pad and never closes again), and a servo
    closing at the pad's inner end (k2 0.16-0.35 l2), where the contact separates for tenths
    of a second and comes back with the finger at its input limit.
    """
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        fast = i % 2 == 0
        cylinder = (i // 2) % 2 == 1
        out.append(SensedStart(
            k2=float(rng.uniform(0.3, 0.95) if fast else rng.uniform(0.16, 0.35)) * 0.04452,
            contact_driver=float(rng.uniform(0.70, 0.78)),
            force=int(rng.integers(100, 256)), speed=int(rng.integers(0, 256)), fast=fast,
            radius=0.01 if cylinder else 0.001, shape='cylinder' if cylinder else 'sphere',
            friction=0.6 if (i // 4) % 2 == 1 else 0.0))
    return out


def _spread(count: int, seed: int) -> list[SensedStart]:
    """Return the grasps over the workspace (:func:`catalogue`'s first ``count``)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        cylinder = i % 2 == 1
        out.append(SensedStart(
            k2=float(rng.uniform(0.2, 0.95) * 0.04452),
            contact_driver=float(rng.uniform(0.05, 0.75)),
            force=int(rng.integers(0, 256)), speed=int(rng.integers(0, 256)),
            fast=i % 5 == 4, radius=0.01 if cylinder else 0.001,
            shape='cylinder' if cylinder else 'sphere',
            friction=0.6 if (i // 2) % 2 == 1 else 0.0))
    return out


def true_samples(run: SensedRun) -> Iterator[Sample]:
    """Yield what MuJoCo knows, as bag samples: the three joints (Ta from gCU) and the contacts."""
    for i, t in enumerate(run.t.tolist()):
        s = t + EPOCH_S
        q1, q2, qd, _ = run.joints[i].tolist()
        yield JointSample(s, JOINTS, (q1, q2, qd), (), (0.0, 0.0, float(
            run.current[i]) * TORQUE_PER_COUNT), s)
        yield ContactSample(s, FINGER, 'proximal', math.nan, '', s)
        yield ContactSample(s, FINGER, 'distal', float(run.k2[i]), '', s)


def estimated_samples(run: SensedRun, imu: bool = True) -> Iterator[Sample]:
    """Yield what the gripper and its pad report: the driver at gPO, gCU, the pad's frames.

    With ``imu``, the pad's IMU too (its counts in rad/s and m/s^2, as a TSF-85 driver
    publishes them), after the frame of the same instant.
    """
    for i, t in enumerate(run.t.tolist()):
        s = t + EPOCH_S
        yield JointSample(s, (JOINTS[2],), (float(run.gpo[i]),), (),
                          (float(run.current[i]),), s)
        frame = run.frames[i]
        yield TactileSample(s, FINGER, frame.shape[0], frame.shape[1], 'mono16', False,
                            2 * frame.shape[1], frame.astype('<u2').tobytes(), '', s)
        if imu and len(run.gyro):
            w = run.gyro[i].astype(float) / GYRO_COUNTS_PER_RAD_S
            a = run.accel[i].astype(float) / ACCEL_COUNTS_PER_M_S2
            yield ImuSample(s, FINGER, (w[0], w[1], w[2]), (a[0], a[1], a[2]), '', s)


def bag_messages(run: SensedRun, frames: np.ndarray | None = None, imu: bool = True,
                 effort: bool = False) -> Iterator[tuple[str, str, int, Any]]:
    """Yield a bag's messages of what a 2F-85 with TSF-85 pads publishes (the demo's).

    Per sample: /clock, /joint_states with ``right_driver_joint`` alone (gPO as an angle; its
    effort Ta in N m from gCU if ``effort``, else none), then 1 us later the pad's frame on
    /right/tactile/pressure (``frames`` replaces the run's) and 2 us later, with ``imu``,
    its IMU on /right/tactile/imu; header stamps at the sample's time.
    """
    from grasp_state_monitor.bags.writer import clock, imu_message, joint_state, pressure_image

    frames = run.frames if frames is None else frames
    for i, t in enumerate(run.t.tolist()):
        ns = round((t + EPOCH_S) * 1e9)
        torque = [float(run.current[i]) * TORQUE_PER_COUNT] if effort else []
        yield '/clock', 'rosgraph_msgs/msg/Clock', ns, clock(ns)
        yield '/joint_states', 'sensor_msgs/msg/JointState', ns, joint_state(
            ns, [JOINTS[2]], [float(run.gpo[i])], [], torque)
        yield '/right/tactile/pressure', 'sensor_msgs/msg/Image', ns + 1000, pressure_image(
            ns, frames[i])
        if imu and len(run.gyro):
            yield '/right/tactile/imu', 'sensor_msgs/msg/Imu', ns + 2000, imu_message(
                ns, run.gyro[i] / GYRO_COUNTS_PER_RAD_S, run.accel[i] / ACCEL_COUNTS_PER_M_S2)


@functools.lru_cache(maxsize=8)
def _supervisor(path: str, radius: float, friction: float) -> Supervisor:
    overrides: dict[str, Any] = {f'{FINGER}.contact.shape': 'circle',
                                 f'{FINGER}.contact.radius': radius,
                                 f'{FINGER}.model.friction': friction}
    if 'tsf85' in path:
        overrides[f'{FINGER}.estimator.effort_to_torque'] = TORQUE_PER_COUNT
    return Supervisor(config_from_files([path], overrides).monitor)


def _replay(path: str, start: SensedStart, samples: Iterable[Sample]
            ) -> tuple[FingerSummary, list[FingerReport]]:
    sup = _supervisor(path, start.radius, start.friction)
    sup.reset()
    replay = BagReplay(sup, keep_reports=True)
    for sample in samples:
        replay.feed(sample)
    summary = replay.finish()[FINGER]
    return summary, list(replay.reports or [])


@dataclass
class Comparison:
    """One grasp: the truth and the two monitors (see the module docstring).

    Attributes:
        run: The simulated grasp.
        true: The summary of the monitor fed the true inputs.
        estimated: The summary of the monitor fed the gripper's and the pad's reports.
        errors: Per encompassing-phase sample, the estimate's (theta1, theta2, k2) error.
        modes: Reports of the estimated side per estimate mode.
        held_at_end: Whether the estimated side's last report has a distal contact (the
            pad's): a contact that came back is held, a lost object is not.
        end_forces: The normal force on the pad at the last sample (N): MuJoCo's, and the
            distal force f2 of the true and of the estimated side's last report (NaN
            without a distal contact).
    """

    run: SensedRun
    true: FingerSummary
    estimated: FingerSummary
    errors: np.ndarray
    modes: dict[str, int] = field(default_factory=dict)
    held_at_end: bool = True
    end_forces: tuple[float, float, float] = (math.nan, math.nan, math.nan)

    @property
    def told(self) -> bool:
        """Whether the estimated side tells MuJoCo's loss from a contact that came back."""
        return self.held_at_end == (self.run.outcome != 'LOST')

    @property
    def agree(self) -> bool:
        """Whether the two final predicted outcomes are the same."""
        return self.true.predicted_outcome == self.estimated.predicted_outcome

    @property
    def loss_s(self) -> float | None:
        """Return MuJoCo's loss on the stamps' clock (s), None if the object was held."""
        return None if self.run.loss_s is None else self.run.loss_s + EPOCH_S

    def warned(self, side: FingerSummary) -> bool:
        """Whether ``side`` warned of the loss before MuJoCo's loss (False: no loss)."""
        loss = self.loss_s
        return (loss is not None and side.first_warning_s is not None
                and side.first_warning_s <= loss)

    @property
    def lead_lost_s(self) -> float | None:
        """Lead time lost by the estimate: its first warning minus the true side's (s)."""
        a, b = self.true.first_warning_s, self.estimated.first_warning_s
        if self.loss_s is None or a is None or b is None:
            return None
        return b - a


def _errors(run: SensedRun, reports: list[FingerReport]) -> np.ndarray:
    """(theta1, theta2, k2) errors of the estimated reports in encompassing phases."""
    index = {round(t + EPOCH_S, 9): i for i, t in enumerate(run.t.tolist())}
    rows = []
    for r in reports:
        i = index.get(round(r.stamp_s, 9))
        if i is None or not r.distal_contact or math.isnan(run.k2[i]):
            continue
        q1, q2, _, qc = run.joints[i].tolist()
        if qc > -ENCOMPASSING_MARGIN:
            continue
        rows.append((r.theta1 - q1, r.theta2 - q2, r.k2_over_l2 * 0.04452 - run.k2[i]))
    return np.array(rows).reshape(-1, 3)


def compare(start: SensedStart, seed: int = 0, imu: bool = True) -> Comparison:
    """Simulate one grasp and feed both monitors (module docstring); ``imu``: the pad's too."""
    run = run_sensed_grasp(start, seed=seed)
    true, true_reports = _replay('config/robotiq_2f85.yaml', start, true_samples(run))
    est, reports = _replay('config/robotiq_2f85_tsf85.yaml', start,
                           estimated_samples(run, imu))
    modes: dict[str, int] = {}
    for r in reports:
        modes[r.estimate_mode] = modes.get(r.estimate_mode, 0) + 1
    held = bool(reports) and bool(reports[-1].distal_contact)
    forces = (float(run.force[-1]) if len(run.force) else math.nan,
              _end_force(true_reports), _end_force(reports))
    return Comparison(run, true, est, _errors(run, reports), modes, held, forces)


def _end_force(reports: list[FingerReport]) -> float:
    """f2 (N) of the last report, NaN without one or without a distal contact."""
    return reports[-1].f2 if reports and reports[-1].distal_contact else math.nan


#: MuJoCo's ends at rest whose contact force :func:`rest_forces` compares, by the judge's name.
REST_ENDS = ('STABLE_TRANSMISSION_STOP', 'STABLE_INPUT_LIMIT', 'STABLE_EQUILIBRIUM',
             'STABLE_FRICTION')
#: MuJoCo's force (N) below which an end's ratio is not taken (a contact nearly gone).
REST_FORCE_MIN = 0.5


def rest_forces(comparisons: list[Comparison]) -> dict[str, dict[str, float]]:
    """Return, per MuJoCo end at rest, the reported f2 over MuJoCo's force on the pad.

    For each end of :data:`REST_ENDS` and each side: the grasps, the median ratio and the
    worst ``|ratio - 1|``, over the grasps that end there with more than
    :data:`REST_FORCE_MIN` N on the pad and a distal contact reported.
    """
    out: dict[str, dict[str, float]] = {}
    for end in REST_ENDS:
        row: dict[str, float] = {}
        for side, i in (('true', 1), ('estimated', 2)):
            ratios = np.array([c.end_forces[i] / c.end_forces[0] for c in comparisons
                               if c.run.outcome == end and c.end_forces[0] > REST_FORCE_MIN
                               and math.isfinite(c.end_forces[i])])
            row[f'{side}_grasps'] = float(len(ratios))
            row[f'{side}_median'] = float(np.median(ratios)) if len(ratios) else math.nan
            row[f'{side}_worst'] = (float(np.max(np.abs(ratios - 1.0))) if len(ratios)
                                    else math.nan)
        out[end] = row
    return out


def summarise(comparisons: list[Comparison]) -> dict[str, Any]:
    """Return the catalogue's numbers: agreement, losses warned, lead time, errors, forces."""
    n = len(comparisons)
    losses = [c for c in comparisons if c.loss_s is not None]
    lost = [c.lead_lost_s for c in losses if c.lead_lost_s is not None]
    errors = np.concatenate([c.errors for c in comparisons]) if comparisons else np.zeros(
        (0, 3))
    rms = np.sqrt(np.mean(errors ** 2, axis=0)) if errors.size else np.full(3, np.nan)
    return {
        'grasps': n, 'agree': sum(c.agree for c in comparisons),
        'losses': len(losses), 'warned_true': sum(c.warned(c.true) for c in losses),
        'warned_estimated': sum(c.warned(c.estimated) for c in losses),
        'lead_lost_median_s': float(np.median(lost)) if lost else math.nan,
        'lead_lost_worst_s': float(np.max(lost)) if lost else math.nan,
        'rms_theta1': float(rms[0]), 'rms_theta2': float(rms[1]), 'rms_k2': float(rms[2]),
        'encompassing_samples': int(errors.shape[0]),
        'returns': sum(bool(c.run.returns) for c in comparisons),
        'told': sum(c.told for c in comparisons if c.loss_s is not None or c.run.returns),
        'fast': sum(c.run.start.fast for c in comparisons),
        'fast_agree': sum(c.agree for c in comparisons if c.run.start.fast),
        # The grasps where the other finger's pad touches this one (outside the one-finger
        # model): how many, and how many of the disagreements, losses and returns they hold.
        'pads_meet': sum(met(c) for c in comparisons),
        'pads_meet_disagree': sum(met(c) and not c.agree for c in comparisons),
        'pads_meet_losses': sum(met(c) for c in losses),
        'pads_meet_returns': sum(met(c) and bool(c.run.returns) for c in comparisons),
        'rest_forces': rest_forces(comparisons),
    }


def met(c: Comparison) -> bool:
    """Whether the two fingers' pads touched during the grasp (:attr:`SensedRun.pads_meet_s`)."""
    return c.run.pads_meet_s is not None
