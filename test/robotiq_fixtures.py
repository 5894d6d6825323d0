"""Helpers of the tests of the simulated 2F-85 on Modbus: a free port, a device, a client."""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import socket
import time
import warnings

from grasp_state_monitor.sim.robotiq_device import RobotiqDevice
from grasp_state_monitor.sim.robotiq_servo import (
    force_limit,
    GripperObject,
    object_on_pad,
    RobotiqServo,
)
import pyrobotiqgripper as rq

#: A rod on the right pad that a closing from open meets at about a third of the stroke.
ROD = object_on_pad(0.25, 0.03, -0.24, 0.01, 'cylinder')
FAR = GripperObject((1.0, 1.0, 1.0))


def free_port() -> int:
    """Return a TCP port of 127.0.0.1 that was free a moment ago (a bind to port 0)."""
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


def rfr_for(torque: float) -> int:
    """Return the rFR whose force limit is nearest ``torque`` (N m)."""
    return min(range(256), key=lambda c: abs(force_limit(c) - torque))


@contextlib.contextmanager
def device(obj: GripperObject = ROD, *, activation_s: float = 0.3,
           paused: bool = False) -> Iterator[RobotiqDevice]:
    """Yield a started simulated 2F-85, open (driver at 0), not activated."""
    servo = RobotiqServo(obj, damping=0.05, activation_s=activation_s)
    servo.place(0.0, 0.0)
    with RobotiqDevice(servo, free_port(), paused=paused) as dev:
        yield dev


def client(dev: RobotiqDevice) -> rq.RobotiqGripper:
    """Return a pyrobotiqgripper client of ``dev``, as a user connects over RTU-over-TCP."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)  # its status history starts empty
        return rq.RobotiqGripper(connection_type=rq.GRIPPER_MODE_RTU_VIA_TCP,
                                 tcp_host='127.0.0.1', tcp_port=dev.port)


def wait_for(predicate: Callable[[], bool], timeout_s: float = 20.0) -> bool:
    """Poll ``predicate`` every 5 ms until it holds or ``timeout_s`` passed; return it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()
