"""Recovery of the readable part of damaged rosbag2 bags (sqlite3 and mcap), byte by byte.

Bags are written with the package's writer (real rosbags bags) and damaged on disk; what is
recovered is compared with what rosbags reads from the intact bag.
"""

from pathlib import Path

from grasp_state_monitor.bags.reader import BagError, ContactSample, read_samples, TopicMap
from grasp_state_monitor.bags.salvage import iter_bag_samples, salvage_messages
from grasp_state_monitor.bags.writer import EPOCH_NS, point_stamped, write_messages
import pytest
from rosbags.highlevel import AnyReader

TOPICS = TopicMap.for_fingers(['finger'])
TOPIC = '/finger/contact/distal'
TYPE = 'geometry_msgs/msg/PointStamped'
COUNT = 3000


def write_points(path: Path, storage: str) -> Path:
    """Write COUNT distal contacts at 1 kHz, x = i * 1e-5 m, and return the bag."""
    messages = ((TOPIC, TYPE, EPOCH_NS + i * 1_000_000,
                 point_stamped(EPOCH_NS + i * 1_000_000, 'finger_distal', i * 1e-5))
                for i in range(COUNT))
    write_messages(path, messages, storage=storage)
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
    assert all(isinstance(s, ContactSample) for s in got)
    assert [s.x for s in got] == pytest.approx([i * 1e-5 for i in range(len(got))])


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
