"""Print the Robotiq 2F-85 agreement table: predict_planar against MuJoCo (issue: real grippers).

Usage: ``python bench/robotiq_agreement.py [COUNT] [--seed N]`` (COUNT starts per friction
set, default 80). Each start runs in MuJoCo (0.3-3 s); every disagreement is printed with its
start and both ends. See :mod:`grasp_state_monitor.validation.robotiq`. Not a benchmark
module of bench/run_all.py (its name does not start with ``bench_``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from grasp_state_monitor.validation.robotiq import (  # noqa: E402
    agreement,
    catalogue,
    compare,
    FRICTION,
)


def main() -> int:
    """Run both sets and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('count', nargs='?', type=int, default=80)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--set', choices=('both', 'frictionless', 'friction'), default='both')
    opts = parser.parse_args()
    sets = [(label, mu) for label, mu in (('frictionless', 0.0),
                                          (f'friction (mu_s = {FRICTION})', FRICTION))
            if opts.set in ('both', label.split()[0])]
    for label, mu in sets:
        start = time.perf_counter()
        results = [compare(s) for s in catalogue(opts.count, mu, opts.seed)]
        ok, total, pairs = agreement(results)
        judged, _, _ = agreement(results, judged=True)
        print(f'== {label}: {ok}/{total} agree ({100.0 * ok / total:.1f} %); in the '
              f"judge's words {judged}/{total} ({100.0 * judged / total:.1f} %), "
              f'{time.perf_counter() - start:.0f} s')
        for (predicted, simulated), n in sorted(pairs.items()):
            mark = '' if predicted == simulated else '   <-- disagree'
            print(f'  {predicted:<26} MuJoCo {simulated:<26} {n:4d}{mark}')
        for c in results:
            if not c.agrees_as_judged or not c.agrees:
                s, p, r = c.start, c.predicted, c.run
                kind = 'disagree' if not c.agrees_as_judged else 'as judged'
                print(f'  {kind}: start theta1={s.theta1:.4f} k2={s.k2:.4f} '
                      f'theta2={s.theta2:.4f} Ta={s.torque} {s.shape} r={s.radius}: '
                      f'predicted {p.outcome.value} (k2 {p.final_k2:.4f}, theta2 '
                      f'{p.final_theta2:.4f}, travel {p.travel:.4f}); MuJoCo {r.outcome} '
                      f'({r.termination}, theta1 {r.theta1:.4f}, theta2 {r.theta2:.4f}, '
                      f'driver {r.q_input:.4f}, coupler {r.q_coupler:.4f}, k2 {r.k2:.4f})')
        sys.stdout.flush()
    return 0


if __name__ == '__main__':
    sys.exit(main())
