"""The 2F-85 with TSF-85 pads: the monitor on estimated inputs against true inputs.

``python bench/tsf85_agreement.py [COUNT] [--near-closure N] [--seed S] [--json FILE]``:
simulates COUNT (default 80) grasps of :func:`grasp_state_monitor.validation.tsf85.catalogue`
from open under the position servo and N (default 16) met near full closure (drawn with
seeds S and S + 1; default 7, the documented catalogue; another S gives a held-out one),
feeds the monitor the true joints and contacts and, separately, the simulated gPO, TSF-85
frames and pad IMU through the observer, and prints one line per grasp and the catalogue's
numbers (docs/robotiq_2f85_tsf85_agreement.md).
"""

from __future__ import annotations

import argparse
import json
import time

from grasp_state_monitor.validation.tsf85 import catalogue, compare, summarise
import numpy as np


def main() -> None:
    """Run the catalogue and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('count', nargs='?', type=int, default=80)
    parser.add_argument('--near-closure', type=int, default=16)
    parser.add_argument('--seed', type=int, default=7,
                        help='seed of the catalogue (7: the documented one)')
    parser.add_argument('--no-imu', action='store_true',
                        help="the estimated side without the pad's IMU (the baseline)")
    parser.add_argument('--json', default='')
    args = parser.parse_args()
    rows, comparisons = [], []
    start = time.perf_counter()
    for i, st in enumerate(catalogue(args.count, args.seed, args.near_closure)):
        c = compare(st, seed=i, imu=not args.no_imu)
        comparisons.append(c)
        err = np.abs(c.errors).max(axis=0).tolist() if len(c.errors) else [None] * 3
        row = {'i': i, 'k2_mm': round(st.k2 * 1e3, 2), 'contact_driver': round(
            st.contact_driver, 3), 'torque': round(st.torque, 3), 'speed': st.speed,
            'fast': st.fast, 'shape': st.shape, 'friction': st.friction,
            'mujoco': c.run.outcome, 'loss_s': c.loss_s, 'returns': c.run.returns,
            'pads_meet_s': c.run.pads_meet_s,
            'true': c.true.predicted_outcome, 'estimated': c.estimated.predicted_outcome,
            'true_warning_s': c.true.first_warning_s,
            'estimated_warning_s': c.estimated.first_warning_s,
            'max_error': err, 'modes': c.modes, 'held_at_end': c.held_at_end,
            'true_loss_s': c.true.contact_loss_s, 'estimated_loss_s': c.estimated.contact_loss_s,
            'end_forces': [round(f, 3) for f in c.end_forces]}
        rows.append(row)
        print(json.dumps(row), flush=True)
    summary = summarise(comparisons)
    summary['wall_s'] = time.perf_counter() - start
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump({'rows': rows, 'summary': summary}, fh, indent=1)


if __name__ == '__main__':
    main()
