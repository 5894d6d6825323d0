"""``grasp-state-demo --gripper 2f85-tsf85``: the node fed what a 2F-85 with TSF-85 pads sends."""

from __future__ import annotations

from pathlib import Path
import re

from grasp_state_monitor.bags.reader import read_samples, TopicMap
from grasp_state_monitor.bags.salvage import iter_bag_samples
import pytest
from test_demo import run_demo  # the demo process of the other demo tests

#: A side-by-side row: [t s] mode theta1+-sigma theta2 k2 | theta1 theta2 k2  outcome.
ROW = re.compile(r'\[ *(\d+\.\d+) s\] (\w+) +(-?\d\.\d+)\+-(\d\.\d+) +(-?\d\.\d+) +(\S+) \| '
                 r'(-?\d\.\d+) +(-?\d\.\d+) +(\S+) +(\w+)')


@pytest.mark.ros
@pytest.mark.slow
def test_the_tsf85_demo_shows_the_estimate_beside_the_truth_over_dds(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    proc = run_demo(tmp_path, '--gripper', '2f85-tsf85', '--rate', '1', '--out', str(out),
                    timeout=240.0)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr
    assert 'DDS on 127.0.0.1 domain' in proc.stdout
    rows = [m.groups() for m in map(ROW.match, proc.stdout.splitlines()) if m]
    modes = [r[1] for r in rows]
    assert modes[0] == 'rigid' and 'flexed' in modes and modes[-1] == 'contact'
    # At rest on the object the estimate is the truth's within 0.02 rad and 0.5 mm.
    last = rows[-1]
    assert abs(float(last[2]) - float(last[6])) < 0.02
    assert abs(float(last[4]) - float(last[7])) < 0.02
    assert abs(float(last[5]) - float(last[8])) < 0.5
    assert 'verdict: the monitor predicts STABLE_FRICTION; MuJoCo: STABLE_FRICTION' in (
        proc.stdout)
    # What the node was fed: the driver joint alone, the pad's frames and IMU.
    bag = out / '2f85_tsf85' / 'bag'
    topics = TopicMap('/joint_states', {}, '/clock', {'right': '/right/tactile/pressure'},
                      {'right': '/right/tactile/imu'})
    names = {s.names for s in iter_bag_samples(bag, topics) if hasattr(s, 'names')}
    assert names == {('right_driver_joint',)}
    kinds = {type(s).__name__ for s in read_samples(bag, topics)}
    assert kinds == {'JointSample', 'TactileSample', 'ImuSample', 'ClockSample'}
