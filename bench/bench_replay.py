"""Throughput of the offline replay (messages/s) against rosbags' own read of the same bag.

The bag: MuJoCo runs of the set-1 finger (``set1_equilibrium`` and ``set1_joint_limit``,
point contact, as ``config/set1.yaml`` describes it) sampled at 500 Hz and repeated back to
back until there are about 100 000 messages on the four topics (/clock, /joint_states and
the two contact topics), written as sqlite3 and as mcap.

Rows (all measured in the same run, best of ``REPEAT``):

* ``replay_throughput[<storage>]``: :func:`grasp_state_monitor.replay.bag_replay.replay_bag`, i.e.
  reading, decoding and feeding every message to the supervisor, collecting the timeline
  rows and the summary; baseline: ``AnyReader.messages`` + ``deserialize`` of every message.
  Target ratio >= 0.8.
* ``replay_read_throughput[<storage>]``: the replay's own part only (bag samples and
  supervisor records, no supervisor): what the replay costs besides the supervisor.
* ``supervisor_update_cost``: wall time per supervisor update (us), from the two rows
  above; baseline: the per-update budget that a replay ratio of 0.8 would leave.
* ``decode_analysed_topics[<storage>]``: rosbags' read + deserialize of the topics the
  analysis reads (joint states and contacts, not /clock): the part of the baseline that
  any replay built on rosbags pays.
* ``supervisor_floor_cost``: wall time per update (us) of the replay of the same bag with
  the distal contact removed (NaN): the supervisor's cheapest path (join, report, timeline
  row; no statics, no prediction). Baseline: the per-update budget that a ratio of 0.8
  leaves after ``decode_analysed_topics``, for converting messages and for the whole
  supervisor. A ratio below 1 means that 0.8 cannot be reached by this supervisor even with
  predictions that cost nothing.

Run: ``python bench/bench_replay.py``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
import tempfile
import time

import numpy as np

REPEAT = 2
RATE_HZ = 500.0
TARGET_MESSAGES = 100_000
TARGET_RATIO = 0.8
SCENARIOS = ('set1_equilibrium', 'set1_joint_limit')
CONFIG = Path(__file__).resolve().parent.parent / 'config' / 'set1.yaml'


def _tiled_samples() -> object:
    """Return runs of SCENARIOS back to back (0.1 s apart), TARGET_MESSAGES / 4 samples."""
    from grasp_state_monitor.sim import CATALOGUE, simulate

    runs = [simulate(CATALOGUE[name], rate=RATE_HZ).samples for name in SCENARIOS]
    parts, t0, n = [], 0.0, 0
    while n * 4 < TARGET_MESSAGES:
        for s in runs:
            parts.append((s, t0))
            t0 += float(s.t[-1]) + 0.1
            n += len(s)
    first = runs[0]
    fields = {}
    for f in dataclasses.fields(first):
        value = getattr(first, f.name)
        if isinstance(value, np.ndarray):
            if f.name == 't':
                fields[f.name] = np.concatenate([s.t + off for s, off in parts])
            else:
                fields[f.name] = np.concatenate([getattr(s, f.name) for s, _ in parts])
        else:
            fields[f.name] = value
    return type(first)(**fields)


def _without_distal_contact(samples: object) -> object:
    """Return the samples with every distal contact message saying 'no contact'."""
    return dataclasses.replace(samples, k2=np.full_like(samples.k2, np.nan))


def _rosbags_read(bag: Path, topics: set[str] | None = None) -> tuple[int, float]:
    """Read and deserialize every message (of ``topics`` if given) with rosbags."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    start = time.perf_counter()
    n = 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        deserialize = reader.deserialize
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            deserialize(raw, conn.msgtype)
            n += 1
    return n, time.perf_counter() - start


def _read_only(bag: Path, topics: object) -> tuple[int, float]:
    from grasp_state_monitor.bags.reader import ContactSample, JointSample
    from grasp_state_monitor.bags.salvage import iter_bag_samples
    from grasp_state_monitor.supervision.supervisor import ContactRecord, JointStateRecord

    start = time.perf_counter()
    n = 0
    for s in iter_bag_samples(bag, topics):
        if type(s) is JointSample:
            JointStateRecord(s.names, s.positions, s.velocities, s.efforts, s.stamp)
        elif type(s) is ContactSample:
            ContactRecord(s.stamp, s.x, s.frame_id)
        n += 1
    return n, time.perf_counter() - start


def _best_replay(bag: Path, config: object, topics: object, supervisor: object
                 ) -> tuple[float, object]:
    from grasp_state_monitor.replay.bag_replay import replay_bag

    best = None
    for _ in range(REPEAT):
        start = time.perf_counter()
        result = replay_bag(bag, config, topics, supervisor=supervisor)
        wall = time.perf_counter() - start
        if result.error:
            raise RuntimeError(result.error)
        if best is None or wall < best[0]:
            best = (wall, result)
    assert best is not None
    return best


def run() -> list[dict]:
    """Return the benchmark rows (see the module docstring)."""
    from grasp_state_monitor.bags.writer import write_bag
    from grasp_state_monitor.replay.bag_replay import build_supervisor, load_config, topic_map

    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix='bench-replay-') as tmp:
        root = Path(tmp)
        samples = _tiled_samples()
        config = load_config(CONFIG, {'plane.cache_dir': str(root / 'cache')})
        topics = topic_map(config)
        analysed = {t for t in topics.expected() if t != topics.clock}
        supervisor = build_supervisor(config)
        update_costs, floors = [], []
        for storage in ('sqlite3', 'mcap'):
            bag = root / storage
            write_bag(samples, bag, storage=storage)
            base = min((_rosbags_read(bag) for _ in range(REPEAT)), key=lambda r: r[1])
            decode = min((_rosbags_read(bag, analysed) for _ in range(REPEAT)),
                         key=lambda r: r[1])
            read = min((_read_only(bag, topics) for _ in range(REPEAT)), key=lambda r: r[1])
            wall, result = _best_replay(bag, config, topics, supervisor)
            base_rate = base[0] / base[1]
            replay_rate = result.messages / wall
            read_rate = read[0] / read[1]
            rows.append(_row(f'replay_throughput[{storage}]', replay_rate, 'msg/s',
                             'rosbags AnyReader.messages + deserialize', base_rate,
                             f'ratio >= {TARGET_RATIO}'))
            rows.append(_row(f'replay_read_throughput[{storage}]', read_rate, 'msg/s',
                             'rosbags AnyReader.messages + deserialize', base_rate,
                             f'ratio >= {TARGET_RATIO}'))
            rows.append(_row(f'decode_analysed_topics[{storage}]', decode[1] * 1e3, 'ms',
                             'rosbags AnyReader.messages + deserialize, all topics',
                             base[1] * 1e3, ''))
            updates = len(result.rows)
            update_costs.append(((wall - read[1]) / updates,
                                 (result.messages / (TARGET_RATIO * base_rate) - read[1])
                                 / updates, updates, result.messages))
            bare = root / f'{storage}-no-contact'
            write_bag(_without_distal_contact(samples), bare, storage=storage)
            bare_wall, bare_result = _best_replay(bare, config, topics, supervisor)
            floors.append(((bare_wall - read[1]) / len(bare_result.rows),
                           (base[1] / TARGET_RATIO - decode[1]) / updates, updates))
        cost, budget, updates, messages = min(update_costs)
        rows.append({'name': 'supervisor_update_cost', 'value': round(cost * 1e6, 1),
                     'unit': f'us/update ({updates} updates for {messages} messages)',
                     'baseline': 'per-update budget left by a replay ratio of 0.8',
                     'baseline_value': round(budget * 1e6, 1),
                     'ratio': round(budget / cost, 3), 'target': 'ratio >= 1'})
        floor, budget, updates = min(floors)
        rows.append({'name': 'supervisor_floor_cost', 'value': round(floor * 1e6, 1),
                     'unit': 'us/update (no distal contact: no statics, no prediction)',
                     'baseline': 'per-update budget left by a ratio of 0.8 after rosbags '
                                 'decodes the analysed topics',
                     'baseline_value': round(budget * 1e6, 1),
                     'ratio': round(budget / floor, 3), 'target': 'ratio >= 1'})
    return rows


def _row(name: str, value: float, unit: str, baseline: str, baseline_value: float,
         target: str) -> dict:
    return {'name': name, 'value': round(value, 1), 'unit': unit, 'baseline': baseline,
            'baseline_value': round(baseline_value, 1), 'ratio': round(value / baseline_value, 3),
            'target': target}


if __name__ == '__main__':
    os.environ.setdefault('GRASP_STATE_CACHE', tempfile.mkdtemp(prefix='bench-plane-'))
    for row in run():
        print(f"{row['name']:<34} {row['value']:>10} {row['unit']:<12} (baseline "
              f"{row['baseline']}: {row['baseline_value']}; ratio {row['ratio']}, "
              f"target {row['target']})")
