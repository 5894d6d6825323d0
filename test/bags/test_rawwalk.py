"""One walk of a bag's storage, piece by piece: the raw messages in rosbags' order, checked.

Bags are written with the package's writer (real rosbags bags); what the walk reads, in
pieces of any size, is compared, message for message and in order, with what rosbags' own
reader yields, and its count check with
:func:`~grasp_state_monitor.bags.integrity.message_count_problem`.
"""

import itertools
from pathlib import Path
import shutil
import struct

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.integrity import message_count_problem
from grasp_state_monitor.bags.rawwalk import (
    _clusters,
    COUNTS_DIFFER,
    mcap_pieces,
    PieceSizes,
    RawPiece,
    rosbags_pieces,
    sqlite3_pieces,
)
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


def walk(bag: Path, size: int = 5000, kind=None):
    """Return the walk of a bag and rosbags' own reading of it, as (topic, time, raw).

    The walk is ``(messages, refusal or None, piece sizes)``, None if the bag is not one it
    takes; ``kind`` forces rosbags' own walk.
    """
    with AnyReader([bag]) as reader:
        one = reader.readers[0]
        wanted = list(reader.connections)
        if kind is None:
            pieces = (sqlite3_pieces(bag, one, wanted, size)
                      or mcap_pieces(bag, one, wanted, size))
        else:
            pieces = rosbags_pieces(bag, one, wanted, size)
        topic = {c.id: c.topic for c in wanted}
        ours, refusal, sizes = [], None, []
        for piece in pieces or ():
            assert refusal is None, 'a piece after the refusal'
            if isinstance(piece, str):
                refusal = piece
                continue
            assert isinstance(piece, RawPiece)
            sizes.append(len(piece))
            ours += [(topic[c], t, bytes(raw))
                     for c, t, raw in zip(piece.conn_ids, piece.times, piece.raws, strict=True)]
        theirs = [(c.topic, t, bytes(raw)) for c, t, raw in one.messages(connections=wanted)]
    if pieces is None:
        return None, theirs
    return (ours, refusal, sizes), theirs


def write_in_order(path: Path) -> Path:
    """Write COUNT messages in time order, three at each instant (1 kHz), as a recorder does."""
    def messages():
        for i in range(COUNT):
            t = EPOCH_NS + i // 3 * 1_000_000
            topic = ('/joint_states', '/finger/contact/proximal', '/finger/contact/distal')[i % 3]
            if i % 3 == 0:
                yield topic, JOINT, t, joint_state(t, ['finger_joint_1', 'finger_joint_2'],
                                                   [0.1, i * 1e-6], [0.0, 0.0], [0.0, 0.0])
            else:
                yield topic, POINT, t, point_stamped(t, 'frame', i * 1e-6)

    write_messages(path, messages(), storage='mcap')
    return path


@pytest.fixture(scope='module', params=['sqlite3', 'mcap'])
def shuffled(request, tmp_path_factory):
    return write_shuffled(tmp_path_factory.mktemp(request.param) / 'bag', request.param)


@pytest.mark.parametrize('size', [1, 997, 5000, COUNT + 1])
def test_one_walk_reads_what_rosbags_reads_in_its_order(shuffled, size):
    walked, theirs = walk(shuffled, size)
    assert walked is not None
    ours, refusal, sizes = walked
    assert len(theirs) == COUNT and ours == theirs
    assert [t for _, t, _ in ours] == sorted(t for _, t, _ in ours)
    assert refusal is None
    assert sizes[:-1] == [size] * (len(sizes) - 1) and 0 < sizes[-1] <= size


def test_rosbags_own_walk_reads_the_same_in_pieces(shuffled):
    walked, theirs = walk(shuffled, 4096, kind='rosbags')
    assert walked is not None and walked[0] == theirs and walked[1] is None
    assert walked[2] == [4096] * (COUNT // 4096) + [COUNT % 4096]


@pytest.mark.parametrize('kind', [None, 'rosbags'])
def test_the_first_pieces_grow_from_a_short_one(shuffled, kind):
    """PieceSizes(5000, first=300): 300, 600, 1200, 2400, 4800, then 5000; the same messages."""
    walked, theirs = walk(shuffled, PieceSizes(5000, first=300), kind)
    assert walked is not None and walked[0] == theirs and walked[1] is None
    ramp = [300, 600, 1200, 2400, 4800]
    rest = COUNT - sum(ramp)
    assert walked[2] == ramp + [5000] * (rest // 5000) + [rest % 5000]


def test_the_mcap_bag_has_chunks_that_overlap_in_time(tmp_path_factory):
    bag = write_shuffled(tmp_path_factory.mktemp('chunks') / 'bag', 'mcap')
    file = next(bag.glob('*.mcap'))
    found = mcap.ChunkWalk(file, range(1 << 16))
    chunks = list(found)
    assert found.problem is None and len(chunks) >= 2
    spans = [(min(m[1] for m in ms), max(m[1] for m in ms)) for _, _, ms in chunks]
    assert spans[1][0] < spans[0][1]
    assert found.counts == mcap.topic_counts(file.read_bytes()) == mcap.topic_counts(file)
    assert sum(found.counts.values()) == COUNT


def test_chunks_that_meet_at_one_instant_are_walked_one_at_a_time(tmp_path):
    """An instant's messages split between two chunks: each chunk is still a group alone."""
    bag = write_in_order(tmp_path / 'bag')
    with AnyReader([bag]) as reader:
        chunks = reader.readers[0].storage.storages[0].chunks
        assert len(chunks) >= 2
        assert any(a.message_end_time == b.message_start_time
                   for a, b in itertools.pairwise(chunks))
        assert _clusters(chunks) == [[c.chunk_start_offset] for c in chunks]
    walked, theirs = walk(bag, 1000)
    assert walked is not None and walked[0] == theirs and walked[1] is None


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
    assert message_count_problem(bag) is not None
    for kind in (None, 'rosbags'):
        walked, _ = walk(bag, kind=kind)
        assert walked is not None and walked[1] == COUNTS_DIFFER


def test_a_damaged_or_cut_mcap_file_is_refused_by_the_walk(tmp_path):
    bag = write_shuffled(tmp_path / 'bag', 'mcap')
    file = next(bag.glob('*.mcap'))
    data = file.read_bytes()
    at = data.index(struct.pack('<d', 500 * 1e-6)) + 3       # the x of message 500
    changed = data[:at] + bytes([data[at] ^ 1]) + data[at + 1:]
    assert mcap.crc_problems(changed) and mcap.crc_problems(data) == []
    assert mcap.crc_problems(changed) == mcap.crc_problems(_written(tmp_path / 'c', changed))
    walks = {}
    for name, content in (('changed', changed), ('half', data[:len(data) // 2]),
                          ('cut', data[:-1]), ('not', b'not mcap'), ('intact', data)):
        found = mcap.ChunkWalk(_written(tmp_path / name, content), {1, 2, 3})
        list(found)
        walks[name] = found
    assert walks['intact'].problem is None
    assert walks['changed'].crc_failed and 'fails its CRC' in walks['changed'].problem
    assert 'beyond the end' in walks['half'].problem
    assert 'mcap magic' in walks['cut'].problem and 'mcap magic' in walks['not'].problem
    file.write_bytes(changed)
    with AnyReader([bag]) as reader:
        items = list(mcap_pieces(bag, reader.readers[0], reader.connections, 5000))
    assert items[-1] == 'an mcap CRC fails'
    assert all(isinstance(item, RawPiece) for item in items[:-1])


def _written(path: Path, content: bytes) -> Path:
    path.write_bytes(content)
    return path


def test_a_bag_of_two_storage_files_is_left_to_rosbags(shuffled, tmp_path):
    bag = tmp_path / 'bag'
    shutil.copytree(shuffled, bag)
    extra = next(p for p in bag.iterdir() if p.suffix in ('.db3', '.mcap'))
    shutil.copy(extra, bag / f'other{extra.suffix}')
    walked, theirs = walk(bag)
    assert walked is None and len(theirs) == COUNT
