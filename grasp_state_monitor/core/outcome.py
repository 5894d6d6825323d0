"""The vocabulary of final grasp outcomes shared by the core, the node, reports and topics.

The names follow the stability regions of the grasp-state plane (paper sect. 4.1, Figs. 9-12).
"""

from __future__ import annotations

import enum

__all__ = ['Outcome']


class Outcome(enum.StrEnum):
    """Final outcome of a grasp state.

    A state with both contacts and f1, f2 >= 0 is ``STABLE_TWO_CONTACT``. A state with the
    distal contact only slides along its contact trajectory until one of the other outcomes.
    The last two occur only for planar fingers with a transmission stop or an input travel
    (:mod:`~grasp_state_monitor.core.model.planar`); they come last so that the raster codes of the
    paper's outcomes are unchanged.
    """

    STABLE_TWO_CONTACT = 'STABLE_TWO_CONTACT'
    """Both phalanges touch the object and both contact forces are >= 0 (paper eq. 5)."""
    STABLE_EQUILIBRIUM = 'STABLE_EQUILIBRIUM'
    """The sliding state reaches the attractive part of the equilibrium locus (paper eq. 6)."""
    STABLE_JOINT_LIMIT = 'STABLE_JOINT_LIMIT'
    """The sliding state is stopped by a mechanical limit of the distal joint."""
    STABLE_FRICTION = 'STABLE_FRICTION'
    """The state is (or enters) the friction band and static friction holds it (sect. 4.2.2)."""
    EJECTION_CLOSING = 'EJECTION_CLOSING'
    """The contact leaves the fingertip (k2 reaches l2) with theta2 increasing."""
    EJECTION_OPENING = 'EJECTION_OPENING'
    """The contact leaves the fingertip (k2 reaches l2) with theta2 decreasing."""
    DISTAL_CONTACT_LOST = 'DISTAL_CONTACT_LOST'
    """The distal force becomes negative: hyperflexion or hyperextension (f2 < 0)."""
    DEGENERATE = 'DEGENERATE'
    """The path meets a spring degeneracy (paper eq. 15): no equilibrium can be reached."""
    STABLE_TRANSMISSION_STOP = 'STABLE_TRANSMISSION_STOP'
    """The slide ends on a stop inside the transmission (a planar finger's coupler limit, as
    the Robotiq 2F-85's): the finger rests there, locked against the object."""
    STABLE_INPUT_LIMIT = 'STABLE_INPUT_LIMIT'
    """The slide ends where the actuated input reaches the end of its travel: the input no
    longer drives the finger and the state rests there against the object."""

    @property
    def is_stable(self) -> bool:
        """Whether the object stays in the hand."""
        return self in _STABLE

    @property
    def is_ejection(self) -> bool:
        """Whether the object leaves the fingertip."""
        return self in (Outcome.EJECTION_CLOSING, Outcome.EJECTION_OPENING)

    @property
    def code(self) -> int:
        """Small integer code used in raster arrays (index in declaration order)."""
        return _CODES[self]

    @classmethod
    def from_code(cls, code: int) -> Outcome:
        """Return the outcome with the given raster code."""
        return _BY_CODE[int(code)]


_STABLE = frozenset(
    (
        Outcome.STABLE_TWO_CONTACT,
        Outcome.STABLE_EQUILIBRIUM,
        Outcome.STABLE_JOINT_LIMIT,
        Outcome.STABLE_FRICTION,
        Outcome.STABLE_TRANSMISSION_STOP,
        Outcome.STABLE_INPUT_LIMIT,
    )
)
_BY_CODE = tuple(Outcome)
_CODES = {outcome: i for i, outcome in enumerate(_BY_CODE)}
