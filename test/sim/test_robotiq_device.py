"""The simulated 2F-85 on Modbus RTU over TCP, driven by pyrobotiqgripper as a user would."""

import signal
import subprocess
import sys

from grasp_state_monitor.sim.robotiq_device import (
    command_registers,
    decode_command,
    status_registers,
)
from grasp_state_monitor.sim.robotiq_servo import current_count, force_limit, ServoStatus
from processes import running
from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ModbusException
from pymodbus.framer import FramerType
import pyrobotiqgripper as rq
import pytest
from robotiq_fixtures import client, device, FAR, free_port, rfr_for, wait_for


def test_register_layout_round_trips() -> None:
    from grasp_state_monitor.sim.robotiq_servo import ServoCommand

    cmd = ServoCommand(True, False, 17, 200, 3)
    assert decode_command(command_registers(cmd)) == cmd
    regs = status_registers(ServoStatus(True, True, 3, 2, 14, 255, 81, 40))
    assert regs == [0xB900, 0x0EFF, 0x5128]
    # kFLT: the fault byte's upper nibble, gFLT its lower one
    assert status_registers(ServoStatus(True, True, 3, 2, 14, 255, 81, 40), 9)[1] == 0x9EFF


def test_activate_close_and_read_with_pyrobotiqgripper() -> None:
    with device() as dev:
        gripper = client(dev)
        assert gripper.status()['gSTA'] == 0
        gripper.activate()  # waits for gSTA = 3: the activation takes 0.3 s simulated
        assert gripper.isActivated()
        assert dev.sim_time >= 0.3
        force = rfr_for(1.0)
        gripper.close(speed=128, force=force)  # waits until the motion ends
        status = gripper.status()
        assert status['gOBJ'] == rq.GOBJ_DETECTED_WHILE_CLOSING
        assert gripper.objectDetection() == rq.GOBJ_DETECTED_WHILE_CLOSING
        assert 60 <= status['gPO'] <= 100  # the rod at about a third of the stroke
        assert status['gPR'] == 255
        assert status['gCU'] == current_count(force_limit(force))
        assert dev.servo.pad_contacts('right')
        gripper.open(speed=255, force=force)
        status = gripper.status()
        assert status['gOBJ'] == rq.GOBJ_AT_POSITION and status['gPO'] <= 2
        gripper.disconnect()
    assert [w.command.position for w in dev.writes if w.command.go][-2:] == [255, 0]


def test_fault_register_reaches_the_client() -> None:
    with device(FAR) as dev:
        gripper = client(dev)
        gripper.activate()
        dev.set_fault(14)
        assert wait_for(lambda: dev.servo.status().fault == 14)
        with pytest.raises(rq.GripperFaultError, match='Overcurrent'):
            gripper.readStatus()
        assert gripper.status(refreshStatus=False)['gFLT'] == 14
        gripper.disconnect()


def test_controller_fault_reaches_the_client_and_the_gripper_goes_on() -> None:
    with device(FAR) as dev:
        gripper = client(dev)
        gripper.activate()
        dev.set_controller_fault(9)
        assert wait_for(lambda: gripper.status()['kFLT'] == 9)
        assert gripper.status(refreshStatus=False)['gFLT'] == 0
        gripper.move(100, 255, 10, wait=False)
        assert dev.writes[-1].command.position == 100
        with pytest.raises(ValueError, match='0-15'):
            dev.set_controller_fault(16)
        gripper.disconnect()


def test_refused_status_reads_are_errors_for_the_client() -> None:
    with device(FAR) as dev:
        gripper = client(dev)
        dev.refuse_reads(1)
        with pytest.raises(rq.GripperCommunicationError, match='Read failed'):
            gripper.readStatus()
        assert dev.refused == 1
        assert gripper.status()['gSTA'] == 0   # the next one is answered
        gripper.disconnect()


def test_refused_and_malformed_replies_are_errors_for_the_client() -> None:
    with device(FAR) as dev:
        gripper = client(dev)
        gripper.activate()
        before = len(dev.writes)
        dev.refuse_writes(1)
        with pytest.raises(rq.GripperCommunicationError):
            gripper.move(100, 255, 10, wait=False)
        assert len(dev.writes) == before and dev.refused == 1
        gripper.move(100, 255, 10, wait=False)
        assert dev.writes[-1].command.position == 100
        dev.corrupt_replies(1)
        modbus = ModbusTcpClient('127.0.0.1', port=dev.port, framer=FramerType.RTU,
                                 timeout=0.3, retries=0)
        modbus.connect()
        with pytest.raises(ModbusException):  # a frame with a bad CRC is dropped
            modbus.read_input_registers(2000, count=3, device_id=9)
        assert dev.corrupted == 1
        modbus.close()
        gripper.disconnect()


def test_disappears_and_comes_back_on_its_port() -> None:
    with device(FAR) as dev:
        gripper = client(dev)
        gripper.activate()
        dev.disappear()
        with pytest.raises((ModbusException, rq.RobotiqGripperError)):
            gripper.readStatus()
        dev.reappear()
        again = client(dev)
        assert again.isActivated()  # the gripper itself went on
        again.disconnect()


def test_wrong_device_id_gets_no_answer() -> None:
    with device(FAR) as dev:
        modbus = ModbusTcpClient('127.0.0.1', port=dev.port, framer=FramerType.RTU,
                                 timeout=0.3, retries=0)
        modbus.connect()
        reply = modbus.read_input_registers(2000, count=3, device_id=9)
        assert not reply.isError() and len(reply.registers) == 3
        try:
            answered = not modbus.read_input_registers(2000, count=3, device_id=3).isError()
        except ModbusException:
            answered = False
        assert not answered
        modbus.close()


def test_cli_starts_the_device_alone() -> None:
    port = free_port()
    cmd = [sys.executable, '-m', 'grasp_state_monitor.cli.sim', '--robotiq-device',
           '--port', str(port)]
    with running(cmd) as proc:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert f'127.0.0.1:{port}' in line
        gripper = rq.RobotiqGripper(connection_type=rq.GRIPPER_MODE_RTU_VIA_TCP,
                                    tcp_host='127.0.0.1', tcp_port=port)
        assert gripper.status()['gSTA'] == 0
        gripper.disconnect()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0


def test_cli_checks_the_port() -> None:
    out = subprocess.run([sys.executable, '-m', 'grasp_state_monitor.cli.sim',
                          '--robotiq-device', '--port', '0'], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2 and '--port must be' in out.stderr
