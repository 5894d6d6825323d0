"""Python's lock while a plane is computed in a worker thread, as the node recomputes it.

The ahead-of-time kernel holds Python's lock for each compiled call; the plane of a finger
whose answers do not depend on theta1 is therefore computed a range of the table's
trajectories and a range of states a call
(:func:`~grasp_state_monitor.core.plane.classify.table_events`). A worker thread computes
:meth:`GraspPlane.compute` (Table 1 set 2, no cache: the node's recompute after a changed
parameter) while the main thread sleeps 1 ms at a time and records the longest gap between
two of its wake-ups: how long the node's other callbacks would wait.

Rows (the ``run()`` contract of ``bench/run_all.py``), for a point contact on planes of
400 x 400 and 1000 x 1000 cells and a line contact (the longest: twice the states) on
1000 x 1000:

* ``plane_gil_gap[...]``: the main thread's longest gap (ms), the median of
  :data:`REPEAT` builds, with the package's calls (``CALL_SAMPLES``, ``CALL_STATES``,
  ``CALL_LINES`` of :mod:`~grasp_state_monitor.core.plane.classify`). Baseline: the same
  builds in the same run with one call over the whole range of each step (the same compiled
  functions, the chunk sizes set beyond the plane's), as the plane was computed before.
  Target: below 20 ms.
* ``plane_gil_build[...]``: the build's wall time (s), median of the same builds. Baseline:
  the builds in one call a step. Target: ratio at most 1.1 (the calls cost no time).

The 2F-85's plane (``config/robotiq_2f85.yaml``, :data:`PLANAR_SIDES`) is its theta1
slices, each cell marched on its own trajectory (``CALL_MARCHES`` cells a call), each build
in an empty cache: rows ``plane_gil_gap[robotiq_2f85, slices, ...]`` and
``plane_gil_build[...]``, with a theta1 slice a call as baseline.

Timings on a shared host vary; the median of the builds is reported and each build's gap is
printed by ``python bench/bench_gil.py``. The compiled code is the process's
(:func:`~grasp_state_monitor.core.march.aot.status`: the ahead-of-time extension when it
is built; numba's own dispatcher releases the lock and shows no gap).
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path
import statistics
import sys
import tempfile
import threading
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from grasp_state_monitor.core.march import aot  # noqa: E402
from grasp_state_monitor.core.model.contact import ContactShape  # noqa: E402
from grasp_state_monitor.core.model.finger import Finger  # noqa: E402
from grasp_state_monitor.core.plane import classify  # noqa: E402
from grasp_state_monitor.core.plane.plane import GraspPlane  # noqa: E402
from grasp_state_monitor.supervision.model import build_model  # noqa: E402
from grasp_state_monitor.supervision.parameters import config_from_files  # noqa: E402

#: The planes: (grid side (cells), contact).
CASES = ((400, ContactShape.point()), (1000, ContactShape.point()),
         (1000, ContactShape.line(0.02)))
#: The 2F-85's planes (grid side (cells)): theta1 slices, each state marched.
PLANAR_SIDES = (200, 400)
#: Builds of each plane and way (interleaved); the median is reported.
REPEAT = 3
#: The main thread's sleep between wake-ups (s).
TICK_S = 0.001
#: Chunk sizes beyond any plane's: one call a step.
WHOLE = 1 << 40


def _finger(name: str) -> Finger:
    return config_from_files([ROOT / 'config' / f'{name}.yaml']).monitor.fingers[0].finger


@contextlib.contextmanager
def _one_call_a_step() -> Any:
    """Set the chunk sizes of the plane's compiled calls beyond the plane's (then restore)."""
    names = ('CALL_SAMPLES', 'CALL_STATES', 'CALL_LINES', 'CALL_MARCHES')
    saved = {n: getattr(classify, n) for n in names}
    try:
        for n in names:
            setattr(classify, n, WHOLE)
        yield
    finally:
        for n, v in saved.items():
            setattr(classify, n, v)


def gap_while(build: Any) -> tuple[float, float]:
    """Return (longest gap (s) of the main thread, build time (s)) of ``build()`` in a thread."""
    done = threading.Event()
    took = [0.0]

    def work() -> None:
        start = time.perf_counter()
        try:
            build()
        finally:
            took[0] = time.perf_counter() - start
            done.set()

    worker = threading.Thread(target=work)
    longest = 0.0
    worker.start()
    last = time.perf_counter()
    while not done.is_set():
        time.sleep(TICK_S)
        now = time.perf_counter()
        longest = max(longest, now - last)
        last = now
    worker.join()
    return longest, took[0]


def measure(finger: Finger, shape: ContactShape, side: int,
            repeat: int = REPEAT) -> dict[str, list[tuple[float, float]]]:
    """Return each build's (gap, time) of one plane, chunked and in one call a step."""
    return _measured(lambda: GraspPlane.compute(finger, shape, side, side), repeat)


def _planar_build(side: int) -> Any:
    """Return a build of the 2F-85's sliced plane of ``side`` cells, each in an empty cache."""
    config = config_from_files([ROOT / 'config' / 'robotiq_2f85.yaml']).monitor
    plane = dataclasses.replace(config.plane, k2_steps=side, theta2_steps=side)

    def build() -> None:
        with tempfile.TemporaryDirectory() as empty:
            build_model(config.fingers[0], dataclasses.replace(plane, cache_dir=empty))
    return build


def _measured(build: Any, repeat: int) -> dict[str, list[tuple[float, float]]]:
    """Return each ``build()``'s (gap, time), chunked and in one call a step, interleaved."""
    got: dict[str, list[tuple[float, float]]] = {'chunked': [], 'whole': []}
    for _ in range(repeat):
        got['chunked'].append(gap_while(build))
        with _one_call_a_step():
            got['whole'].append(gap_while(build))
    return got


def run() -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring)."""
    finger = _finger('set2')
    classify.warm_up()
    GraspPlane.compute(finger, ContactShape.point(), 40, 40)
    rows = []
    builds = [(f'set2, {shape.kind}, {side}x{side}', lambda f=finger, sh=shape, n=side:
               measure(f, sh, n)) for side, shape in CASES]
    builds += [(f'robotiq_2f85, slices, {side}x{side}',
                lambda n=side: _measured(_planar_build(n), REPEAT)) for side in PLANAR_SIDES]
    for label, measured in builds:
        got = measured()
        gap = statistics.median(g for g, _ in got['chunked']) * 1e3
        gap0 = statistics.median(g for g, _ in got['whole']) * 1e3
        took = statistics.median(t for _, t in got['chunked'])
        took0 = statistics.median(t for _, t in got['whole'])
        rows.append({'name': f'plane_gil_gap[{label}]', 'value': gap, 'unit': 'ms',
                     'baseline': 'the same build, one compiled call a step',
                     'baseline_value': gap0, 'ratio': gap / gap0, 'target': '< 20',
                     'builds': got})
        rows.append({'name': f'plane_gil_build[{label}]', 'value': took, 'unit': 's',
                     'baseline': 'the same build, one compiled call a step',
                     'baseline_value': took0, 'ratio': took / took0,
                     'target': 'ratio <= 1.1'})
    return rows


if __name__ == '__main__':
    print(aot.status())
    for r in run():
        print(f"{r['name']:<40} {r['value']:>8.4g} {r['unit']:<2} one call a step "
              f"{r['baseline_value']:.4g}, ratio {r['ratio']:.3g}, target {r['target']}")
        for way, builds in r.get('builds', {}).items():
            print(f'    {way:<8} gaps (ms) {[round(g * 1e3, 1) for g, _ in builds]}, '
                  f'builds (s) {[round(t, 3) for _, t in builds]}')
