"""The bridge's link to the simulated 2F-85 (robotiq/link.py), pyrobotiqgripper underneath."""

from collections.abc import Iterator
import contextlib
import time

from grasp_state_monitor.robotiq.link import ACTIVATION_POLL_S, GripperLink, LinkRefusedError
from grasp_state_monitor.sim.robotiq_device import RobotiqDevice
import pytest
from robotiq_fixtures import device, FAR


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
                r'progress, after \d+ status reads 20 ms apart\)')):
            link.activate(timeout_s=0.3)
        assert dev.requests - before <= 3 + (time.monotonic() - start) / ACTIVATION_POLL_S + 2
