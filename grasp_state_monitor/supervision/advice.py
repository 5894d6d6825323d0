"""The advisor's recommendation for a finger, recomputed at most once per period.

:func:`~grasp_state_monitor.core.advice.advisor.recommend` searches for an actuator torque
and a spring stiffness that keep the grasp, for any finger of the model (a planar finger's
springs are fixed: its advice is the torque alone); it is too slow for every joined instant,
so a finger keeps the latest one for ``recommendation_period`` s, or until the outcome or
the model changes (:class:`AdviceMemo`). At a state within the end margin of the fingertip
nothing is recommended; a losing grasp that no setting saves gets the low-margin fallback
(:func:`~grasp_state_monitor.core.advice.advisor.low_margin_torque`).
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.advice.advisor import recommend, Recommendation
from grasp_state_monitor.core.march.prediction import AnyFinger
from grasp_state_monitor.core.model.contact import ContactShape

__all__ = ['AdviceMemo', 'advice_text']


def advice_text(rec: Recommendation) -> str:
    """Return the advisor's message without its leading 'OUTCOME: '."""
    head = f'{rec.outcome.value}: '
    return rec.message[len(head):] if rec.message.startswith(head) else rec.message


class AdviceMemo:
    """The latest recommendation of a finger, its words and when it was made.

    Attributes:
        recommendation: The latest recommendation, None if none is kept.
        advice: Its message in words (:func:`advice_text`), '' if none.
        outcome: The outcome it was made for.
        time_s: Clock time (s) it was made, -inf if never.
    """

    def __init__(self) -> None:
        self.forget()

    def forget(self) -> None:
        """Drop the kept recommendation; the next :meth:`get` recomputes it."""
        self.recommendation: Recommendation | None = None
        self.advice = ''
        self.outcome: str | None = None
        self.time_s = -math.inf

    def drop(self) -> None:
        """Drop the kept recommendation, but keep its words and time (model or settings change)."""
        self.recommendation = None

    def leave_grasp(self) -> None:
        """Note that the finger has no grasp state: the next grasp gets a new recommendation."""
        self.recommendation = None
        self.outcome = None

    def get(self, now_s: float, period: float, outcome: str, finger: AnyFinger,
            shape: ContactShape, k2: float, theta2: float, ta: float,
            k1: float | None, theta1: float = 0.0) -> Recommendation:
        """Return the recommendation at clock time ``now_s`` (s), recomputed if needed.

        It is recomputed when none is kept, the outcome changed, ``period`` s passed since the
        last one, or the clock went back. Arguments as
        :func:`~grasp_state_monitor.core.advice.advisor.recommend` (m, rad, N m).
        """
        rec = self.recommendation
        if (rec is None or outcome != self.outcome or now_s - self.time_s >= period
                or now_s < self.time_s):
            rec = recommend(finger, shape, k2, theta2, ta, k1, theta1=theta1)
            self.recommendation = rec
            self.advice = advice_text(rec)
            self.outcome = outcome
            self.time_s = now_s
        return rec
