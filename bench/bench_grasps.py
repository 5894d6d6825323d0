"""Bags of real work: the grasp segmentation's cost, and fleets of short bags as processes.

The bags are shifts of MuJoCo grasps (:mod:`grasp_state_monitor.sim.shift`) with sensor
noise on every value, so that no state repeats:

* ``segmentation_share[set2 shift, 100k messages]``: the set-2 finger
  (``config/set2.yaml``) at 1 kHz, noise 0.002 rad (contacts 0.002 l1), holds released by
  the hand, slides to the locus released, closing ejections, back to back until about
  100 000 messages. The value is the time of the segmentation of the replay's timeline
  (the replay's pieces of :data:`~grasp_state_monitor.replay.bag_replay.PIECE_REPORTS`
  reports made into columns, as
  :attr:`~grasp_state_monitor.replay.bag_replay.BagReplay.segmenter` is fed them, and the
  segmenter) over the time of the whole replay (:func:`replay_bag`, which includes it):
  the segmenter alone (target < 5 %), and beside it the making of the columns, which the
  replay does once per piece for all its consumers (``timeline.csv`` is written from them).
* ``fleet_no_report[...]`` and ``fleet_reports[...]``: ``grasp-state-replay BAG... --jobs 1``
  run as a whole process (``python -m grasp_state_monitor.cli.replay``), without and with
  its default per-bag reports, beside a whole process that reads and deserializes the same
  bags with rosbags (``AnyReader.messages`` + ``deserialize``), in the same run:

  - 60 set-2 bags of about 4 000 messages (two grasps each, 1 kHz);
  - 20 bags of the Robotiq 2F-85 (``config/robotiq_2f85.yaml``, the Menagerie model's runs
    of the catalogue, 200 Hz, two to eight grasps each, 600-3 400 messages, noise 1e-4 rad
    and 1e-5 m).

  The ``no_report`` ratio is rosbags' time over the replay's (target >= 0.8); the
  ``reports`` rows give the seconds per bag of the whole command with its default reports
  (target <= 0.3 s a bag) and of the reports alone (the difference from ``--no-report``).

The package's bytecode is compiled first (:func:`compile_package`), as an installed package
has it (pip and colcon compile it on install; a first run writes it): with
``PYTHONDONTWRITEBYTECODE`` set, every process would otherwise compile the package's modules
from source again (about 0.1 s a process here), which rosbags' process, installed compiled,
does not.

Best of ``REPEAT``. Run: ``python bench/bench_grasps.py``. ``--bags N`` runs only a fleet
of N set-2 bags (a thousand is a user's scale: about 4.4M messages, 15 minutes here), one
run of each command, with the peak resident memory of each process and its growth per 100
bags (:func:`many_bags_rows`).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

REPEAT = 2
ROOT = Path(__file__).resolve().parent.parent
SET2 = ROOT / 'config' / 'set2.yaml'
F2F85 = ROOT / 'config' / 'robotiq_2f85.yaml'
TARGET_MESSAGES = 100_000
SET2_BAGS, GRIPPER_BAGS = 60, 20

ROSBAGS_READ = r"""
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
store = get_typestore(Stores.ROS2_JAZZY)
for bag in sys.argv[1:]:
    with AnyReader([Path(bag)], default_typestore=store) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
"""


def _set2_runs(rate: float, seed: int) -> list:
    from grasp_state_monitor.sim import CATALOGUE
    from grasp_state_monitor.sim.shift import simulate_grasp

    noise = {'noise_std': 0.002, 'seed': seed}
    return [simulate_grasp(CATALOGUE['set2_two_contact'], release=True, rate=rate, **noise),
            simulate_grasp(CATALOGUE['set2_equilibrium'], release=True, rate=rate,
                           **{**noise, 'seed': seed + 1}),
            simulate_grasp(CATALOGUE['set2_closing_ejection'], rate=rate,
                           **{**noise, 'seed': seed + 2})]


def long_shift(root: Path) -> Path:
    """Write the 100k-message set-2 shift; return the bag."""
    from grasp_state_monitor.bags import write_bag
    from grasp_state_monitor.sim.shift import record_shift

    runs: list = []
    seed = 0
    while sum(len(r.samples) for r in runs) * 4 + len(runs) * 2000 < TARGET_MESSAGES:
        runs += _set2_runs(1000.0, seed)
        seed += 3
    samples, _ = record_shift(runs, 0.5, noise_std=0.002, seed=1)
    write_bag(samples, root / 'long')
    return root / 'long'


def set2_bags(root: Path, count: int = SET2_BAGS) -> list[str]:
    """Write ``count`` short set-2 bags (two grasps each, their own noise); return them."""
    from grasp_state_monitor.bags import write_bag
    from grasp_state_monitor.sim.shift import record_shift

    out = []
    for i in range(count):
        runs = _set2_runs(1000.0, 10 * i)
        pick = [runs[i % 3], runs[(i + 1) % 3]]
        samples, _ = record_shift(pick, 0.15, noise_std=0.002, seed=i)
        write_bag(samples, root / f'set2_{i:02d}')
        out.append(str(root / f'set2_{i:02d}'))
    return out


def _noisy(samples: object, rng: np.random.Generator) -> object:
    """Return gripper samples with noise on the angles (1e-4 rad) and contacts (1e-5 m)."""
    scale = {'theta1': 1e-4, 'theta2': 1e-4, 'actuator_position': 1e-4, 'k2': 1e-5}
    return dataclasses.replace(samples, **{  # type: ignore[type-var]
        k: getattr(samples, k) + rng.normal(0.0, s, len(getattr(samples, k)))
        for k, s in scale.items()})


def gripper_bags(root: Path) -> list[str]:
    """Write the 20 short 2F-85 bags (two to eight catalogue runs each); return them."""
    from grasp_state_monitor.bags import write_bag
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE
    from grasp_state_monitor.sim.shift import gripper_grasp, record_shift

    runs = [gripper_grasp(g.start, release=k % 2 == 0)
            for k, g in enumerate(GRIPPER_CATALOGUE.values())]
    rng = np.random.default_rng(4)
    out = []
    for i in range(GRIPPER_BAGS):
        pick = [runs[j % len(runs)] for j in range(i, i + 2 + i % 7)]
        samples, _ = record_shift(pick, 0.3)
        write_bag(_noisy(samples, rng), root / f'f2f85_{i:02d}')
        out.append(str(root / f'f2f85_{i:02d}'))
    return out


def _process(args: list[str], env: dict[str, str] | None = None) -> float:
    """Run a whole process; return its wall time (s)."""
    start = time.perf_counter()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                   env=env)
    return time.perf_counter() - start


def _replay(bags: list[str], config: Path, out: Path, *extra: str,
            env: dict[str, str] | None = None) -> float:
    return _process([sys.executable, '-m', 'grasp_state_monitor.cli.replay', *bags,
                     '--config', str(config), '--out', str(out), '--no-progress', '--jobs',
                     '1', *extra], env)


def _messages(bags: list[str]) -> list[int]:
    from rosbags.highlevel import AnyReader

    counts = []
    for bag in bags:
        with AnyReader([Path(bag)]) as reader:
            counts.append(int(reader.message_count))
    return counts


def fleet_rows(label: str, bags: list[str], config: Path, out: Path) -> list[dict]:
    """Return the rows of one fleet: --no-report and default reports against rosbags."""
    _replay(bags[:1], config, out / 'warm')     # the plane cache, as a user's second run
    read = min(_process([sys.executable, '-c', ROSBAGS_READ, *bags]) for _ in range(REPEAT))
    bare = min(_replay(bags, config, out / f'bare{i}', '--no-report') for i in range(REPEAT))
    full = min(_replay(bags, config, out / f'full{i}') for i in range(REPEAT))
    jit_env = {**os.environ, 'GSM_KERNEL': 'jit'}
    jit = min(_replay(bags, config, out / f'jit{i}', '--no-report', env=jit_env)
              for i in range(REPEAT))
    drawn = len(list((out / 'full0').glob('*/report.png')))
    n = len(bags)
    counts = _messages(bags)
    name = f'{label}, {n} bags of {min(counts)}-{max(counts)} messages'
    return [
        _row(f'fleet_no_report[{name}]', bare, 's', _ROSBAGS, read, read / bare),
        _row(f'fleet_no_report[{name}, numba JIT kernel]', jit, 's', _ROSBAGS, read, read / jit),
        _row(f'fleet_reports_per_bag[{name}, {drawn} reports drawn]', full / n, 's/bag',
             '--no-report per bag', bare / n, full / bare),
        _row(f'fleet_reports_alone_per_bag[{name}]', (full - bare) / n, 's/bag', 'target', 0.3,
             (full - bare) / n / 0.3),
    ]


#: The baseline of the fleet rows.
_ROSBAGS = 'rosbags read + deserialize (process)'


def _row(name: str, value: float, unit: str, baseline: str, baseline_value: float,
         ratio: float | None) -> dict:
    """Return one row: the value and the baseline rounded to 3 decimals, the ratio too."""
    return {'name': name, 'value': round(value, 3), 'unit': unit, 'baseline': baseline,
            'baseline_value': round(baseline_value, 3),
            'ratio': '' if ratio is None else round(ratio, 3)}


def segmentation_rows(bag: Path) -> list[dict]:
    """Return the shares of the segmentation and of the columns it reads in the replay.

    The segmenter reads the pieces of columns the replay builds once for all its consumers
    (``timeline.csv`` is written from them): the first row is the segmenter alone, the
    second the columns' making.
    """
    from grasp_state_monitor.replay.bag_replay import (
        build_supervisor,
        load_config,
        PIECE_REPORTS,
        replay_bag,
        topic_map,
    )
    from grasp_state_monitor.supervision.fields import timeline_columns
    from grasp_state_monitor.supervision.grasps import GraspSegmenter

    config = load_config(SET2)
    topics = topic_map(config)
    sup = build_supervisor(config, topics)
    replays, segments, columns = [], [], []
    for _ in range(REPEAT):
        result = replay_bag(bag, config, topics, supervisor=sup, keep_rows=False,
                            keep_reports=True)
        replays.append(result.wall_time_s)
        reports = result.reports or []
        start = time.perf_counter()
        pieces = [timeline_columns(reports[lo:lo + PIECE_REPORTS])
                  for lo in range(0, len(reports), PIECE_REPORTS)]
        made = time.perf_counter()
        seg = GraspSegmenter(list(sup.fingers), sup.config.monitor.contact_timeout)
        for piece in pieces:
            seg.feed(piece)
        seg.finish(result.end_s)
        segments.append(time.perf_counter() - made)
        columns.append(made - start)
        if sorted(seg.grasps, key=lambda g: (g.start_s, g.finger)) != result.grasps:
            raise RuntimeError("the segmentation timed is not the replay's")
    replay, segment, column = min(replays), min(segments), min(columns)
    head = f'set2 shift, {result.messages} messages, {len(result.grasps)} grasps'
    return [{'name': f'segmentation_share[{head}]',
             'value': round(100 * segment / replay, 2), 'unit': '% of the replay',
             'baseline': 'replay_bag (s)', 'baseline_value': round(replay, 3),
             'ratio': round(segment / replay, 4)},
            {'name': f'timeline_columns_share[{head}, shared with timeline.csv]',
             'value': round(100 * column / replay, 2), 'unit': '% of the replay',
             'baseline': 'replay_bag (s)', 'baseline_value': round(replay, 3),
             'ratio': round(column / replay, 4)}]


def compile_package() -> None:
    """Write the package's bytecode, as an install does (module docstring)."""
    import compileall

    compileall.compile_dir(ROOT / 'grasp_state_monitor', quiet=1)


def many_bags_rows(count: int, root: Path) -> list[dict]:
    """Return the rows of ``--bags``: a fleet of ``count`` set-2 bags in one process.

    One run of each command, interleaved: rosbags' read, ``--no-report`` and the default
    reports, each a whole process with its peak resident memory (``wait4``); and the
    ``--no-report`` run of the first tenth of the bags, for the memory's growth per 100
    bags.
    """
    from bench_replay import wall_and_rss

    bags = set2_bags(root / 'set2', count)
    out, env = root / 'out', dict(os.environ)
    replay = [sys.executable, '-m', 'grasp_state_monitor.cli.replay', '--config', str(SET2),
              '--no-progress', '--jobs', '1']
    _replay(bags[:1], SET2, out / 'warm')     # the plane cache, as a user's second run
    read, read_rss = wall_and_rss([sys.executable, '-c', ROSBAGS_READ, *bags], env)
    bare, bare_rss = wall_and_rss([*replay, '--out', str(out / 'bare'), '--no-report', *bags],
                                  env)
    tenth = bags[:max(1, count // 10)]
    _, tenth_rss = wall_and_rss([*replay, '--out', str(out / 'tenth'), '--no-report', *tenth],
                                env)
    full, full_rss = wall_and_rss([*replay, '--out', str(out / 'full'), *bags], env)
    counts = _messages(bags)
    name = f'set2, {count} bags of {min(counts)}-{max(counts)} messages, {sum(counts)} in all'
    growth = (bare_rss - tenth_rss) / (count - len(tenth)) * 100
    return [
        _row(f'fleet_no_report[{name}]', bare, 's', _ROSBAGS, read, read / bare),
        _row(f'fleet_peak_rss[{name}, --no-report]', bare_rss, 'MB', _ROSBAGS, read_rss,
             bare_rss / read_rss),
        _row(f'fleet_rss_growth[{name}, --no-report]', growth, 'MB per 100 bags',
             f'peak RSS on the first {len(tenth)} bags', tenth_rss, None),
        _row(f'fleet_reports_per_bag[{name}]', full / count, 's/bag', '--no-report per bag',
             bare / count, full / bare),
        _row(f'fleet_peak_rss[{name}, default reports]', full_rss, 'MB', _ROSBAGS, read_rss,
             full_rss / read_rss),
    ]


def run() -> list[dict]:
    """Return every row (module docstring)."""
    compile_package()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        rows = segmentation_rows(long_shift(root))
        rows += fleet_rows('set2', set2_bags(root / 'set2'), SET2, root / 'out_set2')
        rows += fleet_rows('2F-85', gripper_bags(root / 'f2f85'), F2F85, root / 'out_2f85')
    return rows


if __name__ == '__main__':
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.partition('\n')[0])
    parser.add_argument('--bags', type=int, metavar='N',
                        help='only a fleet of N short set-2 bags (e.g. 1000): time and peak '
                             'memory, one run each, against rosbags (many_bags_rows)')
    count = parser.parse_args().bags
    if count is not None:
        compile_package()
        with tempfile.TemporaryDirectory() as tmp:
            rows = many_bags_rows(count, Path(tmp))
    else:
        rows = run()
    for row in rows:
        print(f"{row['name']:<78} {row['value']:>8} {row['unit']}  "
              f"(baseline {row.get('baseline_value', '-')}, ratio {row.get('ratio', '-')})")
