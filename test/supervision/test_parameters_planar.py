"""The parameter reader accepts planar fingers; errors name the field and the rule.

A crank or a gradient table, springs at either joint, input travel, stop, contact surfaces,
joint map.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

from grasp_state_monitor.core.model.planar import GradientTableTransmission, PlanarFinger
from grasp_state_monitor.supervision.parameters import (
    config_from_files,
    config_from_overrides,
    flatten_parameters,
    ParameterError,
)
import numpy as np
import pytest
import yaml

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'
PARAMS = yaml.safe_load(CONFIG.read_text())['grasp_state_monitor']['ros__parameters']
MODEL = PARAMS['right']['model']


def write_finger(tmp_path: Path, model: dict, **section: object) -> Path:
    params = {'fingers': ['right'], 'right': {'model': model, **section}}
    path = tmp_path / 'hand.yaml'
    path.write_text(yaml.safe_dump({'grasp_state_monitor': {'ros__parameters': params}}))
    return path


def test_the_2f85_file_gives_the_planar_finger_of_its_model_mapping() -> None:
    settings = config_from_files([CONFIG]).monitor.fingers[0]
    assert settings.name == 'right'
    assert settings.planar == PlanarFinger.from_mapping(MODEL)
    assert (settings.proximal_joint, settings.distal_joint, settings.actuator_joint) == (
        'right_spring_link_joint', 'right_follower_joint', 'right_driver_joint')
    assert (settings.proximal_topic, settings.distal_topic) == (
        'right/contact/proximal', 'right/contact/distal')
    # Its paper finger: the same lengths, distal range, friction and actuator.
    finger, planar = settings.finger, settings.planar
    assert (finger.l1, finger.l2, finger.friction) == (planar.l1, planar.l2, planar.friction)
    assert (finger.theta2_min, finger.theta2_max) == (planar.theta2_min, planar.theta2_max)
    assert finger.actuator == planar.actuator
    assert finger.R(0.0).item() == pytest.approx(
        planar.transmission_factor(0.5 * (planar.theta1_min + planar.theta1_max), 0.0).item())


def test_a_runtime_override_reaches_the_planar_finger() -> None:
    settings = config_from_files([CONFIG], {'right.model.friction': 0.0}).monitor.fingers[0]
    assert settings.planar.friction == 0.0 and settings.finger.friction == 0.0
    other = config_from_files([CONFIG], {'right.model.springs.proximal.stiffness': 0.1,
                                         'right.model.joint_map.input.sign': -1})
    planar = other.monitor.fingers[0].planar
    assert planar.proximal_spring.stiffness == 0.1 and planar.input_map.sign == -1


def test_limits_beyond_pi_mean_none(tmp_path: Path) -> None:
    model = copy.deepcopy(MODEL)
    del model['transmission']['stop_min']                 # the default, -2 pi
    model['transmission']['stop_max'] = 4.0
    planar = config_from_files([write_finger(tmp_path, model)]).monitor.fingers[0].planar
    tr = planar.transmission
    assert (tr.stop_min, tr.stop_max) == (-math.inf, math.inf)
    assert tr.input_max == pytest.approx(MODEL['transmission']['input_max'])
    # Without any limit the 2F-85's chain must assemble over the whole joint box: it does not.
    for key in ('input_min', 'input_max'):
        del model['transmission'][key]
    with pytest.raises(ParameterError, match=r'right\.model\.transmission: crank chain cannot '
                                             r'be assembled at theta1 = '):
        config_from_files([write_finger(tmp_path, model)])


def test_a_gradient_table_finger(tmp_path: Path) -> None:
    crank = PlanarFinger.from_mapping(MODEL)
    th1 = np.linspace(crank.theta1_min, crank.theta1_max, 5)
    th2 = np.linspace(crank.theta2_min, crank.theta2_max, 7)
    t1, t2 = np.meshgrid(th1, th2, indexing='ij')
    ga1, ga2 = crank.gradient(t1, t2)
    table = {'type': 'gradient_table', 'theta1_samples': th1.tolist(),
             'theta2_samples': th2.tolist(),
             'theta_a_samples': np.nan_to_num(crank.theta_a(t1, t2)).ravel().tolist(),
             'ga1_samples': np.nan_to_num(ga1, nan=1.5).ravel().tolist(),
             'ga2_samples': np.nan_to_num(ga2, nan=0.5).ravel().tolist()}
    model = {**MODEL, 'transmission': table}
    planar = config_from_files([write_finger(tmp_path, model)]).monitor.fingers[0].planar
    assert isinstance(planar.transmission, GradientTableTransmission)
    assert planar.gradient(th1[2], th2[3])[0].item() == pytest.approx(ga1[2, 3])


def test_a_paper_finger_ignores_the_planar_defaults() -> None:
    values = flatten_parameters({'finger': {'model': {
        'l1': 1.0, 'l2': 1.0, 'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}}}})
    settings = config_from_overrides(values).monitor.fingers[0]
    assert settings.planar is None and settings.finger.R(0.0).item() == -0.5


@pytest.mark.parametrize(('change', 'message'), [
    (('transmission', 'a', -0.01), 'right.model.transmission.a: must be > 0 (got -0.01)'),
    (('transmission', 'branch', 0), 'right.model.transmission.branch: must be -1 or 1'),
    (('surfaces', 'distal', {'offset': 0.0075, 'angle': 1.6}),
     'right.model.surfaces.distal.angle: must be <= 1.5708'),
    (('joint_map', 'input', {'sign': 2, 'offset': 0.0}),
     'right.model.joint_map.input.sign: must be <= 1 (got 2)'),
    (('springs', 'proximal', {'stiffness': -1.0, 'rest_angle': 0.0}),
     'right.model.springs.proximal.stiffness: must be >= 0 (got -1)'),
    (('theta1_min', None, 0.9), 'right.model.theta1_min: must be < theta1_max'),
    (('transmission', 'input_min', -3.0), 'right.model.transmission: no state of the joint '
                                          'ranges is reachable'),
    (('transmission', 'type', 'cranck'), 'right.model.transmission.type: must be one of'),
])
def test_a_broken_rule_names_the_file_the_field_and_the_rule(tmp_path: Path, change: tuple,
                                                             message: str) -> None:
    model = copy.deepcopy(MODEL)
    group, key, value = change
    if key is None:
        model[group] = value
    else:
        model[group][key] = value
    if key == 'input_min':
        model[group]['input_max'] = -2.9                  # a travel the chain never reaches
    path = write_finger(tmp_path, model)
    with pytest.raises(ParameterError) as info:
        config_from_files([path])
    assert str(info.value).startswith(f'{path}: {message}')


def test_a_crank_needs_its_pivot(tmp_path: Path) -> None:
    model = copy.deepcopy(MODEL)
    del model['transmission']['pivot_y']
    path = write_finger(tmp_path, model)
    with pytest.raises(ParameterError, match=r'right\.model\.transmission\.pivot_y: missing: '
                                             r'a crank transmission needs it'):
        config_from_files([path])


def test_a_planar_finger_takes_no_line_contact(tmp_path: Path) -> None:
    path = write_finger(tmp_path, MODEL, contact={'shape': 'line', 'length': 0.01})
    rule = r'right\.contact\.shape: a planar finger .* takes .point. or .circle.'
    with pytest.raises(ParameterError, match=rule):
        config_from_files([path])


def test_a_distal_surface_that_starts_past_the_tip_is_refused() -> None:
    with pytest.raises(ParameterError, match=r'right\.model\.surfaces\.distal\.start: must be '
                                             r'< l2 = 0\.04452 \(got 0\.05\)'):
        config_from_files(['config/robotiq_2f85.yaml'],
                          {'right.model.surfaces.distal.start': 0.05})
