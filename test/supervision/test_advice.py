"""The finger's recommendation is recomputed at most once per period, or on a new outcome."""

from __future__ import annotations

from core_fixtures import load_finger
from grasp_state_monitor.core.advice.advisor import recommend
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.supervision.advice import advice_text, AdviceMemo

FINGER = load_finger('set1')
SHAPE = ContactShape.point()
STATE = (0.6 * FINGER.l2, 0.5, FINGER.actuator.torque, None)


def test_advice_text_drops_the_outcome_prefix() -> None:
    rec = recommend(FINGER, SHAPE, *STATE)
    assert not advice_text(rec).startswith(f'{rec.outcome.value}: ')
    assert rec.message.endswith(advice_text(rec))


def test_recommendation_is_kept_for_a_period() -> None:
    memo = AdviceMemo()
    assert memo.time_s == float('-inf') and memo.advice == ''
    first = memo.get(1.0, 0.2, 'A', FINGER, SHAPE, *STATE)
    assert memo.time_s == 1.0 and memo.advice == advice_text(first)
    assert memo.get(1.1, 0.2, 'A', FINGER, SHAPE, *STATE) is first
    assert memo.time_s == 1.0
    assert memo.get(1.25, 0.2, 'A', FINGER, SHAPE, *STATE) is not first  # period over
    assert memo.time_s == 1.25
    second = memo.recommendation
    assert memo.get(1.3, 0.2, 'B', FINGER, SHAPE, *STATE) is not second   # new outcome
    third = memo.recommendation
    assert memo.get(1.0, 0.2, 'B', FINGER, SHAPE, *STATE) is not third    # clock went back


def test_forgetting() -> None:
    memo = AdviceMemo()
    memo.get(1.0, 0.2, 'A', FINGER, SHAPE, *STATE)
    memo.drop()
    assert memo.recommendation is None and memo.time_s == 1.0 and memo.outcome == 'A'
    memo.leave_grasp()
    assert memo.outcome is None and memo.advice != ''
    memo.forget()
    assert memo.advice == '' and memo.time_s == float('-inf')
