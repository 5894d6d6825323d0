"""ROS-free tests of the grasp supervisor: levels, staleness, problems, timing, advice."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from grasp_state_monitor.core.march.prediction import predict, predict_grasp
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.statics import contact_forces, equilibrium_locus
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import (
    build_model,
    ContactRecord,
    finger_status,
    GRASP_STATE_LABEL,
    grasp_state_vector,
    INPUT_PROBLEM_HOLD_S,
    JointStateRecord,
    Level,
    MonitorSettings,
    NO_CONTACT,
    NO_CONTACT_CODE,
    predicted_path,
    report_key_values,
    STALE,
    STALE_CODE,
    Supervisor,
)
from grasp_state_monitor.supervision.wording import UNKNOWN_TIME
import numpy as np
import pytest
from supervision_fixtures import DIST, J1, J2, make_supervisor, PROX

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def feed(sup: Supervisor, t: float, theta1: float, theta2: float, x1: float, x2: float,
         rate: float | None = None, finger: str = 'finger'):
    """Send both contacts, then the joints, all stamped t; return the joint update."""
    sup.on_contact(finger, 'proximal', ContactRecord(t, x1, PROX), t)
    sup.on_contact(finger, 'distal', ContactRecord(t, x2, DIST), t)
    velocities = [] if rate is None else [rate, 0.0]
    return sup.on_joint_state(JointStateRecord([J1, J2], [theta1, theta2], velocities, [], t), t)


def values_of(report) -> dict[str, str]:
    return dict(report_key_values(report))


# -- staleness -------------------------------------------------------------------------------


def test_starts_stale_then_needs_every_input(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    report = sup.update_all(0.0)['finger']
    assert report.level == Level.STALE
    assert report.outcome == STALE and report.outcome_code == STALE_CODE
    assert report.message.startswith('no input yet')
    update = sup.on_joint_state(JointStateRecord([J1, J2], [0.5, 0.3], [], [], 1.0), 1.0)
    assert update.reports['finger'].level == Level.STALE
    assert 'finger/contact/proximal' in update.reports['finger'].message
    sup.on_contact('finger', 'proximal', ContactRecord(1.0, math.nan, PROX), 1.0)
    report = sup.on_contact('finger', 'distal', ContactRecord(1.0, math.nan, DIST),
                            1.0).reports['finger']
    assert report.level == Level.OK
    assert report.outcome == NO_CONTACT and report.outcome_code == NO_CONTACT_CODE
    assert report.message == 'no object in contact'


def test_stale_after_joint_timeout_judged_by_clock(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir, joint_timeout=0.5, contact_timeout=1.0)
    feed(sup, 10.0, 0.5, 0.5, 0.5, 0.8 * 2 / 3)
    assert sup.update_all(10.49)['finger'].level == Level.OK
    report = sup.update_all(10.6)['finger']
    assert report.level == Level.STALE
    assert 'joint state is 0.60 s old' in report.message
    # The clock is the caller's: a clock that stands still never makes the inputs stale.
    assert sup.update_all(10.0)['finger'].level == Level.OK


def test_contacts_silent_beyond_the_timeout_make_the_finger_stale(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir, contact_timeout=0.25)
    l2 = sup.fingers['finger'].model.finger.l2
    feed(sup, 5.0, 0.5, 0.5, 0.5, 0.8 * l2)
    update = sup.on_joint_state(JointStateRecord([J1, J2], [0.5, 0.5], [], [], 5.2), 5.2)
    # Contacts lag by 0.2 s < contact_timeout: the joined time stays at 5.0 s, so this
    # sample adds no new report, and the contacts still count.
    assert update.reports == {}
    assert sup.update_all(5.2)['finger'].contacts == 'proximal+distal'
    update = sup.on_joint_state(JointStateRecord([J1, J2], [0.5, 0.5], [], [], 5.3), 5.3)
    report = update.reports['finger']
    assert (report.outcome, report.message) == (
        'STALE', 'no contact message on finger/contact/proximal for 0.30 s (contact_timeout '
                 '0.25 s)')
    # the sensors' own "no contact" (NaN) is an object gone
    feed(sup, 5.4, 0.5, 0.5, math.nan, math.nan)
    assert sup.update_all(5.4)['finger'].outcome == NO_CONTACT


# -- levels ----------------------------------------------------------------------------------


def test_two_contact_grasp_is_ok_with_forces(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    finger = sup.fingers['finger'].model.finger
    k1, k2, theta2 = 0.5, 0.8 * finger.l2, 0.5
    report = feed(sup, 1.0, 0.4, theta2, k1, k2).reports['finger']
    f1, f2 = (float(x) for x in contact_forces(finger, k1, k2, theta2))
    assert f1 > 0.0 and f2 > 0.0
    assert report.level == Level.OK
    assert report.outcome == Outcome.STABLE_TWO_CONTACT.value
    assert report.f1 == pytest.approx(f1) and report.f2 == pytest.approx(f2)
    assert report.k2_over_l2 == pytest.approx(0.8)
    assert report.time_to_event == 0.0
    assert report.message.startswith('stable two-contact grasp')


def test_closing_ejection_is_error_with_its_time_unknown_until_the_slide_is_seen(
        cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    finger = sup.fingers['finger'].model.finger
    k2, theta2, rate = 0.9 * finger.l2, 0.2, -0.5
    report = feed(sup, 1.0, 0.6, theta2, math.nan, k2, rate=rate).reports['finger']
    expected = predict(finger, ContactShape.point(), k2, theta2)
    assert expected.outcome is Outcome.EJECTION_CLOSING
    assert report.level == Level.ERROR
    assert report.outcome == 'EJECTION_CLOSING'
    # No damping calibrated and one state seen: the travel over the observed rate is no
    # time (at a slide's first samples it is off by orders of magnitude).
    assert math.isnan(report.time_to_event)
    assert report.final_k2_over_l2 == pytest.approx(1.0)
    assert report.message.startswith(
        f'object will be ejected while closing {UNKNOWN_TIME} at k2/l2 = 1.00')
    assert 'open and regrasp' in report.message
    # f1 uses k1 = l1/2 without a proximal contact.
    f1, _ = contact_forces(finger, 0.5 * finger.l1, k2, theta2)
    assert report.f1 == pytest.approx(float(f1)) and report.f1 < 0.0
    assert math.isnan(report.recommended_actuator_torque)


def test_rate_from_finite_difference_when_no_velocity(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    finger = sup.fingers['finger'].model.finger
    k2, theta2 = 0.9 * finger.l2, 0.2
    first = feed(sup, 1.0, 0.6, theta2, math.nan, k2).reports['finger']
    assert math.isnan(first.theta1_rate)  # one sample: no rate yet
    for i in range(1, 6):
        report = feed(sup, 1.0 + 0.01 * i, 0.6 - 0.004 * i, theta2, math.nan, k2).reports['finger']
    assert report.theta1_rate == pytest.approx(-0.4)
    # The state never moved along its trajectory (k2, theta2 fixed): nothing to time.
    assert math.isnan(report.time_to_event) and UNKNOWN_TIME in report.message


def test_converging_slide_warns_then_rests_ok(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    finger = sup.fingers['finger'].model.finger
    start = predict(finger, ContactShape.point(), 0.3 * finger.l2, 0.3)
    assert start.outcome is Outcome.STABLE_EQUILIBRIUM and start.travel > 0.1
    report = feed(sup, 1.0, 0.5, 0.3, math.nan, 0.3 * finger.l2, rate=-0.3).reports['finger']
    assert report.level == Level.WARN
    assert report.message.startswith('object slides (opening) and comes to rest on the '
                                     f'equilibrium locus {UNKNOWN_TIME}')
    report = feed(sup, 2.0, 0.35, start.final_theta2, math.nan, start.final_k2,
                  rate=0.0).reports['finger']
    assert report.level == Level.OK
    assert report.outcome == 'STABLE_EQUILIBRIUM'
    assert report.travel <= 0.02
    assert report.message.startswith('object at rest on the equilibrium locus')


def test_rest_travel_sets_the_boundary_of_rest(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir, rest_travel=0.2)
    finger = sup.fingers['finger'].model.finger
    report = feed(sup, 1.0, 0.5, 0.3, math.nan, 0.3 * finger.l2, rate=-0.3).reports['finger']
    assert report.travel < 0.2
    assert report.level == Level.OK


def test_friction_hold_is_warn(cache_dir: str) -> None:
    sup = make_supervisor('example_finger', cache_dir)
    finger = sup.fingers['finger'].model.finger
    shape = sup.fingers['finger'].model.shape
    k2, theta2 = 0.5 * finger.l2, 0.6
    assert predict(finger, shape, k2, theta2).outcome is Outcome.STABLE_FRICTION
    report = feed(sup, 1.0, 0.5, theta2, math.nan, k2).reports['finger']
    assert report.level == Level.WARN
    assert report.outcome == 'STABLE_FRICTION'
    assert report.message.startswith('object held by friction')


def _expected_near(model, k2: float, theta2: float, margin: int) -> bool:
    i, j = model.cell(k2, theta2)
    window = model.plane.outcome[max(i - margin, 0):i + margin + 1,
                                 max(j - margin, 0):j + margin + 1]
    return not all(Outcome.from_code(int(c)).is_stable for c in window.ravel())


def test_resting_grasp_near_frontier_warns(cache_dir: str) -> None:
    finger = make_supervisor('set2', cache_dir).fingers['finger'].model.finger
    theta2 = 0.8
    k2 = float(equilibrium_locus(finger, theta2))  # at rest on the locus, near ejection
    for margin, level in ((0, Level.OK), (12, Level.WARN)):
        sup = make_supervisor('set2', cache_dir, frontier_margin=margin)
        model = sup.fingers['finger'].model
        assert _expected_near(model, k2, theta2, margin) is (level == Level.WARN)
        report = feed(sup, 1.0, 0.5, theta2, math.nan, k2, rate=0.0).reports['finger']
        assert report.outcome == 'STABLE_EQUILIBRIUM'
        assert report.level == level
        assert report.near_frontier is (level == Level.WARN)
    assert 'near a frontier' in report.message


def test_distal_contact_lost_is_error(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    finger = sup.fingers['finger'].model.finger
    theta2 = -0.9  # beyond the hyperextension angle (about -41.8 deg): f2 < 0
    report = feed(sup, 1.0, 0.5, theta2, 0.5, 0.5 * finger.l2).reports['finger']
    assert report.f2 < 0.0
    assert report.level == Level.ERROR
    assert report.outcome == 'DISTAL_CONTACT_LOST'
    assert report.message.startswith('distal contact is being lost')


def test_live_actuator_effort_is_used(cache_dir: str) -> None:
    sup = make_supervisor('example_finger', cache_dir, **{'finger.joints.actuator': 'motor'})
    t = 1.0
    sup.on_contact('finger', 'proximal', ContactRecord(t, math.nan, PROX), t)
    sup.on_contact('finger', 'distal', ContactRecord(t, 0.02, DIST), t)
    names = [J1, J2, 'motor']
    report = sup.on_joint_state(JointStateRecord(names, [0.5, 0.6, 0.0], [], [0.0, 0.0, 0.45],
                                                 t), t).reports['finger']
    assert report.actuator_torque == pytest.approx(0.45)
    assert report.actuator_torque_source == 'live'
    finger = sup.fingers['finger'].model.finger
    expected = predict_grasp(finger, sup.fingers['finger'].model.shape, None, 0.02, 0.6, 0.45)
    assert report.outcome == expected.outcome.value
    # Without effort the configured torque serves.
    sup2 = make_supervisor('example_finger', cache_dir)
    report = feed(sup2, t, 0.5, 0.6, math.nan, 0.02).reports['finger']
    assert report.actuator_torque == pytest.approx(0.3)
    assert report.actuator_torque_source == 'configured'


@pytest.mark.parametrize('effort', [0.0, -0.02])
def test_an_actuator_that_does_not_close_is_not_predicted(cache_dir: str, effort: float) -> None:
    """A live effort <= 0 (the hand opening the finger) is a state of its own: NOT_CLOSING."""
    sup = make_supervisor('set2', cache_dir, **{'finger.joints.actuator': 'motor'})
    t = 1.0
    sup.on_contact('finger', 'proximal', ContactRecord(t, math.nan, PROX), t)
    sup.on_contact('finger', 'distal', ContactRecord(t, 0.045, DIST), t)
    report = sup.on_joint_state(JointStateRecord([J1, J2, 'motor'], [0.5, 0.1, 0.0], [],
                                                 [0.0, 0.0, effort], t), t).reports['finger']
    assert (report.outcome, report.level) == ('NOT_CLOSING', Level.WARN)
    assert (report.actuator_torque, report.actuator_torque_source) == (effort, 'live')
    assert math.isnan(report.recommended_actuator_torque)
    assert report.distal_contact and 'does not close the finger' in report.message
    # The same state closing again is predicted again.
    t = 1.1
    sup.on_contact('finger', 'distal', ContactRecord(t, 0.045, DIST), t)
    report = sup.on_joint_state(JointStateRecord([J1, J2, 'motor'], [0.5, 0.1, 0.0], [],
                                                 [0.0, 0.0, 0.02], t), t).reports['finger']
    assert report.outcome not in ('NOT_CLOSING', 'NO_CONTACT')


# -- recommendation --------------------------------------------------------------------------


def test_recommendation_is_throttled_and_follows_outcome_changes(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir, recommendation_period=0.2)
    finger = sup.fingers['finger'].model.finger
    k2 = 0.9 * finger.l2
    times = [1.0, 1.05, 1.1, 1.19, 1.21, 1.3]
    stamps = [feed(sup, t, 0.6, 0.2, math.nan, k2).reports['finger'].recommendation_time_s
              for t in times]
    assert stamps == [1.0, 1.0, 1.0, 1.0, 1.21, 1.21]
    # A change of outcome recomputes at once.
    report = feed(sup, 1.32, 0.6, 0.5, 0.5, 0.8 * finger.l2).reports['finger']
    assert report.outcome != 'EJECTION_CLOSING'
    assert report.recommendation_time_s == 1.32
    assert report.recommended_actuator_torque == pytest.approx(finger.actuator.torque)


def test_spring_recommendation_for_ejection(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir, **{'finger.model.spring.stiffness_max': 1.0})
    finger = sup.fingers['finger'].model.finger
    report = feed(sup, 1.0, 0.6, 0.2, math.nan, 0.9 * finger.l2).reports['finger']
    assert report.level == Level.ERROR
    assert 0.0 < report.recommended_spring_stiffness <= 1.0
    stiffer = finger.with_spring(stiffness=report.recommended_spring_stiffness)
    assert predict(stiffer, ContactShape.point(), 0.9 * finger.l2, 0.2).outcome.is_stable
    assert 'spring stiffness' in report.message


# -- input problems --------------------------------------------------------------------------


def test_bad_samples_are_reported_and_dropped(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    good = feed(sup, 10.0, 0.4, 0.5, 0.5, 0.8 * l2).reports['finger']
    assert good.level == Level.OK
    bad_joints = {
        'non_finite': JointStateRecord([J1, J2], [math.nan, 0.5], [], [], 10.1),
        'missing_joint': JointStateRecord([J1], [0.4], [], [], 10.1),
        'unequal_arrays': JointStateRecord([J1, J2], [0.4], [], [], 10.1),
        'duplicate_joint': JointStateRecord([J1, J2, J2], [0.4, 0.5, 1.4], [], [], 10.1),
        'non_monotonic': JointStateRecord([J1, J2], [0.4, 0.5], [], [], 9.0),
    }
    for kind, record in bad_joints.items():
        update = sup.on_joint_state(record, 10.1)
        assert [p.kind for p in update.problems] == [kind]
        assert update.reports == {}
    bad_contacts = {
        'contact_out_of_range': ('distal', ContactRecord(10.1, 1.5 * l2, DIST)),
        'frame_mismatch': ('distal', ContactRecord(10.1, 0.5 * l2, 'wrong_link')),
        'non_finite': ('proximal', ContactRecord(10.1, math.inf, PROX)),
    }
    for kind, (which, record) in bad_contacts.items():
        update = sup.on_contact('finger', which, record, 10.1)
        assert [p.kind for p in update.problems] == [kind]
        assert update.reports == {}
    counts = sup.problem_counts
    assert counts == {'non_finite': 2, 'missing_joint': 1, 'unequal_arrays': 1,
                      'duplicate_joint': 1, 'contact_out_of_range': 1, 'frame_mismatch': 1,
                      'non_monotonic': 1}
    status = sup.inputs_status(10.2)
    assert status.level == Level.WARN
    assert status.name == 'grasp_state_monitor: inputs'
    assert 'infinite' in status.message
    assert dict(status.values)['non_finite (count)'] == '2'
    assert sup.inputs_status(10.1 + INPUT_PROBLEM_HOLD_S + 0.1).level == Level.OK
    # Nothing accepted was lost: the same grasp is reported, with the problems counted.
    report = sup.update_all(10.2)['finger']
    assert report.level == Level.OK and report.outcome == good.outcome
    assert report.k2_over_l2 == pytest.approx(0.8)
    assert report.input_problems.startswith('6 (latest:')  # unequal arrays is node-wide
    # Empty frame ids, empty velocity/effort arrays and NaN contacts are legal.
    assert not sup.on_contact('finger', 'distal', ContactRecord(10.3, 0.7 * l2, ''),
                              10.3).problems
    assert not sup.on_joint_state(JointStateRecord([J1, J2], [0.4, 0.5], stamp_s=10.3),
                                  10.3).problems


def test_joint_states_of_other_joints_are_ignored(cache_dir: str) -> None:
    sup = make_supervisor('set1', cache_dir)
    update = sup.on_joint_state(JointStateRecord(['arm_joint'], [0.1], [], [], 1.0), 1.0)
    assert update.reports == {} and update.problems == []


# -- several fingers, configuration changes ---------------------------------------------------


def two_finger_values(cache_dir: str) -> dict[str, object]:
    values = {'fingers': ['left', 'right'], 'plane.k2_steps': 80, 'plane.theta2_steps': 80,
              'plane.cache_dir': cache_dir}
    for name in ('set1', 'set2'):
        side = 'left' if name == 'set1' else 'right'
        for key, value in parameters.read_parameters_file(CONFIG / f'{name}.yaml').items():
            if key.startswith('finger.'):
                values[side + key[len('finger'):]] = value
    return values


def test_two_fingers_share_a_joint_state(cache_dir: str) -> None:
    config = parameters.config_from_overrides(two_finger_values(cache_dir)).monitor
    sup = Supervisor(config)
    l2 = 2.0 / 3.0
    for finger, x1, x2 in (('left', 0.5, 0.8 * l2), ('right', math.nan, 0.9 * l2)):
        for which, x in (('proximal', x1), ('distal', x2)):
            frame = f'{finger}_{which}_link'
            assert not sup.on_contact_topic(f'/{finger}/contact/{which}',
                                            ContactRecord(1.0, x, frame), 1.0).problems
    record = JointStateRecord(['left_joint_1', 'left_joint_2', 'right_joint_1', 'right_joint_2'],
                              [0.4, 0.5, 0.6, 0.2], [-0.5, 0.0, -0.5, 0.0], [], 1.0)
    reports = sup.on_joint_state(record, 1.0).reports
    assert reports['left'].level == Level.OK
    assert reports['left'].outcome == 'STABLE_TWO_CONTACT'
    assert reports['right'].level == Level.ERROR
    assert reports['right'].outcome == 'EJECTION_CLOSING'
    assert finger_status(reports['right']).name == 'grasp_state_monitor: right'
    assert sup.contact_route('left/contact/distal') == ('left', 'distal')
    assert sup.contact_route('/unknown') is None


def test_model_change_is_applied_when_the_new_model_is_set(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    config = sup.config
    settings = dataclasses.replace(config.fingers[0], shape=ContactShape.circle(0.2))
    new = dataclasses.replace(config, fingers=(settings,),
                              monitor=MonitorSettings(contact_timeout=0.3))
    assert sup.apply_config(new) == ['finger']
    assert sup.fingers['finger'].monitor.contact_timeout == 0.3  # timing applies at once
    finger = settings.finger
    report = feed(sup, 1.0, 0.6, 0.2, math.nan, 0.9 * finger.l2).reports['finger']
    assert report.contact_shape == 'point' and report.plane.endswith(', recomputing')
    sup.set_model('finger', build_model(settings, new.plane))
    report = feed(sup, 1.1, 0.6, 0.2, math.nan, 0.9 * finger.l2).reports['finger']
    assert report.contact_shape == 'circle (Rc = 0.2)'
    assert not report.plane.endswith('recomputing')
    expected = predict(finger, ContactShape.circle(0.2), 0.9 * finger.l2, 0.2)
    assert report.final_theta2 == pytest.approx(expected.final_theta2)
    assert sup.apply_config(new) == []  # nothing left to rebuild
    with pytest.raises(ValueError, match='fingers cannot change'):
        sup.apply_config(dataclasses.replace(new, fingers=()))


# -- conversions -----------------------------------------------------------------------------


def test_key_values_carry_units_and_grasp_state_vector(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    report = feed(sup, 1.0, 0.6, 0.2, math.nan, 0.9 * l2, rate=-0.5).reports['finger']
    status = finger_status(report, 'left_hand')
    assert status.name == 'left_hand: finger' and status.hardware_id == 'finger'
    values = dict(status.values)
    for key in ('outcome', 'k2_over_l2', 'theta2 (rad)', 'f1 (N)', 'f2 (N)', 'time_to_event (s)',
                'recommended_actuator_torque (N m)', 'final_k2_over_l2', 'final_theta2 (rad)',
                'contacts', 'recommended_spring_stiffness (N m/rad)', 'recommendation',
                'actuator_torque (N m)', 'input_problems'):
        assert key in values
    assert values['outcome'] == 'EJECTION_CLOSING'
    assert values['contacts'] == 'distal'
    assert float(values['theta2 (rad)']) == pytest.approx(0.2)
    vector = grasp_state_vector(report)
    assert len(vector) == len(GRASP_STATE_LABEL.split(',')) == 10
    assert vector[0] == pytest.approx(0.9) and vector[1] == pytest.approx(0.2)
    assert vector[7:] == [0.0, 1.0, float(Outcome.EJECTION_CLOSING.code)]


def test_predicted_path_runs_from_state_to_end(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    model = sup.fingers['finger'].model
    finger = model.finger
    report = feed(sup, 1.0, 0.6, 0.2, math.nan, 0.9 * finger.l2).reports['finger']
    u, th = predicted_path(model, report, samples=50)
    assert u[0] == pytest.approx(0.9) and th[0] == pytest.approx(0.2)
    assert u[-1] == pytest.approx(report.final_k2_over_l2)
    assert th[-1] == pytest.approx(report.final_theta2)
    dc, _ = ContactFamily(finger.l1).to_param(u * finger.l2, th)  # one trajectory (eq. 14)
    assert np.ptp(dc) < 1e-9
    held = feed(sup, 2.0, 0.6, 1.2, 0.5, 0.5 * finger.l2).reports['finger']
    assert predicted_path(model, held) is None


def test_samples_are_joined_by_stamp(cache_dir: str) -> None:
    sup = make_supervisor('set2', cache_dir)
    l2 = sup.fingers['finger'].model.finger.l2
    first = feed(sup, 1.0, 0.6, 0.2, math.nan, 0.9 * l2).reports['finger']
    # The contact of the next instant arrives before its joint state: it does not advance
    # the joined time, so it adds no report (no new contact paired with old angles), and a
    # report asked for now still pairs the samples of the previous instant.
    early = sup.on_contact('finger', 'distal', ContactRecord(1.02, 0.5 * l2, DIST), 1.02)
    assert early.reports == {}
    now = sup.update_all(1.02)['finger']
    assert now.k2_over_l2 == pytest.approx(first.k2_over_l2)
    assert now.stamp_s == 1.0
    sup.on_contact('finger', 'proximal', ContactRecord(1.02, math.nan, PROX), 1.02)
    joined = sup.on_joint_state(JointStateRecord([J1, J2], [0.6, 1.2], [], [], 1.02),
                                1.02).reports['finger']
    assert joined.stamp_s == 1.02
    assert joined.k2_over_l2 == pytest.approx(0.5) and joined.theta2 == pytest.approx(1.2)
