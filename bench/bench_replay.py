"""The offline replay as a user runs it, against rosbags' own read of the same bags.

The bags (``bench/recordings.py``): MuJoCo runs from random starts, back to back, with
noise of 1e-5 rad on every joint angle and 1e-5 l1 on every contact: no state repeats, as
in a recorded bag. Every number is measured in the same run as its baseline.

Rows:

* ``replay_process[<bag>]``: the whole command ``grasp-state-replay BAG --config CONFIG
  --no-progress --no-report`` in its own process (start, imports, model, reading, the
  analysis, ``timeline.csv`` and ``summary.json``), in messages/s; baseline: a process that
  reads and deserializes every message of the bag with rosbags' ``AnyReader``
  (:data:`ROSBAGS_READ`). Best of ``REPEAT``, the two interleaved. Target ratio >= 1.0.
  Bags: set 2, 100k messages, sqlite3 and mcap; the 2F-85, 100k messages, mcap; set 2,
  1M (and 5M) messages, mcap, once (the process's start spread over ten times the work).
* ``replay_peak_rss[<bag>]``: the peak resident memory (MB) of that command (``wait4``'s
  ``ru_maxrss``: its largest process), beside the rosbags process's on the same bag; set 2
  in mcap, 100k and 1M messages, and 5M with ``GSM_BENCH_LONG=1`` (a few minutes more).
  Target <= 250 MB.
* ``replay_peak_pss[<bag>, all N processes]``: the peak of the summed proportional set
  size of the command's processes (a replay of one bag reads and writes in forked
  processes of its own: :mod:`grasp_state_monitor.replay.pipeline`), sampled from
  ``/proc`` in a run of its own, beside the rosbags process's the same way.
* ``replay_rss_per_million[set2, mcap]``: the growth of that peak (MB) per million
  messages, between the two largest bags; baseline: rosbags' growth. Target about 0.
* ``replay_imports[--no-report]``: ``python -X importtime`` of that command, the sum of its
  top-level imports (ms); baseline: the same of the rosbags process.
* In this process, on the 100k set-2 mcap bag: ``replay_in_process`` (``replay_bag``, the
  batch replay, without start and imports) and ``replay_messages_in_process``
  (``method='messages'``, as the node is fed), against rosbags' read in this process;
  ``cdr_decode`` (the package's decoder against rosbags' deserialize of the same raw
  messages).

Run: ``python bench/bench_replay.py`` (``GSM_BENCH_LONG=1`` adds the 5M-message bag);
``--quick``: only the 100k set-2 mcap bag's ``replay_process`` and ``replay_peak_rss`` rows,
with their baselines from the same run; ``--hour``: only the memory rows, on 1M messages and
on :data:`HOUR_MESSAGES` (an hour of one finger at 1 kHz: 2.9 GB of mcap, 16 minutes here,
and about 6 GB of memory in this process while it makes the bag), the growth per million
between the two (``--help``).
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time
from typing import Any

REPEAT = 3
TARGET_RATIO = 1.0
TARGET_RSS_MB = 250.0
#: Messages of an hour of one finger at 1 kHz (a /clock, a JointState and two contacts a
#: millisecond), the ``--hour`` bag.
HOUR_MESSAGES = 14_400_000
ROOT = Path(__file__).resolve().parent.parent
SET2 = ROOT / 'config' / 'set2.yaml'
ROBOTIQ = ROOT / 'config' / 'robotiq_2f85.yaml'
#: rosbags' read + deserialize of every message of a bag, as a user's script does it.
ROSBAGS_READ = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
    deserialize = r.deserialize
    for connection, _, raw in r.messages():
        deserialize(raw, connection.msgtype)
"""


def _recordings() -> Any:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        'recordings_loader', Path(__file__).with_name('recordings.py'))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.load()


def _command(bag: Path, config: Path, out: Path) -> list[str]:
    """Return the replay command as a user runs it (the console script of this Python)."""
    script = Path(sys.executable).with_name('grasp-state-replay')
    head = [str(script)] if script.exists() else [sys.executable, '-m',
                                                  'grasp_state_monitor.cli.replay']
    return [*head, str(bag), '--config', str(config), '--no-progress', '--no-report',
            '--out', str(out)]


#: Runs a command in a process of its own and prints its peak resident memory (kB): a small
#: launcher forks it, so that the peak is the command's own, not that of the process that
#: started it (a child's ``ru_maxrss`` counts the pages it had before its ``exec``).
LAUNCH = """
import os, sys, time
start = time.perf_counter()
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
print(time.perf_counter() - start, usage.ru_maxrss, file=sys.stderr)
sys.exit(os.waitstatus_to_exitcode(status))
"""


def wall_and_rss(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Run a command; return its wall time (s) and peak resident memory (MB)."""
    out = subprocess.run([sys.executable, '-S', '-c', LAUNCH, *args], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if out.returncode != 0:
        raise RuntimeError(f'{args[0]} exited {out.returncode}: {out.stderr[-400:]}')
    wall, rss = out.stderr.split()[-2:]
    return float(wall), int(rss) / 1024.0


def _children(pid: int) -> list[int]:
    """Return the pids of a process's children (all its threads'), [] once it is gone."""
    out: list[int] = []
    try:
        for task in os.listdir(f'/proc/{pid}/task'):
            with open(f'/proc/{pid}/task/{task}/children') as fh:
                out += [int(c) for c in fh.read().split()]
    except OSError:
        pass
    return out


def _pss_kb(pid: int) -> int:
    """Return a process's proportional set size (kB; shared pages split), 0 once gone."""
    try:
        with open(f'/proc/{pid}/smaps_rollup') as fh:
            for line in fh:
                if line.startswith('Pss:'):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _tree_memory(args: list[str], env: dict[str, str]) -> tuple[float, int]:
    """Run a command; return the peak of its processes' summed PSS (MB) and their count.

    Sampled every 10 ms from ``/proc`` (a replay forks its reading and its writing: the
    largest process's ``ru_maxrss`` alone would not show them), in a run of its own: the
    sampling costs CPU, so no time is taken from it.
    """
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    peak = most = 0
    while proc.poll() is None:
        tree = [proc.pid]
        for pid in tree:
            tree += _children(pid)
        peak = max(peak, sum(map(_pss_kb, tree)))
        most = max(most, len(tree))
        time.sleep(0.01)
    if proc.returncode != 0:
        raise RuntimeError(f'{args[0]} exited {proc.returncode}')
    return peak / 1024.0, most


def _tree_rows(label: str, bag: Path, config: Path, out: Path, env: dict[str, str]
               ) -> list[dict[str, Any]]:
    """Return the row of the replay's memory over all its processes (:func:`_tree_memory`)."""
    pss, count = _tree_memory(_command(bag, config, out), env)
    base, _ = _tree_memory([sys.executable, '-c', ROSBAGS_READ, str(bag)], env)
    return [_row(f'replay_peak_pss[{label}, all {count} processes]', pss, 'MB',
                 'rosbags read + deserialize, whole process', base,
                 f'<= {TARGET_RSS_MB:g}')]


def _both(bag: Path, config: Path, out: Path, env: dict[str, str], repeat: int
          ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Return (best wall, peak RSS) of the replay and of the rosbags read, interleaved."""
    ours, theirs = [], []
    for _ in range(repeat):
        ours.append(wall_and_rss(_command(bag, config, out), env))
        theirs.append(wall_and_rss([sys.executable, '-c', ROSBAGS_READ, str(bag)], env))
    return ((min(w for w, _ in ours), max(m for _, m in ours)),
            (min(w for w, _ in theirs), max(m for _, m in theirs)))


def _imports(args: list[str], env: dict[str, str]) -> float:
    """Return the sum of the top-level imports (ms) of a Python process under -X importtime."""
    out = subprocess.run([sys.executable, '-X', 'importtime', *args], env=env,
                         capture_output=True, text=True, check=True)
    total = 0
    for line in out.stderr.splitlines():
        m = re.match(r'import time:\s+\d+ \|\s+(\d+) \| (\S)', line)
        if m:
            total += int(m.group(1))
    return total / 1000.0


def _row(name: str, value: float, unit: str, baseline: str, baseline_value: float,
         target: str) -> dict[str, Any]:
    ratio = value / baseline_value if baseline_value else float('nan')
    return {'name': name, 'value': round(value, 1), 'unit': unit, 'baseline': baseline,
            'baseline_value': round(baseline_value, 1), 'ratio': round(ratio, 3),
            'target': target}


def _process_rows(root: Path, env: dict[str, str], rec: Any, quick: bool = False
                  ) -> list[dict[str, Any]]:
    """Return the whole-process throughput rows (100k messages: set 2 twice, the 2F-85).

    ``quick``: the set-2 mcap bag only.
    """
    rows = []
    bags = [('set2 100k noisy, sqlite3', rec.set2_samples, 'sqlite3', SET2),
            ('set2 100k noisy, mcap', rec.set2_samples, 'mcap', SET2),
            ('2F-85 100k noisy, mcap', rec.robotiq_samples, 'mcap', ROBOTIQ)]
    if quick:
        bags = bags[1:2]
    made: dict[Any, Any] = {}
    for label, make, storage, config in bags:
        samples = made.setdefault(make, make(100_000))
        bag = root / label.replace(' ', '_').replace(',', '')
        n = rec.write(samples, bag, storage)
        wall_and_rss(_command(bag, config, root / 'warm'), env)     # the plane's cache, warm
        (wall, rss), (base_wall, base_rss) = _both(bag, config, root / 'out', env, REPEAT)
        rows.append(_row(f'replay_process[{label}]', n / wall, 'msg/s',
                         'rosbags AnyReader read + deserialize, whole process', n / base_wall,
                         f'ratio >= {TARGET_RATIO}'))
        if label == 'set2 100k noisy, mcap':
            rows.append(_row(f'replay_peak_rss[{label}]', rss, 'MB',
                             'rosbags read + deserialize, whole process', base_rss,
                             f'<= {TARGET_RSS_MB:g}'))
            rows += _tree_rows(label, bag, config, root / 'out', env)
            rows += _jit_rows(label, bag, config, root, env, n)
    return rows


def _jit_rows(label: str, bag: Path, config: Path, root: Path, env: dict[str, str], n: int
              ) -> list[dict[str, Any]]:
    """Return the replay with numba's kernel instead of the extension (``GSM_KERNEL=jit``)."""
    jit = {**env, 'GSM_KERNEL': 'jit'}
    (wall, rss), (base_wall, base_rss) = _both(bag, config, root / 'out_jit', jit, REPEAT)
    return [_row(f'replay_process[{label}, numba JIT kernel]', n / wall, 'msg/s',
                 'rosbags AnyReader read + deserialize, whole process', n / base_wall, ''),
            _row(f'replay_peak_rss[{label}, numba JIT kernel]', rss, 'MB',
                 'rosbags read + deserialize, whole process', base_rss, '')]


def _memory_rows(root: Path, env: dict[str, str], rec: Any, first: dict[str, Any] | None
                 ) -> list[dict[str, Any]]:
    """Peak RSS on 1M (and 5M) messages, and its growth per million messages.

    ``first``: the 100k bag's RSS row; None for ``--hour`` (1M messages and an hour).
    """
    if first is None:
        sizes, points = [1_000_000, HOUR_MESSAGES], []
    else:
        sizes = [1_000_000] + ([5_000_000] if os.environ.get('GSM_BENCH_LONG') == '1' else [])
        points = [(100_000, first['value'], first['baseline_value'])]
    rows = []
    for size in sizes:
        bag = root / f'set2_{size}'
        n = rec.write(rec.set2_samples(size, seed=size), bag, 'mcap')
        (wall, rss), (base_wall, base_rss) = _both(bag, SET2, root / 'out', env, 1)
        label = f'set2 {size / 1e6:g}M noisy, mcap'
        rows.append(_row(f'replay_process[{label}]', n / wall, 'msg/s',
                         'rosbags AnyReader read + deserialize, whole process', n / base_wall,
                         f'ratio >= {TARGET_RATIO}'))
        rows.append(_row(f'replay_peak_rss[{label}]', rss, 'MB',
                         'rosbags read + deserialize, whole process', base_rss,
                         f'<= {TARGET_RSS_MB:g}'))
        rows += _tree_rows(label, bag, SET2, root / 'out', env)
        points.append((n, rss, base_rss))
        subprocess.run(['rm', '-rf', str(bag)], check=True)
    (n0, r0, b0), (n1, r1, b1) = points[-2], points[-1]
    per = 1e6 / (n1 - n0)
    rows.append({'name': 'replay_rss_per_million[set2, mcap]',
                 'value': round((r1 - r0) * per, 1), 'unit': 'MB per 1M messages',
                 'baseline': "rosbags' growth, whole process",
                 'baseline_value': round((b1 - b0) * per, 1), 'ratio': '',
                 'target': 'about 0'})
    return rows


def _in_process_rows(bag: Path) -> list[dict[str, Any]]:
    """Return the rows of the batch and per-message replays and the decoder, here."""
    from grasp_state_monitor.replay.bag_replay import (
        build_supervisor,
        load_config,
        replay_bag,
        topic_map,
    )

    config = load_config(SET2)
    topics = topic_map(config)
    supervisor = build_supervisor(config, topics)
    base = min(_rosbags_read(bag) for _ in range(REPEAT))
    rows = []
    for method, name in (('batch', 'replay_in_process'),
                         ('messages', 'replay_messages_in_process')):
        best = None
        for _ in range(REPEAT if method == 'batch' else 1):
            start = time.perf_counter()
            result = replay_bag(bag, config, topics, supervisor=supervisor, method=method,
                                keep_rows=False)
            wall = time.perf_counter() - start
            if result.method != method or result.error:
                raise RuntimeError(f'{bag}: {result.method} {result.fallback} {result.error}')
            best = wall if best is None else min(best, wall)
        assert best is not None
        rows.append(_row(f'{name}[set2 100k noisy, mcap]', result.messages / best, 'msg/s',
                         'rosbags AnyReader read + deserialize, this process',
                         result.messages / base, ''))
    ours, theirs = _decode(bag, {t for t in topics.expected() if t != topics.clock})
    rows.append({'name': 'cdr_decode[set2 100k noisy, mcap]', 'value': round(ours * 1e3, 1),
                 'unit': 'ms', 'baseline': "rosbags' deserialize of the same raw messages",
                 'baseline_value': round(theirs * 1e3, 1), 'ratio': round(theirs / ours, 2),
                 'target': ''})
    return rows


def _rosbags_read(bag: Path) -> float:
    """Return the time (s) of rosbags' read + deserialize of every message, in this process."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    start = time.perf_counter()
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        deserialize = reader.deserialize
        for conn, _, raw in reader.messages():
            deserialize(raw, conn.msgtype)
    return time.perf_counter() - start


def _decode(bag: Path, topics: set[str]) -> tuple[float, float]:
    """Return the time of the CDR decoder and of rosbags' deserialize on the same raw bytes."""
    from grasp_state_monitor.bags.cdr import decode_joint_states, decode_point_stamped
    from grasp_state_monitor.bags.reader import JOINT_STATE
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        raws: dict[tuple[str, str], list[bytes]] = {}
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            raws.setdefault((conn.topic, conn.msgtype), []).append(raw)
        start = time.perf_counter()
        for (_, msgtype), items in raws.items():
            (decode_joint_states if msgtype == JOINT_STATE else decode_point_stamped)(items)
        ours = time.perf_counter() - start
        start = time.perf_counter()
        for (_, msgtype), items in raws.items():
            for raw in items:
                reader.deserialize(raw, msgtype)
        theirs = time.perf_counter() - start
    return ours, theirs


def run(quick: bool = False, hour: bool = False) -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring; ``--quick``'s, ``--hour``'s)."""
    rec = _recordings()
    with tempfile.TemporaryDirectory(prefix='bench-replay-') as tmp:
        root = Path(tmp)
        env = dict(os.environ)
        env.setdefault('GRASP_STATE_CACHE', str(root / 'cache'))
        os.environ.setdefault('GRASP_STATE_CACHE', env['GRASP_STATE_CACHE'])
        if hour:
            return _memory_rows(root, env, rec, None)
        rows = _process_rows(root, env, rec, quick)
        if quick:
            return rows
        bag = root / 'set2_100k_noisy_mcap'
        ours = _imports(['-m', 'grasp_state_monitor.cli.replay',
                         *_command(bag, SET2, root / 'out')[-7:]], env)
        theirs = _imports(['-c', ROSBAGS_READ, str(bag)], env)
        rows.append(_row('replay_imports[--no-report]', ours, 'ms',
                         'rosbags read + deserialize process, -X importtime', theirs, ''))
        rows += _in_process_rows(bag)
        first = next(r for r in rows if r['name'].startswith('replay_peak_rss'))
        rows += _memory_rows(root, env, rec, first)
    return rows


if __name__ == '__main__':
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.partition('\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help='only the 100k-message set-2 mcap bag: the whole process '
                             "against rosbags' and the peak RSS of both, in one run")
    parser.add_argument('--hour', action='store_true',
                        help='only the memory rows, on 1M messages and on an hour of one '
                             'finger at 1 kHz (14.4M messages)')
    args = parser.parse_args()
    for row in run(args.quick, args.hour):
        print(f"{row['name']:<46} {row['value']:>10} {row['unit']:<10} (baseline "
              f"{row['baseline']}: {row['baseline_value']}; ratio {row['ratio']}, "
              f"target {row['target']})")
