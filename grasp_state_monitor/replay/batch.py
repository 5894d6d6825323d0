"""Replay a bag in columns, a piece at a time: the same reports as message by message.

The per-message replay (:class:`~grasp_state_monitor.replay.bag_replay.BagReplay`) gives
every message of a bag to the supervisor as the node's callbacks do. This module reaches
the same reports with the work spread differently, on pieces of :data:`PIECE_MESSAGES`
consecutive messages, so that the memory is set by the piece and not by the bag:

1. **Read in pieces, decode in columns.** The raw messages of the analysed topics (and
   /clock, only counted) are read in rosbags' order, in one walk of the storage that also
   makes the integrity checks (:mod:`~grasp_state_monitor.bags.rawwalk`: for one sqlite3
   file, rosbags' own query fetched a piece at a time and the message counts its reader
   made on opening; for one mcap file, one pass over its records for the CRCs, the counts
   and the raw bytes, holding only the chunks whose log times interleave);
   :mod:`~grasp_state_monitor.bags.cdr` decodes the CDR of the joint states and contacts
   straight into numpy arrays (about 15 times faster than rosbags' deserialization of the
   same messages, which builds one Python object per message).
2. **Check in columns.** The input checks of
   :mod:`~grasp_state_monitor.supervision.checks` run over whole arrays
   (``joints_accepted``, ``contacts_accepted``, ``stamps_accepted``). A bag with any
   sample the checks refuse (NaN or out-of-range angles, a contact beyond its phalanx, a
   wrong frame, a stamp older than its stream's last or ahead of the clock), a joint state
   naming one joint of a finger but not the other or a joint twice, unequal arrays, a ROS 1
   bag, or a bag that rosbags or the integrity checks do not read cleanly is replayed message
   by message instead, afresh (the caller renews the supervisor and the timeline's consumers, even
   after pieces were replayed): those paths are rare, and the per-message replay says
   exactly what was wrong.
3. **Join in columns.** :func:`~grasp_state_monitor.supervision.join.stale_columns` and
   :func:`~grasp_state_monitor.supervision.join.join_columns` give, for every message of a
   finger, whether it is STALE and which sample of each stream the join picks, as the node's
   buffers would hold them then (history span, :data:`HISTORY`, sample-and-hold, lost
   streams). What the buffers hold at a piece's start is carried from the piece before
   (:class:`_Carry`): the newest :data:`HISTORY` accepted samples of each stream (the most
   a buffer keeps, so every sample the join can pick), the joint rate's last sample and the
   newest effort. The finger's supervisor carries its own state (memo, advice, problem
   counts), the collector the analysis' (outcome watch, summaries, the grasps' open
   grasps and the timeline piece it gathers).
4. **Decide per instant, once.** Every instant whose joined samples differ from the last
   one's is handed to the finger's own supervisor
   (:meth:`~grasp_state_monitor.supervision.finger.FingerSupervisor.joined_instant`, or
   :meth:`~grasp_state_monitor.supervision.finger.FingerSupervisor.stale_instant`): the
   live torque, the memo of joined samples, the forces and exact prediction, level, time to
   event, throttled recommendation and wording are the node's code, not a copy. The forces
   and predictions of all a finger's joined instants of a piece are made first, in one
   compiled call
   (:meth:`~grasp_state_monitor.supervision.finger.FingerSupervisor.predict_states`, the
   same values as one by one, kept with
   :meth:`~grasp_state_monitor.supervision.finger.FingerSupervisor.take_ahead`). A field
   added to the reports reaches the batch timeline with no change here.

   Steps 1-3 and those predictions read the bag and the supervisor's settings and models,
   never its state: they make each piece ready (:func:`prepared_pieces`, a
   :class:`Prepared` piece of :class:`FingerPiece` parts, the states to predict taken in
   columns, :func:`_ahead_states`), and with ``fork`` they run in a forked process of
   their own, one piece ahead of the decisions
   (:mod:`~grasp_state_monitor.replay.pipeline`). The decisions are made here, in order.
   A state the preparation did not predict is predicted by its instant (none is, the
   tests hold it).
5. **Hand the timeline on.** Each piece's reports go to the collector in timeline order
   (:meth:`Collector.timeline`), which hands them on in columns to the timeline's
   consumers (``timeline.csv``, the figure's sample, any other
   :class:`~grasp_state_monitor.replay.timeline.TimelineConsumer`) and keeps no row
   unless asked to.

Why this design (``bench/bench_replay.py``, whole processes on noisy set-2 bags): reading
the whole bag first held every raw message, decoded column, report and row to the end,
about 1.25 kB a message (100k messages: 176-215 MB, 1M: 1.31 GB). In pieces, the peak is
the process's own (about 50 MB) plus one piece's working set: 76 MB on 100k messages and
78 MB on 1M (2.3 MB per million; rosbags' read of the same bags: 48-49 MB, 1.2 MB per
million), with pieces of 16 384 messages (4 096: 78 MB, 65 536: 148 MB, on 1M, for about
the same speed). The cost per piece is small: a piece of one message gives the same files,
only slower, which the tests use to cut a bag at every message. Message by message,
rosbags' deserialization alone takes 75-90 % of its own read + deserialize baseline and the
supervisor's cheapest path (join, report, row) 12-34 us per instant; here the read, the
decode, the join and the timeline's CSV cost about a third of a second per 100k messages,
and the rest is the supervisor's instants, most of it the exact march of every distal-only
state. The cyclic garbage collector is paused while a bag is replayed (it would walk the
long-lived objects again and again and free none), and run every 65 536 messages so that a
cycle made on the way is still freed. The vectorised checks and join are written next to
the scalar ones they mirror, and the equality suite (``test/replay/test_batch.py``) holds
them to the per-message replay, report for report, on the catalogue and on randomized
bags, with pieces from one message to the default.

Times: bag seconds (float); lengths in the finger's unit (m), angles in rad.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator, Sequence
import contextlib
from dataclasses import dataclass, field
import functools
import gc
import math
from pathlib import Path
from typing import Any, Protocol

from grasp_state_monitor.bags.cdr import (
    ContactColumns,
    decode_joint_states,
    decode_point_stamped,
    JointColumns,
)
from grasp_state_monitor.bags.rawwalk import (
    mcap_pieces,
    PieceSizes,
    RawPiece,
    rosbags_pieces,
    sqlite3_pieces,
)
from grasp_state_monitor.bags.reader import TopicMap
from grasp_state_monitor.core.march.prediction import Predictions
from grasp_state_monitor.replay.pipeline import forked_items
from grasp_state_monitor.supervision.assess import (
    AXIS_FRACTION,
    configured_torque,
    estimate_rate,
)
from grasp_state_monitor.supervision.checks import (
    contacts_accepted,
    EFFORT_MAX,
    frame_accepted,
    joints_accepted,
    stamps_accepted,
)
from grasp_state_monitor.supervision.finger import FingerSupervisor
from grasp_state_monitor.supervision.join import (
    ContactSample,
    HISTORY,
    join_columns,
    Joined,
    JointSample,
    MISSING_SAMPLE,
    stale_columns,
    stale_reason,
)
from grasp_state_monitor.supervision.records import InputProblem
from grasp_state_monitor.supervision.report import FingerReport
from grasp_state_monitor.supervision.supervisor import Supervisor
import numpy as np

__all__ = ['PIECE_MESSAGES', 'Collector', 'RawBag', 'raw_pieces', 'replay_columns']

#: Event kinds of a finger: a joint state naming both its joints, a proximal or distal contact.
_JOINT, _PROXIMAL, _DISTAL = 0, 1, 2
#: Messages of the bag analysed at a time (a piece): the memory of a replay is set by it.
PIECE_MESSAGES = 1 << 14
#: Messages of the first piece read in a process of its own (the pieces after it double up
#: to :data:`PIECE_MESSAGES`): the supervision waits that long before it starts.
FIRST_PIECE = 1 << 10
#: Messages between two runs of the cyclic garbage collector, paused during a replay.
_COLLECT_EVERY = 1 << 16


class Collector(Protocol):
    """What the batch replay fills: the per-message replay's collector (``BagReplay``)."""

    supervisor: Supervisor
    messages: int
    first_s: float | None
    last_s: float | None
    _joint_names: set[tuple[str, ...]]
    _scale: dict[str, Any]

    def note_finger(self, name: str, report: FingerReport) -> None:
        """Take a finger's report into its summary (not the timeline)."""

    def timeline(self, reports: Sequence[FingerReport]) -> None:
        """Take the next reports of the timeline, in row order (all fingers mixed)."""


@dataclass
class RawBag:
    """Consecutive raw messages of the analysed topics (a piece), in the bag's reading order.

    Attributes:
        receive: Bag time (s) of every message read (clock included).
        topic: Topic index (into ``topics``) of every message.
        topics: The topics read.
        raws: The raw CDR of every message.
    """

    receive: np.ndarray
    topic: np.ndarray
    topics: list[str]
    raws: list[bytes]


def raw_pieces(bag: Path, topics: TopicMap, size: int = PIECE_MESSAGES,
               first: int | None = None) -> Iterator[RawBag | str]:
    """Read the raw messages of a rosbag2 bag's mapped topics in rosbags' order, in pieces.

    rosbags opens the bag (metadata, topics, types: those of definitions met before in the
    process are reused, :mod:`~grasp_state_monitor.bags.opening`); a one-file sqlite3 or
    mcap bag is then read with its checks in one walk
    (:mod:`~grasp_state_monitor.bags.rawwalk`), any other with rosbags' messages and the
    separate integrity checks.

    Yields:
        Pieces of ``size`` messages (the last one shorter; with ``first``, the pieces
        before grow from ``first`` messages: :class:`~grasp_state_monitor.bags.rawwalk.
        PieceSizes`), or, as the last item, why the bag is left to the per-message replay
        (a ROS 1 bag, a missing topic or another type, an error of rosbags or of the
        integrity checks).
    """
    from grasp_state_monitor.bags.opening import TypesOnceReader

    if not bag.is_dir() or not (bag / 'metadata.yaml').is_file():
        yield 'not a rosbag2 directory'
        return
    reader = TypesOnceReader([bag])
    try:
        reader.open()
    except Exception as exc:  # rosbags' and the storage plugins' own errors
        yield f'rosbags: {type(exc).__name__}'
        return
    try:
        yield from _walk(bag, topics, reader, PieceSizes(size, first))
    finally:
        reader.close()


def _walk(bag: Path, topics: TopicMap, reader: Any, size: PieceSizes
          ) -> Iterator[RawBag | str]:
    """Yield the pieces of a bag open in rosbags' ``reader`` (see :func:`raw_pieces`)."""
    if not reader.is2:
        yield 'not a rosbag2 bag'
        return
    expected = topics.expected()
    present = {c.topic: c for c in reader.connections}
    for topic, msgtype in expected.items():
        conn = present.get(topic)
        if conn is None and topic != topics.clock:
            yield f'no topic {topic}'
            return
        if conn is not None and conn.msgtype != msgtype:
            yield f'topic {topic} has type {conn.msgtype}'
            return
    wanted = [c for c in reader.connections if c.topic in expected]
    names = sorted({c.topic for c in wanted})
    lookup = np.full(max((c.id for c in wanted), default=0) + 1, -1, dtype=np.int64)
    for c in wanted:
        lookup[c.id] = names.index(c.topic)
    one = reader.readers[0]
    walk = (sqlite3_pieces(bag, one, wanted, size) or mcap_pieces(bag, one, wanted, size)
            or rosbags_pieces(bag, one, wanted, size))
    for piece in walk:
        if isinstance(piece, str):
            yield piece
            return
        yield _raw_bag(piece, lookup, names)


def _raw_bag(piece: RawPiece, lookup: np.ndarray, names: list[str]) -> RawBag:
    """Return a walk's piece with its times in s and its topics by index into ``names``."""
    receive = np.array(piece.times, dtype=np.int64) * 1e-9
    return RawBag(receive, lookup[np.array(piece.conn_ids, dtype=np.int64)], names,
                  piece.raws)


def _raws(raw: RawBag, index: np.ndarray) -> list[bytes]:
    """Return the raw CDR of the messages at ``index``."""
    raws = raw.raws
    return [raws[i] for i in index.tolist()]


def _select(raw: RawBag | DecodedBag, topic: str) -> np.ndarray:
    """Return the message indices of ``topic``."""
    if topic not in raw.topics:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(raw.topic == raw.topics.index(topic))


@dataclass
class _Stream:
    """Every message of one input stream of a finger in a piece.

    Attributes:
        index: Message index (in the piece's reading order) of each.
        stamp: Header stamps (s).
        ok: Whether the checks of the values accept each (the stamps are checked among
            these).
        values: Joints: (theta1, theta2, measured rate, effort); contacts: (x,).
        frames: The frame id of each contact ([] for joints).
    """

    index: np.ndarray
    stamp: np.ndarray
    ok: np.ndarray
    values: tuple[np.ndarray, ...]
    frames: list[str]


def _empty() -> np.ndarray:
    return np.zeros(0)


@dataclass
class _Carry:
    """What the replay of a finger carries from one piece into the next.

    The newest accepted samples of each stream, as many as the finger's buffers can hold
    (:data:`~grasp_state_monitor.supervision.join.HISTORY`): every sample that the join can
    pick later is among them.

    Attributes:
        stamps: Stamps (s) of the (joint, proximal, distal) samples carried.
        joints: The joint samples carried (each with its rate).
        contact_x: Locations (m) of the (proximal, distal) samples carried.
        effort: The newest actuator effort ``(stamp (s), effort (N m))``, None if none yet.
    """

    stamps: tuple[np.ndarray, np.ndarray, np.ndarray] = field(
        default_factory=lambda: (_empty(), _empty(), _empty()))
    joints: list[JointSample] = field(default_factory=list)
    contact_x: tuple[np.ndarray, np.ndarray] = field(default_factory=lambda: (_empty(),
                                                                              _empty()))
    effort: tuple[float, float] | None = None


def _stamped(stamp: np.ndarray, receive: np.ndarray) -> np.ndarray:
    """Header stamps, the bag time where a stamp is 0 (as the bag reader does)."""
    return np.where(stamp > 0.0, stamp, receive)


def _stamps_ok(stamp: np.ndarray, now: np.ndarray, carried: np.ndarray) -> bool:
    """Whether the checks accept every stamp of a stream's piece, after those carried."""
    if len(stamp) and len(carried) and stamp[0] < carried[-1]:
        return False
    return bool(stamps_accepted(stamp, now).all())


def replay_columns(bag: Path, topics: TopicMap, supervisor: Supervisor, collector: Collector,
                   progress: Callable[[int], None] | None = None,
                   piece: int | None = None, fork: bool = False) -> str | None:
    """Replay a bag in columns, piece by piece, into a fresh ``collector`` (module docstring).

    Args:
        bag: A rosbag2 directory.
        topics: The topics to read.
        supervisor: The supervisor, reset.
        collector: A fresh per-message collector, filled as feeding the messages would.
        progress: Called with the number of messages analysed so far, now and then, and
            with the total at the end.
        piece: Messages analysed at a time (any number gives the same results; None:
            :data:`PIECE_MESSAGES`).
        fork: Read and decode the pieces in a forked process of their own, one piece ahead
            (:func:`~grasp_state_monitor.replay.pipeline.forked_items`; the same results).

    Returns:
        None when done; else why the bag must be replayed message by message (the
        collector and the supervisor must then be renewed by the caller).
    """
    # The cyclic collector would walk the kept objects again and again for nothing (a
    # tenth of the time); a collection after each piece frees any cycle all the same.
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _replay_columns(bag, topics, supervisor, collector, progress,
                               piece or PIECE_MESSAGES, fork)
    finally:
        if collecting:
            gc.enable()


def _replay_columns(bag: Path, topics: TopicMap, supervisor: Supervisor, collector: Collector,
                    progress: Callable[[int], None] | None, piece: int, fork: bool
                    ) -> str | None:
    """:func:`replay_columns`, with the cyclic garbage collector left to the caller."""
    make = functools.partial(prepared_pieces, bag, topics, supervisor, piece,
                             FIRST_PIECE if fork else None)
    pieces: Generator[Prepared | str, None, None] = forked_items(make, str) if fork else make()
    held = {name: _Carry() for name in supervisor.fingers}
    with contextlib.closing(pieces):
        return _pieces(pieces, supervisor, held, collector, progress)


def _pieces(pieces: Iterator[Prepared | str], supervisor: Supervisor, held: dict[str, _Carry],
            collector: Collector, progress: Callable[[int], None] | None) -> str | None:
    """Decide the prepared pieces in turn (:func:`replay_columns`).

    ``held``: each finger's joint samples and effort carried from piece to piece here (the
    preparation carries its own: it may run in another process).
    """
    done = collected = 0
    for prepared in pieces:
        if isinstance(prepared, str):
            return prepared
        _decide(prepared, done, supervisor, held, collector, progress)
        done += prepared.messages
        if done - collected >= _COLLECT_EVERY:
            gc.collect()
            collected = done
    if progress is not None:
        progress(done)
    return None


@dataclass
class DecodedBag:
    """A piece of the bag, decoded: a :class:`RawBag` less its raw messages.

    The raw messages are not needed once the joint states and contacts are decoded.

    Attributes:
        receive: Bag time (s) of every message read (clock included).
        topic: Topic index (into ``topics``) of every message.
        topics: The topics read.
        joints: The joint states, decoded.
        contacts: The contacts of each contact topic, decoded.
    """

    receive: np.ndarray
    topic: np.ndarray
    topics: list[str]
    joints: JointColumns
    contacts: dict[str, ContactColumns]


def decoded_pieces(bag: Path, topics: TopicMap, size: int = PIECE_MESSAGES,
                   first: int | None = None) -> Generator[DecodedBag | str, None, None]:
    """Yield the pieces of :func:`raw_pieces`, decoded; or, as the last item, a refusal.

    A message that cannot be decoded is a refusal (rosbags would refuse it too: its error
    is then the reader's).
    """
    for raw in raw_pieces(bag, topics, size, first):
        if isinstance(raw, str):
            yield raw
            return
        try:
            yield DecodedBag(raw.receive, raw.topic, raw.topics,
                             decode_joint_states(_raws(raw, _select(raw, topics.joint_states))),
                             {t: decode_point_stamped(_raws(raw, _select(raw, t)))
                              for pair in topics.contacts.values() for t in pair})
        except Exception as exc:  # a message rosbags would refuse too
            yield f'a message cannot be decoded ({type(exc).__name__})'
            return


@dataclass
class Prepared:
    """A piece made ready for the decisions from the bag's inputs alone (steps 1-3).

    Attributes:
        messages: Messages in the piece (clock included).
        first_s: Bag time (s) of its first message.
        last_s: Bag time (s) of its last message.
        joint_names: The joint name lists of its joint states.
        fingers: Each finger's part, in the supervisor's order.
    """

    messages: int
    first_s: float
    last_s: float
    joint_names: list[tuple[str, ...]]
    fingers: list[FingerPiece]


def prepared_pieces(bag: Path, topics: TopicMap, supervisor: Supervisor,
                    size: int = PIECE_MESSAGES, first: int | None = None
                    ) -> Generator[Prepared | str, None, None]:
    """Yield the pieces of :func:`decoded_pieces` made ready; or, as the last item, a refusal.

    Each finger's input checks, join and the predictions of its joined states are made
    here (:func:`_finger_piece`), with the samples carried from the pieces before; only
    the supervisor's settings and models are read, never its state, so this may run in a
    process of its own.
    """
    carries = {name: _Carry() for name in supervisor.fingers}
    for decoded in decoded_pieces(bag, topics, size, first):
        prepared = (decoded if isinstance(decoded, str)
                    else _prepare(decoded, topics, supervisor, carries))
        yield prepared
        if isinstance(prepared, str):
            return


def _prepare(raw: DecodedBag, topics: TopicMap, supervisor: Supervisor,
             carries: dict[str, _Carry]) -> Prepared | str:
    """Make one decoded piece ready (:func:`prepared_pieces`); or a refusal."""
    jsel = _select(raw, topics.joint_states)
    joints, contacts = raw.joints, raw.contacts
    for names, npos, nvel, neff in joints.layouts:
        if npos != len(names) or nvel not in (0, len(names)) or neff not in (0, len(names)):
            return 'a joint state with unequal arrays'
        if len(set(names)) != len(names):
            return 'a joint state that names a joint twice'
    fingers = []
    for name, sup in supervisor.fingers.items():
        streams = _streams(raw, topics, name, sup, joints, jsel, contacts, carries[name])
        if isinstance(streams, str):
            return streams
        fingers.append(_finger_piece(sup, streams, raw.receive, carries[name]))
    now = raw.receive
    return Prepared(len(now), float(now[0]), float(now[-1]),
                    [joints.layouts[i][0] for i in set(joints.layout.tolist())], fingers)


def _decide(prepared: Prepared, done: int, supervisor: Supervisor, held: dict[str, _Carry],
            collector: Collector, progress: Callable[[int], None] | None) -> None:
    """Decide one prepared piece (``done`` messages came before) into ``collector``."""
    n = prepared.messages
    parts = []
    every = len(prepared.fingers)
    fingers = zip(supervisor.fingers.items(), prepared.fingers, strict=True)
    for position, ((name, sup), piece) in enumerate(fingers):
        def tick(index: int, position: int = position) -> None:
            if progress is not None:   # messages analysed, counted over the fingers
                progress(done + (position * n + index) // every)

        parts.append((_finger(name, sup, piece, collector, tick, held[name]), position))
    collector.messages += n
    if collector.first_s is None:
        collector.first_s = prepared.first_s
    collector.last_s = prepared.last_s
    collector._joint_names.update(prepared.joint_names)
    collector.timeline(_in_timeline_order([found for found, _ in parts]))


def _in_timeline_order(parts: list[list[tuple[int, FingerReport]]]) -> list[FingerReport]:
    """Merge the fingers' ``(message index, report)`` lists (each in message order).

    By message index, the fingers of one message in the supervisor's order (a stable sort
    of the lists laid end to end).
    """
    if len(parts) == 1:
        return [report for _, report in parts[0]]
    flat = [item for found in parts for item in found]
    order = np.argsort(np.array([index for index, _ in flat], dtype=np.int64), kind='stable')
    return [flat[i][1] for i in order.tolist()]


def _streams(raw: DecodedBag, topics: TopicMap, name: str, sup: FingerSupervisor, joints: Any,
             jsel: np.ndarray, contacts: dict[str, Any], carry: _Carry
             ) -> tuple[_Stream, _Stream, _Stream, _Stream] | str:
    """Return the finger's joint, proximal, distal and effort streams, or a refusal."""
    s = sup.settings
    now = raw.receive
    has1, has2 = joints.named(s.proximal_joint), joints.named(s.distal_joint)
    if (has1 != has2).any():
        return f'a joint state names one joint of finger {name}'
    rows = np.flatnonzero(has1)
    index = jsel[rows]
    stamp = _stamped(joints.stamp[rows], now[index])
    theta1 = joints.column(s.proximal_joint, joints.position)[rows]
    theta2 = joints.column(s.distal_joint, joints.position)[rows]
    rate = joints.column(s.proximal_joint, joints.velocity)[rows]
    eff = (joints.column(s.actuator_joint, joints.effort) if s.actuator_joint
           else np.full(len(jsel), np.nan))
    ok = joints_accepted(theta1, theta2, sup.model.theta2_range, sup.model.theta1_range)
    if not _stamps_ok(stamp[ok], now[index[ok]], carry.stamps[0]):
        return f'a joint state of finger {name} has a stamp refused'
    if np.any(np.abs(eff[~np.isnan(eff)]) > EFFORT_MAX):
        return f'a joint state of finger {name} has an effort refused'
    jstream = _Stream(index, stamp, ok, (theta1, theta2, rate, eff[rows]), [])
    # Efforts arrive with accepted finger joints, or alone in a message without them.
    accepted = np.zeros(len(jsel), dtype=bool)
    accepted[rows] = ok
    usable = np.isfinite(eff) & (~has1 | accepted)
    if s.actuator_joint:
        usable &= joints.named(s.actuator_joint)
    erows = np.flatnonzero(usable)
    efforts = _Stream(jsel[erows], _stamped(joints.stamp[erows], now[jsel[erows]]),
                      np.ones(len(erows), bool), (eff[erows],), [])
    out = [jstream]
    finger = sup.model.finger
    for k, (topic, which) in enumerate(zip(topics.contacts[name], ('proximal', 'distal'),
                                           strict=True)):
        sel = _select(raw, topic)
        cols = contacts[topic]
        expected = s.frame(which)
        frames = {f: frame_accepted(f, expected) for f in set(cols.frame_id)}
        frame_ok = np.array([frames[f] for f in cols.frame_id], dtype=bool)
        cstamp = _stamped(cols.stamp, now[sel])
        length = finger.l1 if which == 'proximal' else finger.l2
        cok = contacts_accepted(cols.x, frame_ok, length)
        if not _stamps_ok(cstamp[cok], now[sel[cok]], carry.stamps[k + 1]):
            return f'a contact on {topic} has a stamp refused'
        out.append(_Stream(sel, cstamp, cok, (cols.x,), cols.frame_id))
    return out[0], out[1], out[2], efforts


def _contact(stamp_s: float, x: float) -> ContactSample:
    """Return ``ContactSample(stamp_s, x)``, without the frozen dataclass's __init__ (faster)."""
    sample = object.__new__(ContactSample)
    sample.__dict__.update(stamp_s=stamp_s, x=x)
    return sample


def _joint(stamp_s: float, theta1: float, theta2: float, rate: float | None) -> JointSample:
    """Return ``JointSample(stamp_s, theta1, theta2, rate)``, as :func:`_contact` does."""
    sample = object.__new__(JointSample)
    sample.__dict__.update(stamp_s=stamp_s, theta1=theta1, theta2=theta2, rate=rate)
    return sample


def _joint_samples(sup: FingerSupervisor, jstream: _Stream, last: JointSample | None
                   ) -> list[JointSample]:
    """Return the accepted joint samples as the finger keeps them, each with its rate.

    ``last`` is the sample before them (carried from the piece before), None if none.
    """
    ok = jstream.ok
    stamp = jstream.stamp[ok].tolist()
    theta1, theta2, measured = (v[ok].tolist() for v in jstream.values[:3])
    timeout = sup.monitor.joint_timeout
    out: list[JointSample] = []
    for st, t1, t2, m in zip(stamp, theta1, theta2, measured, strict=True):
        last = _joint(st, t1, t2, estimate_rate(last, st, t1, m, timeout))
        out.append(last)
    return out


@dataclass
class FingerPiece:
    """A finger's part of a prepared piece: what its decisions need, in columns.

    Attributes:
        streams: Its joint, proximal, distal and effort streams (:class:`_Stream`).
        index: Message index (in the piece's reading order) of each of its messages, in
            reading order, each of one stream (joint, proximal, distal).
        kind: The stream of each (``_JOINT``, ``_PROXIMAL``, ``_DISTAL``).
        within: Its position within its own stream's messages of the piece.
        t_now: Its bag time (s).
        counts: Accepted samples of each stream up to each message (those carried
            included).
        picks: ``(t, joint, proximal, distal, effort)`` that the join picks at each fresh
            message (indices into the samples carried and accepted; effort 0: the one
            carried).
        position: Index into ``picks`` of each message, -1 where it is not fresh.
        calls: What the supervisor is asked at each message (``_REFUSED``, ...; 0: nothing).
        stamps: Stamps (s) of the accepted (joint, proximal, distal) samples, those carried
            first.
        contact_x: Locations (m) of the accepted (proximal, distal) samples, likewise.
        rates: d theta1/dt (rad/s) of each of the piece's accepted joint samples, NaN where
            unknown (a rate is otherwise finite).
        states: The distinct states ``(k1, k2, theta1, theta2, Ta)`` that the joined
            instants predict (:func:`_ahead_states`).
        predictions: Their forces and predictions, None if none.
    """

    streams: tuple[_Stream, _Stream, _Stream, _Stream]
    index: np.ndarray
    kind: np.ndarray
    within: np.ndarray
    t_now: np.ndarray
    counts: list[np.ndarray]
    picks: tuple[np.ndarray, ...]
    position: np.ndarray
    calls: np.ndarray
    stamps: tuple[np.ndarray, ...]
    contact_x: tuple[np.ndarray, ...]
    rates: np.ndarray
    states: list[tuple[float | None, float, float, float, float]] = field(default_factory=list)
    predictions: Predictions | None = None
    #: Where the piece is decided in the process that prepared it: the joint samples made
    #: there (not sent to another process, which makes its own from ``rates``).
    local: list[JointSample] | None = field(default=None, compare=False, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without :attr:`local`."""
        return {**self.__dict__, 'local': None}


def _joint_samples_of(jstream: _Stream, rates: np.ndarray) -> list[JointSample]:
    """Return the accepted joint samples of a stream with their rates (NaN: None)."""
    ok = jstream.ok
    stamp = jstream.stamp[ok].tolist()
    theta1, theta2 = (v[ok].tolist() for v in jstream.values[:2])
    return [_joint(st, t1, t2, None if r != r else r)
            for st, t1, t2, r in zip(stamp, theta1, theta2, rates.tolist(), strict=True)]


def _finger_piece(sup: FingerSupervisor, streams: tuple[_Stream, _Stream, _Stream, _Stream],
                  now: np.ndarray, carry: _Carry) -> FingerPiece:
    """Make one finger's part of a piece ready: the STALE test, the join, the predictions.

    The samples carried from the pieces before come first in each stream, so that the
    join, the STALE test and the joint rates see the streams as the node's buffers hold
    them; ``carry`` then takes the newest samples for the next piece.
    """
    jstream, prox, dist, efforts = streams
    # The finger's messages in reading order, each of one stream.
    index = np.concatenate([st.index for st in (jstream, prox, dist)])
    kind = np.concatenate([np.full(len(st.index), k)
                           for k, st in ((_JOINT, jstream), (_PROXIMAL, prox), (_DISTAL, dist))])
    ok = np.concatenate([st.ok for st in (jstream, prox, dist)])
    order = np.argsort(index, kind='stable')
    index, kind, ok = index[order], kind[order], ok[order]
    within = np.concatenate([np.arange(len(st.index)) for st in (jstream, prox, dist)])[order]
    counts = [len(carry.stamps[k]) + np.cumsum((kind == k) & ok)
              for k in (_JOINT, _PROXIMAL, _DISTAL)]
    t_now = now[index]
    accepted = tuple(np.concatenate([carry.stamps[k], st.stamp[st.ok]])
                     for k, st in enumerate((jstream, prox, dist)))
    contact_x = tuple(np.concatenate([carry.contact_x[k], st.values[0][st.ok]])
                      for k, st in enumerate((prox, dist)))
    stale = ok & stale_columns(sup.monitor, (accepted[0], accepted[1], accepted[2]), counts[0],
                               counts[1], counts[2], t_now)
    fresh = np.flatnonzero(ok & ~stale)
    t, kj, kp, kd = join_columns(
        (accepted[0], accepted[1], accepted[2]), (counts[0][fresh], counts[1][fresh],
                                                  counts[2][fresh]),
        (contact_x[0], contact_x[1]), sup.monitor)
    # -1: the effort carried from the pieces before (or none yet).
    ke = np.searchsorted(efforts.index, index[fresh], 'right') - 1
    joined = (kj != MISSING_SAMPLE) & (kp != MISSING_SAMPLE) & (kd != MISSING_SAMPLE)
    # An instant whose joined samples, effort and time are the last joined one's cannot be
    # new; every other one goes to the finger's supervisor, whose memo decides.
    keys = np.stack([kj, kp, kd, ke]).T[joined]
    tj = t[joined]
    same = np.zeros(len(keys), dtype=bool)
    same[1:] = (keys[1:] == keys[:-1]).all(axis=1) & (tj[1:] == tj[:-1])
    calls = np.zeros(len(index), dtype=np.int8)
    calls[~ok] = _REFUSED
    calls[stale] = _STALE
    calls[fresh[np.flatnonzero(joined)[~same]]] = _JOINED
    position = np.full(len(index), -1, dtype=np.int64)
    position[fresh] = np.arange(len(fresh))
    made = _joint_samples(sup, jstream, carry.joints[-1] if carry.joints else None)
    piece = FingerPiece(streams, index, kind, within, t_now, counts, (t, kj, kp, kd, ke + 1),
                        position, calls, accepted, contact_x,
                        np.array([math.nan if j.rate is None else j.rate for j in made]))
    piece.states = _ahead_states(sup, piece, carry, made)
    piece.predictions = sup.predict_states(piece.states)
    piece.local = made
    _carry_on(carry, piece, made)
    return piece


def _carry_on(carry: _Carry, piece: FingerPiece, made: list[JointSample]) -> None:
    """Give ``carry`` the newest samples and effort of a piece (``made``: its joint samples)."""
    stamps, contact_x, efforts = piece.stamps, piece.contact_x, piece.streams[3]
    carry.stamps = (stamps[0][-HISTORY:], stamps[1][-HISTORY:], stamps[2][-HISTORY:])
    carry.joints = (carry.joints + made)[-HISTORY:]
    carry.contact_x = (contact_x[0][-HISTORY:], contact_x[1][-HISTORY:])
    if len(efforts.stamp):
        carry.effort = (float(efforts.stamp[-1]), float(efforts.values[0][-1]))


def _ahead_states(sup: FingerSupervisor, piece: FingerPiece, carry: _Carry,
                  made: list[JointSample]) -> list[tuple[float | None, float, float, float,
                                                         float]]:
    """Return the distinct states that the piece's joined instants will predict, in order.

    Taken in columns as :meth:`~grasp_state_monitor.supervision.finger.FingerSupervisor.
    joined_instant` takes each instant's (m, rad, N m; k1 None: none): the contact
    locations clamped as
    :func:`~grasp_state_monitor.supervision.assess.contact_locations` clamps them, the live
    torque as :func:`~grasp_state_monitor.supervision.assess.actuator_torque` takes it, the
    instants whose actuator does not close left out (:func:`~grasp_state_monitor.
    supervision.assess.closes`). A state that differs from the instant's own (which the
    tests rule out) would only be predicted again there.
    """
    fresh = piece.position[piece.calls == _JOINED]
    t, kj, kp, kd, ke = (a[fresh] for a in piece.picks)
    model, mon, s = sup.model, sup.monitor, sup.settings
    finger = model.finger
    joints = carry.joints + made
    theta1 = np.array([j.theta1 for j in joints])[kj] if len(kj) else np.zeros(0)
    theta2 = np.array([j.theta2 for j in joints])[kj] if len(kj) else np.zeros(0)
    efforts = piece.streams[3]
    e_stamp = np.concatenate([[math.nan if carry.effort is None else carry.effort[0]],
                              efforts.stamp])[ke]
    e_value = np.concatenate([[math.nan if carry.effort is None else carry.effort[1]],
                              efforts.values[0]])[ke]
    no_effort = (ke == 0) & (carry.effort is None)
    live = (~no_effort & bool(s.actuator_joint) & np.isfinite(e_value)
            & (np.abs(t - e_stamp) <= mon.joint_timeout))
    torque = np.where(live, e_value, configured_torque(finger)[0])
    keep = (kd >= 0) & (torque > 0.0)
    px, dx = piece.contact_x
    l1, l2 = finger.l1, finger.l2
    k2 = np.minimum(np.maximum(dx[kd], AXIS_FRACTION * l2), l2)
    x1 = px[kp]
    has_k1 = (kp >= 0) & ~(x1 <= AXIS_FRACTION * l1)
    k1 = np.minimum(x1, l1)
    states: dict[tuple[float | None, float, float, float, float], None] = {}
    for a, b, c, d, e, h in zip(k1[keep].tolist(), k2[keep].tolist(), theta1[keep].tolist(),
                                theta2[keep].tolist(), torque[keep].tolist(),
                                has_k1[keep].tolist(), strict=True):
        states[(a if h else None, b, c, d, e)] = None
    return list(states)


def _finger(name: str, sup: FingerSupervisor, piece: FingerPiece, collector: Collector,
            tick: Callable[[int], None], held: _Carry) -> list[tuple[int, FingerReport]]:
    """Decide one finger's part of a piece; return its reports with their message index.

    ``held`` carries the finger's joint samples and effort from the piece before, and
    takes this piece's for the next one, where the piece was prepared in another process
    (in this one, the preparation's decider serves).
    """
    scale = collector._scale[name]
    for stream, which in ((piece.streams[1], 'proximal'), (piece.streams[2], 'distal')):
        scale.feed_many(which, stream.values[0])
    if piece.local is not None:    # prepared in this process: its joint samples
        made, piece.local = piece.local, None
    else:
        made = _joint_samples_of(piece.streams[0], piece.rates)
    decider = _Decider(sup, piece, held, made)
    _carry_on(held, piece, made)
    return decider.run(collector, name, tick, decider.instants())


#: What the finger's supervisor is asked at a message: nothing, a refused sample, a STALE
#: report, a joined instant.
_REFUSED, _STALE, _JOINED = 1, 2, 3
#: Instants between two progress calls.
_TICK = 512


class _Decider:
    """Hand a finger's messages of a piece that may change its report to its supervisor."""

    def __init__(self, sup: FingerSupervisor, piece: FingerPiece, carry: _Carry,
                 samples: list[JointSample]) -> None:
        jstream, prox, dist, efforts = piece.streams
        self.sup = sup
        self.piece = piece
        self.index, self.kind = piece.index.tolist(), piece.kind.tolist()
        self.t_now = piece.t_now.tolist()
        self.within = piece.within.tolist()
        self.streams = (jstream, prox, dist)
        self.counts = [c.tolist() for c in piece.counts]
        # The samples the join picks from: those carried, then the piece's accepted ones.
        self.stamps, self.contact_x = piece.stamps, piece.contact_x
        self.jsamples = carry.joints + samples
        self.px, self.dx = self.contact_x[0].tolist(), self.contact_x[1].tolist()
        self.pstamp, self.dstamp = self.stamps[1].tolist(), self.stamps[2].tolist()
        self.effort = [carry.effort, *zip(efforts.stamp.tolist(), efforts.values[0].tolist(),
                                          strict=True)]
        # (t, joint, proximal, distal, effort) picked at each fresh instant.
        self.picks = list(zip(*(a.tolist() for a in piece.picks), strict=True))
        self.position = piece.position.tolist()

    def instants(self) -> list[tuple[Joined, tuple[float, float] | None]]:
        """Return the joined samples and effort of every instant asked of the supervisor."""
        return [self._instant(e) for e in np.flatnonzero(self.piece.calls == _JOINED).tolist()]

    def run(self, collector: Collector, name: str, tick: Callable[[int], None],
            instants: list[tuple[Joined, tuple[float, float] | None]]
            ) -> list[tuple[int, FingerReport]]:
        """Return the reports with their message index; take each into its summary.

        ``instants``: :meth:`instants`. ``tick`` is called with the message index reached,
        every :data:`_TICK` instants.
        """
        out: list[tuple[int, FingerReport]] = []
        calls = self.piece.calls
        what = calls.tolist()
        # Every joined instant's forces and prediction were made at once, in one compiled
        # call; the instants are handed to the finger in the same order, as made for it.
        self.sup.take_ahead(self.piece.states, self.piece.predictions)
        joined = iter(instants)
        for count, e in enumerate(np.flatnonzero(calls).tolist()):
            if count % _TICK == 0:
                tick(self.index[e])
            if what[e] == _REFUSED:
                collector.supervisor.record_problems(self._refused(e), self.t_now[e])
                continue
            report = (self._stale(e) if what[e] == _STALE
                      else self.sup.joined_instant(self.t_now[e], *next(joined)))
            if report is not None:
                collector.note_finger(name, report)
                out.append((self.index[e], report))
        return out

    def _refused(self, e: int) -> list[InputProblem]:
        """Give the finger a sample its checks refuse: it counts the problem; return it."""
        sup, k, st = self.sup, self.within[e], self.streams[self.kind[e]]
        now_s = self.t_now[e]
        if self.kind[e] == _JOINT:
            t1, t2, rate, eff = (float(v[k]) for v in st.values)
            problems = sup.on_joints(float(st.stamp[k]), t1, t2, rate, eff, now_s)
        else:
            which = 'proximal' if self.kind[e] == _PROXIMAL else 'distal'
            problems = sup.on_contact(which, float(st.stamp[k]), float(st.values[0][k]),
                                      st.frames[k], now_s)
        assert problems, 'a sample the column checks refuse is accepted'
        return problems

    def _stale(self, e: int) -> FingerReport:
        sup, now_s = self.sup, self.t_now[e]
        cj = self.counts[0][e]
        newest = [self.jsamples[cj - 1]] if cj else []
        prox, dist = (_contact(stamps[c - 1], math.nan) if c else None
                      for stamps, c in ((self.pstamp, self.counts[1][e]),
                                        (self.dstamp, self.counts[2][e])))
        reason = stale_reason(sup.settings, sup.monitor, newest, [prox] if prox else [],
                              [dist] if dist else [], now_s)
        assert reason is not None, 'an instant the column join finds STALE is not'
        return sup.stale_instant(now_s, reason, newest[0] if newest else None)

    def _instant(self, e: int) -> tuple[Joined, tuple[float, float] | None]:
        """Return the joined samples and the effort the finger gets at message ``e``."""
        t, kj, kp, kd, ke = self.picks[self.position[e]]
        return ((t, self.jsamples[kj],
                 _contact(self.pstamp[kp], self.px[kp]) if kp >= 0 else None,
                 _contact(self.dstamp[kd], self.dx[kd]) if kd >= 0 else None),
                self.effort[ke])
