"""``grasp-state-sim``: run catalogue scenarios in MuJoCo and record them as rosbag2 bags.

Examples::

    grasp-state-sim --list
    grasp-state-sim set2_closing_ejection set1_equilibrium --out bags/ --storage mcap
    grasp-state-sim --all --out bags/ --rate 100 --noise 0.002 --dropout 0.05 --seed 3
    grasp-state-sim --robotiq-device --port 15020   # a simulated 2F-85 on Modbus, alone

Each scenario NAME gives ``DIR/NAME/bag/`` (the rosbag2 bag) and
``DIR/NAME/ground_truth.json`` next to it. ``--robotiq-device`` runs a simulated Robotiq
2F-85 (:mod:`grasp_state_monitor.sim.robotiq_device`) on Modbus RTU over TCP at
127.0.0.1:PORT until Ctrl-C, for a bridge to talk to without hardware.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
from typing import Any

__all__ = ['build_parser', 'main']


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-sim``."""
    parser = argparse.ArgumentParser(
        prog='grasp-state-sim',
        description='Simulate grasp scenarios in MuJoCo and write rosbag2 bags plus '
                    'ground_truth.json (outcome judged from the simulation).')
    parser.add_argument('scenarios', nargs='*', metavar='SCENARIO',
                        help='catalogue scenario names (see --list)')
    parser.add_argument('--list', action='store_true', help='list the scenarios and exit')
    parser.add_argument('--all', action='store_true', help='run every catalogue scenario')
    parser.add_argument('--out', type=Path, help='output directory')
    parser.add_argument('--storage', choices=('sqlite3', 'mcap'), default='sqlite3',
                        help='rosbag2 storage (default: sqlite3)')
    parser.add_argument('--rate', type=float, default=200.0,
                        help='sample rate in Hz (default: 200)')
    parser.add_argument('--noise', type=float, default=0.0, metavar='STD',
                        help='Gaussian noise std on joint angles (rad); contact locations '
                             'get STD * l1 (config units)')
    parser.add_argument('--dropout', type=float, default=0.0, metavar='P',
                        help='probability of dropping each joint/contact message')
    parser.add_argument('--seed', type=int, default=0, help='noise/dropout seed')
    parser.add_argument('--finger', default='finger',
                        help='finger name: topic, joint and frame prefix (default: finger)')
    parser.add_argument('--robotiq-device', action='store_true',
                        help='run a simulated Robotiq 2F-85 on Modbus RTU over TCP at '
                             '127.0.0.1:--port until Ctrl-C')
    parser.add_argument('--port', type=int, default=15020,
                        help='TCP port of --robotiq-device (default: 15020)')
    parser.add_argument('--device-id', type=int, default=9,
                        help='Modbus device id of --robotiq-device (default: 9)')
    return parser


def _number_problem(opts: argparse.Namespace) -> str | None:
    """Return what is wrong with the numbers and the finger name of the options, or None."""
    from grasp_state_monitor.supervision.parameters import finger_name_problem

    if not (math.isfinite(opts.rate) and opts.rate > 0):
        return f'--rate must be a finite number > 0 (got {opts.rate!r})'
    if not 0.0 <= opts.dropout < 1.0:
        return '--dropout must be in [0, 1)'
    if not (math.isfinite(opts.noise) and opts.noise >= 0):
        return f'--noise must be a finite number >= 0 (got {opts.noise!r})'
    if opts.seed < 0:
        return f'--seed must be >= 0 (got {opts.seed})'
    name = finger_name_problem(opts.finger)
    return f'--finger: {name}' if name else None


def main(args: list[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 failure, 2 usage)."""
    parser = build_parser()
    opts = parser.parse_args(args)
    from grasp_state_monitor.sim.scenarios import CATALOGUE, GRIPPER_CATALOGUE

    known: dict[str, Any] = {**CATALOGUE, **GRIPPER_CATALOGUE}
    if opts.robotiq_device:
        if not 0 < opts.port < 65536 or not 0 < opts.device_id < 248:
            parser.error('--port must be in 1..65535 and --device-id in 1..247')
        from grasp_state_monitor.sim.robotiq_device import serve

        return serve(opts.port, opts.device_id)
    if opts.list:
        width = max(len(n) for n in known)
        for name, scenario in known.items():
            print(f'{name:<{width}}  {scenario.expected or "-":<26}  {scenario.description}')
        return 0
    names = list(known) if opts.all else list(opts.scenarios)
    if not names:
        parser.error('give SCENARIO names, --all or --list')
    unknown = [n for n in names if n not in known]
    if unknown:
        parser.error(f'unknown scenario(s): {", ".join(unknown)} (see --list)')
    if opts.out is None:
        parser.error('--out DIR is required to write bags')
    problem = _number_problem(opts)
    if problem:
        parser.error(problem)

    from grasp_state_monitor.bags.writer import BagWriteError, write_bag, write_ground_truth
    from grasp_state_monitor.sim.mjcf import SimConfigError
    from grasp_state_monitor.sim.simulate import simulate

    status = 0
    for name in names:
        target = opts.out / name
        if name in GRIPPER_CATALOGUE:
            status |= _run_gripper(name, opts, target)
            continue
        try:
            result = simulate(CATALOGUE[name], rate=opts.rate, noise_std=opts.noise,
                              dropout=opts.dropout, seed=opts.seed)
            counts = write_bag(result.samples, target / 'bag', storage=opts.storage,
                               finger=opts.finger)
            truth_path = write_ground_truth(result.truth, target / 'ground_truth.json')
        except (SimConfigError, BagWriteError, ValueError) as exc:
            print(f'{name}: error: {exc}', file=sys.stderr)
            status = 1
            continue
        truth = result.truth
        print(f'{name}: {truth.outcome} (expected {CATALOGUE[name].expected}), '
              f'{sum(counts.values())} messages, {result.sim_time:.2f} s simulated, '
              f'real-time factor {result.real_time_factor:.1f} -> {truth_path.parent}')
    return status


def _run_gripper(name: str, opts: argparse.Namespace, target: Path) -> int:
    """Run a real gripper's scenario and write its bag (its own joint names and finger)."""
    from grasp_state_monitor.bags.writer import BagWriteError, write_bag, write_ground_truth
    from grasp_state_monitor.sim.gripper_runs import run_gripper
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE

    scenario = GRIPPER_CATALOGUE[name]
    if opts.noise or opts.dropout:
        print(f'{name}: --noise and --dropout do not apply to a gripper run; ignored',
              file=sys.stderr)
    try:
        run = run_gripper(scenario.start, rate=opts.rate)
        counts = write_bag(run.samples, target / 'bag', storage=opts.storage)
        truth = run.truth()
        truth['scenario'].update(name=name, expected=scenario.expected,
                                 description=scenario.description)
        truth_path = write_ground_truth(truth, target / 'ground_truth.json')
    except BagWriteError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
        return 1
    print(f'{name}: {run.outcome} (expected {scenario.expected}), '
          f'{sum(counts.values())} messages, {run.time_event:.2f} s simulated '
          f'-> {truth_path.parent}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
