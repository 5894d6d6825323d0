"""One walk of a bag's storage: the raw messages in rosbags' order and its counts checked.

Bags are written with the package's writer (real rosbags bags); what the one walk reads is
compared, message for message and in order, with what rosbags' own reader yields, and its
count check with :func:`~grasp_state_monitor.bags.integrity.message_count_problem`.
"""

from pathlib import Path
import shutil
import struct

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.integrity import message_count_problem
from grasp_state_monitor.bags.rawwalk import mcap_scan, mcap_walk, sqlite3_walk
from grasp_state_monitor.bags.writer import EPOCH_NS, joint_state, point_stamped, write_messages
import pytest
from rosbags.highlevel import AnyReader
import yaml

JOINT = 'sensor_msgs/msg/JointState'
POINT = 'geometry_msgs/msg/PointStamped'
#: Enough messages for several 1 MiB mcap chunks.
COUNT = 24_000


def write_shuffled(path: Path, storage: str) -> Path:
    """Write COUNT messages on three topics, out of time order and with many equal times.

    The log times repeat every 997 messages and jump back and forth, so that chunks overlap
    in time and rosbags' order (sorted by time, ties kept by chunk and position) is not the
    writing order.
    """
    def messages():
        for i in range(COUNT):
            t = EPOCH_NS + (i * 7919) % 997 * 1_000_000
            if i % 3 == 0:
                yield ('/joint_states', JOINT, t,
                       joint_state(t, ['finger_joint_1', 'finger_joint_2'], [0.1, i * 1e-6],
                                   [0.0, 0.0], [0.0, 0.0]))
            else:
                topic = '/finger/contact/proximal' if i % 3 == 1 else '/finger/contact/distal'
                yield topic, POINT, t, point_stamped(t, 'frame', i * 1e-6)

    write_messages(path, messages(), storage=storage)
    return path


def walk(bag: Path):
    """Return the one walk of a bag and rosbags' own reading of it, as (topic, time, raw)."""
    scan = mcap_scan(bag)
    with AnyReader([bag]) as reader:
        one = reader.readers[0]
        wanted = list(reader.connections)
        walked = (sqlite3_walk(bag, one, wanted)
                  or (mcap_walk(bag, one, wanted, scan) if scan is not None else None))
        topic = {c.id: c.topic for c in wanted}
        theirs = [(c.topic, t, bytes(raw)) for c, t, raw in one.messages(connections=wanted)]
    if walked is None:
        return None, theirs
    ours = [(topic[c], t, bytes(raw))
            for c, t, raw in zip(walked.conn_ids, walked.times, walked.raws, strict=True)]
    return (ours, walked.counts_problem), theirs


@pytest.fixture(scope='module', params=['sqlite3', 'mcap'])
def shuffled(request, tmp_path_factory):
    return write_shuffled(tmp_path_factory.mktemp(request.param) / 'bag', request.param)


def test_one_walk_reads_what_rosbags_reads_in_its_order(shuffled):
    walked, theirs = walk(shuffled)
    assert walked is not None
    ours, problem = walked
    assert len(theirs) == COUNT and ours == theirs
    assert [t for _, t, _ in ours] == sorted(t for _, t, _ in ours)
    assert problem is None


def test_the_mcap_bag_has_chunks_that_overlap_in_time(tmp_path_factory):
    bag = write_shuffled(tmp_path_factory.mktemp('chunks') / 'bag', 'mcap')
    found = mcap_scan(bag)
    assert found is not None and len(found.chunks) >= 2
    spans = [(min(m[1] for m in ms), max(m[1] for m in ms)) for _, ms in found.chunks.values()]
    assert spans[1][0] < spans[0][1]
    data = next(bag.glob('*.mcap')).read_bytes()
    assert found.counts == mcap.topic_counts(data)


@pytest.mark.parametrize('field', ['total', 'file', 'topic'])
def test_one_walk_finds_the_count_problem_of_the_checks(shuffled, tmp_path, field):
    bag = tmp_path / 'bag'
    shutil.copytree(shuffled, bag)
    meta = bag / 'metadata.yaml'
    doc = yaml.safe_load(meta.read_text())
    info = doc['rosbag2_bagfile_information']
    target = {'total': info, 'file': info['files'][0],
              'topic': info['topics_with_message_count'][0]}[field]
    target['message_count'] += 2
    meta.write_text(yaml.safe_dump(doc))
    walked, _ = walk(bag)
    assert walked is not None
    assert walked[1] is not None and walked[1] == message_count_problem(bag)


def test_a_damaged_or_cut_mcap_file_is_left_to_rosbags_and_the_checks(tmp_path):
    bag = write_shuffled(tmp_path / 'bag', 'mcap')
    file = next(bag.glob('*.mcap'))
    data = file.read_bytes()
    assert mcap.scan(data) is not None
    at = data.index(struct.pack('<d', 500 * 1e-6)) + 3       # the x of message 500
    changed = data[:at] + bytes([data[at] ^ 1]) + data[at + 1:]
    assert mcap.crc_problems(changed) and mcap.scan(changed) is None
    assert mcap.scan(data[:len(data) // 2]) is None
    assert mcap.scan(data[:-1]) is None
    assert mcap.scan(b'not mcap') is None


def test_a_bag_of_two_storage_files_is_left_to_rosbags(shuffled, tmp_path):
    bag = tmp_path / 'bag'
    shutil.copytree(shuffled, bag)
    extra = next(p for p in bag.iterdir() if p.suffix in ('.db3', '.mcap'))
    shutil.copy(extra, bag / f'other{extra.suffix}')
    walked, theirs = walk(bag)
    assert walked is None and len(theirs) == COUNT
