"""Where the two fingers' pads meet: the object's and the other pad's forces against MuJoCo's.

Grasps of ``catalogue(80, near_closure=16)`` (docs/robotiq_2f85_tsf85_agreement.md, "A
second held-out catalogue"). 56, 81 and 89: frictionless rests on the equilibrium locus
with the object on the pad and the other finger's pad pressing on its tip; 80: the same at
the pad's tip. On MuJoCo's own joint angles, contact and Ta, the two-contact balance
(:func:`~grasp_state_monitor.core.model.mirror.wall_balance`) gives MuJoCo's split, with the
other pad at this pad's tip in the mirror plane, and also with it where MuJoCo has it
(:func:`~grasp_state_monitor.validation.pads_balance.other_pad_wall`); the one-contact
statics gives a force 1.5-2.6 times too large. 83 and 92 rest with the pads apart: the
other pad where MuJoCo has it tells them apart (beyond its tip; a balance that would pull).
"""

from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.validation.pads_balance import (
    balance,
    last_both,
    other_finger_estimates,
    PadsBalance,
    pressure_near,
)
from grasp_state_monitor.validation.tsf85 import catalogue
import numpy as np
import pytest

SETTINGS = config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0]


def _balance(i: int, both: bool) -> tuple[str, PadsBalance]:
    """Return MuJoCo's outcome and the balances of grasp i at its last sample of interest."""
    start = catalogue(80, near_closure=16)[i]
    run = run_sensed_grasp(start, seed=i)
    held = np.flatnonzero((run.force > 0.0) & np.isfinite(run.k2))
    j = last_both(run) if both else int(held[-1])
    assert j is not None
    assert SETTINGS.planar is not None and SETTINGS.pads_touch is not None
    return run.outcome, balance(SETTINGS.planar, SETTINGS.pads_touch.plane, run, j)


@pytest.mark.slow
@pytest.mark.parametrize('i', [56, 81, 89])
def test_the_two_contact_balance_is_mujocos_split(i) -> None:
    outcome, b = _balance(i, both=True)
    assert outcome == 'STABLE_EQUILIBRIUM'
    assert b.mujoco_object > 10.0 and b.mujoco_pads > 3.0
    for f2, w in ((b.object_force, b.pads_force), (b.other_object_force, b.other_pads_force)):
        assert f2 == pytest.approx(b.mujoco_object, abs=0.3)
        assert w == pytest.approx(b.mujoco_pads, abs=0.3)
    assert b.one_contact / b.mujoco_object > 1.4
    # the monitor's mirror plane puts the pad's tip within its touch_gap of the plane
    assert SETTINGS.pads_touch is not None
    assert abs(b.gap) <= SETTINGS.pads_touch.gap
    # the other pad where MuJoCo has it: touching, within its pad
    assert abs(b.other_gap) < 1e-4 and 0.007 < b.other_along < 0.0455


@pytest.mark.slow
@pytest.mark.parametrize('i', [56, 80, 81, 89])
def test_the_other_fingers_observer_gives_the_split_but_not_the_contact(i) -> None:
    """Check the other finger observed on its own pad, IMU and the shared driver.

    Its pad gives the balance of MuJoCo's within 0.5 N, while its place is up to 3.6 mm off
    (i = 56).
    """
    start = catalogue(80, near_closure=16)[i]
    run = run_sensed_grasp(start, seed=i)
    j = last_both(run)
    assert j is not None and SETTINGS.planar is not None and SETTINGS.pads_touch is not None
    estimated = other_finger_estimates(run)[round(float(run.t[j]), 9)]
    b = balance(SETTINGS.planar, SETTINGS.pads_touch.plane, run, j, estimated)
    assert b.estimated_object_force == pytest.approx(b.mujoco_object, abs=0.5)
    assert b.estimated_pads_force == pytest.approx(b.mujoco_pads, abs=0.5)
    assert abs(b.estimated_gap) < 0.004
    # where this pad's end would touch it, the other pad measures a force
    assert b.estimated_pressure > 1.5


@pytest.mark.slow
@pytest.mark.parametrize('i', [92, 95])
def test_where_the_pads_are_apart_the_other_pad_measures_nothing_there(i) -> None:
    start = catalogue(80, near_closure=16)[i]
    run = run_sensed_grasp(start, seed=i)
    j = int(np.flatnonzero((run.force > 0.0) & np.isfinite(run.k2))[-1])
    assert run.pads_force[j] == 0.0
    assert SETTINGS.planar is not None and SETTINGS.pads_touch is not None
    estimated = other_finger_estimates(run)[round(float(run.t[j]), 9)]
    b = balance(SETTINGS.planar, SETTINGS.pads_touch.plane, run, j, estimated)
    assert b.estimated_pressure < 0.5


def test_the_pressure_near_a_place_is_that_of_the_rows_within_a_pitch() -> None:
    frame = np.zeros((7, 4), dtype=np.uint16)
    frame[6] = 1000                   # 4 N on the last row (44.52 - 2.68 mm)
    frame[2] = 250                    # 1 N on row 2
    assert pressure_near(frame, 0.044) == pytest.approx(4.0)
    assert pressure_near(frame, 0.0385) == pytest.approx(4.0)   # rows 5 and 6
    assert pressure_near(frame, 0.020) == pytest.approx(1.0)
    assert pressure_near(frame, 0.060) == 0.0


@pytest.mark.slow
def test_at_the_tip_the_other_pad_where_it_is_gives_the_split() -> None:
    _, b = _balance(80, both=True)
    assert b.other_object_force == pytest.approx(b.mujoco_object, abs=0.3)
    assert b.other_pads_force == pytest.approx(b.mujoco_pads, abs=0.3)
    assert abs(b.object_force - b.mujoco_object) > 0.5    # the mirror plane's: 1 N off


@pytest.mark.slow
@pytest.mark.parametrize('i', [83, 92])
def test_pads_apart_are_told_by_the_other_pad_where_it_is(i) -> None:
    _, b = _balance(i, both=False)
    assert b.mujoco_pads == 0.0
    assert b.other_along > 0.0455 or b.other_pads_force < 0.0
