"""Speed of the design tool: its objectives, one design, and a whole 300-design search.

Rows (the ``run()`` contract of ``bench/run_all.py``), all on Table 1 set 2 (point contact)
and its designs within +-50 % of a, b, c, psi, every design a fresh random one that
assembles (no two planes alike):

* ``design_objective[<name>]``: one objective of :mod:`grasp_state_monitor.core.design` on
  a computed 200 x 200 plane, median over the designs. Baseline: the median
  :meth:`GraspPlane.compute` of the same 200 x 200 planes in the same run. Target (issue
  19): one objective evaluation of a 200 x 200 plane in at most about 0.1 s.
* ``design_evaluate``: :func:`~grasp_state_monitor.design.evaluate.evaluate` of one design,
  as a search worker runs it: the finger built from the node's parameters, its plane, its
  forces over (k1, k2, theta2) and every measure; median over the designs. Baseline: the
  plane alone. Target: <= 0.1 s.
* ``design_search``: the whole process ``grasp-state-design --budget 300 --jobs 2`` (set 2,
  stable share and transmission angle, seed 1), wall time. Baseline: 300 planes computed
  one after another in this process (the plane's own cost of the search). Target: minutes
  (<= 300 s) on this 2-core machine.

Run: ``python bench/bench_design.py`` (or ``python bench/run_all.py design``).
"""

from __future__ import annotations

import math
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from grasp_state_monitor.core import design  # noqa: E402
from grasp_state_monitor.core.design import Region  # noqa: E402
from grasp_state_monitor.core.plane.plane import GraspPlane  # noqa: E402
from grasp_state_monitor.design.evaluate import DesignProblem, evaluate  # noqa: E402
from grasp_state_monitor.design.planes import finger_planes, linkage_joints  # noqa: E402
from grasp_state_monitor.design.space import parse_variable  # noqa: E402
from grasp_state_monitor.supervision import parameters  # noqa: E402
from grasp_state_monitor.supervision.parameters import ParameterError  # noqa: E402
import numpy as np  # noqa: E402

SET2 = ROOT / 'config' / 'set2.yaml'
VARY = ['model.transmission.a=0.3333:1.0', 'model.transmission.b=0.5:1.5',
        'model.transmission.c=0.1667:0.5', 'model.transmission.psi=0.7854:2.3562']
GRID = 200
DESIGNS = 20
BUDGET = 300


def _problem() -> DesignProblem:
    given = parameters.read_parameters_file(SET2)
    return DesignProblem(given, 'finger', tuple(parse_variable(v, 'finger') for v in VARY),
                         steps=GRID)


def _designs(problem: DesignProblem, count: int, seed: int = 0) -> list[Any]:
    """``count`` random designs that assemble, as FingerSettings, with their values."""
    from grasp_state_monitor.design.evaluate import finger_settings

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        x = [rng.uniform(v.low, v.high) for v in problem.variables]
        try:
            out.append((x, finger_settings(problem.overrides(x), problem.finger)))
        except ParameterError:
            continue
    return out


def _timed(fn: Any) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _objectives(sample: Any, settings: Any) -> dict[str, Any]:
    plane = sample.plane
    whole = Region(0.0, 1.0, 0.0, math.pi / 2)
    span = (0.0, math.pi / 2)
    return {
        'stable_share': lambda: design.stable_share(plane.outcome),
        'weighted_stable_share': lambda: design.stable_share(
            plane.outcome, design.region_weights(plane.k2_over_l2, plane.theta2,
                                                 Region(0.5, 1.0, 0.0, 0.8))),
        'positive_share': lambda: design.positive_share(sample.f1, sample.f2),
        'ejection_margin': lambda: design.ejection_margin(
            plane.outcome, plane.k2_over_l2, plane.theta2, span, Region(0.0, 0.5, *span)),
        'force_quality': lambda: design.force_quality(plane.f2),
        'transmission_angle': lambda: design.worst_transmission_angle(
            design.transmission_angles(*linkage_joints(settings, math.nan))),
        'whole_plane_margin': lambda: design.ejection_margin(
            plane.outcome, plane.k2_over_l2, plane.theta2, span, whole),
    }


def bench_objectives(designs: list[Any]) -> tuple[list[dict[str, Any]], float]:
    """One row per objective: its median time on the designs' planes vs the planes' cost."""
    planes, times = [], {}
    for _, settings in designs:
        planes.append(_timed(lambda s=settings: GraspPlane.compute(s.finger, s.shape, GRID,
                                                                   GRID)))
        sample = finger_planes(settings, GRID)[0]
        for name, fn in _objectives(sample, settings).items():
            times.setdefault(name, []).append(_timed(fn))
    plane = statistics.median(planes)
    rows = [{'name': f'design_objective[{name}, set2 designs, {GRID}x{GRID}]',
             'value': statistics.median(t), 'unit': 's',
             'baseline': f'GraspPlane.compute of the same {GRID}x{GRID} planes (median)',
             'baseline_value': plane, 'ratio': statistics.median(t) / plane,
             'target': '<= 0.1'} for name, t in times.items()]
    return rows, plane


def bench_evaluate(problem: DesignProblem, designs: list[Any]) -> dict[str, Any]:
    """Return the median time of a whole design evaluation, as a search worker runs it.

    Each design's plane is timed right before its evaluation, so that both meet the same
    load of the shared machine; the row gives the medians and the median of the ratios.
    """
    evaluate(problem, designs[0][0])  # warm-up
    planes, whole, ratios = [], [], []
    for x, settings in designs:
        planes.append(_timed(lambda s=settings: GraspPlane.compute(s.finger, s.shape, GRID,
                                                                   GRID)))
        whole.append(_timed(lambda x=x: evaluate(problem, x)))
        ratios.append(whole[-1] / planes[-1])
    return {'name': f'design_evaluate[set2 designs, {GRID}x{GRID}, every measure]',
            'value': statistics.median(whole), 'unit': 's',
            'baseline': 'the plane alone, timed before each evaluation (median)',
            'baseline_value': statistics.median(planes), 'ratio': statistics.median(ratios),
            'target': '<= 0.1'}


def bench_search(plane: float) -> dict[str, Any]:
    """Return the wall time of the whole 300-design search process on two local processes."""
    exe = Path(sys.executable).with_name('grasp-state-design')
    cmd = [str(exe) if exe.exists() else sys.executable, '--config', str(SET2), '--budget',
           str(BUDGET), '--seed', '1', '--jobs', '2', '--objective', 'stable', '--objective',
           'transmission_angle', '--no-progress']
    if not exe.exists():
        cmd[1:1] = ['-m', 'grasp_state_monitor.cli.design']
    for v in VARY:
        cmd += ['--vary', v]
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([*cmd, '--out', out], check=True, capture_output=True)
        value = time.perf_counter() - start
    return {'name': f'design_search[set2, {BUDGET} designs, --jobs 2, whole process]',
            'value': value, 'unit': 's',
            'baseline': f'{BUDGET} x GraspPlane.compute {GRID}x{GRID}, one process',
            'baseline_value': BUDGET * plane, 'ratio': value / (BUDGET * plane),
            'target': '<= 300'}


def run() -> list[dict[str, Any]]:
    """Return the rows of this benchmark (module docstring)."""
    problem = _problem()
    designs = _designs(problem, DESIGNS)
    rows, plane = bench_objectives(designs)
    rows.append(bench_evaluate(problem, designs))
    rows.append(bench_search(plane))
    return rows


if __name__ == '__main__':
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from run_all import format_table

    print(format_table(run()))
