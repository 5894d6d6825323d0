"""The contact force at rest on a limit against MuJoCo's, on both sides of the TSF-85 catalogue.

Grasps of ``catalogue(80, near_closure=16)`` (docs/robotiq_2f85_tsf85_agreement.md): i = 0
rests on the coupler's stop, i = 83 on the driver's travel end (both frictionless), i = 87
on the travel end with the pads' friction. The monitor reports the force of the rest, with
the limit's reaction in its balance; the free finger's balance at the measured Ta is far off.
"""

from grasp_state_monitor.core.march.prediction import forces_and_prediction
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.validation.tsf85 import catalogue, compare, rest_forces, TORQUE_PER_COUNT
import numpy as np
import pytest

#: Grasp, MuJoCo's end, the largest |reported / MuJoCo - 1| (true side, estimated side).
CASES = [(0, 'STABLE_TRANSMISSION_STOP', 0.005, 0.01), (83, 'STABLE_INPUT_LIMIT', 0.005, 0.02),
         (87, 'STABLE_INPUT_LIMIT', 0.02, 0.1)]


@pytest.fixture(scope='module')
def grasps():
    starts = catalogue(80, near_closure=16)
    return {i: compare(starts[i], seed=i) for i, *_ in CASES}


def _free_f2(c) -> float:
    """f2 (N) of the free finger at the last sample's true state and measured Ta."""
    run, start = c.run, c.run.start
    monitor = config_from_files(['config/robotiq_2f85.yaml'], {
        'right.contact.shape': 'circle', 'right.contact.radius': start.radius,
        'right.model.friction': start.friction}).monitor
    s = monitor.fingers[0]
    theta1, theta2 = (float(x) for x in run.joints[-1, :2])
    return forces_and_prediction(s.planar, s.shape, None, float(run.k2[-1]), theta1, theta2,
                                 float(run.current[-1]) * TORQUE_PER_COUNT)[1]


@pytest.mark.slow
@pytest.mark.parametrize('i, end, true_tolerance, estimated_tolerance', CASES)
def test_the_force_at_rest_on_a_limit_is_mujocos(grasps, i, end, true_tolerance,
                                                 estimated_tolerance) -> None:
    c = grasps[i]
    mujoco, true, estimated = c.end_forces
    assert c.run.outcome == end and mujoco > 3.0
    assert c.true.predicted_outcome == c.estimated.predicted_outcome == end
    assert abs(true / mujoco - 1.0) <= true_tolerance
    assert abs(estimated / mujoco - 1.0) <= estimated_tolerance
    # Without the limit's reaction the balance is off by far more than that.
    assert abs(_free_f2(c) / mujoco - 1.0) > 0.25


@pytest.mark.slow
def test_the_summary_gives_the_ratio_per_end(grasps) -> None:
    table = rest_forces(list(grasps.values()))
    assert table['STABLE_INPUT_LIMIT']['true_grasps'] == 2
    assert table['STABLE_TRANSMISSION_STOP']['true_grasps'] == 1
    assert np.isnan(table['STABLE_EQUILIBRIUM']['true_median'])
    assert table['STABLE_INPUT_LIMIT']['true_worst'] <= 0.02
