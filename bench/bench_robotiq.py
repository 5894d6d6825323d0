"""The 2F-85 bridge over RTU-over-TCP on loopback, against a pass-through in the same run.

What is measured (rows of ``bench/run_all.py``), each for ``grasp_state_robotiq`` and for a
pass-through node, one after the other against the same simulated device:

* ``robotiq_status_rate[<node>, poll_rate=0]``: status reads per second that reach the
  device (its own count over ``WINDOW_S``) with polling as fast as the link answers; the
  bridge's row has the pass-through's as baseline. ``[... poll_rate=200]``: the bridge at
  its default rate (target: 200 within 5 %);
* ``robotiq_command_to_write_p50/p99[<node>]``: wall time from the publication of an
  effort command (``std_msgs/Float64MultiArray``, a new random torque each time, 60 ms
  apart: longer than the bridge's write slot, so no command waits for one) to the device's
  acceptance of the write that carries it;
* ``robotiq_register_to_joint_state_p50/p99[<node>]``: wall time from a change of the
  gripper's position (the device's servo moved to a new random gPO at once, on the device's
  thread, simulation paused) to the arrival here of the first ``/joint_states`` whose
  position shows it.

The layout is what a user runs: the simulated device (:mod:`grasp_state_monitor.sim.
robotiq_device`) and the probe node live in this process; the bridge runs in its own
process as ``python -m grasp_state_monitor.ros.robotiq --ros-args ...`` (the console
script's code), the pass-through in its own process from this file (``--pass-through``): an
rclpy node that reads the status with ``pyrobotiqgripper`` in a loop on a thread and
publishes the position in a JointState, and writes rFR with one ``move`` per effort command
received, with no maps, no write slots, no health. The difference is the bridge's own cost.
DDS on 127.0.0.1, domain ``BENCH_ROBOTIQ_DOMAIN_ID`` (default 32).

Run: ``python bench/bench_robotiq.py``.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np

DOMAIN = int(os.environ.get('BENCH_ROBOTIQ_DOMAIN_ID', '32'))
#: Length of a status-rate window (wall s), and the number of commands and changes timed.
WINDOW_S = 2.0
COMMANDS = 60
CHANGES = 60
#: Wall s between two commands / changes.
SPACING_S = 0.06
COMMAND_TOPIC = 'right/effort_controller/commands'


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


# -- the pass-through, run as its own process ---------------------------------------------------


def pass_through(port: int) -> None:
    """Read the status as fast as the link answers and publish it; write each command."""
    import pyrobotiqgripper as rq
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node('robotiq_pass_through')
    gripper = rq.RobotiqGripper(connection_type=rq.GRIPPER_MODE_RTU_VIA_TCP,
                                tcp_host='127.0.0.1', tcp_port=port)
    lock = threading.Lock()
    pub = node.create_publisher(JointState, 'joint_states', 10)

    def on_command(msg: Any) -> None:
        force = round(max(0.0, min(255.0, (msg.data[0] - 0.2128) / (2.5 - 0.2128) * 255)))
        with lock:
            gripper.move(255, 255, force, wait=False, readStatus=True, start=True)

    node.create_subscription(Float64MultiArray, COMMAND_TOPIC, on_command, 10)

    def poll() -> None:
        while rclpy.ok():
            with lock:
                gripper.readStatus(raiseOnFault=False)
                position = gripper.status(refreshStatus=False)['gPO']
            msg = JointState(name=['right_driver_joint'], position=[0.8 * position / 255.0])
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)

    threading.Thread(target=poll, daemon=True).start()
    with contextlib.suppress(KeyboardInterrupt):
        rclpy.spin(node)


# -- measurements -------------------------------------------------------------------------------


class _Probe:
    """This process's node: publishes commands, times the joint states that arrive."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        rclpy.init()
        self.node = rclpy.create_node('robotiq_bench_probe')
        self.pub = self.node.create_publisher(Float64MultiArray, COMMAND_TOPIC, 10)
        self.joints: list[tuple[float, float]] = []
        self.node.create_subscription(JointState, 'joint_states', self._on_joint, 100)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        threading.Thread(target=self._spin, daemon=True).start()

    def _spin(self) -> None:
        import rclpy

        while rclpy.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_joint(self, msg: Any) -> None:
        self.joints.append((time.monotonic(), float(msg.position[0])))

    def command(self, torque: float) -> float:
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

        layout = MultiArrayLayout(dim=[MultiArrayDimension(label='right', size=1, stride=1)])
        sent = time.monotonic()
        self.pub.publish(Float64MultiArray(layout=layout, data=[torque]))
        return sent


def _device(port: int) -> Any:
    from grasp_state_monitor.sim.robotiq_device import RobotiqDevice
    from grasp_state_monitor.sim.robotiq_servo import GripperObject, RobotiqServo

    servo = RobotiqServo(GripperObject((1.0, 1.0, 1.0)))
    servo.place(0.3, -0.29)
    servo.activate(instantly=True)
    return RobotiqDevice(servo, port, paused=True).start()


def _start(kind: str, port: int, poll_rate: float, lock_dir: str) -> subprocess.Popen[str]:
    if kind == 'bridge':
        cmd = [sys.executable, '-m', 'grasp_state_monitor.ros.robotiq', '--ros-args',
               '-p', f'tcp_port:={port}', '-p', f'poll_rate:={poll_rate}',
               '-p', f'lock_dir:={lock_dir}', '--log-level', 'warn']
    else:
        cmd = [sys.executable, __file__, '--pass-through', str(port)]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _wait_joints(probe: _Probe, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while len(probe.joints) < 20:
        if time.monotonic() > deadline:
            raise RuntimeError('no joint states from the node under test')
        time.sleep(0.01)


def _status_rate(device: Any) -> float:
    reads, start = device.reads, time.monotonic()
    time.sleep(WINDOW_S)
    return (device.reads - reads) / (time.monotonic() - start)


def _command_latencies(probe: _Probe, device: Any, rng: random.Random) -> list[float]:
    out = []
    last = -1
    for _ in range(COMMANDS):
        torque = rng.uniform(0.3, 2.4)
        while round((torque - 0.2128) / (2.5 - 0.2128) * 255) in (last - 1, last, last + 1):
            torque = rng.uniform(0.3, 2.4)  # a new rFR each time: every command is written
        last = round((torque - 0.2128) / (2.5 - 0.2128) * 255)
        writes = len(device.writes)
        sent = probe.command(torque)
        deadline = sent + 2.0
        while len(device.writes) == writes and time.monotonic() < deadline:
            time.sleep(0.0002)
        if len(device.writes) > writes:
            out.append(device.writes[writes].wall_time - sent)
        time.sleep(SPACING_S)
    return out


def _change_latencies(probe: _Probe, device: Any, rng: random.Random) -> list[float]:
    from grasp_state_monitor.sim.robotiq_servo import driver_angle, position_count

    out = []
    current = device.servo.status().position
    for _ in range(CHANGES):
        count = rng.choice([c for c in range(20, 236) if abs(c - current) > 3])
        angle = driver_angle(count)
        seen = len(probe.joints)

        def move(q: float = angle) -> float:
            device.servo.place(q, -0.96 * q)
            return time.monotonic()

        changed = device.run(move)
        current = position_count(device.servo.joints()[2])
        target = 0.8 * current / 255.0
        deadline = changed + 2.0
        while time.monotonic() < deadline:
            late = [t for t, q in probe.joints[seen:] if abs(q - target) < 1e-3]
            if late:
                out.append(late[0] - changed)
                break
            time.sleep(0.0002)
        time.sleep(SPACING_S)
    return out


def _measure(kind: str, probe: _Probe, lock_dir: str, poll_rate: float,
             rng: random.Random) -> dict[str, Any]:
    port = _free_port()
    device = _device(port)
    proc = _start(kind, port, poll_rate, lock_dir)
    try:
        probe.joints.clear()
        _wait_joints(probe)
        result: dict[str, Any] = {'rate': _status_rate(device)}
        if poll_rate == 0.0:
            result['command'] = _command_latencies(probe, device, rng)
            result['change'] = _change_latencies(probe, device, rng)
        return result
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        device.close()


def _row(name: str, value: float, unit: str, baseline: float | None = None,
         target: Any = None) -> dict[str, Any]:
    row: dict[str, Any] = {'name': name, 'value': round(value, 3), 'unit': unit}
    if baseline is not None:
        row.update(baseline=round(baseline, 3), baseline_value=round(baseline, 3),
                   ratio=round(value / baseline, 3) if baseline else None)
    if target is not None:
        row['target'] = target
    return row


def run() -> list[dict[str, Any]]:
    """Measure both nodes (module docstring) and return the rows."""
    from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

    confine_dds_to_loopback(DOMAIN)
    rng = random.Random(17)
    probe = _Probe()
    rows = []
    import rclpy

    try:
        with tempfile.TemporaryDirectory() as lock_dir:
            base = _measure('pass_through', probe, lock_dir, 0.0, rng)
            bridge = _measure('bridge', probe, lock_dir, 0.0, rng)
            default = _measure('bridge', probe, lock_dir, 200.0, rng)
    finally:
        rclpy.try_shutdown()
    rows.append(_row('robotiq_status_rate[pass-through, poll_rate=0]', base['rate'], 'Hz'))
    rows.append(_row('robotiq_status_rate[bridge, poll_rate=0]', bridge['rate'], 'Hz',
                     base['rate']))
    rows.append(_row('robotiq_status_rate[bridge, poll_rate=200]', default['rate'], 'Hz',
                     200.0, '>= 190'))
    for key, label in (('command', 'command_to_write'), ('change', 'register_to_joint_state')):
        for q in (50, 99):
            b = float(np.percentile(base[key], q)) * 1e3
            v = float(np.percentile(bridge[key], q)) * 1e3
            rows.append(_row(f'robotiq_{label}_p{q}[pass-through]', b, 'ms'))
            rows.append(_row(f'robotiq_{label}_p{q}[bridge]', v, 'ms', b))
        rows.append(_row(f'robotiq_{label}_samples[bridge, pass-through]',
                         len(bridge[key]), 'of', float(len(base[key]))))
    return rows


if __name__ == '__main__':
    if len(sys.argv) == 3 and sys.argv[1] == '--pass-through':
        pass_through(int(sys.argv[2]))
        sys.exit(0)
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    for row in run():
        extra = (f"  (baseline {row['baseline']}, ratio {row['ratio']})"
                 if 'baseline' in row else '')
        print(f"{row['name']:<58} {row['value']:>10} {row['unit']}{extra}")
