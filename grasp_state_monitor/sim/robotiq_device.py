"""A simulated Robotiq 2F-85 on Modbus: RTU framing over TCP on 127.0.0.1, MuJoCo behind it.

The device a user's driver talks to (``pyrobotiqgripper`` with ``connection_type
RTU_VIA_TCP``, as through a UR controller's RS-485 tunnel), backed by
:class:`~grasp_state_monitor.sim.robotiq_servo.RobotiqServo` in real time. It answers
function codes 3 and 4 (read holding / input registers), 6 and 16 (write) and 23 (read and
write in one request) at the gripper's device id (default 9), with the register map of the
Robotiq manual (bit fields of each 16-bit register, ``+`` joining them)::

     reg   command (written)                          reg   status (read)
    1000   rARD<<13 + rATR<<12 + rGTO<<11 + rACT<<8   2000  gOBJ<<14 + gSTA<<12 + gGTO<<11
                                                            + gACT<<8
    1001   rPR (low byte)                             2001  kFLT<<12 + gFLT<<8 + gPR
    1002   rSP<<8 + rFR                               2002  gPO<<8 + gCU

A write takes effect at once (the servo's :meth:`~RobotiqServo.set_command`); the status is
the servo's at the moment of the read. The simulation runs on its own thread at the wall
clock's pace, or at a fraction ``rate`` of it (:attr:`RobotiqDevice.realtime_factor` says
how far a loaded machine lags),
and can start paused (a grasp set up, waiting for the loop to be ready).

kFLT is the fault of an optional controller between the master and the gripper; the device
reports 0 unless a test sets one (:meth:`RobotiqDevice.set_controller_fault`).

What a test can do to it (each recorded): set gFLT (:meth:`RobotiqDevice.set_fault`) or kFLT
(:meth:`~RobotiqDevice.set_controller_fault`), refuse
the next writes or status reads with a Modbus exception (:meth:`~RobotiqDevice.refuse_writes`,
:meth:`~RobotiqDevice.refuse_reads`), send
malformed replies (:meth:`~RobotiqDevice.corrupt_replies`: the CRC of the frame broken;
:meth:`~RobotiqDevice.short_replies`: a status read answered with one register;
:meth:`~RobotiqDevice.late_replies`: replies sent late),
disappear (:meth:`~RobotiqDevice.disappear`: the server closed, its connections dropped)
and come back (:meth:`~RobotiqDevice.reappear`, on the same port). Every accepted write is
logged with the simulated and the wall time (:attr:`RobotiqDevice.writes`), the requests
that reach it are counted (:attr:`RobotiqDevice.requests`, whatever their answer), and so are
the open connections (a second master on the line shows there).

``grasp-state-sim --robotiq-device --port N`` runs one alone (:func:`serve`). Times in s.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass
import logging
import threading
import time
from typing import Any

from grasp_state_monitor.sim.robotiq_servo import RobotiqServo, ServoCommand, ServoStatus
from pymodbus.constants import ExcCodes
from pymodbus.framer import FramerType
from pymodbus.framer.rtu import FramerRTU
from pymodbus.pdu import ModbusPDU
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

__all__ = ['COMMAND_ADDRESS', 'STATUS_ADDRESS', 'RegisterWrite', 'RobotiqDevice',
           'command_registers', 'decode_command', 'serve', 'status_registers']

#: First command (holding) and status (input) register.
COMMAND_ADDRESS = 1000
STATUS_ADDRESS = 2000
#: Simulated time the device lets pass in one go before it answers requests again (s).
MAX_CHUNK_S = 0.005
#: Wall-clock period of the simulation thread's pacing (s).
PACE_S = 0.0005
_LOG = logging.getLogger(__name__)


def command_registers(cmd: ServoCommand) -> list[int]:
    """Return registers 1000-1002 holding a command.

    >>> command_registers(ServoCommand(True, True, 255, 128, 64))
    [2304, 255, 32832]
    """
    return [(int(cmd.go) << 11) | (int(cmd.act) << 8), cmd.position & 0xFF,
            ((cmd.speed & 0xFF) << 8) | (cmd.force & 0xFF)]


def decode_command(registers: list[int]) -> ServoCommand:
    """Return the command that registers 1000-1002 hold (rATR and rARD are not simulated).

    >>> decode_command([2304, 255, 32832])
    ServoCommand(act=True, go=True, position=255, speed=128, force=64)
    """
    action, position, speed_force = registers
    return ServoCommand(bool(action >> 8 & 1), bool(action >> 11 & 1), position & 0xFF,
                        speed_force >> 8 & 0xFF, speed_force & 0xFF)


def status_registers(status: ServoStatus, controller_fault: int = 0) -> list[int]:
    """Return registers 2000-2002 reporting a status, and kFLT ``controller_fault`` (0-15)."""
    return [(status.object_status << 14) | (status.activation << 12)
            | (int(status.going) << 11) | (int(status.activated) << 8),
            ((controller_fault & 0x0F) << 12) | ((status.fault & 0x0F) << 8)
            | (status.request_echo & 0xFF),
            ((status.position & 0xFF) << 8) | (status.current & 0xFF)]


@dataclass(frozen=True)
class RegisterWrite:
    """One accepted write.

    Attributes:
        sim_time: Simulated time of the write (s).
        wall_time: ``time.monotonic()`` of the write (s).
        command: The command registers after it.
        function_code: 6, 16 or 23.
    """

    sim_time: float
    wall_time: float
    command: ServoCommand
    function_code: int


class RobotiqDevice:
    """The simulated gripper's Modbus server (module docstring); a context manager.

    Args:
        servo: The simulated gripper (placed, its command set as it is when the device
            starts).
        port: TCP port on 127.0.0.1.
        device_id: Modbus device id.
        paused: Start with the simulation paused (:meth:`resume` starts it).
        on_step: Called on the device's thread after each MuJoCo step, with the servo.
        rate: Simulated s per wall-clock s (1: real time; below 1 a slowed-down gripper,
            whose every latency counts that much less in simulated time).
    """

    def __init__(self, servo: RobotiqServo, port: int, device_id: int = 9,
                 paused: bool = False,
                 on_step: Callable[[RobotiqServo], None] | None = None,
                 rate: float = 1.0) -> None:
        if not rate > 0.0:
            raise ValueError(f'rate: must be > 0 (got {rate!r})')
        self.rate = rate
        self.servo = servo
        self.port = port
        self.device_id = device_id
        self.writes: list[RegisterWrite] = []
        self.requests = 0
        self.reads = 0
        self.refused = 0
        self.corrupted = 0
        self.connections = 0
        self._paused = paused
        self._on_step = on_step
        self._refuse: list[ExcCodes] = []
        self._refuse_reads: list[ExcCodes] = []
        self._controller_fault = 0
        self._corrupt = 0
        self._short = 0
        self.shortened = 0
        self._late, self._late_s = 0, 0.0
        self.delayed = 0
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True,
                                        name=f'robotiq-device-{port}')
        self._server: ModbusTcpServer | None = None
        self._pacer: asyncio.Task[None] | None = None
        self._wall0 = time.monotonic()
        self._sim0 = servo.time
        self._wall_run = 0.0

    # -- life ----------------------------------------------------------------------------------

    def start(self) -> RobotiqDevice:
        """Start the thread, the simulation's pacing and the server; return self."""
        self._thread.start()
        self._call(self._begin())
        return self

    def close(self) -> None:
        """Stop the server and the thread."""
        if self._thread.is_alive():
            self._call(self._end())
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(5.0)

    def __enter__(self) -> RobotiqDevice:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, coro: Any) -> Any:
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(10.0)

    async def _begin(self) -> None:
        self._pacer = asyncio.ensure_future(self._pace())
        await self._listen()

    async def _end(self) -> None:
        if self._pacer is not None:
            self._pacer.cancel()
        await self._shutdown()

    async def _listen(self) -> None:
        block = [SimData(COMMAND_ADDRESS, values=command_registers(self.servo.command),
                         datatype=DataType.REGISTERS),
                 SimData(STATUS_ADDRESS, values=status_registers(self.servo.status()),
                         datatype=DataType.REGISTERS)]
        device = SimDevice(self.device_id, simdata=block, action=self._action)
        self._server = ModbusTcpServer(device, framer=FramerType.RTU,
                                       address=('127.0.0.1', self.port),
                                       trace_packet=self._trace_packet,
                                       trace_pdu=self._trace_pdu,
                                       trace_connect=self._trace_connect)
        await self._server.serve_forever(background=True)

    async def _shutdown(self) -> None:
        if self._server is not None:
            await self._server.shutdown()
            self._server = None
            self.connections = 0

    # -- the simulation's clock ----------------------------------------------------------------

    @property
    def sim_time(self) -> float:
        """The simulated time (s)."""
        return self.servo.time

    @property
    def realtime_factor(self) -> float:
        """Simulated over wall time while running, since the start (1: in real time)."""
        return (self.servo.time - self._sim0) / self._wall_run if self._wall_run else 1.0

    def resume(self) -> None:
        """Let the simulation run (from a paused start)."""
        self._loop.call_soon_threadsafe(self._set_paused, False)

    def pause(self) -> None:
        """Stop the simulation's clock (the server keeps answering)."""
        self._loop.call_soon_threadsafe(self._set_paused, True)

    def _set_paused(self, paused: bool) -> None:
        self._paused = paused

    async def _pace(self) -> None:
        """Step the servo so that simulated time follows the wall clock, in small chunks."""
        last, behind = time.monotonic(), False
        while True:
            # Behind the clock: only let the requests waiting be answered, then go on
            # stepping (a sleep of PACE_S per chunk capped the catch-up at MAX_CHUNK_S per
            # wake-up: on a loaded machine, 5 ms of simulated time per 20 ms of wall time).
            await asyncio.sleep(0.0 if behind else PACE_S)
            now = time.monotonic()
            wall, last = now - last, now
            if self._paused:
                behind = False
                continue
            self._wall_run += wall
            due = self._sim0 + self._wall_run * self.rate
            end = min(due, self.servo.time + MAX_CHUNK_S)
            while self.servo.time + 0.5 * self.servo.dt < end:
                self.servo.step()
                if self._on_step is not None:
                    self._on_step(self.servo)
            behind = end < due

    # -- Modbus ----------------------------------------------------------------------------------

    async def _action(self, function_code: int, start_address: int, address: int, count: int,
                      registers: list[int], values: list[int] | list[bool] | None
                      ) -> ExcCodes | None:
        """Serve one access to the registers (pymodbus's SimDevice action)."""
        status = STATUS_ADDRESS - start_address
        if values is not None:
            return self._write(function_code, start_address, address, registers,
                               [int(v) for v in values])
        if self._refuse_reads and function_code in (3, 4):
            self.refused += 1
            return self._refuse_reads.pop(0)
        self.reads += 1
        registers[status:status + 3] = status_registers(self.servo.status(),
                                                        self._controller_fault)
        return None

    def _write(self, function_code: int, start_address: int, address: int,
               registers: list[int], values: list[int]) -> ExcCodes | None:
        if not COMMAND_ADDRESS <= address <= address + len(values) <= COMMAND_ADDRESS + 3:
            return ExcCodes.ILLEGAL_ADDRESS
        if self._refuse:
            self.refused += 1
            return self._refuse.pop(0)
        first = COMMAND_ADDRESS - start_address
        block = list(registers[first:first + 3])
        at = address - COMMAND_ADDRESS
        block[at:at + len(values)] = values
        command = decode_command(block)
        self.servo.set_command(command)
        self.writes.append(RegisterWrite(self.servo.time, time.monotonic(), command,
                                         function_code))
        return None

    def _trace_pdu(self, sending: bool, pdu: ModbusPDU) -> ModbusPDU:
        if not sending:
            self.requests += 1
        return pdu

    def _trace_packet(self, sending: bool, data: bytes) -> bytes:
        if sending and self._late > 0 and data:
            self._late -= 1
            self.delayed += 1
            time.sleep(self._late_s)   # the server's loop waits: the reply goes out late
        return self._shaped(sending, data)

    def _shaped(self, sending: bool, data: bytes) -> bytes:
        if sending and self._short > 0 and len(data) > 5 and data[1] == 4:
            self._short -= 1
            self.shortened += 1
            return _short_reply(data)
        if sending and self._corrupt > 0 and data:
            self._corrupt -= 1
            self.corrupted += 1
            return data[:-1] + bytes([data[-1] ^ 0xFF])
        return data

    def _trace_connect(self, connected: bool) -> None:
        self.connections = max(0, self.connections + (1 if connected else -1))

    # -- faults a test injects -------------------------------------------------------------------

    def set_fault(self, code: int) -> None:
        """Set gFLT (see :meth:`RobotiqServo.set_fault`)."""
        self._loop.call_soon_threadsafe(self.servo.set_fault, code)

    def set_controller_fault(self, code: int) -> None:
        """Set kFLT, the fault of the controller between the master and the gripper (0-15).

        The gripper goes on as it was (a controller's fault codes are its own).

        Raises:
            ValueError: for a code that is not 0-15.
        """
        if not 0 <= code <= 15:
            raise ValueError(f'kFLT: a fault code is 0-15 (got {code})')

        def arm() -> None:
            self._controller_fault = code
        self._loop.call_soon_threadsafe(arm)

    def power_cycle(self) -> None:
        """Cut the gripper's power for a moment; the link stays (RobotiqServo.power_cycle)."""
        self._loop.call_soon_threadsafe(self.servo.power_cycle)

    def refuse_writes(self, count: int = 1, code: ExcCodes = ExcCodes.DEVICE_BUSY) -> None:
        """Answer the next ``count`` writes with the Modbus exception ``code``, unapplied."""
        self._loop.call_soon_threadsafe(self._refuse.extend, [code] * count)

    def refuse_reads(self, count: int = 1, code: ExcCodes = ExcCodes.DEVICE_BUSY) -> None:
        """Answer the next ``count`` status reads (function codes 3, 4) with ``code``.

        A read and write in one request (23) is not refused: its write would be applied.
        """
        self._loop.call_soon_threadsafe(self._refuse_reads.extend, [code] * count)

    def corrupt_replies(self, count: int = 1) -> None:
        """Break the CRC of the next ``count`` replies."""
        def arm() -> None:
            self._corrupt += count
        self._loop.call_soon_threadsafe(arm)

    def late_replies(self, seconds: float, count: int = 1) -> None:
        """Send the next ``count`` replies ``seconds`` late (s; the device meanwhile stops)."""
        def arm() -> None:
            self._late, self._late_s = self._late + count, seconds
        self._loop.call_soon_threadsafe(arm)

    def short_replies(self, count: int = 1) -> None:
        """Answer the next ``count`` status reads with one register instead of three.

        A well-formed frame (its CRC is right) that is too short for the status.
        """
        def arm() -> None:
            self._short += count
        self._loop.call_soon_threadsafe(arm)

    def disappear(self) -> None:
        """Close the server and drop its connections; the gripper itself goes on."""
        self._call(self._shutdown())

    def reappear(self) -> None:
        """Open the server again on the same port."""
        self._call(self._listen())

    def run(self, fn: Callable[[], Any]) -> Any:
        """Run ``fn`` on the device's thread (where the servo is safe to touch); return it."""
        async def wrapped() -> Any:
            return fn()
        return self._call(wrapped())


def _short_reply(frame: bytes) -> bytes:
    """Return an RTU read reply cut to its first register, with its CRC made again."""
    body = frame[:2] + bytes([2]) + frame[3:5]
    crc = FramerRTU.compute_CRC(body)
    return body + bytes([crc >> 8, crc & 0xFF])


def serve(port: int, device_id: int = 9, theta1: float = 0.0, theta2: float = 0.0) -> int:
    """Run a simulated 2F-85 on 127.0.0.1:``port`` until Ctrl-C (no object in reach).

    The gripper starts reset (not activated) at (theta1, theta2) (rad), as one powered on.
    """
    from grasp_state_monitor.sim.robotiq_servo import GripperObject

    servo = RobotiqServo(GripperObject((1.0, 1.0, 1.0)))
    servo.place(theta1, theta2)
    # Ctrl-C may come at any point once the line is printed (a loaded machine may not have
    # reached the loop yet): the whole run is inside the handler.
    try:
        with RobotiqDevice(servo, port, device_id):
            print(f'simulated Robotiq 2F-85: Modbus RTU over TCP on 127.0.0.1:{port}, '
                  f'device id {device_id}; Ctrl-C stops it', flush=True)
            while True:
                time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    return 0
