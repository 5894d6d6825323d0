"""Shared helpers of the numerical-core tests: shipped finger files and independent physics."""

import copy
import dataclasses
import functools
import math
from pathlib import Path

from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import PlanarFinger
import numpy as np
import yaml

CONFIG_DIR = Path(__file__).resolve().parent.parent / 'config'
FINGER_FILES = ('set1', 'set2', 'soft_gripper', 'example_finger')
#: The shipped Robotiq 2F-85 file: its right finger is the planar tests' real finger.
ROBOTIQ_FILE = CONFIG_DIR / 'robotiq_2f85.yaml'


@functools.cache
def _model(name: str) -> dict:
    with open(CONFIG_DIR / f'{name}.yaml', encoding='utf-8') as fh:
        document = yaml.safe_load(fh)
    return document['grasp_state_monitor']['ros__parameters']['finger']['model']


def model_mapping(name: str) -> dict:
    """Return a fresh copy of the ``model`` mapping of ``config/<name>.yaml``."""
    return copy.deepcopy(_model(name))


@functools.cache
def load_finger(name: str) -> Finger:
    """Build the finger of ``config/<name>.yaml`` (set1, set2, soft_gripper, example_finger)."""
    return Finger.from_mapping(model_mapping(name))


def robotiq_model() -> dict:
    """Return the ``right.model`` mapping of the shipped 2F-85 file (read afresh)."""
    document = yaml.safe_load(ROBOTIQ_FILE.read_text(encoding='utf-8'))
    return document['grasp_state_monitor']['ros__parameters']['right']['model']


def robotiq(friction: float | None = None) -> PlanarFinger:
    """Return the 2F-85's right finger; with ``friction``, that friction instead of the file's."""
    finger = PlanarFinger.from_mapping(robotiq_model())
    return finger if friction is None else dataclasses.replace(finger, friction=friction)


def modified(finger: Finger, **fields) -> Finger:
    """Return a validated copy of ``finger`` with top-level fields of its mapping replaced."""
    mapping = finger.to_mapping()
    mapping.update(fields)
    return Finger.from_mapping(mapping)


def flat(mapping: dict, prefix: str = ''):
    """Yield ``(dotted key, value)`` of every leaf of a nested mapping."""
    for key, value in mapping.items():
        if isinstance(value, dict):
            yield from flat(value, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}', value


def spring_torque(finger: Finger, theta2):
    """T2 = -K (theta2 - rest) (N m), written out here rather than taken from the package."""
    return -finger.spring.stiffness * (np.asarray(theta2, dtype=float) - finger.spring.rest_angle)


def closed_form(finger: Finger, k1, k2, theta2, mu=0.0, torque=None):
    """Contact forces (f1, f2) from the closed form of paper eq. 1-2 with spring and friction.

    ``f2 = (T2 - R Ta) / k2`` and ``f1 = (k2 Ta - m (T2 - R Ta)) / (k1 k2)`` with
    ``m = k2 + l1 (cos theta2 + mu sin theta2)``. Only R(theta2) is taken from the package.
    """
    ta = finger.actuator.torque if torque is None else torque
    th = np.asarray(theta2, dtype=float)
    n = spring_torque(finger, th) - finger.R(th) * ta
    m = np.asarray(k2) + finger.l1 * (np.cos(th) + mu * np.sin(th))
    return (np.asarray(k2) * ta - m * n) / (np.asarray(k1) * np.asarray(k2)), n / np.asarray(k2)


def locus(finger: Finger, theta2, mu=0.0, torque=None):
    """Equilibrium location e(theta2) (f1 = 0), solved by hand from :func:`closed_form`."""
    ta = finger.actuator.torque if torque is None else torque
    th = np.asarray(theta2, dtype=float)
    t2 = spring_torque(finger, th)
    r = finger.R(th)
    return finger.l1 * (np.cos(th) + mu * np.sin(th)) * (t2 - r * ta) / (ta * (1 + r) - t2)


def start_theta2_direction(finger: Finger, k2: float, theta2: float) -> int:
    """Sign of d theta2/dt when a distal-only contact starts to slide.

    The admissible joint velocity is ``w ~ sign(f1) (k2, -m)`` (DESIGN sect. 1), so
    ``d theta2/dt`` has the sign of ``-f1 m``.
    """
    f1, _ = closed_form(finger, 1.0, k2, theta2)
    m = k2 + finger.l1 * math.cos(theta2)
    return int(-np.sign(f1) * np.sign(m))


def point_distance(finger: Finger, k2, theta2):
    """Distance |O P| of a point contact, constant along a trajectory (paper eq. 14)."""
    k2 = np.asarray(k2, dtype=float)
    return np.sqrt(finger.l1 ** 2 + k2 ** 2 + 2 * finger.l1 * k2 * np.cos(theta2))


def circle_distance(finger: Finger, radius: float, k2, theta2):
    """Distance from O to the centre of a circle of radius Rc (paper eq. 16)."""
    k2 = np.asarray(k2, dtype=float)
    c, s = np.cos(theta2), np.sin(theta2)
    return np.hypot(finger.l1 + k2 * c - radius * s, k2 * s + radius * c)


#: Table 1 set 2 scaled to l1 = 0.05 m, with a distal spring K = 0.001 N m/rad (rest angle 0),
#: Ta = 0.02 N m in [0.002, 0.04] N m and no friction: the finger of the advice-margin and
#: closed-loop tests (m, rad, N m, N m/rad), as a 'model' mapping.
SPRING_SET2_L1 = 0.05
SPRING_SET2_MODEL = {
    'l1': SPRING_SET2_L1, 'l2': SPRING_SET2_L1 * 2.0 / 3.0,
    'transmission': {'type': 'linkage', 'a': SPRING_SET2_L1 * 2.0 / 3.0, 'b': SPRING_SET2_L1,
                     'c': SPRING_SET2_L1 / 3.0, 'psi': math.pi / 2},
    'spring': {'stiffness': 0.001, 'rest_angle': 0.0}, 'friction': 0.0,
    'theta2_min': 0.0, 'theta2_max': math.pi / 2,
    'actuator': {'torque': 0.02, 'torque_min': 0.002, 'torque_max': 0.04},
}


def offset_crank() -> PlanarFinger:
    """Return a non-coaxial crank finger: springs at both joints, offset and inclined pads.

    It has friction (0.6) and no stop; the planar tests take it as their general finger.
    """
    return PlanarFinger.from_mapping({
        'l1': 0.05, 'l2': 0.04,
        'transmission': {'type': 'crank', 'pivot_x': 0.008, 'pivot_y': -0.012, 'a': 0.03,
                         'b': 0.05, 'c': 0.018, 'psi': 1.2, 'branch': -1},
        'springs': {'proximal': {'stiffness': 0.04, 'rest_angle': 2.0},
                    'distal': {'stiffness': 0.02, 'rest_angle': -0.3}},
        'surfaces': {'proximal': {'offset': 0.006, 'angle': 0.1},
                     'distal': {'offset': 0.0075, 'angle': 0.7}},
        'friction': 0.6, 'theta1_min': -0.2, 'theta1_max': 0.6,
        'theta2_min': -0.4, 'theta2_max': 0.6,
        'actuator': {'torque': 1.0, 'torque_min': 0.1, 'torque_max': 2.0},
    })
