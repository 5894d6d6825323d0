"""Many bags on a Dask cluster: wall time of ``grasp-state-replay`` with 1 and 2 workers.

The bags: ``BAGS`` bags of about 12 000 messages of the set-2 finger (``bench/recordings.py``:
MuJoCo runs from random starts at 1 kHz, back to back, noise of 1e-5 on every angle and
contact, no state repeated; each bag its own starts), as ``config/set2.yaml`` describes
it. Each row runs the whole command (replay, the three files
of every bag, ``fleet.csv`` and ``fleet.png``) on a ``LocalCluster`` on 127.0.0.1 with one
worker process (one thread each), then with two; the baseline is the same command without
a cluster (``--jobs 1``, in this process), in the same run. Best of ``REPEAT``.

The ratio of the two-worker row against the one-worker row is the scaling (2 at best on
this machine's two cores, which the cluster's scheduler shares with the workers).

Run: ``python bench/bench_fleet.py``.
"""

from __future__ import annotations

from pathlib import Path
import tempfile
import time

BAGS = 8
REPEAT = 2
MESSAGES = 12_000
CONFIG = Path(__file__).resolve().parent.parent / 'config' / 'set2.yaml'


def _bags(root: Path) -> list[str]:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        'recordings_loader', Path(__file__).with_name('recordings.py'))
    assert spec is not None and spec.loader is not None
    loader = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(loader)
    recordings = loader.load()
    paths = []
    for i in range(BAGS):
        recordings.write(recordings.set2_samples(MESSAGES, seed=i), root / f'bag{i}', 'sqlite3')
        paths.append(str(root / f'bag{i}'))
    return paths


def _replay(bags: list[str], out: Path, *extra: str) -> float:
    from grasp_state_monitor.cli.replay import main

    start = time.perf_counter()
    status = main([*bags, '--config', str(CONFIG), '--out', str(out), '--no-progress',
                   *extra])
    if status != 0:
        raise RuntimeError(f'grasp-state-replay exited {status}')
    return time.perf_counter() - start


def _on_cluster(bags: list[str], out: Path, workers: int) -> float:
    from distributed import LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, host='127.0.0.1',
                      dashboard_address='127.0.0.1:0', processes=True) as cluster:
        _replay(bags[:1], out / 'warm', '--scheduler', cluster.scheduler_address)
        return min(_replay(bags, out / f'run{i}', '--scheduler', cluster.scheduler_address)
                   for i in range(REPEAT))


def run() -> list[dict]:
    """Return the rows: local baseline, 1 and 2 Dask workers, and the scaling."""
    import contextlib
    import io

    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
        root = Path(tmp)
        bags = _bags(root / 'bags')
        local = min(_replay(bags, root / f'local{i}') for i in range(REPEAT))
        one = _on_cluster(bags, root / 'one', 1)
        two = _on_cluster(bags, root / 'two', 2)
    label = f'{BAGS} bags'
    rows = [{'name': f'fleet_wall[local --jobs 1, {label}]', 'value': round(local, 2),
             'unit': 's'}]
    for workers, wall in ((1, one), (2, two)):
        rows.append({'name': f'fleet_wall[dask {workers} worker(s), {label}]',
                     'value': round(wall, 2), 'unit': 's',
                     'baseline': 'local --jobs 1', 'baseline_value': round(local, 2),
                     'ratio': round(wall / local, 3)})
    rows.append({'name': f'fleet_scaling[dask 1 -> 2 workers, {label}]',
                 'value': round(one / two, 3), 'unit': 'x (speed-up)',
                 'baseline': 'dask 1 worker', 'baseline_value': round(one, 2),
                 'ratio': round(one / two, 3)})
    return rows


if __name__ == '__main__':
    for row in run():
        print(f"{row['name']:<50} {row['value']:>8} {row['unit']}  "
              f"(baseline {row.get('baseline_value', '-')}, ratio {row.get('ratio', '-')})")
