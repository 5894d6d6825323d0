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
Units: rad, m, N m.
"""

from __future__ import annotations

from collections.abc import Callable
import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.observer import Estimate

__all__ = ['KAPPA', 'EstimatedLoss', 'sigma_points']

#: The unscented transform's kappa: points at +-sqrt(3 + kappa) deviations.
KAPPA = 1.0
#: Deviations the state moves (or a quarter of a deviation changes) before the probability
#: is propagated again.
MOVE = 1.0
#: Predicts the outcome of sigma point i's state (theta1 (rad), theta2 (rad), k2 (m)).
Predict = Callable[[int, float, float, float], Outcome]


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


class EstimatedLoss:
    """The loss probability of one estimated finger, with its memo (module docstring)."""

    def __init__(self, torque_tolerance: float = 0.02) -> None:
        self.torque_tolerance = torque_tolerance
        self._memo: tuple[tuple[float, ...], float] | None = None

    def probability(self, estimate: Estimate, state: tuple[float, float, float],
                    torque: float, centre: Outcome, predict: Predict) -> float:
        """Return the probability in [0, 1] that the grasp ends losing the object.

        Args:
            estimate: The observer's estimate (its deviations).
            state: The joined (theta1, theta2, k2) (rad, rad, m) the monitor predicted.
            torque: Ta (N m).
            centre: The outcome predicted at ``state``.
            predict: The monitor's prediction of sigma point i's state (its outcome): the
                points keep their index while the state slides, so that a live predictor
                per index follows its own trajectory.
        """
        sigma = (estimate.sigma_theta1, estimate.sigma_theta2, estimate.sigma_k2)
        key = (*state, *sigma, torque, float(centre.is_stable))
        memo = self._memo
        if memo is not None and _close(memo[0], key, self.torque_tolerance):
            return memo[1]
        loss = 0.0 if centre.is_stable else 1.0
        points = sigma_points(state, sigma)
        total = 1.0 - sum(w for w, _ in points)
        loss *= total
        for i, (w, (t1, t2, k2)) in enumerate(points):
            loss += 0.0 if predict(i, t1, t2, k2).is_stable else w
        loss = min(max(loss, 0.0), 1.0)
        self._memo = (key, loss)
        return loss


def _close(a: tuple[float, ...], b: tuple[float, ...], torque_tolerance: float) -> bool:
    """Whether memo key ``b`` is within the memo's tolerances of ``a`` (module docstring)."""
    if a[7] != b[7] or not abs(b[6] - a[6]) <= torque_tolerance * abs(a[6]):
        return False
    for i in range(3):
        d, e = a[3 + i], b[3 + i]
        if math.isnan(d) or math.isnan(e):
            if math.isnan(d) != math.isnan(e):
                return False
            tolerance = 0.0
        elif abs(e - d) > 0.25 * d:
            return False
        else:
            tolerance = MOVE * d
        if not abs(b[i] - a[i]) <= tolerance:
            return False
    return True
