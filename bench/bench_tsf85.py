"""Cost of the estimator: a supervisor instant fed the 2F-85's driver and TSF-85 frames.

``python bench/bench_tsf85.py``: one simulated servo grasp (a 10 mm cylinder, noise on
every taxel, gPO quantised) is fed, message by message, to the supervisor of
``config/robotiq_2f85.yaml`` (the true joints and contacts: the instant without the
estimator) and to that of ``config/robotiq_2f85_tsf85.yaml`` (the driver and the frames
through the observer), in the same run, alternately, best of 5. Prints microseconds per
instant (a joint message and a frame, or a joint message and two contacts) and the
difference.
"""

from __future__ import annotations

import time

from grasp_state_monitor.replay.bag_replay import BagReplay
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import Supervisor
from grasp_state_monitor.validation.tsf85 import estimated_samples, true_samples


def _time(path: str, samples: list, repeats: int = 5) -> float:
    shape = {'right.contact.shape': 'circle', 'right.contact.radius': 0.01}
    sup = Supervisor(config_from_files([path], shape).monitor)
    best = float('inf')
    for _ in range(repeats):
        sup.reset()
        replay = BagReplay(sup, keep_rows=False)
        start = time.perf_counter()
        for s in samples:
            replay.feed(s)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    """Print the cost per instant with and without the estimator."""
    run = run_sensed_grasp(SensedStart(0.02, 0.3, force=150, speed=100, radius=0.01,
                                       shape='cylinder'))
    n = len(run.t)
    true, est = list(true_samples(run)), list(estimated_samples(run))
    rows = []
    for _ in range(3):
        a = _time('config/robotiq_2f85.yaml', true) / n * 1e6
        b = _time('config/robotiq_2f85_tsf85.yaml', est) / n * 1e6
        rows.append((a, b))
    a, b = min(r[0] for r in rows), min(r[1] for r in rows)
    print(f'instants: {n} (noise on every taxel; gPO quantised)')
    print(f'true joints and contacts (no estimator): {a:8.1f} us/instant')
    print(f'driver + TSF-85 frames (estimator):      {b:8.1f} us/instant')
    print(f'added by the estimator:                  {b - a:8.1f} us/instant '
          f'(ratio {b / a:.2f})')


if __name__ == '__main__':
    main()
