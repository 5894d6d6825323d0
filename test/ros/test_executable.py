"""Tests of run_node, the main loop of the package's node executables: the frozen start heap."""

import gc
import os
from pathlib import Path
import subprocess
import sys

from grasp_state_monitor.ros.executable import freeze_start_heap
import pytest

pytestmark = pytest.mark.ros


def test_freezing_moves_every_live_object_out_of_the_collectors_reach():
    kept = [[i] for i in range(1000)]   # containers the collector tracks
    try:
        frozen = freeze_start_heap()
        assert frozen == gc.get_freeze_count() >= len(kept)
        walked = {id(obj) for obj in gc.get_objects()}   # what a full collection walks
        assert id(kept) not in walked and id(kept[0]) not in walked
        made = [[0]]
        assert id(made) in {id(obj) for obj in gc.get_objects()}
    finally:
        gc.unfreeze()
    assert gc.get_freeze_count() == 0


#: A node executable's main loop in a process of its own: the frozen heap seen by the spin.
RUN_SCRIPT = r"""
import gc
import os

from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

confine_dds_to_loopback(int(os.environ['ROS_DOMAIN_ID']))

import rclpy
from grasp_state_monitor.ros.executable import run_node

rclpy.init()
before = gc.get_freeze_count()


def spin(node):
    print('frozen before', before, 'in spin', gc.get_freeze_count(), flush=True)
    rclpy.shutdown()


print('status', run_node(lambda: rclpy.create_node('run_node_heap'), spin), flush=True)
"""


def test_a_node_executable_spins_with_its_start_heap_frozen(tmp_path):
    script = Path(tmp_path) / 'run_node_heap.py'
    script.write_text(RUN_SCRIPT)
    done = subprocess.run([sys.executable, str(script)], env=dict(os.environ),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[-1] == 'status 0'
    words = lines[0].split()
    assert words[:2] == ['frozen', 'before'] and int(words[2]) == 0
    assert int(words[5]) > 10_000   # rclpy's and the package's modules
