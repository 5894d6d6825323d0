"""Tests of contact trajectories (paper eq. 14, 16-17) and of the exact prediction of a state."""

import math

from core_fixtures import (
    circle_distance,
    closed_form,
    load_finger,
    locus,
    modified,
    point_distance,
    start_theta2_direction,
)
from grasp_state_monitor.core.march.prediction import predict, predict_grasp
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.statics import degeneracy_angles, distal_loss_angles
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
import pytest

POINT = ContactShape.point()


def _trajectory_samples(finger, family, count=200, seed=0):
    rng = np.random.default_rng(seed)
    k2 = rng.uniform(0.05, 1.0, count) * finger.l2
    th = rng.uniform(finger.theta2_min, finger.theta2_max, count)
    dc, beta = family.to_param(k2, th)
    return k2, th, dc, beta


@pytest.mark.parametrize('radius', [0.05, 0.2, 0.5])
def test_circle_family_satisfies_eq_16_17(radius):
    """Along a circle trajectory (fixed centre), eq. 16 and eq. 17 hold to rounding."""
    finger = load_finger('set2')
    fam = ContactFamily(finger.l1, radius)
    k2i, thi, dc, beta = _trajectory_samples(finger, fam)
    # Back and forth: to_state inverts to_param.
    k2b, thb = fam.to_state(dc, beta)
    np.testing.assert_allclose(k2b, k2i, atol=1e-12)
    np.testing.assert_allclose(thb, thi, atol=1e-12)
    for shift in (-0.05, 0.02, 0.1):
        k2, th = fam.to_state(dc, beta + shift)
        ok = k2 > 0
        assert ok.mean() > 0.5
        k2, th, d, k2_0, th_0 = k2[ok], th[ok], dc[ok], k2i[ok], thi[ok]
        eq16 = k2 ** 2 + radius ** 2 - d ** 2 + finger.l1 ** 2 + 2 * finger.l1 * (
            k2 * np.cos(th) - radius * np.sin(th))
        eq17 = k2 ** 2 - k2_0 ** 2 + 2 * finger.l1 * (
            radius * (np.sin(th_0) - np.sin(th)) + k2 * np.cos(th) - k2_0 * np.cos(th_0))
        assert np.abs(eq16).max() < 1e-12
        assert np.abs(eq17).max() < 1e-12
        np.testing.assert_allclose(circle_distance(finger, radius, k2, th), d, rtol=1e-12)
        # beta is the angle at which O sees the centre: it moved by exactly the shift.
        _, b2 = fam.to_param(k2, th)
        np.testing.assert_allclose(b2, beta[ok] + shift, atol=1e-12)


def test_point_family_satisfies_eq_14():
    """Along a point trajectory, k2^2 - k2i^2 + 2 l1 (k2 cos theta2 - k2i cos theta2i) = 0."""
    finger = load_finger('set1')
    fam = ContactFamily(finger.l1)
    k2i, thi, dc, beta = _trajectory_samples(finger, fam, seed=1)
    np.testing.assert_allclose(dc, point_distance(finger, k2i, thi), rtol=1e-12)
    for shift in (-0.2, -0.01, 0.03, 0.2):
        k2, th = fam.to_state(dc, beta + shift)
        eq14 = k2 ** 2 - k2i ** 2 + 2 * finger.l1 * (k2 * np.cos(th) - k2i * np.cos(thi))
        assert np.abs(eq14).max() < 1e-12
    bmax = fam.beta_max(dc, finger.l2)
    k2_end, _ = fam.to_state(dc, bmax)
    reach = np.abs(dc - finger.l1) < finger.l2
    np.testing.assert_allclose(k2_end[reach], finger.l2, rtol=1e-9)


def test_circle_tends_to_point_as_radius_vanishes():
    """Sect. 4.3.2: as Rc -> 0 the circle trajectories tend to the point trajectories."""
    finger = load_finger('set2')
    point = ContactFamily(finger.l1, 0.0)
    _, _, dc, beta = _trajectory_samples(finger, point, seed=2)
    shifts = np.linspace(-0.1, 0.1, 5)
    pk2, pth = point.to_state(dc[:, None], beta[:, None] + shifts)
    errors = []
    for radius in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        ck2, cth = ContactFamily(finger.l1, radius).to_state(dc[:, None], beta[:, None] + shifts)
        ok = pk2 > 0.05 * finger.l2
        errors.append(max(np.abs(ck2 - pk2)[ok].max() / finger.l2,
                          np.abs(cth - pth)[ok].max()))
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)
    ratios = errors[:-1] / errors[1:]
    assert np.all(ratios > 5)            # first order in Rc
    assert errors[-1] < 1e-4


def _frontier_neighbour_has(finger, shape, k2, th, outcome, dk, dth):
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            kk = min(max(k2 + a * dk, 1e-6 * finger.l2), finger.l2)
            t = min(max(th + b * dth, finger.theta2_min), finger.theta2_max)
            if predict(finger, shape, kk, t).outcome is outcome:
                return True
    return False


@pytest.mark.parametrize('name', ['set1', 'set2', 'soft_gripper', 'example_finger'])
def test_tiny_circle_predicts_like_a_point(name):
    """A circle of tiny radius predicts (and maps) like a point, except near frontiers."""
    finger = load_finger(name)
    tiny = ContactShape.circle(1e-7 * finger.l2)
    rng = np.random.default_rng(3)
    k2s = rng.uniform(0.02, 1.0, 150) * finger.l2
    ths = rng.uniform(finger.theta2_min, finger.theta2_max, 150)
    same = 0
    for k2, th in zip(k2s, ths, strict=True):
        p, c = predict(finger, POINT, k2, th), predict(finger, tiny, k2, th)
        if p.outcome is c.outcome:
            same += 1
            assert c.final_k2 == pytest.approx(p.final_k2, abs=1e-4 * finger.l2)
            assert c.final_theta2 == pytest.approx(p.final_theta2, abs=1e-4)
            assert c.travel == pytest.approx(p.travel, abs=1e-4)
        else:
            assert _frontier_neighbour_has(finger, POINT, k2, th, c.outcome, 1e-3 * finger.l2,
                                           1e-3)
    assert same >= 148
    pp = GraspPlane.compute(finger, POINT, k2_steps=120, theta2_steps=100)
    pc = GraspPlane.compute(finger, tiny, k2_steps=120, theta2_steps=100)
    differ = np.argwhere(pp.outcome != pc.outcome)
    assert len(differ) <= 0.01 * pp.outcome.size
    for i, j in differ:
        block = pp.outcome[max(i - 1, 0):i + 2, max(j - 1, 0):j + 2]
        assert pc.outcome[i, j] in block


def _fingers_for_sanity():
    set1, set2 = load_finger('set1'), load_finger('set2')
    return {
        'set1': set1, 'set2': set2, 'soft_gripper': load_finger('soft_gripper'),
        'example_finger': load_finger('example_finger'),
        'set1_wide': set1.with_joint_limits(-math.pi / 2, math.pi / 2),
        'set2_wide': set2.with_joint_limits(-math.pi / 2, 3 * math.pi / 4),
        'set2_spring_friction': modified(set2, spring={'stiffness': 0.1, 'rest_angle': 0.0},
                                         friction=0.05),
        'set1_degenerate': modified(set1, spring={'stiffness': 2.0, 'rest_angle': 1.2}),
    }


def _g(finger, k2, th, mu=0.0):
    f1, _ = closed_form(finger, 1.0, k2, th, mu=mu)
    return float(f1) * k2          # k1 k2 f1 with k1 = 1


@pytest.mark.parametrize('name', list(_fingers_for_sanity()))
@pytest.mark.parametrize('radius', [0.0, 0.15])
def test_prediction_final_state_is_consistent(name, radius):
    """Final states lie on the locus, a limit, the tip or the band, on the starting trajectory."""
    finger = _fingers_for_sanity()[name]
    rc = radius * finger.l1
    shape = ContactShape.circle(rc) if rc else POINT
    rng = np.random.default_rng(17)
    for _ in range(120):
        k2 = float(rng.uniform(0.02, 1.0)) * finger.l2
        th = float(rng.uniform(finger.theta2_min, finger.theta2_max))
        p = predict(finger, shape, k2, th)
        fk, ft = p.final_k2, p.final_theta2
        invariant = circle_distance(finger, rc, k2, th) if rc else point_distance(finger, k2, th)
        final = circle_distance(finger, rc, fk, ft) if rc else point_distance(finger, fk, ft)
        assert float(final) == pytest.approx(float(invariant), rel=1e-6)
        f1, _ = closed_form(finger, 1.0, k2, th)
        if p.travel == 0:
            assert (fk, ft) == (k2, th) and p.theta1_direction == 0
            assert p.time_to_event(0.5) == 0.0
        else:
            assert p.travel > 0
            assert p.theta1_direction == int(np.sign(f1))
            assert p.time_to_event(-0.25) == pytest.approx(p.travel / 0.25)
            assert p.time_to_event(0.0) == math.inf
            # |delta theta1| = |delta beta|, beta being the angle at which O sees the contact
            # (or the circle's centre) in the proximal frame.
            fam = ContactFamily(finger.l1, rc)
            _, b0 = fam.to_param(np.array(k2), np.array(th))
            _, b1 = fam.to_param(np.array(fk), np.array(ft))
            assert p.travel == pytest.approx(abs(float(b1 - b0)), abs=1e-6)
        if p.outcome is Outcome.STABLE_EQUILIBRIUM:
            assert fk == pytest.approx(float(locus(finger, ft)), abs=1e-3 * finger.l2)
        elif p.outcome is Outcome.STABLE_JOINT_LIMIT:
            assert min(abs(ft - finger.theta2_min), abs(ft - finger.theta2_max)) < 1e-9
        elif p.outcome.is_ejection:
            assert fk == pytest.approx(finger.l2, rel=1e-9)
            assert p.theta2_direction == (1 if p.outcome is Outcome.EJECTION_CLOSING else -1)
        elif p.outcome is Outcome.STABLE_FRICTION:
            band = finger.l1 * finger.friction * abs(math.sin(ft))
            _, f2 = closed_form(finger, 1.0, fk, ft)
            assert abs(_g(finger, fk, ft)) <= band * float(f2) * fk * (1 + 1e-3)
        elif p.outcome is Outcome.DISTAL_CONTACT_LOST and p.travel > 0:
            assert np.abs(distal_loss_angles(finger) - ft).min() < 1e-3
        elif p.outcome is Outcome.DEGENERATE and p.travel > 0:
            assert np.abs(degeneracy_angles(finger) - ft).min() < 1e-3


def test_direction_of_motion_below_the_curve():
    """DESIGN sect. 1: below the locus f1 < 0, theta1 opens and theta2 increases (set 2 tip)."""
    set2 = load_finger('set2')
    k2, th = 0.95 * set2.l2, 0.2
    assert k2 < float(locus(set2, th))
    p = predict(set2, POINT, k2, th)
    assert p.theta1_direction == -1
    assert start_theta2_direction(set2, k2, th) == 1
    assert p.outcome is Outcome.EJECTION_CLOSING and p.final_theta2 > th
    # Above the locus the finger closes and theta2 decreases to the curve or the limit.
    k2 = 0.9 * set2.l2
    th = 1.2
    assert k2 > float(locus(set2, th))
    p = predict(set2, POINT, k2, th)
    assert p.theta1_direction == 1 and p.final_theta2 < th and p.outcome.is_stable


def test_joint_limit_and_contact_loss_near_the_distal_joint():
    """Trajectories passing close to O1 swing theta2 fast: the first event must win.

    Set 2 with 0 <= theta2 <= 3 pi/4: from theta2 = 98.4 deg the contact slides towards the
    distal joint and theta2 swings up through the hyperflexion limit (f2 = 0 at 131.4 deg)
    before it could reach the joint limit at 135 deg, so the distal contact is lost.
    """
    set2 = load_finger('set2').with_joint_limits(-math.pi / 2, 3 * math.pi / 4)
    loss = 131.41 * math.pi / 180
    for u in (0.2625, 0.2875, 0.3125, 0.3375, 0.3625, 0.3875, 0.43):
        p = predict(set2, POINT, u * set2.l2, math.radians(98.4375))
        assert p.outcome is Outcome.DISTAL_CONTACT_LOST, u
        assert p.final_theta2 == pytest.approx(loss, abs=2e-3)
        _, f2 = closed_form(set2, 1.0, p.final_k2, p.final_theta2)
        assert abs(float(f2) * p.final_k2) < 1e-4


def test_predict_grasp_two_contacts():
    """Eq. 5: f1, f2 >= 0 is STABLE_TWO_CONTACT, f2 < 0 loses the distal contact."""
    set1 = load_finger('set1')
    k2, th = 0.9 * set1.l2, 0.3
    f1, f2 = closed_form(set1, 0.5, k2, th)
    assert f1 > 0 and f2 > 0
    p = predict_grasp(set1, POINT, 0.5, k2, th)
    assert p.outcome is Outcome.STABLE_TWO_CONTACT and p.travel == 0 and p.final_k2 == k2
    wide = set1.with_joint_limits(-math.pi, math.pi)
    _, f2 = closed_form(wide, 0.5, 0.3, 2.9)
    assert f2 < 0
    p = predict_grasp(wide, POINT, 0.5, 0.3, 2.9)
    assert p.outcome is Outcome.DISTAL_CONTACT_LOST
    assert predict_grasp(wide, POINT, 0.5, 0.3, -1.0).outcome is Outcome.DISTAL_CONTACT_LOST
    # f1 < 0 (below the locus): the proximal contact is lost and the state slides.
    k2 = 0.3 * set1.l2
    f1, _ = closed_form(set1, 0.5, k2, th)
    assert f1 < 0
    assert predict_grasp(set1, POINT, 0.5, k2, th) == predict(set1, POINT, k2, th)
    assert predict_grasp(set1, POINT, None, k2, th) == predict(set1, POINT, k2, th)
    with pytest.raises(ValueError, match='no distal contact'):
        predict_grasp(set1, POINT, 0.5, None, th)


@pytest.mark.parametrize('k2', [0.0, -0.1, 1.01, 5.0])
def test_predict_rejects_k2_off_the_phalanx(k2):
    """k2 must lie in (0, l2]."""
    set1 = load_finger('set1')
    message = r'k2 = .* lies outside the distal phalanx \(0, 0.666667\]'
    with pytest.raises(ValueError, match=message):
        predict(set1, POINT, k2 * set1.l2, 0.3)


@pytest.mark.parametrize('k2, th', [(math.nan, 0.3), (0.3, math.nan), (math.inf, 0.3)])
def test_predict_rejects_non_finite_state(k2, th):
    """A NaN or infinite state is refused with a message naming both values."""
    with pytest.raises(ValueError, match='grasp state must be finite'):
        predict(load_finger('set1'), POINT, k2, th)
    with pytest.raises(ValueError, match='grasp state must be finite'):
        predict(load_finger('set1'), ContactShape.line(0.1), k2, th)


def test_predict_accepts_the_fingertip():
    """k2 = l2 is on the phalanx; a state there moving outwards is ejected at once."""
    set2 = load_finger('set2')
    p = predict(set2, POINT, set2.l2, 0.1)
    assert p.outcome is Outcome.EJECTION_CLOSING and p.final_k2 == pytest.approx(set2.l2)
