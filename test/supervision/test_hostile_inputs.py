"""Hostile inputs: huge angles, future stamps, angles past the joint range.

A broken driver or an attacker could send them. Each is refused and counted; none crashes or
freezes a finger.
"""

from __future__ import annotations

import math
from typing import Any

from grasp_state_monitor.supervision.checks import STAMP_LEAD_TOLERANCE_S
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    JointStateRecord,
    Level,
    NO_CONTACT,
    Supervisor,
)
from grasp_state_monitor.supervision.wording import ON_AXIS_TEXT
import pytest
from supervision_fixtures import DIST, J1, J2, make_supervisor, PROX


def joints(sup: Supervisor, t: float, theta1: float, theta2: float, now: float | None = None):
    return sup.on_joint_state(JointStateRecord([J1, J2], [theta1, theta2], [0.5, 0.0], [], t),
                              t if now is None else now)


def contact(sup: Supervisor, which: str, t: float, x: float, now: float | None = None):
    frame = PROX if which == 'proximal' else DIST
    return sup.on_contact('finger', which, ContactRecord(t, x, frame), t if now is None else now)


def feed(sup: Supervisor, t: float, theta2: float, x1: float, x2: float):
    contact(sup, 'proximal', t, x1)
    contact(sup, 'distal', t, x2)
    return joints(sup, t, 0.4, theta2)


def test_a_huge_distal_angle_is_refused_not_a_crash(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    feed(sup, 1.0, 0.5, math.nan, 0.5 * l2)
    for theta2 in (1.5e306, -1e307, 1.7e308):
        update = joints(sup, 1.01, 0.4, theta2)
        assert [p.kind for p in update.problems] == ['joint_out_of_range']
        assert update.reports == {}
    report = sup.update_all(1.02)['finger']
    assert report.theta2 == 0.5 and report.distal_contact


def test_the_plane_cell_of_any_float_is_on_the_grid(cache_dir: str) -> None:
    model = make_supervisor('set1', cache_dir).fingers['finger'].model
    n = model.plane.theta2.size
    m = model.plane.k2_over_l2.size
    assert model.cell(0.01, 1.5e306) == (n - 1, model.cell(0.01, 0.5)[1])
    assert model.cell(-math.inf, -1e308) == (0, 0)
    assert model.cell(math.inf, math.inf) == (n - 1, m - 1)
    assert model.cell(math.nan, math.nan) == (0, 0)
    assert model.near_unstable(0.01, 1e307, 2) in (True, False)


def test_an_angle_past_the_joint_range_is_an_input_problem(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    feed(sup, 1.0, 0.5, math.nan, 0.5 * l2)
    update = joints(sup, 1.01, 0.4, 100.0)
    assert [p.kind for p in update.problems] == ['joint_out_of_range']
    assert 'theta2 = 100 rad lies outside the distal joint range' in update.problems[0].message
    assert update.reports == {}
    status = sup.inputs_status(1.02)
    assert status.level == Level.WARN
    assert dict(status.values)['joint_out_of_range (count)'] == '1'
    assert sup.update_all(1.02)['finger'].outcome != 'STABLE_JOINT_LIMIT'


@pytest.mark.parametrize('future', [2.0 ** 31 - 1, 10.0 + 3600.0])
def test_a_future_joint_stamp_neither_freezes_the_finger_nor_hides_staleness(
        cache_dir: str, future: float) -> None:
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    feed(sup, 10.0, 0.5, math.nan, 0.5 * l2)
    update = joints(sup, future, 0.4, 0.3, now=10.01)
    assert [p.kind for p in update.problems] == ['future_stamp']
    assert 'ahead of the clock' in update.problems[0].message
    # Later real samples are accepted and reported: the stream is not blocked.
    for i, theta2 in enumerate((0.6, 0.7, 0.8)):
        t = 10.02 + 0.01 * i
        contact(sup, 'proximal', t, math.nan)
        contact(sup, 'distal', t, 0.5 * l2)
        update = joints(sup, t, 0.4, theta2)
        assert not update.problems
        assert update.reports['finger'].theta2 == theta2
    # And the finger goes STALE once the real samples stop.
    assert sup.update_all(10.04 + 0.6)['finger'].level == Level.STALE
    assert dict(sup.inputs_status(10.1).values)['future_stamp (count)'] == '1'


def test_a_future_nan_on_the_proximal_stream_does_not_hide_an_ejection(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    k2, theta2 = 0.9 * l2, 0.2          # a closing ejection (see test_supervisor)
    assert feed(sup, 1.0, theta2, math.nan, k2).reports['finger'].outcome == 'EJECTION_CLOSING'
    update = contact(sup, 'proximal', 2.0 ** 31 - 1, math.nan, now=1.005)
    assert [p.kind for p in update.problems] == ['future_stamp']
    for i in range(3):
        t = 1.01 + 0.01 * i
        report = feed(sup, t, theta2, math.nan, k2).reports['finger']
        assert report.outcome == 'EJECTION_CLOSING' and report.level == Level.ERROR
    assert sup.update_all(1.04)['finger'].outcome != NO_CONTACT


def test_a_stamp_within_the_lead_tolerance_is_accepted(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    feed(sup, 1.0, 0.5, math.nan, 0.5 * l2)
    ahead = 1.0 + 0.9 * STAMP_LEAD_TOLERANCE_S
    assert not joints(sup, ahead, 0.4, 0.6, now=1.0).problems


def test_streams_recover_after_the_clock_went_back(cache_dir: str) -> None:
    # Samples accepted at 100 s, then the clock restarts near 10 s (without a reset): the
    # streams whose newest stamps are now far ahead of the clock start afresh.
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    feed(sup, 100.0, 0.5, math.nan, 0.5 * l2)
    update = feed(sup, 10.0, 0.7, math.nan, 0.6 * l2)
    assert not update.problems
    report = update.reports['finger']
    assert report.theta2 == 0.7 and report.k2_over_l2 == pytest.approx(0.6)
    assert report.level != Level.STALE


def test_before_the_clock_starts_no_stamp_is_too_far_ahead(cache_dir: str) -> None:
    # Under use_sim_time the node's clock reads 0 until the first /clock message.
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    contact(sup, 'proximal', 1.0, math.nan, now=0.0)
    contact(sup, 'distal', 1.0, 0.5 * l2, now=0.0)
    assert not joints(sup, 1.0, 0.4, 0.5, now=0.0).problems


@pytest.mark.parametrize('config', ['set2', 'robotiq_2f85'])
def test_a_proximal_contact_on_the_joint_axis_holds_nothing(cache_dir: str, config: str) -> None:
    # At x = 0 the contact's normal passes through the proximal joint: the statics there are
    # singular (f1 grew as 1 / k1 to about 1e19 N). The finger moves as on its distal
    # contact alone, and the report says why.
    sup = make_supervisor(config, cache_dir)
    name, finger = next(iter(sup.fingers.items()))
    l1, l2 = finger.model.finger.l1, finger.model.finger.l2
    j1, j2 = finger.settings.proximal_joint, finger.settings.distal_joint
    prox, dist = finger.settings.frame('proximal'), finger.settings.frame('distal')

    def instant(t: float, x1: float) -> Any:
        sup.on_contact(name, 'proximal', ContactRecord(t, x1, prox), t)
        sup.on_contact(name, 'distal', ContactRecord(t, 0.5 * l2, dist), t)
        return sup.on_joint_state(JointStateRecord([j1, j2], [0.3, 0.6], [], [], t),
                                  t).reports[name]

    alone = instant(1.0, math.nan)
    on_axis = instant(1.01, 0.0)
    near = instant(1.02, 0.01 * l1)
    assert on_axis.proximal_contact and on_axis.k1 == 0.0 and on_axis.f1 == 0.0
    assert math.isfinite(on_axis.f2) and on_axis.f2 == alone.f2
    assert (on_axis.outcome, on_axis.level) == (alone.outcome, alone.level)
    assert on_axis.final_theta2 == alone.final_theta2
    assert on_axis.message == alone.message + ON_AXIS_TEXT
    assert "on the proximal joint's axis" in on_axis.message
    # A contact off the axis carries its share: the two-contact statics, f1 ~ 1 / k1.
    assert near.k1 == 0.01 * l1 and abs(near.f1) > 10.0 * abs(on_axis.f2)
    assert ON_AXIS_TEXT not in near.message
