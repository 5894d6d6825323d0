"""The diagnostic level of a finger: OK, WARN, ERROR or STALE."""

from __future__ import annotations

import enum

from grasp_state_monitor.core.outcome import Outcome

__all__ = ['Level', 'grasp_level']


class Level(enum.IntEnum):
    """Diagnostic level, with the values of diagnostic_msgs/DiagnosticStatus."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


def grasp_level(outcome: Outcome, held: bool, travel: float, near_frontier: bool,
                rest_travel: float) -> Level:
    """Return the level of a finger with a grasp state (a distal contact).

    Args:
        outcome: The predicted outcome.
        held: Whether it is a two-contact grasp held with f1, f2 >= 0.
        travel: Predicted |change of theta1| until the end (rad).
        near_frontier: Whether the frontier test fired (see
            :func:`~grasp_state_monitor.supervision.assess.near_frontier`).
        rest_travel: A stable slide no longer than this (rad) counts as at rest.

    Returns:
        ERROR for a non-stable outcome (ejection, DISTAL_CONTACT_LOST, DEGENERATE); OK for a
        held grasp; WARN for STABLE_FRICTION, a slide longer than ``rest_travel`` or a state
        near a frontier; OK otherwise.

    >>> grasp_level(Outcome.EJECTION_CLOSING, False, 0.3, False, 0.02).name
    'ERROR'
    >>> grasp_level(Outcome.STABLE_EQUILIBRIUM, False, 0.3, False, 0.02).name
    'WARN'
    >>> grasp_level(Outcome.STABLE_EQUILIBRIUM, False, 0.01, False, 0.02).name
    'OK'
    """
    if not outcome.is_stable:
        return Level.ERROR
    if held:
        return Level.OK
    if outcome is Outcome.STABLE_FRICTION or travel > rest_travel or near_frontier:
        return Level.WARN
    return Level.OK
