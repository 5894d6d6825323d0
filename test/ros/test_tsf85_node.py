"""The grasp_state_tsf85 node on a pseudo-terminal TSF-85, over DDS (loopback).

The simulated hub (:mod:`grasp_state_monitor.sim.tsf85_device`) frames its packets with
``pyrobotiqtactile``'s own framing; the node reads them through the library and pyserial and
publishes the monitor's pad topics. Then the device vanishes: the node reports an ERROR
naming the port on /diagnostics and keeps running.
"""

import contextlib
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_state_monitor.ros.tsf85 import SENSOR_QOS, Tsf85Node
from grasp_state_monitor.sim.tsf85_device import SimulatedTsf85
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image, Imu

pytestmark = pytest.mark.ros

#: A guard against a hang, not a speed bound.
GUARD_S = 60.0


def samples(count):
    rng = np.random.default_rng(4)
    return [[(rng.integers(0, 4000, (7, 4)).astype(np.uint16),
              rng.integers(-900, 900, 3).astype(np.int16),
              rng.integers(-900, 900, 3).astype(np.int16)) for _ in range(2)]
            for _ in range(count)]


def wait(predicate):
    start = time.monotonic()
    while not predicate() and time.monotonic() - start < GUARD_S:
        time.sleep(0.01)
    return predicate()


def test_the_node_publishes_the_frames_and_reports_a_vanished_device(ros_context) -> None:
    sent = samples(40)
    gate = threading.Event()
    with SimulatedTsf85(sent, vanish_after=40, gate=gate) as device:
        node = Tsf85Node(context=ros_context, parameter_overrides=[
            Parameter('port', value=device.port), Parameter('period_ms', value=2),
            Parameter('fingers', value=['right', '']), Parameter('reopen_period', value=0.2)])
        listener = rclpy.create_node('tsf85_listener', context=ros_context)
        frames, imus, statuses = [], [], []
        listener.create_subscription(Image, 'right/tactile/pressure', frames.append, SENSOR_QOS)
        listener.create_subscription(Imu, 'right/tactile/imu', imus.append, SENSOR_QOS)
        listener.create_subscription(DiagnosticArray, '/diagnostics',
                                     lambda m: statuses.extend(m.status), 100)
        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(node)
        executor.add_node(listener)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        try:
            assert wait(lambda: listener.count_publishers('right/tactile/pressure') > 0
                        and node.count_subscribers('right/tactile/imu') > 0)
            time.sleep(0.3)
            gate.set()
            assert wait(lambda: device.done.is_set())
            assert wait(lambda: any(s.level == DiagnosticStatus.ERROR for s in statuses))
            alive = len(statuses)
            assert wait(lambda: len(statuses) > alive + 2)      # still reporting
        finally:
            executor.shutdown()
            node.destroy_node()
            listener.destroy_node()
            thread.join(timeout=5)
    # Best-effort over loopback: what arrived is what was sent, in order.
    assert len(frames) >= 30 and len(imus) >= 30
    first = [bytes(f.data) for f in frames]
    expected = [s[0][0].astype('<u2').tobytes() for s in sent]
    assert first == expected[expected.index(first[0]):][:len(first)]
    f = frames[0]
    assert (f.height, f.width, f.encoding, f.step) == (7, 4, 'mono16', 8)
    assert f.header.frame_id == 'right_tsf85'
    assert imus[0].orientation_covariance[0] == -1.0
    error = next(s for s in statuses if s.level == DiagnosticStatus.ERROR)
    assert f'TSF-85 on {device.port}' in error.message and 'disappeared' in error.message


@contextlib.contextmanager
def streaming_node(ros_context, device):
    """Run the node on ``device`` (2 ms period); yield it and the /diagnostics statuses."""
    node = Tsf85Node(context=ros_context, parameter_overrides=[
        Parameter('port', value=device.port), Parameter('period_ms', value=2),
        Parameter('reopen_period', value=0.2)])
    listener = rclpy.create_node('tsf85_listener', context=ros_context)
    statuses = []
    listener.create_subscription(DiagnosticArray, '/diagnostics',
                                 lambda m: statuses.extend(m.status), 100)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(listener)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node, statuses
    finally:
        executor.shutdown()
        node.destroy_node()
        listener.destroy_node()
        thread.join(timeout=5)


def test_a_port_that_sends_nothing_is_a_warning_until_the_sensor_streams(ros_context) -> None:
    """The port opens, but no packet comes (not the hub, or no autosend): WARN, then OK."""
    gate = threading.Event()
    with SimulatedTsf85(samples(20), gate=gate) as device, streaming_node(
            ros_context, device) as (_, statuses):
        assert wait(lambda: any(s.level == DiagnosticStatus.WARN for s in statuses))
        warn = next(s for s in statuses if s.level == DiagnosticStatus.WARN)
        assert 'no sample from the sensor for' in warn.message
        assert device.port in warn.message
        gate.set()
        assert wait(lambda: device.done.is_set())
        seen = len(statuses)
        assert wait(lambda: any(s.level == DiagnosticStatus.OK and 'streaming' in s.message
                                for s in statuses[seen:]))


def test_a_period_out_of_the_sensor_range_is_refused_at_start(ros_context) -> None:
    from grasp_state_monitor.ros.node import ConfigurationError
    with pytest.raises(ConfigurationError, match=r'period_ms: must be in \[0, 255\] \(got 300\)'):
        Tsf85Node(context=ros_context, parameter_overrides=[Parameter('period_ms', value=300)])


def test_damaged_packets_are_a_warning_that_counts_them(ros_context) -> None:
    def damage(i, packet):   # every other packet's first field byte: no field the hub sends
        return packet if i % 2 else packet[:4] + bytes([packet[4] ^ 0x80]) + packet[5:]

    with SimulatedTsf85(samples(40), damage=damage) as device, streaming_node(
            ros_context, device) as (node, statuses):
        assert wait(lambda: device.done.is_set() and node.link is not None
                    and node.link.malformed == 20)
        assert wait(lambda: any(s.level == DiagnosticStatus.WARN and 'malformed packets '
                                'dropped' in s.message for s in statuses))
        warn = next(s for s in statuses if 'malformed' in s.message)
        assert 'is no field the sensor sends' in warn.message
