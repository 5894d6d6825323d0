"""Offline analysis of recorded bags through the supervisor that the live node runs.

Every joint-state and contact message of a bag is fed, in recording order, to the same
:class:`~grasp_state_monitor.supervision.supervisor.Supervisor` methods that the node's
subscription callbacks call (``on_joint_state`` and ``on_contact``), with the message's bag
time as the clock (what ``/clock`` says when :class:`~grasp_state_monitor.ros.player.BagPlayer`
plays the bag into a node with ``use_sim_time``). The supervisor is built from the node's
parameter file with :mod:`~grasp_state_monitor.supervision.parameters`, as the node builds it.
There is no second implementation of the grasp analysis here: this module only collects what
the supervisor reports.

Per bag it produces:

* the timeline: one row per finger report (:data:`TIMELINE_COLUMNS`);
* per finger: the events (level or outcome changes), the final predicted outcome, the first
  warning that predicted a loss of the object, the contact loss observed in the bag data and
  the lead time between the two (:class:`FingerSummary`);
* an error, if the bag could only be read in part (the results cover the readable part).

A rosbag2 bag whose storage file is truncated (e.g. the recorder was killed) cannot be opened
by rosbags; its readable part is then recovered directly from the sqlite3 or mcap file
(:func:`salvage_messages`) and the error still reported.

Times are bag seconds (float) at this interface; lengths in the finger's unit (m), angles in
rad, forces in N, torques in N m.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
import contextlib
import csv
from dataclasses import asdict, dataclass, field
import io
import json
import math
import os
from pathlib import Path
import shutil
import struct
import tempfile
from typing import Any

from grasp_state_monitor.bags.reader import (
    BagError,
    ClockSample,
    ContactSample,
    JointSample,
    read_samples,
    samples_from_cdr,
    TopicMap,
)
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.supervision.fields import (
    parse_timeline_cell,
    TIMELINE_COLUMNS,
    timeline_row,
)
from grasp_state_monitor.supervision.parameters import (
    config_from_overrides,
    NodeConfig,
    ParameterError,
    read_parameters_file,
)
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    FingerReport,
    JointStateRecord,
    Level,
    Supervisor,
)

__all__ = [
    'LOSS_HOLD_S',
    'TIMELINE_COLUMNS',
    'BagReplay',
    'FingerSummary',
    'ReplayError',
    'ReplayResult',
    'bag_output_names',
    'build_supervisor',
    'iter_bag_samples',
    'load_config',
    'read_timeline',
    'replay_bag',
    'salvage_messages',
    'topic_map',
    'write_summary',
    'write_timeline',
]

#: The distal contact counts as lost when it is absent for at least this long (s) after it
#: was present (the MuJoCo generator uses the same hold), or at once when it reaches the
#: fingertip (contact location >= l2).
LOSS_HOLD_S = 0.05

#: At most this many events per finger are kept in the summary (the count says how many).
MAX_EVENTS = 2000

_LOSS_OUTCOMES = frozenset(o.value for o in Outcome if not o.is_stable)
_OUTCOMES = frozenset(o.value for o in Outcome)
_WARNING_LEVELS = (Level.WARN, Level.ERROR)


class ReplayError(GraspStateError):
    """A replay cannot start (configuration or topic map); the message names the file."""


# -- configuration --------------------------------------------------------------------------


def load_config(path: str | os.PathLike[str],
                overrides: Mapping[str, Any] | None = None) -> NodeConfig:
    """Read the node's parameter file and build its configuration, as the node does.

    Args:
        path: ROS 2 parameter YAML file (``config/*.yaml``).
        overrides: Flat parameter values that replace the file's, e.g.
            ``{'plane.k2_steps': 80}`` (like ``--ros-args -p``).

    Raises:
        ReplayError: naming the file and the parameter rule that is broken.
    """
    name = os.fspath(path)
    try:
        values = read_parameters_file(name)
        values.update(overrides or {})
        return config_from_overrides(values)
    except ParameterError as exc:
        text = str(exc)
        raise ReplayError(text if text.startswith(name) else f'{name}: {text}') from None


def build_supervisor(config: NodeConfig) -> Supervisor:
    """Build the supervisor of a node configuration (planes loaded from the cache or computed)."""
    return Supervisor(config.monitor)


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


def topic_map(config: NodeConfig, overrides: Mapping[str, Any] | None = None) -> TopicMap:
    """Return the topics to read: the node's, then a ``--topics-from`` mapping on top.

    The node's relative topic names (``joint_states``, ``<finger>/contact/proximal``) are
    resolved in the root namespace. ``overrides`` has the layout of
    :meth:`~grasp_state_monitor.bags.reader.TopicMap.for_fingers`.

    Raises:
        BagError: if the overrides name an unknown key or finger.
    """
    base: dict[str, Any] = {
        'joint_states': _absolute(config.joint_states_topic),
        'fingers': {f.name: {'proximal': _absolute(f.proximal_topic),
                             'distal': _absolute(f.distal_topic)}
                    for f in config.monitor.fingers},
    }
    o = dict(overrides or {})
    per = o.get('fingers')
    if per is not None and not isinstance(per, Mapping):
        raise BagError('topic map: fingers must be a mapping of finger -> topics')
    for name, topics in (per or {}).items():
        if name in base['fingers'] and isinstance(topics, Mapping):
            base['fingers'][name] = {**base['fingers'][name], **topics}
        else:
            base['fingers'][name] = topics
    for key, value in o.items():
        if key != 'fingers':
            base[key] = value
    return TopicMap.for_fingers(config.fingers, base)


# -- reading --------------------------------------------------------------------------------


Sample = JointSample | ContactSample | ClockSample


def _key(sample: Sample) -> tuple[Any, ...]:
    """Return the identity of a sample, to match two reads of one bag (NaN-safe)."""
    return (type(sample).__name__, sample.receive, getattr(sample, 'finger', ''),
            getattr(sample, 'which', ''))


#: Parts of a reader error that mean the storage file is damaged (not a topic or type error).
_STORAGE_DAMAGE = (': cannot open bag: ', ': bag is truncated or corrupt after ')


def iter_bag_samples(bag: str | os.PathLike[str], topics: TopicMap) -> Iterator[Sample]:
    """Yield a bag's samples, as :func:`~grasp_state_monitor.bags.reader.read_samples` does.

    Messages are read and deserialized by rosbags (``read_samples``). When rosbags cannot
    read a rosbag2 bag's storage file to its
    end (truncated or corrupt: it cannot be opened, or a chunk cannot be read), the messages
    that remain readable are recovered with :func:`salvage_messages`: those not yielded yet
    are yielded, then the original error is raised with the number of messages recovered.
    Recovery continues only if it reproduces the last message already yielded (same order),
    so nothing is doubled.

    Raises:
        BagError: naming the bag and the problem; the samples before it were yielded.
    """
    yielded = 0
    last: Sample | None = None
    try:
        for sample in read_samples(bag, topics):
            yielded += 1
            last = sample
            yield sample
    except BagError as exc:
        text = str(exc)
        if not Path(bag).is_dir() or not any(part in text for part in _STORAGE_DAMAGE):
            raise
        extra = 0
        try:
            for index, sample in enumerate(_salvaged_samples(Path(bag), topics)):
                if index < yielded:
                    if index == yielded - 1 and last is not None and (
                            _key(sample) != _key(last)):
                        break                 # another order than rosbags': do not mix
                    continue
                extra += 1
                yield sample
        except BagError as inner:
            if extra == 0:
                raise exc from None
            raise BagError(f'{text}; {extra} more messages recovered from the readable '
                           f'part, then: {inner}') from exc
        if extra == 0:
            raise
        raise BagError(f'{text}; {extra} more messages recovered from the readable part'
                       ) from exc


def _salvaged_samples(bag: Path, topics: TopicMap) -> Iterator[Sample]:
    """Decode the messages of :func:`salvage_messages` into samples (with rosbags)."""
    return samples_from_cdr(salvage_messages(bag), topics, bag)


def salvage_messages(bag: str | os.PathLike[str]) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, timestamp_ns, cdr_bytes)`` from what is left of a rosbag2 bag.

    For bags that rosbags refuses to open: a sqlite3 file cut short (its page count is set to
    what remains, on a temporary copy) or with corrupt pages (rows are read in insertion order
    until the first bad page), or an mcap file without its summary and footer (records are
    scanned from the start; compressed chunks are decompressed with zstd or lz4). Messages
    come in storage order, which is recording order for bags written by rosbag2 or rosbags.
    Reading stops quietly at the first unreadable byte.

    Raises:
        BagError: if the bag has no sqlite3 or mcap storage file.
    """
    path = Path(bag)
    files = sorted(p for p in path.iterdir() if p.suffix in ('.db3', '.mcap'))
    if not files:
        raise BagError(f'{path}: no .db3 or .mcap storage file to recover messages from')
    for file in files:
        if file.suffix == '.db3':
            yield from _salvage_sqlite(file)
        else:
            yield from _salvage_mcap(file)


def _salvage_sqlite(file: Path) -> Iterator[tuple[str, str, int, bytes]]:
    import sqlite3

    with tempfile.TemporaryDirectory(prefix='grasp-replay-salvage-') as tmp:
        copy = Path(tmp) / file.name
        shutil.copyfile(file, copy)
        with open(copy, 'r+b') as fh:
            header = fh.read(100)
            if len(header) < 100 or not header.startswith(b'SQLite format 3\x00'):
                return
            page = struct.unpack('>H', header[16:18])[0]
            page = 65536 if page == 1 else page
            pages = copy.stat().st_size // page
            fh.truncate(pages * page)
            fh.seek(28)
            fh.write(struct.pack('>I', pages))
        conn = sqlite3.connect(f'file:{copy}?immutable=1', uri=True)
        try:
            try:
                topics = {tid: (name, msgtype) for tid, name, msgtype in
                          conn.execute('SELECT id, name, type FROM topics')}
                rows = conn.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')
                for tid, t_ns, data in rows:
                    if tid in topics:
                        yield topics[tid][0], topics[tid][1], int(t_ns), bytes(data)
            except sqlite3.DatabaseError:
                return
        finally:
            conn.close()


_MCAP_MAGIC = b'\x89MCAP0\r\n'
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x03, 0x04, 0x05, 0x06


def _mcap_records(data: bytes | memoryview, start: int = 0
                  ) -> Iterator[tuple[int, memoryview, bool]]:
    """``(opcode, content, complete)`` records of an mcap byte range.

    The last record may be cut short (``complete`` False, the content is what is there);
    nothing is yielded after it.
    """
    view = memoryview(data)
    pos, end = start, len(view)
    while pos + 9 <= end:
        op = view[pos]
        (length,) = struct.unpack_from('<Q', view, pos + 1)
        if pos + 9 + length > end:
            yield op, view[pos + 9:end], False
            return
        yield op, view[pos + 9:pos + 9 + length], True
        pos += 9 + length


def _mcap_string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, pos)
    if pos + 4 + n > len(buf):
        raise struct.error('string beyond the record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8'), pos + 4 + n


def _salvage_mcap(file: Path) -> Iterator[tuple[str, str, int, bytes]]:
    """Scan the complete message records of a damaged mcap file, chunks included.

    The mcap library's readers need complete records, but a recorder killed in the middle
    of a chunk leaves one partial chunk (rosbag2 writes large ones): its complete message
    records are still readable. Only used on files that rosbags refuses to read.
    """
    data = file.read_bytes()
    if not data.startswith(_MCAP_MAGIC):
        return
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}

    def walk(records: Iterator[tuple[int, memoryview, bool]]
             ) -> Iterator[tuple[str, str, int, bytes]]:
        for op, rec, complete in records:
            if op == _OP_CHUNK:
                # A chunk cut short still gives its complete records if it is uncompressed.
                (size,) = struct.unpack_from('<Q', rec, 16)
                compression, pos = _mcap_string(rec, 28)
                body = rec[pos + 8:]
                if complete:
                    (n,) = struct.unpack_from('<Q', rec, pos)
                    body = body[:n]
                elif compression:
                    return
                inner = _decompress(compression, body, size)
                if inner is None:
                    return
                yield from walk(_mcap_records(inner))
            elif not complete:
                return
            elif op == _OP_SCHEMA:
                (sid,) = struct.unpack_from('<H', rec, 0)
                schemas[sid] = _mcap_string(rec, 2)[0]
            elif op == _OP_CHANNEL:
                cid, sid = struct.unpack_from('<HH', rec, 0)
                channels[cid] = (_mcap_string(rec, 4)[0], sid)
            elif op == _OP_MESSAGE:
                (cid,) = struct.unpack_from('<H', rec, 0)
                (log_time,) = struct.unpack_from('<Q', rec, 6)
                topic, sid = channels.get(cid, ('', -1))
                if topic and sid in schemas:
                    yield topic, schemas[sid], int(log_time), bytes(rec[22:])

    with contextlib.suppress(struct.error, UnicodeDecodeError):
        yield from walk(_mcap_records(data, len(_MCAP_MAGIC)))


def _decompress(compression: str, body: memoryview, size: int) -> bytes | memoryview | None:
    try:
        if compression == '':
            return body
        if compression == 'zstd':
            try:
                from compression import zstd  # type: ignore[import-not-found]
            except ImportError:
                from backports import zstd  # type: ignore[import-not-found,no-redef]
            return zstd.decompress(bytes(body))
        if compression == 'lz4':
            import lz4.frame  # type: ignore[import-not-found]

            return lz4.frame.decompress(bytes(body))
    except Exception:  # a cut or corrupt chunk ends the readable part
        return None
    return None


# -- analysis -------------------------------------------------------------------------------


@dataclass
class FingerSummary:
    """What a replay found for one finger (bag seconds throughout).

    Attributes:
        finger: Finger name.
        predicted_outcome: The final predicted outcome: the last outcome (an
            :class:`~grasp_state_monitor.core.outcome.Outcome` value) predicted for a grasp state
            before the observed contact loss, or before the end of the bag if the contact
            was not lost; None if there never was a grasp state. (After a loss, what is left
            of the contact, e.g. on the rounded fingertip, says nothing about the grasp.)
        predicted_outcome_s: Bag time of that prediction (s).
        initial_predicted_outcome: The first outcome predicted for a grasp state.
        final_level: Level of the last report ('OK', 'WARN', 'ERROR', 'STALE').
        final_outcome: Outcome string of the last report (may be NO_CONTACT or STALE).
        first_warning_s: Bag time of the first WARN or ERROR report that predicted a loss of
            the object (a non-stable outcome), None if none did.
        first_warning_outcome: The outcome that report predicted.
        first_warning_message: Its message.
        contact_loss_s: Bag time the distal contact was observed lost in the bag data
            (reached the fingertip, or absent for :data:`LOSS_HOLD_S` after being present),
            None if it never was.
        contact_loss_kind: 'tip' (contact location reached l2) or 'separated'.
        lead_time_s: ``contact_loss_s - first_warning_s`` (s), None unless both exist;
            negative if the warning came after the loss.
        reports: Number of reports (timeline rows) of the finger.
        level_counts: Reports per level.
        input_problems: Rejected samples of the finger, as the last report states them.
        events: Level or outcome changes: ``{'stamp_s', 'level', 'outcome', 'message'}``.
        event_count: Number of changes (events beyond :data:`MAX_EVENTS` are not listed).
    """

    finger: str
    predicted_outcome: str | None = None
    predicted_outcome_s: float | None = None
    initial_predicted_outcome: str | None = None
    final_level: str | None = None
    final_outcome: str | None = None
    first_warning_s: float | None = None
    first_warning_outcome: str | None = None
    first_warning_message: str | None = None
    contact_loss_s: float | None = None
    contact_loss_kind: str | None = None
    lead_time_s: float | None = None
    reports: int = 0
    level_counts: dict[str, int] = field(default_factory=dict)
    input_problems: str = 'none'
    events: list[dict[str, Any]] = field(default_factory=list)
    event_count: int = 0


class _LossWatch:
    """Watch one finger's distal contact stream for the loss of the object."""

    __slots__ = ('absent_since', 'kind', 'l2', 'loss_s', 'seen')

    def __init__(self, l2: float) -> None:
        self.l2 = l2
        self.seen = False
        self.absent_since: float | None = None
        self.loss_s: float | None = None
        self.kind: str | None = None

    def feed(self, t: float, x: float) -> None:
        if self.loss_s is not None:
            return
        if x == x and x < self.l2:        # present, on the phalanx (x == x: not NaN)
            self.seen = True
            self.absent_since = None
        elif self.seen:
            if x == x:                    # at or beyond the fingertip
                self.loss_s, self.kind = t, 'tip'
            elif self.absent_since is None:
                self.absent_since = t
            elif t - self.absent_since >= LOSS_HOLD_S:
                self.loss_s, self.kind = self.absent_since, 'separated'


class BagReplay:
    """Feed samples to a supervisor as the node does and collect rows and events.

    Args:
        supervisor: The supervisor (fresh, or :meth:`~Supervisor.reset`).
        keep_rows: Keep the timeline rows (False: only the summary is built).
    """

    def __init__(self, supervisor: Supervisor, keep_rows: bool = True) -> None:
        self.supervisor = supervisor
        self.keep_rows = keep_rows
        self.rows: list[tuple[Any, ...]] = []
        self.messages = 0
        self.first_s: float | None = None
        self.last_s: float | None = None
        names = list(supervisor.fingers)
        self.summaries = {n: FingerSummary(n) for n in names}
        self._watch = {n: _LossWatch(supervisor.fingers[n].model.finger.l2) for n in names}
        self._last_key: dict[str, tuple[int, str]] = {}
        self._last: dict[str, FingerReport] = {}

    def feed(self, sample: Sample) -> None:
        """Feed one sample (a message of the bag) to the supervisor."""
        now = sample.receive
        self.messages += 1
        if self.first_s is None:
            self.first_s = now
        self.last_s = now
        if type(sample) is JointSample:
            update = self.supervisor.on_joint_state(
                JointStateRecord(sample.names, sample.positions, sample.velocities,
                                 sample.efforts, sample.stamp), now)
        elif type(sample) is ContactSample:
            finger = sample.finger
            if finger not in self._watch:
                return
            if sample.which == 'distal':
                self._watch[finger].feed(now, sample.x)
            update = self.supervisor.on_contact(
                finger, sample.which, ContactRecord(sample.stamp, sample.x, sample.frame_id),
                now)
        else:
            return
        if update.reports:
            for name, report in update.reports.items():
                self._note(name, report)

    def _note(self, name: str, r: FingerReport) -> None:
        if self.keep_rows:
            self.rows.append(timeline_row(r))
        s = self.summaries[name]
        s.reports += 1
        key = (int(r.level), r.outcome)
        if self._last_key.get(name) != key:
            self._last_key[name] = key
            s.event_count += 1
            if len(s.events) < MAX_EVENTS:
                s.events.append({'stamp_s': r.now_s, 'level': r.level.name,
                                 'outcome': r.outcome, 'message': r.message})
        if r.outcome in _OUTCOMES:
            if s.initial_predicted_outcome is None:
                s.initial_predicted_outcome = r.outcome
            loss = self._watch[name].loss_s
            if loss is None or r.now_s < loss or s.predicted_outcome is None:
                s.predicted_outcome = r.outcome
                s.predicted_outcome_s = r.now_s
            if (s.first_warning_s is None and r.outcome in _LOSS_OUTCOMES
                    and r.level in _WARNING_LEVELS):
                s.first_warning_s = r.now_s
                s.first_warning_outcome = r.outcome
                s.first_warning_message = r.message
        self._last[name] = r

    def finish(self) -> dict[str, FingerSummary]:
        """Complete the per-finger summaries (loss, lead time, final level) and return them."""
        for name, s in self.summaries.items():
            watch = self._watch[name]
            s.contact_loss_s, s.contact_loss_kind = watch.loss_s, watch.kind
            if s.contact_loss_s is not None and s.first_warning_s is not None:
                s.lead_time_s = s.contact_loss_s - s.first_warning_s
            last = self._last.get(name)
            if last is not None:
                s.final_level = last.level.name
                s.final_outcome = last.outcome
                s.input_problems = last.input_problems
        if self.keep_rows:
            counts: dict[str, dict[str, int]] = {n: {} for n in self.summaries}
            for row in self.rows:
                c = counts[row[1]]
                c[row[2]] = c.get(row[2], 0) + 1
            for name, c in counts.items():
                self.summaries[name].level_counts = c
        return self.summaries


@dataclass
class ReplayResult:
    """Timeline and summary of one bag.

    Attributes:
        bag: The bag's path.
        config: The parameter file's path ('' if built otherwise).
        fingers: Per-finger summaries.
        rows: Timeline rows in :data:`TIMELINE_COLUMNS` order.
        messages: Messages read (joint states, contacts and clock).
        start_s: Bag time of the first message read (s), None if none.
        end_s: Bag time of the last message read (s), None if none.
        error: What went wrong, naming the bag; None if the whole bag was read.
        wall_time_s: Time the analysis took (s).
    """

    bag: str
    config: str
    fingers: dict[str, FingerSummary]
    rows: list[tuple[Any, ...]]
    messages: int
    start_s: float | None
    end_s: float | None
    error: str | None = None
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether the whole bag was read."""
        return self.error is None

    def summary(self) -> dict[str, Any]:
        """Return the ``summary.json`` mapping (NaN and inf become null)."""
        duration = (self.end_s - self.start_s if self.start_s is not None
                    and self.end_s is not None else None)
        return _finite({
            'bag': self.bag, 'config': self.config, 'error': self.error,
            'messages': self.messages, 'updates': len(self.rows),
            'start_s': self.start_s, 'end_s': self.end_s, 'duration_s': duration,
            'wall_time_s': self.wall_time_s,
            'fingers': {n: asdict(s) for n, s in self.fingers.items()},
        })


def replay_bag(bag: str | os.PathLike[str], config: NodeConfig, topics: TopicMap, *,
               supervisor: Supervisor | None = None, config_path: str = '',
               progress: Callable[[int], None] | None = None,
               progress_every: int = 500) -> ReplayResult:
    """Replay one bag through the supervisor and collect the timeline and summary.

    Errors of the bag (truncated, corrupt, unknown topic, unknown type) do not raise: the
    result holds what was read before and says what went wrong in ``error``.

    Args:
        bag: A rosbag2 directory (sqlite3 or mcap) or a ROS 1 ``.bag`` file.
        config: The node configuration (:func:`load_config`).
        topics: The topics to read (:func:`topic_map`).
        supervisor: A supervisor to reuse (it is reset first); built from ``config`` if None.
        config_path: The parameter file's path, recorded in the summary.
        progress: Called with the number of messages read so far, every ``progress_every``
            messages and at the end.
        progress_every: Messages between two progress calls.
    """
    import time

    start = time.perf_counter()
    if supervisor is None:
        supervisor = build_supervisor(config)
    else:
        supervisor.reset()
    replay = BagReplay(supervisor)
    error: str | None = None
    feed = replay.feed
    count = 0
    try:
        for sample in iter_bag_samples(bag, topics):
            feed(sample)
            count += 1
            if progress is not None and count % progress_every == 0:
                progress(count)
    except BagError as exc:
        error = str(exc)
    if progress is not None:
        progress(count)
    fingers = replay.finish()
    return ReplayResult(os.fspath(bag), config_path, fingers, replay.rows, replay.messages,
                        replay.first_s, replay.last_s, error, time.perf_counter() - start)


# -- output files ---------------------------------------------------------------------------


def _finite(value: Any) -> Any:
    """Replace NaN/inf by None, recursively."""
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return repr(value) if value == value and value not in (math.inf, -math.inf) else (
            'nan' if value != value else ('inf' if value > 0 else '-inf'))
    return str(value)


def write_timeline(rows: Sequence[tuple[Any, ...]], path: str | os.PathLike[str]) -> Path:
    """Write timeline rows as CSV with the :data:`TIMELINE_COLUMNS` header.

    Floats are written in full precision (``nan``, ``inf`` for missing and unbounded).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    writer.writerow(TIMELINE_COLUMNS)
    writer.writerows([_cell(v) for v in row] for row in rows)
    path.write_text(buf.getvalue(), encoding='utf-8')
    return path


def read_timeline(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a ``timeline.csv`` back by column name: numbers as floats, flags as bools, text.

    See :func:`~grasp_state_monitor.supervision.fields.parse_timeline_cell`.
    """
    with open(path, encoding='utf-8', newline='') as fh:
        return [{key: parse_timeline_cell(key, value) for key, value in row.items()}
                for row in csv.DictReader(fh)]


def write_summary(result: ReplayResult, path: str | os.PathLike[str]) -> Path:
    """Write ``result.summary()`` as JSON (null for NaN and inf)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result.summary(), indent=2, allow_nan=False) + '\n',
                    encoding='utf-8')
    return path


def bag_output_names(bags: Sequence[str | os.PathLike[str]]) -> list[str]:
    """Output directory names of bags: the bag's name, made unique with its parents' names.

    A rosbag2 directory ``runs/set1/bag`` is called ``bag``, a ROS 1 file ``a.bag`` is
    called ``a``; when two bags would share a name, parent directory names are prefixed
    (``set1_bag``, ``set2_bag``); the same bag given twice gets a counter (``bag_1``).
    """
    paths = [Path(os.path.abspath(b)) for b in bags]

    def name(p: Path, depth: int) -> str:
        base = p.stem if p.suffix == '.bag' else p.name
        parents = [q.name for q in list(p.parents)[:depth] if q.name][::-1]
        return '_'.join([*parents, base]) or 'bag'

    depth = [0] * len(paths)
    names = [name(p, 0) for p in paths]
    for _ in range(8):
        changed = False
        for shared in set(names):
            group = [i for i, n in enumerate(names) if n == shared]
            if len(group) > 1 and len({paths[i] for i in group}) > 1:
                for i in group:
                    depth[i] += 1
                changed = True
        if not changed:
            break
        names = [name(p, d) for p, d in zip(paths, depth, strict=True)]
    seen: dict[str, int] = {}
    out = []
    for n in names:
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f'{n}_{k}')
    return out
