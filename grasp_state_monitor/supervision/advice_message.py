"""The monitor's outcome and its advice in one array: what the guard decides on, atomically.

The monitor publishes a finger's outcome and each piece of advice on topics of their own
(``~/<finger>/outcome``, ``~/<finger>/recommended_actuator_torque``, ...), the advice first.
An executor may still run the outcome's callback before the advice's, so a guard reading
those topics has to wait a moment (:data:`~.guard_policy.ADVICE_GRACE_S`) before it takes a
losing outcome without a recommendation as "no torque saves it". The ``~/<finger>/advice``
array (std_msgs/Float64MultiArray, latched, published on each change of any of its values,
before the separate topics) carries all four together, so a guard that reads it needs no
wait::

    [outcome_code, recommended_actuator_torque (N m), recommended_spring_stiffness
     (N m/rad), low_margin_actuator_torque (N m)]

``outcome_code`` is the grasp_state array's (:attr:`Outcome.code`, ``NO_CONTACT_CODE``,
``STALE_CODE``, ``NOT_CLOSING_CODE``); NaN is "none" for the three others.

>>> outcome_name(Outcome.EJECTION_CLOSING.code), outcome_name(-2)
('EJECTION_CLOSING', 'STALE')
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision import report as report_mod
from grasp_state_monitor.supervision.report import FingerReport

__all__ = [
    'ADVICE_FIELDS',
    'ADVICE_LABEL',
    'KNOWN_OUTCOMES',
    'Advice',
    'advice_vector',
    'outcome_name',
    'read_advice',
    'read_outcome',
]

#: The array's fields, in order (the label of its one layout dimension joins them).
ADVICE_FIELDS = ('outcome_code', 'recommended_actuator_torque',
                 'recommended_spring_stiffness', 'low_margin_actuator_torque')
ADVICE_LABEL = ','.join(ADVICE_FIELDS)
_SUPERVISOR_CODES = {report_mod.NO_CONTACT_CODE: report_mod.NO_CONTACT,
                     report_mod.STALE_CODE: report_mod.STALE,
                     report_mod.NOT_CLOSING_CODE: report_mod.NOT_CLOSING}
#: Every outcome the monitor publishes: the :class:`Outcome` values and the supervisor's own.
KNOWN_OUTCOMES = frozenset(o.value for o in Outcome) | frozenset(_SUPERVISOR_CODES.values())
#: Characters of an unknown outcome that a message quotes.
_QUOTED_CHARS = 60


@dataclass(frozen=True)
class Advice:
    """One advice array read back.

    Attributes:
        outcome: The outcome's name.
        torque: Recommended actuator torque (N m), NaN = none.
        stiffness: Recommended spring stiffness (N m/rad), NaN = none.
        low_margin: Low-margin actuator torque (N m), NaN = none.
    """

    outcome: str
    torque: float
    stiffness: float
    low_margin: float


def advice_vector(report: FingerReport) -> list[float]:
    """Return the advice array of a report (module docstring)."""
    return [float(report.outcome_code), report.recommended_actuator_torque,
            report.recommended_spring_stiffness, report.low_margin_actuator_torque]


def outcome_name(code: float) -> str:
    """Return the outcome name of an ``outcome_code``.

    Raises:
        ValueError: for a code that names no outcome.
    """
    if not math.isfinite(code) or code != int(code):
        raise ValueError(f'outcome_code: not an integer ({code!r})')
    if int(code) in _SUPERVISOR_CODES:
        return _SUPERVISOR_CODES[int(code)]
    if not 0 <= int(code) < len(Outcome):
        raise ValueError(f'outcome_code: {int(code)} names no outcome')
    return Outcome.from_code(int(code)).value


def read_advice(label: str, data: Sequence[float]) -> Advice:
    """Read an advice array from its layout label and data.

    Raises:
        ValueError: if the label is not :data:`ADVICE_LABEL`, the size is not 4 or the
            outcome code names no outcome.
    """
    if label != ADVICE_LABEL or len(data) != len(ADVICE_FIELDS):
        raise ValueError(f'advice: expected {len(ADVICE_FIELDS)} values labelled '
                         f"'{ADVICE_LABEL}' (got {len(data)} labelled {_quoted(label)})")
    values = [float(v) for v in data[1:]]
    for name, v in zip(ADVICE_FIELDS[1:], values, strict=True):
        if math.isinf(v):
            raise ValueError(f'advice: {name} must be finite, or NaN for none (got {v!r})')
    return Advice(outcome_name(data[0]), *values)


def read_outcome(text: str) -> str:
    """Return an outcome read from the monitor's ``~/<finger>/outcome`` topic.

    Raises:
        ValueError: for a text that is not one of :data:`KNOWN_OUTCOMES` (quoted, clipped).

    >>> read_outcome('STALE')
    'STALE'
    >>> read_outcome('stale ')
    Traceback (most recent call last):
    ...
    ValueError: outcome: 'stale ' is not an outcome of the monitor
    """
    if text not in KNOWN_OUTCOMES:
        raise ValueError(f'outcome: {_quoted(text)} is not an outcome of the monitor')
    return text


def _quoted(text: str) -> str:
    """Return ``repr(text)`` clipped to :data:`_QUOTED_CHARS` characters of the text."""
    if len(text) <= _QUOTED_CHARS:
        return repr(text)
    return f'{text[:_QUOTED_CHARS]!r}... ({len(text)} characters)'
