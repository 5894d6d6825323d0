"""The monitor's advice array: the outcome and its advice in one message."""

import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.advice_message import (
    Advice,
    ADVICE_LABEL,
    outcome_name,
    read_advice,
)
from grasp_state_monitor.supervision.report import NOT_CLOSING, NOT_CLOSING_CODE, STALE
import pytest


def test_every_outcome_code_reads_back_as_its_name() -> None:
    assert [outcome_name(o.code) for o in Outcome] == [o.value for o in Outcome]
    assert (outcome_name(-1), outcome_name(-2), outcome_name(NOT_CLOSING_CODE)) == (
        'NO_CONTACT', STALE, NOT_CLOSING)


def test_an_array_reads_back_with_its_nans() -> None:
    code = float(Outcome.DISTAL_CONTACT_LOST.code)
    advice = read_advice(ADVICE_LABEL, [code, math.nan, math.nan, 1.25])
    assert advice.outcome == 'DISTAL_CONTACT_LOST' and advice.low_margin == 1.25
    assert math.isnan(advice.torque) and math.isnan(advice.stiffness)
    assert read_advice(ADVICE_LABEL, [0.0, 0.5, 2.0, math.nan]) == Advice(
        'STABLE_TWO_CONTACT', 0.5, 2.0, pytest.approx(math.nan, nan_ok=True))


@pytest.mark.parametrize(('label', 'data', 'message'), [
    ('outcome', [0.0, 1.0, 1.0, 1.0], 'expected 4 values'),
    (ADVICE_LABEL, [0.0, 1.0], 'got 2 labelled'),
    (ADVICE_LABEL, [0.5, 1.0, 1.0, 1.0], 'not an integer'),
    (ADVICE_LABEL, [math.nan, 1.0, 1.0, 1.0], 'not an integer'),
    (ADVICE_LABEL, [float(len(Outcome)), 1.0, 1.0, 1.0], 'names no outcome'),
    (ADVICE_LABEL, [-4.0, 1.0, 1.0, 1.0], 'names no outcome'),
])
def test_a_malformed_array_is_refused_with_the_reason(
        label: str, data: list[float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        read_advice(label, data)
