r"""``grasp-state-design``: search a finger's parameters by its grasp-state plane.

::

    grasp-state-design --config BASE.yaml [--finger NAME] --vary PARAM=LO:HI [--vary ...]
                       [--objective stable|weighted|positive|margin|f2_min|f2_mean|
                        transmission_angle ...] [--constraint EXPR ...] [--budget N]
                       [--seed S] [--jobs N | --scheduler ADDRESS] --out DIR

    grasp-state-design --config config/set2.yaml --vary model.transmission.a=0.3333:1.0 \
        --vary model.transmission.b=0.5:1.5 --vary model.transmission.c=0.1667:0.5 \
        --vary model.transmission.psi=0.7854:2.3562 --objective stable \
        --objective transmission_angle --budget 300 --seed 1 --jobs 2 --out set2_design

``PARAM`` is a parameter's name below the finger, as the parameter table lists it without
the finger's prefix. Every design is a set of the node's parameter values, built and
validated as the node builds them (:mod:`grasp_state_monitor.design.evaluate`), measured on
its plane (:mod:`grasp_state_monitor.core.design`) and searched by NSGA-II
(:mod:`grasp_state_monitor.design.search`). Writes into DIR: ``best.yaml`` (BASE.yaml with
the best design, a complete node parameter file), ``designs.csv`` (every design, with its
feasibility and reason), ``front.csv`` (the Pareto front), ``summary.json`` and
``design.png`` (:mod:`grasp_state_monitor.design.outputs`,
:mod:`grasp_state_monitor.viz.design_plot`).

Exit status: 0 done, 1 no feasible design (the files are written, without best.yaml, and
an earlier run's best.yaml is removed), 2 bad input (the message names the option, or the
file and the parameter; an ``--out`` that cannot hold the files is refused before the
search), 130 interrupted (Ctrl-C during the search: the files hold the designs evaluated
before it; before the search, or while the files are written, some of them are missing).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import math
import sys
from typing import Any

from grasp_state_monitor.errors import GraspStateError

__all__ = ['build_parser', 'main']

PROG = 'grasp-state-design'
#: The files written into ``--out``.
OUTPUT_FILES = ('designs.csv', 'front.csv', 'best.yaml', 'summary.json', 'design.png')


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-design``."""
    from grasp_state_monitor.design.space import OBJECTIVES

    p = argparse.ArgumentParser(
        prog=PROG, description='Search the parameters of a two-phalanx underactuated finger '
        'by its grasp-state plane (Birglen & Gosselin 2006) and write the best design as a '
        'node parameter file. Units: those of the parameters (m, rad, N m).')
    p.add_argument('--config', required=True, metavar='BASE.yaml',
                   help='ROS 2 parameter file of the base design (config/*.yaml)')
    p.add_argument('--finger', metavar='NAME', help='finger to design (default: the only one)')
    p.add_argument('--vary', action='append', required=True, metavar='PARAM=LO:HI',
                   help='design variable: a parameter below the finger and its bounds, e.g. '
                        'model.transmission.a=0.33:1.0 (repeat for more)')
    p.add_argument('--objective', action='append', choices=tuple(OBJECTIVES), default=[],
                   help='objective to maximise, the first one the primary (repeat for a '
                        'Pareto front; default: stable)')
    p.add_argument('--constraint', action='append', default=[], metavar='EXPR',
                   help="NAME>=VALUE or NAME<=VALUE, e.g. 'transmission_angle>=30deg', "
                        "'R<=-0.1', 'stable_share>=0.9' (repeat for more)")
    p.add_argument('--region', metavar='K2LO:K2HI,TH2LO:TH2HI',
                   help='working region (k2/l2, theta2 rad) of the ejection margin and the '
                        'force quality (default: the whole plane)')
    p.add_argument('--contacts', metavar='REGION|FILE.csv',
                   help='contact distribution of the weighted stable share: a region as '
                        '--region, or a CSV of k2_over_l2,theta2_rad[,weight] contacts')
    p.add_argument('--budget', type=int, default=100, metavar='N',
                   help='designs to evaluate (default: 100)')
    p.add_argument('--seed', type=int, default=0, metavar='S', help='search seed (default: 0)')
    run = p.add_mutually_exclusive_group()
    run.add_argument('--jobs', type=int, default=1, metavar='N',
                     help='evaluate in N local processes, at most one per CPU (default: 1)')
    run.add_argument('--scheduler', metavar='ADDRESS',
                     help='evaluate on this dask.distributed scheduler, e.g. tcp://127.0.0.1:8786')
    p.add_argument('--scheduler-timeout', type=float, default=10.0, metavar='S',
                   help='time to connect to the scheduler (s, default: 10)')
    p.add_argument('--grid', type=int, default=200, metavar='N',
                   help='plane cells along k2/l2 and theta2 (default: 200)')
    p.add_argument('--theta1-slices', type=int, default=3, metavar='N',
                   help="planar finger: theta1 slices measured (default: 3, the range's ends "
                        'and middle)')
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    return p


def _check_numbers(opts: argparse.Namespace) -> None:
    """Refuse numbers out of range; lower a ``--jobs`` above the usable CPUs, with a note."""
    from grasp_state_monitor.cli.jobs import capped_jobs
    from grasp_state_monitor.design.space import DesignError
    from grasp_state_monitor.supervision.parameters import PLANE_STEPS_MAX

    if opts.budget < 1:
        raise DesignError(f'--budget: must be >= 1 (got {opts.budget})')
    if opts.jobs < 1:
        raise DesignError(f'--jobs: must be >= 1 (got {opts.jobs})')
    opts.jobs, note = capped_jobs(opts.jobs)
    if note:
        print(f'{PROG}: note: {note}', file=sys.stderr)
    if not 2 <= opts.grid <= PLANE_STEPS_MAX:
        raise DesignError(f'--grid: must lie in [2, {PLANE_STEPS_MAX}] (got {opts.grid})')
    if opts.theta1_slices < 1:
        raise DesignError(f'--theta1-slices: must be >= 1 (got {opts.theta1_slices})')
    if not (math.isfinite(opts.scheduler_timeout) and opts.scheduler_timeout > 0):
        raise DesignError('--scheduler-timeout: must be > 0')


def _search(opts: argparse.Namespace, job: Any) -> Any:
    """Run the job's search on the engine the options name, with a progress bar."""
    from grasp_state_monitor.design.engines import engine
    from grasp_state_monitor.design.search import run_search
    from grasp_state_monitor.replay.fleet import progress_bar

    bar = progress_bar(not opts.no_progress and sys.stderr.isatty(), job.budget, 'designs',
                       'design')

    def tick() -> None:
        if bar is not None:
            bar.update(1)

    try:
        with engine(job.problem, opts.jobs, opts.scheduler, opts.scheduler_timeout) as mapper:
            return run_search(job.problem.variables, job.objectives, job.budget, job.seed,
                              job.start, mapper, tick)
    finally:
        if bar is not None:
            bar.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``grasp-state-design``; return the exit status (module docstring)."""
    parser = build_parser()
    try:
        opts = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message on stderr
        return exc.code if isinstance(exc.code, int) else 2
    from grasp_state_monitor.cli.out_path import out_dir_problem
    from grasp_state_monitor.design.job import prepare, write_outputs
    from grasp_state_monitor.design.space import DesignError

    try:
        _check_numbers(opts)
        job = prepare(opts)
        unusable = out_dir_problem(opts.out, OUTPUT_FILES)
        if unusable:
            raise DesignError(f'--out: {unusable}')
        for warning in job.warnings:
            print(f'{PROG}: warning: {warning}', file=sys.stderr)
        result = _search(opts, job)
        summary = write_outputs(job, result, opts.out)
    except (GraspStateError, ValueError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'{PROG}: error: cannot write {opts.out}: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:   # before the search, or while its files were written
        print(f'{PROG}: interrupted before the files of {opts.out} were all written',
              file=sys.stderr)
        return 130
    print(_report(summary))
    if result.interrupted:
        print(f"{PROG}: interrupted after {summary['evaluations']} designs: the files hold "
              'them', file=sys.stderr)
        return 130
    if summary['best'] is None:
        print(f"{PROG}: error: no feasible design among {summary['evaluations']}: the bounds "
              '(--vary) and constraints (--constraint) admit none; designs.csv gives each '
              'reason', file=sys.stderr)
        return 1
    return 0


def _report(summary: dict[str, Any]) -> str:
    """Return a few lines: each objective, baseline -> best, and the parameters changed."""
    lines = [f"{PROG}: {summary['evaluations']} designs, {summary['feasible']} feasible, "
             f"front of {summary['front_size']} -> {summary['out']}"]
    best = summary['best']
    for key in summary['objectives']:
        after = 'none' if best is None else _num(best[key])
        lines.append(f'  {key}: {_num(summary["baseline"][key])} -> {after}')
    if best is not None:
        for name, value in best['parameters'].items():
            lines.append(f"  {name}: {_num(summary['base_parameters'][name])} -> {_num(value)}")
    lines += [f'  {line}' for line in summary['explanation']]
    return '\n'.join(lines)


def _num(value: Any) -> str:
    return 'undefined' if value is None else f'{value:.4g}'


if __name__ == '__main__':
    sys.exit(main())
