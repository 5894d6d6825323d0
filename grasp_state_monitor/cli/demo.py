"""``grasp-state-demo``: the live monitor on a MuJoCo scenario, over DDS on loopback.

Examples::

    grasp-state-demo
    grasp-state-demo --scenario set1_opening_ejection --rate 0.25 --out demo_output
    grasp-state-demo --list
    grasp-state-demo --scripted --duration 10
    grasp-state-demo --closed-loop
    grasp-state-demo --gripper 2f85-tsf85

By default the demo confines DDS to 127.0.0.1 (a domain id of its own), simulates a scenario
of the MuJoCo catalogue (Table 1 set 2, closing ejection, by default), writes its rosbag2 bag
to ``DIR/<scenario>/bag`` and MuJoCo's ground truth to ``DIR/<scenario>/ground_truth.json``,
starts the grasp-state monitor node in this process with the scenario's finger
(``DIR/<scenario>/config.yaml``, or the bundled ``config/set2.yaml`` when the finger is the
same) and ``use_sim_time``, and plays the bag into it with
:class:`~grasp_state_monitor.ros.player.BagPlayer` and ``/clock``, slowed down by
``--rate`` (the catalogue runs last less than a second of simulated time). The terminal shows
the monitor's outcome and its changes as they arrive on /diagnostics (bag time in s since the
start of the run, finger, level, outcome, message), then a verdict: the monitor's predicted
outcome, its first warning, the loss of the object in MuJoCo and the lead time. The plane
image the node publishes is saved as ``DIR/grasp_plane.png`` (and one snapshot per outcome,
``DIR/grasp_plane_<OUTCOME>.png``).

``--closed-loop`` closes the loop over the same DDS: MuJoCo simulates a predicted ejection of
a finger with a distal spring (``--case``, from the closed-loop catalogue
:mod:`grasp_state_monitor.demo.closed_loop`) at half real time (``--rate``, default 0.5; 1
is real time) and publishes its sensors to the monitor node; the guard node follows the
monitor and its effort command drives the simulated actuator. The case runs twice: with the
guard disabled (it only logs what it would do), the object is lost; with the guard enabled,
it is held. The terminal shows the monitor's changes and the guard's decisions, then a
summary; ``DIR/closed_loop.png`` plots both runs (see
:mod:`grasp_state_monitor.demo.closed_loop_run`).

``--gripper 2f85-tsf85`` runs one grasp of a Robotiq 2F-85 with TSF-85 pads as sold
(:mod:`grasp_state_monitor.demo.tsf85`): the node is fed only what the real gripper and its
pads publish (the driver joint, the pad's frames and IMU) and estimates the rest; the
terminal shows the estimated and the true state side by side (``--rate``, default 0.25).

``--scripted`` runs the former demo, which needs no MuJoCo: a second node plays a scripted
finger over the same DDS (joint states and the two contact topics at 50 Hz): (1) a stable
two-contact grasp; (2) the proximal contact is lost at a state of the closing-ejection
region and the contact slides along its trajectory (paper eq. 14) to the fingertip, where
the object is ejected; (3) the finger opens; (4) a regrasp with the distal contact only
slides to the equilibrium locus and rests there. Times are then wall-clock seconds.

Exit status: 0 on success and when stopped by Ctrl-C or SIGTERM, 1 if MuJoCo is not
available, a file cannot be written, the node refuses the parameter file, no report
arrived or (``--closed-loop``) the guard did not hold what the open loop lost, 2 for bad
options or an unknown scenario or case.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys

from grasp_state_monitor.demo.scenario import (
    default_config,
    DemoError,
    load_catalogue,
    PROG,
    scenario_parameters,
)
from grasp_state_monitor.ros.loopback import confine_dds_to_loopback
from grasp_state_monitor.supervision import parameters

__all__ = ['DEFAULT_SCENARIO', 'DemoError', 'build_parser', 'default_config', 'main',
           'scenario_parameters']

#: Catalogue scenario of the default run: Table 1 set 2, region 2 of Fig. 10.
DEFAULT_SCENARIO = 'set2_closing_ejection'
#: Default playback speed factor of the scenario's bag (bag seconds per wall second).
DEFAULT_RATE = 0.1
#: Default speed of the closed loop (simulated seconds per wall second): half real time.
CLOSED_LOOP_RATE = 0.5
#: Grippers of ``--gripper``, and their default playback rate.
GRIPPERS = ('2f85-tsf85',)
GRIPPER_RATE = 0.25


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-demo``."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description='Run the grasp-state monitor live (DDS on 127.0.0.1 only) on a MuJoCo '
                    'scenario played from its bag, and compare its prediction with what '
                    'MuJoCo did; or, with --scripted, on a scripted finger.')
    parser.add_argument('--scenario', default=DEFAULT_SCENARIO, metavar='NAME',
                        help=f'catalogue scenario to simulate (default: {DEFAULT_SCENARIO}; '
                             'see --list)')
    parser.add_argument('--list', action='store_true',
                        help='list the catalogue scenarios and exit')
    parser.add_argument('--rate', type=float, default=None, metavar='F',
                        help='playback speed factor of the bag (default: '
                             f'{DEFAULT_RATE:g}, i.e. ten times slower than real time); '
                             'with --closed-loop, of the simulation (default: '
                             f'{CLOSED_LOOP_RATE:g}, half real time)')
    parser.add_argument('--out', type=Path, default=Path('demo_output'),
                        help='directory for the bag, ground truth and grasp_plane.png '
                             '(default: ./demo_output)')
    parser.add_argument('--domain-id', type=int, default=90 + os.getpid() % 12,
                        help='ROS_DOMAIN_ID of the demo (default: 90..101, from the pid)')
    loop = parser.add_argument_group('closed loop: MuJoCo, the monitor and the guard')
    loop.add_argument('--closed-loop', action='store_true',
                      help='run a predicted ejection twice over DDS, without and with the '
                           'grasp guard')
    loop.add_argument('--case', default=None, metavar='NAME',
                      help='closed-loop case (default: spring_0.93_0.20; --list with '
                           '--closed-loop shows them)')
    parser.add_argument('--gripper', choices=GRIPPERS, default=None,
                        help='2f85-tsf85: one grasp of a 2F-85 with TSF-85 pads as sold, the '
                             'monitor fed only what they publish (default rate '
                             f'{GRIPPER_RATE:g})')
    scripted = parser.add_argument_group('scripted finger (no MuJoCo needed)')
    scripted.add_argument('--scripted', action='store_true',
                          help='play the scripted finger instead of a MuJoCo scenario')
    scripted.add_argument('--config', type=Path, default=None,
                          help='ROS 2 parameter file of the finger (default: bundled '
                               'set2.yaml)')
    scripted.add_argument('--duration', type=float, default=None,
                          help='length of the script in seconds (default: 10)')
    return parser


def _option_error(args: argparse.Namespace) -> str | None:
    """Return what is wrong with the options (None if nothing); fills the defaults."""
    if args.closed_loop and args.scripted:
        return '--closed-loop and --scripted exclude each other'
    if args.gripper is not None and (args.closed_loop or args.scripted):
        return '--gripper excludes --closed-loop and --scripted'
    if args.gripper is not None and args.rate is None:
        args.rate = GRIPPER_RATE
    if args.case is not None and not args.closed_loop:
        return '--case applies to --closed-loop only'
    if args.rate is None:
        args.rate = CLOSED_LOOP_RATE if args.closed_loop else DEFAULT_RATE
    if args.scripted:
        if args.duration is None:
            args.duration = 10.0
        if not args.duration > 0.0:
            return '--duration must be > 0'
        return None
    given = [o for o, v in (('--config', args.config), ('--duration', args.duration))
             if v is not None]
    if given:
        return f'{" and ".join(given)} apply to --scripted only'
    if not args.rate > 0.0:
        return '--rate must be > 0'
    return None


def _scenario(args: argparse.Namespace) -> tuple[object | None, int | None]:
    """Return (the scenario to run, None) or (None, exit status) for --list or a bad name.

    Raises:
        DemoError: MuJoCo cannot be imported.
    """
    catalogue = load_catalogue()
    if args.list:
        width = max(len(n) for n in catalogue.CATALOGUE)
        for name, item in catalogue.CATALOGUE.items():
            print(f'{name:<{width}}  {item.expected or "-":<20}  {item.description}')
        return None, 0
    if args.scenario not in catalogue.CATALOGUE:
        print(f'{PROG}: unknown scenario {args.scenario!r}; known scenarios:\n  '
              + '\n  '.join(catalogue.scenario_names()), file=sys.stderr)
        return None, 2
    return catalogue.get_scenario(args.scenario), None


def _closed_loop(args: argparse.Namespace) -> int:
    """Run ``--closed-loop`` (or list its cases); return the exit status.

    Raises:
        DemoError: MuJoCo cannot be imported, or a file cannot be written.
    """
    load_catalogue()  # a clear error without MuJoCo
    from grasp_state_monitor.demo.closed_loop import CASES
    from grasp_state_monitor.demo.closed_loop_run import DEFAULT_CASE

    cases = {case.name: case for case in CASES}
    if args.list:
        for case in CASES:
            print(f'{case.name:<22} {case.kind}')
        return 0
    name = args.case or DEFAULT_CASE
    if name not in cases:
        print(f'{PROG}: unknown case {name!r}; known cases:\n  ' + '\n  '.join(cases),
              file=sys.stderr)
        return 2
    try:
        confine_dds_to_loopback(args.domain_id)
    except ValueError as exc:
        print(f'{PROG}: --domain-id: {exc}', file=sys.stderr)
        return 2
    from grasp_state_monitor.demo.closed_loop_run import run_closed_loop

    return run_closed_loop(cases[name], args.rate, args.out, args.domain_id)


def _gripper(args: argparse.Namespace) -> int:
    """Run ``--gripper 2f85-tsf85``; return the exit status."""
    if not args.rate > 0.0:
        print(f'{PROG}: --rate must be > 0', file=sys.stderr)
        return 2
    load_catalogue()  # a clear error without MuJoCo
    try:
        confine_dds_to_loopback(args.domain_id)
    except ValueError as exc:
        print(f'{PROG}: --domain-id: {exc}', file=sys.stderr)
        return 2
    from grasp_state_monitor.demo.tsf85 import run_tsf85

    return run_tsf85(args.rate, args.out, args.domain_id)


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return the exit status (0 ok, 1 failure, 2 usage)."""
    args = build_parser().parse_args(argv)
    problem = _option_error(args)
    if problem is not None:
        print(f'{PROG}: {problem}', file=sys.stderr)
        return 2
    try:
        if args.closed_loop:
            return _closed_loop(args)
        if args.gripper is not None:
            return _gripper(args)
        scenario = None
        if not args.scripted:
            scenario, status = _scenario(args)
            if status is not None:
                return status
        try:
            confine_dds_to_loopback(args.domain_id)
        except ValueError as exc:
            print(f'{PROG}: --domain-id: {exc}', file=sys.stderr)
            return 2
        from grasp_state_monitor.demo.run import run_scenario, run_scripted

        if scenario is None:
            return run_scripted(args.config or default_config(), args.duration, args.out,
                                args.domain_id)
        return run_scenario(scenario, args.rate, args.out, args.domain_id)
    except (DemoError, parameters.ParameterError) as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


if __name__ == '__main__':
    sys.exit(main())
