r"""``grasp-state-replay``: analyse recorded bags offline with the monitor's own supervisor.

Examples::

    grasp-state-replay runs/set2_closing_ejection/bag --config config/set2.yaml
    grasp-state-replay hand_*.mcap.d/ old_hand.bag --config my_hand.yaml \
        --topics-from my_topics.yaml --out analysis/ --jobs 4
    grasp-state-replay /shared/bags/*/ --config my_hand.yaml --scheduler tcp://10.0.0.5:8786

Reads rosbag2 bags (sqlite3 or mcap directories) and ROS 1 ``.bag`` files. The finger models,
joint names and default topics come from the node's parameter file (``--config``; the
``<finger>.joints.*`` and ``<finger>.topics.*`` parameters); ``--topics-from`` renames
topics for bags recorded with other names::

    joint_states: /hand/joint_states
    fingers:
      finger: {proximal: /tactile/proximal, distal: /tactile/distal}

For each bag it writes ``OUT/<bag name>/timeline.csv`` (one row per update of a finger),
``summary.json`` (events, predicted outcome, first warning, the first lost grasp and its lead
time, and the counts of the grasps per finger; the grasps), ``grasps.csv`` (one row per
grasp: its span, how it ended, its first warning and lead time) and ``report.png`` (for a
single bag always; of several bags, by default only for those with a grasp lost or warned
of a loss, or an error: ``--report all`` draws every one, ``--no-report`` none); it
prints one line per bag that counts its grasps, e.g. ``9 grasps: 3 lost at the tip, 3
warned, leads 0.77-0.90 s; 0 false alarms``, and of several bags one more line that counts
them all (``60 bags, 120 grasps: ...``). A bag that cannot be read to its end (truncated,
corrupt, a missing topic or message type) is reported with its name and the problem; the
files are still written for the part that was read, the summary says ``"error"``, the other
bags are processed and the exit status is 1. A bag that does not exist is reported the same
way, but nothing is written for it (its line says ``not read, nothing written``;
``fleet.csv`` has its row); where no bag exists, nothing is written at all, not even
``OUT``. Bad options or configuration exit with 2 (an
``--out`` that cannot hold the results is refused before any bag is replayed). Ctrl-C
writes ``fleet.csv`` of the bags done and exits with 130. A bag given twice is warned of
(it is replayed twice); output directories stay distinct (``bag``, ``bag_1``, and
``bag_2`` for a repeat when another bag is called ``bag_1``).

``OUT/fleet.csv`` and ``OUT/fleet.png`` sum up all bags, one row per bag and finger
(:mod:`grasp_state_monitor.replay.fleet`). ``--jobs N`` analyses bags in N local processes
(at most one per usable CPU: a larger N is lowered, with a note);
``--scheduler ADDRESS`` on an existing ``dask.distributed`` cluster, whose workers must read
the bags at the same paths (a shared file system); the files are written by this command, so
``OUT`` needs to exist here only. Every way gives the same files.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import contextlib
import functools
import gc
import os
from pathlib import Path
import sys
from typing import Any

# The replay's modules (numba's among them) are imported with the cyclic garbage collector
# paused: their 120 000 objects live as long as the process, and its collections on the way
# walked them again and again and freed none (a tenth of a 20-bag command's time).
_COLLECTING = gc.isenabled()
gc.disable()
try:
    from grasp_state_monitor.replay.fleet import (
        fleet_grasps,
        fleet_rows,
        fleet_text,
        late_or_missing,
        process_bag,
        progress_bar,
        run_tasks,
        Task,
        write_fleet_csv,
    )
finally:
    if _COLLECTING:
        gc.enable()

__all__ = ['build_parser', 'main', 'process_bag']

PROG = 'grasp-state-replay'


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-replay``."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description='Replay recorded bags (rosbag2 sqlite3/mcap, ROS 1) through the grasp '
                    'supervisor of the live node and write, per bag, timeline.csv, '
                    'summary.json and report.png.')
    p.add_argument('bags', nargs='+', metavar='BAG',
                   help='rosbag2 bag directories or ROS 1 .bag files')
    p.add_argument('--config', required=True, metavar='FILE',
                   help="the node's ROS 2 parameter file (fingers, joints, topics)")
    p.add_argument('--topics-from', metavar='FILE',
                   help='YAML file renaming topics: joint_states, clock, '
                        'fingers: {<finger>: {proximal, distal}}')
    p.add_argument('--out', default='replay', metavar='DIR',
                   help='output directory (default: ./replay)')
    p.add_argument('--jobs', type=int, default=1, metavar='N',
                   help='bags analysed in parallel local processes, at most one per CPU '
                        '(default: 1)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run the bags on this dask.distributed scheduler, e.g. '
                        'tcp://10.0.0.5:8786 (the workers must read the bags at the same '
                        'paths; the files are written here)')
    p.add_argument('--scheduler-timeout', type=float, default=10.0, metavar='S',
                   help='time to connect to the scheduler (s, default: 10)')
    p.add_argument('-p', '--param', action='append', default=[], metavar='NAME=VALUE',
                   help='override a node parameter, e.g. -p plane.k2_steps=100 (YAML value)')
    p.add_argument('--no-report', action='store_true', help='do not draw report.png')
    p.add_argument('--report', choices=('all', 'flagged'), default=None,
                   help="which bags get a report.png: 'all', or 'flagged' (a grasp lost or "
                        "warned of a loss, or an error); default: 'all' for one bag, "
                        "'flagged' for several")
    p.add_argument('--per-message', action='store_true',
                   help='feed the bag to the supervisor message by message, as the node is '
                        'fed (the default analyses it in columns; both give the same files)')
    p.add_argument('--no-progress', action='store_true', help='never show a progress bar')
    return p


def _parse_params(items: Sequence[str]) -> dict[str, Any]:
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep or not name:
            raise ValueError(f'-p {item!r}: expected NAME=VALUE')
        try:
            value = yaml.safe_load(text) if text else ''
        except yaml.YAMLError as exc:
            problem = getattr(exc, 'problem', None) or type(exc).__name__
            raise ValueError(f'-p {item!r}: the value is not YAML ({problem})') from None
        if isinstance(value, str):
            # '1e-3' is a number for the ROS parameter parser, a string for YAML 1.1.
            with contextlib.suppress(ValueError):
                value = float(value)
        out[name.strip()] = value
    return out


def _read_topics(path: str | None) -> dict[str, Any]:
    if path is None:
        return {}
    import yaml

    try:
        with open(path, encoding='utf-8') as fh:
            doc = yaml.safe_load(fh)
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'{path}: cannot read the topic map: {exc}') from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ValueError(f'{path}: the topic map must be a mapping '
                         '(joint_states, clock, fingers)')
    return doc


def _line(result: dict[str, Any]) -> str:
    """Return the terminal line of a replayed bag: its grasps per finger (module docstring)."""
    if not result.get('written'):   # the error follows on stderr
        return f"{result['bag']}: not read, nothing written"
    if result['error'] and not result['messages']:
        return f"{result['bag']}: not read (no message) -> {result['out']}"
    fingers = result['fingers']
    parts = []
    for name, f in fingers.items():
        text = f.get('grasps_text') or 'no grasps'
        parts.append(f'{name}: {text}' if len(fingers) > 1 else text)
    read = '; read in part, up to an error' if result['error'] else ''
    return (f"{result['bag']}: {'; '.join(parts) or 'no fingers'} ({result['messages']} "
            f"messages{read}, {result['wall_time_s']:.2f} s) -> {result['out']}")


def _executor(opts: argparse.Namespace, tasks: int) -> contextlib.AbstractContextManager[Any]:
    """Return the executor of the bag tasks: a Dask cluster's or a local process pool.

    Raises:
        ValueError: if the Dask scheduler cannot be reached.
    """
    if opts.scheduler:
        try:
            from distributed import Client

            client = Client(opts.scheduler, timeout=opts.scheduler_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f'--scheduler {opts.scheduler}: cannot connect to the Dask '
                             f'scheduler: {exc}') from None
        return _DaskExecutor(client)
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing

    # 'spawn': workers start clean, even when the caller has threads (e.g. DDS ones).
    return ProcessPoolExecutor(max_workers=min(opts.jobs, tasks),
                               mp_context=multiprocessing.get_context('spawn'))


class _DaskExecutor(contextlib.AbstractContextManager[Any]):
    """The concurrent.futures executor of a Dask client, closing the client on exit."""

    def __init__(self, client: Any) -> None:
        self.client = client

    def __enter__(self) -> Any:
        return self.client.get_executor(pure=False)

    def pinned(self, worker: str) -> Callable[..., Any]:
        """Return the ``submit`` of tasks that run on the worker at address ``worker``."""
        # Before the bags queued on that worker (priority): its files are fetched as it
        # finishes each bag, not once it has replayed all of its queue.
        submit: Callable[..., Any] = functools.partial(
            self.client.submit, workers=[worker], allow_other_workers=False, pure=False,
            priority=1)
        return submit

    def alive(self, worker: str) -> bool:
        """Whether the worker at address ``worker`` is still in the cluster."""
        return worker in self.client.scheduler_info().get('workers', {})

    def __exit__(self, *exc: object) -> None:
        self.client.close()


def _run(opts: argparse.Namespace, tasks: list[Task], done: Callable[[dict[str, Any]], None],
         show: bool) -> None:
    """Run the bag tasks in this process, in a local pool or on the Dask cluster."""
    if not opts.scheduler and (opts.jobs == 1 or len(tasks) == 1):
        from grasp_state_monitor.replay.pipeline import can_fork

        bar = progress_bar(show and len(tasks) > 1, len(tasks), 'bags', 'bag')
        fork = can_fork()   # one bag at a time: its reading and writing on the other core
        for bag, out, config_path, params, topics, report, method in tasks:
            done(process_bag(bag, out, config_path, params, topics, report=report,
                             progress=show and len(tasks) == 1, method=method, fork=fork))
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        return
    bar = progress_bar(show, len(tasks), 'bags', 'bag')
    given: dict[str, str] = {}
    if opts.scheduler:   # a worker has another working directory: absolute paths, shown as given
        given = {os.path.abspath(t[0]): t[0] for t in tasks}
        tasks = [(os.path.abspath(bag), out, os.path.abspath(config), params, topics, report,
                  method) for bag, out, config, params, topics, report, method in tasks]

    def finished(result: dict[str, Any]) -> None:
        result['bag'] = given.get(result['bag'], result['bag'])
        done(result)
        if bar is not None:
            bar.update(1)

    try:
        manager = _executor(opts, len(tasks))
        with manager as executor:
            run_tasks(executor, tasks, finished, getattr(manager, 'pinned', None),
                      getattr(manager, 'alive', None))
    finally:
        if bar is not None:
            bar.close()


def _write_fleet(out_dir: str, results: list[dict[str, Any]], figure: bool) -> list[str]:
    """Write ``fleet.csv`` (and ``fleet.png``) of the results; return the problems."""
    rows = list(fleet_rows(results))
    try:
        write_fleet_csv(rows, Path(out_dir) / 'fleet.csv')
    except OSError as exc:
        return [f'{out_dir}: cannot write fleet.csv: {exc}']
    if figure:
        try:
            from grasp_state_monitor.viz.fleet import write_fleet_figure

            write_fleet_figure(rows, Path(out_dir) / 'fleet.png', late_or_missing,
                               fleet_grasps(results))
        except Exception as exc:  # a figure problem must not lose the table
            return [f'{out_dir}: cannot draw fleet.png: {type(exc).__name__}: {exc}']
    return []


def _repeated(bags: Sequence[str]) -> list[str]:
    """Return the bags (as given) that name a path given before (links resolved)."""
    seen: set[str] = set()
    out = []
    for bag in bags:
        real = os.path.realpath(bag)
        if real in seen:
            out.append(bag)
        seen.add(real)
    return out


def _check_options(parser: argparse.ArgumentParser, opts: argparse.Namespace) -> None:
    """Exit with a usage error (status 2) for options that cannot go together.

    A ``--jobs`` above the usable CPUs is lowered to them, with a note
    (:func:`~grasp_state_monitor.cli.jobs.capped_jobs`).
    """
    from grasp_state_monitor.cli.jobs import capped_jobs

    if opts.jobs < 1:
        parser.error('--jobs must be >= 1')
    if opts.scheduler and opts.jobs != 1:
        parser.error('--jobs and --scheduler exclude each other: a cluster runs a task per '
                     'worker thread')
    if not opts.scheduler_timeout > 0:
        parser.error('--scheduler-timeout must be > 0')
    opts.jobs, note = capped_jobs(opts.jobs)
    if note:
        print(f'{PROG}: note: {note}', file=sys.stderr)


def _tasks(opts: argparse.Namespace) -> tuple[list[Task], str]:
    """Return the bag tasks of the options and the report they ask for.

    Raises:
        ValueError: for bad parameters, topics, configuration or ``--out`` (its message).
    """
    from grasp_state_monitor.bags.reader import BagError
    from grasp_state_monitor.cli.out_path import out_dir_problem
    from grasp_state_monitor.replay.bag_replay import (
        bag_output_names,
        load_config,
        ReplayError,
        topic_map,
    )

    try:
        params = _parse_params(opts.param)
        topics_override = _read_topics(opts.topics_from)
        topic_map(load_config(opts.config, params), topics_override)
    except (ReplayError, BagError) as exc:
        raise ValueError(str(exc)) from None
    unusable = out_dir_problem(opts.out, ('fleet.csv', 'fleet.png'), create=False)
    if unusable:
        raise ValueError(f'--out: {unusable}')
    repeated = _repeated(opts.bags)
    if repeated:
        named = ', '.join(repeated[:3]) + (f' and {len(repeated) - 3} more' if len(repeated) > 3
                                           else '')
        print(f'{PROG}: warning: {named} repeat a bag given before (the same path or a link '
              'to it): each is replayed, and its grasps counted, once per time',
              file=sys.stderr)
    outs = [os.path.join(opts.out, n) for n in bag_output_names(opts.bags)]
    method = 'messages' if opts.per_message else 'batch'
    report = 'none' if opts.no_report else (
        opts.report or ('all' if len(opts.bags) == 1 else 'flagged'))
    return [(bag, out, opts.config, params, topics_override, report, method)
            for bag, out in zip(opts.bags, outs, strict=True)], report


def _done(results: dict[str, dict[str, Any]], result: dict[str, Any]) -> None:
    """Keep a bag's result and print its line, its warnings and its error."""
    results[result['out']] = result
    print(_line(result), flush=True)
    for warning in result.get('warnings', []):
        print(f'{PROG}: warning: {warning}', file=sys.stderr, flush=True)
    if result['error']:
        print(f"{PROG}: error: {result['error']}", file=sys.stderr, flush=True)


def _finish(opts: argparse.Namespace, ordered: list[dict[str, Any]], tasks: int,
            report: str, interrupted: bool) -> int:
    """Print the fleet's line, write its files; return the exit status.

    Where no bag's files were written (no bag exists, or every task failed), the fleet's
    are not either, unless the run was interrupted.
    """
    if len(ordered) > 1:
        print(fleet_text(ordered), flush=True)
    unwritten = bool(ordered) and not any(r.get('written') for r in ordered)
    try:
        problems = ([] if unwritten and not interrupted
                    else _write_fleet(opts.out, ordered, report != 'none'))
    except KeyboardInterrupt:   # while fleet.png was drawn: fleet.csv is written
        problems, interrupted = [], True
    for problem in problems:
        print(f'{PROG}: error: {problem}', file=sys.stderr)
    if interrupted:
        print(f'{PROG}: interrupted: {len(ordered)} of {tasks} bags done, in '
              f"{os.path.join(opts.out, 'fleet.csv')}", file=sys.stderr)
        return 130
    return 1 if problems or any(r['error'] for r in ordered) else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 a bag failed, 2 usage)."""
    parser = build_parser()
    opts = parser.parse_args(argv)
    _check_options(parser, opts)
    try:
        tasks, report = _tasks(opts)
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    results: dict[str, dict[str, Any]] = {}
    interrupted = False
    try:
        _run(opts, tasks, functools.partial(_done, results),
             not opts.no_progress and sys.stderr.isatty())
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:   # keep the bags done: their table is written below
        interrupted = True
    ordered = [results[task[1]] for task in tasks if task[1] in results]
    return _finish(opts, ordered, len(tasks), report, interrupted)


if __name__ == '__main__':
    sys.exit(main())
