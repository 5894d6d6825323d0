r"""``grasp-state-replay``: analyse recorded bags offline with the monitor's own supervisor.

Examples::

    grasp-state-replay runs/set2_closing_ejection/bag --config config/set2.yaml
    grasp-state-replay hand_*.mcap.d/ old_hand.bag --config my_hand.yaml \
        --topics-from my_topics.yaml --out analysis/ --jobs 4

Reads rosbag2 bags (sqlite3 or mcap directories) and ROS 1 ``.bag`` files. The finger models,
joint names and default topics come from the node's parameter file (``--config``; the
``<finger>.joints.*`` and ``<finger>.topics.*`` parameters); ``--topics-from`` renames
topics for bags recorded with other names::

    joint_states: /hand/joint_states
    fingers:
      finger: {proximal: /tactile/proximal, distal: /tactile/distal}

For each bag it writes ``OUT/<bag name>/timeline.csv`` (one row per update of a finger),
``summary.json`` (events, predicted outcome, first warning, observed contact loss and lead
time per finger) and ``report.png``. A bag that cannot be read to its end (truncated,
corrupt, a missing topic or message type) is reported with its name and the problem; the
files are still written for the part that was read, the summary says ``"error"``, the other
bags are processed and the exit status is 1. Bad options or configuration exit with 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from concurrent.futures import as_completed, ProcessPoolExecutor
import contextlib
import multiprocessing
import os
from pathlib import Path
import sys
from typing import Any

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
                   help='bags analysed in parallel processes (default: 1)')
    p.add_argument('-p', '--param', action='append', default=[], metavar='NAME=VALUE',
                   help='override a node parameter, e.g. -p plane.k2_steps=100 (YAML value)')
    p.add_argument('--no-report', action='store_true', help='do not draw report.png')
    p.add_argument('--no-progress', action='store_true', help='never show a progress bar')
    return p


def _parse_params(items: Sequence[str]) -> dict[str, Any]:
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep or not name:
            raise ValueError(f'-p {item!r}: expected NAME=VALUE')
        value = yaml.safe_load(text) if text else ''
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


def _message_total(bag: str) -> int | None:
    """Return the number of messages in a bag (for the progress bar), None if unreadable."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import get_typestore, Stores

        with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
            return int(r.message_count)
    except Exception:
        return None


def _progress_bar(enabled: bool, total: int | None, desc: str, unit: str) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit=unit, delay=0.5, file=sys.stderr,
                dynamic_ncols=True, leave=False)


def process_bag(bag: str, out_dir: str, config_path: str, params: dict[str, Any],
                topics_override: dict[str, Any], *, report: bool = True,
                progress: bool = False) -> dict[str, Any]:
    """Replay one bag and write its three files into ``out_dir``; return a short result.

    Runs in a worker process with ``--jobs``; the configuration is read again here.

    Returns:
        ``{'bag', 'out', 'error', 'fingers': {finger: {predicted_outcome, first_warning_s,
        contact_loss_s, lead_time_s}}, 'messages', 'updates', 'wall_time_s'}``.
    """
    from grasp_state_monitor.replay.bag_replay import (
        build_supervisor,
        load_config,
        replay_bag,
        topic_map,
        write_summary,
        write_timeline,
    )

    config = load_config(config_path, params)
    topics = topic_map(config, topics_override)
    supervisor = build_supervisor(config)
    out = Path(out_dir)
    bar = _progress_bar(progress, _message_total(bag) if progress else None,
                        os.path.basename(os.path.normpath(bag)), 'msg')
    done = [0]

    def tick(count: int) -> None:
        if bar is not None:
            bar.update(count - done[0])
            done[0] = count

    try:
        result = replay_bag(bag, config, topics, supervisor=supervisor,
                            config_path=config_path,
                            progress=tick if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    errors = [result.error] if result.error else []
    try:
        write_timeline(result.rows, out / 'timeline.csv')
        write_summary(result, out / 'summary.json')
    except OSError as exc:
        errors.append(f'{out}: cannot write the results: {exc}')
    if report:
        try:
            from grasp_state_monitor.viz.report import write_report

            planes = {name: sup.model.plane for name, sup in supervisor.fingers.items()}
            write_report(result.rows, result.summary(), planes, out / 'report.png')
        except Exception as exc:  # a figure problem must not lose the other results
            errors.append(f'{out / "report.png"}: cannot draw the report: '
                          f'{type(exc).__name__}: {exc}')
    return {
        'bag': bag, 'out': str(out), 'error': '; '.join(errors) or None,
        'messages': result.messages, 'updates': len(result.rows),
        'wall_time_s': result.wall_time_s,
        'fingers': {n: {'predicted_outcome': s.predicted_outcome,
                        'first_warning_s': s.first_warning_s,
                        'contact_loss_s': s.contact_loss_s, 'lead_time_s': s.lead_time_s}
                    for n, s in result.fingers.items()},
    }


def _line(result: dict[str, Any]) -> str:
    parts = []
    for name, f in result['fingers'].items():
        text = f"{name}: {f['predicted_outcome'] or 'no grasp state'}"
        if f['lead_time_s'] is not None:
            text += f", warned {f['lead_time_s']:.3f} s before the contact loss"
        elif f['contact_loss_s'] is not None:
            text += ', contact lost without a warning'
        parts.append(text)
    return (f"{result['bag']}: {'; '.join(parts)} ({result['messages']} messages, "
            f"{result['wall_time_s']:.2f} s) -> {result['out']}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 a bag failed, 2 usage)."""
    parser = build_parser()
    opts = parser.parse_args(argv)
    if opts.jobs < 1:
        parser.error('--jobs must be >= 1')
    from grasp_state_monitor.bags.reader import BagError
    from grasp_state_monitor.replay.bag_replay import (
        bag_output_names,
        load_config,
        ReplayError,
        topic_map,
    )

    try:
        params = _parse_params(opts.param)
        topics_override = _read_topics(opts.topics_from)
        config = load_config(opts.config, params)
        topic_map(config, topics_override)
    except (ValueError, ReplayError, BagError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    names = bag_output_names(opts.bags)
    outs = [os.path.join(opts.out, n) for n in names]
    show = not opts.no_progress and sys.stderr.isatty()
    status = 0
    results: list[dict[str, Any]] = []

    def done(result: dict[str, Any]) -> None:
        nonlocal status
        results.append(result)
        print(_line(result), flush=True)
        if result['error']:
            print(f"{PROG}: error: {result['error']}", file=sys.stderr, flush=True)
            status = 1

    if opts.jobs == 1 or len(opts.bags) == 1:
        for bag, out in zip(opts.bags, outs, strict=True):
            done(process_bag(bag, out, opts.config, params, topics_override,
                             report=not opts.no_report, progress=show))
    else:
        bar = _progress_bar(show, len(opts.bags), 'bags', 'bag')
        # 'spawn': workers start clean, even when the caller has threads (e.g. DDS ones).
        context = multiprocessing.get_context('spawn')
        with ProcessPoolExecutor(max_workers=min(opts.jobs, len(opts.bags)),
                                 mp_context=context) as pool:
            futures = {pool.submit(process_bag, bag, out, opts.config, params,
                                   topics_override, report=not opts.no_report): bag
                       for bag, out in zip(opts.bags, outs, strict=True)}
            for future in as_completed(futures):
                try:
                    done(future.result())
                except Exception as exc:
                    done({'bag': futures[future], 'out': '', 'messages': 0, 'updates': 0,
                          'wall_time_s': 0.0, 'fingers': {},
                          'error': f'{futures[future]}: {type(exc).__name__}: {exc}'})
                if bar is not None:
                    bar.update(1)
        if bar is not None:
            bar.close()
    return status


if __name__ == '__main__':
    sys.exit(main())
