"""Catalogue of named MuJoCo scenarios for the Table 1 fingers and an example finger.

Fingers (the 'model' mappings, see ``finger_model``):

* ``set1``, ``set2``: four-bar fingers of the paper's Table 1, unitless with l1 = 1,
  l2 = 2/3, b = 1, c = 1/3, psi = 90 deg and a = 1 (set 1) or a = 2/3 (set 2);
* ``soft_gripper``: tendon finger of Table 1, l1 = l2 = 1, r1 = 1, r2 = 1/3;
* ``example``: a finger in metres, l1 = 0.05 m, l2 = 0.035 m, set-1 linkage scaled to
  l1, a distal spring preloaded against theta2 = 0 and mu_s = 0.5.

Table 1 fingers have no spring, no friction, joint limits 0 <= theta2 <= pi/2 and Ta = 1
unless a scenario says otherwise; they are simulated with l1 = 0.05 m (length_scale 0.05
m per unit, forces in N).  Each scenario names the outcome it is meant to show
(``Scenario.expected``); the ground truth is what MuJoCo does.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.sim.gripper_runs import GripperStart
from grasp_state_monitor.sim.mjcf import ObjectPose, SimConfigError
from grasp_state_monitor.sim.simulate import ClosingStart, DistalStart, Scenario

__all__ = [
    'CATALOGUE',
    'FINGERS',
    'GRIPPER_CATALOGUE',
    'GripperScenario',
    'circle_pose_for_two_contact',
    'finger_model',
    'get_scenario',
    'scenario_names',
]

_HALF_PI = math.pi / 2
_LINKAGE_1 = {'type': 'linkage', 'a': 1.0, 'b': 1.0, 'c': 1.0 / 3.0, 'psi': _HALF_PI}

#: Finger 'model' mappings of the catalogue (config units, rad, N m).
FINGERS: dict[str, dict[str, Any]] = {
    'set1': {
        'l1': 1.0, 'l2': 2.0 / 3.0, 'transmission': dict(_LINKAGE_1),
        'spring': {'stiffness': 0.0, 'rest_angle': 0.0}, 'friction': 0.0,
        'theta2_min': 0.0, 'theta2_max': _HALF_PI,
        'actuator': {'torque': 1.0, 'torque_min': 0.1, 'torque_max': 2.0},
    },
    'set2': {
        'l1': 1.0, 'l2': 2.0 / 3.0, 'transmission': {**_LINKAGE_1, 'a': 2.0 / 3.0},
        'spring': {'stiffness': 0.0, 'rest_angle': 0.0}, 'friction': 0.0,
        'theta2_min': 0.0, 'theta2_max': _HALF_PI,
        'actuator': {'torque': 1.0, 'torque_min': 0.1, 'torque_max': 2.0},
    },
    'soft_gripper': {
        'l1': 1.0, 'l2': 1.0, 'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 1.0 / 3.0},
        'spring': {'stiffness': 0.0, 'rest_angle': 0.0}, 'friction': 0.0,
        'theta2_min': 0.0, 'theta2_max': _HALF_PI,
        'actuator': {'torque': 1.0, 'torque_min': 0.1, 'torque_max': 2.0},
    },
    'example': {
        'l1': 0.05, 'l2': 0.035,
        'transmission': {'type': 'linkage', 'a': 0.05, 'b': 0.05, 'c': 0.05 / 3.0,
                         'psi': _HALF_PI},
        'spring': {'stiffness': 0.02, 'rest_angle': -0.3}, 'friction': 0.5,
        'theta2_min': 0.0, 'theta2_max': _HALF_PI,
        'actuator': {'torque': 0.2, 'torque_min': 0.05, 'torque_max': 0.5},
    },
}


def finger_model(name: str, **overrides: Any) -> dict[str, Any]:
    """Return a copy of a catalogue finger mapping with top-level fields overridden.

    Args:
        name: One of FINGERS.
        **overrides: Top-level fields to replace (e.g. ``theta2_min=-math.pi / 2``).

    Returns:
        A new mapping.

    Raises:
        SimConfigError: Unknown finger name.

    Example:
        >>> finger_model('set1', friction=0.5)['friction']
        0.5
    """
    if name not in FINGERS:
        raise SimConfigError(f'finger: unknown catalogue finger {name!r} '
                             f'(expected one of {", ".join(FINGERS)})')
    model = copy.deepcopy(FINGERS[name])
    model.update(copy.deepcopy(overrides))
    return model


def circle_pose_for_two_contact(model: dict[str, Any], radius: float, theta1: float,
                                theta2: float) -> ObjectPose:
    """Place a circle so that it touches both phalanges at (theta1, theta2).

    The circle is tangent to both phalanx lines; the tangent lengths from O1 are equal,
    ``k2 = radius tan(theta2 / 2)`` and ``k1 = l1 - k2``.

    Args:
        model: Finger mapping (config units).
        radius: Circle radius (config units).
        theta1: Proximal angle of the wrapped configuration (rad).
        theta2: Distal angle of the wrapped configuration (rad).

    Returns:
        The circle centre in the base frame (config units).

    Raises:
        SimConfigError: The tangent points do not lie on the phalanges.
    """
    l1, l2 = float(model['l1']), float(model['l2'])
    k2 = radius * math.tan(theta2 / 2.0)
    k1 = l1 - k2
    if not (0.0 < k2 < l2 and 0.0 < k1 < l1):
        raise SimConfigError(f'contact.radius: a circle of radius {radius} cannot touch both '
                             f'phalanges at theta2 = {theta2} (k1 = {k1}, k2 = {k2})')
    c, s = math.cos(theta1), math.sin(theta1)
    return ObjectPose(k1 * c - radius * s, k1 * s + radius * c)


#: A point contact.
_POINT = {'shape': 'point'}
#: Overrides that open the distal joint range down to -pi/2.
_WIDE = {'theta2_min': -_HALF_PI}


def _scenario(name: str, finger: str, contact: dict[str, Any], start: Any, expected: str,
              description: str, **overrides: Any) -> Scenario:
    """Return one scenario of a Table 1 finger (``finger_model`` overrides)."""
    return Scenario(name=name, model=finger_model(finger, **overrides), contact=contact,
                    start=start, expected=expected, description=description)


def _distal(finger: str, k2_ratio: float, theta2_deg: float) -> DistalStart:
    """Return a distal-only start at k2 = ``k2_ratio`` l2 and theta2 in degrees."""
    return DistalStart(k2=k2_ratio * FINGERS[finger]['l2'], theta2=math.radians(theta2_deg))


def _wrap(finger: str, radius: float, theta2_deg: float, theta1: float = 0.3,
          **overrides: Any) -> ClosingStart:
    """Return a closing start onto a cylinder touching both phalanges at (theta1, theta2)."""
    pose = circle_pose_for_two_contact(finger_model(finger, **overrides), radius, theta1,
                                       math.radians(theta2_deg))
    return ClosingStart(pose=pose)


def _set1_scenarios() -> list[Scenario]:
    """Return the scenarios of Table 1, set 1 (linkage)."""
    return [
        _scenario('set1_two_contact', 'set1', {'shape': 'circle', 'radius': 0.5},
                  _wrap('set1', 0.5, 70.0), 'STABLE_TWO_CONTACT',
                  'closes onto a cylinder and wraps it above the equilibrium curve'),
        _scenario('set1_proximal_loss', 'set1', {'shape': 'circle', 'radius': 1.0},
                  _wrap('set1', 1.0, 30.0), 'STABLE_EQUILIBRIUM',
                  'closes onto a large cylinder below the curve, loses the proximal contact, '
                  'slides to the equilibrium locus'),
        _scenario('set1_equilibrium', 'set1', _POINT, _distal('set1', 0.3, 30.0),
                  'STABLE_EQUILIBRIUM',
                  'distal-only point contact that converges to the attractive locus'),
        _scenario('set1_joint_limit', 'set1', _POINT, _distal('set1', 0.9, 20.0),
                  'STABLE_JOINT_LIMIT',
                  'distal-only point contact near the tip that opens onto theta2 = 0'),
        _scenario('set1_opening_ejection', 'set1', _POINT, _distal('set1', 0.9, 10.0),
                  'EJECTION_OPENING',
                  'wide theta2 range: opens past 0 until the point leaves the tip', **_WIDE),
        _scenario('set1_hyperextension', 'set1', _POINT, _distal('set1', 0.6, -50.0),
                  'DISTAL_CONTACT_LOST',
                  'hyperextended (f2 < 0): the distal phalanx leaves the point', **_WIDE),
        _scenario('set1_friction', 'set1', _POINT, _distal('set1', 0.4, 30.0), 'STABLE_FRICTION',
                  'mu_s = 0.5: slides a little and is held inside the friction band',
                  friction=0.5),
        _scenario('set1_line_equilibrium', 'set1', {'shape': 'line', 'length': 0.2 * 2.0 / 3.0},
                  _distal('set1', 0.3, 40.0), 'STABLE_EQUILIBRIUM',
                  'flat edge below the curve: pivots on a vertex and settles on the locus'),
    ]


def _set2_scenarios() -> list[Scenario]:
    """Return the scenarios of Table 1, set 2 (linkage)."""
    return [
        _scenario('set2_closing_ejection', 'set2', _POINT, _distal('set2', 0.9, 20.0),
                  'EJECTION_CLOSING', 'region 2 of Fig. 10: closes and the point leaves the tip'),
        _scenario('set2_equilibrium', 'set2', _POINT, _distal('set2', 0.3, 30.0),
                  'STABLE_EQUILIBRIUM', 'distal-only point contact that converges to the locus'),
        _scenario('set2_two_contact', 'set2', {'shape': 'circle', 'radius': 0.5},
                  _wrap('set2', 0.5, 70.0), 'STABLE_TWO_CONTACT', 'closes and wraps a cylinder'),
        _scenario('set2_line_closing_ejection', 'set2',
                  {'shape': 'line', 'length': 0.2 * 2.0 / 3.0}, _distal('set2', 0.85, 30.0),
                  'EJECTION_CLOSING',
                  'flat edge near the tip: the closing-ejection zone destabilises the line '
                  'contact'),
    ]


def _soft_gripper_scenarios() -> list[Scenario]:
    """Return the scenarios of the soft gripper of Table 1 (tendon)."""
    return [
        _scenario('soft_gripper_equilibrium', 'soft_gripper', _POINT,
                  _distal('soft_gripper', 0.3, 30.0), 'STABLE_EQUILIBRIUM',
                  'tendon finger converging to e = 0.5 l1 cos(theta2)'),
        _scenario('soft_gripper_joint_limit', 'soft_gripper', _POINT,
                  _distal('soft_gripper', 0.9, 20.0), 'STABLE_JOINT_LIMIT',
                  'tendon finger near the tip opening onto theta2 = 0'),
        _scenario('soft_gripper_opening_ejection', 'soft_gripper', _POINT,
                  _distal('soft_gripper', 0.9, 10.0), 'EJECTION_OPENING',
                  'wide theta2 range: opens until the point leaves the tip', **_WIDE),
        _scenario('soft_gripper_circle_equilibrium', 'soft_gripper',
                  {'shape': 'circle', 'radius': 0.2}, _distal('soft_gripper', 0.3, 30.0),
                  'STABLE_EQUILIBRIUM', 'distal-only circular contact converging to the locus'),
        _scenario('soft_gripper_proximal_loss', 'soft_gripper',
                  {'shape': 'circle', 'radius': 1.0},
                  _wrap('soft_gripper', 1.0, 30.0), 'STABLE_EQUILIBRIUM',
                  'closes onto a large cylinder, loses the proximal contact, settles on the '
                  'locus'),
    ]


def _example_scenarios() -> list[Scenario]:
    """Return the scenarios of the example finger in metres (spring, mu_s = 0.5)."""
    return [
        _scenario('example_two_contact', 'example', {'shape': 'circle', 'radius': 0.025},
                  _wrap('example', 0.025, 70.0), 'STABLE_TWO_CONTACT',
                  'closes onto a 25 mm cylinder and wraps it'),
        _scenario('example_proximal_loss', 'example', {'shape': 'circle', 'radius': 0.04},
                  _wrap('example', 0.04, 25.0), 'STABLE_FRICTION',
                  'closes onto a 40 mm cylinder; the proximal contact is lost, friction stops '
                  'the slide'),
        _scenario('example_proximal_loss_frictionless', 'example',
                  {'shape': 'circle', 'radius': 0.04}, _wrap('example', 0.04, 25.0, friction=0.0),
                  'STABLE_EQUILIBRIUM',
                  'same without friction: slides to the (spring-shifted) locus', friction=0.0),
        _scenario('example_friction', 'example', _POINT, _distal('example', 0.5, 45.0),
                  'STABLE_FRICTION',
                  'distal-only point contact held by friction after a short slide'),
        _scenario('example_joint_limit', 'example', _POINT, _distal('example', 0.9, 20.0),
                  'STABLE_JOINT_LIMIT',
                  'distal-only point contact near the tip opening onto theta2 = 0'),
    ]


def _build() -> dict[str, Scenario]:
    """Build the catalogue."""
    out = [*_set1_scenarios(), *_set2_scenarios(), *_soft_gripper_scenarios(),
           *_example_scenarios()]
    return {s.name: s for s in out}


#: Named scenarios, in catalogue order.
CATALOGUE: dict[str, Scenario] = _build()


@dataclass(frozen=True)
class GripperScenario:
    """A run of a real gripper's finger (:mod:`~grasp_state_monitor.sim.gripper_runs`).

    Attributes:
        name: Identifier (also the bag's directory name).
        start: The start, torque and object.
        expected: The outcome MuJoCo gives (and the monitor predicts).
        description: One line on what it shows.
    """

    name: str
    start: GripperStart
    expected: str
    description: str


def _gripper_catalogue() -> dict[str, GripperScenario]:
    """Return the Robotiq 2F-85 runs (right finger; bags with the Menagerie's joint names)."""
    out = [
        GripperScenario('robotiq_2f85_equilibrium',
                        GripperStart(-0.070, 0.0203, 0.733, 1.0), 'STABLE_EQUILIBRIUM',
                        '2F-85, 1 mm sphere, frictionless: slides to the equilibrium locus'),
        GripperScenario('robotiq_2f85_transmission_stop',
                        GripperStart(-0.096, 0.0356, 0.311, 0.5), 'STABLE_TRANSMISSION_STOP',
                        '2F-85, frictionless: the coupler comes back onto its stop (pinch)'),
        GripperScenario('robotiq_2f85_cylinder_equilibrium',
                        GripperStart(0.097, 0.0200, 0.525, 0.5, 0.01, 'cylinder'),
                        'STABLE_EQUILIBRIUM',
                        '2F-85, 10 mm cylinder, frictionless: slides to the locus'),
        GripperScenario('robotiq_2f85_input_limit',
                        GripperStart(0.6773, 0.01245, -0.4784, 1.25), 'STABLE_INPUT_LIMIT',
                        '2F-85, frictionless: the driver reaches its travel limit and rests'),
        GripperScenario('robotiq_2f85_input_limit_peeled',
                        GripperStart(0.2255, 0.0330, 0.6349, 0.5, 0.01, 'cylinder'),
                        'DISTAL_CONTACT_LOST',
                        '2F-85, frictionless: driver at its limit, the proximal spring peels '
                        'the pad off the cylinder'),
        GripperScenario('robotiq_2f85_friction',
                        GripperStart(0.097, 0.0200, 0.525, 0.5, friction=0.6),
                        'STABLE_FRICTION',
                        "2F-85 with the pads' friction: held after a short slide"),
    ]
    return {g.name: g for g in out}


#: The real grippers' runs, by name (``grasp-state-sim`` runs them with the others).
GRIPPER_CATALOGUE: dict[str, GripperScenario] = _gripper_catalogue()


def scenario_names() -> list[str]:
    """Return the catalogue's scenario names in order (GRIPPER_CATALOGUE's are apart)."""
    return list(CATALOGUE)


def get_scenario(name: str) -> Scenario:
    """Return a catalogue scenario by name.

    Raises:
        KeyError: Unknown name (the message lists the known ones).
    """
    try:
        return CATALOGUE[name]
    except KeyError:
        raise KeyError(f'unknown scenario {name!r}; known: {", ".join(CATALOGUE)}') from None
