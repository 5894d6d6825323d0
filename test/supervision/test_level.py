"""The level of a finger with a grasp state."""

from __future__ import annotations

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.level import grasp_level, Level
import pytest

REST = 0.02


@pytest.mark.parametrize('outcome', [o for o in Outcome if not o.is_stable])
def test_non_stable_outcomes_are_errors_even_when_held(outcome: Outcome) -> None:
    assert grasp_level(outcome, True, 0.0, False, REST) is Level.ERROR


@pytest.mark.parametrize('outcome', [o for o in Outcome if o.is_stable])
def test_stable_outcomes(outcome: Outcome) -> None:
    assert grasp_level(outcome, True, 0.5, True, REST) is Level.OK            # held
    resting = Level.WARN if outcome is Outcome.STABLE_FRICTION else Level.OK
    assert grasp_level(outcome, False, REST, False, REST) is resting
    assert grasp_level(outcome, False, 2 * REST, False, REST) is Level.WARN   # slides
    assert grasp_level(outcome, False, 0.0, True, REST) is Level.WARN         # near frontier


def test_level_values_are_those_of_diagnostic_status() -> None:
    assert [int(v) for v in Level] == [0, 1, 2, 3]
