"""Throughput of the offline replay (messages/s) against rosbags' own read of the same bag.

The bag: MuJoCo runs of the set-1 finger (``set1_equilibrium`` and ``set1_joint_limit``,
point contact, as ``config/set1.yaml`` describes it) sampled at 500 Hz and repeated back to
back until there are about 100 000 messages on the four topics (/clock, /joint_states and
the two contact topics), written as sqlite3 and as mcap.

Rows (all measured in the same run, best of ``REPEAT``):

* ``replay_throughput[<storage>]``: :func:`grasp_state_monitor.replay.bag_replay.replay_bag`
  as ``grasp-state-replay`` runs it (the batch replay, in columns), i.e. reading, decoding,
  the integrity checks, the supervisor's reports, the timeline rows and the summary;
  baseline: ``AnyReader.messages`` + ``deserialize`` of every message. Target ratio >= 0.8.
* ``replay_messages_throughput[<storage>]``: the same, message by message
  (``method='messages'``, ``--per-message``), as the node is fed.
* ``replay_distinct_states[<storage>]``: the batch replay of the same bag with every joint
  angle and contact location moved by a little noise (1e-4 rad, 1e-4 l2), so that no state
  repeats (the benchmark bag repeats two runs, whose predictions the batch replay's kept
  marches answer from the second repeat on); baseline: rosbags on that bag.
* ``cdr_decode[<storage>]``: :mod:`grasp_state_monitor.bags.cdr` decoding the raw joint
  states and contacts into columns; baseline: rosbags' ``deserialize`` of the same raw
  messages (the ratio is the speed-up).
* ``decode_analysed_topics[<storage>]``: rosbags' read + deserialize of the topics the
  analysis reads (joint states and contacts, not /clock): what any replay that deserializes
  with rosbags pays.
* ``supervisor_update_cost``: wall time per supervisor update (us) of the per-message
  replay beyond its reading; baseline: the per-update budget that a ratio of 0.8 leaves.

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


def _distinct_states(samples: object) -> object:
    """Return the samples with a little noise on every angle and contact (no state repeats)."""
    rng = np.random.default_rng(7)

    def noisy(a: np.ndarray, scale: float) -> np.ndarray:
        return a + rng.normal(0.0, scale, a.shape)

    l2 = 1.0   # set 1
    k1 = np.clip(noisy(samples.k1, 1e-4), 0.0, l2)
    k2 = np.clip(noisy(samples.k2, 1e-4), 0.0, l2)
    return dataclasses.replace(samples, theta1=noisy(samples.theta1, 1e-4),
                               theta2=noisy(samples.theta2, 1e-4), k1=k1, k2=k2)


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


def _best_replay(bag: Path, config: object, topics: object, supervisor: object,
                 method: str = 'batch') -> tuple[float, object]:
    from grasp_state_monitor.replay.bag_replay import replay_bag

    best = None
    for _ in range(REPEAT):
        start = time.perf_counter()
        result = replay_bag(bag, config, topics, supervisor=supervisor, method=method)
        if result.method != method:
            raise RuntimeError(f'{bag}: replayed {result.method}: {result.fallback}')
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
        distinct = _distinct_states(samples)
        config = load_config(CONFIG, {'plane.cache_dir': str(root / 'cache')})
        topics = topic_map(config)
        analysed = {t for t in topics.expected() if t != topics.clock}
        supervisor = build_supervisor(config)
        update_costs = []
        for storage in ('sqlite3', 'mcap'):
            bag = root / storage
            write_bag(samples, bag, storage=storage)
            base = min((_rosbags_read(bag) for _ in range(REPEAT)), key=lambda r: r[1])
            decode = min((_rosbags_read(bag, analysed) for _ in range(REPEAT)),
                         key=lambda r: r[1])
            wall, result = _best_replay(bag, config, topics, supervisor)
            per_wall, per_result = _best_replay(bag, config, topics, supervisor, 'messages')
            cdr = min((_decode(bag, analysed) for _ in range(REPEAT)), key=lambda r: r[0])
            base_rate = base[0] / base[1]
            rows.append(_row(f'replay_throughput[{storage}]', result.messages / wall, 'msg/s',
                             'rosbags AnyReader.messages + deserialize', base_rate,
                             f'ratio >= {TARGET_RATIO}'))
            rows.append(_row(f'replay_messages_throughput[{storage}]',
                             per_result.messages / per_wall, 'msg/s',
                             'rosbags AnyReader.messages + deserialize', base_rate, ''))
            other = root / f'{storage}-distinct'
            write_bag(distinct, other, storage=storage)
            other_base = min((_rosbags_read(other) for _ in range(REPEAT)), key=lambda r: r[1])
            other_wall, other_result = _best_replay(other, config, topics, supervisor)
            rows.append(_row(f'replay_distinct_states[{storage}]',
                             other_result.messages / other_wall, 'msg/s',
                             'rosbags AnyReader.messages + deserialize',
                             other_base[0] / other_base[1], ''))
            rows.append({'name': f'cdr_decode[{storage}]', 'value': round(cdr[0] * 1e3, 1),
                         'unit': 'ms', 'baseline': "rosbags' deserialize of the same messages",
                         'baseline_value': round(cdr[1] * 1e3, 1),
                         'ratio': round(cdr[1] / cdr[0], 2), 'target': ''})
            rows.append(_row(f'decode_analysed_topics[{storage}]', decode[1] * 1e3, 'ms',
                             'rosbags AnyReader.messages + deserialize, all topics',
                             base[1] * 1e3, ''))
            updates = len(per_result.rows)
            update_costs.append(((per_wall - decode[1]) / updates,
                                 (per_result.messages / (TARGET_RATIO * base_rate)
                                  - decode[1]) / updates, updates, per_result.messages))
        cost, budget, updates, messages = min(update_costs)
        rows.append({'name': 'supervisor_update_cost', 'value': round(cost * 1e6, 1),
                     'unit': f'us/update, per message ({updates} updates, {messages} messages)',
                     'baseline': 'per-update budget left by a replay ratio of 0.8',
                     'baseline_value': round(budget * 1e6, 1),
                     'ratio': round(budget / cost, 3), 'target': ''})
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
