"""Print the closed-loop catalogue's saved/lost table: open loop, the guard, naive max torque.

Usage, from the repository root (after ``bash scripts/setup.sh``)::

    .venv/bin/python scripts/closed_loop_catalogue.py            # the whole catalogue
    .venv/bin/python scripts/closed_loop_catalogue.py spring     # cases whose name has 'spring'
    .venv/bin/python scripts/closed_loop_catalogue.py --shape point --json out.json
    .venv/bin/python scripts/closed_loop_catalogue.py thick --policies guard,once --shape point

Each case (``grasp_state_monitor.demo.closed_loop.CASES``) is a start that the monitor
predicts as an ejection, run in MuJoCo three ways; the ``2f85_*`` rows
(``grasp_state_monitor.demo.closed_loop_2f85.GRIPPER_CASES``) are the Menagerie Robotiq
2F-85's predicted losses (and one start that its pads' friction holds). A cell says 'held',
'regrasped, held', 'released intact' (the 2F-85's regrasp, its second grasp not simulated)
or 'lost <t>' (simulated s), with the time from the monitor's first warning to the
policy's first action; 'reach' is the time the first recommendation takes at the rate
limit, 'event' the monitor's time to event at the first warning (inf: no motion seen yet).
No DDS: the monitor's supervisor runs in this process, at every 200 Hz sample.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
import json
import math
from pathlib import Path
import sys
import tempfile
import time


def main(argv: list[str] | None = None) -> int:
    """Run the catalogue and print the table; return the exit status."""
    from grasp_state_monitor.demo.closed_loop import CASES, catalogue_table, format_table
    from grasp_state_monitor.demo.closed_loop_2f85 import GRIPPER_CASES, gripper_table

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('words', nargs='*', help='run only cases whose name contains one')
    parser.add_argument('--shape', choices=('circle', 'point'), default='circle',
                        help="the monitor's object: a circle of the rod's radius (default) "
                             'or a point')
    parser.add_argument('--policies', default='open,guard,naive',
                        help='comma-separated, of open, guard, naive and once (the first '
                             'advice only, never updated); default: open,guard,naive')
    parser.add_argument('--json', type=Path, help='also write the results as JSON')
    args = parser.parse_args(argv)
    policies = tuple(p for p in args.policies.split(',') if p)
    if not policies or not set(policies) <= {'open', 'guard', 'naive', 'once'}:
        parser.error(f'--policies: unknown policy in {args.policies!r}')
    cases = tuple(c for c in CASES if not args.words or any(w in c.name for w in args.words))
    grippers = tuple(c for c in GRIPPER_CASES
                     if not args.words or any(w in c.name for w in args.words))
    if not cases and not grippers:
        print(f'no case matches {args.words}', file=sys.stderr)
        return 2
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as cache:
        results = catalogue_table(cases, cache, args.shape, policies) if cases else []
        # The 2F-85's rows (its own monitor file, the MuJoCo Menagerie model); no 'once'.
        results += gripper_table(grippers, cache, tuple(p for p in policies if p != 'once'))
    print(format_table(results))
    print(f'{len(results)} MuJoCo runs in {time.perf_counter() - start:.1f} s '
          f'(monitor object: {args.shape})')
    if args.json:
        rows = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                 for k, v in asdict(r).items()} for r in results]
        args.json.write_text(json.dumps(rows, indent=1), encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
