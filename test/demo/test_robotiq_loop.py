"""The 2F-85 loop through Modbus: MuJoCo, the simulated device, bridge, monitor and guard."""

from grasp_state_monitor.demo.closed_loop_2f85 import GRIPPER_CASES
from grasp_state_monitor.demo.robotiq_loop import format_loop_table, run_loop
import pytest
from robotiq_fixtures import free_port, rfr_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CASES = {c.name: c for c in GRIPPER_CASES}


def test_open_loop_writes_nothing_and_loses_at_the_direct_runs_time(tmp_path) -> None:
    result = run_loop(CASES['2f85_inner_end'], 'open', free_port(), str(tmp_path))
    assert result.outcome == 'lost' and result.writes == []
    assert result.time_lost == pytest.approx(0.061, abs=0.004)  # the direct loop: 0.061 s
    # The gripper's clock was followed at every sample; the monitor warned and said why.
    assert len(result.hops) >= 2 and 'warning' in result.hops and result.max_lag_s >= 0.0
    assert 'bridge' not in result.hops and 'write' not in result.hops


def test_the_guard_releases_the_object_through_modbus(tmp_path) -> None:
    """Slowed ten times, the loop's latencies fit before the loss (0.06 s)."""
    result = run_loop(CASES['2f85_inner_end'], 'guard', free_port(), str(tmp_path),
                      rate=0.1)
    assert result.outcome == 'released intact', format_loop_table([result])
    opening = next(w for w in result.writes if w[1] == 0)  # rPR 0: the regrasp's opening
    # With the force of the grasp, less the guard's first steps towards its opening torque
    # that reached the bridge before the regrasp did (5 N m/s at 100 Hz: 0.05 N m a step).
    assert rfr_for(0.8) <= opening[3] <= rfr_for(1.0)
    assert result.first_warning is not None and result.reaction_s is not None
    assert 0.0 < result.reaction_s < 0.06
    # Every hop was seen, the write after its receipt by the bridge (one clock, four
    # processes).
    assert set(result.hops) == {'warning', 'losing outcome', 'guard', 'bridge', 'write'}
    assert result.hops['bridge'] <= result.hops['write']
