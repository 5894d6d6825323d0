"""Validation of finger descriptions and contact shapes: every rule, its error and message."""

import copy
import math
import re

from core_fixtures import FINGER_FILES, flat, load_finger, model_mapping
from grasp_state_monitor.core.model.contact import ContactShape, MAX_SIZE_OVER_L2
from grasp_state_monitor.core.model.finger import Finger, MIN_JOINT_RANGE
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.errors import FingerConfigError, GraspStateError
import numpy as np
import pytest
import yaml


def _full():
    """Return a description with every optional field given, all inside their ranges."""
    return {
        'l1': 0.05, 'l2': 0.035,
        'transmission': {'type': 'linkage', 'a': 0.05, 'b': 0.05, 'c': 0.0167,
                         'psi': math.pi / 2},
        'spring': {'stiffness': 0.02, 'rest_angle': 0.1, 'stiffness_min': 0.01,
                   'stiffness_max': 0.1, 'rest_angle_adjustable': True,
                   'rest_angle_min': -0.2, 'rest_angle_max': 0.3},
        'friction': 0.5, 'theta2_min': 0.0, 'theta2_max': 1.5,
        'actuator': {'torque': 0.3, 'torque_min': 0.05, 'torque_max': 0.6},
    }


def _tendon():
    return {'l1': 1.0, 'l2': 1.0, 'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}}


def _table():
    return {'l1': 1.0, 'l2': 0.7, 'theta2_min': 0.0, 'theta2_max': 1.0,
            'transmission': {'type': 'table', 'theta2_samples': [0.0, 0.5, 1.0],
                             'R_samples': [-0.2, -0.3, -0.25]}}


def _set(mapping, path, value):
    """Return a copy of ``mapping`` with the dotted ``path`` set to ``value`` (or removed)."""
    mapping = copy.deepcopy(mapping)
    *parents, last = path.split('.')
    node = mapping
    for key in parents:
        node = node[key]
    if value is _REMOVE:
        del node[last]
    else:
        node[last] = value
    return mapping


_REMOVE = object()


def _expect(mapping, message):
    with pytest.raises(FingerConfigError, match=message) as info:
        Finger.from_mapping(mapping)
    assert isinstance(info.value, ValueError) and isinstance(info.value, GraspStateError)
    return str(info.value)


def test_shipped_files_are_valid():
    """The four config files build, with the values they state."""
    for name in FINGER_FILES:
        finger = load_finger(name)
        model = model_mapping(name)
        assert finger.l1 == model['l1'] and finger.l2 == model['l2']
        assert finger.transmission.kind == model['transmission']['type']
    assert load_finger('example_finger').friction == 0.5
    assert load_finger('example_finger').spring.stiffness == 0.02


@pytest.mark.parametrize('base, path', [
    (_full, 'l1'), (_full, 'l2'), (_full, 'transmission'), (_full, 'transmission.type'),
    (_full, 'transmission.a'), (_full, 'transmission.b'), (_full, 'transmission.c'),
    (_full, 'transmission.psi'), (_tendon, 'transmission.r1'), (_tendon, 'transmission.r2'),
    (_table, 'transmission.theta2_samples'), (_table, 'transmission.R_samples'),
])
def test_required_field_missing(base, path):
    _expect(_set(base(), path, _REMOVE), f'^{re.escape(path)}: required field is missing$')


_NUMBERS = ['l1', 'l2', 'friction', 'theta2_min', 'theta2_max', 'transmission.a',
            'transmission.b', 'transmission.c', 'transmission.psi', 'spring.stiffness',
            'spring.rest_angle', 'spring.stiffness_min', 'spring.stiffness_max',
            'spring.rest_angle_min', 'spring.rest_angle_max', 'actuator.torque',
            'actuator.torque_min', 'actuator.torque_max']


@pytest.mark.parametrize('path', _NUMBERS)
@pytest.mark.parametrize('value', ['0.1', None, [0.1], True, False])
def test_field_not_a_number(path, value):
    """Strings, None, lists and booleans are not numbers (a YAML 'true' is no 1)."""
    _expect(_set(_full(), path, value),
            f'^{re.escape(path)}: must be a number \\(got {re.escape(repr(value))}\\)$')


@pytest.mark.parametrize('path', _NUMBERS)
@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf])
def test_field_not_finite(path, value):
    _expect(_set(_full(), path, value), f'^{re.escape(path)}: must be finite \\(got ')


@pytest.mark.parametrize('base, path', [
    (_full, 'l1'), (_full, 'l2'), (_full, 'transmission.a'), (_full, 'transmission.b'),
    (_full, 'transmission.c'), (_tendon, 'transmission.r1'), (_tendon, 'transmission.r2'),
    (_full, 'actuator.torque'), (_full, 'actuator.torque_min'), (_full, 'actuator.torque_max'),
])
@pytest.mark.parametrize('value', [0, 0.0, -0.01])
def test_lengths_and_torques_must_be_positive(base, path, value):
    _expect(_set(base(), path, value), f'^{re.escape(path)}: must be > 0 \\(got ')


def test_numpy_numbers_are_accepted():
    finger = Finger.from_mapping(_set(_full(), 'l2', np.float64(0.03)))
    assert finger.l2 == 0.03 and type(finger.l2) is float
    assert Finger.from_mapping(_set(_tendon(), 'l1', np.int64(2))).l1 == 2.0


@pytest.mark.parametrize('path, known', [
    ('colour', 'actuator, friction, l1, l2, spring, theta2_max, theta2_min, transmission'),
    ('spring.damping', 'rest_angle, rest_angle_adjustable, rest_angle_max, rest_angle_min, '
                       'stiffness, stiffness_max, stiffness_min'),
    ('actuator.speed', 'torque, torque_max, torque_min'),
    ('transmission.d', 'R_samples, a, b, c, psi, r1, r2, theta2_samples, type'),
])
def test_unknown_field(path, known):
    message = _expect(_set(_full(), path, 1.0), f'^{re.escape(path)}: unknown field')
    assert message == f'{path}: unknown field (expected one of: {known})'


def test_fields_of_other_transmission_types_are_ignored():
    """ROS declares every parameter: a tendon finger may carry a, b, c, psi and table lists."""
    mapping = _set(_tendon(), 'transmission.a', 0.3)
    mapping['transmission'].update(b=1.0, c=0.2, psi=0.0, theta2_samples=[], R_samples=[])
    assert Finger.from_mapping(mapping).transmission.to_mapping() == {
        'type': 'tendon', 'r1': 1.0, 'r2': 0.5}


@pytest.mark.parametrize('kind', ['gear', 'Linkage', ''])
def test_unknown_transmission_type(kind):
    _expect(_set(_full(), 'transmission.type', kind),
            '^transmission.type: must be one of linkage, tendon, table '
            f'\\(got {re.escape(repr(kind))}\\)$')


def test_transmission_type_not_a_string():
    _expect(_set(_full(), 'transmission.type', 3),
            r'^transmission.type: must be a string \(got 3\)$')


@pytest.mark.parametrize('low, high', [(1.0, 1.0), (1.2, 0.3), (0.0, -0.1)])
def test_theta2_min_not_below_theta2_max(low, high):
    mapping = _set(_set(_tendon(), 'theta2_min', low), 'theta2_max', high)
    _expect(mapping, f'^theta2_min: must be < theta2_max \\(got {low:.4g} >= {high:.4g}\\)$')


@pytest.mark.parametrize('low, high', [(-1e-300, 1e-300), (0.5, 0.5009)])
def test_joint_range_too_small_for_a_plane(low, high):
    mapping = _set(_set(_tendon(), 'theta2_min', low), 'theta2_max', high)
    _expect(mapping, r'^theta2_max: must exceed theta2_min by at least 0.001 rad \(got a range '
                     f'of {high - low:.4g} rad\\)$')
    Finger.from_mapping(_set(mapping, 'theta2_max', low + MIN_JOINT_RANGE))


@pytest.mark.parametrize('path, value, rule', [
    ('theta2_min', -3.2, 'must be >= -3.14159'), ('theta2_max', 3.2, 'must be <= 3.14159'),
    ('theta2_min', 4.0, 'must be <= 3.14159'), ('theta2_max', -4.0, 'must be >= -3.14159'),
    ('transmission.psi', 7.0, 'must be <= 6.28319'),
])
def test_angles_outside_their_range(path, value, rule):
    _expect(_set(_full(), path, value), f'^{re.escape(path)}: {rule} \\(got ')


def test_joint_limits_at_plus_minus_pi_are_allowed():
    finger = Finger.from_mapping(_set(_set(_tendon(), 'theta2_min', -math.pi), 'theta2_max',
                                      math.pi))
    assert (finger.theta2_min, finger.theta2_max) == (-math.pi, math.pi)


@pytest.mark.parametrize('path', ['friction', 'spring.stiffness', 'spring.stiffness_min',
                                  'spring.stiffness_max'])
def test_negative_friction_and_stiffness(path):
    _expect(_set(_full(), path, -0.5), f'^{re.escape(path)}: must be >= 0 \\(got -0.5\\)$')


@pytest.mark.parametrize('section, key, value, low, high', [
    ('spring', 'stiffness', 0.2, 0.01, 0.1), ('spring', 'stiffness', 0.005, 0.01, 0.1),
    ('spring', 'rest_angle', 0.5, -0.2, 0.3), ('spring', 'rest_angle', -0.3, -0.2, 0.3),
    ('actuator', 'torque', 0.7, 0.05, 0.6), ('actuator', 'torque', 0.01, 0.05, 0.6),
])
def test_value_outside_its_range(section, key, value, low, high):
    mapping = _full()
    mapping[section].update({key: value, f'{key}_min': low, f'{key}_max': high})
    _expect(mapping, f'^{section}.{key}: must lie within \\[{key}_min, {key}_max\\] '
                     f'\\(got {value:g} outside \\[{low:g}, {high:g}\\]\\)$')


@pytest.mark.parametrize('flag', ['yes', 1, 0, None, 'true'])
def test_rest_angle_adjustable_must_be_a_bool(flag):
    _expect(_set(_full(), 'spring.rest_angle_adjustable', flag),
            f'^spring.rest_angle_adjustable: must be true or false \\(got {re.escape(repr(flag))}')


def test_spring_range_defaults_to_the_value():
    finger = Finger.from_mapping(_set(_tendon(), 'spring', {'stiffness': 0.4, 'rest_angle': 0.2}))
    spring = finger.spring
    assert (spring.stiffness_min, spring.stiffness_max) == (0.4, 0.4)
    assert (spring.rest_angle_min, spring.rest_angle_max, spring.rest_angle_adjustable) == (
        0.2, 0.2, False)
    assert float(spring.torque(0.7)) == pytest.approx(-0.4 * 0.5)


@pytest.mark.parametrize('samples, values, message', [
    ([0.0, 0.5], [-0.2, -0.3], r'^transmission.theta2_samples: must cover the joint range '
                               r'\[0, 1\] rad \(table spans \[0, 0.5\]\)$'),
    ([0.1, 0.5, 1.0], [-0.2, -0.3, -0.2], r'must cover the joint range \[0, 1\] rad '
                                          r'\(table spans \[0.1, 1\]\)$'),
    ([0.0, 0.5, 1.0], [-0.2, -0.3], r'^transmission.R_samples: needs one value per theta2 '
                                    r'sample, at least 2 \(got 2 values for 3 samples\)$'),
    ([0.0], [-0.2], r'^transmission.R_samples: needs one value per theta2 sample, at least 2 '
                    r'\(got 1 values for 1 samples\)$'),
    ([], [], r'\(got 0 values for 0 samples\)$'),
    ([0.0, 0.6, 0.6, 1.0], [-0.2, -0.3, -0.3, -0.2],
     r'^transmission.theta2_samples: must be strictly increasing$'),
    ([0.0, 0.7, 0.4, 1.0], [-0.2, -0.3, -0.3, -0.2], 'must be strictly increasing$'),
    ('0.0, 1.0', [-0.2, -0.3], r'^transmission.theta2_samples: must be a list of numbers$'),
    ([0.0, 1.0], 0.3, r'^transmission.R_samples: must be a list of numbers$'),
    ([0.0, 1.0], [-0.2, 'x'], r"^transmission.R_samples\[1\]: must be a number \(got 'x'\)$"),
    ([0.0, math.nan], [-0.2, -0.3], r'^transmission.theta2_samples\[1\]: must be finite'),
])
def test_table_rules(samples, values, message):
    mapping = _table()
    mapping['transmission'].update(theta2_samples=samples, R_samples=values)
    _expect(mapping, message)


def test_tuple_and_array_tables_are_accepted():
    mapping = _table()
    mapping['transmission'].update(theta2_samples=(0.0, 1.0), R_samples=np.array([-0.2, -0.4]))
    assert float(Finger.from_mapping(mapping).R(0.5)) == pytest.approx(-0.3)


def test_linkage_that_cannot_be_assembled_is_rejected():
    """|O P2| reaches a + b: the loop cannot close; the message names the worst angle."""
    mapping = {'l1': 1.0, 'l2': 0.6, 'theta2_min': 0.0, 'theta2_max': math.pi / 2,
               'transmission': {'type': 'linkage', 'a': 0.6, 'b': 0.6, 'c': 1 / 3, 'psi': 1.2}}
    message = _expect(mapping, r'^transmission: linkage cannot be assembled at theta2 = 1\.20 '
                               r'rad: \|O P2\| = 1\.333 >= a \+ b = 1\.2$')
    assert '1.20 rad' in message
    # The same linkage works where |O P2| stays below a + b = 1.2 (theta2 - psi far from 0).
    ok = copy.deepcopy(mapping)
    ok['transmission'].update(a=0.8, b=0.8)
    assert np.isfinite(Finger.from_mapping(ok).R(np.linspace(0, math.pi / 2, 50))).all()


def test_linkage_too_short_to_reach_is_rejected():
    mapping = {'l1': 1.0, 'l2': 0.6, 'theta2_min': 0.0, 'theta2_max': 1.0,
               'transmission': {'type': 'linkage', 'a': 2.0, 'b': 0.5, 'c': 1 / 3,
                                'psi': math.pi / 2}}
    _expect(mapping, r'^transmission: linkage cannot be assembled at theta2 = [0-9.]+ rad: '
                     r'\|O P2\| = [0-9.]+ <= \|a - b\| = 1\.5$')


def test_table1_linkages_assemble_over_the_whole_circle():
    """Sets 1 and 2 close their loop for every theta2; a shorter input link a does not."""
    for name in ('set1', 'set2'):
        wide = load_finger(name).with_joint_limits(-math.pi, math.pi)
        assert np.isfinite(wide.R(np.linspace(-math.pi, math.pi, 1001))).all()
    _expect(_set(model_mapping('set1'), 'transmission.a', 0.3),
            r'^transmission: linkage cannot be assembled at theta2 = 1\.57 rad: '
            r'\|O P2\| = 1\.333 >= a \+ b = 1\.3$')


@pytest.mark.parametrize('value, where', [
    ([1, 2], 'finger description'), ('l1: 1', 'finger description'), (None, 'finger description'),
])
def test_description_not_a_mapping(value, where):
    _expect(value, f'^{where}: must be a mapping \\(got {type(value).__name__}\\)$')


@pytest.mark.parametrize('path', ['transmission', 'spring', 'actuator'])
@pytest.mark.parametrize('value', ['tendon', [1.0], 3.0])
def test_section_not_a_mapping(path, value):
    _expect(_set(_full(), path, value),
            f'^{path}: must be a mapping \\(got {type(value).__name__}\\)$')


# -- contact shapes ---------------------------------------------------------------------------

def test_contact_shapes():
    assert ContactShape.from_mapping({}) == ContactShape.point()
    assert ContactShape.from_mapping({'shape': 'point', 'radius': 0.0, 'length': 0.0}) == \
        ContactShape('point', 0.0, 0.0)
    assert ContactShape.from_mapping({'shape': 'circle', 'radius': 0.02, 'length': -1}) == \
        ContactShape('circle', radius=0.02)
    line = ContactShape.from_mapping({'shape': 'line', 'length': 1})
    assert line == ContactShape('line', length=1.0)
    assert ContactShape.circle(0.5).to_mapping() == {'shape': 'circle', 'radius': 0.5,
                                                     'length': 0.0}
    for shape in (ContactShape.point(), ContactShape.circle(0.1), ContactShape.line(0.2)):
        assert ContactShape.from_mapping(shape.to_mapping()) == shape
    assert str(ContactShape.line(0.25)) == 'line (L = 0.25)'


@pytest.mark.parametrize('mapping, message', [
    ({'shape': 'cube'}, r"^contact.shape: must be one of point, circle, line \(got 'cube'\)$"),
    ({'shape': None}, r'^contact.shape: must be one of point, circle, line \(got None\)$'),
    ({'shape': 'circle'}, r'^contact.radius: must be a finite number > 0 for a circle contact '
                          r'\(got None\)$'),
    ({'shape': 'circle', 'radius': 0.0}, r'contact.radius: .* \(got 0.0\)$'),
    ({'shape': 'circle', 'radius': -0.1}, r'contact.radius: .* \(got -0.1\)$'),
    ({'shape': 'circle', 'radius': math.nan}, r'contact.radius: .* \(got nan\)$'),
    ({'shape': 'circle', 'radius': math.inf}, r'contact.radius: .* \(got inf\)$'),
    ({'shape': 'circle', 'radius': True}, r'contact.radius: .* \(got True\)$'),
    ({'shape': 'circle', 'radius': '0.1'}, r"contact.radius: .* \(got '0.1'\)$"),
    ({'shape': 'line'}, r'^contact.length: must be a finite number > 0 for a line contact '
                        r'\(got None\)$'),
    ({'shape': 'line', 'radius': 0.1}, r'^contact.length: .* \(got None\)$'),
    ({'shape': 'line', 'length': 0}, r'^contact.length: .* \(got 0\)$'),
    ({'shape': 'point', 'colour': 'red'},
     r'^contact.colour: unknown field \(expected one of: length, radius, shape\)$'),
    (['point'], r'^contact: must be a mapping$'),
])
def test_contact_shape_errors(mapping, message):
    with pytest.raises(FingerConfigError, match=message):
        ContactShape.from_mapping(mapping)


@pytest.mark.parametrize('shape, key', [(ContactShape.circle(1e308), 'radius'),
                                        (ContactShape.line(1e308), 'length'),
                                        (ContactShape.circle(400.01), 'radius')])
def test_contact_shape_larger_than_the_finger_allows(shape, key):
    with pytest.raises(FingerConfigError,
                       match=rf'^contact\.{key}: must be <= 10000 l2 = 400 for this finger '):
        shape.check_size(0.04)


def test_contact_shape_size_bound_is_where_the_plane_no_longer_changes():
    # Circles of 1e4 l2 and more give the plane of a flat; the bound loses nothing.
    finger = load_finger('example_finger')
    big = [GraspPlane.compute(finger, ContactShape.circle(f * finger.l2), 40, 40).outcome
           for f in (MAX_SIZE_OVER_L2, 1e5, 1e6)]
    assert np.array_equal(big[0], big[1]) and np.array_equal(big[0], big[2])
    for shape in (ContactShape.point(), ContactShape.circle(MAX_SIZE_OVER_L2 * finger.l2),
                  ContactShape.line(MAX_SIZE_OVER_L2 * finger.l2)):
        shape.check_size(finger.l2)


def test_contact_shape_constructors_validate():
    with pytest.raises(FingerConfigError, match=r'^contact\.radius: '):
        ContactShape.circle(0.0)
    with pytest.raises(FingerConfigError, match=r'^contact\.length: '):
        ContactShape.line(-1.0)


# -- round trip and digest --------------------------------------------------------------------

@pytest.mark.parametrize('base', [_full, _tendon, _table])
def test_to_mapping_round_trips(base, tmp_path):
    finger = Finger.from_mapping(base())
    again = Finger.from_mapping(finger.to_mapping())
    assert again == finger and again.digest() == finger.digest()
    path = tmp_path / 'finger.yaml'
    path.write_text(yaml.safe_dump({'model': finger.to_mapping()}))
    assert Finger.from_mapping(yaml.safe_load(path.read_text())['model']) == finger
    # Shuffled key order gives the same digest.
    mapping = finger.to_mapping()
    shuffled = dict(reversed(list(mapping.items())))
    assert Finger.from_mapping(shuffled).digest() == finger.digest()
    assert re.fullmatch('[0-9a-f]{64}', finger.digest())


def test_to_mapping_of_shipped_files_round_trips():
    for name in FINGER_FILES:
        finger = load_finger(name)
        assert Finger.from_mapping(finger.to_mapping()) == finger


def _changed(value):
    if isinstance(value, bool):
        return not value
    if isinstance(value, str):
        return None
    if isinstance(value, list):
        return [v - 0.01 for v in value]
    return value + 1e-3 if value >= 0 else value - 1e-3


def _full_table():
    return _set(_full(), 'transmission', {'type': 'table', 'theta2_samples': [-0.1, 0.8, 1.7],
                                          'R_samples': [-0.3, -0.35, -0.25]})


@pytest.mark.parametrize('base', [_full, _full_table])
def test_digest_changes_with_every_field(base):
    finger = Finger.from_mapping(base())
    digests = {finger.digest()}
    count = 0
    for path, value in flat(finger.to_mapping()):
        new = _changed(value)
        if new is None:
            continue
        if path == 'transmission.theta2_samples':
            new = [value[0] - 0.01, *value[1:-1], value[-1] + 0.01]
        other = Finger.from_mapping(_set(finger.to_mapping(), path, new))
        assert other != finger
        digests.add(other.digest())
        count += 1
    assert len(digests) == count + 1
    # The transmission type is a field too.
    tendon = Finger.from_mapping(_tendon())
    table = Finger.from_mapping(_set(_tendon(), 'transmission', {
        'type': 'table', 'theta2_samples': [0.0, 2.0], 'R_samples': [-0.5, -0.5]}))
    assert tendon.digest() != table.digest()
    np.testing.assert_allclose(table.R([0.1, 1.0]), tendon.R([0.1, 1.0]))


def test_with_helpers():
    finger = Finger.from_mapping(_full())
    assert finger.with_torque(0.5).actuator.torque == 0.5
    assert finger.with_torque(0.5).digest() != finger.digest()
    sprung = finger.with_spring(stiffness=0.05, rest_angle=-0.1)
    assert (sprung.spring.stiffness, sprung.spring.rest_angle) == (0.05, -0.1)
    assert finger.with_joint_limits(0.1, 1.2).theta2_min == 0.1
    with pytest.raises(FingerConfigError, match=r'theta2_min: must be < theta2_max'):
        finger.with_joint_limits(1.2, 0.1)
