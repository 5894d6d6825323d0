"""Where the two fingers' pads meet: the object's and the other pad's forces against MuJoCo's.

Grasps 56, 81 and 89 of ``catalogue(80, near_closure=16)`` (docs/robotiq_2f85_tsf85_agreement.md,
"A second held-out catalogue"): frictionless rests on the equilibrium locus with the object
on the pad and the other finger's pad pressing on its tip. On MuJoCo's own joint angles,
contact and Ta, the two-contact balance
(:func:`~grasp_state_monitor.core.model.mirror.wall_balance`, the other pad at the tip) gives
MuJoCo's split; the one-contact statics gives a force 1.5-2.6 times too large.
"""

from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.validation.pads_balance import balance, last_both
from grasp_state_monitor.validation.tsf85 import catalogue
import pytest


@pytest.mark.slow
@pytest.mark.parametrize('i', [56, 81, 89])
def test_the_two_contact_balance_is_mujocos_split(i) -> None:
    start = catalogue(80, near_closure=16)[i]
    assert start.friction == 0.0
    run = run_sensed_grasp(start, seed=i)
    j = last_both(run)
    assert j is not None and run.outcome == 'STABLE_EQUILIBRIUM'
    settings = config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0]
    assert settings.planar is not None and settings.pads_touch is not None
    b = balance(settings.planar, settings.pads_touch.plane, run, j)
    assert b.mujoco_object > 10.0 and b.mujoco_pads > 3.0
    assert b.object_force == pytest.approx(b.mujoco_object, abs=0.3)
    assert b.pads_force == pytest.approx(b.mujoco_pads, abs=0.3)
    assert b.one_contact / b.mujoco_object > 1.4
    # the monitor's mirror plane puts the pad's tip within its touch_gap of the plane
    assert abs(b.gap) <= settings.pads_touch.gap
