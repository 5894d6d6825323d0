"""Recommendations that make a predicted grasp stable: actuator torque, spring stiffness, rest.

Without a spring the contact forces scale with Ta (paper eq. 10), so the equilibrium locus
and every outcome are independent of Ta: only a spring (eq. 15 and sect. 4.2.1; a planar
finger's at either joint) makes the actuator torque a lever. The advisor therefore searches,
within the limits of the finger description, for any finger of the model:

* the actuator torque Ta in ``[torque_min, torque_max]`` closest to the current one;
* the distal spring's stiffness in ``[stiffness_min, stiffness_max]`` closest to the current
  one, and its rest angle in ``[rest_angle_min, rest_angle_max]`` if it is adjustable, for a
  finger whose description gives those ranges (the paper's: a
  :class:`~grasp_state_monitor.core.model.finger.Spring`; a planar finger's springs are
  fixed, its advice is the torque alone);

for which the predicted outcome from the current state becomes stable *with a margin*, each
changed alone. The search samples the range, then bisects the bracket nearest to the current
value, and returns the end of it that meets the margin. Units: N m, N m/rad, rad.

The margin (:class:`Margin`). The stable setting nearest to an ejection lies on a frontier:
there the predicted slide ends on the fingertip (k2 = l2), and a setting a little off either
way ejects. A setting meets the margin when, from the current state,

* the predicted outcome is stable and the predicted end lies at least ``end`` l2 inside the
  distal phalanx: final k2 <= (1 - ``end``) l2; and
* the predicted outcome stays stable with the actuator torque perturbed by the relative
  ``torque`` margin, at Ta (1 - ``torque``) and Ta (1 + ``torque``) (always, without a
  spring: the outcome then does not depend on Ta).

The end margin applies to the final contact location whatever the outcome (a two-contact
grasp ends where it is), and to the current one: a state within ``end`` l2 of the fingertip
(a pad sensor reports a contact beyond it clamped to k2 = l2) is on the frontier by
definition, so no setting meets the margin there and nothing is recommended, not even the
current settings (:func:`at_fingertip`).

The default, :data:`DEFAULT_MARGIN` (end 0.005, torque 0.2), was chosen from MuJoCo runs
(``test/core/test_advisor_margin.py``): for Table 1 set 2 at l1 = 0.05 m with a distal
spring, point contact, MuJoCo holds up to 0.93-1.02 times the frontier torque (an
independent simulation in issue 11: 0.88-1.14). Without margin it loses 45 of 96 starts at
the advice; the end margin alone, or a torque margin of 0.15 or more alone, loses none. 0.2
keeps the advice at most 1 / 1.2 = 0.83 times the frontier, below 0.88; 0.005 l2 is the
contact-location noise near a frontier measured in issue 11. A grasp already stable with
the margin needs no change; one stable without it gets the nearest setting that meets it,
or keeps its settings if none does. A losing grasp that no setting saves with the margin
gets "open and regrasp", and with it, flagged as low-margin, the torque within the limits
that is predicted to hold with the largest margin, if one is (:func:`low_margin_torque`;
not at the fingertip): the hand decides between the two.
:data:`NO_MARGIN` gives the frontier settings themselves.
"""

from __future__ import annotations

from collections.abc import Callable
import dataclasses
from dataclasses import dataclass
import math

from grasp_state_monitor.core.march.prediction import AnyFinger, predict_grasp, Prediction
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Spring
from grasp_state_monitor.core.model.planar import as_planar, PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
import numpy as np

__all__ = [
    'DEFAULT_MARGIN',
    'NO_MARGIN',
    'Margin',
    'Recommendation',
    'at_fingertip',
    'fingertip_text',
    'has_spring',
    'low_margin_text',
    'low_margin_torque',
    'meets_margin',
    'recommend',
]


@dataclass(frozen=True)
class Margin:
    """How far inside the stable settings a recommendation must lie (see the module doc).

    Attributes:
        end: Distance the predicted end must keep from the fingertip, as a fraction of l2,
            in [0, 1): final k2 <= (1 - end) l2.
        torque: Relative perturbation of the actuator torque, in [0, 1), under which the
            predicted outcome must stay stable: at Ta (1 - torque) and Ta (1 + torque).

    Raises:
        ValueError: if a margin is not a finite number in [0, 1).

    >>> Margin(end=0.01, torque=0.1).torque
    0.1
    """

    end: float = 0.005
    torque: float = 0.2

    def __post_init__(self) -> None:
        """Check both margins."""
        for name in ('end', 'torque'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f'margin.{name}: must be a number in [0, 1) (got {value!r})')


#: The margin of every recommendation unless the caller gives another.
DEFAULT_MARGIN = Margin()
#: No margin: the recommendation is the stable setting on the frontier itself.
NO_MARGIN = Margin(end=0.0, torque=0.0)


@dataclass(frozen=True)
class Recommendation:
    """What to change so that the grasp ends stable.

    Attributes:
        outcome: Outcome predicted with the current settings.
        torque: Recommended actuator torque Ta (N m): the current one if the grasp is
            already stable (with the margin, or with no torque in the limits that gives it),
            None if no torque within the limits makes it stable with the margin.
        torque_outcome: Outcome predicted with the recommended torque (None if none).
        stiffness: Recommended spring stiffness (N m/rad), None if none helps or it is
            not adjustable; the current one if already stable.
        rest_angle: Recommended spring rest angle (rad), None unless adjustable and helpful.
        message: What to do, in words.
        low_margin_torque: For a losing grasp that no setting saves with the margin: the
            torque within the limits predicted to hold with the largest margin
            (:func:`low_margin_torque`), flagged so (N m); None otherwise.
    """

    outcome: Outcome
    torque: float | None
    torque_outcome: Outcome | None
    stiffness: float | None
    rest_angle: float | None
    message: str
    low_margin_torque: float | None = None


def at_fingertip(l2: float, k2: float, margin: Margin = DEFAULT_MARGIN) -> bool:
    """Whether a contact at k2 lies within the end margin of the fingertip: k2 > (1 - end) l2.

    Such a state is on the frontier: no setting meets the margin there (module doc).

    >>> at_fingertip(0.05, 0.05), at_fingertip(0.05, 0.049), at_fingertip(0.05, 0.05, NO_MARGIN)
    (True, False, False)
    """
    return margin.end > 0.0 and k2 > (1.0 - margin.end) * l2


def has_spring(finger: AnyFinger) -> bool:
    """Whether a spring acts at a joint of the finger: else no outcome depends on Ta.

    Without springs the joint torques, and so every contact force, scale with Ta (paper
    eq. 10; :meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.joint_torques`).
    """
    model = as_planar(finger)
    return model.proximal_spring.stiffness > 0.0 or model.distal_spring.stiffness > 0.0


def meets_margin(finger: AnyFinger, shape: ContactShape, k1: float | None, k2: float,
                 theta2: float, torque: float, margin: Margin = DEFAULT_MARGIN,
                 prediction: Prediction | None = None, theta1: float = 0.0) -> bool:
    """Whether a setting ends stable with the margin, from the given state.

    Args:
        finger: The finger with the setting (spring) to judge.
        shape: Local object shape at the distal contact.
        k1: Proximal contact location (m), or None without proximal contact.
        k2: Distal contact location (m).
        theta2: Distal joint angle (rad).
        torque: Actuator torque Ta (N m).
        margin: The margin to meet.
        prediction: The prediction at ``torque`` if already made (saves one).
        theta1: Proximal joint angle (rad).
    """
    if at_fingertip(finger.l2, k2, margin):
        return False
    pred = prediction or predict_grasp(finger, shape, k1, k2, theta2, torque, theta1)
    if not pred.outcome.is_stable:
        return False
    if margin.end > 0.0 and pred.final_k2 > (1.0 - margin.end) * finger.l2:
        return False
    if margin.torque == 0.0 or not has_spring(finger):
        return True  # without a spring the outcome does not depend on Ta (paper eq. 10)
    return all(predict_grasp(finger, shape, k1, k2, theta2, torque * factor,
                             theta1).outcome.is_stable
               for factor in (1.0 + margin.torque, 1.0 - margin.torque))


def fingertip_text(k2_over_l2: float) -> str:
    """Return the advice at a state within the end margin of the fingertip (none).

    >>> fingertip_text(1.0)
    'at the fingertip (k2/l2 = 1), on the frontier: no setting meets the margin there'
    """
    return (f'at the fingertip (k2/l2 = {k2_over_l2:.4g}), on the frontier: no setting meets '
            'the margin there')


def low_margin_torque(predict: Callable[[float], Prediction], l2: float, lo: float,
                      hi: float, steps: int, margin: Margin = DEFAULT_MARGIN
                      ) -> tuple[float, Outcome] | None:
    """Return the torque in [lo, hi] (N m) predicted to hold with the largest margin, if any.

    The fallback when no torque meets the margin: of ``steps`` samples of the range, those
    predicted stable, the one farthest, in relative torque (|ln(T / T')|), from the nearest
    torque predicted to lose (the samples, and T lo / (1 + torque margin) and T hi (1 +
    torque margin) beyond the limits); ties go to the end farther from the tip. None when no
    sample holds. ``predict`` maps a torque to the prediction from the state.
    """
    if not hi > lo > 0.0:
        return None

    def holds(pred: Prediction) -> bool:
        return pred.outcome.is_stable and pred.final_k2 < l2

    lost = [t for t in (lo / (1.0 + margin.torque), hi * (1.0 + margin.torque))
            if not holds(predict(t))]
    held = []
    for torque in (float(x) for x in np.linspace(lo, hi, steps)):
        pred = predict(torque)
        if holds(pred):
            held.append((torque, pred))
        else:
            lost.append(torque)
    if not held:
        return None

    def score(item: tuple[float, Prediction]) -> tuple[float, float]:
        torque, pred = item
        gap = min((abs(math.log(torque / u)) for u in lost), default=math.inf)
        return gap, -pred.final_k2

    torque, pred = max(held, key=score)
    return float(torque), pred.outcome


def low_margin_text(torque: float, outcome: Outcome) -> str:
    """Return the words of a low-margin advice.

    >>> low_margin_text(2.5, Outcome.STABLE_EQUILIBRIUM)
    'low margin: Ta = 2.5 N m holds (STABLE_EQUILIBRIUM) without the margin, else open and regrasp'
    """
    return (f'low margin: Ta = {torque:.3g} N m holds ({outcome.value}) without the margin, '
            'else open and regrasp')


def _nearest_stable(accept: Callable[[float], bool], current: float, lo: float, hi: float,
                    steps: int) -> float | None:
    """Value in [lo, hi] closest to ``current`` that ``accept`` takes, or None."""
    if not hi > lo:
        return None
    grid = np.linspace(lo, hi, steps)
    stable = [accept(float(x)) for x in grid]
    if not any(stable):
        return None
    order = np.argsort(np.abs(grid - current))
    best = int(next(i for i in order if stable[i]))
    # Bisect between the best accepted sample and its rejected neighbour toward `current`.
    toward = best - 1 if grid[best] > current else best + 1
    good = float(grid[best])
    if 0 <= toward < steps and not stable[toward]:
        bad = float(grid[toward])
        if (current - good) * (current - bad) < 0.0 or abs(current - bad) < abs(current - good):
            bad = current if lo <= current <= hi else bad
        for _ in range(12):
            mid = 0.5 * (good + bad)
            if accept(mid):
                good = mid
            else:
                bad = mid
    return good


#: A lever: maps its value to the finger and actuator torque (N m) that it sets.
_Lever = Callable[[float], tuple[PlanarFinger, float]]


@dataclass(frozen=True)
class _State:
    """The observed state a recommendation starts from (m, rad)."""

    shape: ContactShape
    k1: float | None
    k2: float
    theta2: float
    theta1: float

    def predict(self, finger: PlanarFinger, torque: float) -> Prediction:
        return predict_grasp(finger, self.shape, self.k1, self.k2, self.theta2, torque,
                             self.theta1)

    def meets(self, finger: PlanarFinger, torque: float, margin: Margin) -> bool:
        return meets_margin(finger, self.shape, self.k1, self.k2, self.theta2, torque, margin,
                            theta1=self.theta1)


def _lever_search(state: _State, make: _Lever, current: float, lo: float, hi: float,
                  steps: int, margin: Margin) -> tuple[float, Outcome] | None:
    """Return the value of one lever nearest to ``current`` with the margin, and its outcome."""
    x = _nearest_stable(lambda v: state.meets(*make(v), margin), current, lo, hi, steps)
    if x is None:
        return None
    return x, state.predict(*make(x)).outcome


@dataclass(frozen=True)
class _Found:
    """Settings found by the search: value and predicted outcome of each lever, or None."""

    torque: tuple[float, Outcome] | None
    stiffness: tuple[float, Outcome] | None
    rest_angle: tuple[float, Outcome] | None


def _with_spring(model: PlanarFinger, spring: Spring, stiffness: float | None = None,
                 rest_angle: float | None = None) -> PlanarFinger:
    """Return the model with its distal spring's stiffness (N m/rad) or rest angle (rad) set."""
    changed = dataclasses.replace(
        spring, stiffness=spring.stiffness if stiffness is None else stiffness,
        rest_angle=spring.rest_angle if rest_angle is None else rest_angle)
    return dataclasses.replace(model, distal_spring=changed)


def _search(model: PlanarFinger, state: _State, ta: float, steps: int, margin: Margin) -> _Found:
    """Search each lever alone for the setting nearest to the current one with the margin."""
    spring, act = model.distal_spring, model.actuator
    by_torque = by_stiffness = by_rest = None
    if has_spring(model):
        by_torque = _lever_search(state, lambda x: (model, x), ta, act.torque_min,
                                  act.torque_max, steps, margin)
    if isinstance(spring, Spring):
        by_stiffness = _lever_search(
            state, lambda x: (_with_spring(model, spring, stiffness=x), ta), spring.stiffness,
            spring.stiffness_min, spring.stiffness_max, steps, margin)
        if spring.rest_angle_adjustable and spring.stiffness > 0.0:
            by_rest = _lever_search(
                state, lambda x: (_with_spring(model, spring, rest_angle=x), ta),
                spring.rest_angle, spring.rest_angle_min, spring.rest_angle_max, steps, margin)
    return _Found(by_torque, by_stiffness, by_rest)


def _advice(model: PlanarFinger, ta: float, found: _Found, stable_now: bool) -> list[str]:
    """Return the parts of the message: one per lever that helps, or why none does."""
    act = model.actuator
    parts = []
    if found.torque is not None:
        verb = 'raise' if found.torque[0] > ta else 'lower'
        parts.append(f'{verb} Ta from {ta:.3g} to {found.torque[0]:.3g} N m '
                     f'({found.torque[1].value})')
    elif not has_spring(model):
        parts.append('no spring: the equilibrium does not depend on Ta')
    else:
        parts.append(f'no Ta in [{act.torque_min:.3g}, {act.torque_max:.3g}] N m helps')
    if found.stiffness is not None:
        parts.append(f'set the spring stiffness to {found.stiffness[0]:.3g} N m/rad '
                     f'({found.stiffness[1].value})')
    if found.rest_angle is not None:
        parts.append(f'set the spring rest angle to {found.rest_angle[0]:.3g} rad '
                     f'({found.rest_angle[1].value})')
    if found == _Found(None, None, None):
        parts.append('keep the settings' if stable_now else 'open and regrasp')
    return parts


def recommend(finger: AnyFinger, shape: ContactShape, k2: float, theta2: float,
              torque: float | None = None, k1: float | None = None,
              steps: int = 17, *, margin: Margin = DEFAULT_MARGIN,
              theta1: float = 0.0) -> Recommendation:
    """Recommend a torque or spring change that makes the predicted outcome stable.

    Args:
        finger: The finger (the paper's or a planar one), with its actuator and spring
            limits.
        shape: Local object shape at the distal contact.
        k2: Distal contact location (m).
        theta2: Distal joint angle (rad).
        torque: Current actuation torque Ta (N m); the configured one if None.
        k1: Proximal contact location (m), or None without proximal contact.
        steps: Samples per searched range before bisection.
        margin: The margin every recommended setting meets (module doc);
            :data:`DEFAULT_MARGIN` unless given, :data:`NO_MARGIN` for the frontier itself.
        theta1: Proximal joint angle (rad); the paper's finger does not depend on it.
    """
    model = as_planar(finger)
    ta = model.actuator.torque if torque is None else float(torque)
    state = _State(shape, k1, k2, theta2, theta1)
    now = state.predict(model, ta)
    spring = model.distal_spring
    current = spring.stiffness if isinstance(spring, Spring) else None
    stable = now.outcome.is_stable
    if stable and meets_margin(model, shape, k1, k2, theta2, ta, margin, now, theta1):
        return Recommendation(now.outcome, ta, now.outcome, current, None,
                              f'{now.outcome.value}: no change needed (Ta = {ta:.3g} N m)')
    if at_fingertip(model.l2, k2, margin):
        return Recommendation(now.outcome, None, None, None, None,
                              f'{now.outcome.value}: {fingertip_text(k2 / model.l2)}')
    found = _search(model, state, ta, steps, margin)
    head = f'{now.outcome.value}: '
    if stable:
        head += 'stable, within the margin of a frontier: '
    low = None
    if not stable and found == _Found(None, None, None) and has_spring(model):
        act = model.actuator
        low = low_margin_torque(lambda x: state.predict(model, x), model.l2,
                                act.torque_min, act.torque_max, steps, margin)
    parts = _advice(model, ta, found, stable)
    if low is not None:
        parts[-1] = low_margin_text(*low)
    message = head + '; '.join(parts)
    if found.torque is not None:
        by_torque: tuple[float | None, Outcome | None] = found.torque
    else:
        by_torque = (ta, now.outcome) if stable else (None, None)
    if found.stiffness is not None:
        by_stiffness: float | None = found.stiffness[0]
    else:
        by_stiffness = current if stable else None
    return Recommendation(now.outcome, by_torque[0], by_torque[1], by_stiffness,
                          None if found.rest_angle is None else found.rest_angle[0], message,
                          None if low is None else low[0])
