"""Speed of the grasp-state plane and of the compiled march: plane, one prediction, lookup.

Rows (the ``run()`` contract of ``bench/run_all.py``):

* ``plane_compute``: :meth:`GraspPlane.compute` of a 400 x 400 plane (set 1, point contact),
  best of 3 after a warm-up, with an empty cache (no plane file is read), against one
  vectorised evaluation of f1 and f2
  (:func:`~grasp_state_monitor.core.model.statics.contact_forces`) over the same grid, best
  of 5, in the same run. Target: at most 10 times the force evaluation.
* ``predict``: :func:`~grasp_state_monitor.core.march.prediction.predict` of one live state
  (the compiled march), median over 3000 random states of set 1 and of set 2, each timed
  alone (fastest of 3 sweeps), warm. Target: below 20 us. Baseline: the median of the
  package's former Python march on 1000 of the same states, in the same run (the reference
  oracle, ``test/oracle/paper_prediction.py``).
* ``plane_lookup``: :meth:`GraspPlane.lookup`, mean over 100 000 calls (fastest of 3
  sweeps). Target: below 10 us. Baseline: the exact prediction.
* ``predict_planar``: :func:`~grasp_state_monitor.core.march.prediction.predict_planar` of
  one state of the Robotiq 2F-85 (``config/robotiq_2f85.yaml``), median over 2000
  random reachable states (theta1, k2 on the pad, theta2, Ta in 0.05-2.5 N m), frictionless
  and with the file's mu_s = 0.6 (most states then rest in the friction band). Target: below
  20 us. Baseline: the median of the former Python reference march of planar fingers on 100
  of the same states (``test/oracle/planar_march.py``; its fast march, 94 us on a slow host,
  is gone with the rest of the planar_* modules).

No state repeats: each is drawn afresh (a bag's states never repeat to the last bit).

Run: ``python bench/bench_plane.py`` (or ``python bench/run_all.py``).
"""

from __future__ import annotations

from pathlib import Path
import sys
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
for _path in (ROOT, ROOT / 'test'):   # the package, and the tests' reference oracles
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

from grasp_state_monitor.core.march.prediction import predict  # noqa: E402
from grasp_state_monitor.core.model.contact import ContactShape  # noqa: E402
from grasp_state_monitor.core.model.finger import Finger  # noqa: E402
from grasp_state_monitor.core.model.statics import contact_forces  # noqa: E402
from grasp_state_monitor.core.plane.plane import GraspPlane  # noqa: E402
from grasp_state_monitor.supervision.parameters import config_from_files  # noqa: E402
import numpy as np  # noqa: E402

GRID = 400
PREDICT_STATES = 3000
#: States of the oracles' rows (the paper's former march: about 50 us a state; the planar
#: reference: milliseconds).
ORACLE_STATES = 1000
PLANAR_ORACLE_STATES = 100
LOOKUPS = 100_000
SEED = 0
#: Sweeps of the random states; the fastest sweep's mean is reported (less load noise).
REPEAT = 3


def _finger(name: str) -> Finger:
    return config_from_files([ROOT / 'config' / f'{name}.yaml']).monitor.fingers[0].finger


def _best(fn: Any, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` calls of ``fn``."""
    best = float('inf')
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _grid(finger: Finger, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the plane's cell-centred (k2 (m), theta2 (rad)) grid, as compute() builds it."""
    u = (np.arange(n) + 0.5) / n
    th = finger.theta2_min + (np.arange(n) + 0.5) * ((finger.theta2_max - finger.theta2_min) / n)
    return u[None, :] * finger.l2 * np.ones((n, 1)), th[:, None] * np.ones((1, n))


def _random_states(finger: Finger, count: int, rng: np.random.Generator) -> tuple[list, list]:
    k2 = finger.l2 * (1.0 - rng.random(count))  # in (0, l2]
    th = rng.uniform(finger.theta2_min, finger.theta2_max, count)
    return k2.tolist(), th.tolist()


def bench_compute() -> tuple[dict[str, Any], float]:
    """Time the 400 x 400 plane of set 1 against one f1, f2 evaluation on its grid."""
    finger = _finger('set1')
    shape = ContactShape.point()
    GraspPlane.compute(finger, shape, GRID, GRID)  # warm-up (R table, caches)
    compute = _best(lambda: GraspPlane.compute(finger, shape, GRID, GRID), 3)
    k2, th = _grid(finger, GRID)
    forces = _best(lambda: contact_forces(finger, 0.5 * finger.l1, k2, th), 5)
    row = {
        'name': f'plane_compute[set1, point, {GRID}x{GRID}]',
        'value': compute,
        'unit': 's',
        'baseline': f'contact_forces (f1, f2) on the same {GRID}x{GRID} grid',
        'baseline_value': forces,
        'ratio': compute / forces,
        'target': 'ratio <= 10',
    }
    return row, compute / (GRID * GRID)


def bench_predict(name: str) -> tuple[dict[str, Any], float]:
    """Median time of one prediction on random states of a Table 1 finger, and the oracle's."""
    from oracle import paper_prediction

    finger = _finger(name)
    shape = ContactShape.point()
    k2, th = _random_states(finger, PREDICT_STATES, np.random.default_rng(SEED))
    for i in range(50):  # warm-up
        predict(finger, shape, k2[i], th[i])
    value = _median_us([lambda a=a, b=b: predict(finger, shape, a, b)
                        for a, b in zip(k2, th, strict=True)])
    oracle = _median_us([lambda a=a, b=b: paper_prediction.predict(finger, shape, a, b)
                         for a, b in zip(k2[:ORACLE_STATES], th[:ORACLE_STATES],
                                         strict=True)], repeat=1)
    return {
        'name': f'predict[{name}, point]',
        'value': value,
        'unit': 'us',
        'baseline': 'median of the former Python march (test/oracle), same states',
        'baseline_value': oracle,
        'ratio': value / oracle,
        'target': '< 20',
    }, value


def bench_lookup(predict_us: float) -> dict[str, Any]:
    """Mean time of one GraspPlane.lookup on random states of the set 1 plane."""
    finger = _finger('set1')
    plane = GraspPlane.compute(finger, ContactShape.point(), GRID, GRID)
    k2, th = _random_states(finger, LOOKUPS, np.random.default_rng(SEED + 1))
    lookup = plane.lookup

    def sweep() -> None:
        for a, b in zip(k2, th, strict=True):
            lookup(a, b)

    mean_us = _best(sweep, REPEAT) / LOOKUPS * 1e6
    return {
        'name': f'plane_lookup[set1, point, {GRID}x{GRID}]',
        'value': mean_us,
        'unit': 'us',
        'baseline': 'exact predict of one state (set 1)',
        'baseline_value': predict_us,
        'ratio': mean_us / predict_us,
        'target': '< 10',
    }


def _median_us(calls: list[Any], repeat: int = REPEAT) -> float:
    """Median wall time (us) of the calls, each timed alone (fastest of ``repeat`` sweeps)."""
    best = [float('inf')] * len(calls)
    for _ in range(repeat):
        for i, call in enumerate(calls):
            start = time.perf_counter()
            call()
            best[i] = min(best[i], time.perf_counter() - start)
    return float(np.median(best)) * 1e6


def bench_predict_planar() -> list[dict[str, Any]]:
    """Median time of predict_planar on the 2F-85 against the former reference march."""
    import dataclasses

    from grasp_state_monitor.core.march.prediction import predict_planar
    from grasp_state_monitor.core.model.planar import PlanarFinger
    from oracle.planar_march import planar_march
    import yaml

    document = yaml.safe_load((ROOT / 'config' / 'robotiq_2f85.yaml').read_text())
    robotiq = PlanarFinger.from_mapping(
        document['grasp_state_monitor']['ros__parameters']['right']['model'])
    rng = np.random.default_rng(SEED)
    states = []
    while len(states) < 2000:
        th1 = rng.uniform(robotiq.theta1_min, robotiq.theta1_max)
        th2 = rng.uniform(robotiq.theta2_min, robotiq.theta2_max)
        if robotiq.reachable(th1, th2):
            states.append((th1, rng.uniform(0.00702, robotiq.l2), th2, rng.uniform(0.05, 2.5)))
    rows = []
    for label, mu in (('frictionless', 0.0), ('mu_s 0.6', 0.6)):
        finger = dataclasses.replace(robotiq, friction=mu)
        predict_planar(finger, *states[0][:3], torque=states[0][3])   # lays the finger out
        value = _median_us([lambda s=s, f=finger: predict_planar(f, s[0], s[1], s[2], s[3])
                            for s in states])
        oracle = _median_us([lambda s=s, f=finger: planar_march(f, s[0], s[1], s[2], s[3])
                             for s in states[:PLANAR_ORACLE_STATES]], repeat=1)
        rows.append({'name': f'predict_planar[robotiq_2f85, {label}]', 'value': value,
                     'unit': 'us',
                     'baseline': 'median of the former Python reference march (test/oracle)',
                     'baseline_value': oracle, 'ratio': value / oracle, 'target': '< 20'})
    return rows


def run() -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring)."""
    compute_row, _ = bench_compute()
    rows = [compute_row]
    predict_us = {}
    for name in ('set1', 'set2'):
        row, predict_us[name] = bench_predict(name)
        rows.append(row)
    rows.append(bench_lookup(predict_us['set1']))
    rows.extend(bench_predict_planar())
    return rows


if __name__ == '__main__':
    for r in run():
        print(f"{r['name']:<40} {r['value']:>10.4g} {r['unit']:<3} baseline "
              f"{r['baseline_value']:.4g} ({r['baseline']}), ratio {r['ratio']:.3g}, "
              f"target {r['target']}")
