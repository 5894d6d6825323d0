"""The join by stamp and the staleness of a finger's inputs, as pure functions of buffers."""

from __future__ import annotations

from collections import deque
import math

from core_fixtures import load_finger
from grasp_state_monitor.supervision.join import (
    at,
    ContactSample,
    join,
    JointSample,
    stale_reason,
)
from grasp_state_monitor.supervision.settings import FingerSettings, MonitorSettings

SETTINGS = FingerSettings.default('finger', load_finger('set1'))
MONITOR = MonitorSettings(contact_timeout=0.25, joint_timeout=0.5)


def joints(*stamps: float) -> deque[JointSample]:
    return deque(JointSample(t, 0.1 * t, 0.2 * t, None) for t in stamps)


def contacts(*samples: tuple[float, float]) -> deque[ContactSample]:
    return deque(ContactSample(t, x) for t, x in samples)


def test_at_picks_the_newest_sample_at_or_before_the_time() -> None:
    stream = contacts((1.0, 0.1), (2.0, 0.2), (3.0, 0.3))
    assert at(stream, 2.0).x == 0.2
    assert at(stream, 2.9).x == 0.2
    assert at(stream, 5.0).x == 0.3
    assert at(stream, 0.5) is None           # before every sample: none (never a later one)


def test_join_waits_for_the_stream_that_lags() -> None:
    # The distal contact of instant 2.0 has not arrived yet: the join stays at 1.0 s, with
    # the joint sample of 1.0 s, not the newer one of 2.0 s.
    t, j, prox, dist = join(joints(1.0, 2.0), contacts((1.0, 0.3), (2.0, 0.3)),
                            contacts((1.0, 0.5)), 0.25 * 10)
    assert t == 1.0
    assert j.stamp_s == 1.0
    assert prox is not None and prox.stamp_s == 1.0
    assert dist is not None and dist.stamp_s == 1.0


def test_join_drops_a_stream_behind_by_more_than_the_contact_timeout() -> None:
    t, j, prox, dist = join(joints(1.0, 2.0), contacts((2.0, 0.3)), contacts((1.0, 0.5)), 0.25)
    assert t == 2.0 and j.stamp_s == 2.0
    assert prox is not None and prox.x == 0.3
    assert dist is None                      # 1 s behind: lost


def test_join_reports_a_nan_contact_as_absent() -> None:
    t, _, prox, dist = join(joints(1.0), contacts((1.0, math.nan)), contacts((1.0, 0.5)), 0.25)
    assert t == 1.0 and prox is None and dist is not None and dist.x == 0.5


def test_stale_reasons_name_what_is_missing() -> None:
    none: deque[ContactSample] = deque()
    one = contacts((1.0, 0.1))
    assert stale_reason(SETTINGS, MONITOR, deque(), one, one, 1.0) == (
        'no input yet: no joint state for finger_joint_1, finger_joint_2')
    assert stale_reason(SETTINGS, MONITOR, joints(1.0), one, one, 1.6) == (
        'joint state is 0.60 s old (joint_timeout 0.5 s)')
    assert stale_reason(SETTINGS, MONITOR, joints(1.0), none, one, 1.0) == (
        'no input yet: no contact message on finger/contact/proximal')
    assert stale_reason(SETTINGS, MONITOR, joints(1.0), none, none, 1.0) == (
        'no input yet: no contact message on finger/contact/proximal, finger/contact/distal')
    assert stale_reason(SETTINGS, MONITOR, joints(1.0), one, one, 1.25) is None
    # a contact stream silent beyond contact_timeout: a sensor gone quiet, not an object gone
    assert stale_reason(SETTINGS, MONITOR, joints(1.4), one, contacts((1.4, 0.1)), 1.4) == (
        'no contact message on finger/contact/proximal for 0.40 s (contact_timeout 0.25 s)')


def test_join_needs_a_sample_of_every_stream_at_the_joined_time() -> None:
    from grasp_state_monitor.supervision.join import join, JointSample

    joints = deque([JointSample(1.0, 0.1, 0.2, None)])
    contacts = deque([ContactSample(1.1, 0.01), ContactSample(1.2, 0.02)])
    # The joined time is the joint stamp, 1.0 s: the contacts start later, so none is used.
    assert join(joints, contacts, deque(contacts), contact_timeout=0.25) is None
    contacts.appendleft(ContactSample(0.9, 0.005))
    t, joint, prox, dist = join(joints, contacts, deque(contacts), contact_timeout=0.25)
    assert (t, joint.stamp_s, prox.stamp_s, dist.x) == (1.0, 1.0, 0.9, 0.005)


def test_history_keeps_the_span_of_both_timeouts() -> None:
    from grasp_state_monitor.supervision.join import history_span, trim
    from grasp_state_monitor.supervision.settings import MonitorSettings

    span = history_span(MonitorSettings(contact_timeout=0.25, joint_timeout=0.5))
    assert span == 0.75
    stream = deque(ContactSample(k * 0.001, 0.0) for k in range(2001))
    trim(stream, span)
    assert (len(stream), stream[0].stamp_s) == (751, 1.25)
