"""The message of a finger's status: what happens next, in words.

Pure functions of the prediction and the assessment
(:mod:`grasp_state_monitor.supervision.assess`); numbers are given with their units (N,
rad, s) and k2 relative to l2.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.assess import Assessment
from grasp_state_monitor.supervision.outlook import MIN_OBSERVED_TRAVEL

__all__ = ['ON_AXIS_TEXT', 'UNKNOWN_TIME', 'describe', 'no_contact_text', 'not_closing_text',
           'pads_touch_text', 'when']

#: Appended to the message of a grasp whose proximal contact lies on the proximal joint's
#: axis (:func:`~grasp_state_monitor.supervision.assess.on_axis`).
ON_AXIS_TEXT = ("; the proximal contact lies on the proximal joint's axis (x = 0): it carries "
                'no torque, so the finger moves as on the distal contact alone')
#: When an event comes that an uncalibrated finger's slide cannot time yet (a NaN time).
UNKNOWN_TIME = (f'at a time not known yet (no calibrated damping: the slide is timed once '
                f'theta1 has moved {MIN_OBSERVED_TRAVEL:g} rad)')

_STABLE = frozenset(o for o in Outcome if o.is_stable)


def when(tte: float) -> str:
    """Say when an event comes, from its time to event (s): 'now', 'in 1.50 s', not yet known.

    >>> when(0.0), when(1.5)
    ('now', 'in 1.50 s')
    >>> when(float('nan')) == UNKNOWN_TIME
    True
    """
    if tte == 0.0:
        return 'now'
    if tte != tte:
        return UNKNOWN_TIME
    if math.isinf(tte):
        return 'once the finger moves (no motion observed)'
    return f'in {tte:.2f} s'


_ENDS = {
    Outcome.STABLE_EQUILIBRIUM: 'comes to rest on the equilibrium locus',
    Outcome.STABLE_JOINT_LIMIT: 'is stopped by the distal joint limit',
    Outcome.STABLE_FRICTION: 'is then held by friction',
    Outcome.STABLE_TWO_CONTACT: 'reaches the distal joint and rests on both phalanges',
    Outcome.STABLE_TRANSMISSION_STOP: 'is stopped by the transmission stop',
    Outcome.STABLE_INPUT_LIMIT: 'is stopped where the input reaches the end of its travel',
}
_RESTS = {
    Outcome.STABLE_EQUILIBRIUM: 'object at rest on the equilibrium locus',
    Outcome.STABLE_JOINT_LIMIT: 'object at rest against the distal joint limit',
    Outcome.STABLE_FRICTION: 'object held by friction',
    Outcome.STABLE_TWO_CONTACT: 'object at rest against both phalanges',
    Outcome.STABLE_TRANSMISSION_STOP: 'object at rest, the transmission on its stop',
    Outcome.STABLE_INPUT_LIMIT: 'object at rest, the input at the end of its travel',
}


def no_contact_text(proximal_contact: bool) -> str:
    """Return the message of a finger with fresh inputs but no distal contact."""
    text = 'no object in contact'
    if proximal_contact:
        text += ' at the distal phalanx (proximal contact only)'
    return text


def pads_touch_text(k2: float, gap: float) -> str:
    """Return the message of a distal contact that is the opposing finger's pad.

    ``k2`` (m) is the contact's location, ``gap`` (m) the distance of the pad's end from
    the hand's mid-plane (negative past it).

    >>> pads_touch_text(0.0418, -0.0002)[22:76]
    'the pads touch each other (the contact at k2 = 41.8 mm'
    """
    return (f'no object in contact: the pads touch each other (the contact at k2 = '
            f"{k2 * 1e3:.1f} mm is the other finger's pad, this pad's end is "
            f"{gap * 1e3:.1f} mm from the hand's mid-plane)")


def not_closing_text(torque: float) -> str:
    """Return the message of a grasp whose actuator does not close the finger (Ta <= 0 N m).

    >>> not_closing_text(-0.5)[:64]
    'the actuator does not close the finger (live Ta = -0.5 N m <= 0)'
    """
    return (f'the actuator does not close the finger (live Ta = {torque:.4g} N m <= 0): no '
            'prediction, the plane holds for a closing actuator')


def describe(a: Assessment, l2: float, margin: int, advice: str, start: float = 0.0) -> str:
    """Say what happens next to a grasp, in words.

    Args:
        a: The assessment of the grasp state.
        l2: Distal phalanx length (m), for k2/l2.
        margin: The frontier margin (plane cells), named when the frontier test fired.
        advice: The advisor's advice (:func:`~grasp_state_monitor.supervision.advice.advice_text`),
            appended for a non-stable outcome.
        start: Where the distal pad's face starts (m; the 2F-85's: 7.02 mm; 0: at k2 = 0).
    """
    if a.held:
        return f'stable two-contact grasp: f1 = {a.f1:.3g} N, f2 = {a.f2:.3g} N'
    if a.prediction.outcome in _STABLE:
        return _stable_text(a, l2, margin)
    return f'{_loss_text(a, l2, start)}; {advice}'


def _stable_text(a: Assessment, l2: float, margin: int) -> str:
    """Words of a grasp that ends stable: at rest, or after a slide."""
    pred = a.prediction
    outcome = pred.outcome
    end = f'k2/l2 = {pred.final_k2 / l2:.2f}, theta2 = {pred.final_theta2:.2f} rad'
    if a.at_rest:
        text = f'{_RESTS[outcome]} at {end}'
        if outcome is Outcome.STABLE_FRICTION:
            text += ': it slides if friction drops'
    else:
        motion = 'closing' if pred.theta1_direction > 0 else 'opening'
        text = f'object slides ({motion}) and {_ENDS[outcome]} {when(a.time_to_event)} at {end}'
    if a.near_frontier:
        text += f'; near a frontier: a non-stable outcome lies within {margin} plane cells'
    return text


def _lost_now(a: Assessment, start: float) -> str:
    """Words of a distal contact lost at once: below the pad's face (``start``, m), or f2 < 0.

    >>> from grasp_state_monitor.supervision.assess import Assessment
    >>> a = Assessment(None, 1e-9, 0.0, 5.0, None, False, False, 0.0, False)  # type: ignore
    >>> _lost_now(a, 0.00702)[30:]
    'it lies at k2 = 0.0 mm, below the pad face that starts at 7.0 mm'
    """
    if a.k2 < start:
        return (f'distal contact is being lost: it lies at k2 = {a.k2 * 1e3:.1f} mm, below the '
                f'pad face that starts at {start * 1e3:.1f} mm')
    if a.f2 < 0.0:
        return (f'distal contact is being lost: f2 = {a.f2:.3g} N < 0 '
                '(hyperflexion or hyperextension)')
    return f'distal contact is being lost (f2 = {a.f2:.3g} N)'


def _loss_text(a: Assessment, l2: float, start: float = 0.0) -> str:
    """Words of a grasp that ends in an ejection, a lost distal contact or a degeneracy.

    ``start`` (m) is where the distal pad's face starts (0: at the joint's foot).
    """
    pred = a.prediction
    outcome = pred.outcome
    tte = a.time_to_event
    if outcome.is_ejection:
        motion = 'closing' if outcome is Outcome.EJECTION_CLOSING else 'opening'
        return (f'object will be ejected while {motion} {when(tte)} at '
                f'k2/l2 = {pred.final_k2 / l2:.2f}')
    if outcome is Outcome.DISTAL_CONTACT_LOST:
        if pred.travel == 0.0:
            return _lost_now(a, start)
        return (f'distal contact will be lost (f2 < 0: hyperflexion or hyperextension) '
                f'{when(tte)} at theta2 = {pred.final_theta2:.2f} rad')
    return (f'spring degeneracy {when(tte)} at theta2 = {pred.final_theta2:.2f} rad: '
            'no equilibrium can be reached')
