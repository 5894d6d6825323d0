"""The TSF-85's serial link: packets, through ``pyrobotiqtactile``'s parser, to pad samples.

The sensor (``pyrobotiqtactile`` 0.1.2, its :mod:`pyrobotiqtactile.protocol`) speaks
115200-baud packets of a 4-byte header (0x9A, a CRC placeholder, the command, the data
length) and fields of a type-and-finger byte followed by big-endian values: the 28 static
taxels (uint16), the dynamic channel, the accelerometer and the gyroscope (int16 x 3), the
sensor's timestamp (uint64). :class:`TactileLink` opens the port with the library's
:class:`~pyrobotiqtactile.RobotiqTactileSensor` (pyserial), sends the autosend command
(``period_ms``), and feeds the bytes it reads to the library's
:class:`~pyrobotiqtactile.protocol.PacketParser`; after each packet, every fingertip the
packet carried a field of gives one :class:`PadSample`:

* ``pressure_mn``: the 7 x 4 frame, each count times ``pressure_scale`` (mN per count: the
  force map a user calibrates; 1 publishes the counts as they are), rounded and clipped to
  uint16 (65535: saturated), or None when the packet carried no static field;
* ``angular_velocity`` (rad/s, ``gyro_scale`` per count) and ``linear_acceleration``
  (m/s^2, ``accel_scale`` per count) in the IMU's frame, or None without those fields;
* ``stamp_s``: the host's clock when the packet was parsed (s), ``sensor_stamp`` the
  sensor's own counter.

A packet whose fields do not fill it exactly, or name a field type or fingertip the sensor
does not send (:func:`packet_problem`: bytes lost or damaged on the line), is dropped and
counted (:attr:`TactileLink.malformed`); the protocol has no checksum, so a damaged value
inside a well-formed packet cannot be told. A port that cannot be opened, or that
disappears (the USB cable pulled: pyserial's read fails or returns no data on a ready
port), raises :class:`TactileLinkError` naming the port; the samples read before it were
already returned.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
import time
from typing import Any

from grasp_state_monitor.errors import GraspStateError
import numpy as np
from numpy.typing import NDArray
from pyrobotiqtactile import RobotiqTactileSensor  # type: ignore[import-untyped]
from pyrobotiqtactile.protocol import (  # type: ignore[import-untyped]
    COMMAND_AUTOSEND_ASYNC,
    COMMAND_AUTOSEND_SYNC,
    COMMAND_READ_SENSORS,
    HEADER_SIZE,
    SENSOR_ACCELEROMETER,
    SENSOR_DYNAMIC_TACTILE,
    SENSOR_GYROSCOPE,
    SENSOR_MAGNETOMETER,
    SENSOR_STATIC_TACTILE,
    SENSOR_TEMPERATURE,
    SENSOR_TIMESTAMP,
    STATIC_TACTILE_COLS,
    STATIC_TACTILE_ROWS,
    STATIC_TACTILE_SIZE,
)

__all__ = [
    'ACCEL_SCALE',
    'GYRO_SCALE',
    'LinkSettings',
    'PadSample',
    'TactileLink',
    'TactileLinkError',
    'packet_problem',
]

#: Default rad/s per gyroscope count: int16 over +-2000 deg/s (a stated MEMS full scale;
#: the sensor's datasheet or a calibration gives yours).
GYRO_SCALE = math.radians(2000.0) / 32768.0
#: Default m/s^2 per accelerometer count: int16 over +-16 g (stated likewise).
ACCEL_SCALE = 16.0 * 9.80665 / 32768.0
#: A frame's full scale (counts; the monitor refuses a saturated taxel).
FULL_SCALE = 65535
#: The commands of the packets that carry sensor fields.
DATA_COMMANDS = (COMMAND_READ_SENSORS, COMMAND_AUTOSEND_SYNC, COMMAND_AUTOSEND_ASYNC)
#: Bytes of each field's values after its type-and-finger byte, by field type.
FIELD_BYTES = {SENSOR_STATIC_TACTILE: 2 * STATIC_TACTILE_SIZE, SENSOR_DYNAMIC_TACTILE: 2,
               SENSOR_ACCELEROMETER: 6, SENSOR_GYROSCOPE: 6, SENSOR_MAGNETOMETER: 6,
               SENSOR_TEMPERATURE: 2, SENSOR_TIMESTAMP: 8}


def packet_problem(packet: bytes, fingers: int = 2) -> str | None:
    """Return why a sensor-data packet is malformed, None if its fields fill it exactly.

    The protocol's CRC byte is a placeholder, so a damaged value cannot be told; a damaged
    field byte or length can: every field must be of a type the sensor sends, for one of
    ``fingers`` fingertips, and the fields must end where the packet's length says.

    >>> packet_problem(bytes([0x9A, 0, 0x58, 7, 0x40, 0, 1, 0, 2, 0, 3]))
    >>> packet_problem(bytes([0x9A, 0, 0x58, 3, 0x40, 0, 1]))
    'a gyroscope field at byte 4 needs 6 bytes, the packet holds 2'
    """
    data, at = packet[HEADER_SIZE:], 0
    while at < len(data):
        head = data[at]
        size = FIELD_BYTES.get(head & 0xF0)
        where = HEADER_SIZE + at
        if size is None:
            return f'byte {where} (0x{head:02X}) is no field the sensor sends'
        if (head >> 2) & 0x03 >= fingers:
            return f'byte {where} (0x{head:02X}) names fingertip {(head >> 2) & 0x03}'
        if at + 1 + size > len(data):
            return (f'a {_FIELD_NAMES[head & 0xF0]} field at byte {where} needs {size} bytes, '
                    f'the packet holds {len(data) - at - 1}')
        at += 1 + size
    return None


_FIELD_NAMES = {SENSOR_STATIC_TACTILE: 'static tactile', SENSOR_DYNAMIC_TACTILE: 'dynamic',
                SENSOR_ACCELEROMETER: 'accelerometer', SENSOR_GYROSCOPE: 'gyroscope',
                SENSOR_MAGNETOMETER: 'magnetometer', SENSOR_TEMPERATURE: 'temperature',
                SENSOR_TIMESTAMP: 'timestamp'}


class TactileLinkError(GraspStateError, RuntimeError):
    """The TSF-85's serial link failed: the port cannot be opened, or it disappeared."""


@dataclass(frozen=True)
class LinkSettings:
    """How the sensor is read (units in the names' docs).

    Attributes:
        port: Serial device (e.g. /dev/ttyUSB0).
        period_ms: The sensor's autosend period (ms, 0-255).
        pressure_scale: mN per static taxel count (the calibrated force map).
        gyro_scale: rad/s per gyroscope count.
        accel_scale: m/s^2 per accelerometer count.
        timeout: Serial read timeout (s).
        fingers: Fingertips on the hub (the library's ``num_fingers``).
    """

    port: str
    period_ms: int = 10
    pressure_scale: float = 1.0
    gyro_scale: float = GYRO_SCALE
    accel_scale: float = ACCEL_SCALE
    timeout: float = 0.05
    fingers: int = 2


@dataclass(frozen=True)
class PadSample:
    """One fingertip's fields of one packet (module docstring); None: not in the packet."""

    finger: int
    stamp_s: float
    sensor_stamp: int
    pressure_mn: NDArray[np.uint16] | None
    angular_velocity: tuple[float, float, float] | None
    linear_acceleration: tuple[float, float, float] | None


class TactileLink:
    """The TSF-85 on a serial port (module docstring); a context manager.

    Args:
        settings: Port and scales.
        clock: The host clock stamping the samples (s), ``time.time`` by default.
    """

    def __init__(self, settings: LinkSettings, clock: Callable[[], float] = time.time) -> None:
        self.settings = settings
        self._clock = clock
        self._sensor: Any = None
        self._seen: list[tuple[Any, Any, Any, int]] = []
        #: Malformed packets dropped (:func:`packet_problem`), and the latest one's problem.
        self.malformed = 0
        self.last_problem = ''

    def __enter__(self) -> TactileLink:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def connect(self) -> None:
        """Open the port and start the sensor's stream (the autosend command)."""
        s = self.settings
        sensor = RobotiqTactileSensor(port=s.port, timeout=s.timeout, num_fingers=s.fingers)
        try:
            sensor.connect()
            sensor.configure(update_period_ms=s.period_ms, synchronous=True)
        except Exception as exc:  # pyserial's SerialException, OSError, the library's own
            sensor.close()
            raise TactileLinkError(f'TSF-85 on {s.port}: cannot open the serial link: '
                                   f'{type(exc).__name__}: {exc}') from exc
        self._sensor = sensor
        self._seen = [self._fields(f) for f in sensor.parser.fingers]

    def close(self) -> None:
        """Close the port (idempotent)."""
        if self._sensor is not None:
            try:
                self._sensor.close()
            finally:
                self._sensor = None

    def read(self) -> list[PadSample]:
        """Read what the port holds (waiting up to ``timeout``); return its pad samples.

        Raises:
            TactileLinkError: if the link is not open or the device disappeared.
        """
        sensor = self._sensor
        if sensor is None:
            raise TactileLinkError(f'TSF-85 on {self.settings.port}: the link is not open')
        try:
            port = sensor.serial_port
            data = port.read(max(int(port.in_waiting), 1))
        except Exception as exc:  # pyserial raises SerialException (an OSError) on EIO
            self.close()
            raise TactileLinkError(f'TSF-85 on {self.settings.port}: the device disappeared '
                                   f'({type(exc).__name__}: {exc})') from exc
        out: list[PadSample] = []
        for packet in sensor.parser.feed(data):
            if packet[2] not in DATA_COMMANDS:
                continue   # an answer (the version), not sensor fields
            problem = packet_problem(packet, self.settings.fingers)
            if problem is not None:
                self.malformed += 1
                self.last_problem = problem
                continue
            updated = sensor.parser.parse_sensor_packet(packet)
            stamp = self._clock()
            for finger, flag in enumerate(updated):
                if flag:
                    out.append(self._sample(finger, stamp))
            sensor.parser.clear_updated_flags()
        return out

    @staticmethod
    def _fields(frame: Any) -> tuple[Any, Any, Any, int]:
        """Return a finger's field lists (the parser assigns a new list per field it reads)."""
        return frame.static_tactile, frame.gyroscope, frame.accelerometer, frame.timestamp

    def _sample(self, finger: int, stamp: float) -> PadSample:
        """Return the fields of ``finger`` that the last packet carried (new list objects)."""
        s = self.settings
        frame = self._sensor.parser.fingers[finger]
        static, gyro, accel, sensor_stamp = self._fields(frame)
        seen = self._seen[finger]
        self._seen[finger] = (static, gyro, accel, sensor_stamp)
        pressure = None
        if static is not seen[0]:
            mn = np.rint(np.asarray(static, dtype=float) * s.pressure_scale)
            pressure = np.clip(mn, 0, FULL_SCALE).astype(np.uint16).reshape(
                STATIC_TACTILE_ROWS, STATIC_TACTILE_COLS)
        return PadSample(finger, stamp, int(sensor_stamp), pressure,
                         _scaled(gyro, s.gyro_scale) if gyro is not seen[1] else None,
                         _scaled(accel, s.accel_scale) if accel is not seen[2] else None)


def _scaled(counts: list[int], scale: float) -> tuple[float, float, float]:
    return (counts[0] * scale, counts[1] * scale, counts[2] * scale)
