"""Reading ROS 2 parameter files: the shipped configs, multi-finger files, sections, errors.

One reader (:func:`parameters.config_from_files`) serves the node, the replay, the demo and
``grasp-state-plane``; test/ros/test_parameter_verdicts.py checks that they all agree.
"""

import math
from pathlib import Path
import re

from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.parameters import (
    config_from_files,
    NodeConfig,
    ParameterError,
    read_parameters_file,
)
import pytest
import yaml

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'config'
CONFIGS = sorted(CONFIG_DIR.glob('*.yaml'))

SET1_MODEL = {
    'l1': 1.0, 'l2': 0.6666666666666666,
    'transmission': {'type': 'linkage', 'a': 1.0, 'b': 1.0, 'c': 0.3333333333333333,
                     'psi': 1.5707963267948966},
    'theta2_min': 0.0, 'theta2_max': 1.5707963267948966,
}


def write(tmp_path: Path, text: str, name: str = 'fingers.yaml') -> Path:
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return path


def write_params(tmp_path: Path, params: dict, node: str = 'grasp_state_monitor') -> Path:
    return write(tmp_path, yaml.safe_dump({node: {'ros__parameters': params}}))


def first(path: Path, **kwargs):
    return config_from_files([path], **kwargs).monitor.fingers[0]


def test_config_dir_has_the_table_1_sets():
    names = {p.name for p in CONFIGS}
    assert {'set1.yaml', 'set2.yaml', 'soft_gripper.yaml'} <= names


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: p.name)
def test_every_shipped_config_loads_as_written(path: Path):
    params = yaml.safe_load(path.read_text())['grasp_state_monitor']['ros__parameters']
    names = params.get('fingers', ['finger'])
    config = config_from_files([path])
    assert isinstance(config, NodeConfig)
    assert config.fingers == names
    settings = config.monitor.fingers[0]
    assert settings.name == names[0]
    section = params[names[0]]
    model = section['model']
    assert settings.finger.l1 == pytest.approx(float(model['l1']))
    assert settings.finger.l2 == pytest.approx(float(model['l2']))
    assert settings.finger.theta2_min == pytest.approx(float(model.get('theta2_min', 0.0)))
    assert settings.finger.theta2_max == pytest.approx(
        float(model.get('theta2_max', math.pi / 2)))
    described = settings.planar if settings.planar is not None else settings.finger
    assert described.transmission.to_mapping()['type'] == model['transmission']['type']
    assert settings.shape.kind == section.get('contact', {}).get('shape', 'point')
    flat = parameters.flatten_parameters(model, f'{names[0]}.model.')
    assert {k: config.values[k] for k in flat} == pytest.approx(flat)


def test_table_1_values():
    set1 = first(CONFIG_DIR / 'set1.yaml')
    assert set1.finger.transmission.to_mapping()['a'] == 1.0
    assert set1.finger.R(0.0).item() == pytest.approx(-0.2861, abs=1e-4)  # DESIGN.md sect. 1
    set2 = first(CONFIG_DIR / 'set2.yaml')
    assert set2.finger.R(0.0).item() == pytest.approx(-0.4873, abs=1e-4)
    soft = first(CONFIG_DIR / 'soft_gripper.yaml')
    assert soft.finger.R(0.7).item() == pytest.approx(-1.0 / 3.0)
    example = first(CONFIG_DIR / 'example_finger.yaml')
    assert example.shape.kind == 'circle'
    assert example.shape.radius == pytest.approx(0.02)
    assert example.finger.friction == pytest.approx(0.5)
    assert example.finger.spring.stiffness == pytest.approx(0.02)


def test_multi_finger_file(tmp_path: Path):
    soft = {'l1': 1.0, 'l2': 1.0, 'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}}
    fingers = {
        'fingers': ['left', 'right'],
        'left': {'model': SET1_MODEL, 'contact': {'shape': 'line', 'length': 0.1},
                 'joints': {'proximal': 'l1', 'distal': 'l2', 'actuator': ''}},
        'right': {'model': soft, 'contact': {'shape': 'circle', 'radius': 0.2}},
    }
    config = config_from_files([write_params(tmp_path, fingers)])
    assert config.fingers == ['left', 'right']
    left, right = config.monitor.fingers
    assert left.name == 'left'
    assert left.shape.kind == 'line' and left.shape.length == pytest.approx(0.1)
    assert left.proximal_joint == 'l1'
    assert right.finger.R(0.0).item() == pytest.approx(-0.5)
    assert right.shape.radius == pytest.approx(0.2)
    assert right.proximal_joint == 'right_joint_1'
    # A parameter the node does not have is refused, not ignored.
    path = write_params(tmp_path, {**fingers, 'unrelated_parameter': 3})
    with pytest.raises(ParameterError, match=r'fingers\.yaml: unrelated_parameter: unknown'):
        config_from_files([path])


def test_defaults_finger_list_and_point_contact(tmp_path: Path):
    settings = first(write_params(tmp_path, {'finger': {'model': SET1_MODEL}}))
    assert settings.name == 'finger'
    assert settings.shape.kind == 'point'


@pytest.mark.parametrize('node', ['/**', 'grasp_state_monitor', '/grasp_state_monitor',
                                  '/**/grasp_state_monitor', '/*'])
def test_sections_that_apply_to_the_node(tmp_path: Path, node: str):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL}}, node=node)
    assert first(path).finger.l2 == pytest.approx(2.0 / 3.0)


def test_namespaced_section_applies_in_its_namespace_only(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL}},
                        node='/robot/grasp_state_monitor')
    assert first(path, namespace='/robot').finger.l1 == 1.0
    with pytest.raises(ParameterError, match="no section for node 'grasp_state_monitor'"):
        config_from_files([path])
    renamed = write_params(tmp_path, {'finger': {'model': SET1_MODEL}}, node='my_monitor')
    assert first(renamed, node_name='my_monitor').finger.l1 == 1.0


def test_our_node_is_picked_among_several(tmp_path: Path):
    doc = {
        'other_node': {'ros__parameters': {'rate': 5}},
        'grasp_state_monitor': {'ros__parameters': {'finger': {'model': SET1_MODEL}}},
    }
    path = write(tmp_path, yaml.safe_dump(doc))
    assert first(path).finger.l1 == 1.0


def test_sections_and_files_apply_in_order(tmp_path: Path):
    doc = {
        'grasp_state_monitor': {'ros__parameters': {'finger': {'model': SET1_MODEL},
                                                    'joint_timeout': 2.0}},
        '/**': {'ros__parameters': {'joint_timeout': 1.0, 'contact_timeout': 0.5}},
    }
    path = write(tmp_path, yaml.safe_dump(doc, sort_keys=False))
    config = config_from_files([path])
    assert config.values['joint_timeout'] == 1.0  # the later section wins, as in rclpy
    later = write(tmp_path, yaml.safe_dump({'/**': {'ros__parameters': {'contact_timeout': 0.1}}}),
                  name='later.yaml')
    both = config_from_files([path, later], {'joint_timeout': 3.0})
    assert both.values['contact_timeout'] == 0.1
    assert both.values['joint_timeout'] == 3.0


def test_exponent_numbers_are_floats_as_in_ros(tmp_path: Path):
    model = dict(SET1_MODEL, l1='1e0', friction='5e-1')
    text = yaml.safe_dump({'grasp_state_monitor': {'ros__parameters': {
        'finger': {'model': model, 'contact': {'shape': 'circle', 'radius': '2E-2'}}}}})
    path = write(tmp_path, text.replace("'", ''))  # unquote: the numbers as a user writes them
    settings = first(path)
    assert settings.finger.l1 == 1.0
    assert settings.finger.friction == 0.5
    assert settings.shape.radius == pytest.approx(0.02)


# -- required parameters -------------------------------------------------------------------

@pytest.mark.parametrize(('drop', 'missing'), [
    ('l1', 'finger.model.l1'),
    ('l2', 'finger.model.l2'),
    ('transmission', 'finger.model.transmission.type'),
])
def test_a_file_must_describe_the_finger(tmp_path: Path, drop: str, missing: str):
    model = {k: v for k, v in SET1_MODEL.items() if k != drop}
    path = write_params(tmp_path, {'finger': {'model': model}})
    message = f'{path}: {missing}: missing: a parameter file must give it'
    with pytest.raises(ParameterError, match=f'^{re.escape(message)}$') as info:
        config_from_files([path])
    assert (info.value.name, info.value.path) == (missing, str(path))


@pytest.mark.parametrize(('transmission', 'missing'), [
    ({'type': 'linkage', 'a': 1.0, 'b': 1.0, 'psi': 1.5}, 'transmission.c'),
    ({'type': 'tendon', 'r1': 1.0}, 'transmission.r2'),
    ({'type': 'table', 'theta2_samples': [0.0, 1.6]}, 'transmission.R_samples'),
])
def test_a_file_must_give_the_fields_of_its_transmission(tmp_path: Path, transmission: dict,
                                                         missing: str):
    path = write_params(tmp_path, {'finger': {'model': dict(SET1_MODEL,
                                                            transmission=transmission)}})
    kind = transmission['type']
    with pytest.raises(ParameterError,
                       match=rf'finger\.model\.{missing}: missing: a {kind} transmission'):
        config_from_files([path])


def test_without_a_file_the_defaults_apply():
    config = config_from_files([])
    assert config.monitor.fingers[0].finger.l1 == 0.05
    assert config == parameters.config_from_overrides({})


def test_required_fields_may_come_from_another_file_or_an_override(tmp_path: Path):
    model = {k: v for k, v in SET1_MODEL.items() if k != 'l2'}
    path = write_params(tmp_path, {'finger': {'model': model}})
    assert first(path.rename(tmp_path / 'a.yaml').resolve(),
                 overrides={'finger.model.l2': 0.5}).finger.l2 == 0.5


def test_table_says_what_a_file_must_give():
    rows = {row[0]: row for row in parameters.table_rows()}
    assert rows['<finger>.model.l1'][3] == '> 0 and <= 1e+06; required in a parameter file'
    assert rows['<finger>.model.transmission.type'][3] == (
        'one of: linkage, tendon, table, crank, gradient_table; required in a parameter file')
    assert rows['<finger>.model.transmission.r1'][3] == (
        '> 0; required in a parameter file when model.transmission.type = tendon')
    assert rows['<finger>.model.transmission.a'][3] == (
        '> 0; required in a parameter file when model.transmission.type = linkage or crank')
    assert 'required' not in rows['<finger>.model.friction'][3]


# -- errors --------------------------------------------------------------------------------

def test_missing_file(tmp_path: Path):
    path = tmp_path / 'absent.yaml'
    message = f'{path}: file not found (cannot read the parameter file)'
    with pytest.raises(ParameterError, match=f'^{re.escape(message)}$'):
        config_from_files([path])


def test_directory_instead_of_file(tmp_path: Path):
    with pytest.raises(ParameterError, match=r'cannot read the parameter file \(Is a direct'):
        config_from_files([tmp_path])


def test_binary_file(tmp_path: Path):
    path = tmp_path / 'binary.yaml'
    path.write_bytes(b'\x7fELF\x02\x01\x01\x00' + bytes(range(128, 256)))
    with pytest.raises(ParameterError, match=r'binary\.yaml: cannot read the parameter file '
                                             r'\(not UTF-8 text: byte 8 is 0x80\)'):
        config_from_files([path])


def test_yaml_syntax_error_names_the_line(tmp_path: Path):
    path = write(tmp_path, 'grasp_state_monitor:\n  ros__parameters:\n    fingers: [finger\n'
                 '    finger: {model: {}}\n', name='broken.yaml')
    with pytest.raises(ParameterError, match=r'broken\.yaml: YAML syntax error at line 4'):
        config_from_files([path])


def test_a_key_given_twice_is_an_error_not_the_last_one_silently(tmp_path: Path):
    path = write(tmp_path, 'grasp_state_monitor:\n  ros__parameters:\n    finger:\n'
                 '      model: {l1: 1.0, l1: -5.0}\n', name='twice.yaml')
    with pytest.raises(ParameterError, match=r'twice\.yaml: YAML error at line 4, column 24: '
                                             r"key 'l1' is given twice in one mapping"):
        config_from_files([path])


def test_a_section_of_a_finger_not_in_fingers_says_so():
    with pytest.raises(ParameterError, match=r"finger\.model\.l1: finger 'finger' is not in "
                                             r'fingers \(left\): add it there'):
        config_from_files(['config/set2.yaml'], {'fingers': ['left']})


def test_not_a_parameter_file(tmp_path: Path):
    path = write(tmp_path, '- 1\n- 2\n', name='list.yaml')
    with pytest.raises(ParameterError, match=r'list\.yaml: not a ROS 2 parameter file'):
        config_from_files([path])
    empty = write(tmp_path, '', name='empty.yaml')
    with pytest.raises(ParameterError, match=r'empty\.yaml: not a ROS 2 parameter file'):
        config_from_files([empty])


def test_no_ros_parameters(tmp_path: Path):
    path = write(tmp_path, yaml.safe_dump({'grasp_state_monitor': {'finger': {}}}),
                 name='flat.yaml')
    with pytest.raises(ParameterError,
                       match=r"flat\.yaml: no ros__parameters under node 'grasp_state_monitor'"):
        config_from_files([path])


@pytest.mark.parametrize(('value', 'got'), [(42, 'int 42'), ([1, 2], 'list [1, 2]'),
                                            (None, 'nothing')])
def test_ros_parameters_not_a_mapping(tmp_path: Path, value: object, got: str):
    path = write(tmp_path, yaml.safe_dump({'grasp_state_monitor': {'ros__parameters': value}}))
    message = (f'{path}: grasp_state_monitor.ros__parameters: must be a mapping of parameter '
               f'names to values (got {got})')
    with pytest.raises(ParameterError, match=f'^{re.escape(message)}$'):
        config_from_files([path])


def test_several_foreign_nodes(tmp_path: Path):
    doc = {'a': {'ros__parameters': {}}, 'b': {'ros__parameters': {}}}
    path = write(tmp_path, yaml.safe_dump(doc))
    with pytest.raises(ParameterError, match=r"no section for node 'grasp_state_monitor' or "
                                             r"'/\*\*' \(the file has: a, b\)"):
        config_from_files([path])


def test_listed_finger_without_section(tmp_path: Path):
    path = write_params(tmp_path, {'fingers': ['left', 'right'], 'left': {'model': SET1_MODEL}})
    with pytest.raises(ParameterError, match=r'right\.model\.l1: missing'):
        config_from_files([path])


def test_bad_finger_list(tmp_path: Path):
    path = write_params(tmp_path, {'fingers': 'finger', 'finger': {'model': SET1_MODEL}})
    with pytest.raises(ParameterError, match=r"fingers: must be a list \(got 'finger'\)"):
        config_from_files([path])


def test_missing_model(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'contact': {'shape': 'point'}}})
    with pytest.raises(ParameterError,
                       match=r'fingers\.yaml: finger\.model\.l1: missing: a parameter file'):
        config_from_files([path])


def test_model_not_a_mapping(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': [1, 2]}})
    with pytest.raises(ParameterError, match=r'finger\.model: unknown parameter'):
        config_from_files([path])


def test_model_error_is_prefixed_with_file_and_parameter(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': dict(SET1_MODEL, l2=-1)}})
    message = f'{path}: finger.model.l2: must be > 0 (got -1)'
    with pytest.raises(ParameterError, match=f'^{re.escape(message)}$'):
        config_from_files([path])


def test_nested_model_error(tmp_path: Path):
    model = dict(SET1_MODEL, spring={'stiffness': -1.0})
    path = write_params(tmp_path, {'finger': {'model': model}})
    with pytest.raises(ParameterError, match=r'finger\.model\.spring\.stiffness: must be >= 0'):
        config_from_files([path])


def test_contact_error_is_prefixed(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL,
                                              'contact': {'shape': 'circle', 'radius': 0.0}}})
    with pytest.raises(ParameterError,
                       match=r'fingers\.yaml: finger\.contact\.radius: must be a finite number '
                             r'> 0'):
        config_from_files([path])


def test_error_of_the_file_that_gave_the_value(tmp_path: Path):
    good = write_params(tmp_path, {'finger': {'model': SET1_MODEL}}).rename(tmp_path / 'a.yaml')
    bad = write_params(tmp_path, {'joint_timeout': -1.0}, node='/**')
    with pytest.raises(ParameterError, match=f'^{re.escape(str(bad))}: joint_timeout: must'):
        config_from_files([good, bad])


def test_error_of_an_override_names_no_file(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL}})
    with pytest.raises(ParameterError, match=r'^finger\.model\.l2: must be > 0') as info:
        config_from_files([path], {'finger.model.l2': -1.0})
    assert info.value.path == ''


def test_error_is_a_value_error(tmp_path: Path):
    with pytest.raises(ValueError, match='file not found'):
        config_from_files([tmp_path / 'absent.yaml'])
    with pytest.raises(GraspStateError, match='file not found'):
        read_parameters_file(tmp_path / 'absent.yaml')
