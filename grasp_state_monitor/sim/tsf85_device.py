"""A simulated Robotiq TSF-85 on a pseudo-terminal: the sensor's wire protocol, as it speaks.

:class:`SimulatedTsf85` opens a pseudo-terminal pair and serves, on its controlling side,
what a TSF-85 hub sends over its USB serial link, so that a client opens the other side
(:attr:`SimulatedTsf85.port`) with pyserial exactly as it opens ``/dev/ttyUSB0``. The
packets are built with ``pyrobotiqtactile``'s own framing
(:meth:`~pyrobotiqtactile.protocol.PacketParser.build_command`: 0x9A, the CRC placeholder,
the command, the data length) around the sensor's fields (a type-and-finger byte, then
big-endian values: 28 static taxels as uint16, the accelerometer and the gyroscope as int16
x 3, the sensor's timestamp as uint64), so the library's parser is what reads them. The
device answers the autosend command (0x58 / 0x59, its period in ms) by streaming one packet
per period with every fingertip's next sample, and the version request (0xE3).

For tests: ``garbage`` bytes between packets (no start byte: the parser skips them),
``vanish_after`` packets after which the device closes its side (a pulled USB cable), and a
``gate`` event the stream waits for (so that subscribers over DDS can match first). The
samples are given as counts: per instant, per fingertip ``(pressure (7, 4) uint16, gyro
int16 x 3, accel int16 x 3)``. This module does not import the numerical core.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import contextlib
import fcntl
import os
import select
import struct
import termios
import threading
import time
import tty

import numpy as np
from pyrobotiqtactile.protocol import (  # type: ignore[import-untyped]
    COMMAND_AUTOSEND_ASYNC,
    COMMAND_AUTOSEND_SYNC,
    COMMAND_GET_VERSION,
    PacketParser,
    SENSOR_ACCELEROMETER,
    SENSOR_GYROSCOPE,
    SENSOR_STATIC_TACTILE,
    SENSOR_TIMESTAMP,
)

__all__ = ['FingerCounts', 'SimulatedTsf85', 'sensor_packet']

#: One fingertip's sample: pressure counts (7, 4), gyroscope and accelerometer counts (3).
FingerCounts = tuple[np.ndarray, np.ndarray, np.ndarray]
#: What the simulated hub answers to a version request.
VERSION = b'TSF85-SIM 0.1'


def _field(kind: int, finger: int, values: bytes) -> bytes:
    """One field: the type (high nibble) and finger (bits 2-3) byte, then its values."""
    return bytes([kind | (finger << 2)]) + values


def sensor_packet(fingers: Sequence[FingerCounts], stamp: int,
                  command: int = COMMAND_AUTOSEND_SYNC) -> bytes:
    """Return one sensor packet with every fingertip's fields (the library's framing).

    >>> p = sensor_packet([(np.zeros((7, 4), np.uint16), np.zeros(3, np.int16),
    ...                     np.zeros(3, np.int16))], 5)
    >>> p[0], len(p)
    (154, 84)
    """
    data = b''
    for i, (pressure, gyro, accel) in enumerate(fingers):
        data += _field(SENSOR_STATIC_TACTILE, i, np.asarray(pressure, '>u2').tobytes())
        data += _field(SENSOR_ACCELEROMETER, i, np.asarray(accel, '>i2').tobytes())
        data += _field(SENSOR_GYROSCOPE, i, np.asarray(gyro, '>i2').tobytes())
        data += _field(SENSOR_TIMESTAMP, i, int(stamp).to_bytes(8, 'big'))
    return bytes(PacketParser.build_command(command, data))


class SimulatedTsf85:
    """A TSF-85 hub on a pseudo-terminal (module docstring); a context manager.

    Args:
        samples: Per instant, per fingertip, the counts to send.
        garbage: Bytes written before every packet (must not hold 0x9A).
        vanish_after: Packets after which the device closes its side (None: never).
        gate: The stream starts once this event is set (None: at the autosend command).
        damage: Changes packet ``i``'s bytes before they are sent (``damage(i, packet)``:
            bytes damaged or lost on the line), None to send them as they are.
    """

    def __init__(self, samples: Sequence[Sequence[FingerCounts]], garbage: bytes = b'',
                 vanish_after: int | None = None, gate: threading.Event | None = None,
                 damage: Callable[[int, bytes], bytes] | None = None) -> None:
        if 0x9A in garbage:
            raise ValueError('garbage: must not hold the start byte 0x9A')
        self.samples = list(samples)
        self.garbage = garbage
        self.vanish_after = vanish_after
        self.gate = gate
        self.damage = damage
        self.sent = 0
        self.commands: list[int] = []
        self.done = threading.Event()
        master, slave = os.openpty()
        tty.setraw(slave)
        self._master, self._slave = master, slave
        self.port = os.ttyname(slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name='tsf85-sim', daemon=True)

    def __enter__(self) -> SimulatedTsf85:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop serving and close both sides of the pseudo-terminal (idempotent)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        for fd in (self._master, self._slave):
            if fd >= 0:
                with contextlib.suppress(OSError):     # the device side may be closed
                    os.close(fd)
        self._master = self._slave = -1

    def _serve(self) -> None:
        parser = PacketParser()
        period, next_at = None, 0.0
        while not self._stop.is_set() and self._master >= 0:
            gated = self.gate is not None and not self.gate.is_set()
            wait = 0.01 if period is None or gated else max(0.0, next_at - time.monotonic())
            ready, _, _ = select.select([self._master], [], [], wait)
            if ready:
                for packet in parser.feed(os.read(self._master, 256)):
                    period = self._command(packet, period)
                    next_at = time.monotonic()
            if gated:
                next_at = time.monotonic()      # the stream is paced from the gate on
                continue
            if period is not None and time.monotonic() >= next_at:
                next_at += period
                if not self._send_next():
                    return

    def _command(self, packet: bytes, period: float | None) -> float | None:
        """Answer one command packet; return the streaming period (s) now in force."""
        command = packet[2]
        self.commands.append(command)
        if command in (COMMAND_AUTOSEND_SYNC, COMMAND_AUTOSEND_ASYNC) and len(packet) > 4:
            return max(packet[4], 1) * 1e-3
        if command == COMMAND_GET_VERSION:
            os.write(self._master, PacketParser.build_command(COMMAND_GET_VERSION, VERSION))
        return period

    def _drained(self, longest_s: float = 5.0, settle_s: float = 0.1) -> None:
        """Wait (at most ``longest_s``) until the client has read every byte sent.

        A pseudo-terminal drops what its client has not read when the device side closes;
        the test of a vanishing device wants the samples sent before it (a real cable pull
        may lose some). The kernel moves written bytes to the client's side on a work queue,
        so an empty client queue means "all read" only once it has stayed empty for
        ``settle_s`` (s).
        """
        deadline = time.monotonic() + longest_s
        empty_since = None
        while time.monotonic() < deadline:
            now = time.monotonic()
            if self._client_queue() > 0:
                empty_since = None
            elif empty_since is None:
                empty_since = now
            elif now - empty_since >= settle_s:
                return
            time.sleep(0.005)

    def _client_queue(self) -> int:
        """Return the bytes waiting on the client's side of the pseudo-terminal."""
        return int(struct.unpack('i', fcntl.ioctl(self._slave, termios.FIONREAD,
                                                  b'\0\0\0\0'))[0])

    def _send_next(self) -> bool:
        """Send the next sample's packet; False once every sample is sent or it vanished."""
        if self.vanish_after is not None and self.sent >= self.vanish_after:
            self._drained()
            os.close(self._master)
            self._master = -1
            self.done.set()
            return False
        if self.sent >= len(self.samples):
            self.done.set()
            return False
        packet = sensor_packet(self.samples[self.sent], self.sent)
        if self.damage is not None:
            packet = self.damage(self.sent, packet)
        os.write(self._master, self.garbage + packet)
        self.sent += 1
        return True
