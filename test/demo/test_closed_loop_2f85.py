"""The 2F-85's predicted losses in MuJoCo, closed loop: no torque saves them, the guard regrasps.

Each case of ``GRIPPER_CASES`` runs the Menagerie 2F-85 (MuJoCo, a torque on the driver, a
fixed object) with the monitor's supervisor on ``config/robotiq_2f85.yaml`` in the loop.
"""

import math

from grasp_state_monitor.demo.closed_loop import format_table
from grasp_state_monitor.demo.closed_loop_2f85 import (
    GRIPPER_CASES,
    gripper_table,
    GripperLoop,
    LIMITS,
    run_gripper_case,
)
from grasp_state_monitor.sim.gripper_runs import run_gripper
import pytest

LOST = ('2f85_peel_off', '2f85_inner_end', '2f85_inner_end_open')


@pytest.fixture(scope='module')
def table(tmp_path_factory):
    return gripper_table(cache_dir=str(tmp_path_factory.mktemp('cache')))


def test_no_torque_within_the_actuators_limits_saves_a_2f85_loss():
    # Open loop at the smallest and the largest torque of the actuator: lost either way
    # (the equilibrium moves only through T1 / Ta; the peel-off happens at the driver's limit).
    for case in GRIPPER_CASES:
        if case.name not in LOST:
            continue
        for torque in (LIMITS.torque_min, LIMITS.torque_max):
            start = type(case.start)(**{**case.start.__dict__, 'torque': torque})
            run = run_gripper(start, seconds=2.0)
            assert run.outcome == 'DISTAL_CONTACT_LOST', (case.name, torque, run.outcome)
            if case.name == '2f85_peel_off':
                assert run.q_input == pytest.approx(0.8, abs=2e-3)   # the driver's limit


def test_the_guard_regrasps_every_2f85_loss_and_leaves_the_held_grasp(table):
    print('\n' + format_table(table))
    by = {(r.case, r.policy): r for r in table}
    for name in LOST:
        open_, guard, naive = (by[name, p] for p in ('open', 'guard', 'naive'))
        assert open_.outcome == naive.outcome == 'DISTAL_CONTACT_LOST'
        assert not open_.kept and not naive.kept and naive.torque > open_.torque
        # The monitor warned before MuJoCo lost the object, and the guard answered with a
        # regrasp at once: the finger opened with the object still on the pad.
        assert open_.first_warning is not None and open_.first_warning < open_.time_lost
        assert guard.outcome == 'RELEASED' and guard.regrasped and guard.time_lost is None
        assert guard.first_action == guard.first_warning
    held = {r.policy: r for r in table if r.case == '2f85_inner_end_mu'}
    assert all(r.kept and r.outcome == 'STABLE_FRICTION' for r in held.values())
    assert not held['guard'].regrasped and held['guard'].first_action is None


def test_the_guards_regrasp_follows_the_monitors_advice(tmp_path):
    case = next(c for c in GRIPPER_CASES if c.name == '2f85_inner_end')
    loop = GripperLoop(case, 'guard', str(tmp_path))
    result = run_gripper_case(case, 'guard', loop=loop)
    assert result.outcome == 'RELEASED'
    report = loop.first_report
    assert report is not None and report.outcome == 'DISTAL_CONTACT_LOST'
    assert math.isnan(report.recommended_actuator_torque)
    assert 'open and regrasp' in report.message
    assert loop.decisions[-1][1] == 'regrasp'
