"""Many bags at once: run the replay of each bag locally or on a Dask cluster, and sum up.

A bag is analysed by one task (:func:`analyse_bag`): it replays the bag, draws its files into
a scratch directory on the machine that runs it and returns a short result and where the
files are. The caller brings the files over (:func:`fetch_bag_files`: copied from a local
process pool's task, read a part of :data:`PART_BYTES` at a time by tasks sent to the Dask
worker that made them), so that only the bags need to be readable where the tasks run, the
outputs land on the caller's machine, and neither side holds a whole timeline. The same task
runs in a local process pool (``--jobs``) and on a ``dask.distributed`` cluster
(``--scheduler``), so both give the same files, byte for byte.

The fleet files sum the results up, one row per bag and finger (:data:`FLEET_COLUMNS`):
``fleet.csv`` (:func:`write_fleet_csv`) and ``fleet.png``
(:func:`grasp_state_monitor.viz.fleet.write_fleet_figure`). Beside the finger's first lost
grasp (``contact_loss_s``, its ``lead_time_s``), a row counts the finger's grasps
(:data:`~grasp_state_monitor.supervision.grasps.TALLY_FIELDS`): losses by kind, warned and
missed losses, false alarms and the lead times of the warned losses.

Times are bag seconds; a lead time is a lost grasp's end minus its first loss warning (s).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
import contextlib
import csv
from dataclasses import dataclass
import functools
import gc
import math
import os
from pathlib import Path
import sys
import tempfile
from typing import Any, TYPE_CHECKING

if TYPE_CHECKING:
    from concurrent.futures import Executor, Future

from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.supervision.grasps import Grasp, grasp_tally, TALLY_FIELDS, tally_text

__all__ = [
    'BAG_FILES',
    'FETCH_POLL_S',
    'FLEET_COLUMNS',
    'LEVELS',
    'LOST_WORKER_RETRIES',
    'PART_BYTES',
    'REPORTS',
    'BagFiles',
    'WorkerLostError',
    'analyse_bag',
    'collector_paused',
    'configured',
    'failed_result',
    'fetch_bag_files',
    'fleet_grasps',
    'fleet_rows',
    'fleet_text',
    'late_or_missing',
    'process_bag',
    'progress_bar',
    'read_part',
    'remove_scratch',
    'run_tasks',
    'timeline_consumers',
    'unwritten_result',
    'write_fleet_csv',
]

#: Files of one bag's analysis, in the order they are written.
BAG_FILES = ('timeline.csv', 'summary.json', 'grasps.csv', 'report.png')
#: Diagnostic levels counted per finger in the fleet table.
LEVELS = ('OK', 'WARN', 'ERROR', 'STALE')
#: Columns of ``fleet.csv``: one row per bag and finger (a bag without any finger result,
#: e.g. unreadable, has one row with an empty finger and its error).
FLEET_COLUMNS = ('bag', 'finger', 'predicted_outcome', 'first_warning_s', 'contact_loss_s',
                 'lead_time_s', *(f'{level.lower()}_reports' for level in LEVELS), 'messages',
                 'error', *TALLY_FIELDS)

#: A bag task: ``(bag, out_dir, config_path, params, topics_override, report, method)``
#: (``report`` as :func:`process_bag` takes it, ``method`` as
#: :func:`~grasp_state_monitor.replay.bag_replay.replay_bag` does).
Task = tuple[str, str, str, dict[str, Any], dict[str, Any], 'bool | str', str]


def _message_total(bag: str) -> int | None:
    """Return the number of messages in a bag (for the progress bar), None if unreadable."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import get_typestore, Stores

        with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
            return int(r.message_count)
    except Exception:
        return None


#: Seconds a run lasts before its progress bar appears (a short run shows none), unless the
#: environment variable ``GRASP_STATE_PROGRESS_DELAY`` gives another number of seconds.
PROGRESS_DELAY_S = 0.5


def progress_delay_s() -> float:
    """Return the progress bar's delay (s): ``$GRASP_STATE_PROGRESS_DELAY``, else 0.5.

    >>> progress_delay_s() >= 0.0
    True
    """
    text = os.environ.get('GRASP_STATE_PROGRESS_DELAY', '')
    try:
        value = float(text) if text else PROGRESS_DELAY_S
    except ValueError:
        return PROGRESS_DELAY_S
    return value if math.isfinite(value) and value >= 0.0 else PROGRESS_DELAY_S


def progress_bar(enabled: bool, total: int | None, desc: str, unit: str) -> Any:
    """Return a tqdm bar on stderr (after :func:`progress_delay_s`), None if disabled."""
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit=unit, delay=progress_delay_s(), file=sys.stderr,
                dynamic_ncols=True, leave=False)


#: What :func:`process_bag` draws: every bag's ``report.png``, only the flagged bags' (a
#: grasp lost or warned of a loss, or an error), or none.
REPORTS = ('all', 'flagged', 'none')


def process_bag(bag: str, out_dir: str, config_path: str, params: dict[str, Any],
                topics_override: dict[str, Any], *, report: bool | str = True,
                progress: bool = False, method: str = 'batch', fork: bool = False
                ) -> dict[str, Any]:
    """Replay one bag and write its files into ``out_dir``; return a short result.

    Runs in the task's process (a local worker with ``--jobs``, a Dask worker with
    ``--scheduler``). A bag that does not exist is refused: nothing is written for it, not
    even ``out_dir``. The configuration is read and its finger models are built once per
    process (:func:`configured`); each bag gets a fresh supervisor on them. The timeline is
    written as the replay makes it, its grasps are cut from the same pieces, and the figure
    is drawn from a bounded part of it (:func:`timeline_consumers`), so the memory is set by
    the replay's piece, not by the bag. Under 'flagged', that part is kept for every bag and
    the figure drawn once the grasps say the bag is flagged.

    Args:
        bag: The bag (a rosbag2 directory or a ROS 1 file).
        out_dir: Where its files go.
        config_path: The node's parameter file.
        params: Parameter overrides (``-p``).
        topics_override: The ``--topics-from`` mapping.
        report: Which bags get a ``report.png`` (:data:`REPORTS`; True is 'all', False
            'none'): 'flagged' draws it for a bag with a lost grasp, a loss warning or an
            error only.
        progress: Show a progress bar of the bag's messages.
        method: 'batch' or 'messages' (:func:`~grasp_state_monitor.replay.bag_replay.replay_bag`).
        fork: Read the bag and write its timeline in forked processes of their own while
            this one supervises, if the bag is long enough for it to pay
            (:mod:`~grasp_state_monitor.replay.pipeline`: the same files; for a process
            that replays one bag at a time on a machine with a core to spare, not for the
            fleet's workers).

    Returns:
        The result as a dict with the keys ``'bag'``, ``'out'``, ``'error'``,
        ``'messages'``, ``'updates'``, ``'wall_time_s'``, ``'warnings'``, ``'report'``
        (whether report.png was drawn), ``'written'`` (whether the bag's files were: not
        for a bag that does not exist) and ``'fingers'``, which maps each finger to its
        ``predicted_outcome``, ``first_warning_s``, ``contact_loss_s``, ``lead_time_s``,
        ``level_counts``, ``grasp_tally``, ``grasps_text`` and ``grasps`` (each grasp's
        ``[end, warned, lead_time_s]``).
    """
    from grasp_state_monitor.bags.reader import missing_bag
    from grasp_state_monitor.replay.bag_replay import build_supervisor, replay_bag

    rule = _report_rule(report)
    missing = missing_bag(bag)
    if missing is not None:
        return unwritten_result(bag, out_dir, missing)
    if fork:
        from grasp_state_monitor.replay.pipeline import worth_forking

        fork = worth_forking(bag)
    config, topics, models = configured(config_path, params, topics_override)
    supervisor = build_supervisor(config, topics, models)
    out = Path(out_dir)
    bar = progress_bar(progress, _message_total(bag) if progress else None,
                       os.path.basename(os.path.normpath(bag)), 'msg')
    try:
        result = replay_bag(bag, config, topics, supervisor=supervisor,
                            config_path=config_path, progress=_ticker(bar), method=method,
                            keep_rows=False, fork=fork, consumers=functools.partial(
                                timeline_consumers, out, supervisor, rule != 'none', fork))
    finally:
        if bar is not None:
            bar.close()
    return _finished(bag, out_dir, result, supervisor, rule)


def _finished(bag: str, out_dir: str, result: Any, supervisor: Any,
              rule: str) -> dict[str, Any]:
    """Write a replayed bag's files (``report.png`` under ``rule``); return its short result."""
    out = Path(out_dir)
    errors = [result.error] if result.error else []
    draw = _draws(rule, result)
    errors += _write_files(result, supervisor, out, draw)
    short = _short_result(bag, out_dir, result, errors)
    short['report'] = draw
    short['written'] = True
    return short


def _report_rule(report: bool | str) -> str:
    """Return the :data:`REPORTS` rule of ``report`` (True is 'all', False 'none').

    >>> _report_rule(True), _report_rule('flagged')
    ('all', 'flagged')

    Raises:
        ValueError: for a rule that is not one of :data:`REPORTS`.
    """
    which = ({True: 'all', False: 'none'}[report] if isinstance(report, bool) else report)
    if which not in REPORTS:
        raise ValueError(f'report must be one of {", ".join(REPORTS)} (got {report!r})')
    return which


def _draws(rule: str, result: Any) -> bool:
    """Whether a bag's report.png is drawn under ``rule`` (:data:`REPORTS`), once replayed."""
    if rule != 'flagged':
        return rule == 'all'
    return bool(result.error) or any(g.lost or g.warned for g in result.grasps)


#: The configurations read in this process: key -> (configuration, topics, finger models).
_CONFIGURED: dict[tuple[Any, ...], tuple[Any, Any, dict[str, Any]]] = {}
#: Configurations kept (a fleet uses one; a long-lived Dask worker may see a few).
_KEPT_CONFIGURATIONS = 4


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector in the block (as it was after it).

    For work that makes many objects that all live on (imports, a configuration's models
    and planes): the collector would walk them again and again on the way and free none.
    """
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def configured(config_path: str, params: dict[str, Any], topics_override: dict[str, Any]
               ) -> tuple[Any, Any, dict[str, Any]]:
    """Return the node configuration, topics and finger models of a parameter file.

    Read and built once per process and file (its path, size and modification time),
    parameters and topic map: the planes are loaded once, not once per bag. Once built,
    the objects of the process (the modules loaded, the configuration) are moved out of
    the cyclic collector's way (:func:`gc.freeze`): they live as long as the process, and
    every collection of the bags after, the last one at the exit included, walked them all
    (about 120 000 objects); they are given back to it when the configurations kept are
    dropped.
    """
    try:
        info = os.stat(config_path)
        stamp: tuple[Any, ...] = (info.st_mtime_ns, info.st_size)
    except OSError:
        stamp = ()
    key = (os.path.abspath(config_path), stamp, repr(sorted(params.items())),
           repr(topics_override))
    kept = _CONFIGURED.get(key)
    if kept is None:
        if len(_CONFIGURED) >= _KEPT_CONFIGURATIONS:
            _CONFIGURED.clear()
            gc.unfreeze()
        with collector_paused():
            kept = _CONFIGURED[key] = _configuration(config_path, params, topics_override)
        gc.freeze()
    return kept


def _configuration(config_path: str, params: dict[str, Any], topics_override: dict[str, Any]
                   ) -> tuple[Any, Any, dict[str, Any]]:
    """Read a parameter file; build its configuration, topics and finger models."""
    from grasp_state_monitor.replay.bag_replay import build_supervisor, load_config, topic_map

    config = load_config(config_path, params)
    topics = topic_map(config, topics_override)
    models = {n: f.model for n, f in build_supervisor(config, topics).fingers.items()}
    return config, topics, models


def timeline_consumers(out: Path, supervisor: Any, report: bool, fork: bool = False
                       ) -> list[Any]:
    """Return what takes a bag's timeline as the replay makes it, in ``out``.

    ``timeline.csv`` (:class:`~grasp_state_monitor.replay.timeline.TimelineWriter`, in a
    forked process of its own with ``fork``:
    :class:`~grasp_state_monitor.replay.pipeline.ForkedConsumer`), first,
    and with ``report`` (a figure may be drawn) the part of the timeline ``report.png`` is
    drawn from (:class:`~grasp_state_monitor.viz.report.ReportTimeline`). A further consumer
    of the timeline's columns (``feed(columns)``, ``finish()``) is one more item here. (The
    grasps are cut from the same pieces by every replay:
    :attr:`~grasp_state_monitor.replay.bag_replay.BagReplay.segmenter`.)
    """
    from grasp_state_monitor.replay.timeline import TimelineWriter

    writer: Any = TimelineWriter(out / 'timeline.csv')
    if fork:
        from grasp_state_monitor.replay.pipeline import ForkedConsumer

        writer = ForkedConsumer(writer)
    consumers: list[Any] = [writer]
    if report:
        from grasp_state_monitor.viz.report import ReportTimeline

        consumers.append(ReportTimeline(list(supervisor.fingers)))
    return consumers


def _ticker(bar: Any) -> Callable[[int], None] | None:
    """Return the replay's progress callback that moves ``bar`` (None without a bar)."""
    if bar is None:
        return None
    done = [0]

    def tick(count: int) -> None:
        bar.update(count - done[0])
        done[0] = count

    return tick


def _write_files(result: Any, supervisor: Any, out: Path, report: bool) -> list[str]:
    """Write ``summary.json``, ``grasps.csv`` and ``report.png`` (the timeline was written).

    Returns:
        The problems, if any.
    """
    from grasp_state_monitor.replay.bag_replay import write_grasps, write_summary

    errors = []
    written = result.consumers[0].error
    try:
        if written is not None:
            raise written
        write_summary(result, out / 'summary.json')
        write_grasps(result.grasps, out / 'grasps.csv')
    except OSError as exc:
        errors.append(f'{out}: cannot write the results: {exc}')
    if report:
        try:
            from grasp_state_monitor.viz.report import write_report

            planes = {name: sup.model.plane for name, sup in supervisor.fingers.items()}
            write_report(result.consumers[1], result.summary(), planes, out / 'report.png')
        except Exception as exc:  # a figure problem must not lose the other results
            errors.append(f'{out / "report.png"}: cannot draw the report: '
                          f'{type(exc).__name__}: {exc}')
    return errors


def _short_result(bag: str, out_dir: str, result: Any, errors: list[str]) -> dict[str, Any]:
    """Return what :func:`process_bag` returns of a replay result."""
    return {
        'bag': bag, 'out': out_dir, 'error': '; '.join(errors) or None,
        'messages': result.messages, 'updates': result.update_count,
        'wall_time_s': result.wall_time_s, 'warnings': list(result.warnings),
        'fingers': {n: {'predicted_outcome': s.predicted_outcome,
                        'first_warning_s': s.first_warning_s,
                        'contact_loss_s': s.contact_loss_s, 'lead_time_s': s.lead_time_s,
                        'level_counts': dict(s.level_counts),
                        'grasp_tally': dict(s.grasp_tally), 'grasps_text': s.grasps_text,
                        'grasps': [[g.end, g.warned, g.lead_time_s] for g in result.grasps
                                   if g.finger == n]}
                    for n, s in result.fingers.items()},
    }


#: Bytes of a part of a bag's file sent back from the machine of its task (each side holds
#: one part at a time: a worker's memory is set by the replay's piece, not by the bag).
PART_BYTES = 8 << 20
#: How often (s) a wait for a part of a bag's files asks the scheduler whether the worker that
#: holds them is still there (a worker busy with a long bag answers late, a lost one never).
FETCH_POLL_S = 1.0
#: Times a bag whose worker left with its files is replayed again before it is an error row.
LOST_WORKER_RETRIES = 1


@dataclass(frozen=True)
class BagFiles:
    """Where a task left the files of one bag's analysis: a scratch directory of its machine.

    Attributes:
        host: The name of the machine that ran the task.
        worker: The address of the Dask worker that ran it ('' outside a Dask cluster).
        scratch: The directory.
        sizes: The size (bytes) of each file, by name.
    """

    host: str
    worker: str
    scratch: str
    sizes: dict[str, int]


def _worker_address() -> str:
    """Return the address of the Dask worker running this task, '' outside one."""
    if 'distributed' not in sys.modules:
        return ''
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except ValueError:       # not in a worker
        return ''


def analyse_bag(bag: str, out_dir: str, config_path: str, params: dict[str, Any],
                topics_override: dict[str, Any], report: bool | str = True,
                method: str = 'batch') -> tuple[dict[str, Any], BagFiles]:
    """Analyse one bag where the task runs; leave its files in a scratch directory there.

    The task needs no access to ``out_dir`` (it only names the result); bring the files
    over with :func:`fetch_bag_files`, a part at a time.

    Returns:
        ``(result, files)``, ``result`` as :func:`process_bag` returns it, with ``out`` =
        ``out_dir``.
    """
    import socket

    scratch = tempfile.mkdtemp(prefix='grasp-state-replay-')
    result = process_bag(bag, scratch, config_path, params, topics_override, report=report,
                         method=method)
    sizes = {name: (Path(scratch) / name).stat().st_size for name in BAG_FILES
             if (Path(scratch) / name).is_file()}
    result['out'] = out_dir
    if result.get('error'):
        result['error'] = result['error'].replace(scratch, out_dir)
    return result, BagFiles(socket.gethostname(), _worker_address(), scratch, sizes)


def read_part(path: str, offset: int, size: int) -> bytes:
    """Return ``size`` bytes of a file from ``offset`` on (a task on the file's machine)."""
    with open(path, 'rb') as fh:
        fh.seek(offset)
        return fh.read(size)


def remove_scratch(scratch: str) -> None:
    """Remove a task's scratch directory (a task on its machine)."""
    import shutil

    shutil.rmtree(scratch, ignore_errors=True)


#: Runs a function where a Dask worker (by address) left a bag's files: ``submit(address)``
#: gives that worker's ``submit``.
Pinned = Callable[[str], Callable[..., 'Future[Any]']]


#: Whether a Dask worker (by address) is still in the cluster.
Alive = Callable[[str], bool]


class WorkerLostError(GraspStateError):
    """The worker that holds a bag's files has left the cluster: the files are lost."""


def fetch_bag_files(files: BagFiles, out_dir: str | os.PathLike[str],
                    pinned: Pinned | None = None, alive: Alive | None = None,
                    poll_s: float = FETCH_POLL_S) -> list[str]:
    """Write a task's files into ``out_dir``, a part at a time; remove its scratch directory.

    Files on this machine (a local process pool's task) are copied; those of a Dask worker
    are read there, :data:`PART_BYTES` at a time, by tasks that ``pinned`` sends to it.

    Returns:
        The problems, if any.

    Raises:
        WorkerLostError: if ``alive`` says that the worker has left while a part is awaited
            (asked every ``poll_s`` s; without ``alive`` the wait has no end).
    """
    import shutil
    import socket

    out = Path(out_dir)
    here = not files.worker and files.host == socket.gethostname()

    def remote(fn: Callable[..., Any], *args: Any) -> Any:
        assert pinned is not None
        future = pinned(files.worker)(fn, *args)
        while True:
            try:
                return future.result(timeout=poll_s)
            except TimeoutError:
                if alive is not None and not alive(files.worker):
                    raise WorkerLostError(f'the worker {files.worker} that replayed it has '
                                          'left the cluster: its files are lost') from None

    run = (lambda fn, *args: fn(*args)) if here or pinned is None else remote
    answering = True
    try:
        if files.sizes:   # a bag refused has none: no directory for it
            out.mkdir(parents=True, exist_ok=True)
        for name in BAG_FILES:
            if name not in files.sizes:
                continue
            source = os.path.join(files.scratch, name)
            if here:
                shutil.copyfile(source, out / name)
                continue
            try:
                with (out / name).open('wb') as fh:
                    for offset in range(0, files.sizes[name], PART_BYTES):
                        fh.write(run(read_part, source, offset, PART_BYTES))
            except WorkerLostError:
                (out / name).unlink(missing_ok=True)   # no file cut short under its name
                answering = False
                raise
    except OSError as exc:
        return [f'{out}: cannot write the results: {exc}']
    finally:
        if answering:
            run(remove_scratch, files.scratch)
    return []


def failed_result(bag: str, out_dir: str, exc: BaseException) -> dict[str, Any]:
    """Return the result of a bag whose task itself failed (e.g. a lost worker)."""
    return unwritten_result(bag, out_dir, f'{bag}: {type(exc).__name__}: {exc}')


def unwritten_result(bag: str, out_dir: str, error: str) -> dict[str, Any]:
    """Return the result of a bag for which nothing was written, with the reason."""
    return {'bag': bag, 'out': out_dir, 'error': error, 'messages': 0, 'updates': 0,
            'wall_time_s': 0.0, 'warnings': [], 'report': False, 'written': False,
            'fingers': {}}


def run_tasks(executor: Executor, tasks: Sequence[Task],
              done: Callable[[dict[str, Any]], None], pinned: Pinned | None = None,
              alive: Alive | None = None) -> None:
    """Run bag tasks on ``executor`` (a process pool or a Dask executor) as they complete.

    Each finished task's files are brought to this machine (:func:`fetch_bag_files`, with
    ``pinned`` and ``alive`` for a Dask cluster's workers), then ``done(result)`` is called,
    in completion order. A task that raises gives a :func:`failed_result`. A task whose
    worker has left before its files came (:class:`WorkerLostError`) is submitted again
    (:data:`LOST_WORKER_RETRIES` times: the cluster runs it on a worker still there), then
    gives a :func:`failed_result`.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    pending: dict[Future[Any], tuple[Task, int]] = {
        executor.submit(analyse_bag, *task): (task, 0) for task in tasks}
    lost: set[str] = set()   # workers that left the cluster: their files are not waited for
    while pending:
        finished, _ = wait(pending, return_when=FIRST_COMPLETED)
        for future in finished:
            task, tries = pending.pop(future)
            try:
                result = _fetched(future, task[1], pinned, alive, lost)
            except WorkerLostError as exc:
                if tries < LOST_WORKER_RETRIES:   # replayed again, on a worker still there
                    pending[executor.submit(analyse_bag, *task)] = (task, tries + 1)
                    continue
                result = failed_result(task[0], task[1], exc)
            except Exception as exc:
                result = failed_result(task[0], task[1], exc)
            done(result)


def _fetched(future: Future[Any], out_dir: str, pinned: Pinned | None, alive: Alive | None,
             lost: set[str]) -> dict[str, Any]:
    """Return a finished task's result with its files fetched (problems in its error).

    Raises:
        WorkerLostError: if the worker that holds its files has left (added to ``lost``).
    """
    result, files = future.result()
    try:
        if files.worker in lost:
            raise WorkerLostError(f'the worker {files.worker} that replayed it has left '
                                  'the cluster: its files are lost')
        problems = fetch_bag_files(files, out_dir, pinned, alive)
    except WorkerLostError:
        lost.add(files.worker)
        raise
    if problems:
        result['error'] = '; '.join([*filter(None, [result.get('error')]), *problems])
    return dict(result)


def _number(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def fleet_rows(results: Iterable[Mapping[str, Any]]) -> Iterator[dict[str, str]]:
    """Rows of the fleet table (:data:`FLEET_COLUMNS`, as text) of bag results, in order.

    ``results`` are the short results of :func:`process_bag`.
    Missing values are empty cells; times keep every digit (``repr``).
    """
    for result in results:
        unread = result.get('error') and not result.get('messages')
        fingers = {'': {}} if unread or not result.get('fingers') else result['fingers']
        for name, finger in fingers.items():
            counts = finger.get('level_counts') or {}
            row = {
                'bag': str(result['bag']), 'finger': name,
                'predicted_outcome': finger.get('predicted_outcome') or '',
                **{key: _number(finger.get(key)) for key in
                   ('first_warning_s', 'contact_loss_s', 'lead_time_s')},
                **{f'{level.lower()}_reports': str(counts.get(level, 0)) if name else ''
                   for level in LEVELS},
                'messages': str(result.get('messages', 0)),
                'error': result.get('error') or '',
            }
            tally = finger.get('grasp_tally') or {}
            row.update({key: _number(tally.get(key)) if name else '' for key in TALLY_FIELDS})
            yield row


def fleet_grasps(results: Iterable[Mapping[str, Any]]) -> list[tuple[str, bool, float | None]]:
    """Return every grasp of the results' fingers as ``(end, warned, lead_time_s)``."""
    return [(str(end), bool(warned), lead) for result in results
            for finger in (result.get('fingers') or {}).values()
            for end, warned, lead in finger.get('grasps') or []]


def fleet_text(results: Sequence[Mapping[str, Any]]) -> str:
    """Say the grasps of every bag and finger in one line, e.g. '60 bags, 120 grasps: ...'."""
    grasps = [Grasp('', 0, 0.0, 0.0, end, '', None, '', lead, warned, '', 0.0)
              for end, warned, lead in fleet_grasps(results)]
    unread = sum(1 for r in results if r.get('error') and not r.get('messages'))
    bags = f'{len(results)} bags' + (f' ({unread} not read)' if unread else '')
    return f'{bags}, {tally_text(grasp_tally(grasps))}'


def write_fleet_csv(rows: Iterable[Mapping[str, str]], path: str | os.PathLike[str]) -> Path:
    """Write ``fleet.csv`` (:data:`FLEET_COLUMNS`) and return its path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open('w', newline='', encoding='utf-8') as fh:
        writer = csv.DictWriter(fh, fieldnames=FLEET_COLUMNS, lineterminator='\n')
        writer.writeheader()
        writer.writerows(rows)
    return out


def late_or_missing(row: Mapping[str, str]) -> str | None:
    """Why a fleet row's first lost grasp was not warned in time, or None if it was (or moot).

    A warning is *missing* when a grasp lost the object and no report of that grasp
    predicted a loss before its end, and *late* when the lead time is negative (a row
    written before the grasps were counted, whose warning came after the loss).

    >>> late_or_missing({'contact_loss_s': '1.5', 'first_warning_s': '', 'lead_time_s': ''})
    'missing'
    >>> late_or_missing({'contact_loss_s': '1.5', 'first_warning_s': '1.6',
    ...                  'lead_time_s': '-0.1'})
    'late'
    """
    if not row.get('contact_loss_s'):
        return None
    lead = row.get('lead_time_s')
    if not lead:
        return 'missing'
    return 'late' if float(lead) < 0.0 else None
