"""The TSF-85 over a serial port: a pseudo-terminal speaking its wire protocol.

The device side (:mod:`grasp_state_monitor.sim.tsf85_device`) frames its packets with
``pyrobotiqtactile``'s own ``build_command``; the client side is the real stack: pyserial
opening the pseudo-terminal, the library's ``RobotiqTactileSensor`` sending the autosend
command and its ``PacketParser`` decoding. No mock of the library.
"""

import math
import time

from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.sim.tsf85_device import SimulatedTsf85
from grasp_state_monitor.supervision.tactile import pad_contact, PadGeometry
from grasp_state_monitor.tsf85.link import (
    GYRO_SCALE,
    LinkSettings,
    TactileLink,
    TactileLinkError,
)
import numpy as np
from pyrobotiqtactile.protocol import COMMAND_AUTOSEND_SYNC
import pytest

#: A guard against a hang, not a speed bound (the device streams at 1 ms a packet).
GUARD_S = 120.0


@pytest.fixture(scope='module')
def grasp():
    return run_sensed_grasp(SensedStart(0.02, 0.3, force=120, speed=120, radius=0.01,
                                        shape='cylinder'))


def device_samples(run):
    """Per instant: the right fingertip's frame and IMU counts, the left one at rest."""
    rest = (np.zeros((7, 4), np.uint16), np.zeros(3, np.int16), np.zeros(3, np.int16))
    return [[(run.frames[i], run.gyro[i], run.accel[i]), rest] for i in range(len(run.t))]


def read_all(link, wanted, device=None):
    """Read until ``wanted`` samples (or the device is done and the port drained)."""
    got, start = [], time.monotonic()
    while len(got) < wanted and time.monotonic() - start < GUARD_S:
        batch = link.read()
        got += batch
        if device is not None and device.done.is_set() and not batch:
            break
    return got


def test_the_library_reads_every_frame_and_imu_sample_the_device_sends(grasp) -> None:
    samples = device_samples(grasp)
    with SimulatedTsf85(samples) as device, TactileLink(
            LinkSettings(device.port, period_ms=1)) as link:
        got = read_all(link, 2 * len(samples))
    assert device.commands[0] == COMMAND_AUTOSEND_SYNC      # the library's configure()
    right = [s for s in got if s.finger == 0]
    assert len(right) == len(samples) == len(got) // 2
    for i, s in enumerate(right):
        assert s.sensor_stamp == i
        np.testing.assert_array_equal(s.pressure_mn, grasp.frames[i])
        assert s.angular_velocity == pytest.approx(tuple(grasp.gyro[i] * GYRO_SCALE))
    assert [s.stamp_s for s in right] == sorted(s.stamp_s for s in right)
    # The frames the library decoded give the contacts the simulated pad's frames give.
    pad = PadGeometry()
    for i in range(0, len(right), 7):
        a = pad_contact(right[i].pressure_mn, pad, True)
        b = pad_contact(grasp.frames[i], pad, True)
        assert a == b or (math.isnan(a.x) and math.isnan(b.x))


def test_bytes_between_packets_are_skipped_and_a_force_map_is_applied(grasp) -> None:
    samples = device_samples(grasp)[:40]
    with SimulatedTsf85(samples, garbage=b'\x00\x55\xff') as device, TactileLink(
            LinkSettings(device.port, period_ms=1, pressure_scale=2.0)) as link:
        got = [s for s in read_all(link, 80) if s.finger == 0]
    assert len(got) == 40
    for i, s in enumerate(got):
        expected = np.clip(grasp.frames[i].astype(float) * 2.0, 0, 65535)
        np.testing.assert_array_equal(s.pressure_mn, expected.astype(np.uint16))


def test_a_device_that_disappears_is_a_named_error_after_its_samples(grasp) -> None:
    samples = device_samples(grasp)
    with SimulatedTsf85(samples, vanish_after=10) as device:
        link = TactileLink(LinkSettings(device.port, period_ms=1))
        link.connect()
        got = []
        gone = f'TSF-85 on {device.port}: the device disappeared'
        with pytest.raises(TactileLinkError, match=gone):
            start = time.monotonic()
            while time.monotonic() - start < GUARD_S:
                got += link.read()
        assert len([s for s in got if s.finger == 0]) == 10     # nothing read was lost
        with pytest.raises(TactileLinkError, match='the link is not open'):
            link.read()


def test_a_port_that_cannot_be_opened_is_a_named_error(tmp_path) -> None:
    port = str(tmp_path / 'ttyUSB9')
    with pytest.raises(TactileLinkError, match=f'TSF-85 on {port}: cannot open the serial '
                                               'link'):
        TactileLink(LinkSettings(port)).connect()


def _flip_field_byte(i, packet):
    """Damage every fifth packet's first field byte up to 35 (a static field: type 0x90)."""
    if i % 5 != 4 or i > 35:
        return packet
    return packet[:4] + bytes([packet[4] ^ 0x80]) + packet[5:]


def _cut_short(i, packet):
    """Lose the last 10 bytes of packet 7; its length byte still says the whole."""
    return packet[:-10] if i == 7 else packet


def test_damaged_packets_are_dropped_and_counted_not_read_as_frames(grasp) -> None:
    """A damaged field byte, or a packet cut short (it swallows the next one): dropped."""
    samples = device_samples(grasp)[:40]
    with SimulatedTsf85(samples, damage=_flip_field_byte) as device, TactileLink(
            LinkSettings(device.port, period_ms=1)) as link:
        got = [s for s in read_all(link, 2 * 33) if s.finger == 0]
    assert link.malformed == 7
    assert link.last_problem == 'byte 4 (0x90) is no field the sensor sends'
    assert [s.sensor_stamp for s in got] == [i for i in range(40) if i % 5 != 4 or i > 35]
    for s in got:
        np.testing.assert_array_equal(s.pressure_mn, grasp.frames[s.sensor_stamp])
    with SimulatedTsf85(samples, damage=_cut_short) as device, TactileLink(
            LinkSettings(device.port, period_ms=1)) as link:
        got = [s for s in read_all(link, 2 * 38) if s.finger == 0]
    assert link.malformed == 1
    assert [s.sensor_stamp for s in got] == [i for i in range(40) if i not in (7, 8)]
