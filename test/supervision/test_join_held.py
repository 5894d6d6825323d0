"""Which samples a report joins when one is lost or the streams run at different rates.

Under load (``bench/bench_soak.py`` counts them as ``soak_other_instant_contact``) a report
pairs the angles of instant k with a contact of an earlier instant when the contact message of
instant k was lost: the join holds a stream's newest earlier sample (sample-and-hold within
``contact_timeout``) and reports its age. It never uses a sample from after the joined time,
however far a stream's history reaches.
"""

from __future__ import annotations

import math

from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    JointStateRecord,
    report_key_values,
    Supervisor,
)
import pytest
from supervision_fixtures import DIST, J1, J2, make_supervisor, PROX

FRAMES = {'proximal': PROX, 'distal': DIST}
DT = 0.001  # 1 kHz


def _supervisor(cache_dir: str) -> Supervisor:
    return make_supervisor('set2', cache_dir)


def _contact(sup: Supervisor, which: str, t: float, x: float) -> dict:
    return sup.on_contact('finger', which, ContactRecord(t, x, FRAMES[which]), t).reports


def _joints(sup: Supervisor, t: float, theta2: float) -> dict:
    return sup.on_joint_state(JointStateRecord([J1, J2], [0.6, theta2], [-0.5, 0.0], [], t),
                              t).reports


def _instant(sup: Supervisor, t: float, theta2: float, x2: float,
             lost: str = '') -> list:
    """Send the contacts, then the joints, of one instant (but the ``lost`` one)."""
    reports = []
    for which, x in (('proximal', math.nan), ('distal', x2)):
        if which != lost:
            reports += _contact(sup, which, t, x).values()
    if lost != 'joints':
        reports += _joints(sup, t, theta2).values()
    return reports


def _stream(sup: Supervisor, l2: float, lost: dict[int, str]) -> list:
    """Ten instants at 1 kHz, each with its own theta2 and distal contact.

    Returns:
        The reports with a grasp state (those before the first joint state are STALE).
    """
    reports = []
    for k in range(10):
        reports += _instant(sup, 1.0 + k * DT, 0.2 + 0.01 * k, (0.5 + 0.02 * k) * l2,
                            lost.get(k, ''))
    return [r for r in reports if r.distal_contact]


def _instant_of(report) -> tuple[int, int]:
    """(instant of the angles, instant of the distal contact) of a report."""
    return (round((report.theta2 - 0.2) / 0.01), round((report.k2_over_l2 - 0.5) / 0.02))


def test_complete_instants_pair_their_own_samples(cache_dir: str) -> None:
    sup = _supervisor(cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    reports = _stream(sup, l2, {})
    assert [_instant_of(r) for r in reports] == [(k, k) for k in range(10)]


def test_lost_joint_state_skips_its_instant(cache_dir: str) -> None:
    sup = _supervisor(cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    reports = _stream(sup, l2, {4: 'joints'})
    assert [_instant_of(r) for r in reports] == [(k, k) for k in range(10) if k != 4]


def test_lost_contact_pairs_the_angles_with_the_held_contact(cache_dir: str) -> None:
    # The distal contact of instant 4 is lost: instant 4 is still reported, with the angles of
    # instant 4 and the distal contact of instant 3 (held: the newest sample at or before the
    # joined time). This is the pairing that issue 9 item 4 counted.
    sup = _supervisor(cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    reports = _stream(sup, l2, {4: 'distal'})
    pairs = [_instant_of(r) for r in reports]
    assert pairs == [(k, k) for k in range(4)] + [(4, 3)] + [(k, k) for k in range(5, 10)]
    held = reports[4]
    assert held.stamp_s == pytest.approx(1.0 + 4 * DT)


def test_held_contact_reports_its_age(cache_dir: str) -> None:
    sup = _supervisor(cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    held = _stream(sup, l2, {4: 'distal'})[4]
    assert held.distal_contact_age == pytest.approx(DT)
    assert dict(report_key_values(held))['distal_contact_age (s)'] == '0.001'


def test_contact_from_after_the_joint_sample_is_never_used(cache_dir: str) -> None:
    # Joints at 10 Hz, contacts at 1 kHz (a tactile skin faster than the joint encoders): the
    # joined time is the joint stamp, 1.0 s; the 64 contact samples kept start at 1.036 s.
    sup = _supervisor(cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    _contact(sup, 'proximal', 1.0, math.nan)
    _contact(sup, 'distal', 1.0, 0.5 * l2)
    _joints(sup, 1.0, 0.2)
    for k in range(1, 100):
        t = 1.0 + k * DT
        _contact(sup, 'proximal', t, math.nan)
        _contact(sup, 'distal', t, (0.5 + 0.004 * k) * l2)
    report = sup.update_all(1.0 + 99 * DT)['finger']
    assert report.stamp_s == pytest.approx(1.0)
    assert report.k2_over_l2 == pytest.approx(0.5)  # the contact at 1.0 s, not 1.036 s


def test_a_contact_stream_that_goes_silent_is_stale_not_an_object_gone(cache_dir: str) -> None:
    sup = _supervisor(cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    assert _stream(sup, l2, {})                        # a grasp, both contacts streaming
    timeout = sup.fingers['finger'].monitor.contact_timeout
    last = 1.0 + 9 * DT
    _joints(sup, last + 0.5 * timeout, 0.3)            # the joints go on, the contacts not
    held = sup.update_all(last + 0.5 * timeout)['finger']
    assert held.distal_contact and held.outcome != 'STALE'
    _joints(sup, last + 1.2 * timeout, 0.3)
    silent = sup.update_all(last + 1.2 * timeout)['finger']
    assert (silent.level.name, silent.outcome) == ('STALE', 'STALE')
    assert silent.message == (f'no contact message on finger/contact/proximal for '
                              f'{1.2 * timeout:.2f} s (contact_timeout {timeout:g} s)')
    # the sensor's own "no contact" (NaN) is an object gone, not a stale stream
    t = last + 1.3 * timeout
    _contact(sup, 'proximal', t, math.nan)
    _contact(sup, 'distal', t, math.nan)
    _joints(sup, t, 0.3)
    assert sup.update_all(t)['finger'].outcome == 'NO_CONTACT'
