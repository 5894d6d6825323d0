"""Recovery of the readable part of damaged rosbag2 bags (sqlite3 and mcap), byte by byte.

Bags are written with the package's writer (real rosbags bags) and damaged on disk; what is
recovered is compared with what rosbags reads from the intact bag.
"""

from pathlib import Path
import struct
import zlib

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.reader import BagError, ContactSample, read_samples, TopicMap
from grasp_state_monitor.bags.salvage import iter_bag_samples, salvage_messages
from grasp_state_monitor.bags.writer import EPOCH_NS, joint_state, point_stamped, write_messages
import pytest
from rosbags.highlevel import AnyReader
import yaml

TOPICS = TopicMap.for_fingers(['finger'])
TOPIC = '/finger/contact/distal'
TYPE = 'geometry_msgs/msg/PointStamped'
JOINT = 'sensor_msgs/msg/JointState'
COUNT = 3000


def write_points(path: Path, storage: str) -> Path:
    """Write COUNT messages: at 1 kHz a joint state, a proximal and a distal contact.

    The distal contact of instant i is at x = i * 1e-5 m; the bag holds COUNT messages.
    """
    def messages():
        for i in range(COUNT // 3):
            t = EPOCH_NS + i * 1_000_000
            yield ('/joint_states', JOINT, t,
                   joint_state(t, ['finger_joint_1', 'finger_joint_2'], [0.1, 0.2], [0.0, 0.0],
                               [0.0, 0.0]))
            yield ('/finger/contact/proximal', TYPE, t, point_stamped(t, 'finger_proximal',
                                                                      float('nan')))
            yield (TOPIC, TYPE, t, point_stamped(t, 'finger_distal', i * 1e-5))

    write_messages(path, messages(), storage=storage)
    return path


def raw_messages(bag: Path) -> list[tuple[str, str, int, bytes]]:
    """Return what rosbags reads from an intact bag, as salvage_messages yields it."""
    with AnyReader([bag]) as reader:
        return [(c.topic, c.msgtype, t, bytes(data))
                for c, t, data in reader.messages(connections=reader.connections)]


def storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if p.suffix in ('.db3', '.mcap'))


@pytest.fixture(scope='module', params=['sqlite3', 'mcap'])
def intact(request, tmp_path_factory):
    bag = write_points(tmp_path_factory.mktemp(request.param) / 'bag', request.param)
    return bag, raw_messages(bag)


def copy_damaged(intact_bag: Path, dst: Path, fraction: float) -> Path:
    """Copy a bag with its storage file truncated to ``fraction`` of its size."""
    dst.mkdir()
    for p in intact_bag.iterdir():
        dst.joinpath(p.name).write_bytes(p.read_bytes())
    file = storage_file(dst)
    data = file.read_bytes()
    file.write_bytes(data[:int(len(data) * fraction)])
    return dst


def test_intact_bag_is_recovered_whole(intact):
    bag, expected = intact
    assert len(expected) == COUNT
    assert list(salvage_messages(bag)) == expected


def test_truncated_bag_gives_a_prefix_of_its_messages(intact, tmp_path):
    bag, expected = intact
    damaged = copy_damaged(bag, tmp_path / 'bag', 0.6)
    with pytest.raises(BagError):
        list(read_samples(damaged, TOPICS))
    got = list(salvage_messages(damaged))
    assert 0.3 * COUNT < len(got) < COUNT
    assert got == expected[:len(got)]


def test_reading_falls_back_on_the_recovery_and_says_so(intact, tmp_path):
    bag, _ = intact
    damaged = copy_damaged(bag, tmp_path / 'bag', 0.6)
    got = []
    with pytest.raises(BagError, match='more messages recovered from the readable part') as info:
        for sample in iter_bag_samples(damaged, TOPICS):
            got.append(sample)
    assert str(info.value).startswith(f'{damaged}: ')
    assert len(got) > 0.3 * COUNT
    distal = [s.x for s in got if isinstance(s, ContactSample) and s.which == 'distal']
    assert distal == pytest.approx([i * 1e-5 for i in range(len(distal))])


def test_bag_without_storage_file_is_named(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagError, match=f'^{tmp_path / "bag"}: no .db3 or .mcap storage file'):
        list(salvage_messages(tmp_path / 'bag'))


@pytest.mark.parametrize('name', ['bag_0.db3', 'bag_0.mcap'])
def test_storage_file_of_another_format_gives_nothing(tmp_path, name):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / name).write_bytes(b'not a storage file' * 100)
    assert list(salvage_messages(bag)) == []


# -- damage that rosbags does not notice ----------------------------------------------------


def copy_bag(intact_bag: Path, dst: Path) -> Path:
    dst.mkdir()
    for p in intact_bag.iterdir():
        dst.joinpath(p.name).write_bytes(p.read_bytes())
    return dst


def test_written_mcap_files_carry_chunk_and_data_section_crcs(tmp_path):
    bag = write_points(tmp_path / 'bag', 'mcap')
    data = storage_file(bag).read_bytes()
    crcs = []
    for offset, op, rec, _ in mcap.records(data, len(mcap.MAGIC)):
        if op == mcap.OP_CHUNK:
            crcs.append(mcap.read_chunk(rec).crc)
        elif op == mcap.OP_DATA_END:
            crcs.append(struct.unpack_from('<I', rec, 0)[0])
            assert crcs[-1] == zlib.crc32(data[:offset])
    assert len(crcs) >= 2 and all(crcs)
    assert mcap.crc_problems(data) == []


def test_a_changed_byte_in_an_mcap_chunk_fails_its_crc(tmp_path):
    bag = copy_bag(write_points(tmp_path / 'src', 'mcap'), tmp_path / 'bag')
    file = storage_file(bag)
    data = bytearray(file.read_bytes())
    at = data.index(struct.pack('<d', 500 * 1e-5))         # the x of instant 500
    data[at + 3] ^= 0x01
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r'chunk at byte \d+ .* fails its CRC, so the messages '
                                       'read from it may be wrong$') as info:
        got = []
        for sample in iter_bag_samples(bag, TOPICS):
            got.append(sample)
    assert len(got) == COUNT                      # what can be read is still read
    assert str(info.value).startswith(f'{bag}: ')
    assert f'; {file.name}: chunk at byte ' in str(info.value)


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
@pytest.mark.parametrize('field', ['total', 'file', 'topic'])
def test_a_wrong_message_count_in_the_metadata_is_reported(tmp_path, storage, field):
    bag = copy_bag(write_points(tmp_path / 'src', storage), tmp_path / 'bag')
    meta = bag / 'metadata.yaml'
    doc = yaml.safe_load(meta.read_text())
    info = doc['rosbag2_bagfile_information']
    target = {'total': info, 'file': info['files'][0],
              'topic': info['topics_with_message_count'][0]}[field]
    held = target['message_count']
    target['message_count'] = held + 2
    meta.write_text(yaml.safe_dump(doc))
    got = []
    with pytest.raises(BagError, match=f'metadata.yaml says {held + 2} messages.* '
                                       f'\\(the storage holds {held}\\)'):
        for sample in iter_bag_samples(bag, TOPICS):
            got.append(sample)
    assert len(got) == COUNT                      # every message was read first


def test_sqlite3_recovery_goes_on_after_damaged_pages(tmp_path):
    bag = write_points(tmp_path / 'src', 'sqlite3')
    expected = raw_messages(bag)
    damaged = copy_bag(bag, tmp_path / 'bag')
    file = storage_file(damaged)
    data = bytearray(file.read_bytes())
    at = len(data) // 4
    data[at:at + 256] = b'\xff' * 256
    file.write_bytes(bytes(data))
    got = list(salvage_messages(damaged))
    assert len(got) > 0.95 * COUNT                # before: the rows before the damage only
    assert got[-1] == expected[-1]
    # sqlite3 has no checksums: a row whose bytes were overwritten comes back changed.
    position = {m: i for i, m in enumerate(expected)}
    kept = [position[m] for m in got if m in position]
    assert kept == sorted(kept) and len(got) - len(kept) <= 3
