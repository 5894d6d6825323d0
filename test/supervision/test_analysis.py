"""Loss watch, first warning, lead time and verdict (the analysis of the replay and the demo)."""

import ast
import importlib
import math
from pathlib import Path

from grasp_state_monitor import conventions
from grasp_state_monitor.supervision import analysis
from grasp_state_monitor.supervision.analysis import (
    ContactScaleWatch,
    is_loss_warning,
    judge,
    lead_time,
    LOSS_HOLD_S,
    LOSS_OUTCOMES,
    LossWatch,
    OutcomeWatch,
)
import numpy as np
import pytest

NAN = math.nan
SIM = Path(analysis.__file__).resolve().parents[1] / 'sim'


def feed(watch, samples):
    for t, x in samples:
        watch.feed(t, x)
    return watch.loss_s, watch.kind


def test_contact_at_the_fingertip_is_lost_at_once():
    assert feed(LossWatch(0.04), [(0.0, 0.02), (0.01, 0.039), (0.02, 0.04), (0.03, 0.02)]) == (
        0.02, 'tip')


def test_absent_contact_is_lost_after_the_hold_at_the_first_absent_sample():
    samples = [(0.0, 0.02), (0.1, NAN), (0.1 + LOSS_HOLD_S / 2, NAN)]
    watch = LossWatch(0.04)
    assert feed(watch, samples) == (None, None)
    assert feed(watch, [(0.1 + LOSS_HOLD_S, NAN)]) == (0.1, 'separated')


def test_a_gap_shorter_than_the_hold_is_no_loss_and_nothing_before_a_contact_counts():
    watch = LossWatch(0.04)
    assert feed(watch, [(0.0, NAN), (1.0, NAN), (1.0, 0.05)]) == (None, None)  # never seen
    assert feed(watch, [(2.0, 0.02), (2.01, NAN), (2.04, 0.02), (2.2, 0.02)]) == (None, None)


def test_prediction_is_the_last_grasp_outcome_before_the_loss():
    reports = [(0.0, 'OK', 'NO_CONTACT', ''), (0.1, 'OK', 'STABLE_TWO_CONTACT', ''),
               (0.2, 'WARN', 'EJECTION_CLOSING', 'ejected soon'),
               (0.3, 'ERROR', 'EJECTION_CLOSING', 'ejected'),
               (0.5, 'OK', 'STABLE_EQUILIBRIUM', 'what is left of the contact')]
    v = judge(reports, loss_s=0.4)
    assert (v.predicted_outcome, v.predicted_outcome_s) == ('EJECTION_CLOSING', 0.3)
    assert v.initial_predicted_outcome == 'STABLE_TWO_CONTACT'
    assert (v.first_warning_s, v.first_warning_level, v.first_warning_outcome,
            v.first_warning_message) == (0.2, 'WARN', 'EJECTION_CLOSING', 'ejected soon')
    assert v.lead_time_s == pytest.approx(0.2)
    assert v.agrees_with('EJECTION_CLOSING') and not v.agrees_with('STABLE_EQUILIBRIUM')


def test_without_a_loss_the_last_prediction_counts_and_there_is_no_lead_time():
    v = judge([(0.1, 'OK', 'STABLE_TWO_CONTACT', ''), (0.2, 'OK', 'STABLE_EQUILIBRIUM', '')],
              None)
    assert v.predicted_outcome == 'STABLE_EQUILIBRIUM' and v.first_warning_s is None
    assert v.lead_time_s is None and v.loss_s is None


def test_no_grasp_state_gives_no_prediction_and_a_loss_after_it_takes_the_first():
    assert judge([(0.1, 'STALE', 'STALE', ''), (0.2, 'OK', 'NO_CONTACT', '')],
                 0.0).predicted_outcome is None
    assert not judge([], None).agrees_with(None)
    v = judge([(0.5, 'OK', 'STABLE_EQUILIBRIUM', ''), (0.6, 'OK', 'STABLE_JOINT_LIMIT', '')],
              0.4)
    assert (v.predicted_outcome, v.predicted_outcome_s) == ('STABLE_EQUILIBRIUM', 0.5)


def test_loss_known_while_streaming_gives_the_verdict_of_the_known_loss():
    reports = [(0.1, 'OK', 'STABLE_TWO_CONTACT', ''), (0.3, 'WARN', 'EJECTION_OPENING', ''),
               (0.5, 'OK', 'STABLE_EQUILIBRIUM', '')]
    watch = OutcomeWatch()
    for t, level, outcome, message in reports:
        watch.report(t, level, outcome, message, loss_s=0.4 if t > 0.4 else None)
    assert watch.verdict(0.4) == judge(reports, 0.4)


def test_warnings_are_warn_or_error_levels_predicting_a_loss():
    assert sorted(LOSS_OUTCOMES) == ['DEGENERATE', 'DISTAL_CONTACT_LOST', 'EJECTION_CLOSING',
                                     'EJECTION_OPENING']
    assert is_loss_warning('ERROR', 'DISTAL_CONTACT_LOST')
    assert not is_loss_warning('OK', 'EJECTION_CLOSING')
    assert not is_loss_warning('WARN', 'STABLE_FRICTION')
    assert lead_time(1.0, 1.5) == pytest.approx(-0.5) and lead_time(1.0, None) is None


def test_the_mujoco_judge_takes_the_loss_hold_from_the_one_shared_definition():
    # The simulator keeps its own test of a loss (on MuJoCo's contacts) and never imports
    # the core; the hold it uses is the analysis's, from grasp_state_monitor.conventions.
    simulate = importlib.import_module('grasp_state_monitor.sim.simulate')

    assert LOSS_HOLD_S is conventions.LOSS_HOLD_S == 0.05
    assert simulate.LOSS_HOLD_S is conventions.LOSS_HOLD_S
    for path in SIM.glob('*.py'):
        tree = ast.parse(path.read_text())
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or '' for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not [n for n in names if n.startswith(('grasp_state_monitor.core',
                                                      'grasp_state_monitor.supervision'))], path


def test_contacts_fed_in_columns_are_watched_as_one_by_one():
    """feed_many is feed of each value: counts, extremes (-0.0 against 0.0 too), problems."""
    rng = np.random.default_rng(3)
    for trial in range(200):
        one, many = ContactScaleWatch(0.05, 0.04), ContactScaleWatch(0.05, 0.04)
        for _ in range(int(rng.integers(1, 4))):
            xs = rng.choice([math.nan, 0.0, -0.0, 1e-4, 0.002, 0.03, 0.05, math.inf],
                            size=int(rng.integers(0, 30)))
            xs = xs * (0.01 if trial % 3 == 0 else 1.0)
            which = ['proximal', 'distal', 'elsewhere'][int(rng.integers(0, 3))]
            for x in xs.tolist():
                one.feed(which, x)
            many.feed_many(which, xs)
        for which in ('proximal', 'distal'):
            assert one._n[which] == many._n[which]
            for a, b in ((one._max[which], many._max[which]),
                         (one._min[which], many._min[which])):
                assert a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
        assert one.problems() == many.problems()
