r"""``grasp-state-calibrate``: fit each finger's motion model to the slides of recorded bags.

Example::

    grasp-state-calibrate day1/*/ --config my_hand.yaml --out my_hand_calibrated.yaml

The bags are replayed through the monitor's supervisor (as ``grasp-state-replay`` does,
from ``--config``); every distal-only slide of every grasp, with its observed end (the loss
of a lost grasp, or when the finger came to rest), is fitted by
:mod:`~grasp_state_monitor.supervision.calibration`: the damping at the finger's joints and
at its input (``<finger>.motion.joint_damping``, ``<finger>.motion.actuator_damping``, N m
s/rad). ``--out`` receives the parameter file of ``--config`` (with the ``-p`` overrides)
with those two values set, for every finger that had slides: the node
(``--params-file``) and the replay (``--config``) start on it. It prints, per finger, the
fitted damping, the residual of the fit (s), the time-to-event error from the first report
of each slide fitted without it (held out: median and worst), and, for a finger with a
spring, the effort-to-torque scale that fits best and whether the data fix it (the node
does not apply a scale: it is reported for the torque map of the gripper's driver).

Exit status: 0, 1 when a bag could not be read or a finger had no slide (the others are
calibrated), 2 for bad options or configuration (also an ``--out`` that is a directory or
the ``--config`` file itself, and a bag given twice: its slides would be both fitted and held
out), 130 when interrupted (nothing written).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import math
import os
from pathlib import Path
import sys
from typing import Any

__all__ = ['build_parser', 'main']

PROG = 'grasp-state-calibrate'
#: A fit whose residual is this share of the median slide's duration or more is warned of.
RESIDUAL_WARN_SHARE = 0.05
#: A fit whose held-out slides' time to event is off by more than this (median) is warned of.
HELD_OUT_WARN_ERROR = 0.5


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-calibrate``."""
    p = argparse.ArgumentParser(
        prog=PROG, description="Fit the fingers' motion model (joint and actuator damping) "
                               'to the slides of recorded bags and write a parameter file.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 directories or ROS 1 files')
    p.add_argument('--config', required=True, metavar='FILE',
                   help="the node's ROS 2 parameter file (fingers, joints, topics)")
    p.add_argument('--out', required=True, metavar='FILE',
                   help='the parameter file to write (--config with the fitted damping)')
    p.add_argument('--topics-from', metavar='FILE', help='YAML file renaming topics')
    p.add_argument('-p', '--param', action='append', default=[], metavar='NAME=VALUE',
                   help='override a node parameter (YAML value)')
    p.add_argument('--no-inertia', action='store_true',
                   help='fit the quasi-static damping only (writes the inertias as 0)')
    return p


def _slides(opts: argparse.Namespace, params: dict[str, Any],
            topics_override: dict[str, Any]) -> tuple[Any, dict[str, list[Any]], list[str]]:
    """Replay the bags; return the configuration, each finger's slides and the errors."""
    from grasp_state_monitor.replay.bag_replay import (
        build_supervisor,
        load_config,
        replay_bag,
        topic_map,
    )
    from grasp_state_monitor.supervision.calibration import observed_slides

    config = load_config(opts.config, params)
    topics = topic_map(config, topics_override)
    supervisor = build_supervisor(config, topics)
    rest = config.monitor.monitor.rest_travel
    slides: dict[str, list[Any]] = {name: [] for name in supervisor.fingers}
    errors = []
    for bag in opts.bags:
        result = replay_bag(bag, config, topics, supervisor=supervisor, config_path=opts.config,
                            keep_reports=True)
        if result.error:
            errors.append(result.error)
        for name, finger in supervisor.fingers.items():
            mine = [r for r in result.reports or [] if r.finger == name]
            slides[name] += observed_slides(mine, [g for g in result.grasps if g.finger == name],
                                            finger.model.finger.l2, rest, os.fspath(bag))
    return (config, supervisor), slides, errors


def _write(opts: argparse.Namespace, params: dict[str, Any], fitted: dict[str, Any]) -> Path:
    """Write ``--config`` with the ``-p`` values and the fitted motion parameters written in.

    Into the last section of the file that applies to the node, as the design tool writes
    its best design: the file's other sections (another node's, a ``/**`` one) stay.
    """
    from grasp_state_monitor.design.outputs import best_document
    import yaml

    values = dict(params)
    lines = [f'# Written by {PROG} from {opts.config} and {len(opts.bags)} bag(s).']
    for name, cal in fitted.items():
        values[f'{name}.motion.joint_damping'] = float(cal.damping.joint)
        values[f'{name}.motion.actuator_damping'] = float(cal.damping.actuator)
        values[f'{name}.motion.joint_inertia'] = float(cal.inertia.joint)
        values[f'{name}.motion.actuator_inertia'] = float(cal.inertia.actuator)
        lines.append(f'# {_text(cal)}')
    out = Path(opts.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    body = yaml.safe_dump(best_document(opts.config, values), sort_keys=False)
    out.write_text('\n'.join(lines) + '\n' + body, encoding='utf-8')
    return out


def _unexplained(cal: Any) -> str:
    """Return a warning when the model does not explain the slides, '' when it does.

    The fit's residual is :data:`RESIDUAL_WARN_SHARE` of the median slide's duration or
    more, or the time to event of the held-out slides is off by more than
    :data:`HELD_OUT_WARN_ERROR` (median; infinite: an end the model never reaches): a bag of
    another finger, or another configuration.
    """
    why = ''
    durations = sorted(s.end_s - float(s.t[0]) for s in cal.slides if s.end_s is not None)
    median = float(durations[len(durations) // 2]) if durations else math.nan
    if median > 0.0 and cal.residual_s >= RESIDUAL_WARN_SHARE * median:
        why = (f'the residual ({cal.residual_s * 1e3:.3g} ms) is '
               f'{100 * cal.residual_s / median:.0f} % of a slide ({median:.3g} s)')
    error = cal.summary()['median_error']
    if not why and error is not None and not abs(error) <= HELD_OUT_WARN_ERROR:
        why = f"the held-out slides' time to event is off by {100 * error:+.0f} % (median)"
    return (f'finger {cal.finger}: {why}: the model does not explain these slides (a bag of '
            'another finger, or another configuration?)') if why else ''


def _count(n: int, noun: str) -> str:
    """Return ``n`` with ``noun``, plural unless one.

    >>> _count(1, 'slide'), _count(3, 'slide')
    ('1 slide', '3 slides')
    """
    return f'{n} {noun}' if n == 1 else f'{n} {noun}s'


def _text(cal: Any) -> str:
    """Say a finger's calibration in one line."""
    s = cal.summary()
    text = (f"finger {s['finger']}: joint_damping {s['joint_damping']:.4g}, actuator_damping "
            f"{s['actuator_damping']:.4g} N m s/rad from {_count(s['slides'], 'slide')}, residual "
            f"{s['residual_s'] * 1e3:.2f} ms")
    if cal.inertia.known:
        text += (f"; with inertia joint_inertia {s['joint_inertia']:.4g}, actuator_inertia "
                 f"{s['actuator_inertia']:.4g} kg m^2 (quasi-static residual "
                 f"{s['quasi_static_residual_s'] * 1e3:.2f} ms)")
    if not s['held_out']:
        text += '; no held-out check (it needs two slides or more)'
    else:
        text += (f"; time to event from the first report, held out ({s['held_out']} slides): "
                 f"median {100 * s['median_error']:+.1f} %, worst {100 * s['worst_error']:+.1f} %")
    if cal.torque_scale is not None:
        scale, fixed = cal.torque_scale
        text += (f'; effort-to-torque scale {scale:.3g}' if fixed
                 else '; the effort-to-torque scale is not fixed by these slides')
    return text


def _refused(opts: argparse.Namespace) -> str | None:
    """Return why the command cannot run as asked (``--out``, repeated bags), None if it can."""
    from grasp_state_monitor.cli.out_path import out_file_problem
    from grasp_state_monitor.cli.replay import _repeated

    unusable = out_file_problem(opts.out, [opts.config])
    if unusable:
        return f'--out: {unusable}'
    repeated = _repeated(opts.bags)
    if repeated:
        return (f'{repeated[0]} is given more than once: its slides would be fitted and held '
                'out at once')
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 a bag or finger failed, 2 usage)."""
    opts = build_parser().parse_args(argv)
    refused = _refused(opts)
    if refused:
        print(f'{PROG}: error: {refused}', file=sys.stderr)
        return 2
    try:
        return _fit_and_write(opts)
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted: nothing written (the fit takes the slides of every bag)',
              file=sys.stderr)
        return 130


def _fit_and_write(opts: argparse.Namespace) -> int:
    """Replay the bags, fit each finger, write the file; return the exit status."""
    from grasp_state_monitor.bags.reader import BagError
    from grasp_state_monitor.cli.replay import _parse_params, _read_topics
    from grasp_state_monitor.replay.bag_replay import ReplayError
    from grasp_state_monitor.supervision.calibration import calibrate

    try:
        params = _parse_params(opts.param)
        (config, supervisor), slides, errors = _slides(opts, params,
                                                       _read_topics(opts.topics_from))
    except (ValueError, ReplayError, BagError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    fitted = {}
    for name, found in slides.items():
        model = supervisor.fingers[name].model
        try:
            fitted[name] = calibrate(name, model.planar or model.finger, model.shape, found,
                                     config.monitor.monitor.rest_travel,
                                     supervisor.fingers[name].settings.contact_separation,
                                     inertia=not opts.no_inertia)
        except ValueError as exc:
            errors.append(str(exc))
            continue
        print(_text(fitted[name]), flush=True)
        unexplained = _unexplained(fitted[name])
        if unexplained:
            print(f'{PROG}: warning: {unexplained}', file=sys.stderr)
    for error in errors:
        print(f'{PROG}: error: {error}', file=sys.stderr)
    if fitted:
        try:
            print(f'{PROG}: wrote {_write(opts, params, fitted)}')
        except OSError as exc:
            print(f'{PROG}: error: cannot write {opts.out}: {exc.strerror or exc} (the fit '
                  'above is not saved)', file=sys.stderr)
            return 1
    return 1 if errors or not fitted else 0


if __name__ == '__main__':
    sys.exit(main())
