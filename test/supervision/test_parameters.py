"""ROS-free tests of the parameter table and its validation rules."""

from __future__ import annotations

import math
from pathlib import Path

from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.parameters import (
    check_value,
    config_from_files,
    config_from_overrides,
    ParameterError,
    ParamSpec,
    resolve_values,
)
import pytest
import yaml

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def set1() -> dict[str, object]:
    return parameters.read_parameters_file(CONFIG / 'set1.yaml')


def _robotiq_model() -> dict:
    path = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'
    params = yaml.safe_load(path.read_text())['grasp_state_monitor']['ros__parameters']
    return params['right']['model']


def _flat_keys(mapping: dict, prefix: str = '') -> set[str]:
    keys = set()
    for key, value in mapping.items():
        if isinstance(value, dict):
            keys |= _flat_keys(value, f'{prefix}{key}.')
        else:
            keys.add(f'{prefix}{key}')
    return keys


def test_table_describes_every_parameter_with_ranges() -> None:
    table = parameters.parameter_table(['finger'])
    names = [spec.name for spec in table]
    assert len(names) == len(set(names))
    for spec in table:
        assert spec.description, spec.name
        if spec.param_type in ('double', 'integer'):
            assert spec.minimum is not None and spec.maximum is not None, spec.name
    node_level = {'fingers', 'joint_states_topic', 'contact_timeout', 'joint_timeout',
                  'diagnostics_rate', 'outcome_rate', 'image_rate', 'image_size',
                  'plane.k2_steps', 'plane.theta2_steps', 'plane.cache_dir', 'rest_travel',
                  'frontier_margin', 'recommendation_period'}
    assert node_level <= set(names)
    defaults = {spec.name: spec.default for spec in table}
    assert defaults['fingers'] == ['finger']
    assert defaults['contact_timeout'] == 0.25 and defaults['joint_timeout'] == 0.5
    assert defaults['diagnostics_rate'] == 5.0 and defaults['image_size'] == 320
    assert defaults['plane.k2_steps'] == 200 and defaults['frontier_margin'] == 2
    assert defaults['finger.joints.proximal'] == 'finger_joint_1'
    assert defaults['finger.frames.distal'] == 'finger_distal_link'
    assert defaults['finger.joints.actuator'] == ''


def test_every_field_of_the_finger_mapping_is_a_parameter() -> None:
    values = resolve_values({})
    finger = config_from_overrides(values).monitor.fingers[0].finger
    model_names = {n[len('finger.model.'):] for n in values if n.startswith('finger.model.')}
    fields = _flat_keys(finger.to_mapping())
    fields |= {'transmission.' + k for k in ('r1', 'r2', 'theta2_samples', 'R_samples')}
    # A planar finger's fields: a crank's and a gradient table's, springs, surfaces, joint map.
    planar = PlanarFinger.from_mapping(_robotiq_model())
    fields |= _flat_keys(planar.to_mapping()) - {'spring'}
    fields |= {'surfaces.proximal.start'}   # written only where the surface does not start at 0
    fields |= {'transmission.' + k for k in ('theta1_samples', 'theta_a_samples',
                                             'ga1_samples', 'ga2_samples')}
    assert fields == model_names
    for which in ('radius', 'length', 'shape'):
        assert f'finger.contact.{which}' in values


def test_other_fingers_get_their_own_default_names() -> None:
    values = resolve_values({'fingers': ['index', 'thumb']})
    assert values['index.joints.proximal'] == 'index_joint_1'
    assert values['thumb.joints.distal'] == 'thumb_joint_2'
    assert values['thumb.frames.proximal'] == 'thumb_proximal_link'
    assert values['index.topics.distal'] == 'index/contact/distal'
    config = config_from_overrides(values)
    assert config.fingers == ['index', 'thumb']


@pytest.mark.parametrize('name', ['set1', 'set2', 'soft_gripper', 'example_finger'])
def test_config_files_build_the_finger_the_file_describes(name: str) -> None:
    path = CONFIG / f'{name}.yaml'
    config = config_from_overrides(parameters.read_parameters_file(path))
    settings = config.monitor.fingers[0]
    section = yaml.safe_load(path.read_text())['grasp_state_monitor']['ros__parameters']
    expected = Finger.from_mapping(section['finger']['model'])
    assert settings.finger.digest() == expected.digest()
    assert settings.shape == ContactShape.from_mapping(section['finger'].get('contact', {}))
    assert parameters.config_from_files([path]) == config


def test_defaults_from_other_parameters() -> None:
    values = resolve_values({'finger.model.spring.stiffness': 0.02,
                             'finger.model.actuator.torque': 0.4})
    assert values['finger.model.spring.stiffness_min'] == 0.02
    assert values['finger.model.spring.stiffness_max'] == 0.02
    assert values['finger.model.actuator.torque_max'] == 0.4
    spring = config_from_overrides(values).monitor.fingers[0].finger.spring
    assert (spring.stiffness_min, spring.stiffness_max) == (0.02, 0.02)


def test_integers_are_accepted_for_doubles() -> None:
    values = resolve_values({'finger.model.l1': 1, 'finger.model.transmission.R_samples': [0, 1]})
    assert values['finger.model.l1'] == 1.0 and isinstance(values['finger.model.l1'], float)
    assert values['finger.model.transmission.R_samples'] == [0.0, 1.0]


@pytest.mark.parametrize(('overrides', 'message'), [
    ({'finger.model.l2': -1.0}, 'finger.model.l2: must be > 0 (got -1)'),
    ({'finger.model.l2': 0.0}, 'finger.model.l2: must be > 0 (got 0)'),
    ({'finger.model.l1': 'long'}, "finger.model.l1: must be a number (got 'long')"),
    ({'finger.model.l1': math.nan}, 'finger.model.l1: must be finite'),
    ({'finger.model.transmission.type': 'gears'},
     'finger.model.transmission.type: must be one of linkage, tendon, table'),
    ({'contact_timeout': 0.0}, 'contact_timeout: must be >= 0.001 (got 0)'),
    ({'contact_timeout': 1e-300}, 'contact_timeout: must be >= 0.001 (got 1e-300)'),
    ({'finger.model.l2': 1e200}, 'finger.model.l2: must be <= 1e+06 (got 1e+200)'),
    ({'finger.model.friction': 50.0}, 'finger.model.friction: must be <= 10 (got 50)'),
    ({'finger.model.spring.stiffness': 1e308},   # it leaked numpy's overflow warnings
     'finger.model.spring.stiffness: must be <= 1e+06 (got 1e+308)'),
    ({'finger.motion.joint_damping': 1e308},
     'finger.motion.joint_damping: must be <= 1e+06 (got 1e+308)'),
    ({'finger.tactile.force_scale': 1e308}, 'finger.tactile.force_scale: must be <= 10'),
    ({'finger.tactile.interpolation_sigma': 0.0},   # it weighs the pad's location
     'finger.tactile.interpolation_sigma: must be > 0 (got 0)'),
    ({'image_size': 8}, 'image_size: must be >= 16 (got 8)'),
    ({'image_size': 4096}, 'image_size: must be <= 1024 (got 4096)'),
    ({'image_size': 320.0}, 'image_size: must be an integer (got 320.0)'),
    ({'frontier_margin': True}, 'frontier_margin: must be an integer (got True)'),
    ({'finger.model.theta2_max': 4.0}, 'finger.model.theta2_max: must be <= 3.14159'),
    ({'finger.model.spring.rest_angle_adjustable': 1},
     'finger.model.spring.rest_angle_adjustable: must be true or false (got 1)'),
    ({'finger.model.transmission.theta2_samples': [0.0, 'x']},
     "finger.model.transmission.theta2_samples[1]: must be a finite number (got 'x')"),
    ({'finger.model.transmission.R_samples': []},
     'finger.model.transmission.R_samples: must be a non-empty list'),
    ({'contact_timout': 0.3}, 'contact_timout: unknown parameter (did you mean contact_timeout?)'),
    ({'finger.model.l3': 0.3}, 'finger.model.l3: unknown parameter'),
    ({'fingers': []}, 'fingers: must name at least one finger'),
    ({'fingers': ['a', 'a']}, "fingers: finger name 'a' appears twice"),
    ({'fingers': ['1st']}, "fingers: finger name '1st' must start with a letter"),
    ({'fingers': ['plane']}, "fingers: finger name 'plane' is reserved"),
    ({'fingers': 'finger'}, "fingers: must be a list (got 'finger')"),
])
def test_resolve_rejects_with_the_parameter_and_the_rule(overrides: dict,
                                                         message: str) -> None:
    with pytest.raises(ParameterError) as info:
        config_from_overrides({**set1(), **overrides})
    assert str(info.value).startswith(message)
    assert info.value.name == message.split(':')[0]


@pytest.mark.parametrize(('overrides', 'message'), [
    ({'finger.model.transmission.a': 0.1},
     'finger.model.transmission: linkage cannot be assembled at theta2 = '),
    ({'finger.model.theta2_min': 1.0, 'finger.model.theta2_max': 0.5},
     'finger.model.theta2_min: must be < theta2_max'),
    ({'finger.model.spring.stiffness': 0.3, 'finger.model.spring.stiffness_max': 0.1},
     'finger.model.spring.stiffness: must lie within [stiffness_min, stiffness_max] '
     '(got 0.3 outside [0.3, 0.1])'),
    ({'finger.model.actuator.torque': 3.0},
     'finger.model.actuator.torque: must lie within [torque_min, torque_max]'),
    ({'finger.model.transmission.type': 'table',
      'finger.model.transmission.theta2_samples': [0.0, 1.0],
      'finger.model.transmission.R_samples': [-0.3, -0.3]},
     'finger.model.transmission.theta2_samples: must cover the joint range'),
    ({'finger.contact.shape': 'circle'},
     'finger.contact.radius: must be a finite number > 0 for a circle contact (got 0.0)'),
    ({'finger.joints.distal': 'finger_joint_1'}, 'finger.joints.distal: must differ'),
    ({'finger.joints.proximal': ''}, 'finger.joints.proximal: must name a joint'),
    ({'finger.joints.actuator': 'finger_joint_2'}, 'finger.joints.actuator: must differ'),
    ({'finger.topics.distal': 'finger/contact/proximal'},
     "finger.topics.distal: topic 'finger/contact/proximal' is already used by "
     'finger.topics.proximal'),
])
def test_build_rejects_finger_rules_with_the_parameter(overrides: dict, message: str) -> None:
    with pytest.raises(ParameterError) as info:
        config_from_overrides({**set1(), **overrides})
    assert str(info.value).startswith(message)


def test_joints_cannot_be_shared_between_fingers() -> None:
    with pytest.raises(ParameterError, match=r"thumb\.joints\.proximal: joint 'j' is already "
                                             r'used by index\.joints\.proximal'):
        config_from_overrides({'fingers': ['index', 'thumb'], 'index.joints.proximal': 'j',
                               'thumb.joints.proximal': 'j'})


def test_settings_and_node_values() -> None:
    config = config_from_overrides({
        **set1(), 'finger.contact.shape': 'circle', 'finger.contact.radius': 0.1,
        'finger.joints.actuator': 'motor', 'finger.frames.distal': '', 'joint_timeout': 0.8,
        'plane.k2_steps': 80, 'image_rate': 0.0, 'use_sim_time': True,
        'qos_overrides./joint_states.subscription.depth': 5})
    settings = config.monitor.fingers[0]
    assert settings.shape == ContactShape.circle(0.1)
    assert settings.actuator_joint == 'motor' and settings.distal_frame == ''
    assert settings.proximal_topic == 'finger/contact/proximal'
    assert config.monitor.monitor.joint_timeout == 0.8
    assert config.monitor.plane.k2_steps == 80 and config.monitor.plane.theta2_steps == 200
    assert config.image_rate == 0.0 and config.joint_states_topic == 'joint_states'
    assert settings.finger == Finger.from_mapping(
        config_from_files([CONFIG / 'set1.yaml']).monitor.fingers[0].finger.to_mapping())
    assert 'use_sim_time' not in config.values


def test_check_value_and_constraints_text() -> None:
    spec = ParamSpec('x', 'double', 1.0, 'A length (m)', 0.0, 2.0, exclusive_min=True)
    assert check_value(spec, 2) == 2.0
    assert spec.constraints == '> 0 and <= 2'
    with pytest.raises(ParameterError, match=r'x: must be <= 2 \(got 2.5\)'):
        check_value(spec, 2.5)
    shape = next(s for s in parameters.finger_specs('f') if s.name == 'f.contact.shape')
    assert shape.constraints == 'one of: point, circle, line'
    with pytest.raises(ValueError, match='unknown parameter type'):
        ParamSpec('y', 'float', 1.0, 'bad')


def test_table_rows_for_docs() -> None:
    rows = {row[0]: row for row in parameters.table_rows()}
    assert rows['<finger>.model.spring.stiffness_max'][2] == '= model.spring.stiffness'
    assert rows['<finger>.joints.proximal'][2] == "'<finger>_joint_1'"
    assert rows['fingers'][3] == 'read-only (set at start-up)'
    assert rows['contact_timeout'][3] == '>= 0.001 and <= 3600'


def test_read_parameters_file(tmp_path: Path) -> None:
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    joint_timeout: 1e-1\n'
                    'grasp_state_monitor:\n  ros__parameters:\n'
                    '    finger:\n      model: {l1: 2, transmission: {type: tendon}}\n')
    values = parameters.read_parameters_file(path)
    assert values == {'joint_timeout': 0.1, 'finger.model.l1': 2,
                      'finger.model.transmission.type': 'tendon'}
    with pytest.raises(ParameterError, match="no section for node 'grasp_state_monitor'"):
        bad = tmp_path / 'other.yaml'
        bad.write_text('other_node:\n  ros__parameters: {x: 1}\n')
        parameters.read_parameters_file(bad)
    with pytest.raises(ParameterError, match=r'missing\.yaml: file not found'):
        parameters.read_parameters_file(tmp_path / 'missing.yaml')
    with pytest.raises(ParameterError, match='cannot read the parameter file'):
        parameters.read_parameters_file(tmp_path)
