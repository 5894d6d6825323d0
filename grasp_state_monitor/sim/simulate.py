"""Run a finger scenario in MuJoCo and judge its outcome from the simulation alone.

A scenario either closes the finger from open under an actuator torque ramp, or starts it
from a contact state (k2, theta2) with the distal contact only, the object being placed
from the kinematics so that it touches the distal phalanx at k2.  The run ends when the
finger is at rest (joint velocities below ``REST_SPEED`` for ``REST_HOLD``) or the object is
lost (contact at the fingertip, k2 >= l2, or no distal contact for ``LOSS_HOLD_S``, the rule of
:mod:`grasp_state_monitor.conventions` that the monitor's analysis of a bag applies too).

A closed-loop controller (``simulate(..., controller=f)``) answers each sample with the
actuator torque, or with a :class:`Command`: a torque, a distal spring stiffness (applied at
runtime: the joint's stiffness in the compiled model changes from that sample on), or an
**open and regrasp**. A regrasp is represented so: from the sample it is asked on, the
controller is no longer called and the actuator applies the opening torque ``-Ta`` (the
scenario's torque, reversed) until the distal contact has been absent for ``LOSS_HOLD_S``:
the object is then *released* (if it reaches the fingertip first, it is lost as in any run).
The hand's regrasp sequence then places the object at the scenario's ``regrasp_start`` (a
start deeper in the hand) and the finger grasps again from there in open loop; the judged
outcome is that of the second grasp, with ``regrasp_time`` (the command) and
``released_time`` in the ground truth. Without a ``regrasp_start`` the run ends released
(outcome None, termination 'released').

Ground truth is what MuJoCo did:

* object reached the fingertip with theta2 increasing -> EJECTION_CLOSING, decreasing ->
  EJECTION_OPENING; distal contact separated away from the tip -> DISTAL_CONTACT_LOST;
* at rest with proximal and distal contact -> STABLE_TWO_CONTACT;
* at rest on a joint limit -> STABLE_JOINT_LIMIT;
* at rest with the distal contact only, away from limits: the final state is restarted
  without friction; if the frictionless finger stays there -> STABLE_EQUILIBRIUM, if it
  moves away -> STABLE_FRICTION (friction was holding it).

Samples are what the monitor subscribes to: joint angles and velocities (rad, rad/s),
actuator torque Ta (config torque units) and contact locations as a tactile skin reports
them (MjData.contact[i].pos projected onto the phalanx axis from its joint, normal-force
weighted when there are several, in config units, NaN without contact).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
import math
import time
from typing import Any

from grasp_state_monitor.conventions import LOSS_HOLD_S
from grasp_state_monitor.sim.mjcf import (
    auto_length_scale,
    build_mjcf,
    linkage_points,
    ObjectPose,
    SimConfigError,
    SimFinger,
    SimObject,
    TIMESTEP,
)
import mujoco
import numpy as np

__all__ = [
    'SAMPLE_FIELDS',
    'ClosingStart',
    'Command',
    'Controller',
    'DistalStart',
    'GroundTruth',
    'Samples',
    'Scenario',
    'SimResult',
    'initial_qpos',
    'measure_joint_torques',
    'object_pose_for_distal_contact',
    'simulate',
]

#: Joint speed (rad/s) below which the finger counts as at rest.
REST_SPEED = 0.01
#: Time (s) the finger must stay below REST_SPEED to be at rest.
REST_HOLD = 0.15
#: Period (s) of the termination checks (independent of the sample rate).
CHECK_PERIOD = 1e-3
#: Simulated time (s) recorded after the terminating event.
TAIL = 0.1
#: Angular tolerance (rad) for "on a joint limit".
LIMIT_TOL = 0.03
#: Drift (rad) of the frictionless restart beyond which friction was holding the finger.
FRICTION_DRIFT = 0.01
#: Duration (s) of the frictionless restart.
FRICTION_CHECK_TIME = 0.3

#: Fields of one sample, as a :data:`Controller` receives them (Samples attributes).
SAMPLE_FIELDS = ('theta1', 'theta2', 'omega1', 'omega2', 'actuator_position',
                 'actuator_velocity', 'effort', 'k1', 'k2', 'f1', 'f2')


@dataclass(frozen=True)
class Command:
    """What a closed-loop controller asks of the finger at one sample.

    Attributes:
        torque: Actuator torque Ta to apply from then on (config torque units); None keeps it.
        stiffness: Distal spring stiffness to apply from then on (config torque units per
            rad, >= 0); None keeps it.
        regrasp: Open the finger and regrasp (module docstring); the other fields are then
            ignored.
    """

    torque: float | None = None
    stiffness: float | None = None
    regrasp: bool = False


#: A closed-loop controller: called at each sample with the simulated time (s) and the
#: noise-free sample (SAMPLE_FIELDS, config units); returns the actuator torque Ta (config
#: torque units) to apply from then on, a :class:`Command`, or None to keep the commands.
Controller = Callable[[float, Mapping[str, float]], 'float | Command | None']

OUTCOMES = ('STABLE_TWO_CONTACT', 'STABLE_EQUILIBRIUM', 'STABLE_JOINT_LIMIT',
            'STABLE_FRICTION', 'EJECTION_CLOSING', 'EJECTION_OPENING',
            'DISTAL_CONTACT_LOST', 'DEGENERATE')


@dataclass(frozen=True)
class DistalStart:
    """Start at rest with the distal contact only, at (k2, theta2) and theta1.

    Attributes:
        k2: Distal contact location from O1 (config units); for a line, the middle of the
            face.
        theta2: Distal joint angle (rad).
        theta1: Proximal joint angle (rad).
        ramp_time: Time (s) over which Ta rises from 0 (0: Ta from the start, so that the
            spring never acts alone).
    """

    k2: float
    theta2: float
    theta1: float = 0.0
    ramp_time: float = 0.0

    def to_mapping(self) -> dict[str, Any]:
        """Return the mapping form (config units, rad, s)."""
        return {'mode': 'distal', **asdict(self)}


@dataclass(frozen=True)
class ClosingStart:
    """Close the finger from (theta1, theta2) onto an object at ``pose``.

    Attributes:
        pose: The object's placement in the base frame (config units, rad).
        theta1: Initial proximal angle (rad).
        theta2: Initial distal angle (rad); None -> 0 clipped into the joint range.
        ramp_time: Time (s) over which Ta rises from 0.
    """

    pose: ObjectPose
    theta1: float = 0.0
    theta2: float | None = None
    ramp_time: float = 0.3

    def to_mapping(self) -> dict[str, Any]:
        """Return the mapping form (config units, rad, s)."""
        return {'mode': 'closing', 'object_x': self.pose.x, 'object_y': self.pose.y,
                'object_angle': self.pose.angle, 'theta1': self.theta1,
                'theta2': self.theta2, 'ramp_time': self.ramp_time}


@dataclass(frozen=True)
class Scenario:
    """A named simulation scenario.

    Attributes:
        name: Identifier (also the bag's directory name).
        model: The finger 'model' mapping (config units, rad, N m).
        contact: The object's 'contact' mapping {shape, radius, length} (config units).
        start: DistalStart or ClosingStart.
        expected: The outcome the scenario is meant to produce (None if open).
        description: One line on what it shows.
        length_scale: Metres per config unit (None -> auto_length_scale(l1)).
        torque_scale: N m per config torque unit (None -> length_scale, i.e. forces in N).
        duration: Maximum simulated time (s).
        theta1_range: Proximal joint range (rad).
        regrasp_start: Where the hand's regrasp sequence places the object after a
            controller's open-and-regrasp (module docstring); None: the run ends released.
        surface_offset: Distance of the phalanges' contact surfaces from the line through
            the joint axes, on the object's side (config units; half the thickness of a
            phalanx centred on its axis). Contact locations are still measured along the
            phalanx from its joint; for the monitor, a rod of radius r on such a surface
            moves as a circle of radius r + offset on the axis line.
    """

    name: str
    model: Mapping[str, Any]
    contact: Mapping[str, Any]
    start: DistalStart | ClosingStart
    expected: str | None = None
    description: str = ''
    length_scale: float | None = None
    torque_scale: float | None = None
    duration: float = 3.0
    theta1_range: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    regrasp_start: DistalStart | ClosingStart | None = None
    surface_offset: float = 0.0

    def to_mapping(self) -> dict[str, Any]:
        """Return a JSON-ready mapping of the definition."""
        out = {'name': self.name, 'description': self.description,
               'expected': self.expected, 'model': _plain(self.model),
               'contact': _plain(self.contact), 'start': self.start.to_mapping(),
               'length_scale': self.length_scale, 'torque_scale': self.torque_scale,
               'duration': self.duration, 'theta1_range': list(self.theta1_range)}
        if self.regrasp_start is not None:
            out['regrasp_start'] = self.regrasp_start.to_mapping()
        if self.surface_offset:
            out['surface_offset'] = self.surface_offset
        return out


@dataclass
class Samples:
    """Sampled time series of one run (what the monitor node subscribes to).

    Arrays have one entry per sample.  Angles in rad, speeds in rad/s, contact locations in
    config units (NaN: no contact), Ta in config torque units, normal forces in N of the
    simulation.  ``*_valid`` are False where a message was dropped.

    Attributes:
        t: Simulated time (s) since the start.
        theta1, theta2, omega1, omega2: Joint angles (rad) and speeds (rad/s).
        actuator_position, actuator_velocity: Actuator input angle (rad) and speed (rad/s):
            input link angle for a linkage, tendon excursion / r1 for a tendon.
        effort: Actuator torque Ta (config torque units).
        k1, k2: Proximal / distal contact locations (config units, NaN: no contact).
        f1: Proximal normal contact force (N, simulation units).
        f2: Distal normal contact force (N, simulation units).
        joint_valid, proximal_valid, distal_valid: Dropout masks.
        rate: Sample rate (Hz).
        length_scale: Metres per config unit used by the simulation.
        torque_scale: N m per config torque unit used by the simulation.
        joint_names: Names of the proximal, distal and actuator joints in the bag, or None
            for ``<finger>_joint_1``, ``<finger>_joint_2``, ``<finger>_actuator``.
        frames: frame_id of the proximal and distal contacts, or None for
            ``<finger>_proximal_link``, ``<finger>_distal_link``.
        finger: Finger name of the run (topic prefix), or None to take the writer's.
    """

    t: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    omega1: np.ndarray
    omega2: np.ndarray
    actuator_position: np.ndarray
    actuator_velocity: np.ndarray
    effort: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    joint_valid: np.ndarray
    proximal_valid: np.ndarray
    distal_valid: np.ndarray
    rate: float
    length_scale: float
    torque_scale: float
    joint_names: tuple[str, ...] | None = None
    frames: tuple[str, str] | None = None
    finger: str | None = None

    def __len__(self) -> int:
        """Return the number of samples."""
        return int(self.t.size)


@dataclass
class GroundTruth:
    """Outcome of a run as judged from the simulation.

    Attributes:
        scenario: The scenario definition (mapping).
        outcome: One of OUTCOMES, or None if the run neither settled nor lost the object
            (or released it for a regrasp without a regrasp start); after a regrasp, the
            outcome of the second grasp.
        termination: 'rest', 'tip', 'separated', 'timeout' or 'released'.
        final_k2: Distal contact location (config units) at rest or at the loss, or None.
        final_theta2: Distal angle (rad) at the event.
        final_theta1: Proximal angle (rad) at the event.
        time_lost: Simulated time (s) the object was lost, or None.
        time_event: Simulated time (s) of the terminating event (rest detected, loss,
            timeout).
        contacts_at_event: {'proximal': bool, 'distal': bool}.
        frictionless_drift: Largest joint motion (rad) of the frictionless restart, or None
            when it was not needed.
        object_pose: The object's placement {x, y, angle} (config units, rad, base frame).
        length_scale: Metres per config unit.
        torque_scale: N m per config torque unit.
        mujoco_version: Version string of the engine.
        regrasp_time: Simulated time (s) a controller asked to open and regrasp, or None.
        released_time: Simulated time (s) the opening finger released the object, or None;
            times after it (time_lost, time_event) count from the start of the first grasp.
    """

    scenario: dict[str, Any]
    outcome: str | None
    termination: str
    final_k2: float | None
    final_theta2: float
    final_theta1: float
    time_lost: float | None
    time_event: float
    contacts_at_event: dict[str, bool]
    frictionless_drift: float | None
    object_pose: dict[str, float]
    length_scale: float
    torque_scale: float
    mujoco_version: str = field(default_factory=lambda: mujoco.__version__)
    regrasp_time: float | None = None
    released_time: float | None = None

    def to_mapping(self) -> dict[str, Any]:
        """Return a JSON-ready mapping (NaN replaced by None)."""
        mapping: dict[str, Any] = _plain(asdict(self))
        return mapping


@dataclass
class SimResult:
    """Samples, ground truth and timing of one run.

    Attributes:
        samples: The sampled series.
        truth: The judged outcome.
        sim_time: Simulated time (s) of the main run.
        wall_time: Wall-clock time (s) of the main run (not the frictionless check).
    """

    samples: Samples
    truth: GroundTruth
    sim_time: float
    wall_time: float

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the main run."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


def _plain(value: Any) -> Any:
    """Convert to JSON-ready builtins (NaN/inf -> None)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def object_pose_for_distal_contact(finger: SimFinger, obj: SimObject, k2: float,
                                   theta2: float, theta1: float = 0.0,
                                   surface_offset: float = 0.0) -> ObjectPose:
    """Place the object so that it touches the distal phalanx at k2.

    The contact point is ``P = O1 + k2 (cos phi, sin phi) + offset n``, phi = theta1 +
    theta2, on the inner side of the phalanx (normal n = (-sin phi, cos phi)) at the
    surface ``surface_offset`` from its axis; a point or circle has its centre at
    P + radius n, a line has its face along the phalanx, centred on P.

    Args:
        finger: The finger (config units).
        obj: The object's shape (config units).
        k2: Contact location from O1 (config units).
        theta2: Distal angle (rad).
        theta1: Proximal angle (rad).
        surface_offset: Distance of the contact surface from the phalanx axis (config
            units).

    Returns:
        The object pose in the base frame (config units, rad).
    """
    phi = theta1 + theta2
    px = finger.l1 * math.cos(theta1) + k2 * math.cos(phi) - surface_offset * math.sin(phi)
    py = finger.l1 * math.sin(theta1) + k2 * math.sin(phi) + surface_offset * math.cos(phi)
    if obj.shape == 'line':
        return ObjectPose(px, py, phi)
    r = obj.body_radius(finger.l1)
    return ObjectPose(px - r * math.sin(phi), py + r * math.cos(phi), 0.0)


def initial_qpos(finger: SimFinger, theta1: float, theta2: float) -> np.ndarray:
    """Return the MuJoCo qpos of the finger at (theta1, theta2) (rad).

    For a linkage the input link and coupler angles come from the loop closure; the model's
    qpos0 is theta1 = theta2 = 0 with the loop closed.
    """
    if finger.transmission != 'linkage':
        return np.array([theta1, theta2])
    (p1x, p1y), (p2x, p2y) = linkage_points(finger, theta2)
    (q1x, q1y), (q2x, q2y) = linkage_points(finger, 0.0)
    alpha, alpha0 = math.atan2(p1y, p1x), math.atan2(q1y, q1x)
    beta, beta0 = math.atan2(p2y - p1y, p2x - p1x), math.atan2(q2y - q1y, q2x - q1x)
    return np.array([theta1, theta2, theta1 + alpha - alpha0,
                     (beta - alpha) - (beta0 - alpha0)])


class _Engine:
    """A compiled model with the handles the run loop needs."""

    def __init__(self, finger: SimFinger, obj: SimObject, pose: ObjectPose,
                 length_scale: float, torque_scale: float,
                 theta1_range: tuple[float, float], surface_offset: float = 0.0) -> None:
        self.finger = finger
        self.scale = length_scale
        self.torque_scale = torque_scale
        self.surface_offset = surface_offset
        xml = build_mjcf(finger, obj, pose, length_scale=length_scale,
                         torque_scale=torque_scale, theta1_range=theta1_range,
                         surface_offset=surface_offset)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.geom_prox = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, 'proximal_geom')
        self.geom_dist = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, 'distal_geom')
        self.geom_obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, 'object_geom')
        self.body_prox = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, 'finger_proximal_link')
        self.body_dist = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, 'finger_distal_link')
        self.joint_distal = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, 'finger_joint_2')
        self._force = np.zeros(6)

    def reset(self, qpos: np.ndarray) -> None:
        """Set the state to ``qpos`` at rest, t = 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.data)

    def contacts(self) -> tuple[float, float, float, float]:
        """Return (k1, k2, f1, f2): locations (m, NaN if none) and normal forces (N)."""
        d = self.data
        sums = {self.geom_prox: [0.0, 0.0, 0.0, 0], self.geom_dist: [0.0, 0.0, 0.0, 0]}
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = int(con.geom1), int(con.geom2)
            if self.geom_obj not in (g1, g2):
                continue
            g = g2 if g1 == self.geom_obj else g1
            if g not in sums:
                continue
            body = self.body_prox if g == self.geom_prox else self.body_dist
            origin = d.xpos[body]
            axis = d.xmat[body].reshape(3, 3)[:, 0]
            k = float(np.dot(con.pos - origin, axis))
            mujoco.mj_contactForce(self.model, d, i, self._force)
            fn = max(float(self._force[0]), 0.0)
            acc = sums[g]
            acc[0] += fn * k
            acc[1] += fn
            acc[2] += k
            acc[3] += 1
        out = []
        for g in (self.geom_prox, self.geom_dist):
            wk, fn, ks, n = sums[g]
            if n == 0:
                out.append((math.nan, 0.0))
            else:
                out.append((wk / fn if fn > 1e-9 else ks / n, fn))
        (k1, f1), (k2, f2) = out
        return k1, k2, f1, f2

    def actuator_state(self) -> tuple[float, float]:
        """Return the actuator input angle (rad) and speed (rad/s)."""
        d = self.data
        if self.finger.transmission == 'linkage':
            (q1x, q1y), _ = linkage_points(self.finger, 0.0)
            return float(d.qpos[2] + math.atan2(q1y, q1x)), float(d.qvel[2])
        ratio = self.finger.r2 / self.finger.r1
        return (float(d.qpos[0] + ratio * d.qpos[1]), float(d.qvel[0] + ratio * d.qvel[1]))


def _resolve(scenario: Scenario) -> tuple[SimFinger, SimObject, ObjectPose, float, float,
                                          float, float]:
    """Parse a scenario: finger, object, pose, scales, initial (theta1, theta2)."""
    finger = SimFinger.from_mapping(scenario.model)
    obj = SimObject.from_mapping(scenario.contact)
    length_scale = (auto_length_scale(finger.l1) if scenario.length_scale is None
                    else float(scenario.length_scale))
    torque_scale = (length_scale if scenario.torque_scale is None
                    else float(scenario.torque_scale))
    if length_scale <= 0 or torque_scale <= 0:
        raise SimConfigError('scenario.length_scale/torque_scale: must be > 0')
    start = scenario.start
    if isinstance(start, DistalStart):
        if not 0.0 < start.k2 < finger.l2:
            raise SimConfigError(f'start.k2: must lie in (0, l2 = {finger.l2}), got {start.k2}')
        if not finger.theta2_min <= start.theta2 <= finger.theta2_max:
            raise SimConfigError(f'start.theta2: {start.theta2} outside the joint range '
                                 f'[{finger.theta2_min}, {finger.theta2_max}]')
        pose = object_pose_for_distal_contact(finger, obj, start.k2, start.theta2,
                                              start.theta1, scenario.surface_offset)
        theta1, theta2 = start.theta1, start.theta2
    elif isinstance(start, ClosingStart):
        pose = start.pose
        theta1 = start.theta1
        theta2 = (min(max(0.0, finger.theta2_min), finger.theta2_max)
                  if start.theta2 is None else start.theta2)
    else:
        raise SimConfigError(f'scenario.start: expected DistalStart or ClosingStart, '
                             f'got {type(start).__name__}')
    return finger, obj, pose, length_scale, torque_scale, theta1, theta2


def simulate(scenario: Scenario, *, rate: float = 200.0, noise_std: float = 0.0,
             contact_noise_std: float | None = None, dropout: float = 0.0,
             seed: int = 0, controller: Controller | None = None) -> SimResult:
    """Run a scenario in MuJoCo; return its samples and the judged ground truth.

    Args:
        scenario: The scenario.
        rate: Sample rate (Hz, at most 1 / TIMESTEP = 5 kHz); the termination checks run
            at 1 kHz whatever the rate.
        noise_std: Standard deviation of Gaussian noise added to the sampled joint angles
            (rad).
        contact_noise_std: Standard deviation of Gaussian noise added to sampled contact
            locations (config units); None -> ``noise_std * l1``.
        dropout: Probability that each joint-state / contact message is dropped.
        seed: Seed of the noise and dropout generator.
        controller: Closes the loop: its torque replaces the scenario's (and its ramp) from
            the sample it answers on, its stiffness the spring's, and a regrasp opens the
            finger (module docstring); the judged outcome is that of the closed loop.

    Returns:
        The samples (of both grasps after a regrasp, the second one's times following the
        release), ground truth (independent of rate, noise and dropout) and timing.

    Raises:
        SimConfigError: The scenario's mapping or start is invalid.
        ValueError: A sampling parameter is out of range.
    """
    if not 0 < rate <= 1.0 / TIMESTEP:
        raise ValueError(f'rate: must be in (0, {1.0 / TIMESTEP:g}] Hz, got {rate!r}')
    if not 0.0 <= dropout < 1.0:
        raise ValueError(f'dropout: must be in [0, 1), got {dropout!r}')
    if noise_std < 0 or (contact_noise_std is not None and contact_noise_std < 0):
        raise ValueError('noise_std/contact_noise_std: must be >= 0')
    finger, obj, pose, lscale, tscale, theta1_0, theta2_0 = _resolve(scenario)
    engine = _Engine(finger, obj, pose, lscale, tscale, scenario.theta1_range,
                     scenario.surface_offset)
    engine.reset(initial_qpos(finger, theta1_0, theta2_0))
    wall0 = time.perf_counter()
    run = _run(scenario, engine, rate, controller)
    wall = time.perf_counter() - wall0
    if run.torque is not None:   # a frictionless restart applies the last commands
        finger = replace(finger, torque=run.torque / tscale)
    if run.stiffness is not None:
        finger = replace(finger, spring_stiffness=run.stiffness / tscale)
    truth = _judge(scenario, finger, obj, pose, lscale, tscale, run.termination, run.event,
                   run.history)
    rows = np.array(run.rows)
    sim_time = run.sim_time
    if run.regrasp_time is not None:
        truth, rows, sim_time = _after_release(scenario, truth, rows, run, rate)
    samples = _make_samples(rows, rate, lscale, tscale, (finger.l1, finger.l2), noise_std,
                            contact_noise_std, dropout, seed)
    return SimResult(samples=samples, truth=truth, sim_time=sim_time, wall_time=wall)


def _after_release(scenario: Scenario, truth: GroundTruth, rows: np.ndarray, run: _RunLog,
                   rate: float) -> tuple[GroundTruth, np.ndarray, float]:
    """Judge a run that opened for a regrasp; grasp again from the regrasp start if any.

    Returns:
        The ground truth (the second grasp's, its times shifted to follow the release), the
        rows of both grasps and the simulated time of both.
    """
    if run.termination != 'released':   # lost (at the tip) while opening
        return replace(truth, regrasp_time=run.regrasp_time), rows, run.sim_time
    released = run.event['last_distal_time']
    if scenario.regrasp_start is None:
        return (replace(truth, outcome=None, time_lost=None, regrasp_time=run.regrasp_time,
                        released_time=released), rows, run.sim_time)
    again = simulate(replace(scenario, start=scenario.regrasp_start, regrasp_start=None),
                     rate=rate)
    shift = run.sim_time + 1.0 / rate
    second = again.truth
    lost = None if second.time_lost is None else second.time_lost + shift
    truth = replace(second, scenario=scenario.to_mapping(), time_lost=lost,
                    time_event=second.time_event + shift, regrasp_time=run.regrasp_time,
                    released_time=released)
    s = again.samples
    more = np.column_stack([s.t + shift, s.theta1, s.theta2, s.omega1, s.omega2,
                            s.actuator_position, s.actuator_velocity, s.effort, s.k1, s.k2,
                            s.f1, s.f2])
    return truth, np.vstack([rows, more]), shift + again.sim_time


@dataclass
class _RunLog:
    """What the stepping loop of one grasp recorded (times in s, torques in N m)."""

    rows: list[tuple[float, ...]]
    termination: str
    event: dict[str, Any]
    history: list[tuple[float, float]]
    sim_time: float
    torque: float | None        # the controller's last torque, once given
    stiffness: float | None     # the controller's last stiffness, once given
    regrasp_time: float | None


def _apply(engine: _Engine, command: float | Command | None, log: _RunLog, t: float) -> None:
    """Apply a controller's answer (module docstring) from now on."""
    if command is None:
        return
    if not isinstance(command, Command):
        command = Command(torque=float(command))
    if command.regrasp:
        log.regrasp_time = t
        log.torque = -engine.finger.torque * engine.torque_scale
    if command.torque is not None and not command.regrasp:
        log.torque = float(command.torque) * engine.torque_scale
    if command.stiffness is not None and not command.regrasp:
        log.stiffness = max(float(command.stiffness), 0.0) * engine.torque_scale
        engine.model.jnt_stiffness[engine.joint_distal] = log.stiffness
    if log.torque is not None:
        engine.data.ctrl[0] = log.torque


def _run(scenario: Scenario, engine: _Engine, rate: float,
         controller: Controller | None) -> _RunLog:
    """Step one grasp until it rests, loses the object, times out or releases it."""
    m, d = engine.model, engine.data
    dt = m.opt.timestep
    check_steps = max(1, round(CHECK_PERIOD / dt))
    sample_period = 1.0 / rate
    max_steps = round(scenario.duration / dt)
    tail_steps = round(TAIL / dt)
    l2_m = engine.finger.l2 * engine.scale
    ta_sim = engine.finger.torque * engine.torque_scale
    ramp = max(scenario.start.ramp_time, 0.0)
    log = _RunLog([], 'timeout', {}, [], 0.0, None, None, None)
    watch = _Watch(isinstance(scenario.start, DistalStart))
    step = next_sample = next_check = 0
    end_step: int | None = None
    while True:
        sample_step = round(next_sample * sample_period / dt)
        target = min(sample_step, next_check * check_steps)
        if target > step:
            mujoco.mj_step(m, d, target - step)
            step = target
        t = step * dt
        d.ctrl[0] = _motor_torque(ta_sim, ramp, t, log.torque)   # held until next
        k1, k2, f1, f2 = engine.contacts()
        if step == sample_step:
            log.rows.append(_sample_row(engine, t, (k1, k2, f1, f2)))
            next_sample += 1
            if controller is not None and end_step is None and log.regrasp_time is None:
                _apply(engine, controller(
                    t, dict(zip(SAMPLE_FIELDS, log.rows[-1][1:], strict=True))), log, t)
        if step == next_check * check_steps:
            next_check += 1
            if end_step is None:
                log.history.append((t, float(d.qpos[1])))   # (t, theta2) at checks
                watch.update(t, k2, max(abs(d.qvel[0]), abs(d.qvel[1])), ramp)
                termination = _termination(watch, t, k2, l2_m, step >= max_steps,
                                           log.regrasp_time is not None)
                if termination is None:
                    continue
                log.termination = termination
                log.event = _event(d, t, k1, k2, watch)
                end_step = step + (tail_steps if termination != 'timeout' else 0)
        if end_step is not None and step >= end_step:
            break
    log.sim_time = step * dt
    return log


def _motor_torque(ta_sim: float, ramp: float, t: float, commanded: float | None) -> float:
    """Return the motor's control at ``t`` (s): Ta ramped over ``ramp`` s, or the command."""
    if commanded is not None:
        return commanded
    return ta_sim * (min(1.0, t / ramp) if ramp > 0 else 1.0)


def _sample_row(engine: _Engine, t: float,
                contacts: tuple[float, float, float, float]) -> tuple[float, ...]:
    """Return one sample in config units: t, joints, actuator, torque, k1, k2, f1, f2."""
    d, lscale, tscale = engine.data, engine.scale, engine.torque_scale
    k1, k2, f1, f2 = contacts
    ap, av = engine.actuator_state()
    return (t, d.qpos[0], d.qpos[1], d.qvel[0], d.qvel[1], ap, av,
            d.ctrl[0] / tscale, k1 / lscale, k2 / lscale, f1, f2)


@dataclass
class _Watch:
    """What the termination checks of one grasp remember (times in s, k2 in m)."""

    distal_seen: bool
    last_distal_time: float = 0.0
    last_distal_k2: float = math.nan
    rest_since: float | None = None

    def update(self, t: float, k2: float, speed: float, ramp: float) -> None:
        """Note a check at ``t``: the distal contact ``k2`` (NaN: none), the joint speed."""
        if not math.isnan(k2):
            self.distal_seen = True
            self.last_distal_time = t
            self.last_distal_k2 = k2
        if speed < REST_SPEED and t >= ramp:
            self.rest_since = t if self.rest_since is None else self.rest_since
        else:
            self.rest_since = None


def _termination(watch: _Watch, t: float, k2: float, l2_m: float, timed_out: bool,
                 releasing: bool) -> str | None:
    """Return how the grasp ends at the check ``t``, None while it goes on.

    'tip': the contact reached the fingertip; 'separated' ('released' while opening for a
    regrasp): no distal contact for LOSS_HOLD_S; 'rest': at rest for REST_HOLD; 'timeout'.
    """
    if not math.isnan(k2) and k2 >= l2_m:
        return 'tip'
    if watch.distal_seen and t - watch.last_distal_time >= LOSS_HOLD_S:
        return 'released' if releasing else 'separated'
    if watch.rest_since is not None and t - watch.rest_since >= REST_HOLD:
        return 'rest'
    if timed_out:
        return 'timeout'
    return None


def _event(d: mujoco.MjData, t: float, k1: float, k2: float, watch: _Watch) -> dict[str, Any]:
    """Return the state at the end of a grasp (the run log's ``event``)."""
    return {'t': t, 'theta1': float(d.qpos[0]), 'theta2': float(d.qpos[1]),
            'k1': k1, 'k2': k2, 'qpos': d.qpos.copy(),
            'last_distal_time': watch.last_distal_time,
            'last_distal_k2': watch.last_distal_k2}


def _theta2_trend(history: list[tuple[float, float]], t_event: float,
                  window: float = 0.03) -> float:
    """Return theta2(t_event) - theta2(t_event - window) from the check history (rad)."""
    ts = np.array([h[0] for h in history])
    th = np.array([h[1] for h in history])
    upto = ts <= t_event + 1e-12
    ts, th = ts[upto], th[upto]
    if ts.size < 2:
        return 0.0
    return float(th[-1] - np.interp(t_event - window, ts, th))


def _judge(scenario: Scenario, finger: SimFinger, obj: SimObject, pose: ObjectPose,
           lscale: float, tscale: float, termination: str, event: dict[str, Any],
           history: list[tuple[float, float]]) -> GroundTruth:
    """Classify the run from what the simulation did."""
    outcome: str | None = None
    time_lost: float | None = None
    drift: float | None = None
    k1, k2 = event['k1'], event['k2']
    has_prox, has_dist = not math.isnan(k1), not math.isnan(k2)
    final_k2: float | None = k2 / lscale if has_dist else None
    theta1, theta2 = event['theta1'], event['theta2']
    if termination == 'tip':
        time_lost = event['t']
        trend = _theta2_trend(history, event['t'])
        outcome = 'EJECTION_CLOSING' if trend > 0 else 'EJECTION_OPENING'
    elif termination == 'separated':
        time_lost = event['last_distal_time']
        last_k2 = event['last_distal_k2']
        final_k2 = last_k2 / lscale if not math.isnan(last_k2) else None
        outcome = 'DISTAL_CONTACT_LOST'
    elif termination == 'rest':
        lo1, hi1 = scenario.theta1_range
        on_limit = (abs(theta2 - finger.theta2_min) < LIMIT_TOL
                    or abs(theta2 - finger.theta2_max) < LIMIT_TOL
                    or abs(theta1 - lo1) < LIMIT_TOL or abs(theta1 - hi1) < LIMIT_TOL)
        if has_prox and has_dist:
            outcome = 'STABLE_TWO_CONTACT'
        elif on_limit:
            outcome = 'STABLE_JOINT_LIMIT'
        elif has_dist:
            if finger.mu_s > 0.0:
                drift = _frictionless_drift(finger, obj, pose, lscale, tscale,
                                            scenario.theta1_range, event['qpos'],
                                            scenario.surface_offset)
                outcome = 'STABLE_FRICTION' if drift > FRICTION_DRIFT else 'STABLE_EQUILIBRIUM'
            else:
                outcome = 'STABLE_EQUILIBRIUM'
    return GroundTruth(
        scenario=scenario.to_mapping(), outcome=outcome, termination=termination,
        final_k2=final_k2, final_theta2=theta2, final_theta1=theta1, time_lost=time_lost,
        time_event=event['t'], contacts_at_event={'proximal': has_prox, 'distal': has_dist},
        frictionless_drift=drift, object_pose=asdict(pose), length_scale=lscale,
        torque_scale=tscale)


def _frictionless_drift(finger: SimFinger, obj: SimObject, pose: ObjectPose, lscale: float,
                        tscale: float, theta1_range: tuple[float, float],
                        qpos: np.ndarray, surface_offset: float = 0.0) -> float:
    """Restart the final state without friction; return the largest joint motion (rad)."""
    engine = _Engine(finger.with_friction(0.0), obj, pose, lscale, tscale, theta1_range,
                     surface_offset)
    engine.reset(qpos)
    engine.data.ctrl[0] = finger.torque * tscale
    steps = round(FRICTION_CHECK_TIME / engine.model.opt.timestep)
    mujoco.mj_step(engine.model, engine.data, steps)
    return float(max(abs(engine.data.qpos[0] - qpos[0]), abs(engine.data.qpos[1] - qpos[1])))


def _make_samples(rows: np.ndarray, rate: float, lscale: float, tscale: float,
                  lengths: tuple[float, float], noise_std: float,
                  contact_noise_std: float | None, dropout: float, seed: int) -> Samples:
    """Turn the recorded rows into Samples, adding seeded noise and dropouts.

    Contacts are reported as a contact sensor on each phalanx reports them
    (:func:`_on_phalanx`; ``lengths``: l1, l2 in config units), the noise added to a
    location clipped to its phalanx.
    """
    l1, l2 = lengths
    cols = rows.T.copy()
    cols[8], cols[9] = _on_phalanx(cols[8], l1), _on_phalanx(cols[9], l2)
    n = rows.shape[0]
    rng = np.random.default_rng(seed)
    cstd = noise_std * l1 if contact_noise_std is None else contact_noise_std
    if noise_std > 0:
        cols[1] += rng.normal(0.0, noise_std, n)
        cols[2] += rng.normal(0.0, noise_std, n)
    if cstd > 0:
        cols[8] += rng.normal(0.0, cstd, n)          # NaN stays NaN
        cols[9] += rng.normal(0.0, cstd, n)
        np.clip(cols[8], 0.0, l1, out=cols[8])       # NaN stays NaN
        np.clip(cols[9], 0.0, l2, out=cols[9])
    valid = rng.random((3, n)) >= dropout if dropout > 0 else np.ones((3, n), dtype=bool)
    return Samples(t=cols[0], theta1=cols[1], theta2=cols[2], omega1=cols[3], omega2=cols[4],
                   actuator_position=cols[5], actuator_velocity=cols[6], effort=cols[7],
                   k1=cols[8], k2=cols[9], f1=cols[10], f2=cols[11], joint_valid=valid[0],
                   proximal_valid=valid[1], distal_valid=valid[2], rate=float(rate),
                   length_scale=lscale, torque_scale=tscale)


def _on_phalanx(x: np.ndarray, length: float) -> np.ndarray:
    """Return MuJoCo's contact locations (config units) as a skin along the phalanx reads them.

    A location off the phalanx ([0, ``length``]) is no contact (NaN): the object touching
    the fingertip's rounded end, past l2, as it leaves.
    """
    return np.where((x >= 0.0) & (x <= length), x, np.nan)


def measure_joint_torques(model: Mapping[str, Any], theta2: float, *, theta1: float = 0.0,
                          length_scale: float | None = None,
                          settle_time: float = 0.3) -> tuple[float, float]:
    """Measure in MuJoCo the static joint torques the actuator (and spring) apply.

    The finger joints are held at (theta1, theta2) by stiff position servos (the distal
    joint limits are lifted), the actuator applies Ta = model.actuator.torque, and after
    settling the servo torques are read back: they balance the transmission, so
    ``tau = -servo torque``.  With no spring, ``tau2 / tau1 = -R(theta2)``.

    Args:
        model: The finger 'model' mapping.
        theta2: Distal angle to hold (rad).
        theta1: Proximal angle to hold (rad).
        length_scale: Metres per config unit (None -> auto).
        settle_time: Simulated time (s) allowed to settle.

    Returns:
        (tau1, tau2) in config torque units (torque_scale = length_scale).
    """
    finger = SimFinger.from_mapping(model)
    lscale = auto_length_scale(finger.l1) if length_scale is None else length_scale
    obj = SimObject('point')
    far = ObjectPose(10.0 * (finger.l1 + finger.l2), 0.0)
    xml = build_mjcf(finger, obj, far, length_scale=lscale, torque_scale=lscale,
                     hold=True, joint_limits=False)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:] = initial_qpos(finger, theta1, theta2)
    d.ctrl[:] = [finger.torque * lscale, theta1, theta2]
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, round(settle_time / m.opt.timestep))
    return (-float(d.actuator_force[1]) / lscale, -float(d.actuator_force[2]) / lscale)
