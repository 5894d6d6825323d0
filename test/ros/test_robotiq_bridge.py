"""The bridge node over real DDS against the simulated 2F-85 on Modbus (pyrobotiqgripper).

A test node stands in for the guard (it publishes the effort command and the regrasp as the
guard does) and records ``/joint_states`` and ``/diagnostics``; the device's own log says
what reached the registers, and when.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import itertools
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from grasp_state_monitor.robotiq.commands import Phase
from grasp_state_monitor.robotiq.link import Request
from grasp_state_monitor.ros import robotiq as robotiq_node
from grasp_state_monitor.ros.guard import COMMAND_QOS
from grasp_state_monitor.ros.node import ConfigurationError
from grasp_state_monitor.ros.robotiq import GraspStateRobotiqNode, main
from grasp_state_monitor.sim.robotiq_device import RobotiqDevice
from grasp_state_monitor.sim.robotiq_servo import force_limit
from pymodbus.constants import ExcCodes
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from robotiq_fixtures import client, device, FAR, rfr_for, wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout, String

pytestmark = pytest.mark.ros

#: The simulated device's gCU map (80 counts per N m), as a calibration would give it.
CURRENT = {'current_counts': [0.0, 255.0], 'current_torques': [0.0, 255.0 / 80.0]}


class Bridge:
    """The bridge on a device, a stand-in guard, and an executor spun on a thread."""

    def __init__(self, dev: RobotiqDevice, lock_dir: str, **overrides: Any) -> None:
        self.dev = dev
        self.context = Context()
        rclpy.init(context=self.context)
        params = {'tcp_port': dev.port, 'lock_dir': lock_dir, 'reconnect_max': 0.2,
                  **overrides}
        self.node = GraspStateRobotiqNode(
            context=self.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        io = rclpy.create_node('test_guard', context=self.context)
        self.io = io
        self.joints: list[JointState] = []
        self.diagnostics: list[tuple[int, str]] = []
        io.create_subscription(JointState, 'joint_states', self.joints.append, 100)
        io.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.effort = io.create_publisher(Float64MultiArray, 'right/effort_controller/commands',
                                          COMMAND_QOS)
        self.regrasp = io.create_publisher(String, '/grasp_state_guard/right/regrasp',
                                           COMMAND_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(io)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        with contextlib.suppress(Exception):
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith('right gripper'):
                self.diagnostics.append((status.level[0], status.message))

    def command(self, torque: float) -> None:
        """Publish the guard's effort command for 'right' (N m), labelled as the guard does."""
        layout = MultiArrayLayout(dim=[MultiArrayDimension(label='right', size=1, stride=1)])
        self.effort.publish(Float64MultiArray(layout=layout, data=[torque]))

    def level_seen(self, level: int, words: str = '') -> Callable[[], bool]:
        """Return a check: a diagnostic of this level whose message has these words came."""
        return lambda: any(lv == level and words in m for lv, m in list(self.diagnostics))

    def close(self) -> None:
        """Stop the link, then ROS, then destroy the nodes."""
        self.node.stop()
        self.context.try_shutdown()
        self._thread.join(5.0)
        self.node.destroy_node()
        self.io.destroy_node()


@contextlib.contextmanager
def bridge(dev: RobotiqDevice, tmp_path: Any, **overrides: Any) -> Iterator[Bridge]:
    b = Bridge(dev, str(tmp_path), **overrides)
    try:
        assert wait_for(lambda: b.node.health.connected and b.joints), 'no joint states'
        yield b
    finally:
        b.close()


def requests(dev: RobotiqDevice) -> list[Any]:
    """Return the device's accepted request writes (function code 23; the activation: 16)."""
    return [w for w in dev.writes if w.function_code == 23]


def forces(dev: RobotiqDevice) -> list[int]:
    """Return rFR of the device's accepted request writes."""
    return [w.command.force for w in requests(dev)]


def test_joint_states_carry_the_driver_alone(tmp_path: Any) -> None:
    with device(activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        assert dev.servo.status().activation == 3  # the bridge activated it
        msg = b.joints[-1]
        assert list(msg.name) == ['right_driver_joint']
        assert len(msg.position) == 1 and len(msg.effort) == 0  # no current map: no effort
        assert msg.position[0] == pytest.approx(0.8 * dev.servo.status().position / 255,
                                                abs=0.01)
        assert wait_for(b.level_seen(0, 'activated'))


def test_effort_command_becomes_rfr_and_holds(tmp_path: Any) -> None:
    with device(activation_s=0.2) as dev, bridge(dev, tmp_path, **CURRENT) as b:
        b.command(1.0)
        assert wait_for(lambda: dev.servo.status().object_status == 2)
        last = dev.writes[-1].command
        assert (last.position, last.speed, last.force) == (255, 255, rfr_for(1.0))
        assert dev.servo.torque_limit == pytest.approx(force_limit(rfr_for(1.0)))
        assert wait_for(lambda: b.joints[-1].effort
                        and abs(b.joints[-1].effort[0] - 1.0) < 0.02)
        writes = len(dev.writes)
        time.sleep(0.3)  # the guard silent: nothing is written, the gripper holds
        assert len(dev.writes) == writes
        assert dev.servo.driver_torque() == pytest.approx(force_limit(rfr_for(1.0)))
        b.command(7.0)
        assert wait_for(lambda: forces(dev)[-1] == 255)  # clamped to the map's top
        assert b.node.commander.clamps == {'high': 1}


def test_commands_never_outrun_the_write_rate_and_the_last_one_lands(tmp_path: Any) -> None:
    with device(activation_s=0.2) as dev, bridge(dev, tmp_path, max_write_rate=20.0) as b:
        sent = [0.3 + 0.01 * i for i in range(150)]
        for torque in sent:
            b.command(torque)
            time.sleep(0.002)
        assert wait_for(lambda: forces(dev) and forces(dev)[-1] == rfr_for(sent[-1]))
        times = [w.wall_time for w in requests(dev)]
        assert min(b - a for a, b in itertools.pairwise(times)) >= 1.0 / 20.0 - 1e-3
        assert forces(dev) == sorted(forces(dev))  # never an older command after a newer one


def test_regrasp_opens_waits_for_the_stop_and_closes_with_the_force(tmp_path: Any) -> None:
    with device(activation_s=0.2) as dev, bridge(dev, tmp_path, regrasp_position=0.1) as b:
        b.command(1.5)
        assert wait_for(lambda: dev.servo.status().object_status == 2)
        b.regrasp.publish(String(data='EJECTION_OPENING: open and regrasp'))
        b.regrasp.publish(String(data='again'))  # a second one while it runs: ignored
        b.command(-1.25)  # the guard's opening torque
        assert wait_for(lambda: dev.servo.status().object_status == 2
                        and [w.command.position for w in dev.writes][-2:] == [32, 255])
        moves = [(w.command.position, w.command.force) for w in requests(dev)]
        assert moves[-3:] == [(255, rfr_for(1.5)), (32, rfr_for(1.5)), (255, rfr_for(1.5))]
        opened = next(w for w in dev.writes if w.command.position == 32)
        closed = dev.writes[-1]
        assert closed.sim_time - opened.sim_time > 0.1  # it waited for the opening to end


def test_a_regrasp_whose_opening_does_not_end_is_a_warning(tmp_path: Any,
                                                           monkeypatch: Any) -> None:
    """The sequence waits for gOBJ; an opening longer than the limit is said on diagnostics."""
    monkeypatch.setattr(robotiq_node, 'REGRASP_OPENING_WARN_S', 0.01)
    with device(activation_s=0.2) as dev, bridge(dev, tmp_path, regrasp_position=0.1) as b:
        b.command(1.5)
        assert wait_for(lambda: dev.servo.status().object_status == 2)
        b.regrasp.publish(String(data='EJECTION_OPENING: open and regrasp'))
        assert wait_for(b.level_seen(1, 'the gripper has not reported its end (gOBJ 0)'))
        assert wait_for(lambda: b.node.commander.phase is Phase.IDLE)   # it still ends


def test_device_disappears_mid_grasp_stale_then_resumes(tmp_path: Any) -> None:
    with device(activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        b.command(1.0)
        assert wait_for(lambda: forces(dev) == [rfr_for(1.0)])
        dev.disappear()
        assert wait_for(b.level_seen(3, 'no link to the gripper'))
        b.command(1.2)
        b.command(1.4)  # the guard goes on while the link is down
        time.sleep(0.3)
        assert dev.servo.torque_limit == pytest.approx(force_limit(rfr_for(1.0)))  # held
        dev.reappear()
        assert wait_for(lambda: forces(dev)[-1:] == [rfr_for(1.4)])
        assert wait_for(b.level_seen(0, 'activated'))
        assert forces(dev) == [rfr_for(1.0), rfr_for(1.4)]  # the latest once, none repeated
        assert b.node.health.errors['lost'] >= 1
        assert dev.servo.status().activation == 3  # not reactivated: the grasp went on


def test_fault_register_is_an_error_naming_the_fault(tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        dev.set_fault(14)
        assert wait_for(b.level_seen(2, 'gFLT 14: Major faults'))
        assert any('Overcurrent' in m for _, m in b.diagnostics)
        assert b.node.health.connected  # a fault is not a lost link


def test_a_controller_fault_is_a_warning_with_its_key(tmp_path: Any) -> None:
    """kFLT, the optional controller's fault: WARN, said in the message, the link going on."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        assert ('kFLT', '0') in b.node.diagnostic()[2]
        dev.set_controller_fault(9)
        assert wait_for(b.level_seen(1, "kFLT 9: the gripper's controller reports a fault"))
        assert ('kFLT', '9') in b.node.diagnostic()[2]
        b.command(0.8)
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])   # requests still written
        dev.set_controller_fault(0)
        assert wait_for(lambda: b.diagnostics[-1][0] == 0)


def test_refused_request_is_written_again_once(tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        dev.refuse_writes(1)
        b.command(0.8)
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])
        assert dev.refused == 1
        assert b.node.health.errors == {'refused': 1}
        assert wait_for(b.level_seen(1, 'write refused: the device answered Modbus exception '
                                        '6 (server device busy)'))
        time.sleep(0.2)
        assert forces(dev) == [rfr_for(0.8)]  # exactly once


def test_a_refused_status_read_names_the_modbus_exception(tmp_path: Any) -> None:
    """The library says 'Read failed' alone; the diagnostics name the device's answer."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        dev.refuse_reads(1, ExcCodes.ILLEGAL_ADDRESS)
        assert wait_for(b.level_seen(1, 'status read refused: the device answered Modbus '
                                        'exception 2 (illegal data address)'))
        assert b.node.health.errors == {'refused': 1}
        assert wait_for(lambda: b.diagnostics[-1][0] == 0)   # OK again, the link kept


def test_malformed_reply_is_a_warning_and_the_link_stays(tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        reads = dev.reads
        dev.corrupt_replies(1)
        assert wait_for(lambda: dev.corrupted == 1 and dev.reads > reads + 20)
        assert b.node.health.errors == {'malformed': 1}
        assert wait_for(b.level_seen(1, 'malformed'))
        assert b.node.health.connected


def test_short_status_replies_lose_the_link_and_the_bridge_connects_again(
        tmp_path: Any) -> None:
    """A reply too short for the status, mid-run and while connecting: no dead link thread."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        dev.short_replies(5)   # 3 in a row lose the link; the next 2 are its reconnections
        assert wait_for(lambda: dev.shortened == 5)
        assert wait_for(b.level_seen(3, 'the reply to the status read is unusable'))
        joints = len(b.joints)
        assert wait_for(lambda: b.node.health.connected and len(b.joints) > joints + 5)
        assert b.node._thread.is_alive()


def test_a_write_under_a_blocking_fault_is_written_once(tmp_path: Any) -> None:
    """The library raises on the fault in the reply to a write: the write went out."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        dev.set_fault(14)
        assert wait_for(b.level_seen(2, 'gFLT 14'))
        b.command(0.8)
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])
        time.sleep(0.3)
        assert forces(dev) == [rfr_for(0.8)]   # not written again at every slot
        assert 'refused' not in b.node.health.errors


def test_an_effort_command_with_an_empty_label_is_its_one_value(tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        layout = MultiArrayLayout(dim=[MultiArrayDimension(label='', size=1, stride=1)])
        b.effort.publish(Float64MultiArray(layout=layout, data=[0.8]))
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])


def test_a_gripper_that_loses_its_activation_is_activated_again(tmp_path: Any) -> None:
    """A power blip behind a live link: not another master; the reconnection activates it."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        b.command(0.8)
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])
        dev.power_cycle()
        assert wait_for(b.level_seen(3, 'lost its activation (gSTA 0)'))
        assert wait_for(lambda: dev.servo.status().activation == 3)
        assert wait_for(lambda: forces(dev)[-1:] == [rfr_for(0.8)] and len(forces(dev)) == 2)
        assert not any('another master' in m for _, m in b.diagnostics)


def test_without_activate_a_reset_gripper_is_an_error_and_no_write_floods(
        tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path, activate=False) as b:
        dev.servo.activate(instantly=True)
        assert wait_for(lambda: b.node.health.status is not None
                        and b.node.health.status.activation == 3)
        seen = len(b.diagnostics)
        dev.power_cycle()
        assert wait_for(lambda: any(lv == 2 and 'not activated (gSTA 0) and activate is false'
                                    in m for lv, m in b.diagnostics[seen:]))
        b.command(0.8)
        time.sleep(0.5)
        assert requests(dev) == [] and 'refused' not in b.node.health.errors


def test_a_late_reply_reopens_the_connection_and_the_link_goes_on(tmp_path: Any) -> None:
    """A reply later than reply_timeout: counted, and not read as the next request's."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path, reply_timeout=0.1) as b:
        dev.late_replies(0.15, 1)
        assert wait_for(lambda: dev.delayed == 1)
        assert wait_for(b.level_seen(1, 'the connection is opened again'))
        joints = len(b.joints)
        assert wait_for(lambda: len(b.joints) > joints + 20)
        b.command(0.8)
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])
        time.sleep(0.3)
        # The requests while the device stalls fail; none answered by a stale reply after it
        # (read as the next request's, late replies had made the link count as lost)
        assert b.node.health.errors.keys() == {'malformed'}
        assert b.node.health.errors['malformed'] <= 2
        assert b.node.health.connected and not b.node.health.foreign


def test_a_device_whose_replies_all_come_late_is_not_a_working_link(tmp_path: Any) -> None:
    """Every reply after reply_timeout: a lost link (STALE), not one working a reply behind."""
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path, reply_timeout=0.1) as b:
        seen = len(b.diagnostics)
        dev.late_replies(0.15, 12)
        assert wait_for(lambda: any(lv == 3 for lv, _ in b.diagnostics[seen:]))
        assert b.node.health.errors.get('lost', 0) >= 1


def test_a_second_bridge_on_the_device_is_refused(tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path):
        context = Context()
        rclpy.init(context=context)
        try:
            with pytest.raises(ConfigurationError, match='another bridge holds this gripper'):
                GraspStateRobotiqNode(context=context, node_name='second', parameter_overrides=[
                    Parameter('tcp_port', value=dev.port),
                    Parameter('lock_dir', value=str(tmp_path))])
        finally:
            context.try_shutdown()


def test_another_master_is_detected(tmp_path: Any) -> None:
    with device(FAR, activation_s=0.2) as dev, bridge(dev, tmp_path) as b:
        b.command(0.8)
        assert wait_for(lambda: forces(dev) == [rfr_for(0.8)])
        other = client(dev)  # a user's script on the same device, past the lock
        other.move(40, 255, 10, wait=False)
        other.disconnect()
        assert wait_for(b.level_seen(2, 'another master writes to the gripper'))
        time.sleep(0.2)
        assert forces(dev) == [rfr_for(0.8), 10]  # the bridge does not fight it
        assert b.node.commander.acknowledged == Request(255, 255, rfr_for(0.8))


def test_main_refuses_a_bad_parameter() -> None:
    assert main(['--ros-args', '-p', 'device_id:=0']) == 1
