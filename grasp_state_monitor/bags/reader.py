"""Read grasp inputs from recorded bags with rosbags' AnyReader.

Reads rosbag2 (sqlite3 and mcap storage) and ROS 1 bags. The topics and joint names are
configurable (other people's bags use other names): a :class:`TopicMap` says which topic
carries the joint states, which carry each finger's proximal and distal contacts, and which
carries ``/clock``. Messages are converted to plain samples that the ROS-free supervisor
consumes, so the offline replay drives exactly the same code path as the live node.

Every failure raises :class:`BagError`, whose message names the bag and the problem: a
missing or unreadable bag, a topic that the bag does not have, a message type that no
typestore here knows or that is not the expected one, a truncated or corrupt message.
Samples read before a failure have already been yielded, so a caller keeps them.
Times are in seconds (float) at this interface; bag timestamps are nanoseconds.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
import contextlib
from dataclasses import dataclass, field
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.errors import GraspStateError

__all__ = [
    'BagError',
    'ClockSample',
    'ContactSample',
    'ImuSample',
    'JointSample',
    'TactileSample',
    'TopicMap',
    'missing_bag',
    'read_samples',
    'samples_from_cdr',
]

JOINT_STATE = 'sensor_msgs/msg/JointState'
POINT_STAMPED = 'geometry_msgs/msg/PointStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'
IMAGE = 'sensor_msgs/msg/Image'
IMU = 'sensor_msgs/msg/Imu'
# ROS 1 names of the same types, as AnyReader reports them for ROS 1 bags.
_ALIASES = {
    'sensor_msgs/msg/JointState': JOINT_STATE,
    'geometry_msgs/msg/PointStamped': POINT_STAMPED,
    'rosgraph_msgs/msg/Clock': CLOCK,
    'sensor_msgs/msg/Image': IMAGE,
    'sensor_msgs/msg/Imu': IMU,
}


class BagError(GraspStateError):
    """A bag cannot be read (fully): the message names the bag and the problem."""


@dataclass(frozen=True)
class TopicMap:
    """Where a bag keeps the inputs of the grasp monitor.

    Attributes:
        joint_states: Topic of sensor_msgs/JointState.
        contacts: Per finger, the (proximal, distal) geometry_msgs/PointStamped topics.
        clock: Topic of rosgraph_msgs/Clock ('' to ignore it).
        tactile: Per finger read from its actuator and a tactile pad, the topic of its
            sensor_msgs/Image pressure frames (such a finger has no contact topics).
        imu: Per such finger whose pad has an IMU, the topic of its sensor_msgs/Imu
            (optional in a bag, as the clock is).
    """

    joint_states: str = '/joint_states'
    contacts: Mapping[str, tuple[str, str]] = field(
        default_factory=lambda: {'finger': ('/finger/contact/proximal',
                                            '/finger/contact/distal')})
    clock: str = '/clock'
    tactile: Mapping[str, str] = field(default_factory=dict)
    imu: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def for_fingers(cls, fingers: Sequence[str], overrides: Mapping[str, Any] | None = None,
                    tactile: Mapping[str, str] | None = None,
                    imu: Mapping[str, str] | None = None) -> TopicMap:
        """Return the default topics of the named fingers, with optional overrides.

        ``overrides`` is the mapping of a ``--topics-from`` YAML file::

            joint_states: /hand/joint_states
            clock: /clock
            fingers:
              finger: {proximal: /tactile/prox, distal: /tactile/dist}

        ``tactile`` maps the fingers read from a tactile pad to its topic, ``imu`` those
        whose pad has an IMU to its topic.

        Raises:
            BagError: if the overrides name an unknown key or finger.
        """
        o = dict(overrides or {})
        pads = {name: _topic(topic) for name, topic in (tactile or {}).items()}
        unknown = sorted(set(o) - {'joint_states', 'clock', 'fingers'})
        if unknown:
            raise BagError(f'topic map: unknown key {unknown[0]!r} '
                           '(expected joint_states, clock, fingers)')
        per = o.get('fingers') or {}
        if not isinstance(per, Mapping):
            raise BagError('topic map: fingers must be a mapping of finger -> topics')
        extra = sorted(set(per) - set(fingers))
        if extra:
            raise BagError(f'topic map: finger {extra[0]!r} is not in the configuration '
                           f'(fingers: {", ".join(fingers)})')
        contacts = {}
        for name in fingers:
            if name in pads:
                continue
            t = per.get(name) or {}
            if not isinstance(t, Mapping):
                raise BagError(f'topic map: fingers.{name} must be a mapping of proximal and '
                               f'distal topics (got {t!r:.40})')
            contacts[name] = (_topic(t.get('proximal', f'/{name}/contact/proximal')),
                              _topic(t.get('distal', f'/{name}/contact/distal')))
        return cls(_topic(o.get('joint_states', '/joint_states')), contacts,
                   _topic(o.get('clock', '/clock'), allow_empty=True), pads,
                   {name: _topic(topic) for name, topic in (imu or {}).items()})

    def expected(self) -> dict[str, str]:
        """Topic -> expected message type."""
        out = {self.joint_states: JOINT_STATE}
        for prox, dist in self.contacts.values():
            out[prox] = POINT_STAMPED
            out[dist] = POINT_STAMPED
        for topic in self.tactile.values():
            out[topic] = IMAGE
        for topic in self.imu.values():
            out[topic] = IMU
        if self.clock:
            out[self.clock] = CLOCK
        return out


def _topic(value: Any, allow_empty: bool = False) -> str:
    if not isinstance(value, str) or (not value and not allow_empty):
        raise BagError(f'topic map: a topic must be a non-empty string (got {value!r})')
    return value if not value or value.startswith('/') else '/' + value


@dataclass(frozen=True, slots=True)
class JointSample:
    """One JointState message: names, positions (rad), velocities (rad/s), efforts (N m)."""

    stamp: float
    names: tuple[str, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    efforts: tuple[float, ...]
    receive: float


@dataclass(frozen=True, slots=True)
class ContactSample:
    """One contact message: location x along the phalanx (NaN = no contact)."""

    stamp: float
    finger: str
    which: str  # 'proximal' or 'distal'
    x: float
    frame_id: str
    receive: float


@dataclass(frozen=True, slots=True)
class TactileSample:
    """One tactile pad frame (sensor_msgs/Image): its layout and raw taxel bytes."""

    stamp: float
    finger: str
    height: int
    width: int
    encoding: str
    is_bigendian: bool
    step: int
    data: bytes
    frame_id: str
    receive: float


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One tactile pad IMU sample (sensor_msgs/Imu): gyroscope (rad/s), accelerometer (m/s^2)."""

    stamp: float
    finger: str
    angular_velocity: tuple[float, float, float]
    linear_acceleration: tuple[float, float, float]
    frame_id: str
    receive: float


@dataclass(frozen=True, slots=True)
class ClockSample:
    """One /clock message (s)."""

    stamp: float
    receive: float


Sample = JointSample | ContactSample | TactileSample | ImuSample | ClockSample


def _stamp(header: Any, fallback: float) -> float:
    s = header.stamp.sec + header.stamp.nanosec * 1e-9
    return s if s > 0.0 else fallback


class _Samples:
    """Turns deserialized messages of the mapped topics into samples."""

    def __init__(self, topics: TopicMap) -> None:
        self.topics = topics
        self.contact_of: dict[str, tuple[str, str]] = {}
        for finger, (prox, dist) in topics.contacts.items():
            self.contact_of[prox] = (finger, 'proximal')
            self.contact_of[dist] = (finger, 'distal')
        self.tactile_of = {topic: finger for finger, topic in topics.tactile.items()}
        self.imu_of = {topic: finger for finger, topic in topics.imu.items()}

    def __call__(self, topic: str, msg: Any, receive: float) -> Sample:
        if topic == self.topics.joint_states:
            return JointSample(_stamp(msg.header, receive), tuple(msg.name),
                               tuple(float(v) for v in msg.position),
                               tuple(float(v) for v in msg.velocity),
                               tuple(float(v) for v in msg.effort), receive)
        where = self.contact_of.get(topic)
        if where is not None:
            return ContactSample(_stamp(msg.header, receive), where[0], where[1],
                                 float(msg.point.x), str(msg.header.frame_id), receive)
        pad = self.tactile_of.get(topic)
        if pad is not None:
            return TactileSample(_stamp(msg.header, receive), pad, int(msg.height),
                                 int(msg.width), str(msg.encoding), bool(msg.is_bigendian),
                                 int(msg.step), bytes(msg.data), str(msg.header.frame_id),
                                 receive)
        imu = self.imu_of.get(topic)
        if imu is not None:
            w, a = msg.angular_velocity, msg.linear_acceleration
            return ImuSample(_stamp(msg.header, receive), imu,
                             (float(w.x), float(w.y), float(w.z)),
                             (float(a.x), float(a.y), float(a.z)), str(msg.header.frame_id),
                             receive)
        return ClockSample(msg.clock.sec + msg.clock.nanosec * 1e-9, receive)


def _jazzy() -> Any:
    from rosbags.typesys import get_typestore, Stores

    return get_typestore(Stores.ROS2_JAZZY)


def samples_from_cdr(messages: Iterable[tuple[str, str, int, bytes]], topics: TopicMap,
                     bag: str | Path,
                     undecodable: Callable[[str, float], None] | None = None
                     ) -> Iterator[Sample]:
    """Decode raw rosbag2 messages ``(topic, msgtype, timestamp_ns, cdr)`` into samples.

    For messages read from a storage file without rosbags' reader (the readable part of a
    truncated bag); they are deserialized by rosbags with the ROS 2 Jazzy typestore.
    Messages of other topics are skipped.

    Args:
        messages: The raw messages.
        topics: The topics to decode.
        bag: The bag, named in errors.
        undecodable: Called with the topic and bag time (s) of a message that cannot be
            decoded, which is then left out (the damaged messages of a recovered bag);
            None: such a message raises.

    Raises:
        BagError: naming the bag, if a mapped topic has another type or (without
            ``undecodable``) a message cannot be decoded.
    """
    expected = topics.expected()
    convert = _Samples(topics)
    store = _jazzy()
    for index, (topic, msgtype, t_ns, raw) in enumerate(messages):
        if topic not in expected:
            continue
        if msgtype != expected[topic]:
            raise BagError(f'{bag}: topic {topic} has type {msgtype}, expected '
                           f'{expected[topic]}')
        try:
            msg = store.deserialize_cdr(raw, msgtype)
            sample = convert(topic, msg, t_ns * 1e-9)
        except Exception as exc:
            if undecodable is None:
                raise BagError(f'{bag}: message {index} on {topic} at {t_ns * 1e-9:.6f} s '
                               f'cannot be decoded ({msgtype}): {exc}') from exc
            undecodable(topic, t_ns * 1e-9)
            continue
        yield sample


#: First bytes of a ROS 1 bag (format 2.0).
ROS1_MAGIC = b'#ROSBAG V2.0\n'


def _not_a_bag(path: Path) -> str | None:
    """Return why ``path`` is neither a rosbag2 directory nor a ROS 1 bag, None if it may be."""
    if path.is_dir():
        if not (path / 'metadata.yaml').is_file():
            return 'not a rosbag2 bag: the directory has no metadata.yaml'
        return None
    if not path.is_file():     # a pipe or a device: reading it would wait for a writer
        return 'not a bag: neither a rosbag2 directory nor a regular file'
    try:
        with open(path, 'rb') as fh:
            head = fh.read(len(ROS1_MAGIC))
    except OSError as exc:
        return f'cannot open bag: {exc.strerror or exc}'
    if head != ROS1_MAGIC:
        return (f'not a ROS 1 bag: the file does not start with {ROS1_MAGIC[:-1].decode()!r} '
                '(a rosbag2 bag is a directory with metadata.yaml)')
    return None


def missing_bag(bag: str | os.PathLike[str]) -> str | None:
    """Return ``'<bag>: no such bag'`` if the path ``bag`` does not exist, else None."""
    path = Path(bag)
    return None if path.exists() else f'{path}: no such bag'


def read_samples(bag: str | os.PathLike[str], topics: TopicMap, *, require_all: bool = True
                 ) -> Iterator[Sample]:
    """Yield the grasp inputs of a bag in recording order.

    Args:
        bag: A rosbag2 directory (sqlite3 or mcap) or a ROS 1 ``.bag`` file.
        topics: Which topics to read.
        require_all: Fail if a contact or joint-state topic is missing (clock is optional).

    Raises:
        BagError: naming the bag and the problem; samples before it were already yielded.
            A message that cannot be read (its CDR, or its time in a damaged sqlite3 row)
            is left out and the bag read on; the error then comes at the end.
    """
    path = Path(bag)
    name = str(path)
    missing = missing_bag(path)
    if missing is not None:
        raise BagError(missing)
    problem = _not_a_bag(path)
    if problem is not None:
        raise BagError(f'{name}: {problem}')
    expected = topics.expected()
    reader = _open_reader(path)
    try:
        expected, clock = _without_a_mistyped_clock(reader, topics, expected)
        _check_topics(reader, topics, expected, require_all, name)
        wanted = [c for c in reader.connections if c.topic in expected]
        convert = _Samples(topics)
        fallback = _jazzy() if reader.is2 else None
        left_out: list[str] = []
        for count, (conn, t_ns, raw) in enumerate(_raw_messages(reader, wanted, name)):
            if type(t_ns) is not int:   # a damaged sqlite3 row: its time cell is not one
                left_out.append(f'message {count} on {conn.topic}: its bag time is not an '
                                f'integer ({str(t_ns)[:40]})')
                continue
            receive = t_ns * 1e-9
            try:
                msg = _decoded(reader, fallback, conn, raw, (name, count, receive))
            except BagError as exc:
                left_out.append(str(exc).removeprefix(f'{name}: '))
                continue
            yield convert(conn.topic, msg, receive)
        if left_out:
            raise BagError(f'{name}: {len(left_out)} message(s) cannot be read and were left '
                           f'out, the others were read; the first: {left_out[0]}')
        if clock:
            raise BagError(f'{name}: {clock}')
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f'{name}: {type(exc).__name__}: {exc}') from exc
    finally:
        with contextlib.suppress(Exception):  # closing a corrupt bag may fail too
            reader.close()


#: What rosbags' words for a storage file it cannot open mean, for a user.
_OPEN_WORDS = {
    'File magic is invalid.': ('the file does not begin as an mcap file does: it is not an mcap '
                               'file, or its first bytes are damaged'),
    'File end magic is invalid.': ('the mcap file does not end as an mcap file does: it was '
                                   'cut short, or its last bytes are damaged'),
}


#: How rosbags' refusals of a bag's ``metadata.yaml`` begin.
_METADATA_REFUSED = ('Invalid bag metadata: ', 'A metadata key is missing')


def _open_words(exc: Exception, path: Path | None = None) -> str:
    """Return why rosbags cannot open a bag, in a user's words where rosbags' are terse.

    ``path`` is the bag, to tell an empty ``metadata.yaml`` from another one rosbags refuses.

    >>> _open_words(ValueError('File end magic is invalid.'))[:40]
    'the mcap file does not end as an mcap fi'
    """
    text = str(exc)
    if text.startswith(_METADATA_REFUSED) and path is not None:
        with contextlib.suppress(OSError):
            if not (path / 'metadata.yaml').read_text(errors='replace').strip():
                return 'its metadata.yaml is empty'
        return f'its metadata.yaml is not rosbag2 metadata (rosbags: {text})'
    return _OPEN_WORDS.get(text, text)


def _open_reader(path: Path) -> Any:
    """Return rosbags' ``AnyReader`` of ``path``, opened; a BagError names what failed."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import get_typestore, Stores

    name = str(path)
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except UnicodeDecodeError as exc:
        raise BagError(f'{name}: cannot open bag: the bag is damaged or not a bag: a field that '
                       f'should be UTF-8 text is not ({exc.reason})') from exc
    except (AnyReaderError, OSError, ValueError, KeyError) as exc:
        raise BagError(f'{name}: cannot open bag: {_open_words(exc, path)}') from exc
    except Exception as exc:  # storage plugins raise their own types (sqlite3, mcap)
        words = _open_words(exc, path)
        if words == str(exc):
            words = f'{type(exc).__name__}: {exc}'
        raise BagError(f'{name}: cannot open bag: {words}') from exc
    return reader


def _without_a_mistyped_clock(reader: Any, topics: TopicMap, expected: dict[str, str]
                              ) -> tuple[dict[str, str], str]:
    """Return the topics to read without a clock topic of another type, and what it is.

    The clock is optional (the bag's receive times stand for it): a clock topic of another
    type is not read, and said ('' if the clock is fine or absent).
    """
    conn = next((c for c in reader.connections if c.topic == topics.clock), None)
    if not topics.clock or conn is None or _ALIASES.get(conn.msgtype, conn.msgtype) == CLOCK:
        return expected, ''
    return ({t: m for t, m in expected.items() if t != topics.clock},
            f'topic {topics.clock} has type {conn.msgtype}, expected {CLOCK}: not read, the '
            "bag's receive times stand for the clock; the other topics were read")


def _check_topics(reader: Any, topics: TopicMap, expected: dict[str, str], require_all: bool,
                  name: str) -> None:
    """Raise a BagError for an input topic that is missing (where required) or mistyped."""
    present = {c.topic: c for c in reader.connections}
    for topic, msgtype in expected.items():
        conn = present.get(topic)
        if conn is None:
            if topic == topics.clock or topic in topics.imu.values() or not require_all:
                continue
            raise BagError(f'{name}: no topic {topic} (the bag has: '
                           f'{", ".join(sorted(present)) or "no topics"})')
        got = _ALIASES.get(conn.msgtype, conn.msgtype)
        if got != msgtype:
            raise BagError(f'{name}: topic {topic} has type {conn.msgtype}, '
                           f'expected {msgtype}')


def _raw_messages(reader: Any, wanted: list[Any], name: str) -> Iterator[tuple[Any, int, Any]]:
    """Yield ``(connection, receive time (ns), raw message)``; a storage failure is a BagError.

    The error counts the messages yielded before it.
    """
    iterator = reader.messages(connections=wanted)
    count = 0
    while True:
        try:
            item = next(iterator)
        except StopIteration:
            return
        except Exception as exc:
            raise BagError(f'{name}: bag is truncated or corrupt after {count} messages: '
                           f'{type(exc).__name__}: {exc}') from exc
        count += 1
        yield item


def _decoded(reader: Any, fallback: Any, conn: Any, raw: Any,
             where: tuple[str, int, float]) -> Any:
    """Return the message ``raw`` deserialised, or raise a BagError naming where it lies.

    ``where``: the bag's name, the message's index and its receive time (s). A rosbag2 bag
    may lack the definition of a standard type: the Jazzy typestore (``fallback``) knows the
    input types.
    """
    try:
        return reader.deserialize(raw, conn.msgtype)
    except Exception as exc:
        try:
            if fallback is None:
                raise
            return fallback.deserialize_cdr(raw, _ALIASES.get(conn.msgtype, conn.msgtype))
        except Exception:
            name, count, receive = where
            raise BagError(f'{name}: message {count} on {conn.topic} at {receive:.6f} s cannot '
                           f'be decoded ({conn.msgtype}): {exc}') from exc
