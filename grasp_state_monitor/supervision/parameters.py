"""The node's parameters: one table, and pure functions that validate and build settings.

Everything here works without rclpy. :func:`parameter_table` lists every parameter of a node
following the given fingers (:class:`ParamSpec`: name, type, default, description, range);
the node declares exactly these, with descriptors built from the specs. The functions
:func:`resolve_values` (types, ranges, defaults, unknown names) and :func:`build_config`
(finger models through :meth:`Finger.from_mapping`, contact shapes through
:meth:`ContactShape.from_mapping`, joints, frames, topics) validate a flat mapping of dotted
parameter names to values, as a ROS 2 parameter file gives them, and raise
:class:`ParameterError` naming the parameter and the rule, e.g.
``"finger.model.l2: must be > 0 (got -1)"``.

Parameter files are read here only: :func:`config_from_files` (used by the node for its
``--params-file`` arguments, by the replay, the demo and ``grasp-state-plane``) reads the
sections that apply to the node (:func:`read_parameters_file`), checks that the files give
what a finger description needs (:func:`check_required`: ``model.l1``, ``model.l2``, the
transmission and its fields) and builds the configuration. A node started without any file
runs on the defaults of the table.

Per-finger parameters are prefixed by the finger name, ``<finger>.model.*`` being the mapping
of :meth:`Finger.from_mapping` rebuilt from the dotted names. A spec whose default is
"``= <other>``" (e.g. ``model.spring.stiffness_max``) defaults to the value of that other
parameter of the same finger, as :meth:`Finger.from_mapping` does for an absent field.

Units: lengths in m (or the finger's unit), angles in rad, torques in N m, times in s, rates
in Hz.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
import itertools
import math
import os
import re
from typing import Any

from grasp_state_monitor.core.advice.motion import Damping, Inertia
from grasp_state_monitor.core.advice.probability import SensorNoise
from grasp_state_monitor.core.model.contact import ContactShape, MAX_SIZE_OVER_L2
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.mirror import MirrorPlane
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.plane.slices import reference_theta1, slice_finger
from grasp_state_monitor.errors import FingerConfigError, GraspStateError
from grasp_state_monitor.supervision.checks import LENGTH_TOLERANCE
from grasp_state_monitor.supervision.curves import PRECONTACT_MODES, precontact_theta2
from grasp_state_monitor.supervision.estimator import INPUTS, TactileSettings
from grasp_state_monitor.supervision.observer import ObserverSettings, PROXIMAL_CONTACT
from grasp_state_monitor.supervision.settings import PadsTouch
from grasp_state_monitor.supervision.supervisor import (
    FingerSettings,
    MonitorConfig,
    MonitorSettings,
    PlaneSettings,
)
from grasp_state_monitor.supervision.tactile import PadGeometry
import numpy as np
import yaml

__all__ = [
    'DEFAULT_FINGERS',
    'IGNORED_PARAMETERS',
    'NODE_NAME',
    'NodeConfig',
    'ParamSpec',
    'ParameterError',
    'build_config',
    'check_required',
    'check_value',
    'clip',
    'config_from_files',
    'config_from_overrides',
    'finger_name_problem',
    'finger_specs',
    'flatten_parameters',
    'fully_qualified_name',
    'node_specs',
    'parameter_table',
    'read_parameters_file',
    'resolve_values',
    'section_applies',
    'spec_rows',
    'table_rows',
    'unknown_parameter',
]

#: Default node name, and the key of its section in parameter files.
NODE_NAME = 'grasp_state_monitor'
#: Default value of the ``fingers`` parameter.
DEFAULT_FINGERS = ('finger',)
#: Parameters the node accepts without declaring them here (rclpy declares or reads them).
IGNORED_PARAMETERS = ('use_sim_time', 'start_type_description_service')
_IGNORED_PREFIXES = ('qos_overrides.',)
#: Finger names may not shadow the node-level parameter groups.
_RESERVED_FINGER_NAMES = ('plane', 'qos_overrides', 'use_sim_time')
_FINGER_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')

#: Largest plane grid along each axis. The plane's trajectory table grows with the square of
#: the larger side: 1000 x 1000 takes about 3 s and a 0.6 GB peak per finger (4000 x 4000:
#: 42 s, 7 GB), which a hand controller recomputing at runtime can afford.
PLANE_STEPS_MAX = 1000
#: Longest parameter name, value and rule quoted in a rejection reason (characters).
MAX_NAME_CHARS = 100
MAX_VALUE_CHARS = 60
MAX_REASON_CHARS = 300
#: Largest magnitude of a planar finger's signed lengths (pivot, surface offsets; m).
LENGTH_MAX = 1e6
#: Largest static friction coefficient: far above any pad's (rubber on steel: about 1-2).
FRICTION_MAX = 10.0
#: Largest spring stiffness (N m/rad), damping (N m s/rad) and inertia (kg m^2), and the
#: largest pad force (N): far above any finger's, far below an overflow of the forces and
#: times (1e308 leaked numpy's overflow warnings).
STIFFNESS_MAX = MOTION_MAX = FORCE_MAX = 1e6
#: Largest actuation torque (N m): far above any finger, far below an overflow of the forces.
TORQUE_MAX = 1e6

#: Transmission types of the paper's finger and of a planar finger.
PAPER_TRANSMISSIONS = ('linkage', 'tendon', 'table')
PLANAR_TRANSMISSIONS = ('crank', 'gradient_table')

_TYPES = ('bool', 'integer', 'double', 'string', 'double_array', 'string_array')
_INF = math.inf


class ParameterError(GraspStateError, ValueError):
    """A parameter value breaks a rule; the message names the parameter and the rule.

    Attributes:
        name: The parameter (or, for a file that cannot be read, the file).
        rule: The rule broken, with the value (clipped to :data:`MAX_REASON_CHARS`).
        path: The parameter file that gave the value, or ''.
    """

    def __init__(self, name: str, rule: str, path: str = '') -> None:
        self.name = name
        self.rule = clip(rule, MAX_REASON_CHARS)
        self.path = path
        where = f'{path}: ' if path else ''
        super().__init__(f'{where}{clip(name, MAX_NAME_CHARS)}: {self.rule}')


def clip(text: str, limit: int) -> str:
    """Return ``text`` cut to about ``limit`` characters, saying how long it was.

    >>> clip('x' * 1000, 10)
    'xxxxxxxxxx... (1000 characters)'
    """
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... ({len(text)} characters)'


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of the table.

    Attributes:
        name: Full dotted name (per-finger specs carry the finger prefix).
        param_type: One of 'bool', 'integer', 'double', 'string', 'double_array',
            'string_array'.
        default: Default value (see ``default_from``).
        description: What it means, with its unit.
        minimum: Smallest allowed value (numbers), or None.
        maximum: Largest allowed value (numbers), or None.
        exclusive_min: Whether the value must be strictly greater than ``minimum``.
        choices: Allowed values of a string, or () for any.
        read_only: Whether it can only be set at start-up.
        default_from: Name of the parameter whose value is the default, or ''.
        required: Whether a parameter file must give it (a node started without any file
            still runs on the default).
        required_if: ``(name, value, ...)``: a parameter file must give it when parameter
            ``name`` of the file has one of the values; () if never.
    """

    name: str
    param_type: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_min: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
    default_from: str = ''
    required: bool = False
    required_if: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Check the spec itself."""
        if self.param_type not in _TYPES:
            raise ValueError(f'{self.name}: unknown parameter type {self.param_type!r}')

    @property
    def constraints(self) -> str:
        """The rule in words, e.g. ``'> 0'``, ``'[0, 3.142]'``, ``'one of: point, circle'``."""
        parts = []
        if self.choices:
            parts.append('one of: ' + ', '.join(self.choices))
        else:
            bounds = []
            if self.minimum is not None:
                bounds.append(f"{'>' if self.exclusive_min else '>='} {self.minimum:g}")
            if self.maximum is not None and math.isfinite(self.maximum):
                bounds.append(f'<= {self.maximum:g}')
            parts.append(' and '.join(bounds))
        if self.required:
            parts.append('required in a parameter file')
        if self.required_if:
            other = self.required_if[0].split('.', 1)[-1]
            values = ' or '.join(self.required_if[1:])
            parts.append(f'required in a parameter file when {other} = {values}')
        if self.read_only:
            parts.append('read-only (set at start-up)')
        return '; '.join(part for part in parts if part)


def _double(name: str, default: float, description: str, lo: float | None = 0.0,
            hi: float | None = _INF, *, gt: bool = False, read_only: bool = False,
            default_from: str = '', required: bool = False,
            required_if: tuple[str, ...] = ()) -> ParamSpec:
    return ParamSpec(name, 'double', default, description, lo, hi, gt, (), read_only,
                     default_from, required, required_if)


def _int(name: str, default: int, description: str, lo: int, hi: int, *,
         read_only: bool = False) -> ParamSpec:
    return ParamSpec(name, 'integer', default, description, lo, hi, read_only=read_only)


def _str(name: str, default: str, description: str, *, choices: tuple[str, ...] = (),
         read_only: bool = False) -> ParamSpec:
    return ParamSpec(name, 'string', default, description, choices=choices,
                     read_only=read_only)


def node_specs() -> list[ParamSpec]:
    """Specs of the node-level parameters, in declaration order."""
    return [
        ParamSpec('fingers', 'string_array', list(DEFAULT_FINGERS),
                  'Names of the fingers this node follows; each has its own <finger>.* '
                  'parameters', read_only=True),
        _str('joint_states_topic', 'joint_states',
             'Topic of sensor_msgs/JointState with the finger joints (theta1, theta2 in rad)',
             read_only=True),
        _double('contact_timeout', 0.25,
                'A lost contact message is held this long (s); a contact stream with no '
                'message for longer, by the node clock, makes the finger STALE (a silent '
                'sensor is not an object gone: the sensor says that with NaN); at least 1 ms, '
                "above the contacts' period", 0.001, 3600.0),
        _double('joint_timeout', 0.5,
                'Joint states older than this (s), by the node clock, make the finger STALE',
                0.0, 3600.0, gt=True),
        _double('diagnostics_rate', 5.0, 'Rate of /diagnostics (Hz); also sent on each change',
                0.0, 1000.0, gt=True, read_only=True),
        _double('outcome_rate', 1.0,
                'Rate of ~/<finger>/outcome (Hz), also sent on change; 0 = on change only. '
                "It is the grasp guard's heartbeat: with a monitor_timeout, the guard needs "
                'it above 1 / monitor_timeout (and warns otherwise)',
                0.0, 1000.0, read_only=True),
        _double('image_rate', 1.0, 'Rate of ~/<finger>/grasp_plane images (Hz); 0 disables',
                0.0, 100.0, read_only=True),
        _int('image_size', 320, 'Width and height of the grasp_plane images (pixels); an '
             "image is drawn on the node's executor (0.12 s at 1024: larger ones would hold "
             'back its inputs, 2.2 s at 4096)', 16, 1024),
        _int('plane.k2_steps', 200, 'Grid cells of the precomputed plane along k2/l2 (at '
             f'{PLANE_STEPS_MAX} x {PLANE_STEPS_MAX}: about 3 s and 0.6 GB per finger)',
             2, PLANE_STEPS_MAX),
        _int('plane.theta2_steps', 200, 'Grid cells of the precomputed plane along theta2 '
             f'(at most {PLANE_STEPS_MAX}, see plane.k2_steps)', 2, PLANE_STEPS_MAX),
        _double('plane.theta1_step', 0.1, 'Planar fingers: largest theta1 step (rad) between '
                'the precomputed theta1 slices of the plane; the frontier test and the image '
                'use the slice nearest the live theta1', 0.001, math.pi, gt=True),
        _str('plane.cache_dir', '',
             "Directory of the plane cache; '' = $GRASP_STATE_CACHE or "
             '~/.cache/grasp_state_monitor'),
        _double('rest_travel', 0.02,
                'A stable slide shorter than this (rad of theta1) counts as at rest (OK)',
                0.0, math.pi),
        _int('frontier_margin', 2,
             'A resting distal-only grasp warns if a non-stable plane cell lies within this '
             'many cells', 0, 100),
        _double('recommendation_period', 0.2,
                'Shortest interval between two recommendations (s), unless the outcome '
                'changes', 0.0, 3600.0),
        _double('loss_warn_probability', 0.2,
                'An OK grasp whose stable outcome has at least this loss_probability is WARN',
                0.0, 1.0, gt=True),
    ]


def finger_specs(finger: str) -> list[ParamSpec]:
    """Specs of the parameters of the finger called ``finger``, in declaration order."""
    m = f'{finger}.model.'
    return [*_length_specs(m), *_transmission_specs(m), *_spring_specs(f'{m}spring.'),
            *_limit_specs(m), *_planar_specs(m), *_io_specs(finger), *_outlook_specs(finger),
            *_tactile_specs(finger), *_hand_specs(f'{finger}.hand.')]


def _hand_specs(h: str) -> list[ParamSpec]:
    """Return the specs of where the pad meets the opposing finger's (``<finger>.hand.``)."""
    return [
        ParamSpec(f'{h}mirror_plane', 'double_array', [0.0, 0.0, 0.0], 'Planar fingers of a '
                  "parallel gripper: the hand's mid-plane in the palm frame, [n_x, n_y, d], "
                  'the line n.p + d = 0 with n towards the finger and d > 0 (m); a distal '
                  'contact where the pad meets it is the opposing pad: NO_CONTACT. '
                  '[0, 0, 0] = no opposing finger'),
        _double(f'{h}touch_gap', 0.0015, 'mirror_plane: largest distance (m) of the pad end '
                'from the plane at which the pads touch (objects thinner than twice this at '
                'that end are taken for the other pad)', 0.0, 0.1),
        _double(f'{h}touch_span', 0.003, 'mirror_plane: largest distance (m) along the pad '
                'of the contact from that end', 0.0, 1.0),
    ]


def _pads_touch(values: Mapping[str, Any], name: str,
                planar: PlanarFinger | None) -> PadsTouch | None:
    """Return where the finger's pad meets the opposing one's, None without a mirror plane."""
    h = f'{name}.hand.'
    raw = list(values[f'{h}mirror_plane'])
    if raw == [0.0, 0.0, 0.0]:
        return None
    if planar is None:
        raise ParameterError(f'{h}mirror_plane', 'needs a planar finger (crank or '
                                                 'gradient_table transmission)')
    try:
        plane = MirrorPlane.from_values(raw)
    except ValueError as exc:
        raise ParameterError(f'{h}mirror_plane', str(exc)) from None
    return PadsTouch(plane, values[f'{h}touch_gap'], values[f'{h}touch_span'])


def _tactile_specs(finger: str) -> list[ParamSpec]:
    """Return the specs of a finger read from its actuator angle and a tactile pad.

    Its inputs and the pad (:func:`_pad_specs`), then the observer (:func:`_observer_specs`).
    """
    p = f'{finger}.'
    return [
        _str(f'{p}inputs', INPUTS[0], "What the finger reports: 'joints' (its joints and "
             "contacts) or 'driver_tactile' (its actuator joint alone and a tactile pad's "
             'pressure frames; a planar finger)', choices=INPUTS, read_only=True),
        _str(f'{p}topics.tactile', f'{finger}/tactile/pressure', 'driver_tactile: topic of '
             "the pad's pressure frames (sensor_msgs/Image, mono16, mN per taxel, row 0 at "
             'the inner end)', read_only=True),
        _str(f'{p}topics.imu', '', "driver_tactile: topic of the pad's IMU (sensor_msgs/Imu: "
             "the gyroscope measures a fast free closing's flex); '' for a pad without one",
             read_only=True),
        *_pad_specs(f'{finger}.tactile.'),
        *_observer_specs(f'{finger}.estimator.'),
    ]


def _pad_specs(t: str) -> list[ParamSpec]:
    """Return the specs of the tactile pad ``t`` (``<finger>.tactile.``).

    The defaults are those of :class:`~grasp_state_monitor.supervision.tactile.PadGeometry`.
    """
    pad = PadGeometry()
    return [
        ParamSpec(f'{t}gyro_axis', 'double_array', list(TactileSettings('').gyro_axis),
                  "driver_tactile: the joint axes in the IMU's frame (a vector, normalised), "
                  'positive where the distal phalanx flexes (theta1 + theta2 increasing)'),
        ParamSpec(f'{t}rows', 'double_array', list(pad.rows), 'driver_tactile: the taxel '
                  "rows' centres along the pad (m, as the distal contact location), row 0 "
                  'first; the default is a stated geometry (7 rows over 7.02-44.52 mm)'),
        _int(f'{t}columns', pad.columns, 'driver_tactile: taxels per row', 1, 64),
        _double(f'{t}force_scale', pad.force_scale, 'driver_tactile: newtons per taxel '
                'count (1e-3: mN)', 0.0, 10.0, gt=True),
        _double(f'{t}threshold_on', pad.threshold_on, 'driver_tactile: total pad force (N) '
                'at which a contact appears', 0.0, FORCE_MAX, gt=True),
        _double(f'{t}threshold_off', pad.threshold_off, 'driver_tactile: total pad force (N) '
                'below which it disappears (<= threshold_on: the hysteresis)', 0.0, FORCE_MAX,
                gt=True),
        _int(f'{t}saturation', pad.saturation, 'driver_tactile: taxel count of a saturated '
             'taxel (the frame is refused)', 1, 65535),
        _double(f'{t}interpolation_sigma', pad.interpolation_sigma, 'driver_tactile: '
                'deviation (m) of a location interpolated between rows', gt=True),
        _double(f'{t}spread', pad.spread, "driver_tactile: deviation (m) of a point contact's "
                'pressure along the pad (the elastomer): locates a contact whose peak row '
                'has one lit neighbour, or that lights an end row alone; the default is the '
                "simulated pad's", 1e-5, 0.05),
    ]


def _observer_specs(e: str) -> list[ParamSpec]:
    """Return the specs of the observer ``e`` (``<finger>.estimator.``).

    The defaults are those of :class:`~grasp_state_monitor.supervision.observer.
    ObserverSettings`.
    """
    obs = ObserverSettings()
    return [
        _str(f'{e}precontact', obs.precontact, 'driver_tactile: the mode holding the finger '
             "rigid before contact: the coupler on the transmission's stop_max, or the "
             'distal joint on a limit', choices=PRECONTACT_MODES),
        _double(f'{e}input_step', obs.input_step, 'driver_tactile: quantisation step of the '
                'actuator angle (rad; the 2F-85: 0.8 rad over 255 steps)'),
        _double(f'{e}rigid_rate_max', obs.rigid_rate_max, 'driver_tactile: actuator speed '
                '(rad/s) above which a free closing may flex the finger', gt=True),
        _double(f'{e}flex_per_rate', obs.flex_per_rate, 'driver_tactile: deviation of theta1 '
                '(rad) per rad/s of actuator speed above rigid_rate_max'),
        _double(f'{e}model_sigma', obs.model_sigma, 'driver_tactile: deviation (rad) of the '
                "model's joint angles"),
        _double(f'{e}residual_gate', obs.residual_gate, 'driver_tactile: normalised '
                'disagreement of the pad and the trajectory beyond which the object moves',
                gt=True),
        _str(f'{e}proximal_contact', obs.proximal_contact, 'driver_tactile: infer a '
             'proximal contact where the physics shows it, or assume it absent',
             choices=PROXIMAL_CONTACT),
        _double(f'{e}stall_time', obs.stall_time, 'driver_tactile: time (s) the actuator '
                'stands still before a proximal contact is inferred', gt=True),
        _double(f'{e}lost_hold', obs.lost_hold, 'driver_tactile: time (s) after a lost '
                'contact before the pre-contact mode is trusted again'),
        _double(f'{e}gyro_sigma', obs.gyro_sigma, 'driver_tactile: white noise (rad/s) of '
                "the gyroscope's rate about the joint axes"),
        _double(f'{e}gyro_bias', obs.gyro_bias, 'driver_tactile: bias (rad/s) of the '
                "gyroscope's rate, integrated into the deviation of a flexed state"),
        _double(f'{e}effort_to_torque', 1.0, 'driver_tactile: Ta (N m) per unit of the '
                "actuator joint's effort (1: the effort is Ta; a calibrated current map)",
                gt=True),
    ]


def _tactile_settings(values: Mapping[str, Any], name: str, planar: PlanarFinger | None,
                      radius: float) -> TactileSettings | None:
    """Return the tactile settings of a ``driver_tactile`` finger (None for 'joints')."""
    p, t, e = f'{name}.', f'{name}.tactile.', f'{name}.estimator.'
    if values[f'{p}inputs'] != 'driver_tactile':
        return None
    if planar is None:
        raise ParameterError(f'{p}inputs', 'driver_tactile needs a planar finger (transmission '
                                           'crank or gradient_table)')
    if not values[f'{p}joints.actuator']:
        raise ParameterError(f'{p}joints.actuator', 'driver_tactile needs the actuator joint '
                                                    '(its position is the measured angle)')
    rows = values[f'{t}rows']
    if any(b <= a for a, b in itertools.pairwise(rows)):
        raise ParameterError(f'{t}rows', f'must be strictly increasing (got {_got(rows)[4:]})')
    if len(rows) < 2 or rows[0] < 0.0 or rows[-1] > planar.l2:
        raise ParameterError(f'{t}rows', 'must be at least two row centres on the distal '
                                         f'pad, within [0, l2 = {planar.l2:g}] m '
                                         f'(got {_got(rows)[4:]})')
    # A contact is located up to an end row's far edge (tactile.end_row_location).
    inner, outer = 1.5 * rows[0] - 0.5 * rows[1], 1.5 * rows[-1] - 0.5 * rows[-2]
    if not inner > 0.0 or outer > planar.l2 * (1.0 + LENGTH_TOLERANCE):
        raise ParameterError(f'{t}rows', 'the end rows (each as wide beyond its centre as '
                                         'to the boundary with its neighbour) must lie on '
                                         f'the distal pad, within (0, l2 = {planar.l2:g}] '
                                         f'm (they span {inner:.6g} to {outer:.6g} m)')
    if values[f'{t}threshold_off'] > values[f'{t}threshold_on']:
        raise ParameterError(f'{t}threshold_off', 'must be <= threshold_on (got '
                                                  f"{values[f'{t}threshold_off']:g})")
    pad = PadGeometry(tuple(rows), values[f'{t}columns'], values[f'{t}force_scale'],
                      values[f'{t}threshold_on'], values[f'{t}threshold_off'],
                      values[f'{t}saturation'], interpolation_sigma=values[
                          f'{t}interpolation_sigma'], spread=values[f'{t}spread'])
    obs = ObserverSettings(
        values[f'{e}precontact'], radius, values[f'{e}input_step'],
        values[f'{e}rigid_rate_max'], values[f'{e}flex_per_rate'],
        model_sigma=values[f'{e}model_sigma'], residual_gate=values[f'{e}residual_gate'],
        proximal_contact=values[f'{e}proximal_contact'], stall_time=values[f'{e}stall_time'],
        lost_hold=values[f'{e}lost_hold'], gyro_sigma=values[f'{e}gyro_sigma'],
        gyro_bias=values[f'{e}gyro_bias'])
    try:
        precontact_theta2(planar, obs.precontact, np.array([reference_theta1(planar)]))
    except ValueError as exc:
        raise ParameterError(f'{e}precontact', str(exc).split(': ', 1)[-1]) from None
    return TactileSettings(values[f'{p}topics.tactile'], pad, obs,
                           values[f'{e}effort_to_torque'], values[f'{p}topics.imu'],
                           _unit_axis(values[f'{t}gyro_axis'], f'{t}gyro_axis'))


def _unit_axis(values: Sequence[float], name: str) -> tuple[float, float, float]:
    """Return a 3-vector normalised; ParameterError for another length or a zero vector."""
    norm = math.sqrt(sum(v * v for v in values)) if len(values) == 3 else 0.0
    if not norm > 0.0 or not math.isfinite(norm):
        raise ParameterError(name, f'must be a non-zero vector of 3 (got {list(values)})')
    return (values[0] / norm, values[1] / norm, values[2] / norm)


def _outlook_specs(finger: str) -> list[ParamSpec]:
    """Return the specs of the motion model and the sensor noise of ``finger``."""
    p = f'{finger}.'
    return [
        _double(f'{p}motion.joint_damping', 0.0,
                'Viscous damping at each finger joint (N m s/rad) of the motion model of '
                'the time to event (grasp-state-calibrate fits it); 0 with actuator_damping '
                '0: sized online by each slide, unknown until the slide fixes it', 0.0,
                MOTION_MAX),
        _double(f'{p}motion.actuator_damping', 0.0,
                'Viscous damping at the actuator input (N m s/rad)', 0.0, MOTION_MAX),
        _double(f'{p}motion.contact_separation', 0.0,
                'How far (m) the pad leaves the object before a contact lost on the '
                "input's travel limit is gone (the contact's compression there): the time "
                'to event adds the springs peeling the pad off over it; 0: at once'),
        _double(f'{p}motion.joint_inertia', 0.0,
                'Inertia at each finger joint (kg m^2, e.g. its armature) of the motion '
                'model: the slide is timed from its observed rate with the inertia '
                'projected as the damping is; 0 with actuator_inertia 0: quasi-static', 0.0,
                MOTION_MAX),
        _double(f'{p}motion.actuator_inertia', 0.0,
                "Inertia at the actuator input (kg m^2, e.g. the motor's reflected inertia)",
                0.0, MOTION_MAX),
        _double(f'{p}noise.contact', 0.0,
                'Standard deviation of the contact location noise (m) for loss_probability '
                '(not read for a planar finger: 0 or 1)', 0.0, 1.0),
        _double(f'{p}noise.joint', 0.0,
                'Standard deviation of the joint angle noise (rad) for loss_probability',
                0.0, math.pi),
    ]


def _length_specs(m: str) -> list[ParamSpec]:
    """Return the specs of the phalanx lengths (model prefix ``m``)."""
    return [
        _double(f'{m}l1', 0.05, 'Proximal phalanx length |O O1| (m)', 0.0, LENGTH_MAX,
                gt=True, required=True),
        _double(f'{m}l2', 0.04, 'Distal phalanx length (m)', 0.0, LENGTH_MAX, gt=True,
                required=True),
    ]


def _transmission_specs(m: str) -> list[ParamSpec]:
    """Return the specs of the transmission (model prefix ``m``).

    The types ``crank`` and ``gradient_table`` describe a planar finger
    (:class:`~grasp_state_monitor.core.model.planar.PlanarFinger`); a crank shares the linkage's
    ``a``, ``b``, ``c``, ``psi``, a gradient table the R table's ``theta2_samples``.
    """
    t = f'{m}transmission.'
    two_pi = 2.0 * math.pi
    kind = f'{t}type'
    linkage = (kind, 'linkage', 'crank')
    tendon, table = (kind, 'tendon'), (kind, 'table')
    crank, gradient = (kind, 'crank'), (kind, 'gradient_table')
    return [
        ParamSpec(kind, 'string', 'linkage',
                  'Transmission: four-bar linkage, pulley-tendon or R table; planar finger: '
                  'crank (closed chain) or gradient_table',
                  choices=PAPER_TRANSMISSIONS + PLANAR_TRANSMISSIONS, required=True),
        _double(f'{t}a', 0.05, 'Linkage, crank: input link |A P1| (m; A = O for a linkage)',
                gt=True, required_if=linkage),
        _double(f'{t}b', 0.05, 'Linkage, crank: coupler |P1 P2| (m)', gt=True,
                required_if=linkage),
        _double(f'{t}c', 0.0167, 'Linkage, crank: distal link |O1 P2| (m)', gt=True,
                required_if=linkage),
        _double(f'{t}psi', math.pi / 2, 'Linkage, crank: angle of link c on the distal '
                'phalanx (rad)', -two_pi, two_pi, required_if=linkage),
        _double(f'{t}r1', 0.01, 'Tendon: proximal pulley radius (m); R = -r2/r1', gt=True,
                required_if=tendon),
        _double(f'{t}r2', 0.005, 'Tendon: distal pulley radius (m)', gt=True,
                required_if=tendon),
        ParamSpec(f'{t}theta2_samples', 'double_array', [0.0, math.pi / 2],
                  'Table, gradient_table: strictly increasing theta2 samples covering the '
                  'joint range (rad)', required_if=(kind, 'table', 'gradient_table')),
        ParamSpec(f'{t}R_samples', 'double_array', [-0.3, -0.3],
                  'Table: transmission factor R at each theta2 sample', required_if=table),
        _double(f'{t}pivot_x', 0.0, 'Crank: palm-frame x of the crank pivot A (m)',
                -LENGTH_MAX, LENGTH_MAX, required_if=crank),
        _double(f'{t}pivot_y', 0.0, 'Crank: palm-frame y of the crank pivot A (m)',
                -LENGTH_MAX, LENGTH_MAX, required_if=crank),
        _int(f'{t}branch', -1, 'Crank: assembly branch, -1 or 1 (P1 right or left of A->C)',
             -1, 1),
        _double(f'{t}input_min', -two_pi, 'Crank, gradient_table: lower travel limit of the '
                'input angle theta_a (rad, palm frame); <= -pi: none', -two_pi, two_pi),
        _double(f'{t}input_max', two_pi, 'Crank, gradient_table: upper travel limit of '
                'theta_a (rad); >= pi: none', -two_pi, two_pi),
        _double(f'{t}stop_min', -two_pi, 'Crank: lower stop on the coupler angle (rad); '
                '<= -pi: none', -two_pi, two_pi),
        _double(f'{t}stop_max', two_pi, 'Crank: upper stop on the coupler angle (rad); '
                '>= pi: none', -two_pi, two_pi),
        ParamSpec(f'{t}theta1_samples', 'double_array', [0.0, math.pi / 2],
                  'Gradient_table: strictly increasing theta1 samples covering the joint '
                  'range (rad)', required_if=gradient),
        *(ParamSpec(f'{t}{key}_samples', 'double_array', [0.0] * 4,
                    f'Gradient_table: {what} at the (theta1, theta2) samples, row-major by '
                    'theta1', required_if=gradient)
          for key, what in (('theta_a', 'input angle theta_a (rad)'),
                            ('ga1', 'd theta_a / d theta1'), ('ga2', 'd theta_a / d theta2'))),
    ]


def _planar_specs(m: str) -> list[ParamSpec]:
    """Return the specs that only a planar finger reads (model prefix ``m``)."""
    two_pi = 2.0 * math.pi
    specs = [
        _double(f'{m}theta1_min', 0.0, 'Planar finger: lower proximal joint limit (rad)',
                -math.pi, math.pi),
        _double(f'{m}theta1_max', math.pi / 2, 'Planar finger: upper proximal joint limit '
                '(rad)', -math.pi, math.pi),
    ]
    for joint, symbol in (('proximal', 'T1, theta1'), ('distal', 'T2, theta2')):
        s = f'{m}springs.{joint}.'
        specs += [
            _double(f'{s}stiffness', 0.0, f'Planar finger: {joint} spring stiffness '
                    f'(N m/rad); {symbol}: T = -K (theta - rest_angle)', 0.0, STIFFNESS_MAX),
            _double(f'{s}rest_angle', 0.0, f'Planar finger: {joint} spring rest angle (rad); '
                    'outside the joint range: a preload', -two_pi, two_pi),
        ]
    for phalanx in ('proximal', 'distal'):
        s = f'{m}surfaces.{phalanx}.'
        specs += [
            _double(f'{s}offset', 0.0, f'Planar finger: distance of the {phalanx} contact '
                    'surface from the joint axis, positive on the object side (m)',
                    -LENGTH_MAX, LENGTH_MAX),
            _double(f'{s}angle', 0.0, f'Planar finger: inclination of the {phalanx} contact '
                    "surface to the phalanx's x axis (rad), within (-pi/2, pi/2)",
                    -math.pi / 2, math.pi / 2),
            _double(f'{s}start', 0.0, f'Planar finger: where the {phalanx} contact surface '
                    'begins, along it from its point nearest the joint axis (m); a slide '
                    'below it loses the contact', 0.0, LENGTH_MAX),
        ]
    effort = '; Ta = sign x the effort of joints.actuator'
    for joint, angle in (('proximal', 'theta1'), ('distal', 'theta2'), ('input', 'theta_a')):
        s = f'{m}joint_map.{joint}.'
        specs += [
            _int(f'{s}sign', 1, f'Planar finger: {angle} = sign q + offset, q the robot '
                 f'joint coordinate (rad); -1 or 1{effort if joint == "input" else ""}', -1, 1),
            _double(f'{s}offset', 0.0, f'Planar finger: {angle} at q = 0 (rad)', -two_pi,
                    two_pi),
        ]
    return specs


def _spring_specs(s: str) -> list[ParamSpec]:
    """Return the specs of the distal spring and the advisor's range (spring prefix ``s``)."""
    two_pi = 2.0 * math.pi
    return [
        _double(f'{s}stiffness', 0.0,
                'Distal spring stiffness K (N m/rad); T2 = -K (theta2 - rest_angle); not read '
                'for a planar finger (model.springs)', 0.0, STIFFNESS_MAX),
        _double(f'{s}rest_angle', 0.0, 'Spring rest angle (rad)', -two_pi, two_pi),
        _double(f'{s}stiffness_min', 0.0,
                'Smallest stiffness the advisor may recommend (N m/rad)', 0.0, STIFFNESS_MAX,
                default_from=f'{s}stiffness'),
        _double(f'{s}stiffness_max', 0.0,
                'Largest stiffness the advisor may recommend (N m/rad)', 0.0, STIFFNESS_MAX,
                default_from=f'{s}stiffness'),
        ParamSpec(f'{s}rest_angle_adjustable', 'bool', False,
                  'Whether the advisor may recommend another spring rest angle'),
        _double(f'{s}rest_angle_min', 0.0, 'Smallest recommendable rest angle (rad)',
                -two_pi, two_pi, default_from=f'{s}rest_angle'),
        _double(f'{s}rest_angle_max', 0.0, 'Largest recommendable rest angle (rad)',
                -two_pi, two_pi, default_from=f'{s}rest_angle'),
    ]


def _limit_specs(m: str) -> list[ParamSpec]:
    """Return the specs of friction, joint limits and actuator torques (model prefix ``m``)."""
    a = f'{m}actuator.'
    return [
        _double(f'{m}friction', 0.0, 'Static friction coefficient mu_s at the distal contact',
                0.0, FRICTION_MAX),
        _double(f'{m}theta2_min', 0.0, 'Lower distal joint limit (rad)', -math.pi, math.pi),
        _double(f'{m}theta2_max', math.pi / 2, 'Upper distal joint limit (rad)',
                -math.pi, math.pi),
        _double(f'{a}torque', 1.0,
                'Configured actuation torque Ta (N m), used without a live actuator effort',
                hi=TORQUE_MAX, gt=True),
        _double(f'{a}torque_min', 1.0, 'Smallest torque the advisor may recommend (N m)',
                hi=TORQUE_MAX, gt=True, default_from=f'{a}torque'),
        _double(f'{a}torque_max', 1.0, 'Largest torque the advisor may recommend (N m)',
                hi=TORQUE_MAX, gt=True, default_from=f'{a}torque'),
    ]


def _io_specs(finger: str) -> list[ParamSpec]:
    """Return the specs of the contact shape, joints, frames and topics of ``finger``."""
    p = f'{finger}.'
    return [
        _str(f'{p}contact.shape', 'point', 'Local object shape at the distal contact',
             choices=('point', 'circle', 'line')),
        _double(f'{p}contact.radius', 0.0,
                f'Circle contact radius Rc (m), > 0 and <= {MAX_SIZE_OVER_L2:g} l2 for a circle'),
        _double(f'{p}contact.length', 0.0,
                f'Line contact length L (m), > 0 and <= {MAX_SIZE_OVER_L2:g} l2 for a line'),
        _str(f'{p}joints.proximal', f'{finger}_joint_1',
             'Joint state name of the proximal joint (theta1, rad)'),
        _str(f'{p}joints.distal', f'{finger}_joint_2',
             'Joint state name of the distal joint (theta2, rad)'),
        _str(f'{p}joints.actuator', '',
             'Joint whose effort is the live actuator torque Ta (N m, used while > 0); '
             "'' = none"),
        _str(f'{p}frames.proximal', f'{finger}_proximal_link',
             "Expected frame_id of proximal contacts; '' accepts any"),
        _str(f'{p}frames.distal', f'{finger}_distal_link',
             "Expected frame_id of distal contacts; '' accepts any"),
        _str(f'{p}topics.proximal', f'{finger}/contact/proximal',
             'Topic of the proximal contacts (geometry_msgs/PointStamped, x in m)',
             read_only=True),
        _str(f'{p}topics.distal', f'{finger}/contact/distal',
             'Topic of the distal contacts (geometry_msgs/PointStamped, x in m)',
             read_only=True),
    ]


def parameter_table(fingers: Sequence[str] = DEFAULT_FINGERS) -> list[ParamSpec]:
    """Every parameter of a node following ``fingers``, in declaration order."""
    table = node_specs()
    for finger in fingers:
        table.extend(finger_specs(finger))
    return table


def table_rows(finger: str = '<finger>') -> list[tuple[str, str, str, str, str]]:
    """Rows ``(name, type, default, range/rule, description)`` of the table, for docs."""
    return spec_rows(parameter_table([finger]), finger)


def spec_rows(specs: Sequence[ParamSpec],
              finger: str) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(name, type, default, range/rule, description)`` of ``specs``, for docs.

    A default taken from another parameter of the finger reads ``= <that parameter>``.
    """
    rows = []
    for spec in specs:
        if spec.default_from:
            default = '= ' + spec.default_from[len(finger) + 1:]
        elif spec.param_type == 'string':
            default = repr(spec.default)
        else:
            default = str(spec.default)
        rows.append((spec.name, spec.param_type, default, spec.constraints, spec.description))
    return rows


# -- values ------------------------------------------------------------------------------------


def _got(value: Any) -> str:
    return f'got {clip(repr(value), MAX_VALUE_CHARS)}'


def _number(spec: ParamSpec, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(spec.name, f'must be a number ({_got(value)})')
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(spec.name, f'must be finite (got {x})')
    return x


def _check_range(spec: ParamSpec, x: float) -> None:
    if spec.minimum is not None:
        if spec.exclusive_min and not x > spec.minimum:
            raise ParameterError(spec.name, f'must be > {spec.minimum:g} (got {x:g})')
        if not x >= spec.minimum:
            raise ParameterError(spec.name, f'must be >= {spec.minimum:g} (got {x:g})')
    if spec.maximum is not None and not x <= spec.maximum:
        raise ParameterError(spec.name, f'must be <= {spec.maximum:g} (got {x:g})')


def check_value(spec: ParamSpec, value: Any) -> Any:
    """Check one value against its spec and return it in its canonical Python type.

    Integers are accepted for doubles (and returned as floats), numeric sequences for double
    arrays.

    Raises:
        ParameterError: naming the parameter and the rule.
    """
    kind = spec.param_type
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ParameterError(spec.name, f'must be true or false ({_got(value)})')
        return value
    if kind == 'integer':
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(spec.name, f'must be an integer ({_got(value)})')
        _check_range(spec, value)
        return int(value)
    if kind == 'double':
        x = _number(spec, value)
        _check_range(spec, x)
        return x
    if kind == 'string':
        if not isinstance(value, str):
            raise ParameterError(spec.name, f'must be a string ({_got(value)})')
        if spec.choices and value not in spec.choices:
            raise ParameterError(spec.name,
                                 f"must be one of {', '.join(spec.choices)} ({_got(value)})")
        return value
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ParameterError(spec.name, f'must be a list ({_got(value)})')
    items = list(value)
    if kind == 'string_array':
        if not all(isinstance(v, str) for v in items):
            raise ParameterError(spec.name, f'must be a list of strings ({_got(items)})')
        return items
    if not items:
        raise ParameterError(spec.name, 'must be a non-empty list of numbers (got [])')
    out = []
    for i, v in enumerate(items):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(f'{spec.name}[{i}]', f'must be a finite number ({_got(v)})')
        out.append(float(v))
    return out


def finger_name_problem(name: str) -> str | None:
    """Return why ``name`` cannot name a finger (its parameters' prefix), None if it can.

    >>> finger_name_problem('right') is None, finger_name_problem('plane')
    (True, "finger name 'plane' is reserved")
    """
    if not _FINGER_NAME.match(name):
        return (f'finger name {name!r} must start with a letter and contain only letters, '
                'digits and underscores')
    if name in _RESERVED_FINGER_NAMES:
        return f'finger name {name!r} is reserved'
    return None


def _check_fingers(value: Any) -> list[str]:
    spec = node_specs()[0]
    fingers = check_value(spec, value)
    if not fingers:
        raise ParameterError('fingers', 'must name at least one finger (got [])')
    seen: set[str] = set()
    for name in fingers:
        problem = finger_name_problem(name)
        if problem:
            raise ParameterError('fingers', problem)
        if name in seen:
            raise ParameterError('fingers', f'finger name {name!r} appears twice')
        seen.add(name)
    return fingers


def _ignored(name: str) -> bool:
    return name in IGNORED_PARAMETERS or name.startswith(_IGNORED_PREFIXES)


def unknown_parameter(name: str, known: Iterable[str]) -> ParameterError:
    """Return the error for a name not in the table, with the closest known name."""
    if not name:
        return ParameterError("''", 'a parameter name must not be empty')
    import difflib  # only for a name that is not known (10 ms of import)

    close = difflib.get_close_matches(name[:MAX_NAME_CHARS], sorted(known), n=1, cutoff=0.75)
    hint = f' (did you mean {close[0]}?)' if close else ''
    return ParameterError(name, f'unknown parameter{hint}')


def _not_a_finger(name: str, fingers: Sequence[str], known: set[str]) -> ParameterError | None:
    """Return the error of a finger's parameter whose finger ``fingers`` does not name.

    ``name`` is unknown; if it is a known finger parameter under another finger's name
    (``thumb.model.l1`` with ``fingers: [index]``), say that, not "unknown parameter".
    """
    head, _, rest = name.partition('.')
    other = fingers[0] if fingers else ''
    if not rest or not other or f'{other}.{rest}' not in known:
        return None
    return ParameterError(name, f'finger {head!r} is not in fingers '
                                f'({", ".join(fingers)}): add it there, or rename its section')


def resolve_values(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Complete and check a flat mapping of parameter values (e.g. from a parameter file).

    Missing parameters take their defaults; every value is checked (:func:`check_value`).
    Names rclpy handles itself (``use_sim_time``, ``qos_overrides.*``) are left out.

    Returns:
        Every parameter of :func:`parameter_table` with its value, in declaration order.

    Raises:
        ParameterError: for an unknown parameter (with the closest known name), a wrong type
            or a value out of range.
    """
    fingers = _check_fingers(overrides.get('fingers', list(DEFAULT_FINGERS)))
    table = parameter_table(fingers)
    known = {spec.name for spec in table}
    for name in overrides:
        if name not in known and not _ignored(name):
            raise _not_a_finger(name, fingers, known) or unknown_parameter(name, known)
    if not isinstance(overrides.get('use_sim_time', False), bool):  # rclpy would raise
        raise ParameterError('use_sim_time',
                             f"must be true or false ({_got(overrides['use_sim_time'])})")
    values: dict[str, Any] = {}
    for spec in table:
        if spec.name in overrides:
            raw = overrides[spec.name]
        elif spec.default_from:
            raw = values[spec.default_from]
        else:
            raw = spec.default
        values[spec.name] = check_value(spec, raw)
    return values


# -- settings ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class NodeConfig:
    """Validated configuration of the node.

    Attributes:
        monitor: What the ROS-free supervisor needs (fingers, timing, plane).
        joint_states_topic: Topic of the joint states.
        diagnostics_rate: Rate of /diagnostics (Hz).
        outcome_rate: Rate of the outcome topics (Hz), 0 = on change only.
        image_rate: Rate of the plane images (Hz), 0 = none.
        image_size: Width and height of the plane images (pixels).
        values: Every parameter value, by name.
    """

    monitor: MonitorConfig
    joint_states_topic: str
    diagnostics_rate: float
    outcome_rate: float
    image_rate: float
    image_size: int
    values: Mapping[str, Any]

    @property
    def fingers(self) -> list[str]:
        """Finger names, in order."""
        return [f.name for f in self.monitor.fingers]


def _nested(values: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """Rebuild the nested mapping of the parameters under ``prefix`` (dotted names)."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        if not name.startswith(prefix):
            continue
        node = out
        *parents, leaf = name[len(prefix):].split('.')
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


#: Model fields that only a planar finger reads, at the top and in the transmission.
_PLANAR_ONLY = ('springs', 'surfaces', 'joint_map', 'theta1_min', 'theta1_max')
_PLANAR_TRANSMISSION_ONLY = ('pivot_x', 'pivot_y', 'branch', 'input_min', 'input_max',
                             'stop_min', 'stop_max', 'theta1_samples', 'theta_a_samples',
                             'ga1_samples', 'ga2_samples')


def _model_error(prefix: str, exc: FingerConfigError) -> ParameterError:
    """Turn the core's ``'<field>: <rule>'`` into a ParameterError naming ``<prefix><field>``."""
    field_name, _, rule = str(exc).partition(': ')
    return ParameterError(prefix + field_name, rule)


def _paper_mapping(model: dict[str, Any]) -> dict[str, Any]:
    """Return the paper finger's mapping: the fields of a planar finger left out."""
    out = {k: v for k, v in model.items() if k not in _PLANAR_ONLY}
    out['transmission'] = {k: v for k, v in model.get('transmission', {}).items()
                           if k not in _PLANAR_TRANSMISSION_ONLY}
    return out


def _planar_mapping(model: dict[str, Any]) -> dict[str, Any]:
    """Return a planar finger's mapping: no paper spring, limits beyond +-pi as none."""
    out = {k: v for k, v in model.items() if k != 'spring'}
    tr = dict(model.get('transmission', {}))
    for name in ('input', 'stop'):
        if tr.get(f'{name}_min', -math.inf) <= -math.pi:
            tr.pop(f'{name}_min', None)
        if tr.get(f'{name}_max', math.inf) >= math.pi:
            tr.pop(f'{name}_max', None)
    out['transmission'] = tr
    return out


def _finger_models(values: Mapping[str, Any],
                   prefix: str) -> tuple[Finger, PlanarFinger | None]:
    """Build the finger under ``prefix`` (``<finger>.model.``): paper or planar.

    A planar finger (transmission ``crank`` or ``gradient_table``) is validated by
    :meth:`PlanarFinger.from_mapping`; its paper finger is the slice at the reference theta1.
    """
    model = _nested(values, prefix)
    try:
        if model.get('transmission', {}).get('type') in PLANAR_TRANSMISSIONS:
            planar = PlanarFinger.from_mapping(_planar_mapping(model))
            return slice_finger(planar, reference_theta1(planar)), planar
        return Finger.from_mapping(_paper_mapping(model)), None
    except FingerConfigError as exc:
        raise _model_error(prefix, exc) from None


def _finger_settings(values: Mapping[str, Any], name: str) -> FingerSettings:
    p = f'{name}.'
    finger, planar = _finger_models(values, f'{p}model.')
    try:
        shape = ContactShape.from_mapping(_nested(values, f'{p}contact.'))
        shape.check_size(finger.l2)
    except FingerConfigError as exc:
        raise _model_error(p, exc) from None
    if planar is not None and shape.kind == 'line':
        raise ParameterError(f'{p}contact.shape', 'a planar finger (crank or gradient_table '
                                                  "transmission) takes 'point' or 'circle' "
                                                  "(got 'line')")
    joints = {w: values[f'{p}joints.{w}'] for w in ('proximal', 'distal', 'actuator')}
    for which in ('proximal', 'distal'):
        if not joints[which]:
            raise ParameterError(f'{p}joints.{which}', 'must name a joint (got empty string)')
    if joints['proximal'] == joints['distal']:
        raise ParameterError(f'{p}joints.distal',
                             f"must differ from joints.proximal (both {joints['distal']!r})")
    if joints['actuator'] in (joints['proximal'], joints['distal']):
        raise ParameterError(f'{p}joints.actuator',
                             f"must differ from the finger joints (got {joints['actuator']!r})")
    topics = {w: values[f'{p}topics.{w}'] for w in ('proximal', 'distal')}
    for which, topic in topics.items():
        if not topic:
            raise ParameterError(f'{p}topics.{which}', 'must name a topic (got empty string)')
    radius = shape.radius if shape.kind == 'circle' else 0.0
    return FingerSettings(
        name, finger, shape, joints['proximal'], joints['distal'], joints['actuator'],
        values[f'{p}frames.proximal'], values[f'{p}frames.distal'],
        topics['proximal'], topics['distal'], planar,
        Damping(values[f'{p}motion.joint_damping'], values[f'{p}motion.actuator_damping']),
        SensorNoise(values[f'{p}noise.contact'], values[f'{p}noise.joint']),
        _tactile_settings(values, name, planar, radius),
        values[f'{p}motion.contact_separation'],
        Inertia(values[f'{p}motion.joint_inertia'], values[f'{p}motion.actuator_inertia']),
        _pads_touch(values, name, planar))


def build_config(values: Mapping[str, Any]) -> NodeConfig:
    """Build the node configuration from complete, checked values (:func:`resolve_values`).

    Raises:
        ParameterError: naming the parameter and the rule: a finger model breaking a rule of
            :meth:`Finger.from_mapping` (e.g. ``finger.model.l2: must be > 0 (got -1)`` or
            ``finger.model.transmission: linkage cannot be assembled ...``), a bad contact
            shape, a joint or topic used twice.
    """
    fingers = _check_fingers(values['fingers'])
    settings = [_finger_settings(values, name) for name in fingers]
    joint_owners: dict[str, str] = {}
    topic_owners: dict[str, str] = {}
    for fs in settings:
        for which, joint in (('proximal', fs.proximal_joint), ('distal', fs.distal_joint),
                             ('actuator', fs.actuator_joint)):
            name = f'{fs.name}.joints.{which}'
            if joint and joint in joint_owners:
                raise ParameterError(name, f'joint {joint!r} is already used by '
                                           f'{joint_owners[joint]}')
            joint_owners[joint] = name
        for which in ('proximal', 'distal'):
            topic = fs.topic(which).lstrip('/')
            name = f'{fs.name}.topics.{which}'
            if topic in topic_owners:
                raise ParameterError(name, f'topic {topic!r} is already used by '
                                           f'{topic_owners[topic]}')
            topic_owners[topic] = name
    monitor = MonitorSettings(values['contact_timeout'], values['joint_timeout'],
                              values['rest_travel'], values['frontier_margin'],
                              values['recommendation_period'],
                              values['loss_warn_probability'])
    plane = PlaneSettings(values['plane.k2_steps'], values['plane.theta2_steps'],
                          values['plane.cache_dir'], values['plane.theta1_step'])
    return NodeConfig(MonitorConfig(tuple(settings), monitor, plane),
                      values['joint_states_topic'], values['diagnostics_rate'],
                      values['outcome_rate'], values['image_rate'], values['image_size'],
                      dict(values))


def config_from_overrides(overrides: Mapping[str, Any]) -> NodeConfig:
    """Validate a flat mapping of parameter values and build the configuration.

    Raises:
        ParameterError: naming the parameter and the rule.
    """
    return build_config(resolve_values(overrides))


# -- parameter files ---------------------------------------------------------------------------


def flatten_parameters(mapping: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Flatten a nested ``ros__parameters`` mapping to dotted names, as ROS 2 does."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(flatten_parameters(value, f'{name}.'))
        else:
            out[name] = list(value) if isinstance(value, tuple) else value
    return out


def nest_parameters(values: Mapping[str, Any]) -> dict[str, Any]:
    """Nest dotted parameter names into a ``ros__parameters`` mapping (undo flatten_parameters).

    >>> nest_parameters({'finger.model.l1': 0.05, 'fingers': ['finger']})
    {'finger': {'model': {'l1': 0.05}}, 'fingers': ['finger']}
    """
    out: dict[str, Any] = {}
    for key, value in values.items():
        *parents, leaf = key.split('.')
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


class _Loader(yaml.SafeLoader):
    """Safe YAML loader reading ``1e-3`` as a float, like the ROS 2 parameter parser.

    A key given twice in one mapping is an error (PyYAML keeps the last one silently).
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        """Return the mapping of ``node``; refuse a key that it holds twice."""
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                mark = key_node.start_mark
                raise yaml.constructor.ConstructorError(
                    None, None, f'key {key!r} is given twice in one mapping', mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'),
)


def _load_yaml(name: str) -> Any:
    """Parse a YAML file; raise ParameterError naming the file (and the line) if it fails."""
    try:
        with open(name, encoding='utf-8') as fh:
            text = fh.read()
    except FileNotFoundError:
        raise ParameterError(name, 'file not found (cannot read the parameter file)') from None
    except UnicodeDecodeError as exc:
        raise ParameterError(name, f'cannot read the parameter file (not UTF-8 text: byte '
                                   f'{exc.start} is {exc.object[exc.start]:#04x})') from None
    except OSError as exc:
        raise ParameterError(name, 'cannot read the parameter file '
                                   f'({exc.strerror or exc})') from None
    try:
        return yaml.load(text, Loader=_Loader)
    except RecursionError:
        raise ParameterError(name, 'YAML nested too deeply to read') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc)
        kind = 'YAML error' if isinstance(exc, yaml.constructor.ConstructorError) else (
            'YAML syntax error')
        raise ParameterError(name, f'{kind}{where}: {problem}') from None


def fully_qualified_name(node_name: str = NODE_NAME, namespace: str = '/') -> str:
    """Return the node's fully qualified name, e.g. ``/grasp_state_monitor``.

    >>> fully_qualified_name('gripper', 'robot'), fully_qualified_name()
    ('/robot/gripper', '/grasp_state_monitor')
    """
    ns = namespace.strip('/')
    return f'/{ns}/{node_name}' if ns else f'/{node_name}'


def section_applies(key: str, fqn: str) -> bool:
    """Whether the section ``key`` of a parameter file applies to the node ``fqn``.

    As in ROS 2: the key names the node (a leading ``/`` is optional), ``/*`` matches one
    name token and ``/**`` any number of them.

    >>> [section_applies(k, '/grasp_state_monitor') for k in
    ...  ('/**', 'grasp_state_monitor', '/**/grasp_state_monitor', 'other', '/robot/*')]
    [True, True, True, False, False]
    """
    pattern = key if key.startswith('/') else '/' + key
    regex = re.escape(pattern).replace(r'/\*\*', '(?:/[^/]+)*').replace(r'/\*', '/[^/]+')
    return re.fullmatch(regex, fqn) is not None


def read_parameters_file(path: str | os.PathLike[str], node_name: str = NODE_NAME,
                         namespace: str = '/') -> dict[str, Any]:
    """Read the flat parameter values that a ROS 2 YAML file gives the node.

    Every section that applies to the node (:func:`section_applies`: its name, ``/**``...)
    is read, in file order, a later one overriding an earlier one, as ROS 2 does.

    Args:
        path: The parameter file.
        node_name: Name of the node.
        namespace: Namespace of the node.

    Raises:
        ParameterError: naming the file and the problem: missing or unreadable file, YAML
            syntax error (with its line), not a mapping of node sections, no section for the
            node, a section without a ``ros__parameters`` mapping.
    """
    name = os.fspath(path)
    doc = _load_yaml(name)
    if not isinstance(doc, Mapping) or not doc:
        raise ParameterError(name, 'not a ROS 2 parameter file: expected a mapping of node '
                                   f'name to ros__parameters (got {_kind(doc)})')
    fqn = fully_qualified_name(node_name, namespace)
    keys = [str(key) for key in doc]
    ours = [key for key in keys if section_applies(key, fqn)]
    if not ours:
        shown = node_name if namespace == '/' else fqn
        raise ParameterError(name, f"no section for node '{shown}' or '/**' (the file has: "
                                   f"{', '.join(keys)})")
    values: dict[str, Any] = {}
    for key, section in doc.items():
        if str(key) not in ours:
            continue
        if not isinstance(section, Mapping) or 'ros__parameters' not in section:
            raise ParameterError(name, f"no ros__parameters under node '{key}'")
        params = section['ros__parameters']
        if not isinstance(params, Mapping):
            raise ParameterError(name, f'{key}.ros__parameters: must be a mapping of parameter '
                                       f'names to values (got {_kind(params)})')
        try:
            values.update(flatten_parameters(params))
        except RecursionError:
            raise ParameterError(name, f'{key}.ros__parameters: nested too deeply (a YAML '
                                       'alias that refers to itself?)') from None
    for key, value in values.items():
        _check_list(name, key, value)
    return values


def _check_list(path: str, name: str, value: Any) -> None:
    """Refuse a list mixing value types, as the ROS 2 parameter parser does."""
    if not isinstance(value, list):
        return
    kinds = {type(item).__name__ for item in value}
    if len(kinds) > 1:
        hint = '; write 1.0 for a double' if kinds == {'int', 'float'} else ''
        types = ', '.join(sorted(kinds))
        raise ParameterError(name, 'must be a list of one type, as ROS 2 requires (got '
                                   f'{types} in {_got(value)[4:]}{hint})', path)


def _kind(value: Any) -> str:
    if value is None:
        return 'nothing'
    return f'{type(value).__name__} {clip(repr(value), MAX_VALUE_CHARS)}'


def check_required(given: Mapping[str, Any]) -> None:
    """Check that parameter values read from files give every required parameter.

    Each finger must give its model lengths ``model.l1``, ``model.l2``, its
    ``model.transmission.type`` and the fields of that transmission (``a``, ``b``, ``c``,
    ``psi`` for a linkage...): a default finger is no description of a real one. A node
    started without any parameter file runs on the defaults of the table.

    Raises:
        ParameterError: naming the first missing parameter.
    """
    fingers = _check_fingers(given.get('fingers', list(DEFAULT_FINGERS)))
    for spec in parameter_table(fingers):
        if spec.name in given:
            continue
        if spec.required:
            raise ParameterError(spec.name, 'missing: a parameter file must give it')
        if spec.required_if and given.get(spec.required_if[0]) in spec.required_if[1:]:
            kind = given[spec.required_if[0]]
            raise ParameterError(spec.name, f'missing: a {kind} transmission needs it')


def _source(exc: ParameterError, sources: Mapping[str, str], files: Sequence[str]) -> str:
    """Return the file that gave the parameter of ``exc``: '' for an override, all if unknown."""
    base = exc.name.split('[', 1)[0]
    if base in sources:
        return sources[base]
    under = [f for n, f in sources.items() if n.startswith(base + '.') and f]
    return under[-1] if under else ', '.join(files)


def config_from_files(paths: Sequence[str | os.PathLike[str]],
                      overrides: Mapping[str, Any] | None = None, node_name: str = NODE_NAME,
                      namespace: str = '/') -> NodeConfig:
    """Read parameter files (later ones override earlier ones) and build the configuration.

    This is the one reader of parameter files: the node (for its ``--params-file``
    arguments), the replay, the demo and ``grasp-state-plane`` all use it.

    Args:
        paths: The files, in the order given to the node.
        overrides: Flat values that replace the files' (like ``--ros-args -p``).
        node_name: Name of the node the files are read for.
        namespace: Its namespace.

    Raises:
        ParameterError: with the file first, e.g.
            ``config/bad.yaml: finger.model.l2: must be > 0 (got -1)``; see
            :func:`read_parameters_file`, :func:`check_required`, :func:`resolve_values` and
            :func:`build_config` for the rules.
    """
    files = [os.fspath(p) for p in paths]
    given: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for name in files:
        values = read_parameters_file(name, node_name, namespace)
        sources.update(dict.fromkeys(values, name))
        given.update(values)
    given.update(overrides or {})
    sources.update(dict.fromkeys(overrides or {}, ''))
    try:
        values = resolve_values(given)
        if files:
            check_required(given)
        return build_config(values)
    except ParameterError as exc:
        if not files:
            raise
        raise ParameterError(exc.name, exc.rule, _source(exc, sources, files)) from None
