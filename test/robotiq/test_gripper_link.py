"""The bridge's link to the simulated 2F-85 (robotiq/link.py), pyrobotiqgripper underneath."""

from collections.abc import Iterator
import contextlib
import re
import time

from grasp_state_monitor.robotiq.link import (
    ACTIVATION_POLL_S,
    GripperLink,
    LinkLostError,
    LinkRefusedError,
    modbus_exception_name,
    Request,
)
from grasp_state_monitor.sim.robotiq_device import RobotiqDevice
from pymodbus.constants import ExcCodes
import pytest
from robotiq_fixtures import device, FAR, wait_for


@contextlib.contextmanager
def linked(dev: RobotiqDevice) -> Iterator[GripperLink]:
    link = GripperLink('', '127.0.0.1', dev.port, dev.device_id)
    link.connect()
    try:
        yield link
    finally:
        link.close()


def test_activation_polls_at_its_period() -> None:
    """The library's loop read again at each reply: 3,500-8,000 requests a second."""
    with device(FAR, activation_s=0.5) as dev, linked(dev) as link:
        before, start = dev.requests, time.monotonic()
        status = link.activate()
        served, took = dev.requests - before, time.monotonic() - start
    assert status.activation == 3
    # the status read first, the write, then a read per period, the last read
    assert served <= 3 + took / ACTIVATION_POLL_S + 2
    assert served / took < 1.5 / ACTIVATION_POLL_S


def test_an_activation_that_does_not_complete_is_named() -> None:
    with device(FAR, activation_s=1e9) as dev, linked(dev) as link:
        before, start = dev.requests, time.monotonic()
        with pytest.raises(LinkRefusedError, match=(
                r'the activation did not complete within 0.3 s \(gSTA 1: activation in '
                r'progress, after \d+ status reads 20 ms apart\); a 2F-85 opens and closes '
                r'fully to activate: check that nothing stops its fingers')):
            link.activate(timeout_s=0.3)
        assert dev.requests - before <= 3 + (time.monotonic() - start) / ACTIVATION_POLL_S + 2


def test_the_status_carries_kflt_apart_from_gflt() -> None:
    with device(FAR) as dev, linked(dev) as link:
        dev.set_controller_fault(9)
        dev.set_fault(14)
        assert wait_for(lambda: link.read().controller_fault == 9)
        status = link.read()
        assert (status.fault, status.controller_fault) == (14, 9)


def test_a_refused_status_read_names_the_modbus_exception() -> None:
    """The library says 'Read failed' alone."""
    with device(FAR) as dev, linked(dev) as link:
        dev.refuse_reads(1, ExcCodes.ILLEGAL_ADDRESS)
        with pytest.raises(LinkRefusedError, match=re.escape(
                'the device answered Modbus exception 2 (illegal data address)')):
            link.read()
        assert dev.refused == 1
        assert link.read().activation == 0   # the next read is answered


def test_a_refused_write_names_the_modbus_exception() -> None:
    with device(FAR, activation_s=0.05) as dev, linked(dev) as link:
        link.activate()
        dev.refuse_writes(1, ExcCodes.DEVICE_BUSY)
        with pytest.raises(LinkRefusedError, match=re.escape(
                'the device answered Modbus exception 6 (server device busy)')):
            link.write(Request(255, 255, 10))
        assert link.write(Request(255, 255, 10)).request_echo == 255


def test_a_refused_status_read_while_connecting_is_named() -> None:
    with device(FAR) as dev:
        dev.refuse_reads(1, ExcCodes.DEVICE_FAILURE)
        link = GripperLink('', '127.0.0.1', dev.port, dev.device_id)
        with pytest.raises(LinkLostError, match=re.escape(
                'cannot connect: the device answered Modbus exception 4 (server device '
                'failure)')):
            link.connect()
        assert not link.connected


@pytest.mark.parametrize(('code', 'name'), [(1, 'illegal function'), (3, 'illegal data value'),
                                            (11, 'gateway target device failed to respond'),
                                            (9, 'not an exception code')])
def test_modbus_exception_names(code: int, name: str) -> None:
    assert modbus_exception_name(code).startswith(name)


def test_an_activation_after_one_that_timed_out_starts_anew() -> None:
    """After a time-out rACT stays set: without a reset, no rising edge, no new activation."""
    with device(FAR, activation_s=1e9) as dev, linked(dev) as link:
        with pytest.raises(LinkRefusedError, match=r'did not complete within 0\.2 s'):
            link.activate(timeout_s=0.2)
        dev.servo.activation_s = 0.05      # whatever held it is gone
        status = link.activate(timeout_s=2.0)
    assert status.activation == 3
