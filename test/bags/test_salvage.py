"""Recovery of the readable part of damaged rosbag2 bags (sqlite3 and mcap), byte by byte.

Bags are written with the package's writer (real rosbags bags) and damaged on disk (cut
short, a zeroed 4 kB block as a bad sector leaves, scattered random bytes, a destroyed
chunk index); what is recovered is compared with what rosbags reads from the intact bag,
and the error must say which bytes are damaged and how many messages were read on either
side.
"""

from pathlib import Path
import random
import re
import struct
import zlib

from grasp_state_monitor.bags import mcap
from grasp_state_monitor.bags.reader import BagError, ContactSample, read_samples, TopicMap
from grasp_state_monitor.bags.salvage import (
    BagDamageError,
    iter_bag_samples,
    Recovery,
    salvage_messages,
)
from grasp_state_monitor.bags.writer import EPOCH_NS, joint_state, point_stamped, write_messages
import pytest
from rosbags.highlevel import AnyReader
import yaml

TOPICS = TopicMap.for_fingers(['finger'])
TOPIC = '/finger/contact/distal'
TYPE = 'geometry_msgs/msg/PointStamped'
JOINT = 'sensor_msgs/msg/JointState'
COUNT = 3000


def write_points(path: Path, storage: str, count: int = COUNT) -> Path:
    """Write ``count`` messages: at 1 kHz a joint state, a proximal and a distal contact.

    The distal contact of instant i is at x = i * 1e-5 m; the bag holds ``count`` messages.
    """
    def messages():
        for i in range(count // 3):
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
    with pytest.raises(BagDamageError, match=r'is damaged at bytes \d+ to \d+ \(.*cut short.*\): '
                                             r'\d+ messages were read before the damage; '
                                             f'\\d+ of {COUNT} are lost$') as info:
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
    with pytest.raises(BagDamageError, match=r'is damaged at bytes \d+ to \d+ \(the chunk fails '
                                             r'its CRC\): no message was read before the '
                                             f'damage, {COUNT} within it \\(they may be '
                                             'wrong\\)$') as info:
        got = []
        for sample in iter_bag_samples(bag, TOPICS):
            got.append(sample)
    assert len(got) == COUNT                      # what can be read is still read
    assert str(info.value).startswith(f'{bag}: {file.name} is damaged at bytes ')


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


def _ejection_bag(path: Path) -> tuple[Path, int]:
    """Write the 1 kHz set-2 closing ejection as a sqlite3 bag; return it and its count."""
    from grasp_state_monitor.bags import write_bag
    from grasp_state_monitor.sim import CATALOGUE, simulate

    run = simulate(CATALOGUE['set2_closing_ejection'], rate=1000.0)
    return path, sum(write_bag(run.samples, path, storage='sqlite3').values())


def _overwrite(bag: Path, at: int, data: bytes) -> None:
    file = storage_file(bag)
    content = bytearray(file.read_bytes())
    content[at:at + len(data)] = data
    file.write_bytes(bytes(content))


def test_a_damaged_index_that_gives_an_id_again_does_not_loop(tmp_path):
    # 512 zero bytes in the b-tree of this bag made 'WHERE id >= 2' return the row of id 0
    # first; the scan resumed behind itself and yielded the bag's messages without end.
    bag, written = _ejection_bag(tmp_path / 'bag')
    _overwrite(bag, 38369, bytes(512))
    got = []
    for message in salvage_messages(bag):
        got.append(message)
        assert len(got) <= written, 'the recovery gives more messages than the bag holds'
    assert len(got) > 0.99 * written


def test_a_record_length_that_claims_too_much_is_damage_not_an_error(tmp_path):
    # 0xff bytes here make sqlite raise MemoryError (its NOMEM) for a record's length
    bag, written = _ejection_bag(tmp_path / 'bag')
    _overwrite(bag, 54097, b'\xff' * 256)
    recovery = Recovery(bag)
    got = list(recovery)
    assert 0.99 * written < len(got) < written
    assert any(d.what == 'the page cannot be read' for d in recovery.damage)


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_a_bag_without_its_metadata_is_read_from_its_storage_file(tmp_path, storage):
    bag = write_points(tmp_path / 'bag', storage)
    intact = list(iter_bag_samples(bag, TOPICS))
    (bag / 'metadata.yaml').unlink()
    got = []
    with pytest.raises(BagError, match=r'the directory has no metadata\.yaml; 3000 '
                                       r'messages recovered from the readable part$'):
        for sample in iter_bag_samples(bag, TOPICS):
            got.append(sample)
    assert [repr(s) for s in got] == [repr(s) for s in intact]     # NaN == NaN


def test_a_storage_file_that_is_a_directory_is_named(tmp_path):
    bag, _ = _ejection_bag(tmp_path / 'bag')
    file = storage_file(bag)
    file.unlink()
    file.mkdir()
    recovery = Recovery(bag)
    assert list(recovery) == []
    assert [d.what for d in recovery.damage] == ['the file cannot be read (Is a directory)']


# -- damage in the middle: a bad sector, scattered bytes, a destroyed chunk index ----------

#: A bad sector: 4 kB of zeros.
BLOCK = 4096


def read_through(bag: Path) -> tuple[list, str | None]:
    """Return the samples read from a bag (with the recovery) and the error, None if none."""
    got = []
    try:
        for sample in iter_bag_samples(bag, TOPICS):
            got.append(sample)
    except BagError as exc:
        return got, str(exc)
    return got, None


def said_ranges(error: str) -> list[tuple[int, int]]:
    """Return the byte ranges ``(first, last)`` an error names."""
    return [(int(a), int(b)) for a, b in re.findall(r'at bytes (\d+) to (\d+)', error)]


def distal_x(samples: list) -> list[float]:
    return [s.x for s in samples if isinstance(s, ContactSample) and s.which == 'distal']


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_a_zeroed_block_loses_only_the_messages_it_held(tmp_path, storage):
    bag = copy_bag(write_points(tmp_path / 'src', storage), tmp_path / 'bag')
    file = storage_file(bag)
    data = bytearray(file.read_bytes())
    start = len(data) // 2 // BLOCK * BLOCK
    data[start:start + BLOCK] = bytes(BLOCK)
    file.write_bytes(bytes(data))
    got, error = read_through(bag)
    per_message = len(data) / COUNT
    assert len(got) >= COUNT - 2 * BLOCK / per_message        # before: 0.6 COUNT (mcap)
    x = distal_x(got)
    assert x == sorted(x) and len(set(x)) == len(x)           # in order, none doubled
    assert set(x) <= {i * 1e-5 for i in range(COUNT // 3)}
    assert error is not None and error.startswith(f'{bag}: {file.name} is damaged at bytes ')
    (first, last), *_ = said_ranges(error)
    assert first <= start and start + BLOCK - 1 <= last < first + 2 * BLOCK
    before, after = (int(n) for n in re.search(
        r'(\d+) messages were read before the damage and (\d+) after it', error).groups())
    left = re.search(r'\((\d+) of them cannot be decoded', error)
    assert before + after - (int(left.group(1)) if left else 0) == len(got)
    assert before > 0.3 * COUNT and after > 0.3 * COUNT
    assert error.endswith(f'; {COUNT - len(got)} of {COUNT} are lost')
    assert 'Error' not in error and 'after 0 messages' not in error


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
@pytest.mark.parametrize('seed', [11, 12])
def test_scattered_random_bytes_lose_little_and_are_said(tmp_path, storage, seed):
    bag = copy_bag(write_points(tmp_path / 'src', storage), tmp_path / 'bag')
    file = storage_file(bag)
    data = bytearray(file.read_bytes())
    rng = random.Random(seed)
    for at in rng.sample(range(len(data) // 4, 3 * len(data) // 4), 24):
        data[at] = rng.randrange(256)
    file.write_bytes(bytes(data))
    got, error = read_through(bag)
    assert len(got) >= 0.97 * COUNT
    assert error is not None and error.startswith(f'{bag}: ')
    if storage == 'mcap':
        assert 'fails its CRC' in error           # the damaged chunk is named
    assert 'Error' not in error


def chunk_offsets(bag: Path) -> list[tuple[int, int]]:
    """Return ``(offset, end)`` of the chunks of a bag's mcap file (from its index)."""
    with AnyReader([bag]) as reader:
        chunks = reader.readers[0].storage.storages[0].chunks
        return [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length) for c in chunks]


def copy_chunked(src: Path, dst: Path) -> tuple[list, list, Path, bytearray]:
    """Copy an mcap bag of several chunks; return its messages, chunks, copy and bytes."""
    expected = raw_messages(src)
    chunks = chunk_offsets(src)
    assert len(chunks) >= 2
    bag = copy_bag(src, dst)
    return expected, chunks, bag, bytearray(storage_file(bag).read_bytes())


@pytest.mark.parametrize('index', ['intact', 'destroyed'])
def test_a_damaged_chunk_loses_only_its_own_messages(tmp_path, index):
    """The chunk index locates every chunk; without it, the walk finds the next chunk."""
    expected, chunks, bag, data = copy_chunked(write_points(tmp_path / 'src', 'mcap', 12_000),
                                               tmp_path / 'bag')
    file = storage_file(bag)
    offset = chunks[1][0]
    data[offset:offset + 64] = bytes(64)                     # its header: it cannot be read
    if index == 'destroyed':
        data[chunks[-1][1] + 64:-16] = bytes(len(data) - 16 - chunks[-1][1] - 64)
    file.write_bytes(bytes(data))
    recovery = Recovery(bag)
    got = list(recovery)
    lost = len(expected) - len(got)
    assert 0 < lost < len(expected) // 2
    found = set(got)
    kept = [m for m in expected if m in found]
    assert kept == got                                      # the others, in order, intact
    said = recovery.describe()
    assert said is not None and said.startswith(f'{file.name} is damaged at bytes {offset} ')
    assert f'{lost} of {len(expected)} are lost' in said


def test_a_damaged_compressed_chunk_is_lost_whole_and_alone(tmp_path):
    """Compressed (zstd) chunks, as rosbags' storage compression writes them."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    src = tmp_path / 'zstd'
    writer = Writer(src, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection(TOPIC, TYPE, typestore=store)
        for i in range(16_000):
            t = EPOCH_NS + i * 1_000_000
            writer.write(conn, t, store.serialize_cdr(point_stamped(t, 'f', i * 1e-5), TYPE))
    mcap.write_crcs(storage_file(src))          # as rosbag2 does (rosbags writes none)
    expected, chunks, bag, data = copy_chunked(src, tmp_path / 'bag')
    file = storage_file(bag)
    offset, end = chunks[0]
    middle = (offset + end) // 2
    data[middle:middle + 256] = bytes(256)
    file.write_bytes(bytes(data))
    recovery = Recovery(bag)
    got = list(recovery)
    error = recovery.describe()
    with AnyReader([src]) as reader:
        info = next(c for c in reader.readers[0].storage.storages[0].chunks
                    if c.chunk_start_offset == offset)
        in_second = sum(info.channel_count.values())
    found = set(got)
    assert got == [m for m in expected if m in found]
    assert len(got) == len(expected) - in_second             # that chunk, and only it
    assert error is not None and re.search(
        f'is damaged at bytes {offset} to {end - 1} \\(the (compressed )?chunk (cannot be '
        'decompressed|fails its CRC)\\)', error)
    assert error.endswith(f'; {in_second} of {len(expected)} are lost')


def test_an_mcap_file_cut_at_its_end_or_head_says_so_in_words(tmp_path):
    bag = write_points(tmp_path / 'intact', 'mcap')
    data = storage_file(bag).read_bytes()
    cut = copy_damaged(bag, tmp_path / 'cut', 1.0)
    storage_file(cut).write_bytes(data[:-8])           # the closing magic is gone
    got = []
    with pytest.raises(BagError) as info:
        for sample in iter_bag_samples(cut, TOPICS):
            got.append(sample)
    said = str(info.value)
    assert len(got) == COUNT
    assert said == (f'{cut}: cannot open bag: the mcap file does not end as an mcap file '
                    'does: it was cut short, or its last bytes are damaged; '
                    f'{COUNT} messages recovered from the readable part')
    head = copy_damaged(bag, tmp_path / 'head', 1.0)
    storage_file(head).write_bytes(b'XXXXXXXX' + data[8:])    # the opening magic is gone
    with pytest.raises(BagError, match=r'the file does not begin as an mcap file does: it is '
                                       r'not an mcap file, or its first bytes are damaged$'):
        list(iter_bag_samples(head, TOPICS))


@pytest.mark.parametrize('text, said', [
    ('', 'its metadata.yaml is empty'),
    ('foo: 1\n', 'its metadata.yaml is not rosbag2 metadata (rosbags: A metadata key is '
                 "missing KeyError('rosbag2_bagfile_information').)"),
])
def test_a_metadata_file_rosbags_refuses_is_named_and_the_storage_read(tmp_path, text, said):
    bag = write_points(tmp_path / 'bag', 'sqlite3')
    intact = list(iter_bag_samples(bag, TOPICS))
    (bag / 'metadata.yaml').write_text(text)     # rosbags: "'NoneType' object is not ..."
    got = []
    with pytest.raises(BagError) as info:
        for sample in iter_bag_samples(bag, TOPICS):
            got.append(sample)
    assert str(info.value) == (f'{bag}: cannot open bag: {said}; {COUNT} messages recovered '
                               'from the readable part')
    assert [repr(s) for s in got] == [repr(s) for s in intact]
