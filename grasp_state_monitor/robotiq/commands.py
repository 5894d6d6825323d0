"""What the bridge writes, and when (ROS-free): the guard's commands into register requests.

:class:`Commander` keeps the request the gripper should have and decides, at the caller's
clock (``now`` in s), when to write it:

* the guard's effort command ``Ta`` (N m) becomes rFR through the inverse of the force map
  (rFR <-> stall torque), with rPR at ``close_position`` (through the inverse of the
  position map) and rSP at ``speed``: the driver closes and, stalled on the object, holds
  Ta. A command outside the map's torques is clamped to its end and logged (once per kind of
  clamp); a command that is not finite is refused and logged;
* the guard's regrasp: open to ``regrasp_position`` with the force in force, wait until the
  gripper reports its motion ended (gOBJ not 0, gPR the opening), then close again with the
  force in force when it began. Commands that come during the sequence (the guard ramping
  its torque towards its opening torque) do not change rFR: the sequence opens by position
  and closes with the force it began with. A command at or below 0 N m changes nothing
  either: the gripper opens by position, not by a negative torque. A regrasp asked while
  one runs is ignored (logged), never started twice. A regrasp asked before any effort
  command (the guard's regrasp and its first command travel on two topics, in either
  order) waits for that command and starts with its force;
* nothing is written before the guard's first command (the gripper keeps what it has); when
  the guard goes silent the last request stays (the gripper holds it); after a reconnection
  the request in force is written once more, the device may have lost it;
* at most one write per ``1 / max_write_rate`` s; a request that changed meanwhile is
  written at the next slot, only the latest (:meth:`due`); a write the device refused or did
  not answer stays due and is written again at the next slot;
* another master: once the bridge's request was acknowledged, a status whose gPR is not the
  bridge's rPR means something else writes to the gripper (:attr:`foreign`); the bridge
  does not fight it (its request is written again only on a new command).

Torques N m, angles rad, times s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math

from grasp_state_monitor.robotiq.link import GripperStatus, Request
from grasp_state_monitor.robotiq.maps import TableMap

__all__ = ['Commander', 'Phase']


class Phase(enum.StrEnum):
    """Where a regrasp is."""

    IDLE = 'idle'
    OPENING = 'opening'
    CLOSING = 'closing'


@dataclass
class Commander:
    """The bridge's requests (module docstring).

    Args:
        position: The position map (counts <-> driver angle, rad).
        force: The force map (rFR <-> stall torque, N m).
        close_position: Driver angle a torque command closes to (rad).
        regrasp_position: Driver angle a regrasp opens to (rad).
        speed: rSP of every request.
        max_write_rate: Most writes per second (Hz).
    """

    position: TableMap
    force: TableMap
    close_position: float
    regrasp_position: float
    speed: int
    max_write_rate: float
    phase: Phase = Phase.IDLE
    torque: float = math.nan
    foreign: str = ''
    wanted: Request | None = None
    acknowledged: Request | None = None
    last_write: float = -math.inf
    clamps: dict[str, int] = field(default_factory=dict)
    pending: str = ''

    def _force(self) -> int:
        return self.force.count(self.torque)

    def _request(self) -> Request | None:
        if math.isnan(self.torque):
            return None
        target = self.regrasp_position if self.phase is Phase.OPENING else self.close_position
        return Request(self.position.count(target), self.speed, self._force())

    def on_effort(self, torque: float) -> str:
        """Take the guard's effort command (N m); return a log line ('' if none)."""
        if not math.isfinite(torque):
            return f'effort command {torque!r}: not a finite torque, ignored'
        if self.phase is not Phase.IDLE:
            return ''  # the regrasp closes with the force it began with (module docstring)
        if torque <= 0.0:
            self.clamps['open'] = self.clamps.get('open', 0) + 1
            return '' if self.clamps['open'] > 1 else (
                f'effort command {torque:.4g} N m <= 0: the 2F-85 opens by position (the '
                'regrasp sequence), not by torque; rFR kept; further ones are counted')
        note = self._clamp_note(torque)
        self.torque = torque
        self.wanted = self._request()
        if self.pending:
            reason, self.pending = self.pending, ''
            return ' '.join(filter(None, (note, self.on_regrasp(reason))))
        return note

    def _clamp_note(self, torque: float) -> str:
        lo, hi = self.force.lowest, self.force.highest
        kind = 'low' if torque < lo else 'high' if torque > hi else ''
        if not kind:
            return ''
        self.clamps[kind] = self.clamps.get(kind, 0) + 1
        if self.clamps[kind] > 1:
            return ''
        end = lo if kind == 'low' else hi
        return (f'effort command {torque:.4g} N m outside the force map [{lo:.4g}, '
                f'{hi:.4g}] N m: clamped to {end:.4g} N m (rFR {self.force.count(end)}); '
                'further clamps are counted, not logged')

    def on_regrasp(self, reason: str) -> str:
        """Start the regrasp sequence; return a log line."""
        if self.phase is not Phase.IDLE:
            return f'regrasp asked during a regrasp ({self.phase.value}): ignored ({reason})'
        if math.isnan(self.torque):
            if self.pending:
                return f'regrasp asked while one waits for a force: ignored ({reason})'
            self.pending = reason
            return ('regrasp asked before any effort command: it starts with the first one '
                    f'({reason})')
        self.phase = Phase.OPENING
        self.wanted = self._request()
        return (f'regrasp: open to {self.regrasp_position:.3g} rad, then close again at '
                f'{self.torque:.4g} N m ({reason})')

    def on_status(self, status: GripperStatus) -> str:
        """Follow the gripper's status (the regrasp's progress, another master); log line."""
        ours = self.acknowledged
        if status.activation == 0:   # reset: it echoes no request, and takes none until active
            return ''
        if ours is not None and ours == self.wanted and status.request_echo != ours.position:
            note = (f"gPR {status.request_echo} is not this bridge's rPR {ours.position}: "
                    'another master writes to the gripper, or it did not take the request')
            changed, self.foreign = note != self.foreign, note
            return note if changed else ''
        if self.foreign and ours is not None and status.request_echo == ours.position:
            self.foreign = ''   # one glitched read, or the other master gone: not sticky
            return f"gPR {status.request_echo} is this bridge's rPR again"
        if self.phase is Phase.OPENING and ours is not None and ours == self.wanted and (
                status.stopped and status.request_echo == ours.position):
            self.phase = Phase.CLOSING
            self.wanted = self._request()
            return f'regrasp: opened (gPO {status.position}, gOBJ {status.object_status}); ' \
                   'closing again'
        if self.phase is Phase.CLOSING and ours == self.wanted:
            self.phase = Phase.IDLE
            return 'regrasp: closing written; done'
        return ''

    def due(self, now: float, activated: bool = True) -> Request | None:
        """Return the request to write now, or None (nothing new, or too soon).

        Nothing either for a gripper that is not ``activated``: it refuses every motion
        request until it is.
        """
        wanted = self.wanted
        if wanted is None or wanted == self.acknowledged or not activated:
            return None
        if now - self.last_write < 1.0 / self.max_write_rate:
            return None
        return wanted

    def next_slot(self, now: float) -> float:
        """Return the time (s) from which a due request may be written."""
        return max(now, self.last_write + 1.0 / self.max_write_rate)

    def written(self, request: Request, now: float) -> None:
        """Note a write the gripper acknowledged."""
        self.acknowledged, self.last_write = request, now
        self.foreign = ''

    def failed(self, now: float) -> None:
        """Note a write that was refused or not answered: it stays due."""
        self.last_write = now

    def reconnected(self) -> None:
        """Forget what the gripper acknowledged: the request in force is written again."""
        self.acknowledged = None
