"""Cost of the estimator: a supervisor instant fed the 2F-85's driver and TSF-85 frames.

``python bench/bench_tsf85.py [REPEATS]``: one simulated servo grasp from open (a 10 mm
cylinder, noise on every taxel and gyroscope axis, gPO quantised; 2 s at 100 Hz) is fed,
message by message, to the supervisor of ``config/robotiq_2f85.yaml`` (the true joints and
contacts: the instant without the estimator) and to that of
``config/robotiq_2f85_tsf85.yaml`` (the driver, the frames and the gyroscope through the
observer), in the same run, the two replays alternating, REPEATS times (default 15). Each
replay starts from a reset supervisor, so the estimator's contact onset (its trajectories'
tables) is in every replay.

Printed, per instant (a joint message, a frame and an IMU sample, or a joint message and
two contacts):

* ``best replay``: the fastest whole replay over the instants;
* ``per message``: each message's fastest time over the repeats, summed, over the instants
  (what a replay costs without the other processes' preemptions, which on a shared machine
  add 4-8 ms to a message now and then, i.e. 20-40 us to an instant of a 2 s replay).

``run()`` gives ``bench/run_all.py`` the two differences as rows, target <= 20 us (issue 16
item 7).
"""

from __future__ import annotations

import sys
import time
from typing import Any

from grasp_state_monitor.replay.bag_replay import BagReplay
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import Supervisor
from grasp_state_monitor.validation.tsf85 import (
    estimated_samples,
    TORQUE_PER_COUNT,
    true_samples,
)

SHAPE = {'right.contact.shape': 'circle', 'right.contact.radius': 0.01}
#: The estimated side's Ta from gCU, as the validation takes it (0.0125 N m a count).
CURRENT = {'right.estimator.effort_to_torque': TORQUE_PER_COUNT}


def _replay(sup: Supervisor, samples: list[Any]) -> list[float]:
    """Replay the samples from a reset supervisor; return each message's time (s)."""
    sup.reset()
    replay = BagReplay(sup, keep_rows=False)
    out = []
    clock = time.perf_counter
    for s in samples:
        start = clock()
        replay.feed(s)
        out.append(clock() - start)
    return out


def measure(repeats: int = 15) -> tuple[int, dict[str, float], dict[str, float]]:
    """Replay both sides ``repeats`` times, alternating; return the instants and the costs.

    The costs are us an instant, per side: ``best`` (the fastest whole replay) and ``each``
    (each message's fastest time, summed).
    """
    run = run_sensed_grasp(SensedStart(0.02, 0.3, force=150, speed=100, radius=0.01,
                                       shape='cylinder'))
    n = len(run.t)
    sides = {'true': ('config/robotiq_2f85.yaml', list(true_samples(run))),
             'estimated': ('config/robotiq_2f85_tsf85.yaml', list(estimated_samples(run)))}
    sups = {k: Supervisor(config_from_files([p], {**SHAPE, **(CURRENT if 'tsf85' in p else {})}
                                            ).monitor) for k, (p, _) in sides.items()}
    times: dict[str, list[list[float]]] = {k: [] for k in sides}
    for _ in range(repeats):
        for k, (_, samples) in sides.items():
            times[k].append(_replay(sups[k], samples))
    best = {k: min(sum(t) for t in v) / n * 1e6 for k, v in times.items()}
    each = {k: sum(min(col) for col in zip(*v, strict=True)) / n * 1e6
            for k, v in times.items()}
    return n, best, each


def run() -> list[dict[str, Any]]:
    """Return the rows of ``bench/run_all.py``: what the estimator adds to an instant."""
    _, best, each = measure()
    return [{'name': f'TSF-85 estimator added to a supervisor instant ({label})',
             'value': costs['estimated'] - costs['true'], 'unit': 'us',
             'baseline': 'the instant with true joints and contacts',
             'baseline_value': costs['true'],
             'ratio': costs['estimated'] / costs['true'], 'target': '<= 20'}
            for label, costs in (('best replay', best), ('per message', each))]


def main() -> None:
    """Print the cost per instant with and without the estimator."""
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    n, best, each = measure(repeats)
    print(f'instants: {n} (noise on every taxel and gyroscope axis; gPO quantised), '
          f'{repeats} replays a side')
    print(f"{'us/instant':<44}{'best replay':>12}{'per message':>13}")
    print(f"{'true joints and contacts (no estimator)':<44}{best['true']:12.1f}"
          f"{each['true']:13.1f}")
    print(f"{'driver + TSF-85 frames (estimator)':<44}{best['estimated']:12.1f}"
          f"{each['estimated']:13.1f}")
    print(f"{'added by the estimator':<44}{best['estimated'] - best['true']:12.1f}"
          f"{each['estimated'] - each['true']:13.1f}")


if __name__ == '__main__':
    main()
