"""The pad's force where the two fingers' pads meet: one contact, or the object and the other pad.

``python bench/tsf85_pads_statics.py [--seed S]``: the grasps of the TSF-85 catalogue
(:func:`grasp_state_monitor.validation.tsf85.catalogue`, 80 over the workspace and 16 near
full closure; ``--seed S`` draws a held-out one as ``bench/tsf85_agreement.py`` does) are
simulated, and for each grasp where the two pads touch while the object is on the pad, at
the last such sample (the rest, or the last before a loss), MuJoCo's forces are put next to
the two balances of :mod:`grasp_state_monitor.validation.pads_balance` (the finger of
``config/robotiq_2f85.yaml`` on MuJoCo's joint angles, contact and Ta):

* ``one``: the monitor's one-contact statics;
* ``f2`` and ``w``: the object and the other pad, a frictionless wall at this pad's tip.

Printed per grasp: MuJoCo's force on the pad from the object (``F``) and from the other pad
(``pads``), ``one``, ``f2``, ``w``, the two-contact sum over MuJoCo's (forces in N), and
the gap (mm) of the pad's end nearest the mirror plane: where the monitor's mirror image of
this finger puts the other pad. A study of docs/robotiq_2f85_tsf85_agreement.md, not a
benchmark.
"""

from __future__ import annotations

import argparse

from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.validation.pads_balance import balance, last_both
from grasp_state_monitor.validation.tsf85 import catalogue

CONFIG = 'config/robotiq_2f85.yaml'


def main() -> None:
    """Print the balances of the catalogue's grasps where the pads meet on an object."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=7,
                        help='seed of the catalogue (7: the documented one)')
    args = parser.parse_args()
    settings = config_from_files([CONFIG]).monitor.fingers[0]
    planar, touch = settings.planar, settings.pads_touch
    assert planar is not None and touch is not None
    print(f"{'i':>3} {'outcome':<25}{'t s':>6}{'k2 mm':>7}{'F':>7}{'pads':>7}{'one':>8}"
          f"{'f2':>7}{'w':>7}{'sum/MuJoCo':>11}{'gap mm':>8}")
    for i, start in enumerate(catalogue(80, args.seed, near_closure=16)):
        run = run_sensed_grasp(start, seed=i)
        j = last_both(run)
        if j is None:
            continue
        b = balance(planar, touch.plane, run, j)
        ratio = (b.object_force + b.pads_force) / (b.mujoco_object + b.mujoco_pads)
        print(f'{i:>3} {run.outcome:<25}{b.t:6.2f}{1e3 * b.k2:7.1f}{b.mujoco_object:7.1f}'
              f'{b.mujoco_pads:7.1f}{b.one_contact:8.1f}{b.object_force:7.1f}'
              f'{b.pads_force:7.1f}{ratio:11.2f}{1e3 * b.gap:8.2f}', flush=True)


if __name__ == '__main__':
    main()
