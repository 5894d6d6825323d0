"""The TSF-85 catalogue's loss near full closure: the other finger's pad, not the torque.

Grasp 88 of ``catalogue(80, near_closure=16)`` (docs/robotiq_2f85_tsf85_agreement.md): a fast
closing onto a 1 mm sphere met at 0.715 rad, the one MuJoCo loss of the catalogue.
"""

from grasp_state_monitor.sim.robotiq_servo import current_count
from grasp_state_monitor.validation.tsf85 import catalogue, compare, summarise
import numpy as np
import pytest


@pytest.fixture(scope='module')
def lost():
    start = catalogue(80, near_closure=16)[88]
    return compare(start, seed=88)


@pytest.mark.slow
def test_the_pads_meet_before_the_loss_while_the_servo_pushes_at_its_limit(lost) -> None:
    run = lost.run
    touching = np.flatnonzero(~np.isnan(run.k2))
    first, last = float(run.t[touching[0]]), float(run.t[touching[-1]])
    assert run.outcome == 'LOST' and run.loss_s is not None and not run.returns
    assert run.pads_meet_s is not None and run.pads_meet_s < first < last <= run.loss_s
    # gCU at the force limit from the contact to the loss: the torque did not fall.
    limit = current_count(run.start.torque)
    assert set(run.current[touching[0]:touching[-1] + 1].tolist()) == {limit}
    # The driver is short of its travel end (0.8 rad) when the contact goes.
    assert run.joints[touching[-1], 2] < 0.75
    # The other pad carries the load at the loss: its force above the object's.
    assert run.pads_force[touching[-1]] > run.force[touching[-1]]


@pytest.mark.slow
def test_the_summary_counts_the_grasps_where_the_pads_meet(lost) -> None:
    s = summarise([lost])
    assert (s['losses'], s['pads_meet'], s['pads_meet_losses'], s['warned_estimated']) == (
        1, 1, 1, 0)
    assert lost.told and not lost.held_at_end
