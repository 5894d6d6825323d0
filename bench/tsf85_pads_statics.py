"""The pad's force where the two fingers' pads meet: one contact, or the object and the other pad.

``python bench/tsf85_pads_statics.py [--seed S]``: the grasps of the TSF-85 catalogue
(:func:`grasp_state_monitor.validation.tsf85.catalogue`, 80 over the workspace and 16 near
full closure; ``--seed S`` draws a held-out one as ``bench/tsf85_agreement.py`` does) are
simulated. MuJoCo's forces are put next to the balances of
:mod:`grasp_state_monitor.validation.pads_balance` (the finger of
``config/robotiq_2f85.yaml`` on MuJoCo's joint angles, contact and Ta):

* ``one``: the monitor's one-contact statics;
* ``f2``, ``w``: the object and the other pad, a frictionless wall in the mirror plane at
  this pad's tip; ``gap``: where the monitor's mirror image of this finger puts the other
  pad (mm from this pad's tip, negative past it);
* ``f2'``, ``w'``, ``gap'``, ``along'``: the same with the other pad where MuJoCo has it,
  ``along'`` the place of this pad's end along the other pad (mm, the pad spans 7.0-44.5);
* ``f2"``, ``w"``, ``gap"``, ``along"``: the same with the other pad where the other
  finger's own observer puts it (its frames, IMU and the shared driver); ``p"``: the force
  (N) that the other pad's taxels measure within a row of ``along"``.

First table: the grasps where the object and the other pad both press the pad, at the last
such sample (the rest, or the last before a loss). Second: the rests (the last sample with
the object on the pad) where the pads do not touch in MuJoCo but one of the two models puts
the pad's end within ``touch_gap`` of the other pad. Forces in N. A study of
docs/robotiq_2f85_tsf85_agreement.md, not a benchmark.
"""

from __future__ import annotations

import argparse

from grasp_state_monitor.core.model.mirror import MirrorPlane
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedRun
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.validation.pads_balance import (
    balance,
    last_both,
    other_finger_estimates,
    PadsBalance,
)
from grasp_state_monitor.validation.tsf85 import catalogue
import numpy as np

CONFIG = 'config/robotiq_2f85.yaml'
HEAD = (f"{'i':>3} {'outcome':<25}{'F':>6}{'pads':>6}{'one':>7}{'f2':>7}{'w':>7}{'gap':>7}"
        f"{'f2_':>7}{'w_':>7}{'gap_':>7}{'along_':>7}"
        f"{'f2=':>7}{'w=':>7}{'gap=':>7}{'along=':>7}{'p=':>6}").replace('_', "'").replace(
            '=', '"')


def _line(i: int, outcome: str, b: PadsBalance) -> str:
    return (f'{i:>3} {outcome:<25}{b.mujoco_object:6.1f}{b.mujoco_pads:6.1f}'
            f'{b.one_contact:7.1f}{b.object_force:7.1f}{b.pads_force:7.1f}{1e3 * b.gap:7.2f}'
            f'{b.other_object_force:7.1f}{b.other_pads_force:7.1f}{1e3 * b.other_gap:7.2f}'
            f'{1e3 * b.other_along:7.1f}{b.estimated_object_force:7.1f}'
            f'{b.estimated_pads_force:7.1f}{1e3 * b.estimated_gap:7.2f}'
            f'{1e3 * b.estimated_along:7.1f}{b.estimated_pressure:6.1f}')


def _balance(planar: PlanarFinger, plane: MirrorPlane, run: SensedRun, j: int) -> PadsBalance:
    """Return the balances at sample ``j``, the other finger observed on its own records."""
    estimated = other_finger_estimates(run).get(round(float(run.t[j]), 9))
    return balance(planar, plane, run, j, estimated)


def main() -> None:
    """Print the balances of the catalogue's grasps where the pads meet, or may."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=7,
                        help='seed of the catalogue (7: the documented one)')
    args = parser.parse_args()
    settings = config_from_files([CONFIG]).monitor.fingers[0]
    planar, touch = settings.planar, settings.pads_touch
    assert planar is not None and touch is not None
    meet, apart = [], []
    for i, start in enumerate(catalogue(80, args.seed, near_closure=16)):
        run = run_sensed_grasp(start, seed=i)
        j = last_both(run)
        if j is not None:
            meet.append(_line(i, run.outcome, _balance(planar, touch.plane, run, j)))
            continue
        held = np.flatnonzero((run.force > 0.0) & np.isfinite(run.k2))
        if not held.size:
            continue
        b = balance(planar, touch.plane, run, int(held[-1]))
        if b.gap <= touch.gap or b.other_gap <= touch.gap:
            apart.append(_line(i, run.outcome, _balance(planar, touch.plane, run,
                                                        int(held[-1]))))
    for title, lines in (('the object and the other pad press the pad', meet),
                         ("the pads apart in MuJoCo, within touch_gap of a model's", apart)):
        print(f'{title} ({len(lines)} grasps):\n{HEAD}')
        print('\n'.join(lines))


if __name__ == '__main__':
    main()
