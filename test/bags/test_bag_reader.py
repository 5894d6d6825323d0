"""Bag reader: rosbag2 (sqlite3, mcap) and ROS 1 bags read through rosbags' AnyReader.

Bags are written here from MuJoCo runs: rosbag2 with the package's writer, ROS 1 with
rosbags.rosbag1.Writer and the ROS 1 Noetic typestore. The samples read back are compared
with the simulation's arrays, and the three formats with each other.
"""

import math
from pathlib import Path
import sqlite3

from grasp_state_monitor.bags.reader import (
    BagError,
    ClockSample,
    ContactSample,
    JointSample,
    read_samples,
    TopicMap,
)
from grasp_state_monitor.bags.writer import (
    EPOCH_NS,
    jazzy_typestore,
    samples_to_messages,
    write_bag,
    write_messages,
)
from grasp_state_monitor.sim import CATALOGUE, simulate
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import get_typestore, Stores

TOPICS = TopicMap.for_fingers(['finger'])
ROS1 = get_typestore(Stores.ROS1_NOETIC)


def write_ros1_bag(samples, path, finger='finger'):
    """Write a run's samples as a ROS 1 bag, with the topics and values of ``write_bag``."""
    seq = {}

    def header(msg):
        t = msg.header.stamp
        seq[msg.header.frame_id] = seq.get(msg.header.frame_id, -1) + 1
        return ROS1.types['std_msgs/msg/Header'](
            seq=seq[msg.header.frame_id],
            stamp=ROS1.types['builtin_interfaces/msg/Time'](sec=t.sec, nanosec=t.nanosec),
            frame_id=msg.header.frame_id)

    conns = {}
    path = Path(path)
    with Ros1Writer(path) as writer:
        for topic, msgtype, t_ns, msg in samples_to_messages(samples, finger=finger):
            if msgtype == 'sensor_msgs/msg/JointState':
                out = ROS1.types[msgtype](header=header(msg), name=list(msg.name),
                                          position=msg.position, velocity=msg.velocity,
                                          effort=msg.effort)
            elif msgtype == 'geometry_msgs/msg/PointStamped':
                point = ROS1.types['geometry_msgs/msg/Point'](x=msg.point.x, y=msg.point.y,
                                                              z=msg.point.z)
                out = ROS1.types[msgtype](header=header(msg), point=point)
            else:
                c = msg.clock
                out = ROS1.types[msgtype](clock=ROS1.types['builtin_interfaces/msg/Time'](
                    sec=c.sec, nanosec=c.nanosec))
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=ROS1)
            writer.write(conns[topic], t_ns, ROS1.serialize_ros1(out, msgtype))
    return path


def plain(samples):
    """Return samples as comparable tuples (NaN -> None)."""
    def fix(v):
        if isinstance(v, float) and math.isnan(v):
            return None
        if isinstance(v, tuple):
            return tuple(fix(x) for x in v)
        return v
    return [(type(s).__name__, *(fix(getattr(s, f)) for f in s.__slots__)) for s in samples]


@pytest.fixture(scope='module')
def run():
    # Both contacts come and go; 10 % of the joint/contact messages are dropped so that the
    # topics have different counts.
    return simulate(CATALOGUE['set1_two_contact'], rate=100.0, dropout=0.1, seed=2)


@pytest.fixture(scope='module')
def bags(run, tmp_path_factory):
    root = tmp_path_factory.mktemp('reader_bags')
    write_bag(run.samples, root / 'sqlite3', storage='sqlite3')
    write_bag(run.samples, root / 'mcap', storage='mcap')
    write_ros1_bag(run.samples, root / 'run.bag')
    return {'sqlite3': root / 'sqlite3', 'mcap': root / 'mcap', 'ros1': root / 'run.bag'}


def expected_samples(s):
    """Return what the reader must give, built from the simulation arrays (no bag)."""
    out = []
    names = ('finger_joint_1', 'finger_joint_2', 'finger_actuator')
    for i in range(len(s)):
        t = (EPOCH_NS + round(float(s.t[i]) * 1e9)) * 1e-9
        out.append(ClockSample(t, t))
        if s.joint_valid[i]:
            out.append(JointSample(
                t, names, (float(s.theta1[i]), float(s.theta2[i]),
                           float(s.actuator_position[i])),
                (float(s.omega1[i]), float(s.omega2[i]), float(s.actuator_velocity[i])),
                (math.nan, math.nan, float(s.effort[i])), t))
        if s.proximal_valid[i]:
            out.append(ContactSample(t, 'finger', 'proximal', float(s.k1[i]),
                                     'finger_proximal_link', t))
        if s.distal_valid[i]:
            out.append(ContactSample(t, 'finger', 'distal', float(s.k2[i]),
                                     'finger_distal_link', t))
    return out


@pytest.mark.parametrize('kind', ['sqlite3', 'mcap', 'ros1'])
def test_each_format_reads_back_the_simulated_samples(run, bags, kind):
    got = list(read_samples(bags[kind], TOPICS))
    want = expected_samples(run.samples)
    assert len(got) == len(want)
    # Same message order and values; stamps to the nanosecond of the bag.
    for g, w in zip(plain(got), plain(want), strict=True):
        assert g[0] == w[0]
        for a, b in zip(g[1:], w[1:], strict=True):
            if isinstance(a, float):
                assert a == pytest.approx(b, abs=1e-9)
            else:
                assert a == b
    kinds = [type(s).__name__ for s in got]
    s = run.samples
    assert kinds.count('JointSample') == int(s.joint_valid.sum())
    assert sum(1 for x in got if isinstance(x, ContactSample) and x.which == 'distal') == int(
        s.distal_valid.sum())
    # NaN (no contact) survives every format.
    assert any(isinstance(x, ContactSample) and math.isnan(x.x) for x in got)


def test_ros1_bag_has_ros1_connections_and_the_same_samples_as_rosbag2(bags):
    with AnyReader([bags['ros1']]) as reader:
        assert not reader.is2
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert types == {'/clock': 'rosgraph_msgs/msg/Clock',
                     '/joint_states': 'sensor_msgs/msg/JointState',
                     '/finger/contact/proximal': 'geometry_msgs/msg/PointStamped',
                     '/finger/contact/distal': 'geometry_msgs/msg/PointStamped'}
    with AnyReader([bags['sqlite3']]) as reader:
        assert counts == {c.topic: c.msgcount for c in reader.connections}
    ros1 = plain(read_samples(bags['ros1'], TOPICS))
    assert ros1 == plain(read_samples(bags['sqlite3'], TOPICS))
    assert ros1 == plain(read_samples(bags['mcap'], TOPICS))


def test_a_clock_of_another_type_is_not_read_and_the_rest_is(run, tmp_path):
    from grasp_state_monitor.bags.writer import point_stamped

    messages = [(t, m, ns, msg) if t != '/clock' else
                (t, 'geometry_msgs/msg/PointStamped', ns, point_stamped(ns, '', 0.0))
                for t, m, ns, msg in samples_to_messages(run.samples)]
    write_messages(tmp_path / 'bag', iter(messages))
    got = []
    with pytest.raises(BagError, match='topic /clock has type geometry_msgs/msg/PointStamped, '
                                       'expected rosgraph_msgs/msg/Clock: not read'):
        for sample in read_samples(tmp_path / 'bag', TOPICS):
            got.append(sample)
    clocks = sum(t == '/clock' for t, *_ in messages)
    assert clocks and len(got) == len(messages) - clocks      # every other message read


def test_topic_and_joint_names_come_from_the_topic_map(run, tmp_path):
    rename = {'/joint_states': '/hand/joint_states', '/left/contact/proximal': '/tactile/a',
              '/left/contact/distal': '/tactile/b', '/clock': '/sim/clock'}
    messages = ((rename.get(t, t), m, ns, msg)
                for t, m, ns, msg in samples_to_messages(run.samples, finger='left'))
    write_messages(tmp_path / 'bag', messages)
    topics = TopicMap.for_fingers(['left'], {
        'joint_states': '/hand/joint_states', 'clock': 'sim/clock',
        'fingers': {'left': {'proximal': '/tactile/a', 'distal': 'tactile/b'}}})
    assert topics.contacts == {'left': ('/tactile/a', '/tactile/b')}
    assert topics.clock == '/sim/clock'
    got = list(read_samples(tmp_path / 'bag', topics))
    joints = [s for s in got if isinstance(s, JointSample)]
    assert joints and joints[0].names == ('left_joint_1', 'left_joint_2', 'left_actuator')
    assert {(s.finger, s.which, s.frame_id) for s in got if isinstance(s, ContactSample)} == {
        ('left', 'proximal', 'left_proximal_link'), ('left', 'distal', 'left_distal_link')}
    assert sum(isinstance(s, ClockSample) for s in got) == len(run.samples)


def test_unknown_topic_names_the_bag_and_the_topics_it_has(bags):
    topics = TopicMap.for_fingers(['finger'], {'fingers': {'finger': {'distal': '/nope'}}})
    with pytest.raises(BagError) as info:
        list(read_samples(bags['mcap'], topics))
    text = str(info.value)
    assert str(bags['mcap']) in text
    assert 'no topic /nope' in text and '/finger/contact/distal' in text


@pytest.mark.parametrize('overrides, words', [
    ({'joints': '/x'}, "unknown key 'joints'"),
    ({'fingers': {'thumb': {'distal': '/d'}}}, "finger 'thumb' is not in the configuration"),
    ({'joint_states': ''}, 'non-empty string'),
    ({'fingers': {'finger': 5}}, 'fingers.finger must be a mapping of proximal and distal'),
])
def test_topic_map_overrides_are_checked(overrides, words):
    with pytest.raises(BagError, match=words):
        TopicMap.for_fingers(['finger'], overrides)


def test_a_pipe_is_not_read_as_a_bag(tmp_path):
    import os
    fifo = tmp_path / 'fifo'
    os.mkfifo(fifo)      # opening it would wait for a writer, for ever
    with pytest.raises(BagError, match='not a bag: neither a rosbag2 directory nor a regular'):
        list(read_samples(fifo, TOPICS))


def test_missing_bag_is_named(tmp_path):
    with pytest.raises(BagError, match=f'{tmp_path / "none"}: no such bag'):
        list(read_samples(tmp_path / 'none', TOPICS))


def write_custom_type_bag(samples, path):
    """Write a run with its distal contacts typed as a custom message without definition.

    A tactile driver's own type, ``acme_msgs/msg/TactileContact``: neither in the typestore
    nor defined in the bag (no message_definitions row, no hash, as rosbag2 leaves a type it
    has no definition of).
    """
    ts = jazzy_typestore()
    path = Path(path)
    with Ros2Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {}
        for topic, msgtype, t_ns, msg in samples_to_messages(samples):
            if topic not in conns:
                if topic == '/finger/contact/distal':
                    conns[topic] = writer.add_connection(
                        topic, 'acme_msgs/msg/TactileContact', msgdef='',
                        rihs01='RIHS01_' + '0' * 64)
                else:
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            writer.write(conns[topic], t_ns, ts.serialize_cdr(msg, msgtype))
    with sqlite3.connect(next(path.glob('*.db3'))) as conn:
        conn.execute("DELETE FROM message_definitions WHERE topic_type LIKE 'acme_msgs/%'")
        conn.execute("UPDATE topics SET type_description_hash = '' "
                     "WHERE type LIKE 'acme_msgs/%'")
    return path


def test_custom_type_without_definition_is_named(run, tmp_path):
    bag = write_custom_type_bag(run.samples, tmp_path / 'custom')
    with AnyReader([bag]) as reader:      # the bag itself opens: the type is only unknown
        assert 'acme_msgs/msg/TactileContact' not in reader.typestore.types
    with pytest.raises(BagError) as info:
        list(read_samples(bag, TOPICS))
    text = str(info.value)
    assert text.startswith(f'{bag}: ')
    assert ('topic /finger/contact/distal has type acme_msgs/msg/TactileContact, expected '
            'geometry_msgs/msg/PointStamped') in text


def test_deleted_standard_type_definition_is_read_with_the_jazzy_typestore(run, tmp_path):
    bag = tmp_path / 'nodef'
    write_bag(run.samples, bag)
    db = next(bag.glob('*.db3'))
    with sqlite3.connect(db) as conn:
        conn.execute('DELETE FROM message_definitions '
                     "WHERE topic_type = 'geometry_msgs/msg/PointStamped'")
        conn.execute("UPDATE topics SET type_description_hash = '' "
                     "WHERE type = 'geometry_msgs/msg/PointStamped'")
    intact = tmp_path / 'intact'
    write_bag(run.samples, intact)
    got = plain(read_samples(bag, TOPICS))
    assert len(got) > 100
    assert got == plain(read_samples(intact, TOPICS))


def test_undecodable_message_names_the_bag_topic_and_type(run, tmp_path):
    bag = tmp_path / 'cut'
    write_bag(run.samples, bag)
    db = next(bag.glob('*.db3'))
    with sqlite3.connect(db) as conn:
        (tid,) = conn.execute("SELECT id FROM topics WHERE name = '/finger/contact/distal'"
                              ).fetchone()
        conn.execute('UPDATE messages SET data = ? WHERE id = (SELECT MIN(id) FROM messages '
                     'WHERE topic_id = ?)', (b'\x00\x01\x00\x00\x01', tid))
    got = []
    with pytest.raises(BagError) as info:
        for sample in read_samples(bag, TOPICS):
            got.append(sample)
    text = str(info.value)
    assert text.startswith(f'{bag}: 1 message(s) cannot be read') and 'cannot be decoded' in text
    assert '/finger/contact/distal' in text and 'geometry_msgs/msg/PointStamped' in text
    # the message is left out, and the bag read on: the error comes at its end
    intact = list(read_samples(_intact(run, tmp_path), TOPICS))
    assert len(got) == len(intact) - 1 and got[-1] == intact[-1]


def _intact(run, tmp_path):
    bag = tmp_path / 'intact'
    write_bag(run.samples, bag)
    return bag


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
@pytest.mark.parametrize('damage', ['truncate', 'corrupt'])
def test_damaged_storage_file_names_the_bag(run, tmp_path, storage, damage):
    bag = tmp_path / 'bag'
    write_bag(run.samples, bag, storage=storage)
    file = next(p for p in bag.iterdir() if p.suffix in ('.db3', '.mcap'))
    size = file.stat().st_size
    with open(file, 'r+b') as fh:
        if damage == 'truncate':
            fh.truncate(size // 2)
        else:
            fh.seek(size // 2)
            fh.write(b'\xff' * 64)
    got = []
    with pytest.raises(BagError) as info:
        for sample in read_samples(bag, TOPICS):
            got.append(sample)
    text = str(info.value)
    assert text.startswith(f'{bag}: ')
    assert any(w in text for w in ('cannot open bag', 'truncated or corrupt',
                                   'cannot be decoded'))
    # What was read before the damage is the start of the intact bag.
    intact = tmp_path / 'intact'
    write_bag(run.samples, intact, storage=storage)
    assert plain(got) == plain(read_samples(intact, TOPICS))[:len(got)]


def test_a_file_that_is_not_a_bag_is_named_with_the_problem(tmp_path):
    random_bag = tmp_path / 'random.bag'
    random_bag.write_bytes(bytes(range(256)) * 20)
    with pytest.raises(BagError, match=f'^{random_bag}: not a ROS 1 bag: the file does not '
                                       "start with '#ROSBAG V2.0'"):
        list(read_samples(random_bag, TOPICS))
    (tmp_path / 'dir').mkdir()
    with pytest.raises(BagError, match=f'^{tmp_path / "dir"}: not a rosbag2 bag: the '
                                       'directory has no metadata.yaml'):
        list(read_samples(tmp_path / 'dir', TOPICS))
