"""rosbags' reader with the types of definitions met before reused: the same reader, once.

Bags are written with the package's writer (real rosbags bags); what
:class:`~grasp_state_monitor.bags.opening.TypesOnceReader` opens is compared with what
rosbags' own :class:`~rosbags.highlevel.AnyReader` opens of the same bag.
"""

from pathlib import Path
import re

from grasp_state_monitor.bags.opening import TypesOnceReader
from grasp_state_monitor.bags.writer import EPOCH_NS, joint_state, point_stamped, write_messages
import pytest
from rosbags.highlevel import AnyReader, AnyReaderError

JOINT = 'sensor_msgs/msg/JointState'
POINT = 'geometry_msgs/msg/PointStamped'


def write_small(path: Path, storage: str = 'sqlite3', offset: float = 0.0) -> Path:
    """Write 30 joint states and contacts (values shifted by ``offset``)."""
    def messages():
        for i in range(30):
            t = EPOCH_NS + i * 1_000_000
            yield ('/joint_states', JOINT, t,
                   joint_state(t, ['a', 'b'], [0.1 + offset, i * 1e-3], [0.0, 0.0],
                               [0.0, 0.0]))
            yield '/finger/contact/distal', POINT, t, point_stamped(t, 'f', offset + i * 1e-4)

    write_messages(path, messages(), storage=storage)
    return path


def opened(reader_type, bag):
    """Return what a reader opens of a bag: connections, types, messages and the typestore."""
    with reader_type([bag]) as reader:
        conns = [(c.id, c.topic, c.msgtype, c.msgcount, c.digest) for c in reader.connections]
        raws = [(c.topic, t, raw) for c, t, raw in reader.messages()]
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                   reader.messages(connections=[c for c in reader.connections
                                                if c.msgtype == POINT])]
        return conns, dict(reader.typestore.fielddefs), raws, decoded, reader.typestore


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_a_second_bag_of_the_same_types_reuses_the_first_ones_typestore(tmp_path, storage):
    first = write_small(tmp_path / 'first', storage)
    second = write_small(tmp_path / 'second', storage, offset=0.5)
    got1, got2 = opened(TypesOnceReader, first), opened(TypesOnceReader, second)
    assert got2[4] is got1[4]
    for bag, got in ((first, got1), (second, got2)):
        want = opened(AnyReader, bag)
        assert got[:3] == want[:3]
        assert [m.point.x for m in got[3]] == [m.point.x for m in want[3]]
        assert len(got[2]) == 60
    assert got2[3][-1].point.x == pytest.approx(0.5 + 29e-4)


def test_a_bag_whose_type_hash_is_wrong_is_refused_every_time(tmp_path):
    good = write_small(tmp_path / 'good')
    bad = write_small(tmp_path / 'bad')
    meta = bad / 'metadata.yaml'
    text, changed = re.subn(rf'(type: {POINT}\s+type_description_hash:\s+)RIHS01_\w+',
                            rf'\g<1>RIHS01_{"1" * 64}', meta.read_text(encoding='utf-8'))
    assert changed == 1
    meta.write_text(text, encoding='utf-8')
    opened(TypesOnceReader, good)
    with pytest.raises(AnyReaderError, match='hash mismatch') as rosbags_error:
        AnyReader([bad]).open()
    for _ in range(2):
        with pytest.raises(AnyReaderError) as info:
            TypesOnceReader([bad]).open()
        assert str(info.value) == str(rosbags_error.value)
    assert opened(TypesOnceReader, good)[:3] == opened(AnyReader, good)[:3]


def test_the_first_bag_of_a_process_is_opened_once(tmp_path, monkeypatch):
    """Nothing kept yet: rosbags' own open, once; a later bag is opened twice, to compare."""
    from grasp_state_monitor.bags import opening
    from rosbags.rosbag2.reader import Reader

    first = write_small(tmp_path / 'first')
    second = write_small(tmp_path / 'second', offset=0.5)
    opens = []
    real = Reader.open

    def counted(self):
        opens.append(self)
        return real(self)

    monkeypatch.setattr(opening, '_TYPESTORES', {})
    monkeypatch.setattr(Reader, 'open', counted)
    got1 = opened(TypesOnceReader, first)
    assert len(opens) == 1
    got2 = opened(TypesOnceReader, second)
    assert len(opens) == 2 and got2[4] is got1[4]
    assert got1[:3] == opened(AnyReader, first)[:3]
