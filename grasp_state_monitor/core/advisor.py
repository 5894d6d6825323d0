"""Recommendations that make a predicted grasp stable: actuator torque, spring stiffness, rest.

Without a spring the contact forces scale with Ta (paper eq. 10), so the equilibrium locus
and every outcome are independent of Ta: only the spring (eq. 15 and sect. 4.2.1) makes the
actuator torque a lever. The advisor therefore searches, within the limits of the finger
description:

* the actuator torque Ta in ``[torque_min, torque_max]`` closest to the current one;
* the spring stiffness in ``[stiffness_min, stiffness_max]`` closest to the current one;
* the spring rest angle in ``[rest_angle_min, rest_angle_max]``, if it is adjustable;

for which the predicted outcome from the current state becomes stable, each changed alone.
The search samples the range, then bisects the bracket nearest to the current value, and
returns the stable end of it. Units: N m, N m/rad, rad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.prediction import predict_grasp, Prediction
import numpy as np

__all__ = ['Recommendation', 'recommend']


@dataclass(frozen=True)
class Recommendation:
    """What to change so that the grasp ends stable.

    Attributes:
        outcome: Outcome predicted with the current settings.
        torque: Recommended actuator torque Ta (N m): the current one if the grasp is
            already stable, None if no torque within the limits makes it stable.
        torque_outcome: Outcome predicted with the recommended torque (None if none).
        stiffness: Recommended spring stiffness (N m/rad), None if none helps or it is
            not adjustable; the current one if already stable.
        rest_angle: Recommended spring rest angle (rad), None unless adjustable and helpful.
        message: What to do, in words.
    """

    outcome: Outcome
    torque: float | None
    torque_outcome: Outcome | None
    stiffness: float | None
    rest_angle: float | None
    message: str


def _nearest_stable(evaluate: Callable[[float], Prediction], current: float, lo: float,
                    hi: float, steps: int) -> tuple[float, Outcome] | None:
    """Value in [lo, hi] closest to ``current`` whose prediction is stable, or None."""
    if not hi > lo:
        return None
    grid = np.linspace(lo, hi, steps)
    stable = [evaluate(float(x)).outcome.is_stable for x in grid]
    if not any(stable):
        return None
    order = np.argsort(np.abs(grid - current))
    best = int(next(i for i in order if stable[i]))
    # Bisect between the best stable sample and its unstable neighbour toward `current`.
    toward = best - 1 if grid[best] > current else best + 1
    good = float(grid[best])
    if 0 <= toward < steps and not stable[toward]:
        bad = float(grid[toward])
        if (current - good) * (current - bad) < 0.0 or abs(current - bad) < abs(current - good):
            bad = current if lo <= current <= hi else bad
        for _ in range(12):
            mid = 0.5 * (good + bad)
            if evaluate(mid).outcome.is_stable:
                good = mid
            else:
                bad = mid
    return good, evaluate(good).outcome


def recommend(finger: Finger, shape: ContactShape, k2: float, theta2: float,
              torque: float | None = None, k1: float | None = None,
              steps: int = 17) -> Recommendation:
    """Recommend a torque or spring change that makes the predicted outcome stable.

    Args:
        finger: The finger, with its actuator and spring limits.
        shape: Local object shape at the distal contact.
        k2: Distal contact location (m).
        theta2: Distal joint angle (rad).
        torque: Current actuation torque Ta (N m); the configured one if None.
        k1: Proximal contact location (m), or None without proximal contact.
        steps: Samples per searched range before bisection.
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    now = predict_grasp(finger, shape, k1, k2, theta2, ta)
    spring = finger.spring
    if now.outcome.is_stable:
        return Recommendation(now.outcome, ta, now.outcome, spring.stiffness, None,
                              f'{now.outcome.value}: no change needed (Ta = {ta:.3g} N m)')

    act = finger.actuator
    by_torque = None
    if spring.stiffness > 0.0:
        by_torque = _nearest_stable(
            lambda x: predict_grasp(finger, shape, k1, k2, theta2, x), ta,
            act.torque_min, act.torque_max, steps)
    by_stiffness = _nearest_stable(
        lambda x: predict_grasp(finger.with_spring(stiffness=x), shape, k1, k2, theta2, ta),
        spring.stiffness, spring.stiffness_min, spring.stiffness_max, steps)
    by_rest = None
    if spring.rest_angle_adjustable and spring.stiffness > 0.0:
        by_rest = _nearest_stable(
            lambda x: predict_grasp(finger.with_spring(rest_angle=x), shape, k1, k2, theta2,
                                    ta),
            spring.rest_angle, spring.rest_angle_min, spring.rest_angle_max, steps)

    parts = []
    if by_torque is not None:
        verb = 'raise' if by_torque[0] > ta else 'lower'
        parts.append(f'{verb} Ta from {ta:.3g} to {by_torque[0]:.3g} N m '
                     f'({by_torque[1].value})')
    elif spring.stiffness == 0.0:
        parts.append('no spring: the equilibrium does not depend on Ta')
    else:
        parts.append(f'no Ta in [{act.torque_min:.3g}, {act.torque_max:.3g}] N m helps')
    if by_stiffness is not None:
        parts.append(f'set the spring stiffness to {by_stiffness[0]:.3g} N m/rad '
                     f'({by_stiffness[1].value})')
    if by_rest is not None:
        parts.append(f'set the spring rest angle to {by_rest[0]:.3g} rad ({by_rest[1].value})')
    if by_torque is None and by_stiffness is None and by_rest is None:
        parts.append('open and regrasp')
    return Recommendation(
        now.outcome,
        None if by_torque is None else by_torque[0],
        None if by_torque is None else by_torque[1],
        None if by_stiffness is None else by_stiffness[0],
        None if by_rest is None else by_rest[0],
        f'{now.outcome.value}: ' + '; '.join(parts),
    )
