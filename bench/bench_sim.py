"""Real-time factor of the MuJoCo scenario generator (simulated s per wall-clock s).

Each row times ``simulate()`` end to end (model compilation, run at 200 Hz sampling,
judging, and the frictionless restart when the judging needs one), best of ``REPEAT``.
The baseline is real time (factor 1).

Run: ``python bench/bench_sim.py``.
"""

from __future__ import annotations

import time

from grasp_state_monitor.sim.scenarios import CATALOGUE
from grasp_state_monitor.sim.simulate import simulate

SCENARIOS = ('set1_equilibrium', 'soft_gripper_equilibrium', 'example_friction')
REPEAT = 3
BASELINE = 1.0


def run() -> list[dict]:
    """Return one row per scenario: {name, value, unit, baseline, ratio}."""
    rows = []
    for name in SCENARIOS:
        best = 0.0
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            result = simulate(CATALOGUE[name])
            wall = time.perf_counter() - t0
            best = max(best, result.sim_time / wall)
        rows.append({'name': f'sim_real_time_factor[{name}]', 'value': round(best, 2),
                     'unit': 'sim s / wall s', 'baseline': BASELINE,
                     'ratio': round(best / BASELINE, 2)})
    return rows


if __name__ == '__main__':
    for row in run():
        print(f"{row['name']:<50} {row['value']:>8.2f} {row['unit']}  "
              f"(baseline {row['baseline']}, ratio {row['ratio']})")
