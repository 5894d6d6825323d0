"""Offline analysis of recorded bags through the supervisor that the live node runs.

Every joint-state and contact message of a bag is fed, in recording order, to the same
:class:`~grasp_state_monitor.supervision.supervisor.Supervisor` methods that the node's
subscription callbacks call (``on_joint_state`` and ``on_contact``), with the message's bag
time as the clock (what ``/clock`` says when :class:`~grasp_state_monitor.ros.player.BagPlayer`
plays the bag into a node with ``use_sim_time``). The supervisor is built from the node's
parameter file with :mod:`~grasp_state_monitor.supervision.parameters`, as the node builds it.
There is no second implementation of the grasp analysis here: this module only collects what
the supervisor reports.

:func:`replay_bag` does this message by message with ``method='messages'``; by default
(``method='batch'``) it has :mod:`~grasp_state_monitor.replay.batch` analyse the bag in
columns, a piece at a time, which hands the same instants to the same finger supervisors and
fills the same :class:`BagReplay` (same timeline, same grasps, same summary), and falls back
on the messages for a bag it does not take.

Per bag it produces:

* the timeline: one row per finger report (:data:`TIMELINE_COLUMNS`), handed on in pieces
  of columns as it grows to the timeline's consumers
  (:class:`~grasp_state_monitor.replay.timeline.TimelineConsumer`: ``timeline.csv``, the
  figure's sample of it) and kept as rows only if asked;
* its grasps, one per contact onset of a finger, each with its end, first warning and lead
  time (:mod:`~grasp_state_monitor.supervision.grasps`, a consumer of the same pieces that
  every replay has);
* per finger: the events (level or outcome changes), the final predicted outcome, the first
  warning that predicted a loss of the object, the first grasp that lost it and that
  grasp's lead time, and the counts of its grasps (:class:`FingerSummary`);
* an error, if the bag could only be read in part (the results cover the readable part).

The modules it orchestrates: :mod:`~grasp_state_monitor.replay.config` (the parameter file
and the topics), :mod:`~grasp_state_monitor.bags.salvage` (reading, with the recovery of a
damaged bag's readable part: the error is still reported) and
:mod:`~grasp_state_monitor.supervision.analysis` (first warning) and
:mod:`~grasp_state_monitor.supervision.grasps` (the grasps, their losses and lead times).

Times are bag seconds (float) at this interface; lengths in the finger's unit (m), angles in
rad, forces in N, torques in N m.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import csv
from dataclasses import asdict, dataclass, field
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.bags.reader import (
    BagError,
    ContactSample,
    ImuSample,
    JointSample,
    Sample,
    TactileSample,
    TopicMap,
)
from grasp_state_monitor.bags.salvage import iter_bag_samples, salvage_messages
from grasp_state_monitor.conventions import LOST_TIP
from grasp_state_monitor.replay.config import (
    build_supervisor,
    load_config,
    ReplayError,
    topic_map,
)
from grasp_state_monitor.replay.timeline import (
    read_timeline,
    TimelineConsumer,
    write_timeline,
)
from grasp_state_monitor.supervision.analysis import (
    ContactScaleWatch,
    LOSS_HOLD_S,
    OutcomeWatch,
)
from grasp_state_monitor.supervision.fields import (
    TIMELINE_COLUMNS,
    timeline_columns,
    timeline_row,
)
from grasp_state_monitor.supervision.grasps import (
    Grasp,
    GRASP_COLUMNS,
    grasp_tally,
    GraspSegmenter,
    tally_text,
)
from grasp_state_monitor.supervision.parameters import NodeConfig
from grasp_state_monitor.supervision.records import ImuRecord, TactileRecord
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    FingerReport,
    JointStateRecord,
    Level,
    Supervisor,
)

__all__ = [
    'LOSS_HOLD_S',
    'METHODS',
    'TIMELINE_COLUMNS',
    'BagReplay',
    'FingerSummary',
    'ReplayError',
    'ReplayResult',
    'bag_output_names',
    'build_supervisor',
    'grasp_rows',
    'iter_bag_samples',
    'load_config',
    'read_timeline',
    'replay_bag',
    'salvage_messages',
    'topic_map',
    'write_grasps',
    'write_summary',
    'write_timeline',
]


#: Name of each level (a dictionary look-up costs less than an enum's ``name``, per report).
_LEVEL_NAME = {level: level.name for level in Level}
#: At most this many events per finger are kept in the summary (the count says how many).
MAX_EVENTS = 2000


# -- analysis -------------------------------------------------------------------------------


@dataclass
class FingerSummary:
    """What a replay found for one finger (bag seconds throughout).

    The loss fields are those of the finger's first grasp that lost the object (its end
    ``lost_tip`` or ``lost_separated``, :mod:`~grasp_state_monitor.supervision.grasps`): a
    release is not a loss.

    Attributes:
        finger: Finger name.
        predicted_outcome: The final predicted outcome: the last outcome (an
            :class:`~grasp_state_monitor.core.outcome.Outcome` value) predicted for a grasp state
            up to the end of the first lost grasp, or to the end of the bag if no grasp was
            lost; None if there never was a grasp state. (After a loss, what is left
            of the contact, e.g. on the rounded fingertip, says nothing about the grasp.)
        predicted_outcome_s: Bag time of that prediction (s).
        initial_predicted_outcome: The first outcome predicted for a grasp state.
        final_level: Level of the last report ('OK', 'WARN', 'ERROR', 'STALE').
        final_outcome: Outcome string of the last report (may be NO_CONTACT or STALE).
        first_warning_s: Bag time of the first WARN or ERROR report that predicted a loss of
            the object (a non-stable outcome), None if none did.
        first_warning_outcome: The outcome that report predicted.
        first_warning_message: Its message.
        contact_loss_s: Bag time of the end of the first grasp that lost the object (its
            last report at the fingertip, or its first report without contact), None if
            no grasp lost it.
        contact_loss_kind: 'tip' (lost at the fingertip) or 'separated'.
        lead_time_s: That grasp's lead time: its end minus its first loss warning (s),
            None if it was not warned.
        reports: Number of reports (timeline rows) of the finger.
        level_counts: Reports per level.
        input_problems: Rejected samples of the finger, as the last report states them.
        events: Level or outcome changes: ``{'stamp_s', 'level', 'outcome', 'message'}``.
        event_count: Number of changes (events beyond :data:`MAX_EVENTS` are not listed).
        grasp_tally: The counts of the finger's grasps
            (:func:`~grasp_state_monitor.supervision.grasps.grasp_tally`).
        grasps_text: The same in one line (e.g. '9 grasps: 3 lost at the tip, ...').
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
    grasp_tally: dict[str, Any] = field(default_factory=dict)
    grasps_text: str = ''


#: Reports gathered before they are handed on to the timeline's consumers as one piece.
PIECE_REPORTS = 4096


class BagReplay:
    """Feed samples to a supervisor as the node does; collect the summary, grasps and timeline.

    The timeline goes in pieces of columns, as it grows, to the grasp segmentation
    (:attr:`segmenter`, always: the summary's loss fields come from the grasps) and to
    ``consumers`` (:class:`~grasp_state_monitor.replay.timeline.TimelineConsumer`); it is
    also kept as rows (:attr:`rows`) unless ``keep_rows`` is False.

    Args:
        supervisor: The supervisor (fresh, or :meth:`~Supervisor.reset`).
        keep_rows: Keep the timeline rows (False: the memory does not grow with the bag).
        keep_reports: Keep the reports too, in row order (:attr:`reports`).
        consumers: What takes the timeline piece by piece.
    """

    def __init__(self, supervisor: Supervisor, keep_rows: bool = True,
                 keep_reports: bool = False,
                 consumers: Sequence[TimelineConsumer] = ()) -> None:
        self.supervisor = supervisor
        self.keep_rows = keep_rows
        self.reports: list[FingerReport] | None = [] if keep_reports else None
        self.rows: list[tuple[Any, ...]] = []
        self.consumers = list(consumers)
        self.messages = 0
        self.first_s: float | None = None
        self.last_s: float | None = None
        names = list(supervisor.fingers)
        self.summaries = {n: FingerSummary(n) for n in names}
        self._outcomes = {n: OutcomeWatch() for n in names}
        self._scale = {n: ContactScaleWatch(supervisor.fingers[n].model.finger.l1,
                                            supervisor.fingers[n].model.finger.l2)
                       for n in names}
        self._joint_names: set[tuple[str, ...]] = set()
        self._last_key: dict[str, tuple[int, str]] = {}
        self._last: dict[str, FingerReport] = {}
        self._piece: list[FingerReport] = []
        #: Cuts the timeline's pieces into grasps
        #: (:mod:`~grasp_state_monitor.supervision.grasps`).
        self.segmenter = GraspSegmenter(names, supervisor.config.monitor.contact_timeout)
        #: The grasps found, by start time (complete after :meth:`finish`).
        self.grasps: list[Grasp] = []

    @property
    def updates(self) -> int:
        """Reports (timeline rows) so far, all fingers."""
        return sum(s.reports for s in self.summaries.values())

    def feed(self, sample: Sample) -> None:
        """Feed one sample (a message of the bag) to the supervisor."""
        now = sample.receive
        self.messages += 1
        if self.first_s is None:
            self.first_s = now
        self.last_s = now
        if type(sample) is JointSample:
            self._joint_names.add(sample.names)
            update = self.supervisor.on_joint_state(
                JointStateRecord(sample.names, sample.positions, sample.velocities,
                                 sample.efforts, sample.stamp), now)
        elif type(sample) is ContactSample:
            finger = sample.finger
            if finger not in self._scale:
                return
            self._scale[finger].feed(sample.which, sample.x)
            update = self.supervisor.on_contact(
                finger, sample.which, ContactRecord(sample.stamp, sample.x, sample.frame_id),
                now)
        elif type(sample) is TactileSample:
            update = self._tactile(sample, now)
            if update is None:
                return
        elif type(sample) is ImuSample:
            if sample.finger in self.supervisor.fingers:
                self.supervisor.on_imu(sample.finger, ImuRecord(
                    sample.stamp, sample.angular_velocity, sample.linear_acceleration,
                    sample.frame_id), now)
            return
        else:
            return
        if update.reports:
            for name, report in update.reports.items():
                self.note_finger(name, report)
                self.timeline([report])

    def _tactile(self, sample: TactileSample, now: float) -> Any:
        """Feed a pad frame; return the update (None: not a finger read from a pad)."""
        finger = sample.finger
        sup = self.supervisor.fingers.get(finger)
        if sup is None or sup.estimator is None:
            return None
        return self.supervisor.on_tactile(finger, TactileRecord(
            sample.stamp, sample.height, sample.width, sample.encoding, sample.is_bigendian,
            sample.step, sample.data, sample.frame_id), now)

    def timeline(self, reports: Sequence[FingerReport]) -> None:
        """Take the next reports of the timeline, in row order (all fingers mixed).

        Their summaries are taken separately (:meth:`note_finger`).
        """
        if self.keep_rows:
            self.rows.extend(map(timeline_row, reports))
        if self.reports is not None:
            self.reports.extend(reports)
        self._piece.extend(reports)
        if len(self._piece) >= PIECE_REPORTS:
            self._hand_on()

    def _hand_on(self) -> None:
        """Give the reports gathered to the segmentation and the consumers, as columns."""
        columns = timeline_columns(self._piece)
        self._piece = []
        self.segmenter.feed(columns)
        for consumer in self.consumers:
            consumer.feed(columns)

    def note_finger(self, name: str, r: FingerReport) -> None:
        """Take a report of finger ``name`` into its summary (events, counts, outcome watch)."""
        s = self.summaries[name]
        s.reports += 1
        level = _LEVEL_NAME[r.level]
        s.level_counts[level] = s.level_counts.get(level, 0) + 1
        key = (int(r.level), r.outcome)
        if self._last_key.get(name) != key:
            self._last_key[name] = key
            s.event_count += 1
            if len(s.events) < MAX_EVENTS:
                s.events.append({'stamp_s': r.now_s, 'level': level,
                                 'outcome': r.outcome, 'message': r.message})
        self._outcomes[name].report(r.now_s, level, r.outcome, r.message)
        self._last[name] = r

    def discard(self) -> None:
        """Tell the timeline's consumers that they are dropped unfinished (if they ask)."""
        for consumer in self.consumers:
            discard = getattr(consumer, 'discard', None)
            if discard is not None:
                discard()

    def finish(self) -> dict[str, FingerSummary]:
        """Complete the grasps, the timeline's consumers and the per-finger summaries.

        The summaries get the grasps' counts, the first lost grasp (its end and lead time),
        the final prediction and the final level. Returns them.
        """
        self._hand_on()
        for consumer in self.consumers:
            consumer.finish()
        segmenter = self.segmenter
        segmenter.finish(self.last_s)
        self.grasps = sorted(segmenter.grasps, key=lambda g: (g.start_s, g.finger))
        for name, s in self.summaries.items():
            v = self._outcomes[name].verdict(None)
            predicted = segmenter.predicted(name)
            s.predicted_outcome, s.predicted_outcome_s = predicted or (None, None)
            s.initial_predicted_outcome = v.initial_predicted_outcome
            s.first_warning_s, s.first_warning_outcome = v.first_warning_s, v.first_warning_outcome
            s.first_warning_message = v.first_warning_message
            mine = [g for g in self.grasps if g.finger == name]
            lost = min((g for g in mine if g.lost), key=lambda g: g.end_s, default=None)
            if lost is not None:
                s.contact_loss_s, s.lead_time_s = lost.end_s, lost.lead_time_s
                s.contact_loss_kind = 'tip' if lost.end == LOST_TIP else 'separated'
            s.grasp_tally = grasp_tally(mine)
            s.grasps_text = tally_text(s.grasp_tally)
            last = self._last.get(name)
            if last is not None:
                s.final_level = last.level.name
                s.final_outcome = last.outcome
                s.input_problems = last.input_problems
        return self.summaries

    def joint_problems(self) -> list[str]:
        """Return the fingers that never got a joint state, with the joints the bag has."""
        carried = sorted({n for names in self._joint_names for n in names})
        out = []
        for name, finger in self.supervisor.fingers.items():
            wanted = (finger.settings.proximal_joint, finger.settings.distal_joint)
            if finger.estimator is not None:
                driver = finger.settings.actuator_joint
                if not any(driver in names for names in self._joint_names):
                    out.append(f'finger {name!r} never got a joint state: no JointState of '
                               f"the bag carries its actuator joint {driver!r} (the bag's "
                               f'JointState carries: {", ".join(carried) or "none"}); set '
                               f'{name}.joints.actuator')
                continue
            if not any(set(wanted) <= set(names) for names in self._joint_names):
                out.append(f'finger {name!r} never got a joint state: no JointState of the '
                           f'bag carries both its joints {wanted[0]!r} and {wanted[1]!r} '
                           f'(the bag\'s JointState carries: {", ".join(carried) or "none"}); '
                           f'set {name}.joints.proximal and {name}.joints.distal')
        return out if self._joint_names else []

    def input_warnings(self) -> list[str]:
        """Return what is implausible in the inputs: for each finger's size, and refused.

        The refused inputs are counted in one line (:func:`refused_inputs`).
        """
        return [*(f'finger {name!r}: {problem}: are the bag and the parameter file in the '
                  'same length unit?' for name, watch in self._scale.items()
                  for problem in watch.problems()),
                *refused_inputs(self.supervisor)]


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
        error: What went wrong, naming the bag; None if the whole bag was read and every
            finger got a joint state.
        wall_time_s: Time the analysis took (s).
        warnings: What is implausible in the inputs, naming the bag (the results stand).
        method: How the bag was replayed: 'batch' (in columns) or 'messages'.
        fallback: Why a batch replay was made message by message ('' if it was not).
        reports: The supervisor's reports in row order, if kept (``keep_reports``).
        grasps: The grasps of every finger, by start time
            (:mod:`~grasp_state_monitor.supervision.grasps`), kept rows or not.
        updates: Reports (timeline rows) of all fingers; None: ``len(rows)``.
        consumers: The timeline's consumers that took the whole timeline (those of the
            way the bag was replayed: after a fallback, the second set).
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
    warnings: list[str] = field(default_factory=list)
    method: str = 'messages'
    fallback: str = ''
    reports: list[FingerReport] | None = None
    grasps: list[Grasp] = field(default_factory=list)
    updates: int | None = None
    consumers: list[TimelineConsumer] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether the whole bag was read."""
        return self.error is None

    @property
    def update_count(self) -> int:
        """Reports (timeline rows) of all fingers, kept as rows or not."""
        return len(self.rows) if self.updates is None else self.updates

    def summary(self) -> dict[str, Any]:
        """Return the ``summary.json`` mapping (NaN and inf become null)."""
        duration = (self.end_s - self.start_s if self.start_s is not None
                    and self.end_s is not None else None)
        return _finite({
            'bag': self.bag, 'config': self.config, 'error': self.error,
            'messages': self.messages, 'updates': self.update_count,
            'start_s': self.start_s, 'end_s': self.end_s, 'duration_s': duration,
            'wall_time_s': self.wall_time_s, 'warnings': list(self.warnings),
            'fingers': {n: asdict(s) for n, s in self.fingers.items()},
            'grasps': grasp_rows(self.grasps),
        })


#: How :func:`replay_bag` replays a bag: in columns (falling back on the messages), or
#: message by message as the node is fed.
METHODS = ('batch', 'messages')
#: Why a bag with tactile pad frames is replayed message by message.
TACTILE_FALLBACK = ('tactile pad frames are replayed message by message (the estimator '
                    'follows the stream)')


def replay_bag(bag: str | os.PathLike[str], config: NodeConfig, topics: TopicMap, *,
               supervisor: Supervisor | None = None, config_path: str = '',
               progress: Callable[[int], None] | None = None,
               progress_every: int = 500, method: str = 'batch',
               keep_reports: bool = False, keep_rows: bool = True,
               consumers: Callable[[], Sequence[TimelineConsumer]] | None = None,
               fork: bool = False) -> ReplayResult:
    """Replay one bag through the supervisor and collect the timeline and summary.

    Errors of the bag (truncated, corrupt, unknown topic, unknown type) do not raise: the
    result holds what was read before and says what went wrong in ``error``.

    Args:
        bag: A rosbag2 directory (sqlite3 or mcap) or a ROS 1 ``.bag`` file.
        config: The node configuration (:func:`load_config`).
        topics: The topics to read (:func:`topic_map`).
        supervisor: A supervisor to reuse (it is restarted first: nothing of a run before
            reaches this one); built from ``config`` if None.
        config_path: The parameter file's path, recorded in the summary.
        progress: Called with the number of messages read so far, every ``progress_every``
            messages and at the end.
        progress_every: Messages between two progress calls.
        method: 'batch': the bag in columns, piece by piece
            (:mod:`~grasp_state_monitor.replay.batch`, which gives a bag it does not take
            to the messages); 'messages': as the node is fed. Both give the same results.
        keep_reports: Keep the supervisor's reports in :attr:`ReplayResult.reports`.
        keep_rows: Keep the timeline's rows in :attr:`ReplayResult.rows` (False: the memory
            does not grow with the bag).
        consumers: Makes the timeline's consumers, which take it piece by piece
            (:class:`~grasp_state_monitor.replay.timeline.TimelineConsumer`); called again
            for a fresh set if the batch replay falls back on the messages (the first set
            is dropped unfinished, and a consumer with a ``discard()`` is told so). The set
            that took the timeline is in the result.
        fork: Read and decode the bag in a forked process of its own while the batch
            replay supervises (:mod:`~grasp_state_monitor.replay.pipeline`; the same
            results).

    Raises:
        ValueError: for an unknown ``method``.
    """
    import time

    if method not in METHODS:
        raise ValueError(f'method must be one of {", ".join(METHODS)} (got {method!r})')
    start = time.perf_counter()
    if supervisor is None:
        supervisor = build_supervisor(config, topics)

    replay, error, why = _replay(bag, topics, supervisor, method, (progress, progress_every),
                                 (keep_rows, keep_reports, consumers), fork)
    fingers = replay.finish()
    name = os.fspath(bag)
    problems = [error] if error else []
    problems += [f'{name}: {p}' for p in replay.joint_problems()]
    return ReplayResult(name, config_path, fingers, replay.rows, replay.messages,
                        replay.first_s, replay.last_s, '; '.join(problems) or None,
                        time.perf_counter() - start,
                        [f'{name}: {w}' for w in replay.input_warnings()],
                        method='messages' if why or method == 'messages' else 'batch',
                        fallback=why, reports=replay.reports, grasps=replay.grasps,
                        updates=replay.updates, consumers=replay.consumers)


def refused_inputs(supervisor: Supervisor) -> list[str]:
    """Return the inputs the checks refused over a replay, counted by kind, in one line.

    Empty if none was. A refused sample reaches no finger's report: a JointState whose
    arrays differ in length, a stamp from the future, ... (``input_problems`` of the
    summary names only those of the fingers).
    """
    counts, latest = supervisor.problem_counts, supervisor.latest_problem
    if not counts or latest is None:
        return []
    kinds = ', '.join(f'{kind} {n}' for kind, n in sorted(counts.items()))
    return [f'{sum(counts.values())} input samples were refused ({kinds}); the latest: '
            f'{latest.message}']


def _replay(bag: str | os.PathLike[str], topics: TopicMap, supervisor: Supervisor,
            method: str, progress: tuple[Callable[[int], None] | None, int],
            keep: tuple[bool, bool, Callable[[], Sequence[TimelineConsumer]] | None],
            fork: bool) -> tuple[BagReplay, str | None, str]:
    """Replay a bag in columns, or message by message if asked or if the columns refuse it.

    ``keep``: ``replay_bag``'s ``keep_rows``, ``keep_reports`` and ``consumers``; ``fork``
    its ``fork``.

    Returns:
        The collector that took the bag, the bag's error (None if none) and why the batch
        replay gave the bag to the messages ('' if it did not).
    """
    keep_rows, keep_reports, consumers = keep

    def fresh() -> BagReplay:
        supervisor.restart()
        return BagReplay(supervisor, keep_rows=keep_rows, keep_reports=keep_reports,
                         consumers=consumers() if consumers is not None else ())

    why = ''
    if method == 'batch' and topics.tactile:
        why = TACTILE_FALLBACK
    elif method == 'batch':
        from grasp_state_monitor.replay.batch import replay_columns

        replay = fresh()
        why = replay_columns(Path(bag), topics, supervisor, replay, progress[0],
                             fork=fork) or ''
        if not why:
            return replay, None, ''
        replay.discard()
    replay = fresh()
    return replay, _feed_messages(replay, bag, topics, *progress), why


def _feed_messages(replay: BagReplay, bag: str | os.PathLike[str], topics: TopicMap,
                   progress: Callable[[int], None] | None, progress_every: int) -> str | None:
    """Feed every message of a bag to the replay; return the bag's error, None if none."""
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
    return error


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
    """Return a float in full precision (``nan``, ``inf``, ``-inf``), anything else as text."""
    if isinstance(value, float):
        return repr(value) if value == value and value not in (math.inf, -math.inf) else (
            'nan' if value != value else ('inf' if value > 0 else '-inf'))
    return str(value)


def grasp_rows(grasps: Sequence[Grasp]) -> list[dict[str, Any]]:
    """Return grasps as mappings of their columns (:data:`GRASP_COLUMNS`)."""
    return [dict(zip(GRASP_COLUMNS, g.row(), strict=True)) for g in grasps]


def write_grasps(grasps: Sequence[Grasp], path: str | os.PathLike[str]) -> Path:
    """Write ``grasps.csv``: one row per grasp, :data:`GRASP_COLUMNS` (empty: no value).

    Floats are written in full precision; ``warned`` as 1 or 0.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    writer.writerow(GRASP_COLUMNS)
    writer.writerows(['' if v is None else int(v) if isinstance(v, bool) else _cell(v)
                      for v in g.row()] for g in grasps)
    path.write_text(buf.getvalue(), encoding='utf-8')
    return path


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
    return _counted(names)


def _counted(names: Sequence[str]) -> list[str]:
    """Return the names with a counter on each repeat, unique against every other name too.

    >>> _counted(['bag', 'bag', 'bag_1'])
    ['bag', 'bag_2', 'bag_1']
    """
    taken = set(names)
    seen: set[str] = set()
    out = []
    for n in names:
        if n not in seen:
            seen.add(n)
            out.append(n)
            continue
        k = 1
        while f'{n}_{k}' in taken:
            k += 1
        taken.add(f'{n}_{k}')
        out.append(f'{n}_{k}')
    return out
