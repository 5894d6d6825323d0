"""Where does a grasp end up? Exact prediction of one live grasp state.

:func:`predict` answers for a distal-only contact of any local shape (point, circle, line);
:func:`predict_grasp` adds the two-contact case (paper eq. 5) for what a tactile monitor
observes. Both return a :class:`Prediction`, in the vocabulary of
:class:`~grasp_state_monitor.core.outcome.Outcome`. :class:`LivePredictor` answers like
:func:`predict_grasp` for the successive states of one live finger, reusing the march of a
slide while the states stay on its contact trajectory.

Units: contact locations in metres (or the finger's unit), angles in radians, torques in
N m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.line_contact import HELD, line_decision, LineRule, VERTEX1
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.sliding import (
    ContactFamily,
    event_outcome,
    March,
    march_state,
    theta2_direction,
    TrajectoryMemo,
)
from grasp_state_monitor.core.statics import contact_forces_at
import numpy as np

__all__ = ['KEPT_STATES', 'LivePredictor', 'Prediction', 'event_outcome', 'predict',
           'predict_grasp']


@dataclass(frozen=True)
class Prediction:
    """Predicted end of a grasp state.

    Attributes:
        outcome: Final outcome.
        final_k2: Contact location where the motion ends (m).
        final_theta2: Distal joint angle where the motion ends (rad).
        travel: Rotation of the proximal phalanx until then, |delta theta1| (rad); divide by
            the observed |d theta1/dt| (rad/s) for a time-to-event (s).
        theta1_direction: +1 if the proximal phalanx closes (f1 > 0), -1 if it opens, 0 at
            rest.
        theta2_direction: Sign of d theta2/dt when the motion ends (+1 flexing), 0 at rest.
        rule: For a line contact, the paper sect. 4.3.1 rule that decided; else None.
    """

    outcome: Outcome
    final_k2: float
    final_theta2: float
    travel: float
    theta1_direction: int
    theta2_direction: int = 0
    rule: LineRule | None = None

    def time_to_event(self, theta1_rate: float) -> float:
        """Time (s) until the end, at the observed proximal joint rate (rad/s).

        Returns 0 at rest and ``inf`` when the finger is not moving.
        """
        if self.travel == 0.0:
            return 0.0
        rate = abs(theta1_rate)
        return self.travel / rate if rate > 0.0 and math.isfinite(rate) else math.inf


def _from_march(m: March) -> Prediction:
    return Prediction(event_outcome(m.event, m.theta2_direction), m.final_k2, m.final_theta2,
                      m.travel, -m.beta_direction, m.theta2_direction)


def _point_or_circle(finger: Finger, radius: float, k2: float, theta2: float,
                     torque: float | None) -> Prediction:
    return _from_march(march_state(finger, ContactFamily(finger.l1, radius), k2, theta2, torque))


def _checked_state(finger: Finger, k2: float, theta2: float) -> tuple[float, float]:
    k2 = float(k2)
    theta2 = float(theta2)
    if not (math.isfinite(k2) and math.isfinite(theta2)):
        raise ValueError(f'grasp state must be finite (got k2 = {k2}, theta2 = {theta2})')
    if not 0.0 < k2 <= finger.l2 * (1 + 1e-9):
        raise ValueError(f'k2 = {k2:.6g} lies outside the distal phalanx (0, {finger.l2:g}]')
    return k2, theta2


def predict(finger: Finger, shape: ContactShape, k2: float, theta2: float,
            torque: float | None = None) -> Prediction:
    """Predict the end of a distal-only grasp state (paper sect. 4).

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        k2: Contact location on the distal phalanx from O1 (m), in (0, l2]; for a line, the
            vertex nearer the distal joint.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the configured Ta if None.

    Raises:
        ValueError: if k2 or theta2 is not finite or k2 is outside (0, l2].
    """
    k2, theta2 = _checked_state(finger, k2, theta2)
    if shape.kind != 'line':
        return _point_or_circle(finger, shape.radius, k2, theta2, torque)
    return _predict_line(finger, shape.length, k2, theta2, torque)


def _predict_line(finger: Finger, length: float, k2: float, theta2: float,
                  torque: float | None) -> Prediction:
    """Line contact from its two vertices (paper sect. 4.3.1), see :mod:`line_contact`."""
    k2b = k2 + length
    v1 = _point_or_circle(finger, 0.0, k2, theta2, torque)
    v2 = _point_or_circle(finger, 0.0, k2b, theta2, torque) if k2b <= finger.l2 else v1
    return _line_outcome(finger, k2, k2b, theta2, torque, v1, v2)


def _line_outcome(finger: Finger, k2: float, k2b: float, theta2: float, torque: float | None,
                  v1: Prediction, v2: Prediction) -> Prediction:
    """Apply the line rules to the predictions of vertex 1 (at k2) and vertex 2 (at k2b)."""
    point = ContactFamily(finger.l1)
    on = k2b <= finger.l2
    dirs = theta2_direction(finger, point, np.array([k2, min(k2b, finger.l2)]),
                            np.array([theta2, theta2]), torque)
    decider, rule = line_decision(v1.outcome.is_stable, dirs[0], on, v2.outcome.is_stable,
                                  dirs[1])
    line_rule = list(LineRule)[int(rule)]
    if int(decider) == HELD:
        return Prediction(Outcome.STABLE_EQUILIBRIUM, k2, theta2, 0.0, 0, 0, line_rule)
    chosen = v1 if int(decider) == VERTEX1 else v2
    return dataclasses.replace(chosen, rule=line_rule)


def _two_contact(finger: Finger, k1: float | None, k2: float | None, theta2: float,
                 torque: float | None) -> Prediction | None:
    """Return the answer of :func:`predict_grasp` that needs no slide, else None."""
    if k2 is None:
        raise ValueError('no distal contact: there is no grasp state to predict')
    if k1 is not None:
        f1, f2 = contact_forces_at(finger, float(k1), float(k2), float(theta2), torque=torque)
        if f2 < 0.0:
            return Prediction(Outcome.DISTAL_CONTACT_LOST, float(k2), float(theta2), 0.0, 0)
        if f1 >= 0.0:
            return Prediction(Outcome.STABLE_TWO_CONTACT, float(k2), float(theta2), 0.0, 0)
    return None


def predict_grasp(finger: Finger, shape: ContactShape, k1: float | None, k2: float | None,
                  theta2: float, torque: float | None = None) -> Prediction:
    """Predict the end of an observed grasp state with zero, one or two contacts.

    With both contacts and f1, f2 >= 0 the grasp is ``STABLE_TWO_CONTACT`` (paper eq. 5).
    With f2 < 0 the distal contact is lost. With f1 < 0 (or the proximal contact missing) the
    proximal contact is or will be lost and the distal contact slides: :func:`predict`.

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        k1: Proximal contact location from O (m), or None without proximal contact.
        k2: Distal contact location from O1 (m), or None without distal contact.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the configured Ta if None.

    Raises:
        ValueError: if there is no distal contact, or a value is out of range.
    """
    held = _two_contact(finger, k1, k2, theta2, torque)
    if held is not None:
        return held
    assert k2 is not None
    return predict(finger, shape, k2, theta2, torque)


#: Most states whose answers a :class:`LivePredictor` with ``cache`` keeps (then it starts
#: afresh): about 100 MB at most, whatever the length of the bag.
KEPT_STATES = 1 << 18


class LivePredictor:
    """:func:`predict_grasp` for the successive states of one live finger.

    During a slide the object is fixed, so the successive distal-only states lie on one
    contact trajectory and end at the same event: the march of the slide is kept and reused
    (:class:`~grasp_state_monitor.core.sliding.TrajectoryMemo`) while the states stay on its
    trajectory, move the same way at the same torque and have not reached the event; any
    other state is marched afresh. The answers are those of :func:`predict_grasp` (same
    outcome; end state and travel to the march's accuracy). A line contact keeps one march
    per vertex, each reused only on its own trajectory.

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        cache: Keep every march (see :class:`~grasp_state_monitor.core.sliding.TrajectoryMemo`):
            the same answers, value for value, with less work for states seen before.
    """

    def __init__(self, finger: Finger, shape: ContactShape, cache: bool = False) -> None:
        self.finger = finger
        self.shape = shape
        self.cache = cache
        # With the cache: (state, torque, kept marches before) -> (answer, kept marches after).
        # An answer is a pure function of the state, the torque and the kept marches, so a
        # state seen again with the same kept marches gets the same answer without work.
        self._answers: dict[tuple[Any, ...],
                            tuple[Prediction, tuple[Any, ...], tuple[Any, ...]]] | None = (
            {} if cache else None)
        self._memos: tuple[TrajectoryMemo, ...]
        if shape.kind == 'line':
            point = ContactFamily(finger.l1)
            self._memos = (TrajectoryMemo(finger, point, cache=cache),
                           TrajectoryMemo(finger, point, cache=cache))
        else:
            self._memos = (TrajectoryMemo(finger, ContactFamily(finger.l1, shape.radius),
                                          cache=cache),)

    @property
    def reused(self) -> int:
        """Number of marches answered from a kept march."""
        return sum(m.reused for m in self._memos)

    @property
    def marched(self) -> int:
        """Number of marches run."""
        return sum(m.marched for m in self._memos)

    def reset(self) -> None:
        """Forget the kept marches."""
        for memo in self._memos:
            memo.reset()

    def predict(self, k2: float, theta2: float, torque: float | None = None) -> Prediction:
        """Like :func:`predict` with this predictor's finger and shape (m, rad, N m).

        Raises:
            ValueError: if k2 or theta2 is not finite or k2 is outside (0, l2].
        """
        k2, theta2 = _checked_state(self.finger, k2, theta2)
        memos = self._memos
        v1 = _from_march(memos[0].march(k2, theta2, torque))
        if self.shape.kind != 'line':
            return v1
        k2b = k2 + self.shape.length
        v2 = _from_march(memos[1].march(k2b, theta2, torque)) if k2b <= self.finger.l2 else v1
        return _line_outcome(self.finger, k2, k2b, theta2, torque, v1, v2)

    def predict_grasp(self, k1: float | None, k2: float | None, theta2: float,
                      torque: float | None = None) -> Prediction:
        """Like :func:`predict_grasp` with this predictor's finger and shape (m, rad, N m).

        Raises:
            ValueError: if there is no distal contact, or a value is out of range.
        """
        answers = self._answers
        if answers is None or theta2 == 0.0:   # 0.0 and -0.0: one key, maybe two answers
            return self._predict_grasp(k1, k2, theta2, torque)
        memos = self._memos
        key = (k1, k2, theta2, torque, memos[0].state_key(),
               memos[1].state_key() if len(memos) > 1 else None)
        known = answers.get(key)
        if known is not None:
            for m, state in zip(memos, known[1], strict=True):
                m.restore(state)
            return known[0]
        if len(answers) >= KEPT_STATES:   # bounded memory; dropping answers changes none
            answers.clear()
        before = tuple(m.state() for m in memos)   # kept: the key names it by identity
        out = self._predict_grasp(k1, k2, theta2, torque)
        answers[key] = (out, tuple(m.state() for m in memos), before)
        return out

    def _predict_grasp(self, k1: float | None, k2: float | None, theta2: float,
                       torque: float | None) -> Prediction:
        held = _two_contact(self.finger, k1, k2, theta2, torque)
        if held is not None:
            return held
        assert k2 is not None
        return self.predict(k2, theta2, torque)
