"""The node's executor loop, :func:`grasp_state_monitor.ros.node.spin`, over loopback DDS."""

from __future__ import annotations

import math
from pathlib import Path
import threading
import time

from geometry_msgs.msg import PointStamped
from grasp_state_monitor.ros.node import GraspStateMonitorNode, spin, SPIN_TIMEOUT_S
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'set2.yaml'
L2 = 2.0 / 3.0
INSTANTS = 200
RATE_HZ = 500.0


# A callback that fails while the context shuts down is part of the shutdown, not an error.
@pytest.mark.filterwarnings('error::pytest.PytestUnhandledThreadExceptionWarning')
def test_spin_answers_a_stream_and_returns_on_shutdown(tmp_path: Path) -> None:
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(CONFIG)], context=context)
    node = GraspStateMonitorNode(context=context, parameter_overrides=[
        Parameter('plane.k2_steps', value=80), Parameter('plane.theta2_steps', value=80),
        Parameter('plane.cache_dir', value=str(tmp_path)), Parameter('image_rate', value=0.0)])
    io = rclpy.create_node('spin_driver', context=context)
    theta2s: list[float] = []
    io.create_subscription(Float64MultiArray, '/grasp_state_monitor/finger/grasp_state',
                           lambda m: theta2s.append(m.data[1]), 1000)
    joints = io.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    contacts = {w: io.create_publisher(PointStamped, f'finger/contact/{w}',
                                       qos_profile_sensor_data) for w in ('proximal', 'distal')}
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(io)
    spinner = threading.Thread(target=spin, args=(node,), daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 10.0
        while joints.get_subscription_count() < 1 or not all(
                p.get_subscription_count() for p in contacts.values()):
            assert time.monotonic() < deadline, 'the node did not subscribe'
            executor.spin_once(timeout_sec=0.02)
        sent = []
        for k in range(INSTANTS):
            stamp = io.get_clock().now().to_msg()
            for which, x in (('proximal', math.nan), ('distal', (0.5 + 0.001 * k) * L2)):
                msg = PointStamped()
                msg.header.stamp = stamp
                msg.header.frame_id = f'finger_{which}_link'
                msg.point.x = x
                contacts[which].publish(msg)
            theta2 = 0.2 + 0.001 * k
            msg = JointState(name=['finger_joint_1', 'finger_joint_2'], position=[0.6, theta2])
            msg.header.stamp = stamp
            joints.publish(msg)
            sent.append(theta2)
            executor.spin_once(timeout_sec=1.0 / RATE_HZ)
        deadline = time.monotonic() + 5.0
        while sent[-1] not in theta2s and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        # Every instant is answered once its three samples are in (best effort: a few may be
        # lost on a loaded machine), and the last one is.
        assert sent[-1] in theta2s
        assert len(set(theta2s) & set(sent)) >= 0.9 * INSTANTS
    finally:
        context.shutdown()
        spinner.join(10 * SPIN_TIMEOUT_S + 2.0)
        stopped = not spinner.is_alive()
        node.destroy_node()
        io.destroy_node()
    assert stopped, 'spin() did not return after the context was shut down'
