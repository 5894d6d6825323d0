"""The loss probability of an estimated grasp state, under the estimate's own uncertainty.

A finger read from its actuator angle and a tactile pad
(:mod:`~grasp_state_monitor.supervision.estimator`) knows how uncertain its state is: the
observer's deviations of theta1, theta2 and k2 carry the quantisation of the actuator angle
(gPO's step over sqrt(12)), the taxel resolution (the pad's interpolation or a row's
deviation) and, when the object moves, the observer's residual
(:class:`~grasp_state_monitor.supervision.observer.Estimate`). Instead of fixed noise
parameters, :class:`EstimatedLoss` propagates those deviations through the prediction, with
the sigma points of an unscented transform (n = 3 coordinates, kappa = 1): the state itself
(weight 1/4) and the state moved by +-2 deviations along each coordinate (1/8 each). The
loss probability is the weight of the points whose predicted outcome loses the object; a
coordinate without a deviation (NaN, 0) gives its weight to the state itself. It is computed
again only once the state moved :data:`MOVE` deviations, a deviation changed by a quarter,
the torque by ``torque_tolerance`` or the central outcome changed (a resting grasp costs
one comparison a sample).

:meth:`EstimatedLoss.probability_marched` is the monitor's path: the sigma points made and
clamped to the joint ranges in one compiled call
(:func:`~grasp_state_monitor.supervision.estimator_kernel.sigma_states`) and marched in
another (:func:`~grasp_state_monitor.core.march.prediction.march_outcomes`), into buffers
kept from one call to the next; :meth:`EstimatedLoss.probability` with
:func:`predict_points` is its Python reference (the same probability, value for value).
Units: rad, m, N m.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from typing import Any

from grasp_state_monitor.core.march.prediction import march_outcomes, outcomes
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision import estimator_kernel as kernel
from grasp_state_monitor.supervision.observer import Estimate
import numpy as np

__all__ = ['KAPPA', 'EstimatedLoss', 'predict_points', 'sigma_points']

#: The unscented transform's kappa: points at +-sqrt(3 + kappa) deviations.
KAPPA = 1.0
#: Deviations the state moves (or a quarter of a deviation changes) before the probability
#: is propagated again.
MOVE = 1.0
#: Predicts the outcomes of the sigma points' states (theta1 (rad), theta2 (rad), k2 (m)),
#: all in one call (one compiled call of the march: :func:`~grasp_state_monitor.core.march.
#: prediction.outcomes`).
Predict = Callable[[list[tuple[float, float, float]]], list[Outcome]]
#: The most sigma points: two per coordinate.
POINTS = 6
#: The memo: the state (theta1, theta2, k2), its deviations, Ta, the centre's stability and
#: the loss probability they gave.
Memo = tuple[tuple[float, float, float], tuple[float, float, float], float, bool, float]


def sigma_points(state: tuple[float, float, float], sigma: tuple[float, float, float]
                 ) -> list[tuple[float, tuple[float, float, float]]]:
    """Return the off-centre sigma points ``(weight, state)``; the centre has the rest.

    >>> [(w, s) for w, s in sigma_points((0.0, 0.0, 0.0), (0.1, 0.0, math.nan))]
    [(0.125, (0.2, 0.0, 0.0)), (0.125, (-0.2, 0.0, 0.0))]
    """
    n = len(state)
    spread = math.sqrt(n + KAPPA)
    weight = 0.5 / (n + KAPPA)
    out = []
    for i, d in enumerate(sigma):
        if not d > 0.0:
            continue
        for sign in (1.0, -1.0):
            point = list(state)
            point[i] += sign * spread * d
            out.append((weight, (point[0], point[1], point[2])))
    return out


def predict_points(finger: PlanarFinger, shape: ContactShape, k1: float | None,
                   torque: float, points: list[tuple[float, float, float]]) -> list[Outcome]:
    """Return the outcomes of sigma points' states (rad, rad, m) at Ta (N m).

    The points are predicted as the live state is (the compiled march, on the model's
    contact shape), in one call. A point with its contact off the pad (k2 outside (0,
    l2]) has lost it (DISTAL_CONTACT_LOST); its angles are taken within the joint ranges.
    """
    lo1, hi1, lo2, hi2 = (finger.theta1_min, finger.theta1_max, finger.theta2_min,
                          finger.theta2_max)
    on = [(min(max(t1, lo1), hi1), min(max(t2, lo2), hi2), k2) for t1, t2, k2 in points
          if 0.0 < k2 <= finger.l2]
    found = iter(outcomes(finger, shape, k1, on, torque) if on else [])
    return [next(found) if 0.0 < k2 <= finger.l2 else Outcome.DISTAL_CONTACT_LOST
            for _, _, k2 in points]


class EstimatedLoss:
    """The loss probability of one estimated finger, with its memo (module docstring)."""

    def __init__(self, torque_tolerance: float = 0.02) -> None:
        self.torque_tolerance = torque_tolerance
        self._memo: Memo | None = None
        # The compiled path's buffers: each point's weight and whether it lies on the pad;
        # the march's columns (k1, k2, theta1, theta2, Ta) and answers of those on the pad,
        # as views of each count; the bounds of kernel.S_FIELDS.
        self._points = np.zeros((2, POINTS))
        self._march = np.zeros((5, POINTS))
        ints, floats = np.zeros((POINTS, 4), dtype=np.int64), np.zeros((POINTS, 6))
        self._columns = [(*(self._march[r, :m] for r in range(5)), ints[:m], floats[:m])
                         for m in range(POINTS + 1)]
        self._bounds = np.zeros(len(kernel.S_FIELDS))
        self._bounds[kernel.S_SPREAD] = math.sqrt(3 + KAPPA)
        self._bounds[kernel.S_WEIGHT] = 0.5 / (3 + KAPPA)

    def probability(self, estimate: Estimate, state: tuple[float, float, float],
                    torque: float, centre: Outcome, predict: Callable[..., list[Outcome]],
                    *context: Any) -> float:
        """Return the probability in [0, 1] that the grasp ends losing the object.

        Args:
            estimate: The observer's estimate (its deviations).
            state: The joined (theta1, theta2, k2) (rad, rad, m) the monitor predicted.
            torque: Ta (N m).
            centre: The outcome predicted at ``state``.
            predict: The monitor's prediction of the off-centre sigma points' states (their
                outcomes, in the order of :func:`sigma_points`; a :data:`Predict`).
            context: Arguments passed to ``predict`` before the states, only when the
                probability is propagated (none made for a sample the memo answers).
        """
        sigma, stable, known = self._known(estimate, state, torque, centre)
        if known is not None:
            return known
        points = sigma_points(state, sigma)
        found = predict(*context, [p for _, p in points]) if points else []
        return self._remember(state, sigma, torque, stable, [w for w, _ in points], found)

    def probability_marched(self, estimate: Estimate, state: tuple[float, float, float],
                            torque: float, centre: Outcome, finger: PlanarFinger,
                            shape: ContactShape, k1: float | None) -> float:
        """Return :meth:`probability` with :func:`predict_points`, compiled (module docstring).

        ``finger``, ``shape`` and ``k1`` (m, None: no proximal contact) are those the
        monitor predicts the state with.
        """
        sigma, stable, known = self._known(estimate, state, torque, centre)
        if known is not None:
            return known
        b = self._bounds
        b[kernel.S_T1MIN], b[kernel.S_T1MAX] = finger.theta1_min, finger.theta1_max
        b[kernel.S_T2MIN], b[kernel.S_T2MAX] = finger.theta2_min, finger.theta2_max
        b[kernel.S_L2], b[kernel.S_TORQUE] = finger.l2, torque
        b[kernel.S_K1] = math.nan if k1 is None else k1
        n, m = kernel.sigma_states(*state, *sigma, b, self._points, self._march)
        marched = iter(march_outcomes(finger, shape, *self._columns[m]) if m else [])
        weights, on = self._points[:, :n].tolist()
        found = [next(marched) if o else Outcome.DISTAL_CONTACT_LOST for o in on]
        return self._remember(state, sigma, torque, stable, weights, found)

    def _known(self, estimate: Estimate, state: tuple[float, float, float], torque: float,
               centre: Outcome) -> tuple[tuple[float, float, float], bool, float | None]:
        """Return the deviations, the centre's stability and the memo's loss (None: none)."""
        sigma = (estimate.sigma_theta1, estimate.sigma_theta2, estimate.sigma_k2)
        stable = centre.is_stable
        memo = self._memo
        if memo is not None and _close(memo, state, sigma, torque, stable,
                                       self.torque_tolerance):
            return sigma, stable, memo[4]
        return sigma, stable, None

    def _remember(self, state: tuple[float, float, float], sigma: tuple[float, float, float],
                  torque: float, stable: bool, weights: list[float],
                  found: list[Outcome]) -> float:
        """Return the loss of the sigma points' weights and outcomes, and keep it."""
        loss = 0.0 if stable else 1.0 - sum(weights)
        for w, outcome in zip(weights, found, strict=True):
            if not outcome.is_stable:
                loss += w
        loss = min(max(loss, 0.0), 1.0)
        self._memo = (state, sigma, torque, stable, loss)
        return loss


def _close(memo: Memo, state: tuple[float, float, float], sigma: tuple[float, float, float],
           torque: float, stable: bool, torque_tolerance: float) -> bool:
    """Whether a state is within the memo's tolerances of the memo's (module docstring)."""
    was_state, was_sigma, was_torque, was_stable, _ = memo
    if was_stable != stable or not abs(torque - was_torque) <= torque_tolerance * abs(
            was_torque):
        return False
    return (_near(state[0], was_state[0], sigma[0], was_sigma[0])
            and _near(state[1], was_state[1], sigma[1], was_sigma[1])
            and _near(state[2], was_state[2], sigma[2], was_sigma[2]))


def _near(now: float, was: float, deviation: float, was_deviation: float) -> bool:
    """Whether one coordinate and its deviation are within the memo's tolerances.

    Within :data:`MOVE` of the memo's deviation, and the deviation within a quarter of it;
    a coordinate without a deviation (NaN) only where the memo had none, at the same value.

    >>> _near(1.0, 1.05, 0.1, 0.1), _near(1.0, 1.3, 0.1, 0.1), _near(1.0, 1.0, 0.2, 0.1)
    (True, False, False)
    >>> _near(1.0, 1.0, math.nan, math.nan), _near(1.0, 1.0, math.nan, 0.1)
    (True, False)
    """
    if was_deviation != was_deviation or deviation != deviation:
        return (was_deviation != was_deviation) == (deviation != deviation) and now == was
    return (abs(deviation - was_deviation) <= 0.25 * was_deviation
            and abs(now - was) <= MOVE * was_deviation)
