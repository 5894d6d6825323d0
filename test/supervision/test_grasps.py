"""Grasps cut from the timeline's columns: each rule of an end, the counts, any cutting."""

import itertools
import math

from grasp_state_monitor.conventions import (
    BAG_END,
    LOSS_HOLD_S,
    LOST_SEPARATED,
    LOST_TIP,
    RELEASED,
)
from grasp_state_monitor.supervision.grasps import (
    EFFORT_DROP,
    Grasp,
    GRASP_COLUMNS,
    grasp_tally,
    GraspSegmenter,
    INPUT_COLUMNS,
    OPENING_THETA1,
    tally_text,
    TIP_TOLERANCE,
)
import numpy as np
import pytest

NAN = math.nan
RATE = 200.0
TIMEOUT = 0.25


def rows(*parts, finger='f', t0=0.0):
    """Return the timeline columns of consecutive parts.

    Each part is ``(seconds, contact, k2, theta1 rate, effort, level, outcome)``, its
    contact 'd' distal, 'p' proximal, 'pd' both or '' none.
    """
    cols = {c: [] for c in INPUT_COLUMNS}
    t, th1 = t0, 0.1
    for seconds, contact, k2, rate, effort, level, outcome in parts:
        for i in range(round(seconds * RATE)):
            k = k2[0] + (k2[1] - k2[0]) * i / max(round(seconds * RATE) - 1, 1) \
                if isinstance(k2, tuple) else k2
            cols['stamp_s'].append(round(t, 9))
            cols['finger'].append(finger)
            cols['level'].append(level)
            cols['outcome'].append(outcome if contact else 'NO_CONTACT')
            cols['k2_over_l2'].append(k if 'd' in contact else NAN)
            cols['proximal_contact'].append(int('p' in contact))
            cols['distal_contact'].append(int('d' in contact))
            cols['theta1_rad'].append(th1)
            cols['actuator_effort_Nm'].append(effort)
            t += 1.0 / RATE
            th1 += rate / RATE
    return cols


def join(*cols):
    return {c: [v for col in cols for v in col[c]] for c in INPUT_COLUMNS}


def segment(cols, fingers=('f',), end_s=None, **kw):
    seg = GraspSegmenter(list(fingers), TIMEOUT, **kw)
    return seg.feed(cols) + seg.finish(end_s)


IDLE = (0.4, '', NAN, 0.0, 1.0, 'OK', 'NO_CONTACT')
OPEN = (0.4, '', NAN, -1.0, -1.0, 'OK', 'NO_CONTACT')
CLOSE = (0.4, '', NAN, 1.0, 1.0, 'OK', 'NO_CONTACT')
HOLD = (0.5, 'pd', 0.5, 0.0, 1.0, 'OK', 'STABLE_TWO_CONTACT')


def test_a_hold_opened_by_the_hand_is_released_at_its_first_report_without_contact():
    (g,) = segment(rows(IDLE, HOLD, OPEN))
    assert (g.end, g.grasp, g.start_s) == (RELEASED, 1, 0.4)
    assert g.end_s == pytest.approx(0.9)
    assert g.predicted_outcome == 'STABLE_TWO_CONTACT' and g.max_level == 'OK'
    assert not g.warned and g.lead_time_s is None and g.distal_only_s == 0.0


def test_the_effort_alone_tells_a_release_from_a_separation():
    still_open = (0.4, '', NAN, 0.0, 0.1, 'OK', 'NO_CONTACT')      # theta1 still, effort down
    still_held = (0.4, '', NAN, 0.0, 1.0, 'OK', 'NO_CONTACT')      # theta1 still, effort kept
    assert segment(rows(IDLE, HOLD, still_open))[0].end == RELEASED
    assert segment(rows(IDLE, HOLD, still_held))[0].end == LOST_SEPARATED
    below = (0.4, '', NAN, 0.0, 0.99 * EFFORT_DROP, 'OK', 'NO_CONTACT')
    above = (0.4, '', NAN, 0.0, 1.01 * EFFORT_DROP, 'OK', 'NO_CONTACT')
    assert segment(rows(IDLE, HOLD, below))[0].end == RELEASED
    assert segment(rows(IDLE, HOLD, above))[0].end == LOST_SEPARATED
    unknown = (0.4, '', NAN, 0.0, NAN, 'OK', 'NO_CONTACT')         # no effort recorded
    assert segment(rows(IDLE, HOLD, unknown))[0].end == LOST_SEPARATED


def test_theta1_falling_by_more_than_its_threshold_is_an_opening():
    # Over the release window the mean falls by about rate x window / 2 + rate / RATE.
    window = LOSS_HOLD_S
    slow = OPENING_THETA1 / window * 0.5
    fast = OPENING_THETA1 / window * 2.0
    assert segment(rows(IDLE, HOLD, (0.4, '', NAN, -slow, NAN, 'OK', '')))[0].end \
        == LOST_SEPARATED
    assert segment(rows(IDLE, HOLD, (0.4, '', NAN, -fast, NAN, 'OK', '')))[0].end == RELEASED


def test_a_contact_that_leaves_at_the_tip_ends_at_its_last_report_there():
    slide = (0.3, 'd', (0.6, 1.0 - TIP_TOLERANCE / 2), 1.0, 1.0, 'ERROR', 'EJECTION_CLOSING')
    (g,) = segment(rows(IDLE, slide, CLOSE))
    assert g.end == LOST_TIP and g.end_s == pytest.approx(0.4 + 0.3 - 1 / RATE)
    assert g.warned and g.first_warning_s == 0.4 and g.first_warning_outcome == 'EJECTION_CLOSING'
    assert g.lead_time_s == pytest.approx(g.end_s - 0.4)
    assert g.distal_only_s == pytest.approx(g.end_s - g.start_s)
    assert g.max_level == 'ERROR' and g.predicted_outcome == 'EJECTION_CLOSING'
    # Short of the tolerance, it separated (the finger closing on).
    short = (0.3, 'd', (0.6, 1.0 - 2 * TIP_TOLERANCE), 1.0, 1.0, 'ERROR', 'EJECTION_CLOSING')
    assert segment(rows(IDLE, short, CLOSE))[0].end == LOST_SEPARATED
    # An opening finger that loses the contact at the tip lost it there (an ejection).
    assert segment(rows(IDLE, slide, OPEN))[0].end == LOST_TIP


def test_a_gap_shorter_than_the_timeout_keeps_the_grasp_and_a_longer_one_ends_it():
    gap = (TIMEOUT * 0.8, '', NAN, 0.0, 1.0, 'OK', 'NO_CONTACT')
    grasps = segment(rows(IDLE, HOLD, gap, HOLD, OPEN))
    assert [g.end for g in grasps] == [RELEASED] and grasps[0].start_s == 0.4
    long_gap = (TIMEOUT * 1.2, '', NAN, 0.0, 1.0, 'OK', 'NO_CONTACT')
    grasps = segment(rows(IDLE, HOLD, long_gap, HOLD, OPEN))
    assert [(g.grasp, g.end) for g in grasps] == [(1, LOST_SEPARATED), (2, RELEASED)]


def test_the_end_of_the_recording_is_a_loss_only_after_the_hold():
    soon = (LOSS_HOLD_S * 0.5, '', NAN, 1.0, 1.0, 'OK', 'NO_CONTACT')
    later = (LOSS_HOLD_S * 1.5, '', NAN, 1.0, 1.0, 'OK', 'NO_CONTACT')
    (g,) = segment(rows(IDLE, HOLD, soon))
    assert g.end == BAG_END and g.end_s == pytest.approx(0.9 + LOSS_HOLD_S * 0.5 - 1 / RATE)
    assert segment(rows(IDLE, HOLD, later))[0].end == LOST_SEPARATED
    assert segment(rows(IDLE, HOLD))[0].end == BAG_END
    # Reports that stop at the tip while the recording goes on: lost there.
    slide = (0.3, 'd', (0.6, 1.0), 1.0, 1.0, 'ERROR', 'EJECTION_CLOSING')
    cols = rows(IDLE, slide)
    assert segment(cols)[0].end == BAG_END
    assert segment(cols, end_s=cols['stamp_s'][-1] + 2 * LOSS_HOLD_S)[0].end == LOST_TIP


def test_a_pause_of_the_reports_with_the_contact_present_ends_the_grasp_unrecorded():
    first = rows(IDLE, HOLD)
    second = rows(HOLD, OPEN, t0=first['stamp_s'][-1] + 2 * TIMEOUT)
    grasps = segment(join(first, second))
    assert [(g.end, g.end_s) for g in grasps] == [(BAG_END, first['stamp_s'][-1]),
                                                  (RELEASED, pytest.approx(second['stamp_s'][0]
                                                                           + 0.5))]


def test_predicted_outcome_is_the_first_distal_only_one_and_warnings_are_counted_per_grasp():
    slide = (0.2, 'd', 0.6, 0.0, 1.0, 'WARN', 'STABLE_EQUILIBRIUM')
    eject = (0.2, 'd', (0.8, 1.0), 1.0, 1.0, 'ERROR', 'EJECTION_CLOSING')
    proximal = (0.2, 'p', NAN, 0.0, 1.0, 'OK', 'NO_CONTACT')
    grasps = segment(rows(IDLE, HOLD, slide, eject, CLOSE, proximal, OPEN))
    assert [(g.predicted_outcome, g.end, g.warned) for g in grasps] == [
        ('STABLE_EQUILIBRIUM', LOST_TIP, True), ('', RELEASED, False)]
    assert grasps[0].distal_only_s == pytest.approx(0.4 - 1 / RATE)
    false_alarm = (0.2, 'd', 0.6, 0.0, 1.0, 'ERROR', 'EJECTION_CLOSING')
    grasps = segment(rows(IDLE, HOLD, false_alarm, HOLD, OPEN))
    assert grasps[0].end == RELEASED and grasps[0].warned and grasps[0].lead_time_s is None
    tally = grasp_tally(grasps)
    assert tally['false_alarms'] == 1 and tally['warned_losses'] == 0


def test_fingers_are_segmented_apart_from_mixed_rows():
    a = rows(IDLE, HOLD, OPEN, finger='a')
    b = rows(IDLE, IDLE, HOLD, OPEN, finger='b')
    order = np.argsort(np.array(a['stamp_s'] + b['stamp_s']), kind='stable')
    mixed = {c: [(a[c] + b[c])[i] for i in order] for c in INPUT_COLUMNS}
    grasps = segment(mixed, fingers=('a', 'b'))
    assert sorted((g.finger, g.start_s, g.end) for g in grasps) == [
        ('a', 0.4, RELEASED), ('b', 0.8, RELEASED)]


def test_any_cutting_of_the_rows_gives_the_same_grasps():
    parts = [IDLE, HOLD, (0.1, '', NAN, 0.0, 1.0, 'OK', ''), HOLD, OPEN,
             (0.3, 'd', (0.6, 1.0), 1.0, 1.0, 'ERROR', 'EJECTION_CLOSING'), CLOSE,
             (0.3, 'd', 0.5, 0.0, 1.0, 'WARN', 'STABLE_EQUILIBRIUM'),
             (0.3, '', NAN, 0.0, 1.0, 'OK', ''), HOLD]
    cols = join(rows(*parts, finger='a'), rows(*parts[::-1], finger='b'))
    order = np.argsort(np.array(cols['stamp_s']), kind='stable')
    cols = {c: [cols[c][i] for i in order] for c in INPUT_COLUMNS}
    whole = sorted(segment(cols, fingers=('a', 'b')), key=lambda g: (g.finger, g.grasp))
    assert len(whole) == 8
    n = len(cols['stamp_s'])
    rng = np.random.default_rng(3)
    for trial in range(30):
        cuts = sorted({0, n, *rng.integers(1, n, size=1 + trial % 12).tolist()})
        if trial == 0:
            cuts = list(range(n + 1))     # every row alone
        seg = GraspSegmenter(['a', 'b'], TIMEOUT)
        got = []
        for lo, hi in itertools.pairwise(cuts):
            got += seg.feed({c: cols[c][lo:hi] for c in INPUT_COLUMNS})
        got += seg.finish()
        got.sort(key=lambda g: (g.finger, g.grasp))
        assert [_exact(g) for g in got] == [_exact(g) for g in whole]
        for g, h in zip(got, whole, strict=True):
            assert g.distal_only_s == pytest.approx(h.distal_only_s, rel=1e-12, abs=1e-12)
        assert [seg.predicted(f) for f in 'ab'] == [whole_pred(cols, f) for f in 'ab']


def whole_pred(cols, finger):
    seg = GraspSegmenter(['a', 'b'], TIMEOUT)
    seg.feed(cols)
    seg.finish()
    return seg.predicted(finger)


def _exact(g: Grasp):
    return tuple(v for k, v in zip(GRASP_COLUMNS, g.row(), strict=True) if k != 'distal_only_s')


def test_the_tally_and_its_line():
    def grasp(end, warned, lead):
        return Grasp('f', 1, 0.0, 1.0, end, 'EJECTION_CLOSING', 0.1 if warned else None,
                     'EJECTION_CLOSING' if warned else '', lead, warned, 'ERROR', 0.5)

    grasps = [grasp(LOST_TIP, True, 0.77), grasp(LOST_TIP, True, 0.9), grasp(LOST_TIP, True, 0.8),
              grasp(LOST_SEPARATED, False, None), grasp(RELEASED, True, None),
              grasp(BAG_END, False, None)]
    tally = grasp_tally(grasps)
    assert tally == {'grasps': 6, 'losses_tip': 3, 'losses_separated': 1, 'warned_losses': 3,
                     'missed_losses': 1, 'false_alarms': 1, 'median_lead_s': 0.8,
                     'min_lead_s': 0.77, 'max_lead_s': 0.9}
    assert tally_text(tally) == ('6 grasps: 3 lost at the tip, 1 lost by separation, 3 warned, '
                                 '1 missed, leads 0.77-0.90 s; 1 false alarm')
    assert tally_text(grasp_tally([])) == '0 grasps: none lost; 0 false alarms'


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='contact_timeout'):
        GraspSegmenter(['f'], 0.0)
    with pytest.raises(ValueError, match='tip_tolerance'):
        GraspSegmenter(['f'], 0.25, tip_tolerance=1.0)
