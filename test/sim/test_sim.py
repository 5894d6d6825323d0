"""MuJoCo scenario generator: transmissions, catalogue outcomes, sampling and errors.

The reference values here are computed in this file from DESIGN §1 (four-bar loop closure,
R = -h / (h + l1), the equilibrium locus), independently of the package's code.
"""

import math

from grasp_state_monitor.sim import (
    CATALOGUE,
    DistalStart,
    finger_model,
    measure_joint_torques,
    Scenario,
    SimConfigError,
    simulate,
)
from grasp_state_monitor.sim.mjcf import build_mjcf, ObjectPose, SimFinger, SimObject
import mujoco
import numpy as np
import pytest


def reference_R(model, theta2):  # noqa: N802 (paper symbol R)
    """Transmission factor of DESIGN §1 for a linkage or tendon mapping."""
    tr = model['transmission']
    if tr['type'] == 'tendon':
        return -tr['r2'] / tr['r1']
    l1, a, b, c, psi = model['l1'], tr['a'], tr['b'], tr['c'], tr['psi']
    p2 = np.array([l1 + c * math.cos(theta2 - psi), c * math.sin(theta2 - psi)])
    d = np.linalg.norm(p2)
    u = p2 / d
    along = (a * a - b * b + d * d) / (2 * d)
    p1 = along * u + math.sqrt(a * a - along * along) * np.array([u[1], -u[0]])
    x_cross = p1[0] - p1[1] * (p2[0] - p1[0]) / (p2[1] - p1[1])   # line P1P2 meets y = 0
    h = x_cross - l1
    return -h / (h + l1)


def reference_locus(model, theta2, mu=0.0):
    """Equilibrium locus e(theta2) of DESIGN §1 with spring and friction (config units)."""
    ta = model['actuator']['torque']
    spring = model.get('spring', {})
    t2 = -spring.get('stiffness', 0.0) * (theta2 - spring.get('rest_angle', 0.0))
    r = reference_R(model, theta2)
    return (model['l1'] * (math.cos(theta2) + mu * math.sin(theta2)) * (t2 - r * ta)
            / (ta * (1 + r) - t2))


def required_friction(model, k2, theta2):
    """Friction ratio mu that makes (k2, theta2) an equilibrium with the distal contact."""
    ta = model['actuator']['torque']
    spring = model.get('spring', {})
    t2 = -spring.get('stiffness', 0.0) * (theta2 - spring.get('rest_angle', 0.0))
    r = reference_R(model, theta2)
    q = k2 * (ta * (1 + r) - t2) / (model['l1'] * (t2 - r * ta))
    return (q - math.cos(theta2)) / math.sin(theta2)


# -- transmissions -------------------------------------------------------------------------

@pytest.mark.parametrize(('r2', 'theta2'), [(1.0 / 3.0, 0.0), (1.0 / 3.0, 0.8), (0.5, 0.4)])
def test_tendon_joint_torques_are_ta_and_r2_over_r1_ta(r2, theta2):
    model = finger_model('soft_gripper', transmission={'type': 'tendon', 'r1': 1.0, 'r2': r2})
    tau1, tau2 = measure_joint_torques(model, theta2)
    assert tau1 == pytest.approx(1.0, abs=1e-3)          # Ta = 1
    assert tau2 == pytest.approx(r2, abs=1e-3)           # (r2 / r1) Ta = -R Ta


def test_linkage_torque_ratio_matches_design_numbers_at_zero():
    for name, r0 in (('set1', -0.2861), ('set2', -0.4873)):
        tau1, tau2 = measure_joint_torques(finger_model(name), 0.0)
        assert tau1 == pytest.approx(1.0, abs=1e-3)
        assert -tau2 / tau1 == pytest.approx(r0, abs=5e-4)
        assert reference_R(finger_model(name), 0.0) == pytest.approx(r0, abs=5e-5)


@pytest.mark.parametrize('name', ['set1', 'set2'])
@pytest.mark.parametrize('theta2', [-0.6, 0.4, 0.9, 1.4])
def test_linkage_torque_ratio_is_minus_R_of_theta2(name, theta2):  # noqa: N802 (paper R)
    model = finger_model(name)
    tau1, tau2 = measure_joint_torques(model, theta2)
    assert -tau2 / tau1 == pytest.approx(reference_R(model, theta2), abs=2e-3)


def test_mjcf_uses_radians_and_maps_spring_limits_and_friction():
    model = finger_model('example')
    finger = SimFinger.from_mapping(model)
    xml = build_mjcf(finger, SimObject('point'), ObjectPose(0.1, 0.1), length_scale=1.0,
                     torque_scale=1.0)
    assert '<compiler angle="radian"' in xml
    m = mujoco.MjModel.from_xml_string(xml)
    j2 = m.joint('finger_joint_2')
    np.testing.assert_allclose(j2.range, [0.0, math.pi / 2])
    assert j2.stiffness[0] == pytest.approx(0.02)
    assert m.qpos_spring[j2.qposadr[0]] == pytest.approx(-0.3)
    geom = m.geom('distal_geom')
    assert geom.condim[0] == 3 and geom.friction[0] == pytest.approx(0.5)
    frictionless = SimFinger.from_mapping(finger_model('set1'))
    m0 = mujoco.MjModel.from_xml_string(build_mjcf(
        frictionless, SimObject('point'), ObjectPose(2, 2), length_scale=0.05,
        torque_scale=0.05))
    assert m0.geom('distal_geom').condim[0] == 1
    assert m0.geom('distal_geom').size[0] > 0 and m0.body('finger_distal_link').pos[0] == \
        pytest.approx(0.05)


# -- catalogue -----------------------------------------------------------------------------

@pytest.fixture(scope='module')
def catalogue_results():
    return {name: simulate(scenario) for name, scenario in CATALOGUE.items()}


def test_catalogue_covers_the_outcomes():
    expected = {s.expected for s in CATALOGUE.values()}
    assert expected >= {'STABLE_TWO_CONTACT', 'STABLE_EQUILIBRIUM', 'STABLE_JOINT_LIMIT',
                        'STABLE_FRICTION', 'EJECTION_CLOSING', 'EJECTION_OPENING',
                        'DISTAL_CONTACT_LOST'}
    fingers = {name.split('_')[0] for name in CATALOGUE}
    assert fingers == {'set1', 'set2', 'soft', 'example'}


@pytest.mark.parametrize('name', list(CATALOGUE))
def test_catalogue_scenario_gives_its_outcome(name, catalogue_results):
    scenario = CATALOGUE[name]
    truth = catalogue_results[name].truth
    model = scenario.model
    l2 = model['l2']
    assert truth.outcome == scenario.expected, (truth.termination, truth.final_k2,
                                                truth.final_theta2)
    if truth.outcome == 'STABLE_EQUILIBRIUM':
        # at rest on the frictionless locus of DESIGN §1 (k2 = e(theta2)), away from limits
        assert model['friction'] == 0.0
        assert truth.final_k2 == pytest.approx(reference_locus(model, truth.final_theta2),
                                               abs=0.01 * l2)
        assert not truth.contacts_at_event['proximal']
    elif truth.outcome in ('EJECTION_CLOSING', 'EJECTION_OPENING'):
        assert truth.termination == 'tip' and truth.final_k2 >= l2
        assert 0.0 < truth.time_lost < scenario.duration
        start = scenario.start.theta2
        assert (truth.final_theta2 > start) == (truth.outcome == 'EJECTION_CLOSING')
    elif truth.outcome == 'STABLE_JOINT_LIMIT':
        assert min(abs(truth.final_theta2 - model['theta2_min']),
                   abs(truth.final_theta2 - model['theta2_max'])) < 0.03
    elif truth.outcome == 'STABLE_TWO_CONTACT':
        assert truth.contacts_at_event == {'proximal': True, 'distal': True}
    elif truth.outcome == 'STABLE_FRICTION':
        # the frictionless finger moves away, and the state lies inside the friction band
        assert truth.frictionless_drift > 0.01
        mu = required_friction(model, truth.final_k2, truth.final_theta2)
        assert abs(mu) <= model['friction'] + 0.02
    elif truth.outcome == 'DISTAL_CONTACT_LOST':
        # the start is hyperextended: R > 0, so f2 = -R Ta / k2 < 0
        assert reference_R(model, scenario.start.theta2) > 0
        assert truth.termination == 'separated' and truth.time_lost is not None
    if truth.time_lost is None:
        assert truth.termination == 'rest'


# -- samples -------------------------------------------------------------------------------

def test_distal_start_samples_report_the_start_state():
    scenario = CATALOGUE['set1_equilibrium']
    samples = simulate(scenario).samples
    assert np.allclose(np.diff(samples.t), 1 / 200.0, atol=1e-9)
    assert samples.theta1[0] == pytest.approx(0.0, abs=1e-9)
    assert samples.theta2[0] == pytest.approx(scenario.start.theta2, abs=1e-9)
    first = np.flatnonzero(~np.isnan(samples.k2))[0]
    assert first <= 1
    assert samples.k2[first] == pytest.approx(scenario.start.k2, abs=0.005)   # config units
    assert np.isnan(samples.k1).all()                    # a point touches the distal only
    assert np.all(samples.effort == pytest.approx(1.0))  # Ta in config torque units
    assert samples.length_scale == 0.05


def test_closing_samples_show_both_contacts_in_config_units():
    samples = simulate(CATALOGUE['set1_two_contact']).samples
    both = ~np.isnan(samples.k1) & ~np.isnan(samples.k2)
    assert both[-1]
    # circle of radius 0.5 wrapped at theta2 = 70 deg: k2 = 0.5 tan(35 deg), k1 = 1 - k2
    assert samples.k2[-1] == pytest.approx(0.5 * math.tan(math.radians(35)), abs=0.01)
    assert samples.k1[-1] == pytest.approx(1 - 0.5 * math.tan(math.radians(35)), abs=0.01)
    assert samples.effort[0] == 0.0 and samples.effort[-1] == pytest.approx(1.0)


def test_truth_does_not_depend_on_rate_noise_or_dropout():
    scenario = CATALOGUE['set2_closing_ejection']
    clean = simulate(scenario).truth
    noisy = simulate(scenario, rate=50.0, noise_std=0.01, dropout=0.3, seed=4).truth
    assert noisy.to_mapping() == clean.to_mapping()


def test_noise_and_dropout_are_seeded():
    scenario = CATALOGUE['soft_gripper_equilibrium']
    clean = simulate(scenario).samples
    a = simulate(scenario, noise_std=0.002, dropout=0.2, seed=7).samples
    b = simulate(scenario, noise_std=0.002, dropout=0.2, seed=7).samples
    c = simulate(scenario, noise_std=0.002, dropout=0.2, seed=8).samples
    for key in ('theta1', 'theta2', 'k2', 'joint_valid', 'distal_valid'):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert not np.array_equal(a.theta2, c.theta2)
    assert np.std(a.theta2 - clean.theta2) == pytest.approx(0.002, rel=0.15)
    contact = ~np.isnan(clean.k2)
    assert np.std((a.k2 - clean.k2)[contact]) == pytest.approx(0.002, rel=0.15)  # 0.002 l1
    assert np.array_equal(np.isnan(a.k2), np.isnan(clean.k2))                  # NaN stays
    assert a.joint_valid.mean() == pytest.approx(0.8, abs=0.06)


# -- errors --------------------------------------------------------------------------------

def test_missing_l2_is_named():
    model = finger_model('set1')
    del model['l2']
    with pytest.raises(SimConfigError, match=r'model\.l2: missing'):
        SimFinger.from_mapping(model)


def test_unknown_transmission_type_is_named():
    model = finger_model('set1', transmission={'type': 'gears', 'ratio': 2})
    with pytest.raises(SimConfigError, match=r"model\.transmission\.type: unknown .*'gears'"):
        simulate(Scenario('bad', model, {'shape': 'point'}, DistalStart(0.3, 0.3)))


def test_table_transmission_is_not_simulated():
    model = finger_model('set1', transmission={'type': 'table', 'theta2_samples': [0, 1],
                                               'R_samples': [-0.3, -0.2]})
    with pytest.raises(SimConfigError, match=r'model\.transmission\.type: .*not simulated'):
        SimFinger.from_mapping(model)


@pytest.mark.parametrize(('change', 'field'), [
    ({'transmission': {'type': 'linkage', 'a': 1, 'b': 1, 'psi': 1.57}},
     r'model\.transmission\.c: missing'),
    ({'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': -1.0}}, r'model\.transmission\.r2'),
    ({'l1': 'long'}, r'model\.l1: expected a number'),
    ({'theta2_min': 2.0}, r'model\.theta2_min: must be < theta2_max'),
    ({'friction': -0.1}, r'model\.friction: must be >= 0'),
    ({'transmission': {'type': 'linkage', 'a': 0.1, 'b': 0.1, 'c': 0.3, 'psi': 1.57}},
     r'model\.transmission: the four-bar .* does not close'),
])
def test_bad_mapping_fields_are_named(change, field):
    with pytest.raises(SimConfigError, match=field):
        SimFinger.from_mapping(finger_model('set1', **change))


def test_bad_contact_and_start_are_named():
    with pytest.raises(SimConfigError, match=r'contact\.shape'):
        SimObject.from_mapping({'shape': 'cube'})
    with pytest.raises(SimConfigError, match=r'contact\.radius'):
        SimObject.from_mapping({'shape': 'circle'})
    with pytest.raises(SimConfigError, match=r'start\.k2'):
        simulate(Scenario('bad', finger_model('set1'), {'shape': 'point'},
                          DistalStart(0.9, 0.3)))


def test_sampling_parameters_are_checked():
    scenario = CATALOGUE['set1_equilibrium']
    with pytest.raises(ValueError, match='rate'):
        simulate(scenario, rate=10000.0)
    with pytest.raises(ValueError, match='dropout'):
        simulate(scenario, dropout=1.0)
