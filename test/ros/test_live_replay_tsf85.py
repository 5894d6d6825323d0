"""The live node and the replay on one bag of a 2F-85 with TSF-85 pads: the same estimates.

The bag holds what the gripper and its pads publish (a fast closing from open:
``right_driver_joint`` alone with Ta in its effort, the pad's frames and IMU). It is replayed
offline (:func:`~grasp_state_monitor.replay.bag_replay.replay_bag`, the per-message path) and
played over DDS (confined to 127.0.0.1 by test/conftest.py) into the monitor node running as
its own process with the same file (``config/robotiq_2f85_tsf85.yaml``, ``use_sim_time``,
/diagnostics at 100 Hz). Each live diagnostic of the finger names its report's stamp; the
offline report of that stamp must have the same estimate, key by key as the diagnostics
write them (theta1, its and theta2's deviation, the residual, the mode, the outcome). The
bag's messages of one instant are 1 us apart, so the node takes them in the bag's order.
"""

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from grasp_state_monitor.bags.writer import write_messages
from grasp_state_monitor.replay.bag_replay import replay_bag
from grasp_state_monitor.replay.config import load_config, topic_map
from grasp_state_monitor.ros.player import BagPlayer
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS, REPORT_FIELDS, TIMELINE_INDEX
from grasp_state_monitor.validation.tsf85 import bag_messages
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

CONFIG = 'config/robotiq_2f85_tsf85.yaml'
#: Report attributes compared, with their timeline column.
COMPARED = {'theta1': 'theta1_rad', 'theta1_sigma': 'theta1_sigma_rad',
            'theta2_sigma': 'theta2_sigma_rad', 'observer_residual': 'observer_residual',
            'estimate_mode': 'estimate_mode', 'outcome': 'outcome'}
FORMATS = {f.attr: f.fmt for f in REPORT_FIELDS}
NUMBERS = {'theta1', 'theta1_sigma', 'theta2_sigma', 'observer_residual'}
#: A guard against a hang, not a speed bound.
GUARD_S = 60.0


@contextlib.contextmanager
def monitor_process(log_dir):
    """Run the monitor node with the TSF-85 file as a process; stop it with SIGINT."""
    log_dir.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, 'ROS_LOG_DIR': str(log_dir)}
    with open(log_dir / 'node.log', 'w', encoding='utf-8') as log:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args', '--params-file',
             CONFIG, '-p', 'use_sim_time:=true', '-p', 'diagnostics_rate:=100.0'],
            stdout=log, stderr=subprocess.STDOUT, env=env)
        try:
            yield proc
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=GUARD_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def text(attr, value):
    """Return an offline value as the diagnostics write it."""
    return format(value, FORMATS[attr]) if attr in NUMBERS else str(value)


def test_the_live_node_estimates_what_the_replay_estimates(ros_context, tmp_path) -> None:
    run = run_sensed_grasp(SensedStart(0.02, 0.45, force=200, fast=True, friction=0.6))
    bag = tmp_path / 'bag'
    write_messages(bag, bag_messages(run, effort=True))
    config = load_config(CONFIG)
    result = replay_bag(bag, config, topic_map(config))
    assert result.ok and result.method == 'messages'
    stamp = TIMELINE_INDEX['stamp_s']
    offline = {format(row[stamp], '.3f'): row for row in result.rows}
    statuses = []
    node = rclpy.create_node('tsf85_live_driver', context=ros_context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: statuses.extend(
        {'message': s.message, **{kv.key: kv.value for kv in s.values}} for s in m.status
        if s.hardware_id == 'right'), 100)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        player = BagPlayer(node, bag, rate=0.5)
        with monitor_process(tmp_path / 'log'):
            assert player.wait_for_subscribers(GUARD_S)
            time.sleep(0.5)
            stats = player.play()
            # Until the node has reported the bag's last instant (a loaded machine delays
            # a node process by seconds); a guard, not a speed bound.
            last = format(result.rows[-1][stamp], '.3f')
            start = time.monotonic()
            while time.monotonic() - start < GUARD_S and not any(
                    s.get(DIAGNOSTIC_KEYS['stamp_s']) == last for s in list(statuses)):
                time.sleep(0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
        thread.join(timeout=5)
    n = len(run.t)
    assert {t: stats.counts[t] for t in ('/joint_states', '/right/tactile/pressure',
                                         '/right/tactile/imu')} == dict.fromkeys(
        ('/joint_states', '/right/tactile/pressure', '/right/tactile/imu'), n)
    keys = {attr: DIAGNOSTIC_KEYS[attr] for attr in COMPARED}
    # The diagnostics timer also evaluates the finger between the messages of one instant:
    # at the start, after the first joint state and before the first frame, it is STALE ('no
    # input yet'), a state no report of the replay has (its reports follow the messages).
    matched = [s for s in statuses if s.get(DIAGNOSTIC_KEYS['stamp_s']) in offline
               and not s['message'].startswith('no input yet')]
    assert len(matched) > 30, len(statuses)
    for live in matched:
        row = offline[live[DIAGNOSTIC_KEYS['stamp_s']]]
        for attr, column in COMPARED.items():
            assert live[keys[attr]] == text(attr, row[TIMELINE_INDEX[column]]), (attr, live)
    print(f'\n{len(matched)} live diagnostics of {len(statuses)} matched offline reports '
          f'of {len(result.rows)}: every compared key equal')
    modes = {s[keys['estimate_mode']] for s in matched}
    assert {'rigid', 'flexed', 'contact'} <= modes
    assert matched[-1][keys['outcome']] == result.fingers['right'].predicted_outcome
