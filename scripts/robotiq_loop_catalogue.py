"""Print the 2F-85 closed-loop catalogue through Modbus beside the direct effort loop.

Usage, from the repository root (after ``bash scripts/setup.sh``)::

    .venv/bin/python scripts/robotiq_loop_catalogue.py              # every 2F-85 case
    .venv/bin/python scripts/robotiq_loop_catalogue.py inner_end --policies guard --repeat 3
    .venv/bin/python scripts/robotiq_loop_catalogue.py --rates 1,0.2   # also slowed 5 x
    .venv/bin/python scripts/robotiq_loop_catalogue.py --domain 17 --json out.json

Each ``2f85_*`` case (``grasp_state_monitor.demo.closed_loop_2f85.GRIPPER_CASES``) is run
twice per policy (open, guard, naive), in the same run: first the direct effort loop of
``scripts/closed_loop_catalogue.py`` (the monitor's supervisor in this process, a torque on
the driver, no DDS), then end to end through the gripper's protocol
(``grasp_state_monitor.demo.robotiq_loop``: MuJoCo behind a simulated Modbus device, the
bridge, the monitor and the guard over DDS on 127.0.0.1, in real time, each in a process
of its own). The second table gives the outcome, the first warning and the first register
write (simulated s), the reaction (simulated ms) and its wall-clock ms from the warning's
arrival to the write and to the bridge's receipt of the guard's command, how far the
gripper fell behind its pace at worst (simulated ms; INVALID beyond one 5 ms sample), the
wall ms from the run's first sample to each hop (warning, losing outcome, guard's command,
bridge, register write), and the register trace.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
import json
import math
from pathlib import Path
import socket
import sys
import tempfile


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


def main(argv: list[str] | None = None) -> int:
    """Run the catalogue both ways and print both tables; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('words', nargs='*', help='run only cases whose name contains one')
    parser.add_argument('--policies', default='open,guard,naive')
    parser.add_argument('--repeat', type=int, default=1, help='runs per case and policy')
    parser.add_argument('--rates', default='1', help='comma-separated gripper speeds, '
                        'simulated s per wall s (default 1: real time; 0.2: a fifth)')
    parser.add_argument('--domain', type=int, default=17, help='ROS_DOMAIN_ID (default 17)')
    parser.add_argument('--json', type=Path, help='also write the Modbus results as JSON')
    args = parser.parse_args(argv)
    from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

    confine_dds_to_loopback(args.domain)
    from grasp_state_monitor.demo.closed_loop import format_table
    from grasp_state_monitor.demo.closed_loop_2f85 import GRIPPER_CASES, gripper_table
    from grasp_state_monitor.demo.robotiq_loop import (
        format_loop_summary,
        format_loop_table,
        run_loop,
    )

    policies = tuple(p for p in args.policies.split(',') if p)
    cases = tuple(c for c in GRIPPER_CASES
                  if not args.words or any(w in c.name for w in args.words))
    if not cases or not set(policies) <= {'open', 'guard', 'naive'}:
        parser.error('no case matches, or an unknown policy')
    with tempfile.TemporaryDirectory() as tmp:
        print('direct effort loop (no DDS, no Modbus):')
        print(format_table(gripper_table(cases, tmp, policies)))
        rates = [float(r) for r in args.rates.split(',') if r]
        results = [run_loop(c, p, _free_port(), tmp, rate=rate) for rate in rates
                   for c in cases for p in policies for _ in range(args.repeat)]
    print('\nthrough Modbus (MuJoCo -> device -> bridge -> DDS -> monitor -> guard -> bridge '
          '-> device):')
    print(format_loop_table(results))
    print('\noutcomes of the runs whose gripper kept its pace:')
    print(format_loop_summary(results))
    if args.json:
        rows = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                 for k, v in asdict(r).items()} for r in results]
        args.json.write_text(json.dumps(rows, indent=1), encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
