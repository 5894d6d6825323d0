"""The advisor's recommendation for a finger, recomputed at most once per period.

:func:`~grasp_state_monitor.core.advisor.recommend` searches for an actuator torque and a
spring stiffness that keep the grasp; it is too slow for every joined instant, so a finger
keeps the latest one for ``recommendation_period`` s, or until the outcome or the model
changes (:class:`AdviceMemo`).

A planar finger's advice is the actuator torque only (:func:`recommend_planar_torque`): the
same search (samples of ``[torque_min, torque_max]``, then bisection toward the current Ta)
and the same margin (:data:`~grasp_state_monitor.core.advisor.DEFAULT_MARGIN`: the end at
least 0.5 % of l2 inside the pad, stable at Ta x 0.8 and Ta x 1.2, and no advice at a state
within that 0.5 % of the tip), on the planar prediction, and the same low-margin fallback
for a losing grasp (:func:`~grasp_state_monitor.core.advisor.low_margin_torque`). Its
springs are not recommended (the recommended stiffness is None).
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.advisor import (
    _nearest_stable,
    at_fingertip,
    DEFAULT_MARGIN,
    fingertip_text,
    low_margin_text,
    low_margin_torque,
    Margin,
    recommend,
    Recommendation,
)
from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.supervision.assess import planar_forces_and_prediction

__all__ = ['AdviceMemo', 'advice_text', 'recommend_planar_torque']


def advice_text(rec: Recommendation) -> str:
    """Return the advisor's message without its leading 'OUTCOME: '."""
    head = f'{rec.outcome.value}: '
    return rec.message[len(head):] if rec.message.startswith(head) else rec.message


def recommend_planar_torque(finger: PlanarFinger, shape: ContactShape, k1: float | None,
                            k2: float, theta1: float, theta2: float, ta: float,
                            steps: int = 9, margin: Margin = DEFAULT_MARGIN) -> Recommendation:
    """Recommend the actuator torque Ta (N m) that keeps a planar finger's grasp, if any.

    Ta in ``[torque_min, torque_max]`` nearest to ``ta`` whose prediction from the state
    (m, rad) is stable with ``margin`` (see the module doc); the current Ta if it already
    is, or if the grasp is stable and no torque meets the margin; None if none helps.
    """
    radius = shape.radius if shape.kind == 'circle' else 0.0

    def predict(torque: float) -> Prediction:
        return planar_forces_and_prediction(finger, radius, k1, k2, theta1, theta2,
                                            torque)[2]

    def meets(torque: float, pred: Prediction | None = None) -> bool:
        if at_fingertip(finger.l2, k2, margin):
            return False
        pred = pred or predict(torque)
        if not pred.outcome.is_stable or pred.final_k2 > (1.0 - margin.end) * finger.l2:
            return False
        factors = (1.0 + margin.torque, 1.0 - margin.torque)
        return margin.torque == 0.0 or all(predict(torque * f).outcome.is_stable
                                           for f in factors)

    now = predict(ta)
    head = f'{now.outcome.value}: '
    if meets(ta, now):
        return Recommendation(now.outcome, ta, now.outcome, None, None,
                              f'{head}no change needed (Ta = {ta:.3g} N m)')
    if at_fingertip(finger.l2, k2, margin):
        return Recommendation(now.outcome, None, None, None, None,
                              head + fingertip_text(k2 / finger.l2))
    act = finger.actuator
    best = _nearest_stable(meets, ta, act.torque_min, act.torque_max, steps)
    stable = now.outcome.is_stable
    if stable:
        head += 'stable, within the margin of a frontier: '
    if best is None:
        low = None if stable else low_margin_torque(predict, finger.l2, act.torque_min,
                                                    act.torque_max, steps, margin)
        last = 'keep the settings' if stable else (
            'open and regrasp' if low is None else low_margin_text(*low))
        advice = f'no Ta in [{act.torque_min:.3g}, {act.torque_max:.3g}] N m helps; {last}'
        return Recommendation(now.outcome, ta if stable else None,
                              now.outcome if stable else None, None, None, head + advice,
                              None if low is None else low[0])
    outcome = predict(best).outcome
    verb = 'raise' if best > ta else 'lower'
    return Recommendation(now.outcome, best, outcome, None, None,
                          f'{head}{verb} Ta from {ta:.3g} to {best:.3g} N m ({outcome.value})')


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

    def get(self, now_s: float, period: float, outcome: str, finger: Finger,
            shape: ContactShape, k2: float, theta2: float, ta: float,
            k1: float | None, planar: PlanarFinger | None = None,
            theta1: float = 0.0) -> Recommendation:
        """Return the recommendation at clock time ``now_s`` (s), recomputed if needed.

        It is recomputed when none is kept, the outcome changed, ``period`` s passed since the
        last one, or the clock went back. Arguments as
        :func:`~grasp_state_monitor.core.advisor.recommend` (m, rad, N m); a planar finger
        (``planar``, at ``theta1`` rad) gets :func:`recommend_planar_torque`.
        """
        rec = self.recommendation
        if (rec is None or outcome != self.outcome or now_s - self.time_s >= period
                or now_s < self.time_s):
            if planar is None:
                rec = recommend(finger, shape, k2, theta2, ta, k1)
            else:
                rec = recommend_planar_torque(planar, shape, k1, k2, theta1, theta2, ta)
            self.recommendation = rec
            self.advice = advice_text(rec)
            self.outcome = outcome
            self.time_s = now_s
        return rec
