"""The bridge's health as a diagnostic status (ROS-free): level, message and values.

:func:`assess` gives, from what the bridge knows of its link (:class:`LinkHealth`), the
level of its ``/diagnostics`` status, in this order:

* STALE: no connection (the reason and the next attempt's delay);
* ERROR: gFLT set (its code and the Robotiq manual's text), the gripper not activated while
  the bridge does not activate it, or another master writing (in this order: a gripper that
  lost its activation echoes no request, which is not another master);
* WARN: an activation in progress, or a refused or unanswered request in the last
  :data:`RECENT_S` s (what; the counts are the status's values, so that a device that
  refuses every request does not change the message, and with it the status, at each one);
* WARN: kFLT set (the fault of the optional controller between the bridge and the gripper,
  the fault byte's upper nibble; :func:`controller_fault_words`);
* OK: activated, with gOBJ in words.

A kFLT set is said in every message but STALE's: first when it is what makes the level
WARN, after the message of a worse or an equal level otherwise. It is a WARN, not an ERROR:
its codes are the controller's own (the 2F-85 manual leaves them to that controller's), and
while gFLT is 0 and gSTA 3 the gripper still carries out the requests; a fault that stops
it shows as gFLT, a lost link or a request not echoed, each at its own level.

Times s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

from grasp_state_monitor.robotiq.link import ACTIVATED, fault_name, GripperStatus

__all__ = ['OBJECT_WORDS', 'RECENT_S', 'LinkHealth', 'assess', 'controller_fault_words']

#: A refused or unanswered request this recent (s) keeps the status at WARN.
RECENT_S = 1.0
#: gOBJ in words.
OBJECT_WORDS = ('moving', 'stopped on an object while opening',
                'stopped on an object while closing', 'at the requested position')
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
class LinkHealth:
    """What the bridge knows of its link.

    Attributes:
        link: Where the gripper is (for the messages).
        status: The latest status read, None before one (or after losing the link).
        connected: Whether a connection is open.
        lost_reason: Why the link is down ('' if it is up).
        retry_in: Time to the next connection attempt (s).
        activating: Whether the bridge activates the gripper when it is not active.
        foreign: Another master's trace ('' if none).
        errors: Counts of the failures, by kind ('refused', 'malformed', 'lost').
        last_error: The latest failure in words, and its time (s).
    """

    link: str
    status: GripperStatus | None = None
    connected: bool = False
    lost_reason: str = 'not connected yet'
    retry_in: float = 0.0
    activating: bool = True
    foreign: str = ''
    errors: dict[str, int] = field(default_factory=dict)
    last_error: tuple[str, float] = ('', -math.inf)

    def failed(self, kind: str, words: str, now: float) -> None:
        """Count a failure of a kind ('refused', 'malformed', 'lost') at time ``now``."""
        self.errors[kind] = self.errors.get(kind, 0) + 1
        self.last_error = (words, now)


def controller_fault_words(code: int) -> str:
    """Return a kFLT code in words (the bridge knows no controller's texts).

    >>> controller_fault_words(9)
    "kFLT 9: the gripper's controller reports a fault (its manual names the code)"
    """
    return f"kFLT {code}: the gripper's controller reports a fault (its manual names the code)"


def assess(health: LinkHealth, now: float) -> tuple[int, str]:
    """Return the level (0 OK, 1 WARN, 2 ERROR, 3 STALE) and the message (module doc)."""
    level, message = _assess_gripper(health, now)
    status = health.status
    if level == STALE or status is None or not status.controller_fault:
        return level, message
    words = controller_fault_words(status.controller_fault)
    return (WARN, f'{words}; {message}') if level == OK else (level, f'{message}; {words}')


def _assess_gripper(health: LinkHealth, now: float) -> tuple[int, str]:
    """Return the level and the message without kFLT (module doc)."""
    status = health.status
    if not health.connected or status is None:
        return STALE, (f'no link to the gripper at {health.link}: {health.lost_reason}; '
                       f'next attempt in {health.retry_in:.2g} s')
    if status.fault:
        return ERROR, f'gFLT {status.fault}: {fault_name(status.fault)}'
    if status.activation != ACTIVATED:
        if not health.activating:
            return ERROR, (f'not activated (gSTA {status.activation}) and activate is false: '
                           'activate the gripper (a power loss or a reset deactivates it)')
        return WARN, f'activating (gSTA {status.activation})'
    if health.foreign:
        return ERROR, health.foreign
    words, when = health.last_error
    if now - when < RECENT_S:
        return WARN, words
    return OK, f'activated; {OBJECT_WORDS[status.object_status]}; gPO {status.position}'
