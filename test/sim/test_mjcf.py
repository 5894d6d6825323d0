"""Tests of sim/mjcf: the simulator's own parser of the finger mapping and the MJCF builder."""

import math

from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.sim.mjcf import (
    auto_length_scale,
    build_mjcf,
    linkage_points,
    ObjectPose,
    SIM_L1,
    SimConfigError,
    SimFinger,
    SimObject,
)
import mujoco
import numpy as np
import pytest

LINKAGE = {'l1': 1.0, 'l2': 0.6, 'transmission': {'type': 'linkage', 'a': 0.7, 'b': 1.0,
                                                  'c': 0.3, 'psi': math.pi / 2},
           'spring': {'stiffness': 0.2, 'rest_angle': 0.1}, 'friction': 0.4,
           'theta2_min': -0.2, 'theta2_max': 1.3, 'actuator': {'torque': 2.0}}
TENDON = {'l1': 0.05, 'l2': 0.04, 'transmission': {'type': 'tendon', 'r1': 0.01, 'r2': 0.004}}


def load(finger: SimFinger, obj: SimObject | None = None, pose: ObjectPose | None = None,
         **options) -> mujoco.MjModel:
    """Build the MJCF of a finger (scaled to l1 = SIM_L1) and load it in MuJoCo."""
    scale = auto_length_scale(finger.l1)
    xml = build_mjcf(finger, obj or SimObject('point'), pose or ObjectPose(0.5, 0.5),
                     length_scale=scale, torque_scale=scale, **options)
    return mujoco.MjModel.from_xml_string(xml)


# -- parser ---------------------------------------------------------------------------------

def test_parse_a_linkage_finger():
    finger = SimFinger.from_mapping(LINKAGE)
    assert finger == SimFinger(l1=1.0, l2=0.6, transmission='linkage', a=0.7, b=1.0, c=0.3,
                               psi=math.pi / 2, spring_stiffness=0.2, spring_rest_angle=0.1,
                               mu_s=0.4, theta2_min=-0.2, theta2_max=1.3, torque=2.0)


def test_parse_defaults():
    finger = SimFinger.from_mapping(TENDON)
    assert (finger.transmission, finger.r1, finger.r2) == ('tendon', 0.01, 0.004)
    assert (finger.spring_stiffness, finger.spring_rest_angle, finger.mu_s) == (0.0, 0.0, 0.0)
    assert (finger.theta2_min, finger.theta2_max, finger.torque) == (0.0, math.pi / 2, 1.0)
    assert finger.with_friction(0.3).mu_s == 0.3 and finger.mu_s == 0.0


def changed(**fields) -> dict:
    return {**LINKAGE, **fields}


@pytest.mark.parametrize(('mapping', 'message'), [
    ([1, 2], 'model: expected a mapping, got list'),
    ({'l1': 1.0, 'l2': 0.5}, 'model.transmission: missing required field'),
    (changed(transmission='linkage'), 'model.transmission: expected a mapping, got str'),
    (changed(transmission={'a': 1.0}), 'model.transmission.type: missing required field'),
    (changed(l1=0.0), 'model.l1: must be > 0, got 0.0'),
    (changed(l2=math.nan), 'model.l2: must be finite, got nan'),
    (changed(l2=True), 'model.l2: expected a number, got True'),
    (changed(spring={'stiffness': -1.0}), 'model.spring.stiffness: must be >= 0, got -1.0'),
    (changed(spring=[0.1]), 'model.spring: expected a mapping, got list'),
    (changed(actuator={'torque': 0}), 'model.actuator.torque: must be > 0, got 0.0'),
    (changed(theta2_min=1.3), 'model.theta2_min: must be < theta2_max (1.3 >= 1.3)'),
    ({**TENDON, 'transmission': {'type': 'tendon', 'r1': 0.01}},
     'model.transmission.r2: missing required field'),
])
def test_parse_errors_name_the_field(mapping, message):
    with pytest.raises(SimConfigError) as info:
        SimFinger.from_mapping(mapping)
    assert str(info.value) == message
    assert isinstance(info.value, GraspStateError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize(('mapping', 'message'), [
    ('point', 'contact: expected a mapping, got str'),
    ({'shape': None}, 'contact.shape: unknown contact shape None (expected one of point, '
                      'circle, line)'),
    ({'shape': 'line'}, 'contact.length: must be > 0 for a line, got 0.0'),
    ({'shape': 'circle', 'radius': -0.1}, 'contact.radius: must be >= 0, got -0.1'),
])
def test_contact_errors_name_the_field(mapping, message):
    with pytest.raises(SimConfigError) as info:
        SimObject.from_mapping(mapping)
    assert str(info.value) == message


def test_contact_sizes():
    assert SimObject.from_mapping({'shape': 'circle', 'radius': 0.2}).body_radius(1.0) == 0.2
    point = SimObject.from_mapping({'shape': 'point'})
    assert point.body_radius(1.0) == pytest.approx(0.01)          # a thin rod, 1 % of l1
    line = SimObject.from_mapping({'shape': 'line', 'length': 0.5})
    assert (line.body_radius(1.0), line.box_depth(1.0)) == (0.0, pytest.approx(0.2))
    assert line.to_mapping() == {'shape': 'line', 'radius': 0.0, 'length': 0.5, 'depth': 0.0}


def test_length_scale():
    assert auto_length_scale(0.05) == 1.0                         # already in metres
    assert auto_length_scale(1.0) == pytest.approx(SIM_L1)        # unitless: l1 -> 0.05 m


@pytest.mark.parametrize('theta2', [-0.2, 0.0, 0.7, 1.3])
def test_linkage_points_close_the_four_bar(theta2):
    finger = SimFinger.from_mapping(LINKAGE)
    (p1x, p1y), (p2x, p2y) = linkage_points(finger, theta2)
    assert math.hypot(p1x, p1y) == pytest.approx(finger.a)                   # |O P1| = a
    assert math.hypot(p2x - p1x, p2y - p1y) == pytest.approx(finger.b)       # |P1 P2| = b
    assert math.hypot(p2x - finger.l1, p2y) == pytest.approx(finger.c)       # |O1 P2| = c
    # link c at -psi on the distal phalanx
    assert math.atan2(p2y, p2x - finger.l1) == pytest.approx(theta2 - finger.psi)


# -- MJCF builder ----------------------------------------------------------------------------

def test_linkage_model_loads_with_joint_ranges_in_radians():
    finger = SimFinger.from_mapping(LINKAGE)
    m = load(finger)
    np.testing.assert_allclose(m.joint('finger_joint_2').range, [-0.2, 1.3])
    np.testing.assert_allclose(m.joint('finger_joint_1').range, [-math.pi / 2, math.pi / 2])
    assert m.jnt_limited[m.joint('finger_joint_2').id] == 1
    j2 = m.joint('finger_joint_2')
    assert j2.stiffness[0] == pytest.approx(0.2 * SIM_L1)         # torque scale 0.05 N m
    assert m.qpos_spring[j2.qposadr[0]] == pytest.approx(0.1)     # rest angle (rad)
    assert m.body('finger_distal_link').pos[0] == pytest.approx(SIM_L1)
    assert {m.body(i).name for i in range(m.nbody)} >= {
        'finger_proximal_link', 'finger_distal_link', 'finger_input_link', 'finger_coupler'}
    assert m.neq == 1 and m.equality('finger_loop').type == mujoco.mjtEq.mjEQ_CONNECT
    assert m.nu == 1 and m.actuator('finger_actuator').trntype == mujoco.mjtTrn.mjTRN_JOINT
    assert m.geom('distal_geom').friction[0] == pytest.approx(0.4)
    assert m.opt.timestep == pytest.approx(2e-4)


def test_options_of_the_builder():
    finger = SimFinger.from_mapping(LINKAGE)
    m = load(finger, theta1_range=(-0.5, 1.0), hold=True, joint_limits=False)
    np.testing.assert_allclose(m.joint('finger_joint_1').range, [-0.5, 1.0])
    assert m.jnt_limited[m.joint('finger_joint_2').id] == 0
    assert [m.actuator(i).name for i in range(m.nu)] == ['finger_actuator', 'hold_1', 'hold_2']
    np.testing.assert_allclose(m.actuator('hold_2').ctrlrange, [-10.0, 10.0])


def test_tendon_model_drives_a_tendon_with_gear_one_over_r1():
    finger = SimFinger.from_mapping(TENDON)
    m = load(finger)
    assert m.ntendon == 1 and m.neq == 0
    actuator = m.actuator('finger_actuator')
    assert actuator.trntype == mujoco.mjtTrn.mjTRN_TENDON
    assert actuator.gear[0] == pytest.approx(100.0)               # 1 / r1, r1 = 0.01 m
    np.testing.assert_allclose(m.joint('finger_joint_2').range, [0.0, math.pi / 2])
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    # tendon length = r1 theta1 + r2 theta2: the coefficients are the pulley radii (m)
    data.qpos[m.joint('finger_joint_1').qposadr[0]] = 0.3
    data.qpos[m.joint('finger_joint_2').qposadr[0]] = 0.5
    mujoco.mj_forward(m, data)
    assert data.ten_length[0] == pytest.approx(0.01 * 0.3 + 0.004 * 0.5)


@pytest.mark.parametrize(('obj', 'geom_type', 'size0'), [
    (SimObject('point'), mujoco.mjtGeom.mjGEOM_CAPSULE, 0.01 * SIM_L1),
    (SimObject('circle', radius=0.2), mujoco.mjtGeom.mjGEOM_CAPSULE, 0.2 * SIM_L1),
    (SimObject('line', length=0.6), mujoco.mjtGeom.mjGEOM_BOX, 0.3 * SIM_L1),
])
def test_object_geometry_is_scaled(obj, geom_type, size0):
    m = load(SimFinger.from_mapping(LINKAGE), obj, ObjectPose(0.8, 0.4, 0.3))
    geom = m.geom('object_geom')
    assert geom.type[0] == geom_type
    assert geom.size[0] == pytest.approx(size0)
    if obj.shape == 'line':   # the face's middle at the pose, the box behind it
        depth = 0.2 * SIM_L1
        normal = np.array([-math.sin(0.3), math.cos(0.3)])
        centre = np.array([0.8, 0.4]) * SIM_L1 + normal * depth / 2
        np.testing.assert_allclose(geom.pos[:2], centre, atol=1e-12)
