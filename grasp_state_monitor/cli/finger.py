r"""``grasp-state-finger``: write a finger parameter file from a MuJoCo model's kinematics.

Example (the Menagerie Robotiq 2F-85, right finger)::

    grasp-state-finger --mjcf robotiq_2f85/2f85.xml --proximal right_spring_link_joint \
        --distal right_follower_joint --actuator right_driver_joint --finger right \
        --out robotiq_2f85.yaml

The finger must be planar (every joint of the chain turns about one axis) with one actuated
input that drives the distal phalanx through a coupler closed by an ``<equality connect>``;
positive angles of the proximal joint must close the finger. The geometry, springs, limits,
pads and actuator range are derived at the model's qpos0 as
:mod:`grasp_state_monitor.sim.mjcf_finger` documents; the file's ``model`` section is the
planar finger mapping of :class:`grasp_state_monitor.core.model.planar.PlanarFinger`, validated
before it is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any

__all__ = ['build_parser', 'main', 'parameter_document']

#: Significant digits of the numbers written (the rounding moves an angle by about 1e-9 rad).
DIGITS = 10


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-finger``."""
    parser = argparse.ArgumentParser(
        prog='grasp-state-finger',
        description='Write a grasp_state_monitor parameter file for one planar underactuated '
                    "finger of a MuJoCo model (MJCF), from MuJoCo's kinematics.")
    parser.add_argument('--mjcf', type=Path, required=True, metavar='FILE',
                        help='MJCF model file (meshes are found relative to it)')
    parser.add_argument('--proximal', required=True, metavar='JOINT',
                        help='hinge of the proximal phalanx (theta1)')
    parser.add_argument('--distal', required=True, metavar='JOINT',
                        help='hinge of the distal phalanx (theta2)')
    parser.add_argument('--actuator', required=True, metavar='JOINT',
                        help='actuated input hinge; its effort is the live Ta')
    parser.add_argument('--finger', default='finger', metavar='NAME',
                        help='finger name in the file (default: finger)')
    parser.add_argument('--out', type=Path, required=True, metavar='FILE',
                        help='parameter file to write (YAML)')
    return parser


def _rounded(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, float):
        return float(f'{value:.{DIGITS}g}')
    return value


def parameter_document(model_path: Path, proximal: str, distal: str, actuator: str,
                       finger: str = 'finger') -> dict[str, Any]:
    """Return the parameter document (``grasp_state_monitor: ros__parameters: ...``).

    Raises:
        ModelFingerError: if the model holds no such finger (the message says why).
        FingerConfigError: if the derived description breaks a rule of the planar finger.
    """
    from grasp_state_monitor.core.model.planar import PlanarFinger
    from grasp_state_monitor.sim.mjcf_finger import finger_mapping, load_model, planar_chain
    import mujoco

    model = load_model(model_path)
    chain = planar_chain(model, proximal, distal, actuator)
    mapping = _rounded(finger_mapping(chain))
    PlanarFinger.from_mapping(mapping)

    def body(joint: int) -> str:
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.jnt_bodyid[joint])

    section = {
        'model': mapping,
        'contact': {'shape': 'point', 'radius': 0.0, 'length': 0.0},
        'joints': {'proximal': proximal, 'distal': distal, 'actuator': actuator},
        'frames': {'proximal': body(chain.proximal), 'distal': body(chain.distal)},
    }
    return {'grasp_state_monitor': {'ros__parameters': {'fingers': [finger], finger: section}}}


def main(args: list[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 unsupported model, 2 usage)."""
    parser = build_parser()
    opts = parser.parse_args(args)
    from grasp_state_monitor.cli.out_path import out_file_problem
    from grasp_state_monitor.errors import FingerConfigError
    from grasp_state_monitor.sim.mjcf_finger import ModelFingerError
    from grasp_state_monitor.supervision.parameters import finger_name_problem
    import yaml

    refused = finger_name_problem(opts.finger)
    refused = f'--finger: {refused}' if refused else None
    unusable = out_file_problem(str(opts.out), [str(opts.mjcf)])
    if refused or unusable:
        parser.error(refused or f'--out: {unusable}')

    try:
        document = parameter_document(opts.mjcf, opts.proximal, opts.distal, opts.actuator,
                                      opts.finger)
    except (ModelFingerError, FingerConfigError) as exc:
        said = str(exc)   # a message that already names the file is not prefixed again
        where = '' if said.startswith(f'{opts.mjcf}:') else f'{opts.mjcf}: '
        print(f'grasp-state-finger: {where}{said}', file=sys.stderr)
        return 1
    header = (f'# Finger {opts.finger!r} of {opts.mjcf.name}, written by grasp-state-finger '
              "from MuJoCo's kinematics at qpos0\n# (derivation: "
              'grasp_state_monitor.sim.mjcf_finger). Lengths m, angles rad, torques N m.\n')
    try:
        opts.out.write_text(header + yaml.safe_dump(document, sort_keys=False),
                            encoding='utf-8')
    except OSError as exc:
        print(f'grasp-state-finger: cannot write {opts.out}: {exc}', file=sys.stderr)
        return 1
    print(f'wrote {opts.out}')
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
