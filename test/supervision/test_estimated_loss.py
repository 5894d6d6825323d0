"""The loss probability of an estimated state, under the estimate's own deviations."""

import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.estimated_loss import EstimatedLoss, sigma_points
from grasp_state_monitor.supervision.observer import Estimate
import pytest


def estimate(s1: float, s2: float = 0.0, sk: float = math.nan) -> Estimate:
    return Estimate(0.45, 0.0, 0.02, s1, s2, sk, 0.0, 'contact', '')


def frontier(calls):
    """Return a stand-in prediction: the object is lost beyond theta1 = 0.5 rad."""
    def predict(points):
        calls.extend(range(len(points)))
        return [Outcome.EJECTION_CLOSING if theta1 > 0.5 else Outcome.STABLE_EQUILIBRIUM
                for theta1, _, _ in points]
    return predict


@pytest.mark.parametrize(('sigma', 'expected'), [(0.02, 0.0), (0.03, 0.125), (0.2, 0.125)])
def test_the_deviation_of_theta1_reaches_the_frontier_or_not(sigma, expected) -> None:
    # Points at +-2 sigma: 0.45 + 0.04 stays stable, 0.45 + 0.06 is lost (weight 1/8).
    loss = EstimatedLoss().probability(estimate(sigma), (0.45, 0.0, 0.02), 1.0,
                                       Outcome.STABLE_EQUILIBRIUM, frontier([]))
    assert loss == pytest.approx(expected)


def test_a_losing_centre_keeps_its_weight_and_coordinates_without_deviation_give_theirs(
        ) -> None:
    calls = []
    loss = EstimatedLoss().probability(estimate(0.01), (0.55, 0.0, 0.02), 1.0,
                                       Outcome.EJECTION_CLOSING, frontier(calls))
    # theta2 has no deviation, k2 NaN: the centre weighs 1 - 2/8, all four points lost.
    assert loss == pytest.approx(1.0) and calls == [0, 1]
    assert len(sigma_points((0.0, 0.0, 0.0), (0.1, 0.1, 0.1))) == 6


def test_the_probability_is_propagated_again_only_after_the_state_moves_a_deviation(
        ) -> None:
    calls, memo = [], EstimatedLoss()
    for theta1 in (0.45, 0.452, 0.455, 0.46):              # within one deviation (0.03)
        memo.probability(estimate(0.03), (theta1, 0.0, 0.02), 1.0,
                         Outcome.STABLE_EQUILIBRIUM, frontier(calls))
    assert len(calls) == 2
    memo.probability(estimate(0.03), (0.49, 0.0, 0.02), 1.0, Outcome.STABLE_EQUILIBRIUM,
                     frontier(calls))
    assert len(calls) == 4
    memo.probability(estimate(0.03), (0.49, 0.0, 0.02), 1.1, Outcome.STABLE_EQUILIBRIUM,
                     frontier(calls))                      # another torque
    assert len(calls) == 6
