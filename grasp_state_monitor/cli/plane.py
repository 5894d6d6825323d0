r"""``grasp-state-plane``: compute a finger's grasp-state plane and export it.

Reads a finger from a ROS 2 parameter file with the node's reader
(:func:`~grasp_state_monitor.supervision.parameters.config_from_files`), computes (or loads
from the cache) its plane (:class:`~grasp_state_monitor.core.plane.plane.GraspPlane`) and
writes it as CSV (one row per grid state), as a figure (PNG) or as a JSON summary on stdout;
without an output option it prints a short table::

    grasp-state-plane --config config/set2.yaml --json
    grasp-state-plane --config config/set1.yaml --theta2-min -1.2 --theta2-max 3 --png set1.png
    grasp-state-plane --config config/example_finger.yaml --contact line --length 0.01 \\
        --csv plane.csv
    grasp-state-plane --config config/robotiq_2f85.yaml --theta1 0.3 --png slice.png

A planar finger's plane depends on theta1: the command computes the slice at ``--theta1``
(rad), by default the middle of the proximal joint range
(:func:`~grasp_state_monitor.core.plane.slices.reference_theta1`), with
:func:`~grasp_state_monitor.core.plane.slices.slice_plane` (not cached).

Units: lengths in the finger's unit (m for a real finger), angles in radians, torques in
N m, forces in N. Bad input is reported on stderr with exit code 2, naming the option (or
the file and the parameter); the grid is bounded by the node's ``plane.*_steps`` limits, so
that a run needs at most about 0.6 GB.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import csv
import json
import math
import sys
import time
from typing import Any

from grasp_state_monitor.core.model import statics
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.core.plane.slices import reference_theta1, slice_plane
from grasp_state_monitor.errors import FingerConfigError, GraspStateError
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import FingerSettings
import numpy as np
from numpy.typing import NDArray

__all__ = ['CSV_HEADER', 'build_parser', 'main', 'planar_angles', 'plane_summary',
           'write_csv']

PROG = 'grasp-state-plane'
CSV_HEADER = ('k2_over_l2', 'theta2_rad', 'f1', 'f2', 'outcome')


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-plane``."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description='Compute the grasp-state plane of a two-phalanx underactuated finger '
                    "(Birglen & Gosselin 2006) and export it. Lengths in the finger's unit "
                    '(m), angles in rad, torques in N m.')
    p.add_argument('--config', required=True, metavar='FILE',
                   help='ROS 2 parameter YAML file describing the finger (config/*.yaml)')
    p.add_argument('--finger', metavar='NAME',
                   help='finger of the file (default: the first of its "fingers" list)')
    g = p.add_argument_group("contact shape (default: the config file's)")
    g.add_argument('--contact', choices=('point', 'circle', 'line'),
                   help='local object shape at the distal contact')
    g.add_argument('--radius', type=float, metavar='R', help='circle radius Rc (m)')
    g.add_argument('--length', type=float, metavar='L', help='line length L (m)')
    g = p.add_argument_group('finger overrides')
    g.add_argument('--theta2-min', type=float, metavar='A', help='lower distal joint limit (rad)')
    g.add_argument('--theta2-max', type=float, metavar='B', help='upper distal joint limit (rad)')
    g.add_argument('--torque', type=float, metavar='TA', help='actuation torque Ta (N m)')
    g.add_argument('--k1', type=float, metavar='K1',
                   help='proximal contact location for the f1 values (m; default l1/2; '
                        "the paper's fingers only)")
    g.add_argument('--theta1', type=float, metavar='RAD',
                   help='planar finger: the theta1 slice (rad; default the middle of the '
                        'proximal joint range)')
    g = p.add_argument_group('grid')
    top = parameters.PLANE_STEPS_MAX
    g.add_argument('--k2-steps', type=int, default=400, metavar='N',
                   help=f'grid cells along k2/l2, 2..{top} (default 400)')
    g.add_argument('--theta2-steps', type=int, default=400, metavar='M',
                   help=f'grid cells along theta2, 2..{top} (default 400)')
    g = p.add_argument_group('output (default: a short summary table)')
    g.add_argument('--csv', metavar='FILE',
                   help='write one row per grid state: ' + ','.join(CSV_HEADER))
    g.add_argument('--png', metavar='FILE', help='write the figure of the plane')
    g.add_argument('--json', action='store_true', help='print a JSON summary on stdout')
    cache = p.add_mutually_exclusive_group()
    cache.add_argument('--cache-dir', metavar='DIR',
                       help='plane cache directory (default $GRASP_STATE_CACHE or '
                            '~/.cache/grasp_state_monitor)')
    cache.add_argument('--no-cache', action='store_true',
                       help='always compute, never read or write the cache')
    return p


def _check_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Cross-option rules argparse cannot express (exits with code 2 through parser.error)."""
    if args.contact == 'circle' and args.radius is None:
        parser.error('--contact circle requires --radius R (m)')
    if args.contact == 'line' and args.length is None:
        parser.error('--contact line requires --length L (m)')
    if args.radius is not None and args.contact != 'circle':
        parser.error('--radius applies only to --contact circle')
    if args.length is not None and args.contact != 'line':
        parser.error('--length applies only to --contact line')


class _OptionError(GraspStateError, ValueError):
    """A command-line value breaks a rule; the message names the option."""


def _settings(args: argparse.Namespace) -> FingerSettings:
    """Return the finger of the file that ``--finger`` names (the first if not given)."""
    config = parameters.config_from_files([args.config])
    if args.finger is None:
        return config.monitor.fingers[0]
    for settings in config.monitor.fingers:
        if settings.name == args.finger:
            return settings
    raise _OptionError(f'--finger: unknown finger {args.finger!r} '
                       f"(the file declares: {', '.join(config.fingers)})")


def _check_grid(args: argparse.Namespace) -> None:
    for option, name in (('--k2-steps', 'plane.k2_steps'),
                         ('--theta2-steps', 'plane.theta2_steps')):
        spec = next(s for s in parameters.node_specs() if s.name == name)
        try:
            parameters.check_value(spec, getattr(args, option[2:].replace('-', '_')))
        except parameters.ParameterError as exc:
            raise _OptionError(f'{option}: {exc.rule}') from None


def _with_limits(finger: Finger, args: argparse.Namespace) -> Finger:
    if args.theta2_min is None and args.theta2_max is None:
        return finger
    lo = finger.theta2_min if args.theta2_min is None else args.theta2_min
    hi = finger.theta2_max if args.theta2_max is None else args.theta2_max
    try:
        return finger.with_joint_limits(lo, hi)
    except FingerConfigError as exc:
        raise _OptionError(f'--theta2-min/--theta2-max: {exc}') from None


def _with_torque(finger: Finger, torque: float | None) -> Finger:
    if torque is None:
        return finger
    top = parameters.TORQUE_MAX
    if not (math.isfinite(torque) and 0.0 < torque <= top):
        raise _OptionError(f'--torque: must be a finite number > 0 and <= {top:g} N m '
                           f'(got {torque:g})')
    return finger.with_torque(torque)


def _shape(args: argparse.Namespace, settings: FingerSettings, finger: Finger) -> ContactShape:
    if args.contact is None:
        return settings.shape
    option = {'circle': '--radius', 'line': '--length'}.get(args.contact, '--contact')
    try:
        shape = ContactShape.from_mapping(
            {'shape': args.contact, 'radius': args.radius or 0.0, 'length': args.length or 0.0})
        shape.check_size(finger.l2)
    except FingerConfigError as exc:
        raise _OptionError(f'{option}: {exc}') from None
    return shape


def _planar(args: argparse.Namespace, planar: PlanarFinger) -> tuple[PlanarFinger, float]:
    """Return the planar finger with the overrides applied and the slice's theta1 (rad)."""
    if args.k1 is not None:
        raise _OptionError("--k1: applies only to the paper's fingers (a planar finger's f1 "
                           'is given at l1/2)')
    if args.contact == 'line':
        raise _OptionError("--contact: a planar finger takes 'point' or 'circle' (got 'line')")
    mapping = planar.to_mapping()
    for key in ('theta2_min', 'theta2_max'):
        if getattr(args, key) is not None:
            mapping[key] = getattr(args, key)
    if args.torque is not None:
        _with_torque(Finger.from_mapping({'l1': 1, 'l2': 1, 'transmission': {
            'type': 'tendon', 'r1': 1, 'r2': 1}}), args.torque)  # the same rule
        mapping['actuator']['torque'] = args.torque
        act = mapping['actuator']
        act['torque_min'] = min(act['torque_min'], args.torque)
        act['torque_max'] = max(act['torque_max'], args.torque)
    try:
        planar = PlanarFinger.from_mapping(mapping)
    except FingerConfigError as exc:
        raise _OptionError(f'--theta2-min/--theta2-max: {exc}') from None
    theta1 = reference_theta1(planar) if args.theta1 is None else args.theta1
    if not planar.theta1_min <= theta1 <= planar.theta1_max:
        raise _OptionError(f'--theta1: must lie in the proximal joint range '
                           f'[{planar.theta1_min:.4g}, {planar.theta1_max:.4g}] rad '
                           f'(got {theta1:g})')
    return planar, theta1


def _finger_and_shape(args: argparse.Namespace) -> tuple[str, Finger, ContactShape]:
    _check_grid(args)
    settings = _settings(args)
    if settings.planar is None and args.theta1 is not None:
        raise _OptionError('--theta1: applies only to a planar finger (transmission crank '
                           'or gradient_table)')
    finger = _with_torque(_with_limits(settings.finger, args), args.torque)
    if args.k1 is not None and not 0.0 < args.k1 <= finger.l1:
        raise _OptionError(f'--k1: k1 = {args.k1:g} must lie on the proximal phalanx '
                           f'(0, {finger.l1:g}]')
    return settings.name, finger, _shape(args, settings, finger)


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _roots(theta: NDArray[np.float64], values: NDArray[np.float64]) -> list[float]:
    """Angles (rad) where ``values`` changes sign between samples, linearly interpolated."""
    v0, v1 = values[:-1], values[1:]
    with np.errstate(invalid='ignore'):
        idx = np.nonzero(np.isfinite(v0) & np.isfinite(v1) & (v0 * v1 < 0.0))[0]
    return [float(theta[i] - v0[i] * (theta[i + 1] - theta[i]) / (v1[i] - v0[i]))
            for i in idx]


def planar_angles(planar: PlanarFinger, theta1: float,
                  torque: float) -> tuple[list[float], list[float]]:
    """Return a planar finger's f2 = 0 angles over [-pi, pi] and its degeneracy angles.

    At the slice theta1 (rad) and Ta (N m): f2 = tau2 / J22 vanishes with tau2 (the
    generalised paper eq. 1-2, hyperflexion/hyperextension), and the equilibrium locus has
    no solution where tau1 = tau2 (the generalised eq. 15); the degeneracy angles are given
    in the distal joint range. Both where the chain assembles.
    """
    theta = np.linspace(-math.pi, math.pi, 7201)
    tau2 = np.asarray(planar.joint_torques(np.full_like(theta, theta1), theta, torque)[1],
                      dtype=float)
    inside = theta[(theta >= planar.theta2_min) & (theta <= planar.theta2_max)]
    t1, t2 = (np.asarray(t, dtype=float) for t in
              planar.joint_torques(np.full_like(inside, theta1), inside, torque))
    return _roots(theta, tau2), _roots(inside, t1 - t2)


def plane_summary(plane: GraspPlane, config: str, finger_name: str,
                  compute_time_s: float, planar: PlanarFinger | None = None,
                  theta1: float | None = None) -> dict[str, Any]:
    """JSON-ready summary of a plane (angles in rad, e/l2 unitless, time in s).

    Keys: ``config``, ``finger``, ``contact``, ``grid``, ``fractions`` (every outcome),
    ``positive_fraction`` (f1 > 0 and f2 > 0), ``hyperflexion_hyperextension_angles_rad``
    (f2 = 0 over [-pi, pi]), ``in_joint_range`` (those of them inside the joint range),
    ``degeneracy_angles_rad`` (eq. 15, in the joint range), ``equilibrium_max_over_l2``
    (largest e/l2 over the joint range, None if the locus is nowhere defined),
    ``paradox_points`` ([k2/l2, theta2] pairs) and ``compute_time_s``. For a planar finger
    (``planar``, slice ``theta1`` rad) the angles are :func:`planar_angles` and the grid
    holds ``theta1_rad``; no paradox points are given.
    """
    finger = plane.finger
    lo, hi = finger.theta2_min, finger.theta2_max
    if planar is not None and theta1 is not None:
        loss, degenerate = planar_angles(planar, theta1, plane.torque)
    else:
        loss = [float(a) for a in statics.distal_loss_angles(finger, plane.torque)]
        degenerate = [float(a) for a in statics.degeneracy_angles(finger, plane.torque)]
    e = np.asarray(plane.equilibrium, dtype=float)
    e = e[np.isfinite(e)]
    return {
        'config': config,
        'finger': finger_name,
        'contact': plane.shape.to_mapping(),
        'grid': {
            'k2_steps': int(plane.k2_over_l2.size),
            'theta2_steps': int(plane.theta2.size),
            'theta2_min_rad': lo,
            'theta2_max_rad': hi,
            'k1': plane.k1,
            'torque': plane.torque,
            **({'theta1_rad': theta1} if planar is not None else {}),
        },
        'fractions': plane.fractions(),
        'positive_fraction': plane.positive_fraction(),
        'hyperflexion_hyperextension_angles_rad': [float(a) for a in loss],
        'in_joint_range': [float(a) for a in loss if lo <= a <= hi],
        'degeneracy_angles_rad': [float(a) for a in degenerate],
        'equilibrium_max_over_l2': float(e.max()) if e.size else None,
        'paradox_points': [[float(u), float(t)] for u, t in plane.paradox.reshape(-1, 2)],
        'compute_time_s': compute_time_s,
    }


def write_csv(plane: GraspPlane, path: str) -> int:
    """Write one row per grid state (header :data:`CSV_HEADER`); return the row count.

    Floats are written at full (repr) precision; f1 is given at the plane's k1.
    """
    rows = 0
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_HEADER)
        for row in plane.rows():
            writer.writerow(row)
            rows += 1
    return rows


#: Angles listed one by one in the printed summary; more are summed up (count and span).
LISTED_ANGLES = 8


def _angles(values: list[float]) -> str:
    """Return angles (rad) in words, or their count and span when there are many.

    >>> _angles([0.5])
    '0.5000 rad (28.6 deg)'
    >>> _angles([0.001 * i for i in range(1, 1001)])
    '1000 angles from 0.0010 to 1.0000 rad (0.1 to 57.3 deg)'
    """
    if not values:
        return 'none'
    if len(values) > LISTED_ANGLES:
        lo, hi = min(values), max(values)
        return (f'{len(values)} angles from {lo:.4f} to {hi:.4f} rad '
                f'({math.degrees(lo):.1f} to {math.degrees(hi):.1f} deg)')
    rad = ', '.join(f'{a:.4f}' for a in values)
    deg = ', '.join(f'{math.degrees(a):.1f}' for a in values)
    return f'{rad} rad ({deg} deg)'


def _print_table(summary: dict[str, Any], description: str) -> None:
    grid = summary['grid']
    print(f"grasp-state plane of finger '{summary['finger']}' ({summary['config']})")
    print(f'  {description}')
    print(f"  grid {grid['k2_steps']} x {grid['theta2_steps']} (k2/l2 x theta2), theta2 in "
          f"[{grid['theta2_min_rad']:.4g}, {grid['theta2_max_rad']:.4g}] rad, "
          f"{summary['compute_time_s']:.3f} s")
    print(f"  {'outcome':<22} fraction")
    for name, share in summary['fractions'].items():
        if share > 0.0:
            print(f'  {name:<22} {share:8.2%}')
    print(f"  f1 > 0 and f2 > 0 (two contacts, k1 = {grid['k1']:.4g}): "
          f"{summary['positive_fraction']:.2%}")
    print('  hyperflexion/hyperextension (f2 = 0): '
          + _angles(summary['hyperflexion_hyperextension_angles_rad'])
          + '; in the joint range: ' + _angles(summary['in_joint_range']))
    print('  spring degeneracy in the joint range: ' + _angles(summary['degeneracy_angles_rad']))
    emax = summary['equilibrium_max_over_l2']
    print('  largest equilibrium e/l2: ' + ('undefined' if emax is None else f'{emax:.4g}'))
    points = summary['paradox_points']
    print('  paradox points (k2/l2, theta2 rad): '
          + (', '.join(f'({u:.3f}, {t:.3f})' for u, t in points) if points else 'none'))


def _json_ready(value: Any) -> Any:
    if isinstance(value, float):
        return _finite(value)
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_ready(v) for v in value]
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``grasp-state-plane``; return the exit code (0 ok, 2 bad input or unwritable file).

    Args:
        argv: Command-line arguments without the program name; ``sys.argv[1:]`` if None.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        _check_args(parser, args)
    except SystemExit as exc:  # argparse has printed its message on stderr
        return exc.code if isinstance(exc.code, int) else 2
    planar: PlanarFinger | None = None
    theta1: float | None = None
    try:
        name, finger, shape = _finger_and_shape(args)
        settings = _settings(args)
        start = time.perf_counter()
        if settings.planar is not None:
            planar, theta1 = _planar(args, settings.planar)
            plane = slice_plane(planar, shape, theta1, args.k2_steps, args.theta2_steps)
        elif args.no_cache:
            plane = GraspPlane.compute(finger, shape, args.k2_steps, args.theta2_steps, args.k1)
        else:
            plane = GraspPlane.load_or_compute(finger, shape, args.k2_steps, args.theta2_steps,
                                               args.k1, cache_dir=args.cache_dir)
        elapsed = time.perf_counter() - start
    except (FingerConfigError, ValueError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    summary = plane_summary(plane, args.config, name, elapsed, planar, theta1)
    target = None
    try:
        if args.csv:
            target = args.csv
            rows = write_csv(plane, args.csv)
            print(f'{PROG}: wrote {args.csv} ({rows} rows)', file=sys.stderr)
        if args.png:
            from grasp_state_monitor.viz.plotting import plot_plane_png

            target = args.png
            written = plot_plane_png(plane, args.png)
            print(f'{PROG}: wrote {written}', file=sys.stderr)
    except OSError as exc:
        print(f'{PROG}: error: cannot write {target}: {exc.strerror or exc}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(_json_ready(summary), indent=2, allow_nan=False))
    elif not (args.csv or args.png):
        from grasp_state_monitor.viz.plotting import finger_summary

        description = finger_summary(finger, shape)
        if theta1 is not None:
            description = f'planar finger, slice theta1 = {theta1:.4g} rad; ' + description
        _print_table(summary, description)
    return 0


if __name__ == '__main__':
    sys.exit(main())
