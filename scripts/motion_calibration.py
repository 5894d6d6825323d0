"""Calibrated time to event against MuJoCo: fit on some bags, time independent others.

For each finger, MuJoCo slides (distal-only starts on a grid, :data:`PAPER` for the paper's
fingers in the catalogue's units, :data:`GRIPPER` for the Menagerie Robotiq 2F-85 under a
constant driver torque) are recorded as bags with joint and contact noise. Every other start
is a training bag, the rest are test bags. ``grasp-state-calibrate``'s fit
(:mod:`grasp_state_monitor.supervision.calibration`) runs on the training bags; each test
bag is then replayed through the supervisor with the fitted damping, and its time to event
at the first warning (the first WARN or ERROR report with the distal contact) and at every
later report (to the last :data:`WORST_FROM_S` before the event) is compared with MuJoCo's
own time left: to the tip crossing or the loss (its ground truth), or for a stable end to
when theta1 came within ``rest_travel`` of its final value.

The baselines of the same run, on the same test bags and reports:

* ``observed rate``: what the monitor said before it could be calibrated, the predicted
  travel over the observed |d theta1/dt| (the first warning's message "in 315.71 s");
* ``uncalibrated``: the monitor without damping now: unknown (NaN) until theta1 has moved
  :data:`~grasp_state_monitor.supervision.outlook.MIN_OBSERVED_TRAVEL` along the slide, then
  the model's shape scaled by the slide observed; its error at its first known time, and how
  long after the first warning that came.

    .venv/bin/python scripts/motion_calibration.py [--noise 0.002] [--fingers set2,2f85]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import math
from pathlib import Path
import sys
import tempfile
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: The worst error is taken over the reports at least this long (s) before the event.
WORST_FROM_S = 0.02
RATE_HZ = 200.0
#: Paper fingers: catalogue scenario of the finger and its distal starts (k2/l2, theta2 deg).
PAPER = {
    'set2': ('set2_closing_ejection', [(k, th) for k in (0.7, 0.8, 0.85, 0.9, 0.95)
                                       for th in (10, 20, 30)]),
    'set1': ('set1_opening_ejection', [(k, th) for k in (0.6, 0.8, 0.9, 0.95)
                                       for th in (0, 10, 20, 30)]),
    'soft_gripper': ('soft_gripper_opening_ejection', [(k, th) for k in (0.5, 0.7, 0.9, 0.95)
                                                       for th in (0, 10, 20, 30)]),
}
#: 2F-85 starts: the catalogue's cylinder starts at Ta = 0.5 N m (damping 0.05 N m s/rad on
#: the chain's four joints in MuJoCo), moved along the pad (m) and in theta2 (rad).
GRIPPER = ('robotiq_2f85_cylinder_equilibrium', 'robotiq_2f85_input_limit_peeled')
GRIPPER_MOVES = [(dk, dth) for dk in (-0.002, 0.0, 0.002) for dth in (-0.03, 0.0, 0.03)]
#: The Menagerie 2F-85's driver range ends at 0.8 rad (its travel limit).
DRIVER_MAX = 0.8


@dataclass
class Timed:
    """The time to event of one test bag against MuJoCo's."""

    name: str
    outcome: str
    duration: float          # s, from the first warning to MuJoCo's event
    calibrated: float        # relative error at the first warning
    no_peel: float           # the same without the peel (contact separation 0)
    quasi_static: float      # the quasi-static fit (no inertia) with the peel
    quasi_worst: float       # its largest |relative error| from the first warning on
    worst: float             # largest |relative error| from the first warning on
    observed_rate: float     # the travel / observed rate error at the first warning
    uncalibrated: float      # the uncalibrated monitor's error at its first known time
    known_after: float       # s after the first warning that time was known


def _paper_runs(finger: str, noise: float) -> list[tuple[str, Any, Any]]:
    """Return (name, scenario, MuJoCo result) of a paper finger's starts."""
    from grasp_state_monitor.sim import CATALOGUE, SimConfigError, simulate
    from grasp_state_monitor.sim.simulate import DistalStart

    base_name, starts = PAPER[finger]
    base = CATALOGUE[base_name]
    l2 = float(base.model['l2'])
    out = []
    for k, (ratio, deg) in enumerate(starts):
        sc = replace(base, name=f'{finger}_{ratio}_{deg}',
                     start=DistalStart(k2=ratio * l2, theta2=math.radians(deg)))
        try:
            run = simulate(sc, rate=RATE_HZ, noise_std=noise, seed=k)
        except SimConfigError:   # a start outside the finger's range
            continue
        out.append((sc.name, sc, run))
    return out


def _event_time(outcome: str | None, time_lost: float | None, theta1: np.ndarray,
                t: np.ndarray, rest_travel: float) -> float | None:
    """Return MuJoCo's time of the end: the loss, or theta1 within rest_travel of its end."""
    if outcome is None:
        return None
    if outcome in ('EJECTION_CLOSING', 'EJECTION_OPENING', 'DISTAL_CONTACT_LOST'):
        return time_lost
    gap = np.abs(theta1 - theta1[-1])
    far = np.flatnonzero(gap > rest_travel)
    if not len(far) or far[-1] + 1 >= len(t):
        return None
    i = int(far[-1])
    u = (gap[i] - rest_travel) / (gap[i] - gap[i + 1])
    return float(t[i] + u * (t[i + 1] - t[i]))


def _config(finger: str, root: Path) -> Path:
    """Write the node's parameter file of a finger; return it."""
    from grasp_state_monitor.supervision.parameters import (
        flatten_parameters,
        nest_parameters,
        read_parameters_file,
    )
    import yaml

    if finger == '2f85':
        values = {'right.contact.shape': 'circle', 'right.contact.radius': 0.01,
                  'right.model.friction': 0.0,
                  'plane.k2_steps': 40, 'plane.theta2_steps': 40, 'plane.theta1_step': 0.3,
                  'plane.cache_dir': str(root / 'cache')}
        base = read_parameters_file(ROOT / 'config' / 'robotiq_2f85.yaml')
        values = {**base, **values}
    else:
        from grasp_state_monitor.sim import CATALOGUE

        scenario = CATALOGUE[PAPER[finger][0]]
        values = {'fingers': ['finger'], 'plane.k2_steps': 80, 'plane.theta2_steps': 80,
                  'plane.cache_dir': str(root / 'cache'), 'image_rate': 0.0,
                  'finger.joints.actuator': 'finger_actuator', 'finger.contact.shape': 'point'}
        values.update({f'finger.model.{k}': v for k, v in
                       flatten_parameters(scenario.model).items()})
    path = root / f'{finger}.yaml'
    path.write_text(yaml.safe_dump({'grasp_state_monitor': {
        'ros__parameters': nest_parameters(values)}}))
    return path


def _gripper_runs(noise: float) -> list[tuple[str, Any, Any, float]]:
    """Return (name, start, MuJoCo run, pad gap) of the 2F-85 starts, noise on the samples.

    The pad gap (m) is MuJoCo's, noise-free, at the last sample before the driver reaches
    its travel limit (negative: the pad pressed in), NaN for a run that does not reach it.
    """
    from grasp_state_monitor.sim.gripper_runs import pad_gap, run_gripper
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE

    rng = np.random.default_rng(2)
    out = []
    for name in GRIPPER:
        start = GRIPPER_CATALOGUE[name].start
        for dk, dth in GRIPPER_MOVES:
            moved = replace(start, k2=start.k2 + dk, theta2=start.theta2 + dth)
            run = run_gripper(moved, rate=RATE_HZ)
            if run.outcome is None:
                continue
            s = run.samples
            on = np.flatnonzero(s.actuator_position >= DRIVER_MAX)
            gap = (pad_gap(moved, s.theta1[on[0] - 1], s.theta2[on[0] - 1])
                   if len(on) and on[0] > 0 else math.nan)
            scale = {'theta1': noise / 20, 'theta2': noise / 20, 'k2': noise / 200}
            noisy = replace(s, **{k: getattr(s, k) + rng.normal(0.0, v, len(s))
                                  for k, v in scale.items()})
            out.append((f'{name}_{dk:+.3f}_{dth:+.2f}', moved, replace(run, samples=noisy),
                        gap))
    return out


def _separation(items: list[Any]) -> float:
    """Return the 2F-85's contact separation (m): the median pad gap of the training losses.

    MuJoCo's soft contact presses the pad in by that much where the driver reaches its
    limit; a contact lost there is gone once the peel has opened the gap by as much.
    0 when no training run was lost there.
    """
    gaps = [-item[3] for item in items if _truth(item)[0] == 'DISTAL_CONTACT_LOST'
            and math.isfinite(item[3])]
    return float(np.median(gaps)) if gaps else 0.0


def _truth(item: Any) -> tuple[str | None, float | None]:
    """Return MuJoCo's outcome and loss time of a run (a paper finger's or a gripper's)."""
    from grasp_state_monitor.sim.simulate import SimResult

    run = item[2]
    if isinstance(run, SimResult):
        return run.truth.outcome, run.truth.time_lost
    return run.outcome, run.time_lost


def evaluate(finger: str, noise: float, root: Path) -> tuple[Any, float, list[Timed]]:
    """Calibrate ``finger`` on its training bags and time its test bags (module docstring)."""
    from grasp_state_monitor.bags import write_bag
    from grasp_state_monitor.bags.writer import EPOCH_NS
    from grasp_state_monitor.replay.bag_replay import (
        build_supervisor,
        load_config,
        replay_bag,
        topic_map,
    )
    from grasp_state_monitor.supervision.calibration import calibrate, observed_slides

    runs = _gripper_runs(noise) if finger == '2f85' else _paper_runs(finger, noise)
    config_path = _config(finger, root)
    config = load_config(config_path)
    topics = topic_map(config)
    sup = build_supervisor(config, topics)
    name = config.fingers[0]
    model = sup.fingers[name].model
    rest = config.monitor.monitor.rest_travel
    bags = []
    for k, item in enumerate(runs):
        bag = root / finger / item[0]
        write_bag(item[2].samples, bag)
        bags.append((bag, item, k % 2 == 0))
    slides = []
    for bag, _, train in bags:
        if train:
            result = replay_bag(bag, config, topics, supervisor=sup, keep_reports=True)
            mine = [r for r in result.reports or [] if r.finger == name]
            slides += observed_slides(mine, result.grasps, model.finger.l2, rest, bag.name)
    cal = calibrate(name, model.planar or model.finger, model.shape, slides, rest)
    quasi = calibrate(name, model.planar or model.finger, model.shape, slides, rest,
                      inertia=False)
    separation = _separation([item for _, item, train in bags if train]) if (
        finger == '2f85') else 0.0
    peel = {f'{name}.motion.contact_separation': separation}
    motion, quasi_motion = ({f'{name}.motion.joint_damping': c.damping.joint,
                             f'{name}.motion.actuator_damping': c.damping.actuator,
                             f'{name}.motion.joint_inertia': c.inertia.joint,
                             f'{name}.motion.actuator_inertia': c.inertia.actuator}
                            for c in (cal, quasi))
    runs_of = [(c, build_supervisor(c, topics, {name: model})) for c in (
        load_config(config_path, {**motion, **peel}), load_config(config_path, motion),
        load_config(config_path, {**quasi_motion, **peel}))] + [(config, sup)]
    rows = []
    for bag, item, train in bags:
        if train:
            continue
        outcome, lost = _truth(item)
        s = item[2].samples
        t_end = _event_time(outcome, lost, s.theta1, s.t, rest)
        if t_end is None:
            continue
        timed, rigid, still, plain = (replay_bag(bag, c, topics, supervisor=u,
                                                 keep_reports=True).reports or []
                                      for c, u in runs_of)
        row = _timed(item[0], str(outcome), t_end + EPOCH_NS * 1e-9, timed, rigid, still, plain)
        if row is not None:
            rows.append(row)
    return cal, separation, rows


def _warned(reports: list[Any], t_end: float) -> list[Any]:
    return [r for r in reports if r.distal_contact and r.level.name in ('WARN', 'ERROR')
            and r.now_s < t_end]


def _timed(name: str, outcome: str, t_end: float, timed: list[Any], rigid: list[Any],
           still: list[Any], plain: list[Any]) -> Timed | None:
    """Return the errors of one test bag (None if it was never warned before its end).

    ``timed``, ``rigid``, ``still`` and ``plain`` are the reports of the calibrated monitor,
    of the same without the peel (contact separation 0), of the quasi-static fit (no
    inertia) and of the uncalibrated one.
    """
    warned, bare, unpeeled = _warned(timed, t_end), _warned(plain, t_end), _warned(rigid, t_end)
    quasi = _warned(still, t_end)
    if (not warned or not bare or not unpeeled or not quasi
            or t_end - warned[0].now_s < WORST_FROM_S):
        return None
    first = warned[0]
    left = t_end - first.now_s
    errors, quasi_errors = ([r.time_to_event / (t_end - r.now_s) - 1.0 for r in reports
                             if t_end - r.now_s >= WORST_FROM_S] for reports in (warned, quasi))
    rate = abs(bare[0].theta1_rate)
    observed = bare[0].travel / rate / left - 1.0 if rate > 0.0 else math.inf
    known = next((r for r in bare if math.isfinite(r.time_to_event)), None)
    unc, after = ((known.time_to_event / (t_end - known.now_s) - 1.0,
                   known.now_s - bare[0].now_s) if known is not None and
                  t_end - known.now_s > 0.0 else (math.nan, math.nan))
    rigid_error = unpeeled[0].time_to_event / (t_end - unpeeled[0].now_s) - 1.0
    quasi_error = quasi[0].time_to_event / (t_end - quasi[0].now_s) - 1.0
    return Timed(name, outcome, left, first.time_to_event / left - 1.0, rigid_error, quasi_error,
                 max(abs(e) for e in quasi_errors) if quasi_errors else math.nan,
                 max(abs(e) for e in errors) if errors else math.nan, observed, unc, after)


def _pct(x: float) -> str:
    if math.isfinite(x):
        return f'{100 * x:+8.1f}%'
    return '     inf' if x == math.inf else '   never'


def table(finger: str, cal: Any, separation: float, rows: list[Timed]) -> str:
    """Return the rows of one finger and their medians and worst, as text."""
    s = cal.summary()
    out = [f'{finger}: fitted joint {s["joint_damping"]:.4g}, input {s["actuator_damping"]:.4g} '
           f'N m s/rad, inertia joint {s["joint_inertia"]:.3g}, input '
           f'{s["actuator_inertia"]:.3g} kg m^2 on {s["slides"]} training slides (residual '
           f'{1e3 * s["residual_s"]:.2f} ms, quasi-static '
           f'{1e3 * s["quasi_static_residual_s"]:.2f} ms), contact separation '
           f"{1e6 * separation:.1f} um; {len(rows)} test bags; the fit's own held-out times "
           f'(no peel): {_held_out(s)}',
           f'  {"bag":36s} {"outcome":20s} {"left s":>7s} {"calib.":>9s} {"no peel":>9s} '
           f'{"quasi-st":>9s} {"worst":>9s} {"obs.rate":>9s} {"uncal.":>9s} {"after s":>7s}']
    for r in rows:
        out.append(f'  {r.name:36s} {r.outcome:20s} {r.duration:7.3f} {_pct(r.calibrated)} '
                   f'{_pct(r.no_peel)} {_pct(r.quasi_static)} {_pct(r.worst)} '
                   f'{_pct(r.observed_rate)} '
                   f'{_pct(r.uncalibrated)} {r.known_after:7.3f}')
    for label, values in (('calibrated at the first warning', [r.calibrated for r in rows]),
                          ('the same without the peel', [r.no_peel for r in rows]),
                          ('quasi-static fit (no inertia)', [r.quasi_static for r in rows]),
                          ('calibrated, worst from the first warning', [r.worst for r in rows]),
                          ('quasi-static fit, worst from the first warning',
                           [r.quasi_worst for r in rows]),
                          ('observed rate at the first warning', [r.observed_rate for r in rows]),
                          ('uncalibrated at its first known time',
                           [r.uncalibrated for r in rows])):
        out.append(f'  {label:44s} {summary_text(values)}')
    return '\n'.join(out)


def _held_out(s: dict[str, Any]) -> str:
    """Return the held-out errors of a calibration's summary, as text."""
    if not s['held_out']:
        return 'none'
    return (f"median {100 * s['median_error']:+.1f} %, worst {100 * s['worst_error']:+.1f} % "
            f"({s['held_out']} slides)")


def summary_text(values: list[float]) -> str:
    """Return 'median x %, worst y %' of relative errors (non-finite counted apart)."""
    finite = np.array([v for v in values if math.isfinite(v)])
    other = len(values) - len(finite)
    if not len(finite):
        return f'none finite ({other})'
    worst = finite[np.argmax(np.abs(finite))]
    text = f'median {100 * np.median(finite):+.1f} %, worst {100 * worst:+.1f} %'
    return text + (f' ({other} not finite)' if other else '')


def main(argv: list[str] | None = None) -> int:
    """Print the tables (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--noise', type=float, default=0.002,
                        help='joint angle noise (rad; contacts noise x l1; 2F-85: a 20th)')
    parser.add_argument('--fingers', default='set2,set1,soft_gripper,2f85')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for finger in args.fingers.split(','):
            cal, separation, rows = evaluate(finger, args.noise, Path(tmp))
            print(table(finger, cal, separation, rows))
            print()
    return 0


if __name__ == '__main__':
    sys.exit(main())
