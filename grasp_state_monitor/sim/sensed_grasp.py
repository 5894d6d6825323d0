"""A 2F-85 grasp from open, as the gripper and its TSF-85 pads report it, with MuJoCo's truth.

The Menagerie 2F-85 under its position servo (:class:`~grasp_state_monitor.sim.
robotiq_servo.RobotiqServo`) starts open, at rest on its coupler stop (recorded for
:data:`PRE_ROLL_S` before the command, as a recording started before the grasp is), and
closes towards
rPR = 255 at the requested speed (rSP) under the force limit (rFR); a fast closing jumps the
servo's target to the goal at once, so that the driver takes the force limit from rest (a
constant Ta). The fixed object is placed where the rigidly closing finger meets it at the
driver angle ``contact_driver`` with the pad at ``k2`` (:func:`rigid_state`). The run records
at ``rate`` Hz what a real gripper publishes (gPO as a driver angle, gCU, one TSF-85 frame:
:mod:`~grasp_state_monitor.sim.tsf85`) and what only MuJoCo knows (the four joint angles,
the pad's force-weighted contact location and force).

It ends at rest with the object on the pad, or once the contact has been absent for
:data:`RETURN_WINDOW` s: a contact that separates and comes back within it (as one met near
the pad's inner end near full closure does, for 0.3-0.5 s) is not a loss. The judge
(:func:`judge`): ``LOST`` (the object left the pad and did not come back; the time of the last
touch is the loss), or the limit the finger rests on (``STABLE_TRANSMISSION_STOP``,
``STABLE_INPUT_LIMIT``, ``STABLE_JOINT_LIMIT``), else ``STABLE_EQUILIBRIUM`` (frictionless) or
``STABLE_FRICTION``.

:func:`run_empty_closing` closes the gripper on nothing, with pads that feel each other: the
frames hold the other pad's pressure, as a real TSF-85 measures it (the catalogue's frames
hold the object's only). This module does not import the numerical core. Lengths m, angles
rad, torques N m, times s.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools
import math

from grasp_state_monitor.sim.robotiq_servo import (
    force_limit,
    GripperObject,
    object_on_pad,
    PadContact,
    RobotiqServo,
    ServoCommand,
)
from grasp_state_monitor.sim.tsf85 import gpo_angle, SimulatedImu, SimulatedPad
import numpy as np

__all__ = ['AWAY', 'PADS_MEET_N', 'RETURN_WINDOW', 'SensedRun', 'SensedStart', 'judge',
           'rigid_state', 'run_empty_closing', 'run_sensed_grasp']

#: A contact absent this long (s) is lost for good (a returning one comes back within it).
RETURN_WINDOW = 1.0
#: Time (s) recorded at rest, open, before the closing's command is written.
PRE_ROLL_S = 0.2
#: Rest: every joint of the right chain slower than this (rad/s) for REST_TIME s.
REST_SPEED, REST_TIME = 2e-3, 0.1
#: Distance (rad) to a joint's range that counts as resting on it.
LIMIT_TOLERANCE = 2e-3
#: Joint damping of the chains from the first contact on: max(DAMPING, DAMPING_PER_TORQUE x
#: the force limit), as the torque-driven runs (:mod:`~grasp_state_monitor.sim.
#: gripper_runs`), so that a slide under the saturated servo is quasi-static. Before it the
#: model's own damping: at 0.05 N m s/rad a full-speed free closing would leave the coupler's
#: stop by 0.19 rad (measured), at the model's own by 0.9 mrad.
DAMPING, DAMPING_PER_TORQUE = 0.02, 0.1
#: Normal force (N) between the two pads above which they touch.
PADS_MEET_N = 0.01
#: The finger whose frames and IMU are recorded besides the monitored (right) one's.
OTHER = 'left'


@dataclass(frozen=True)
class SensedStart:
    """One grasp from open.

    Attributes:
        k2: Where on the pad the rigidly closing finger meets the object (m).
        contact_driver: The driver angle at that first contact (rad).
        force: rFR, 0-255 (the force limit, :func:`~grasp_state_monitor.sim.robotiq_servo.
            force_limit`: 0.21-2.5 N m).
        speed: rSP, 0-255 (20-150 mm/s).
        fast: Whether the servo's target jumps to the goal (a constant Ta from rest).
        radius: Object radius (m).
        shape: 'sphere' or 'cylinder' (axis along the joint axes).
        friction: Sliding friction of the pad-object contacts (0: frictionless).
    """

    k2: float
    contact_driver: float
    force: int = 128
    speed: int = 255
    fast: bool = False
    radius: float = 0.001
    shape: str = 'sphere'
    friction: float = 0.0

    @property
    def torque(self) -> float:
        """The force limit (N m): the Ta of the saturated servo."""
        return force_limit(self.force)


@dataclass
class SensedRun:
    """A recorded and judged grasp (see the module docstring); series at ``rate`` Hz.

    Attributes:
        start: The start.
        outcome: The judge's outcome (:func:`judge`).
        loss_s: Time of the loss (s, the last touch), None if not lost.
        returns: Separations that came back (each ``(left (s), back (s))``).
        t: Sample times (s).
        gpo: gPO as a driver angle (rad).
        current: gCU (counts; :data:`~grasp_state_monitor.sim.robotiq_servo.
            CURRENT_COUNTS_PER_NM` per N m of driver torque).
        joints: True (theta1, theta2, driver, coupler) (rad), one row per sample.
        k2: True force-weighted contact location (m), NaN without contact.
        force: True normal force on the pad (N).
        frames: TSF-85 frames, uint16 mN, ``(samples, 7, 4)``.
        rate: Sample rate (Hz).
        gyro: The pad IMU's gyroscope, int16 counts in the follower's frame, ``(samples, 3)``
            (:class:`~grasp_state_monitor.sim.tsf85.SimulatedImu`).
        accel: Its accelerometer, int16 counts, ``(samples, 3)``.
        pads_force: Normal force (N) of the other finger's pad on this one, per sample (0:
            the pads apart; :meth:`~grasp_state_monitor.sim.robotiq_servo.RobotiqServo.
            pads_contacts`).
        other_pad: The other finger's pad surface in this finger's palm frame, per sample:
            its point at k = 0 (x, y, m) and unit direction (x, y)
            (:meth:`~grasp_state_monitor.sim.robotiq_servo.RobotiqServo.pad_line`).
        other_joints: The other finger's true joints, as ``joints``.
        other_frames: The other finger's TSF-85 frames, as ``frames``: what touches its pad
            (this finger's pad, an object), with noise of its own.
        other_gyro: The other finger's pad IMU, as ``gyro`` (a bias and noise of its own).
        other_accel: Its accelerometer, as ``accel``.
    """

    start: SensedStart
    outcome: str
    loss_s: float | None
    returns: list[tuple[float, float]]
    t: np.ndarray
    gpo: np.ndarray
    current: np.ndarray
    joints: np.ndarray
    k2: np.ndarray
    force: np.ndarray
    frames: np.ndarray
    rate: float
    termination: str = field(default='')
    gyro: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int16))
    accel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int16))
    pads_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    other_pad: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    other_joints: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    other_frames: np.ndarray = field(default_factory=lambda: np.zeros((0, 7, 4), np.uint16))
    other_gyro: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int16))
    other_accel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int16))

    def other_finger(self) -> SensedRun:
        """Return the run as the other finger records it: its joints, frames and IMU.

        The driver (gPO, gCU) is the same; ``k2`` is unknown (NaN) and ``force`` is the
        pads' force (this finger's pad is what presses the other one); ``other_*`` are this
        finger's.
        """
        return replace(self, joints=self.other_joints, frames=self.other_frames,
                       gyro=self.other_gyro, accel=self.other_accel,
                       k2=np.full(len(self.t), math.nan), force=self.pads_force,
                       other_joints=self.joints, other_frames=self.frames,
                       other_gyro=self.gyro, other_accel=self.accel)

    @property
    def pads_meet_s(self) -> float | None:
        """Time (s) the two fingers' pads first touch (above :data:`PADS_MEET_N`), or None."""
        meet = np.flatnonzero(self.pads_force > PADS_MEET_N)
        return float(self.t[meet[0]]) if meet.size else None


@functools.lru_cache(maxsize=1)
def _free_closing() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Driver, theta1, theta2 of a slow free closing (the object out of reach)."""
    servo = RobotiqServo(GripperObject((1.0, 1.0, 1.0), 0.001))
    servo.place(0.0, 0.0)
    servo.activate(instantly=True)
    servo.set_command(ServoCommand(True, True, 255, 0, 255))
    rows = []
    for _ in range(int(5.0 / servo.dt)):
        servo.step()
        q1, q2, qd, _ = servo.joints('right')
        rows.append((qd, q1, q2))
    data = np.array(rows[::10])
    order = np.argsort(data[:, 0])
    return data[order, 0], data[order, 1], data[order, 2]


def rigid_state(driver: float) -> tuple[float, float]:
    """(theta1, theta2) (rad) of the finger closing slowly in free space at ``driver`` (rad)."""
    qd, q1, q2 = _free_closing()
    return float(np.interp(driver, qd, q1)), float(np.interp(driver, qd, q2))


def _damping(start: SensedStart) -> float:
    return max(DAMPING, DAMPING_PER_TORQUE * start.torque)


def _raise_damping(servo: RobotiqServo, damping: float) -> None:
    """Set the damping (N m s/rad) of both fingers' chain joints, from now on."""
    for chain in servo.chains.values():
        for joint in (chain.proximal, chain.distal, chain.actuator, chain.coupler):
            servo.model.dof_damping[servo.model.jnt_dofadr[joint]] = damping


def run_sensed_grasp(start: SensedStart, rate: float = 100.0, seconds: float = 5.0,
                     seed: int = 0) -> SensedRun:
    """Run one grasp from open and judge it (module docstring)."""
    theta1, theta2 = rigid_state(start.contact_driver)
    obj = object_on_pad(theta1, start.k2, theta2, start.radius, start.shape, start.friction)
    return _run(RobotiqServo(obj), start, rate, seconds, seed, felt_pads=False)


#: Where :func:`run_empty_closing` puts the object: a metre away, out of the fingers' reach.
AWAY = (0.0, 0.0, 1.0)


def run_empty_closing(force: int = 128, speed: int = 255, fast: bool = False,
                      rate: float = 100.0, seconds: float = 2.0, seed: int = 0) -> SensedRun:
    """Close the gripper on nothing; the pad's frames feel the other pad (module docstring).

    ``force``, ``speed`` and ``fast`` as in :class:`SensedStart`. The run ends after
    ``seconds`` (judged ``TIMEOUT``: no object is met); its ``k2`` and ``force`` are NaN and
    0 (no object), ``pads_force`` is the other pad's force on this one.
    """
    start = SensedStart(math.nan, math.nan, force, speed, fast)
    return _run(RobotiqServo(GripperObject(AWAY)), start, rate, seconds, seed, felt_pads=True)


def _run(servo: RobotiqServo, start: SensedStart, rate: float, seconds: float, seed: int,
         felt_pads: bool) -> SensedRun:
    """Run the servo's closing from open (``felt_pads``: the frames feel the other pad)."""
    servo.place(0.0, 0.0)
    servo.activate(instantly=True)
    pad = SimulatedPad.on_2f85(line=start.shape == 'cylinder')
    rng = np.random.default_rng(seed)
    imu = np.random.default_rng((seed, 1))     # its own stream: the pad's frames unchanged
    log = _Log(imu_bias=SimulatedImu().bias(imu), imu_rng=imu, felt_pads=felt_pads,
               other=_OtherLog.seeded(seed))
    every = max(1, round(1.0 / (rate * servo.dt)))
    chain = servo.chains['right']
    joints = (chain.proximal, chain.distal, chain.actuator, chain.coupler)
    dofs = [int(servo.model.jnt_dofadr[j]) for j in joints]
    damped = False
    command = round(PRE_ROLL_S / servo.dt)
    for step in range(command + int(seconds / servo.dt) + 1):
        if step == command:
            servo.set_command(ServoCommand(True, True, 255, start.speed, start.force),
                              ramped=start.fast)
        contacts = servo.pad_contacts('right')
        if contacts and not damped:
            _raise_damping(servo, _damping(start))
            damped = True
        if step % every == 0:
            log.sample(servo, contacts, pad, rng)
        if log.done(servo.time, float(np.abs(servo.data.qvel[dofs]).max()), bool(contacts),
                    servo.dt):
            break
        servo.step()
    return log.run(start, servo, rate)


@dataclass
class _OtherLog:
    """What the other finger records: its joints, its pad's frames and IMU (own noise)."""

    rng: np.random.Generator
    imu_rng: np.random.Generator
    imu_bias: np.ndarray
    joints: list[tuple[float, ...]] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)
    imu: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    orientation: np.ndarray | None = None

    @classmethod
    def seeded(cls, seed: int) -> _OtherLog:
        """Return a log whose noise streams are the run's ``seed``'s own (not this finger's)."""
        imu = np.random.default_rng((seed, 3))
        return cls(np.random.default_rng((seed, 2)), imu, SimulatedImu().bias(imu))

    def sample(self, servo: RobotiqServo, pad: SimulatedPad, period: float) -> None:
        """Record the other finger's joints, frame and IMU now (``period``: since the last, s)."""
        side = OTHER
        self.joints.append(servo.joints(side))
        self.frames.append(pad.frame([*servo.pad_contacts(side), *servo.pads_contacts(side)],
                                     self.rng))
        now = SimulatedImu.orientation(servo, side)
        previous = self.orientation if self.orientation is not None else now
        self.imu.append(SimulatedImu().read(servo, side, previous, period, self.imu_bias,
                                            self.imu_rng))
        self.orientation = now


@dataclass
class _Log:
    """The samples and the contact's history of one run."""

    imu_bias: np.ndarray
    imu_rng: np.random.Generator
    rows: list[tuple[float, ...]] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)
    pads: list[float] = field(default_factory=list)
    other_pad: list[tuple[float, ...]] = field(default_factory=list)
    imu: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    orientation: np.ndarray | None = None
    touched: bool = False
    last_touch: float = -math.inf
    absent_since: float | None = None
    returns: list[tuple[float, float]] = field(default_factory=list)
    still: float = 0.0
    termination: str = 'timeout'
    felt_pads: bool = False
    other: _OtherLog | None = None

    def sample(self, servo: RobotiqServo, contacts: list[PadContact], pad: SimulatedPad,
               rng: np.random.Generator) -> None:
        total = sum(c.normal_force for c in contacts)
        k2 = (sum(c.k * c.normal_force for c in contacts) / total if total > 1e-9 else (
            float(np.mean([c.k for c in contacts])) if contacts else math.nan))
        q1, q2, qd, qc = servo.joints('right')
        self.rows.append((servo.time, gpo_angle(qd), servo.status().current, q1, q2, qd, qc,
                          k2, total))
        others = servo.pads_contacts('right')
        self.frames.append(pad.frame([*contacts, *others] if self.felt_pads else contacts, rng))
        self.pads.append(sum(c.normal_force for c in others))
        point, direction = servo.pad_line('left', 'right')
        self.other_pad.append((*point, *direction))
        now = SimulatedImu.orientation(servo, 'right')
        previous = self.orientation if self.orientation is not None else now
        period = servo.time - self.rows[-2][0] if len(self.rows) > 1 else 1.0
        self.imu.append(SimulatedImu().read(servo, 'right', previous, period, self.imu_bias,
                                            self.imu_rng))
        self.orientation = now
        if self.other is not None:
            self.other.sample(servo, pad, period)

    def done(self, t: float, speed: float, touching: bool, dt: float) -> bool:
        """Track the contact; whether the run ends now (rest on the object, or lost)."""
        if touching:
            if self.absent_since is not None and self.touched:
                self.returns.append((self.absent_since, t))
            self.touched, self.last_touch, self.absent_since = True, t, None
        elif self.touched and self.absent_since is None:
            self.absent_since = t
        self.still = self.still + dt if speed < REST_SPEED else 0.0
        if touching and self.still >= REST_TIME:
            self.termination = 'rest'
            return True
        if self.absent_since is not None and t - self.absent_since >= RETURN_WINDOW:
            self.termination = 'separated'
            return True
        return False

    def run(self, start: SensedStart, servo: RobotiqServo, rate: float) -> SensedRun:
        data = np.array(self.rows)
        outcome = judge(servo, start, self.termination)
        loss = self.last_touch if outcome == 'LOST' else None
        return SensedRun(start, outcome, loss, self.returns, data[:, 0], data[:, 1],
                         data[:, 2], data[:, 3:7], data[:, 7], data[:, 8],
                         np.array(self.frames), rate, self.termination,
                         np.array([g for g, _ in self.imu]), np.array([a for _, a in self.imu]),
                         np.array(self.pads), np.array(self.other_pad).reshape(-1, 4),
                         *self._other_arrays())

    def _other_arrays(self) -> tuple[np.ndarray, ...]:
        """Return the other finger's joints, frames, gyroscope and accelerometer arrays."""
        o = self.other
        if o is None:
            return (np.zeros((0, 4)), np.zeros((0, 7, 4), np.uint16),
                    np.zeros((0, 3), np.int16), np.zeros((0, 3), np.int16))
        return (np.array(o.joints).reshape(-1, 4), np.array(o.frames),
                np.array([g for g, _ in o.imu]), np.array([a for _, a in o.imu]))


def _at_limit(servo: RobotiqServo, joint: int, q: float) -> bool:
    m = servo.model
    lo, hi = m.jnt_range[joint]
    return bool(m.jnt_limited[joint]) and min(abs(q - lo), abs(q - hi)) < LIMIT_TOLERANCE


def judge(servo: RobotiqServo, start: SensedStart, termination: str) -> str:
    """Return the outcome of a run's end (module docstring); 'TIMEOUT' if it did not end."""
    if termination == 'separated':
        return 'LOST'
    if termination != 'rest':
        return 'TIMEOUT'
    chain = servo.chains['right']
    q1, q2, qd, qc = servo.joints('right')
    if _at_limit(servo, chain.coupler, qc):
        return 'STABLE_TRANSMISSION_STOP'
    if _at_limit(servo, chain.actuator, qd):
        return 'STABLE_INPUT_LIMIT'
    if _at_limit(servo, chain.proximal, q1) or _at_limit(servo, chain.distal, q2):
        return 'STABLE_JOINT_LIMIT'
    return 'STABLE_FRICTION' if start.friction > 0.0 else 'STABLE_EQUILIBRIUM'
