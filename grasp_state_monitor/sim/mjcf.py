"""MJCF model of a two-phalanx underactuated finger and a fixed object.

This module reads the finger 'model' mapping of the configuration (see the package
configuration layout) with its own small parser, on purpose independent of the numerical
core, so that MuJoCo can serve as an independent ground truth for it.

Conventions (proximal-phalanx frame, base frame when theta1 = 0): the proximal joint O is at
the origin, the finger points along +x, the joint axes are +z and positive angles flex the
finger toward +y, where the object is.  The inner (contact) surface of each phalanx is the
line through its joints, so that a contact location k is measured along that line from the
phalanx's own joint, as in the paper.  Four-bar convention: link c is fixed to the distal
phalanx at angle -psi, ``P2 = O1 + c (cos(theta2 - psi), sin(theta2 - psi))``, and ``P1``
lies on circle(O, a) on the side obtained by rotating O->P2 by -90 degrees.

Lengths of the mapping are in *config units*; the model is built in metres with
``length_scale`` metres per config unit and torques in N m with ``torque_scale`` N m per
config torque unit.  Angles are radians everywhere (the MJCF uses
``<compiler angle="radian"/>``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.errors import GraspStateError

__all__ = [
    'SIM_L1',
    'ObjectPose',
    'SimConfigError',
    'SimFinger',
    'SimObject',
    'auto_length_scale',
    'build_mjcf',
    'linkage_points',
]

#: Length (m) the proximal phalanx is given when a mapping is scaled automatically.
SIM_L1 = 0.05

#: Mass (kg) of each phalanx; input link and coupler get LINK_MASS.
PHALANX_MASS = 0.005
LINK_MASS = 0.001
#: Joint damping (N m s) of the finger joints at SIM_L1 = 0.05 m.
JOINT_DAMPING = 2e-3
#: Simulation time step (s).
TIMESTEP = 2e-4

_TRANSMISSIONS = ('linkage', 'tendon', 'table')
_SHAPES = ('point', 'circle', 'line')


class SimConfigError(GraspStateError, ValueError):
    """A finger or object mapping cannot be simulated; the message names the field."""


def _number(mapping: Mapping[str, Any], key: str, where: str, default: float | None = None,
            *, positive: bool = False, nonnegative: bool = False) -> float:
    """Read a finite real number ``mapping[key]``; ``where`` is the field path for errors."""
    field = f'{where}.{key}'
    if key not in mapping or mapping[key] is None:
        if default is None:
            raise SimConfigError(f'{field}: missing required field')
        return float(default)
    value = mapping[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SimConfigError(f'{field}: expected a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise SimConfigError(f'{field}: must be finite, got {value!r}')
    if positive and value <= 0.0:
        raise SimConfigError(f'{field}: must be > 0, got {value!r}')
    if nonnegative and value < 0.0:
        raise SimConfigError(f'{field}: must be >= 0, got {value!r}')
    return value


def _submapping(mapping: Mapping[str, Any], key: str, where: str,
                required: bool = False) -> Mapping[str, Any]:
    """Read a nested mapping ``mapping[key]`` (empty when optional and absent)."""
    field = f'{where}.{key}'
    if key not in mapping or mapping[key] is None:
        if required:
            raise SimConfigError(f'{field}: missing required field')
        return {}
    value = mapping[key]
    if not isinstance(value, Mapping):
        raise SimConfigError(f'{field}: expected a mapping, got {type(value).__name__}')
    return value


@dataclass(frozen=True)
class SimFinger:
    """The finger as the simulator sees it, in config units and radians.

    Attributes:
        l1: Proximal phalanx length (config units).
        l2: Distal phalanx length (config units).
        transmission: 'linkage' or 'tendon'.
        a: Linkage input link length (config units; linkage only).
        b: Linkage coupler length (config units; linkage only).
        c: Linkage distal crank length (config units; linkage only).
        psi: Linkage crank angle (rad; linkage only).
        r1: Tendon pulley radius at the proximal joint (config units; tendon only).
        r2: Tendon pulley radius at the distal joint (config units; tendon only).
        spring_stiffness: Distal spring stiffness (config torque units per rad).
        spring_rest_angle: Distal spring rest angle (rad).
        mu_s: Static friction coefficient at the contacts.
        theta2_min: Lower distal joint limit (rad).
        theta2_max: Upper distal joint limit (rad).
        torque: Actuator torque Ta (config torque units).
    """

    l1: float
    l2: float
    transmission: str
    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    psi: float = 0.0
    r1: float = 0.0
    r2: float = 0.0
    spring_stiffness: float = 0.0
    spring_rest_angle: float = 0.0
    mu_s: float = 0.0
    theta2_min: float = 0.0
    theta2_max: float = math.pi / 2
    torque: float = 1.0

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> SimFinger:
        """Read a finger 'model' mapping (lengths in config units, angles in rad).

        Args:
            mapping: The 'model' mapping: l1, l2, transmission {type, a, b, c, psi | r1, r2},
                optional spring {stiffness, rest_angle}, friction, theta2_min, theta2_max,
                actuator {torque}.

        Returns:
            The parsed finger.

        Raises:
            SimConfigError: A field is missing, malformed or cannot be simulated (a 'table'
                transmission has no mechanism to build); the message names the field.
        """
        where = 'model'
        if not isinstance(mapping, Mapping):
            raise SimConfigError(f'{where}: expected a mapping, got {type(mapping).__name__}')
        l1 = _number(mapping, 'l1', where, positive=True)
        l2 = _number(mapping, 'l2', where, positive=True)
        trans = _submapping(mapping, 'transmission', where, required=True)
        tw = f'{where}.transmission'
        kind = trans.get('type')
        if kind is None:
            raise SimConfigError(f'{tw}.type: missing required field')
        if kind not in _TRANSMISSIONS:
            raise SimConfigError(
                f'{tw}.type: unknown transmission type {kind!r} '
                f'(expected one of {", ".join(_TRANSMISSIONS)})')
        if kind == 'table':
            raise SimConfigError(
                f"{tw}.type: 'table' transmission is not simulated: a tabulated R(theta2) "
                'defines no mechanism to build in MuJoCo; use linkage or tendon')
        params: dict[str, float] = {}
        if kind == 'linkage':
            for key in ('a', 'b', 'c'):
                params[key] = _number(trans, key, tw, positive=True)
            params['psi'] = _number(trans, 'psi', tw)
        else:
            params['r1'] = _number(trans, 'r1', tw, positive=True)
            params['r2'] = _number(trans, 'r2', tw, positive=True)
        spring = _submapping(mapping, 'spring', where)
        actuator = _submapping(mapping, 'actuator', where)
        finger = cls(
            l1=l1, l2=l2, transmission=kind, **params,
            spring_stiffness=_number(spring, 'stiffness', f'{where}.spring', 0.0,
                                     nonnegative=True),
            spring_rest_angle=_number(spring, 'rest_angle', f'{where}.spring', 0.0),
            mu_s=_number(mapping, 'friction', where, 0.0, nonnegative=True),
            theta2_min=_number(mapping, 'theta2_min', where, 0.0),
            theta2_max=_number(mapping, 'theta2_max', where, math.pi / 2),
            torque=_number(actuator, 'torque', f'{where}.actuator', 1.0, positive=True),
        )
        if finger.theta2_min >= finger.theta2_max:
            raise SimConfigError(
                f'{where}.theta2_min: must be < theta2_max '
                f'({finger.theta2_min!r} >= {finger.theta2_max!r})')
        if kind == 'linkage':
            finger._check_linkage()
        return finger

    def _check_linkage(self) -> None:
        """Raise unless the four-bar closes over the whole distal joint range."""
        lo, hi = abs(self.a - self.b), self.a + self.b
        steps = 64
        for i in range(steps + 1):
            theta2 = self.theta2_min + (self.theta2_max - self.theta2_min) * i / steps
            p2x, p2y = self.l1 + self.c * math.cos(theta2 - self.psi), \
                self.c * math.sin(theta2 - self.psi)
            d = math.hypot(p2x, p2y)
            if not lo < d < hi:
                raise SimConfigError(
                    f'model.transmission: the four-bar (a, b, c, psi) does not close at '
                    f'theta2 = {theta2:.4f} rad (|O P2| = {d:.4g} outside ({lo:.4g}, {hi:.4g}))')

    def with_friction(self, mu_s: float) -> SimFinger:
        """Return a copy with another static friction coefficient."""
        return SimFinger(**{**self.__dict__, 'mu_s': float(mu_s)})


@dataclass(frozen=True)
class SimObject:
    """Local shape of the fixed object, in config units.

    Attributes:
        shape: 'point' (thin cylinder), 'circle' (cylinder of radius ``radius``) or 'line'
            (flat face of length ``length`` with sharp edges, a box).
        radius: Circle radius (config units); for a point, the radius of the thin rod used
            to model it (0 selects a default of 1 % of l1).
        length: Line segment length (config units).
        depth: Thickness of the box behind a line face (config units; 0 -> 0.2 l1).
    """

    shape: str
    radius: float = 0.0
    length: float = 0.0
    depth: float = 0.0

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> SimObject:
        """Read a 'contact' mapping {shape, radius, length} (config units).

        Raises:
            SimConfigError: Unknown shape or a missing/invalid size; the message names it.
        """
        where = 'contact'
        if not isinstance(mapping, Mapping):
            raise SimConfigError(f'{where}: expected a mapping, got {type(mapping).__name__}')
        shape = mapping.get('shape')
        if shape not in _SHAPES:
            raise SimConfigError(
                f'{where}.shape: unknown contact shape {shape!r} '
                f'(expected one of {", ".join(_SHAPES)})')
        radius = _number(mapping, 'radius', where, 0.0, nonnegative=True)
        length = _number(mapping, 'length', where, 0.0, nonnegative=True)
        depth = _number(mapping, 'depth', where, 0.0, nonnegative=True)
        if shape == 'circle' and radius <= 0.0:
            raise SimConfigError(f'{where}.radius: must be > 0 for a circle, got {radius!r}')
        if shape == 'line' and length <= 0.0:
            raise SimConfigError(f'{where}.length: must be > 0 for a line, got {length!r}')
        return cls(shape=shape, radius=radius, length=length, depth=depth)

    def body_radius(self, l1: float) -> float:
        """Return the radius of the rod or cylinder that models a point or circle.

        Args:
            l1: Proximal phalanx length (config units), which sets a point's default rod.

        Returns:
            The radius (config units); 0 for a line.
        """
        if self.shape == 'line':
            return 0.0
        return self.radius if self.radius > 0.0 else 0.01 * l1

    def box_depth(self, l1: float) -> float:
        """Return the thickness of the box behind a line face (config units)."""
        return self.depth if self.depth > 0.0 else 0.2 * l1

    def to_mapping(self) -> dict[str, Any]:
        """Return the mapping form (config units)."""
        return {'shape': self.shape, 'radius': self.radius, 'length': self.length,
                'depth': self.depth}


@dataclass(frozen=True)
class ObjectPose:
    """Placement of the object in the base frame (config units, rad).

    For a point or a circle, (x, y) is the centre.  For a line, (x, y) is the middle of the
    contact face and ``angle`` the direction of the face; the box lies on the side of the face
    obtained by rotating that direction by +90 degrees.
    """

    x: float
    y: float
    angle: float = 0.0


def auto_length_scale(l1: float) -> float:
    """Return metres per config unit: 1 for a mapping in metres, else ``SIM_L1 / l1``.

    A mapping whose l1 exceeds 0.5 is taken as unitless (no finger has a 0.5 m phalanx).
    """
    return 1.0 if l1 <= 0.5 else SIM_L1 / l1


def linkage_points(finger: SimFinger, theta2: float) -> tuple[tuple[float, float],
                                                              tuple[float, float]]:
    """Return the four-bar joints P1, P2 in the proximal frame (config units).

    Loop closure of the convention in the module docstring.

    Args:
        finger: A linkage finger.
        theta2: Distal joint angle (rad).

    Returns:
        ((P1x, P1y), (P2x, P2y)).
    """
    p2x = finger.l1 + finger.c * math.cos(theta2 - finger.psi)
    p2y = finger.c * math.sin(theta2 - finger.psi)
    d = math.hypot(p2x, p2y)
    ux, uy = p2x / d, p2y / d
    along = (finger.a ** 2 - finger.b ** 2 + d ** 2) / (2.0 * d)
    perp = math.sqrt(max(finger.a ** 2 - along ** 2, 0.0))
    # rotate u by -90 degrees: (ux, uy) -> (uy, -ux)
    return (along * ux + perp * uy, along * uy - perp * ux), (p2x, p2y)


def _f(value: float) -> str:
    """Format a float for MJCF."""
    return repr(float(value))


def _v(*values: float) -> str:
    """Format a vector for MJCF."""
    return ' '.join(_f(v) for v in values)


def build_mjcf(finger: SimFinger, obj: SimObject, pose: ObjectPose, *,
               length_scale: float, torque_scale: float,
               theta1_range: tuple[float, float] = (-math.pi / 2, math.pi / 2),
               hold: bool = False,
               joint_limits: bool = True,
               surface_offset: float = 0.0) -> str:
    """Build the MJCF XML of the finger and the fixed object.

    Bodies: ``finger_proximal_link`` (hinge ``finger_joint_1`` at O) carrying
    ``finger_distal_link`` (hinge ``finger_joint_2`` at O1); for a linkage also
    ``finger_input_link`` (hinge ``finger_input_joint`` at O, driven by the motor) and
    ``finger_coupler`` closed on the distal phalanx by an equality ``connect``; for a tendon a
    fixed tendon ``finger_tendon`` (coefficients r1, r2) driven by a motor of gear 1/r1, so
    that the joint torques are [Ta, (r2/r1) Ta].  The distal spring is the joint stiffness
    with ``springref`` = rest angle.  The motor's control is Ta in N m.

    Args:
        finger: The finger (config units).
        obj: The object's local shape (config units).
        pose: The object's placement in the base frame (config units, rad).
        length_scale: Metres per config unit.
        torque_scale: N m per config torque unit (spring stiffness is scaled alike).
        theta1_range: Proximal joint range (rad).
        hold: Add stiff position servos ``hold_1``, ``hold_2`` on the finger joints (their
            controls are the target angles in rad), used to measure static joint torques.
        joint_limits: Whether the distal joint range is enforced.
        surface_offset: Distance of both phalanges' contact surfaces from the line through
            the joint axes, on the object's side (config units, >= 0): a phalanx of
            thickness 2 x offset around its axis has offset = half its thickness.

    Returns:
        The MJCF document as a string.
    """
    s = length_scale
    rc = 0.02 * finger.l1 * s            # phalanx capsule radius
    if not surface_offset >= 0.0:
        raise SimConfigError(f'surface_offset: must be >= 0 (got {surface_offset!r})')
    damping = JOINT_DAMPING * (finger.l1 * s / SIM_L1) ** 2
    contact = _contact_attributes(finger.mu_s)
    out = _header() + _phalanges(finger, s, surface_offset * s - rc, damping, contact,
                                 finger.spring_stiffness * torque_scale, theta1_range,
                                 joint_limits)
    equality: list[str] = []
    tendon: list[str] = []
    if finger.transmission == 'linkage':
        bodies, connect, motor = _linkage(finger, s, rc, damping)
        out += bodies
        equality.append(connect)
    else:
        fixed, motor = _tendon(finger, s)
        tendon.append(fixed)
    out.append(_object_geom(finger, obj, pose, s, 4.0 * rc, contact))
    out.append('  </worldbody>')
    if tendon:
        out += ['  <tendon>', *tendon, '  </tendon>']
    if equality:
        out += ['  <equality>', *equality, '  </equality>']
    out += ['  <actuator>', motor, *_hold_servos(hold, torque_scale)]
    out += ['  </actuator>', '</mujoco>']
    return '\n'.join(out) + '\n'


def _contact_attributes(mu_s: float) -> str:
    """Return the contact attributes of the phalanges and the object (friction mu_s)."""
    if mu_s > 0.0:
        return f'condim="3" friction="{_f(mu_s)} 0.005 0.0001"'
    return 'condim="1" friction="0 0 0"'


def _header() -> list[str]:
    """Return the lines before the bodies: compiler, options, defaults, ``<worldbody>``."""
    return [
        '<mujoco model="grasp_state_finger">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(TIMESTEP)}" integrator="implicitfast" gravity="0 0 0" '
        'cone="elliptic" impratio="100" noslip_iterations="10"/>',
        '  <default>',
        '    <geom solref="0.002 1" solimp="0.95 0.99 0.0005" margin="0"/>',
        '    <default class="link">',
        '      <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.9 1"/>',
        '    </default>',
        '  </default>',
        '  <worldbody>',
    ]


def _phalanges(finger: SimFinger, s: float, sy: float, damping: float, contact: str,
               stiffness: float, theta1_range: tuple[float, float],
               joint_limits: bool) -> list[str]:
    """Return the proximal body carrying the distal one, with their hinges and capsules.

    ``s``: metres per config unit; ``sy``: the capsules' axis offset (m); ``damping`` (N m
    s/rad) and ``stiffness`` (N m/rad) of the joints; ``contact``: the capsules' contact
    attributes.
    """
    l1, l2 = finger.l1 * s, finger.l2 * s
    rc = 0.02 * l1
    lim2 = 'true' if joint_limits else 'false'
    limit_soft = 'solreflimit="0.001 1" solimplimit="0.99 0.999 0.001"'
    return [
        '    <body name="finger_proximal_link" pos="0 0 0">',
        f'      <joint name="finger_joint_1" type="hinge" axis="0 0 1" limited="true" '
        f'range="{_v(*theta1_range)}" damping="{_f(damping)}" armature="1e-7" {limit_soft}/>',
        f'      <geom name="proximal_geom" type="capsule" size="{_f(rc)}" '
        f'fromto="{_v(0, sy, 0, l1, sy, 0)}" mass="{_f(PHALANX_MASS)}" {contact}/>',
        f'      <body name="finger_distal_link" pos="{_v(l1, 0, 0)}">',
        f'        <joint name="finger_joint_2" type="hinge" axis="0 0 1" limited="{lim2}" '
        f'range="{_v(finger.theta2_min, finger.theta2_max)}" damping="{_f(damping)}" '
        f'armature="1e-7" stiffness="{_f(stiffness)}" '
        f'springref="{_f(finger.spring_rest_angle)}" {limit_soft}/>',
        f'        <geom name="distal_geom" type="capsule" size="{_f(rc)}" '
        f'fromto="{_v(0, sy, 0, l2, sy, 0)}" mass="{_f(PHALANX_MASS)}" {contact}/>',
        '      </body>',
        '    </body>',
    ]


def _linkage(finger: SimFinger, s: float, rc: float,
             damping: float) -> tuple[list[str], str, str]:
    """Return a linkage's input link and coupler bodies, its loop ``connect`` and its motor.

    ``s``: metres per config unit; ``rc``: the phalanx capsule radius (m); ``damping``: the
    finger joints' damping (N m s/rad; the input joint has 5 % of it).
    """
    (p1x, p1y), (p2x, p2y) = linkage_points(finger, 0.0)
    p1x, p1y, p2x, p2y = p1x * s, p1y * s, p2x * s, p2y * s
    lr = 0.5 * rc
    bodies = [
        '    <body name="finger_input_link" pos="0 0 0">',
        '      <joint name="finger_input_joint" type="hinge" axis="0 0 1" '
        f'damping="{_f(0.05 * damping)}" armature="1e-7"/>',
        f'      <geom class="link" type="capsule" size="{_f(lr)}" '
        f'fromto="{_v(0, 0, 0, p1x, p1y, 0)}" mass="{_f(LINK_MASS)}"/>',
        f'      <body name="finger_coupler" pos="{_v(p1x, p1y, 0)}">',
        '        <joint name="finger_coupler_joint" type="hinge" axis="0 0 1" '
        'armature="1e-7"/>',
        f'        <geom class="link" type="capsule" size="{_f(lr)}" '
        f'fromto="{_v(0, 0, 0, p2x - p1x, p2y - p1y, 0)}" mass="{_f(LINK_MASS)}"/>',
        '      </body>',
        '    </body>',
    ]
    connect = (f'    <connect name="finger_loop" body1="finger_coupler" '
               f'body2="finger_distal_link" anchor="{_v(p2x - p1x, p2y - p1y, 0)}" '
               'solref="0.001 1"/>')
    motor = '    <motor name="finger_actuator" joint="finger_input_joint" gear="1"/>'
    return bodies, connect, motor


def _tendon(finger: SimFinger, s: float) -> tuple[str, str]:
    """Return a tendon finger's fixed tendon (coefficients r1, r2 in m) and its motor."""
    fixed = (f'    <fixed name="finger_tendon"><joint joint="finger_joint_1" '
             f'coef="{_f(finger.r1 * s)}"/><joint joint="finger_joint_2" '
             f'coef="{_f(finger.r2 * s)}"/></fixed>')
    motor = (f'    <motor name="finger_actuator" tendon="finger_tendon" '
             f'gear="{_f(1.0 / (finger.r1 * s))}"/>')
    return fixed, motor


def _object_geom(finger: SimFinger, obj: SimObject, pose: ObjectPose, s: float, hz: float,
                 contact: str) -> str:
    """Return the object's geom, fixed in the world: a capsule (point, circle) or a box.

    ``s``: metres per config unit; ``hz``: the object's half height along z (m).
    """
    ox, oy = pose.x * s, pose.y * s
    if obj.shape in ('point', 'circle'):
        radius = obj.body_radius(finger.l1) * s
        return (f'    <geom name="object_geom" type="capsule" size="{_f(radius)}" '
                f'fromto="{_v(ox, oy, -hz, ox, oy, hz)}" {contact} rgba="0.9 0.5 0.2 1"/>')
    depth = obj.box_depth(finger.l1) * s
    nx, ny = -math.sin(pose.angle), math.cos(pose.angle)
    cx, cy = ox + nx * depth / 2, oy + ny * depth / 2
    return (f'    <geom name="object_geom" type="box" '
            f'size="{_v(obj.length * s / 2, depth / 2, hz)}" '
            f'pos="{_v(cx, cy, 0)}" euler="{_v(0, 0, pose.angle)}" {contact} '
            'rgba="0.9 0.5 0.2 1"/>')


def _hold_servos(hold: bool, torque_scale: float) -> list[str]:
    """Return the stiff position servos ``hold_1``, ``hold_2`` if ``hold``, else none."""
    if not hold:
        return []
    kp = 200.0 * torque_scale
    kv = 2.0 * torque_scale
    return [f'    <position name="hold_{i}" joint="finger_joint_{i}" kp="{_f(kp)}" '
            f'kv="{_f(kv)}" ctrlrange="-10 10"/>' for i in (1, 2)]
