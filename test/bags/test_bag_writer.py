"""Bag writer: real rosbag2 bags (sqlite3 and mcap) read back with rosbags AnyReader."""

import json
import math

from grasp_state_monitor.bags import (
    BagWriteError,
    EPOCH_NS,
    point_stamped,
    write_bag,
    write_ground_truth,
    write_messages,
)
from grasp_state_monitor.cli.sim import main as sim_main
from grasp_state_monitor.sim import CATALOGUE, simulate
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def read_bag(path):
    """Return {topic: [(bag_ns, msgtype, message), ...]} of a bag."""
    out = {}
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        for conn, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append((timestamp, conn.msgtype, msg))
    return out


@pytest.fixture(scope='module')
def run():
    return simulate(CATALOGUE['set2_closing_ejection'])


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_bag_reads_back_with_topics_counts_stamps_and_values(run, tmp_path, storage):
    samples = run.samples
    n = len(samples)
    counts = write_bag(samples, tmp_path / 'bag', storage=storage)
    topics = read_bag(tmp_path / 'bag')
    expected = {'/clock': 'rosgraph_msgs/msg/Clock',
                '/joint_states': 'sensor_msgs/msg/JointState',
                '/finger/contact/proximal': 'geometry_msgs/msg/PointStamped',
                '/finger/contact/distal': 'geometry_msgs/msg/PointStamped'}
    assert {t: m[0][1] for t, m in topics.items()} == expected
    assert counts == dict.fromkeys(expected, n)
    assert all(len(m) == n for m in topics.values())

    js = topics['/joint_states']
    stamps = np.array([t for t, _, _ in js])
    assert stamps[0] == EPOCH_NS                          # sim t = 0 -> 1 s, never zero
    assert np.all(np.diff(stamps) > 0)
    np.testing.assert_array_equal(stamps, EPOCH_NS + np.round(samples.t * 1e9))
    header = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, _, m in js]
    np.testing.assert_array_equal(header, stamps)
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for _, _, m in topics['/clock']]
    np.testing.assert_array_equal(clock, stamps)

    msg = js[-1][2]
    assert list(msg.name) == ['finger_joint_1', 'finger_joint_2', 'finger_actuator']
    np.testing.assert_allclose([m.position[1] for _, _, m in js], samples.theta2)
    np.testing.assert_allclose([m.velocity[0] for _, _, m in js], samples.omega1)
    np.testing.assert_allclose([m.effort[2] for _, _, m in js], samples.effort)   # Ta
    assert math.isnan(msg.effort[0])

    prox = topics['/finger/contact/proximal']
    dist = topics['/finger/contact/distal']
    assert {m.header.frame_id for _, _, m in prox} == {'finger_proximal_link'}
    assert {m.header.frame_id for _, _, m in dist} == {'finger_distal_link'}
    k1 = np.array([m.point.x for _, _, m in prox])
    k2 = np.array([m.point.x for _, _, m in dist])
    assert np.isnan(k1).all()                            # distal-only scenario
    np.testing.assert_array_equal(np.isnan(k2), np.isnan(samples.k2))
    assert np.isnan(k2).any() and (~np.isnan(k2)).any()  # NaN after the ejection
    np.testing.assert_allclose(k2[~np.isnan(k2)], samples.k2[~np.isnan(samples.k2)])


def test_dropped_messages_are_omitted_but_clock_is_not(tmp_path):
    samples = simulate(CATALOGUE['set2_closing_ejection'], dropout=0.25, seed=3).samples
    counts = write_bag(samples, tmp_path / 'bag', storage='mcap', finger='left')
    topics = read_bag(tmp_path / 'bag')
    assert len(topics['/clock']) == len(samples)
    assert len(topics['/joint_states']) == samples.joint_valid.sum() < len(samples)
    assert len(topics['/left/contact/distal']) == samples.distal_valid.sum()
    assert counts['/left/contact/proximal'] == samples.proximal_valid.sum()
    assert topics['/joint_states'][0][2].name[0] == 'left_joint_1'
    assert topics['/left/contact/distal'][0][2].header.frame_id == 'left_distal_link'


def test_generic_messages_for_node_outputs(tmp_path):
    string = TYPESTORE.types['std_msgs/msg/String']
    msgs = [('/finger/grasp_outcome', 'std_msgs/msg/String', EPOCH_NS + i * 10**7,
             string(data=f'STABLE_EQUILIBRIUM {i}')) for i in range(5)]
    msgs.append(('/finger/k2_pred', 'geometry_msgs/msg/PointStamped', EPOCH_NS + 10**8,
                 point_stamped(EPOCH_NS + 10**8, 'finger_distal_link', 0.25)))
    counts = write_messages(tmp_path / 'out', msgs, storage='sqlite3')
    assert counts == {'/finger/grasp_outcome': 5, '/finger/k2_pred': 1}
    topics = read_bag(tmp_path / 'out')
    assert [m.data for _, _, m in topics['/finger/grasp_outcome']][-1] == \
        'STABLE_EQUILIBRIUM 4'
    assert topics['/finger/k2_pred'][0][2].point.x == 0.25


def test_writer_errors_name_the_cause(tmp_path):
    string = TYPESTORE.types['std_msgs/msg/String']
    with pytest.raises(BagWriteError, match=r"storage: unknown storage 'rosbag1'"):
        write_messages(tmp_path / 'a', [], storage='rosbag1')
    (tmp_path / 'exists').mkdir()
    with pytest.raises(BagWriteError, match='already exists'):
        write_messages(tmp_path / 'exists', [])
    mixed = [('/x', 'std_msgs/msg/String', 1, string(data='a')),
             ('/x', 'geometry_msgs/msg/PointStamped', 2,
              point_stamped(2, 'f', 0.0))]
    with pytest.raises(BagWriteError, match=r'/x: type .* differs'):
        write_messages(tmp_path / 'b', mixed)
    with pytest.raises(BagWriteError, match=r"/y: unknown message type 'no_msgs/msg/No'"):
        write_messages(tmp_path / 'c', [('/y', 'no_msgs/msg/No', 1, None)])


def test_ground_truth_json(run, tmp_path):
    path = write_ground_truth(run.truth, tmp_path)
    assert path == tmp_path / 'ground_truth.json'
    data = json.loads(path.read_text())
    assert data['outcome'] == 'EJECTION_CLOSING'
    assert data['time_lost'] == pytest.approx(run.truth.time_lost)
    assert data['bag_epoch_ns'] == EPOCH_NS
    assert data['scenario']['name'] == 'set2_closing_ejection'
    assert data['scenario']['model']['transmission']['a'] == pytest.approx(2 / 3)
    assert data['final_k2'] >= data['scenario']['model']['l2']
    assert write_ground_truth({'x': math.nan}, tmp_path / 'g.json').read_text().strip() == \
        '{\n  "x": null,\n  "bag_epoch_ns": 1000000000\n}'


def test_cli_writes_bag_and_truth(tmp_path, capsys):
    assert sim_main(['--list']) == 0
    assert 'set2_closing_ejection' in capsys.readouterr().out
    assert sim_main(['set1_joint_limit', 'soft_gripper_equilibrium', '--out', str(tmp_path),
                     '--storage', 'mcap', '--rate', '100', '--noise', '0.001', '--seed',
                     '2']) == 0
    out = capsys.readouterr().out
    assert 'set1_joint_limit: STABLE_JOINT_LIMIT' in out
    truth = json.loads((tmp_path / 'set1_joint_limit' / 'ground_truth.json').read_text())
    assert truth['outcome'] == 'STABLE_JOINT_LIMIT'
    topics = read_bag(tmp_path / 'soft_gripper_equilibrium' / 'bag')
    stamps = [t for t, _, _ in topics['/joint_states']]
    assert np.allclose(np.diff(stamps), 10**7)            # 100 Hz
    with pytest.raises(SystemExit) as exc:
        sim_main(['no_such_scenario', '--out', str(tmp_path)])
    assert exc.value.code == 2


@pytest.mark.parametrize(('extra', 'message'), [
    (['--rate', 'inf'], '--rate must be a finite number > 0 (got inf)'),
    (['--noise', 'nan'], '--noise must be a finite number >= 0 (got nan)'),
    (['--noise', 'inf'], '--noise must be a finite number >= 0 (got inf)'),
    (['--seed', '-1'], '--seed must be >= 0 (got -1)'),
    (['--finger', 'a b'], "--finger: finger name 'a b' must start with a letter"),
    (['--finger', ''], "--finger: finger name '' must start with a letter"),
])
def test_sim_refuses_numbers_and_names_that_make_no_bag(tmp_path, capsys, extra, message):
    """Usage errors naming the option, before any simulation: no traceback, no bag."""
    with pytest.raises(SystemExit) as info:
        sim_main(['set2_equilibrium', '--out', str(tmp_path), *extra])
    assert info.value.code == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_sim_reports_a_rate_beyond_its_time_step_without_a_traceback(tmp_path, capsys):
    assert sim_main(['set2_equilibrium', '--out', str(tmp_path), '--rate', '10000']) == 1
    assert 'set2_equilibrium: error: rate: must be in (0, 5000] Hz' in capsys.readouterr().err
