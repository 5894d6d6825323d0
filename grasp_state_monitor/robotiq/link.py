"""The bridge's link to a 2F-85: ``pyrobotiqgripper`` over serial or RTU-over-TCP, with errors.

:class:`GripperLink` owns one :class:`pyrobotiqgripper.RobotiqGripper` (its Modbus client
made with the bridge's reply timeout and no retries of its own: the bridge decides what to
do after a failure) and turns what can go wrong into :class:`LinkError` kinds the bridge
acts on:

* :class:`LinkLostError`: no connection (refused, dropped, the device gone);
* :class:`LinkRefusedError`: the device answered a request with a Modbus exception (it did not
  apply it; the exception's code and name are said, :func:`modbus_exception_name`);
* :class:`LinkMalformedError`: no valid reply within the timeout (a corrupt frame is dropped by
  the client's CRC check, so a malformed reply and a missing one look alike);
* :class:`LinkBusyError`: another bridge holds this gripper (:class:`DeviceLock`).

Every request writes the three command registers at once with rACT and rGTO set (function
code 23, which also reads the status back), so a write never depends on what the gripper
held before.

The activation is the library's (``activate``: the rising edge of rACT, then status reads
until gSTA 3), with its status reads paced at :data:`ACTIVATION_POLL_S`: the library reads
again as soon as a reply comes (3,500-8,000 requests a second on loopback, for an
activation that takes seconds), and gives up after :data:`ACTIVATION_TIMEOUT_S`. Times are
``time.monotonic()`` s.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
import fcntl
import os
from pathlib import Path
import re
import tempfile
import time
from typing import Any, IO
import warnings

from grasp_state_monitor.errors import GraspStateError
from pymodbus.client import ModbusSerialClient, ModbusTcpClient
from pymodbus.constants import ExcCodes
from pymodbus.exceptions import ConnectionException, ModbusException, ModbusIOException
from pymodbus.framer import FramerType
from pymodbus.pdu import ExceptionResponse, ModbusPDU
import pyrobotiqgripper as rq  # type: ignore[import-untyped]

__all__ = ['DeviceLock', 'GripperLink', 'GripperStatus', 'LinkBusyError', 'LinkError',
           'LinkLostError', 'LinkMalformedError', 'LinkRefusedError', 'Request', 'fault_name',
           'modbus_exception_name']

#: gOBJ values (the Robotiq manual).
MOVING, STOPPED_OPENING, STOPPED_CLOSING, AT_POSITION = 0, 1, 2, 3
#: gSTA of a completed activation.
ACTIVATED = 3
#: Period of the status reads while the gripper activates (s): its end is seen within it.
ACTIVATION_POLL_S = 0.02
#: Longest wait for an activation to complete (s; the library's own default).
ACTIVATION_TIMEOUT_S = 5.0
#: gSTA in words (the Robotiq manual; 2 is not used).
ACTIVATION_WORDS = {0: 'in reset: the activation did not start', 1: 'activation in progress',
                    2: 'not used', 3: 'activation completed'}
#: The Modbus exception codes in words (the names of the Modbus application protocol
#: specification V1.1b3, section 7; pymodbus's codes as keys).
MODBUS_EXCEPTIONS: dict[int, str] = {
    ExcCodes.ILLEGAL_FUNCTION: 'illegal function',
    ExcCodes.ILLEGAL_ADDRESS: 'illegal data address',
    ExcCodes.ILLEGAL_VALUE: 'illegal data value',
    ExcCodes.DEVICE_FAILURE: 'server device failure',
    ExcCodes.ACKNOWLEDGE: 'acknowledge: accepted, still being processed',
    ExcCodes.DEVICE_BUSY: 'server device busy',
    ExcCodes.NEGATIVE_ACKNOWLEDGE: 'negative acknowledge',
    ExcCodes.MEMORY_PARITY_ERROR: 'memory parity error',
    ExcCodes.GATEWAY_PATH_UNAVIABLE: 'gateway path unavailable',
    ExcCodes.GATEWAY_NO_RESPONSE: 'gateway target device failed to respond',
}


class LinkError(GraspStateError):
    """The link to the gripper failed; the kind says how (module docstring)."""


class LinkLostError(LinkError):
    """No connection to the gripper."""


class LinkRefusedError(LinkError):
    """The gripper answered a request with a Modbus exception and did not apply it."""


class LinkMalformedError(LinkError):
    """No valid reply within the reply timeout (a malformed or a missing reply)."""


class LinkBusyError(LinkError):
    """Another bridge holds the gripper."""


class _TimedOutError(LinkRefusedError):
    """The library gave up waiting for the gripper (its activation)."""


def fault_name(code: int) -> str:
    """Return the Robotiq manual's text of a gFLT code (``pyrobotiqgripper``'s table).

    >>> fault_name(14).endswith('Overcurrent triggered.')
    True
    """
    text = rq.REGISTER_DIC['gFLT'].get(code, code)
    return text if isinstance(text, str) else f'fault code {code}'


def modbus_exception_name(code: int) -> str:
    """Return the Modbus specification's name of an exception code.

    >>> modbus_exception_name(2)
    'illegal data address'
    >>> modbus_exception_name(9)
    'not an exception code of the Modbus specification'
    """
    return MODBUS_EXCEPTIONS.get(code, 'not an exception code of the Modbus specification')


class _Replies:
    """The Modbus exception of the latest reply, if it was one (a pymodbus ``trace_pdu``).

    ``pyrobotiqgripper`` turns an exception response into 'Read failed' or 'Write failed';
    this keeps its code.
    """

    def __init__(self) -> None:
        self.exception: int | None = None

    def __call__(self, sending: bool, pdu: ModbusPDU) -> ModbusPDU:
        if not sending:
            self.exception = pdu.exception_code if isinstance(pdu, ExceptionResponse) else None
        return pdu

    def words(self) -> str:
        """Return the latest reply's exception in words, or '' if it was none."""
        code = self.exception
        if code is None:
            return ''
        return f'the device answered Modbus exception {code} ({modbus_exception_name(code)})'


@dataclass(frozen=True)
class Request:
    """The request registers the bridge writes (register values, 0-255).

    Attributes:
        position: rPR.
        speed: rSP.
        force: rFR.
    """

    position: int
    speed: int
    force: int


@dataclass(frozen=True)
class GripperStatus:
    """One status read (the Robotiq manual's names in brackets).

    Attributes:
        t: ``time.monotonic()`` of the reply (s).
        activated: gACT.
        going: gGTO.
        activation: gSTA (3: activated).
        object_status: gOBJ (0 moving, 1/2 stopped on an object opening/closing, 3 at the
            request).
        fault: gFLT, the gripper's fault (the fault byte's lower nibble).
        controller_fault: kFLT, the fault of the optional controller between the bridge and
            the gripper (the fault byte's upper nibble; its codes are that controller's).
        request_echo: gPR.
        position: gPO.
        current: gCU.
    """

    t: float
    activated: bool
    going: bool
    activation: int
    object_status: int
    fault: int
    controller_fault: int
    request_echo: int
    position: int
    current: int

    @property
    def stopped(self) -> bool:
        """Whether the gripper reports its motion ended (on an object or at the request)."""
        return self.going and self.object_status != MOVING


class _Gripper(rq.RobotiqGripper):  # type: ignore[misc]
    """``RobotiqGripper`` whose Modbus client has the bridge's timeout and no retries.

    Its status reads can be paced (:attr:`pace_s`): the library's loops read again as soon
    as a reply comes.
    """

    def __init__(self, reply_timeout: float, replies: _Replies, **kwargs: Any) -> None:
        self._reply_timeout = reply_timeout
        self._replies = replies
        #: Least time between two status reads (s; 0: none).
        self.pace_s = 0.0
        #: Status reads (a count the caller may reset).
        self.reads = 0
        self._last_read = -float('inf')
        super().__init__(**kwargs)

    def readStatus(self, raiseOnFault: bool = True) -> None:  # noqa: N802, N803 (the library's)
        """Read the status as the library does, :attr:`pace_s` after the previous read."""
        delay = self._last_read + self.pace_s - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        self._last_read = time.monotonic()
        self.reads += 1
        super().readStatus(raiseOnFault=raiseOnFault)

    def reopen(self) -> None:
        """Close the Modbus connection and open it again, dropping what is on its way in.

        RTU framing has no transaction id: a reply later than the timeout would be read as
        the next request's. On a new connection (a new socket, a serial port opened again)
        it is not.
        """
        with contextlib.suppress(ModbusException, OSError):
            self._client.close()
            self._client.connect()

    def _create_modbus_client(self) -> ModbusTcpClient | ModbusSerialClient:
        if self.connection_type == rq.GRIPPER_MODE_RTU_VIA_TCP:
            return ModbusTcpClient(self.tcp_host, port=self.tcp_port, framer=FramerType.RTU,
                                   timeout=self._reply_timeout, retries=0,
                                   trace_pdu=self._replies)
        return ModbusSerialClient(self.com_port, baudrate=self.baudrate, parity='N',
                                  stopbits=1, bytesize=8, timeout=self._reply_timeout,
                                  retries=0, trace_pdu=self._replies)


class DeviceLock:
    """An exclusive lock file per gripper: a second bridge on this machine is refused.

    Args:
        key: The gripper's identity (link and device id).
        directory: Where the lock files are ('' = $XDG_RUNTIME_DIR or the temp directory).
    """

    def __init__(self, key: str, directory: str = '') -> None:
        base = directory or os.environ.get('XDG_RUNTIME_DIR') or tempfile.gettempdir()
        self.path = Path(base) / f"grasp_state_robotiq-{re.sub(r'[^A-Za-z0-9]+', '_', key)}.lock"
        self.key = key
        self._file: IO[str] | None = None

    def acquire(self) -> None:
        """Take the lock.

        Raises:
            LinkBusyError: naming the process that holds it.
        """
        handle = self.path.open('a+', encoding='utf-8')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or 'another process'
            handle.close()
            raise LinkBusyError(f'{self.key}: another bridge holds this gripper ({holder}; '
                                f'lock {self.path})') from None
        handle.seek(0)
        handle.truncate()
        handle.write(f'pid {os.getpid()}')
        handle.flush()
        self._file = handle

    def release(self) -> None:
        """Give the lock back."""
        if self._file is not None:
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()
            self._file = None


class GripperLink:
    """One connection to the gripper (module docstring).

    Args:
        port: Serial device, or '' for RTU framing over TCP.
        tcp_host: Host of the TCP link.
        tcp_port: Port of the TCP link.
        device_id: Modbus device id.
        baudrate: Serial baud rate.
        reply_timeout: Longest wait for a reply (s).
    """

    def __init__(self, port: str, tcp_host: str, tcp_port: int, device_id: int,
                 baudrate: int = 115200, reply_timeout: float = 0.1) -> None:
        self._kwargs: dict[str, Any] = {
            'com_port': port or rq.AUTO_DETECTION, 'device_id': device_id,
            'tcp_host': tcp_host, 'tcp_port': tcp_port, 'baudrate': baudrate,
            'connection_type': rq.GRIPPER_MODE_RTU if port else rq.GRIPPER_MODE_RTU_VIA_TCP}
        self._timeout = reply_timeout
        self._replies = _Replies()
        self._gripper: _Gripper | None = None
        #: Whether the last activation timed out (the next one resets the gripper first).
        self._timed_out = False

    @property
    def connected(self) -> bool:
        """Whether a connection is open."""
        return self._gripper is not None

    def connect(self) -> GripperStatus:
        """Open the connection and read the status.

        Raises:
            LinkLostError: if the gripper cannot be reached.
        """
        self.close()
        self._replies.exception = None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter('ignore', UserWarning)  # its empty history at start
                self._gripper = _Gripper(self._timeout, self._replies, **self._kwargs)
        except (rq.RobotiqGripperError, ModbusException, OSError) as exc:
            hint = '' if 'No response' not in str(exc) else (
                f" (nothing answers as device id {self._kwargs['device_id']}: check "
                'device_id, the wiring and the baud rate)')
            answer = self._replies.words()
            raise LinkLostError(f'cannot connect: {answer or exc}{hint}') from None
        except (AttributeError, IndexError, TypeError) as exc:
            # pyrobotiqgripper reads the status when it opens; a reply too short for it
            raise LinkLostError('cannot connect: the reply to the status read is unusable '
                                f'({type(exc).__name__}: {exc})') from None
        return self.read()

    def close(self) -> None:
        """Close the connection (nothing if none is open)."""
        if self._gripper is not None:
            with contextlib.suppress(ModbusException, OSError):
                self._gripper.disconnect()
            self._gripper = None

    def _call(self, fn: str, *args: Any, **kwargs: Any) -> None:
        gripper = self._gripper
        if gripper is None:
            raise LinkLostError('not connected')
        self._replies.exception = None
        try:
            getattr(gripper, fn)(*args, **kwargs)
        except rq.GripperFaultError as exc:
            if fn != 'move':
                raise LinkRefusedError(f'{type(exc).__name__}: {exc}') from None
            # Raised from the reply to the write, once its status is kept: the write went
            # out, and the status read next carries the fault (gFLT) to the diagnostics.
        except rq.GripperCommunicationError as exc:
            answer = self._replies.words()   # the library says 'Read failed', 'Write failed'
            raise LinkRefusedError(answer or f'the gripper refused the request ({exc})') from None
        except ModbusIOException as exc:
            gripper.reopen()   # a late reply must not answer the next request
            raise LinkMalformedError(
                f'no valid reply within {self._timeout:g} s ({exc}); the connection is opened '
                'again, so that a late reply is not read as the next one') from None
        except (ConnectionException, rq.GripperConnectionError, OSError) as exc:
            raise LinkLostError(f'connection lost: {exc}') from None
        except ModbusException as exc:
            raise LinkMalformedError(f'unusable reply: {exc}') from None
        except (AttributeError, IndexError, TypeError) as exc:
            # pyrobotiqgripper reads `.registers` of a reply that has none (an exception's
            # too, where it does not check for one)
            if self._replies.exception is not None:
                raise LinkRefusedError(self._replies.words()) from None
            raise LinkMalformedError(f'unusable reply: {exc}') from None
        except rq.GripperTimeoutError as exc:
            raise _TimedOutError(f'{type(exc).__name__}: {exc}') from None
        except rq.RobotiqGripperError as exc:  # not activated, a fault
            raise LinkRefusedError(f'{type(exc).__name__}: {exc}') from None

    def _status(self) -> GripperStatus:
        assert self._gripper is not None
        s = self._gripper.status(refreshStatus=False)
        return GripperStatus(time.monotonic(), bool(s['gACT']), bool(s['gGTO']),
                             int(s['gSTA']), int(s['gOBJ']), int(s['gFLT']), int(s['kFLT']),
                             int(s['gPR']), int(s['gPO']), int(s['gCU']))

    def read(self) -> GripperStatus:
        """Read the status registers.

        Raises:
            LinkError: of the kind of the failure.
        """
        self._call('readStatus', raiseOnFault=False)
        return self._status()

    def activate(self, poll_s: float = ACTIVATION_POLL_S,
                 timeout_s: float = ACTIVATION_TIMEOUT_S) -> GripperStatus:
        """Activate the gripper unless it is (the library's rACT rising edge, then gSTA 3).

        After an activation that timed out, the next one resets the gripper first (rACT 0,
        the library's ``reset``), so that rACT rises again and the gripper starts anew.

        Args:
            poll_s: Period of the status reads meanwhile (s).
            timeout_s: Longest wait for gSTA 3 (s).

        Raises:
            LinkError: of the kind of the failure, LinkRefusedError on a fault or when the
                activation has not completed within ``timeout_s`` (its last gSTA named).
        """
        gripper = self._gripper
        if gripper is None:
            raise LinkLostError('not connected')
        gripper.pace_s, gripper.timeOut, gripper.reads = poll_s, timeout_s, 0
        try:
            # After one that timed out rACT is still set: only a reset (rACT 0) lets the
            # next write of rACT start the activation again.
            self._call('activate', reset=self._timed_out, start=True)
        except _TimedOutError:
            self._timed_out = True
            sta = int(gripper.status(refreshStatus=False)['gSTA'])
            hint = ('; a 2F-85 opens and closes fully to activate: check that nothing stops '
                    'its fingers') if sta == 1 else ''
            raise LinkRefusedError(
                f'the activation did not complete within {timeout_s:g} s (gSTA {sta}: '
                f'{ACTIVATION_WORDS.get(sta, "not a gSTA")}, after {gripper.reads} status '
                f'reads {poll_s * 1e3:g} ms apart){hint}') from None
        finally:
            gripper.pace_s = 0.0
        self._timed_out = False
        return self.read()

    def write(self, request: Request) -> GripperStatus:
        """Write the three command registers with rACT and rGTO set; return the status.

        Raises:
            LinkError: of the kind of the failure (LinkRefusedError: not applied).
        """
        self._call('move', request.position, request.speed, request.force, wait=False,
                   readStatus=True, start=True)
        return self._status()
