"""Reading fingers from ROS 2 parameter files: the shipped configs, multi-finger files, errors."""

import math
from pathlib import Path
import re

from grasp_state_monitor.errors import FingerConfigError
from grasp_state_monitor.supervision.config_file import (
    finger_names,
    FingerConfig,
    load_finger_config,
    load_finger_configs,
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


def test_config_dir_has_the_table_1_sets():
    names = {p.name for p in CONFIGS}
    assert {'set1.yaml', 'set2.yaml', 'soft_gripper.yaml'} <= names


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: p.name)
def test_every_shipped_config_loads_as_written(path: Path):
    params = yaml.safe_load(path.read_text())['grasp_state_monitor']['ros__parameters']
    names = params.get('fingers', ['finger'])
    config = load_finger_config(path)
    assert isinstance(config, FingerConfig)
    assert config.name == names[0]
    assert config.path == str(path)
    section = params[names[0]]
    model = section['model']
    assert config.finger.l1 == pytest.approx(float(model['l1']))
    assert config.finger.l2 == pytest.approx(float(model['l2']))
    assert config.finger.theta2_min == pytest.approx(float(model.get('theta2_min', 0.0)))
    assert config.finger.theta2_max == pytest.approx(
        float(model.get('theta2_max', math.pi / 2)))
    assert config.finger.transmission.to_mapping()['type'] == model['transmission']['type']
    assert config.shape.kind == section.get('contact', {}).get('shape', 'point')
    assert config.raw['model'] == model
    assert finger_names(path) == names


def test_table_1_values():
    set1 = load_finger_config(CONFIG_DIR / 'set1.yaml')
    assert set1.finger.transmission.to_mapping()['a'] == 1.0
    assert set1.finger.R(0.0).item() == pytest.approx(-0.2861, abs=1e-4)  # DESIGN.md sect. 1
    set2 = load_finger_config(CONFIG_DIR / 'set2.yaml')
    assert set2.finger.R(0.0).item() == pytest.approx(-0.4873, abs=1e-4)
    soft = load_finger_config(CONFIG_DIR / 'soft_gripper.yaml')
    assert soft.finger.R(0.7).item() == pytest.approx(-1.0 / 3.0)
    example = load_finger_config(CONFIG_DIR / 'example_finger.yaml')
    assert example.shape.kind == 'circle'
    assert example.shape.radius == pytest.approx(0.02)
    assert example.finger.friction == pytest.approx(0.5)
    assert example.finger.spring.stiffness == pytest.approx(0.02)


def test_multi_finger_file(tmp_path: Path):
    soft = {'l1': 1.0, 'l2': 1.0, 'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}}
    path = write_params(tmp_path, {
        'fingers': ['left', 'right'],
        'left': {'model': SET1_MODEL, 'contact': {'shape': 'line', 'length': 0.1},
                 'joints': {'proximal': 'l1', 'distal': 'l2', 'actuator': ''}},
        'right': {'model': soft, 'contact': {'shape': 'circle', 'radius': 0.2}},
        'unrelated_parameter': 3,
    })
    assert finger_names(path) == ['left', 'right']
    left = load_finger_config(path)  # the first listed
    assert left.name == 'left'
    assert left.shape.kind == 'line' and left.shape.length == pytest.approx(0.1)
    assert left.raw['joints']['proximal'] == 'l1'
    right = load_finger_config(path, 'right')
    assert right.finger.R(0.0).item() == pytest.approx(-0.5)
    assert right.shape.radius == pytest.approx(0.2)
    every = load_finger_configs(path)
    assert list(every) == ['left', 'right']
    assert every['right'].finger == right.finger


def test_defaults_finger_list_and_point_contact(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL}})
    config = load_finger_config(path)
    assert config.name == 'finger'
    assert config.shape.kind == 'point'


@pytest.mark.parametrize('node', ['/**', 'my_monitor', '/robot/grasp_state_monitor'])
def test_any_single_node_key(tmp_path: Path, node: str):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL}}, node=node)
    assert load_finger_config(path).finger.l2 == pytest.approx(2.0 / 3.0)


def test_our_node_is_picked_among_several(tmp_path: Path):
    doc = {
        'other_node': {'ros__parameters': {'rate': 5}},
        'grasp_state_monitor': {'ros__parameters': {'finger': {'model': SET1_MODEL}}},
    }
    path = write(tmp_path, yaml.safe_dump(doc))
    assert load_finger_config(path).finger.l1 == 1.0


def test_exponent_numbers_are_floats_as_in_ros(tmp_path: Path):
    model = dict(SET1_MODEL, l1='1e0', friction='5e-1')
    text = yaml.safe_dump({'grasp_state_monitor': {'ros__parameters': {
        'finger': {'model': model, 'contact': {'shape': 'circle', 'radius': '2E-2'}}}}})
    path = write(tmp_path, text.replace("'", ''))  # unquote: the numbers as a user writes them
    config = load_finger_config(path)
    assert config.finger.l1 == 1.0
    assert config.finger.friction == 0.5
    assert config.shape.radius == pytest.approx(0.02)


# -- errors --------------------------------------------------------------------------------

def test_missing_file(tmp_path: Path):
    path = tmp_path / 'absent.yaml'
    with pytest.raises(FingerConfigError, match=f'^{re.escape(str(path))}: file not found$'):
        load_finger_config(path)


def test_directory_instead_of_file(tmp_path: Path):
    with pytest.raises(FingerConfigError, match=r'cannot read the file'):
        load_finger_config(tmp_path)


def test_yaml_syntax_error_names_the_line(tmp_path: Path):
    path = write(tmp_path, 'grasp_state_monitor:\n  ros__parameters:\n    fingers: [finger\n'
                 '    finger: {model: {}}\n', name='broken.yaml')
    with pytest.raises(FingerConfigError, match=r'broken\.yaml: YAML syntax error at line 4'):
        load_finger_config(path)


def test_not_a_parameter_file(tmp_path: Path):
    path = write(tmp_path, '- 1\n- 2\n', name='list.yaml')
    with pytest.raises(FingerConfigError, match=r'list\.yaml: not a ROS 2 parameter file'):
        load_finger_config(path)
    empty = write(tmp_path, '', name='empty.yaml')
    with pytest.raises(FingerConfigError, match=r'empty\.yaml: not a ROS 2 parameter file'):
        load_finger_config(empty)


def test_no_ros_parameters(tmp_path: Path):
    path = write(tmp_path, yaml.safe_dump({'grasp_state_monitor': {'finger': {}}}),
                 name='flat.yaml')
    with pytest.raises(FingerConfigError,
                       match=r"flat\.yaml: no ros__parameters under node 'grasp_state_monitor'"):
        load_finger_config(path)


def test_several_foreign_nodes(tmp_path: Path):
    doc = {'a': {'ros__parameters': {}}, 'b': {'ros__parameters': {}}}
    path = write(tmp_path, yaml.safe_dump(doc))
    with pytest.raises(FingerConfigError, match=r'several node sections \(a, b\)'):
        load_finger_config(path)


def test_unknown_finger_name(tmp_path: Path):
    path = write_params(tmp_path, {'fingers': ['left'], 'left': {'model': SET1_MODEL}})
    with pytest.raises(FingerConfigError,
                       match=r"fingers\.yaml: unknown finger 'thumb' \(the file declares: left\)"):
        load_finger_config(path, 'thumb')


def test_listed_finger_without_section(tmp_path: Path):
    path = write_params(tmp_path, {'fingers': ['left', 'right'], 'left': {'model': SET1_MODEL}})
    assert load_finger_config(path).name == 'left'
    with pytest.raises(FingerConfigError, match=r"finger 'right': no section 'right'"):
        load_finger_config(path, 'right')


def test_bad_finger_list(tmp_path: Path):
    path = write_params(tmp_path, {'fingers': 'finger', 'finger': {'model': SET1_MODEL}})
    with pytest.raises(FingerConfigError, match=r'fingers: must be a non-empty list'):
        load_finger_config(path)


def test_missing_model(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'contact': {'shape': 'point'}}})
    with pytest.raises(FingerConfigError,
                       match=r"fingers\.yaml: finger 'finger': model: required section is "
                             r'missing'):
        load_finger_config(path)


def test_model_not_a_mapping(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': [1, 2]}})
    with pytest.raises(FingerConfigError, match=r"finger 'finger': model: must be a mapping"):
        load_finger_config(path)


def test_model_error_is_prefixed_with_file_and_finger(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': dict(SET1_MODEL, l2=-1)}})
    message = f"{path}: finger 'finger': model.l2: must be > 0 (got -1)"
    with pytest.raises(FingerConfigError, match=f'^{re.escape(message)}$'):
        load_finger_config(path)


def test_nested_model_error(tmp_path: Path):
    model = dict(SET1_MODEL, spring={'stiffness': -1.0})
    path = write_params(tmp_path, {'finger': {'model': model}})
    with pytest.raises(FingerConfigError,
                       match=r"finger 'finger': model\.spring\.stiffness: must be >= 0"):
        load_finger_config(path)


def test_contact_error_is_prefixed(tmp_path: Path):
    path = write_params(tmp_path, {'finger': {'model': SET1_MODEL,
                                              'contact': {'shape': 'circle', 'radius': 0.0}}})
    with pytest.raises(FingerConfigError,
                       match=r"fingers\.yaml: finger 'finger': contact\.radius: must be a "
                             r'finite number > 0'):
        load_finger_config(path)


def test_error_is_a_value_error(tmp_path: Path):
    with pytest.raises(ValueError, match='file not found'):
        load_finger_config(tmp_path / 'absent.yaml')
