"""LivePredictor: reuse of the march of a slide along its contact trajectory, against predict()."""

import math
from pathlib import Path
import zlib

from core_fixtures import load_finger, modified
from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.prediction import LivePredictor, predict, predict_grasp
from grasp_state_monitor.core.sliding import ContactFamily, DC_TOLERANCE, march_state
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import (
    build_model,
    ContactRecord,
    JointStateRecord,
    Supervisor,
)
import numpy as np
import pytest
from supervision_fixtures import DIST, J1, J2, PROX

CONFIG = Path(__file__).resolve().parents[2] / 'config'

#: Accuracy of march_state's end state and travel (rad, and k2 relative to l2): the largest
#: difference to a 64x finer march measured on these cases was 1.1e-5 (a fresh march from a
#: late state of a circle slide); typically it is about 1e-12.
MARCH_ACCURACY = 2e-5
SLIDES = 40        # random slides per case
STATES = 12        # states fed along each slide


def _cases():
    example = load_finger('example_finger')   # linkage with a return spring and friction
    return {
        'set1_point': (load_finger('set1'), ContactShape.point()),
        'set2_point': (load_finger('set2'), ContactShape.point()),
        'set2_circle': (load_finger('set2'), ContactShape.circle(0.2)),
        'example_point': (example, ContactShape.point()),
        'example_circle': (example, ContactShape.circle(0.02)),
        'example_less_friction_circle': (modified(example, friction=0.05),
                                         ContactShape.circle(0.01)),
        'set1_wide_spring_friction': (
            modified(load_finger('set1').with_joint_limits(-math.pi / 2, math.pi / 2),
                     spring={'stiffness': 0.2, 'rest_angle': -0.3}, friction=0.1),
            ContactShape.point()),
    }


def _slides(finger, shape, seed, count=SLIDES):
    """Yield (dc, beta of the start, beta of the end, fresh prediction) of random slides."""
    family = ContactFamily(finger.l1, shape.radius)
    rng = np.random.default_rng(seed)
    found = 0
    for _ in range(50 * count):
        k2 = rng.uniform(0.02, 0.99) * finger.l2
        th = rng.uniform(finger.theta2_min, finger.theta2_max)
        p = predict(finger, shape, k2, th)
        if p.travel == 0.0:
            continue
        dc, beta0 = (float(v) for v in family.to_param(np.array(k2), np.array(th)))
        _, beta_end = (float(v) for v in family.to_param(np.array(p.final_k2),
                                                         np.array(p.final_theta2)))
        yield dc, beta0, beta_end, p
        found += 1
        if found == count:
            return


def _close(a, b, l2, tol):
    return (abs(a.final_k2 - b.final_k2) <= tol * l2
            and abs(a.final_theta2 - b.final_theta2) <= tol
            and abs(a.travel - b.travel) <= tol)


@pytest.mark.parametrize('case', list(_cases()))
def test_states_along_a_slide_equal_fresh_predictions(case):
    """Fed in order along its trajectory, a slide is marched once and answered like predict()."""
    finger, shape = _cases()[case]
    family = ContactFamily(finger.l1, shape.radius)
    diffs = []
    outcomes = set()
    for dc, beta0, beta_end, first in _slides(finger, shape, zlib.crc32(case.encode())):
        live = LivePredictor(finger, shape)
        for u in np.linspace(0.0, 0.99, STATES):
            k2, th = family.state_at(dc, beta0 + u * (beta_end - beta0))
            got = live.predict(k2, th)
            want = predict(finger, shape, k2, th)
            assert got.outcome is want.outcome, (case, k2, th, u)
            assert got.outcome is first.outcome
            assert got.theta1_direction == want.theta1_direction
            assert got.theta2_direction == want.theta2_direction
            assert _close(got, want, finger.l2, MARCH_ACCURACY), (case, k2, th, got, want)
            diffs.append(max(abs(got.final_k2 - want.final_k2) / finger.l2,
                             abs(got.final_theta2 - want.final_theta2),
                             abs(got.travel - want.travel)))
            # The kept end is as accurate as a fresh march (checked against a fine one).
            if u in (0.0, 0.99):
                fine = march_state(finger, family, k2, th, samples=16384)
                assert abs(got.final_theta2 - fine.final_theta2) <= MARCH_ACCURACY
                assert abs(got.travel - fine.travel) <= MARCH_ACCURACY
            outcomes.add(got.outcome)
        # Only the first state of the slide was marched (the states lie on its trajectory to
        # rounding, about 1e-16 of dc).
        assert (live.marched, live.reused) == (1, STATES - 1), case
    # Usually the answers agree to rounding, not only to the march's accuracy.
    assert np.median(diffs) <= 1e-9
    assert len(outcomes) >= 2


@pytest.mark.parametrize('case', ['set1_point', 'example_point', 'example_circle',
                                  'set1_wide_spring_friction'])
def test_states_off_the_trajectory_or_past_the_event_are_marched_afresh(case):
    """Another dc, behind the start, past the event, another torque: exactly predict()."""
    finger, shape = _cases()[case]
    family = ContactFamily(finger.l1, shape.radius)
    tol = DC_TOLERANCE * (finger.l1 + 1.0)
    checked = moving_past = 0
    for dc, beta0, beta_end, first in _slides(finger, shape, 1, count=60):
        live = LivePredictor(finger, shape)
        k2, th = family.state_at(dc, beta0)
        assert live.predict(k2, th) == predict(finger, shape, k2, th)
        span = beta_end - beta0
        mid = beta0 + 0.5 * span
        others = [(dc * (1.0 + 20.0 * tol), mid), (dc * (1.0 - 20.0 * tol), mid),
                  (dc, beta0 - 0.3 * span)]
        others += [(dc, beta0 + u * span) for u in np.linspace(1.001, 3.0, 30)]
        for dc_x, beta_x in others:
            k2x, thx = family.state_at(dc_x, beta_x)
            if not 0.0 < k2x <= finger.l2:
                continue
            live.predict(k2, th)              # the slide's march is the one kept
            reused = live.reused
            got = live.predict(k2x, thx)
            want = predict(finger, shape, k2x, thx)
            assert got == want, (case, dc_x / dc - 1.0, (beta_x - beta0) / span)
            assert live.reused == reused      # marched, or at rest by the start test
            checked += 1
            if beta_x > beta_end if span > 0 else beta_x < beta_end:
                # Past the event and moving the same way again (e.g. out of a friction band):
                # the kept event lies behind this state.
                moving_past += want.travel > 0.0 and want.theta1_direction == (
                    first.theta1_direction)
        # Another torque on the trajectory: marched with that torque, and back.
        k2m, thm = family.state_at(dc, mid)
        ta = 0.5 * (finger.actuator.torque_min + finger.actuator.torque)
        assert live.predict(k2m, thm, ta) == predict(finger, shape, k2m, thm, ta)
        assert live.predict(k2m, thm) == predict(finger, shape, k2m, thm)
    assert checked >= 200
    if case in ('example_point', 'set1_wide_spring_friction'):
        assert moving_past >= 1


@pytest.mark.parametrize('case', ['set2_point', 'example_point', 'example_circle'])
def test_noisy_sequence_equals_fresh_predictions(case):
    """States whose dc jitters beyond the tolerance are all marched: exactly predict()."""
    finger, shape = _cases()[case]
    family = ContactFamily(finger.l1, shape.radius)
    rng = np.random.default_rng(3)
    fed = 0
    live = LivePredictor(finger, shape)
    for dc, beta0, beta_end, _ in _slides(finger, shape, 11, count=15):
        for u in np.linspace(0.0, 0.95, 10):
            noise = DC_TOLERANCE * finger.l1 * rng.choice([-1.0, 1.0]) * rng.uniform(10, 1e4)
            k2, th = family.state_at(dc + noise, beta0 + u * (beta_end - beta0))
            if not 0.0 < k2 <= finger.l2:
                continue
            assert live.predict(k2, th) == predict(finger, shape, k2, th)
            fed += 1
    assert fed >= 100
    assert live.reused <= fed // 20   # only where the jitter happened to stay within tolerance


def test_line_contact_reuses_per_vertex_and_equals_predict():
    """A line slides on one vertex: its march is kept, the other vertex is marched; same rules."""
    finger = load_finger('set2')
    length = 0.3 * finger.l2
    shape = ContactShape.line(length)
    point = ContactShape.point()
    family = ContactFamily(finger.l1)
    rng = np.random.default_rng(5)
    rules = set()
    slides = 0
    for _ in range(400):
        k2 = rng.uniform(0.05, 0.65) * finger.l2
        th = rng.uniform(finger.theta2_min, finger.theta2_max)
        # Vertex 2 (at k2 + L) follows its own point trajectory.
        p2 = predict(finger, point, k2 + length, th)
        if p2.travel == 0.0:
            continue
        dc, beta0 = (float(v) for v in family.to_param(np.array(k2 + length), np.array(th)))
        _, beta_end = (float(v) for v in family.to_param(np.array(p2.final_k2),
                                                         np.array(p2.final_theta2)))
        live = LivePredictor(finger, shape)
        for u in np.linspace(0.0, 0.9, 8):
            kb, thb = family.state_at(dc, beta0 + u * (beta_end - beta0))
            if not length < kb <= finger.l2:
                continue
            got = live.predict(kb - length, thb)
            want = predict(finger, shape, kb - length, thb)
            assert got.outcome is want.outcome and got.rule == want.rule
            assert _close(got, want, finger.l2, MARCH_ACCURACY)
            rules.add(got.rule)
        slides += 1
        assert live.reused > 0
        if slides == 30:
            break
    assert slides == 30 and len(rules) >= 2


def test_predict_grasp_two_contact_cases_and_errors_match():
    """The two-contact answers and the errors are those of predict_grasp."""
    finger = load_finger('set1')
    shape = ContactShape.point()
    live = LivePredictor(finger, shape)
    for k1, k2, th in [(0.5, 0.3, 0.4), (0.8, 0.6, 1.2), (0.2, 0.9, 0.1), (None, 0.5, 0.7)]:
        assert live.predict_grasp(k1, k2, th) == predict_grasp(finger, shape, k1, k2, th)
    with pytest.raises(ValueError, match='no distal contact'):
        live.predict_grasp(0.5, None, 0.3)
    with pytest.raises(ValueError, match='outside the distal phalanx'):
        live.predict(2.0 * finger.l2, 0.3)
    with pytest.raises(ValueError, match='finite'):
        live.predict(0.5, math.nan)


def test_supervisor_keeps_one_predictor_per_finger_and_renews_it_with_the_model(tmp_path):
    """A kinematic slide through the supervisor: the reports are predict_grasp's, one march."""
    values = parameters.read_parameters_file(CONFIG / 'set1.yaml')
    values.update({'plane.k2_steps': 40, 'plane.theta2_steps': 40,
                   'plane.cache_dir': str(tmp_path)})
    config = parameters.config_from_overrides(values).monitor
    sup = Supervisor(config)
    finger_sup = sup.fingers['finger']
    finger = finger_sup.model.finger
    shape = finger_sup.model.shape
    family = ContactFamily(finger.l1)
    dc, beta0, beta_end, first = next(iter(_slides(finger, shape, 2, count=1)))
    # The proximal phalanx turns by -(beta - beta0) about the fixed object (theta1 = phi - beta).
    for i, u in enumerate(np.linspace(0.0, 0.8, 9)):
        beta = beta0 + u * (beta_end - beta0)
        k2, th = family.state_at(dc, beta)
        t = 1.0 + 0.01 * i
        sup.on_contact('finger', 'proximal', ContactRecord(t, math.nan, PROX), t)
        sup.on_contact('finger', 'distal', ContactRecord(t, k2, DIST), t)
        update = sup.on_joint_state(JointStateRecord([J1, J2], [0.5 - (beta - beta0), th],
                                                     [], [], t), t)
        report = update.reports['finger']
        want = predict_grasp(finger, shape, None, k2, th)
        assert report.outcome == want.outcome.value == first.outcome.value
        assert report.final_theta2 == pytest.approx(want.final_theta2, abs=MARCH_ACCURACY)
        assert report.travel == pytest.approx(want.travel, abs=MARCH_ACCURACY)
    predictor = finger_sup.predictor
    assert predictor is not None and predictor.finger is finger
    assert (predictor.marched, predictor.reused) == (1, 8)
    # A new model gets a new predictor.
    sup.set_model('finger', build_model(config.fingers[0], config.plane))
    assert finger_sup.predictor is None
    k2, th = family.state_at(dc, beta0)
    sup.on_contact('finger', 'distal', ContactRecord(2.0, k2, DIST), 2.0)
    sup.on_contact('finger', 'proximal', ContactRecord(2.0, math.nan, PROX), 2.0)
    sup.on_joint_state(JointStateRecord([J1, J2], [0.5, th], [], [], 2.0), 2.0)
    assert finger_sup.predictor is not predictor
    assert finger_sup.predictor.marched == 1
