"""The classifier against an independent time-stepping of the one-degree-of-freedom slide."""

import math
import zlib

from core_fixtures import closed_form, load_finger, modified
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
import pytest

STEP = 5e-4          # joint-space step of the integration (rad)
GRID = 200           # plane cells along k2 / l2 and along theta2
STATES = 200         # random states per case


def _brute_force(finger, k2, theta2, radius=0.0, step=STEP, max_steps=20000):
    """Integrate the slide of many distal-only states at once, with a fixed object.

    The proximal phalanx starts at theta1 = 0 in the ground frame; the contact point (or the
    circle's centre) is fixed there. Each step moves the joints by ``step`` along
    ``w = sign(f1) (k2, -m) / |(k2, -m)|`` (DESIGN sect. 1, the motion that keeps the
    contact), then puts the phalanx back on the fixed point (or tangent to the fixed circle)
    by solving for theta2 in the ground frame, and recomputes k2 from the geometry. The slide
    stops when f1 changes sign, theta2 leaves the joint range, k2 reaches l2, f2 <= 0, the
    spring degenerates, or f1 = 0 becomes reachable inside the friction cone (some
    |mu| <= mu_s gives f1 = 0). Forces come from the closed form written in core_fixtures.

    Returns:
        (outcome names, final k2, final theta2, |delta theta1|, largest projection correction)
    """
    l1, l2, mu_s = finger.l1, finger.l2, finger.friction
    lo, hi = finger.theta2_min, finger.theta2_max
    k2 = np.array(k2, dtype=float)
    th = np.array(theta2, dtype=float)
    n = k2.size
    t1 = np.zeros(n)
    u2 = np.stack([np.cos(th), np.sin(th)], -1)
    n2 = np.stack([-np.sin(th), np.cos(th)], -1)
    fixed = np.stack([np.full(n, l1), np.zeros(n)], -1) + k2[:, None] * u2 + radius * n2

    def held(kk, tt):
        if mu_s == 0:
            return np.zeros(kk.shape, bool)
        plus, _ = closed_form(finger, 1.0, kk, tt, mu=mu_s)
        minus, _ = closed_form(finger, 1.0, kk, tt, mu=-mu_s)
        return plus * minus <= 0

    def spring_degenerate(tt):
        t2 = -finger.spring.stiffness * (tt - finger.spring.rest_angle)
        return finger.actuator.torque * (1 + finger.R(tt)) - t2 <= 0

    f1, f2 = closed_form(finger, 1.0, k2, th)
    sign0 = np.sign(f1)
    out = np.full(n, '', dtype=object)
    out[f2 <= 0] = Outcome.DISTAL_CONTACT_LOST.value
    out[(out == '') & spring_degenerate(th)] = Outcome.DEGENERATE.value
    out[(out == '') & held(k2, th)] = Outcome.STABLE_FRICTION.value
    out[(out == '') & (sign0 == 0)] = Outcome.STABLE_EQUILIBRIUM.value
    travel = np.zeros(n)
    worst = 0.0
    active = out == ''
    for _ in range(max_steps):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        kk, tt = k2[idx], th[idx]
        m = kk + l1 * np.cos(tt)
        w = np.stack([kk, -m], -1)
        w *= (sign0[idx] * step / np.linalg.norm(w, axis=1))[:, None]
        nt1 = t1[idx] + w[:, 0]
        rel = fixed[idx] - l1 * np.stack([np.cos(nt1), np.sin(nt1)], -1)
        dist = np.linalg.norm(rel, axis=1)
        angle = np.arctan2(rel[:, 1], rel[:, 0])
        if radius:
            angle = angle - np.arcsin(np.clip(radius / dist, -1.0, 1.0))
            nk = np.sqrt(np.maximum(dist ** 2 - radius ** 2, 0.0))
        else:
            nk = dist
        nt2 = (angle - nt1 + math.pi) % (2 * math.pi) - math.pi
        worst = max(worst, float(np.abs((nt2 - tt - w[:, 1] + math.pi) % (2 * math.pi)
                                        - math.pi).max()))
        moved = nt2 - tt
        f1, f2 = closed_form(finger, 1.0, np.maximum(nk, 1e-300), nt2)
        res = np.full(idx.size, '', dtype=object)
        ejection = np.where(moved > 0, Outcome.EJECTION_CLOSING.value,
                            Outcome.EJECTION_OPENING.value)
        for hit, name in (((nt2 <= lo) | (nt2 >= hi) | (np.abs(moved) > 1.0),
                           Outcome.STABLE_JOINT_LIMIT.value),
                          (nk <= 0, Outcome.STABLE_TWO_CONTACT.value),
                          (f2 <= 0, Outcome.DISTAL_CONTACT_LOST.value),
                          (spring_degenerate(nt2), Outcome.DEGENERATE.value),
                          (held(nk, nt2), Outcome.STABLE_FRICTION.value),
                          (np.sign(f1) != sign0[idx], Outcome.STABLE_EQUILIBRIUM.value),
                          (nk >= l2, ejection)):
            sel = hit & (res == '')
            res[sel] = name if isinstance(name, str) else name[sel]
        travel[idx] += np.abs(w[:, 0])
        t1[idx], k2[idx], th[idx] = nt1, nk, nt2
        done = res != ''
        out[idx[done]] = res[done]
        active[idx[done]] = False
    assert not active.any(), 'some slides did not end'
    return out, k2, th, travel, worst


def _cases():
    set1, set2 = load_finger('set1'), load_finger('set2')
    soft, example = load_finger('soft_gripper'), load_finger('example_finger')
    wide1 = set1.with_joint_limits(-math.pi / 2, math.pi / 2)
    return {
        'set1': (set1, 0.0),
        'set2': (set2, 0.0),
        'soft_gripper': (soft, 0.0),
        'example_finger': (example, 0.0),
        'example_finger_less_friction': (modified(example, friction=0.05), 0.0),
        'set1_wide': (wide1, 0.0),
        'set2_wide': (set2.with_joint_limits(-math.pi / 2, 3 * math.pi / 4), 0.0),
        'set2_spring_friction': (modified(set2, spring={'stiffness': 0.1, 'rest_angle': 0.0},
                                          friction=0.05), 0.0),
        'set1_spring_friction_wide': (modified(wide1, spring={'stiffness': 0.2,
                                                              'rest_angle': -0.3},
                                               friction=0.1), 0.0),
        'set1_degenerate_spring': (modified(set1, spring={'stiffness': 2.0, 'rest_angle': 1.2}),
                                   0.0),
        'example_finger_circle': (example, 0.02),
        'set2_circle': (set2, 0.2),
        'set1_wide_circle': (wide1, 0.3),
        'soft_gripper_circle': (soft, 0.5),
    }


def _cell(finger, k2, th):
    j = min(int(k2 / finger.l2 * GRID), GRID - 1)
    i = min(int((th - finger.theta2_min) / (finger.theta2_max - finger.theta2_min) * GRID),
            GRID - 1)
    return i, j


@pytest.mark.parametrize('case', list(_cases()))
def test_classifier_agrees_with_time_stepping(case):
    """predict() and the plane agree with the integration, up to one grid step of a frontier."""
    finger, radius = _cases()[case]
    shape = ContactShape.circle(radius) if radius else ContactShape.point()
    rng = np.random.default_rng(zlib.crc32(case.encode()))
    k2 = rng.uniform(0.02, 0.99, STATES) * finger.l2
    th = rng.uniform(finger.theta2_min, finger.theta2_max, STATES)
    brute, fk2, fth, travel, worst = _brute_force(finger, k2, th, radius)
    assert worst < 1e-4        # the joint velocity (k2, -m) does keep the contact
    plane = GraspPlane.compute(finger, shape, k2_steps=GRID, theta2_steps=GRID)
    dk = finger.l2 / GRID
    dth = (finger.theta2_max - finger.theta2_min) / GRID
    exact_ok = plane_ok = 0
    for s in range(STATES):
        want = Outcome(brute[s])
        p = predict(finger, shape, k2[s], th[s])
        if p.outcome is want:
            exact_ok += 1
            if p.travel > 0:
                assert p.travel == pytest.approx(travel[s], abs=5 * STEP)
                assert p.final_k2 == pytest.approx(fk2[s], abs=2e-3 * finger.l2)
                assert p.final_theta2 == pytest.approx(fth[s], abs=5e-3)
            else:
                assert travel[s] == 0
        else:
            # Only near a frontier: within one grid step, a state is predicted like the slide,
            # and a state slides to what predict() said.
            nk = np.clip(k2[s] + dk * np.repeat([-1, 0, 1], 3), 1e-3 * finger.l2, finger.l2)
            nt = np.clip(th[s] + dth * np.tile([-1, 0, 1], 3), finger.theta2_min,
                         finger.theta2_max)
            near = [predict(finger, shape, a, b).outcome for a, b in zip(nk, nt, strict=True)]
            assert want in near, (case, k2[s] / finger.l2, th[s], want, p.outcome)
            assert p.outcome.value in _brute_force(finger, nk, nt, radius)[0], (
                case, k2[s] / finger.l2, th[s], want, p.outcome)
        looked = plane.lookup(k2[s], th[s])
        if looked is want:
            plane_ok += 1
        else:
            i, j = _cell(finger, k2[s], th[s])
            block = plane.outcome[max(i - 1, 0):i + 2, max(j - 1, 0):j + 2]
            assert want.code in block or np.any(block != looked.code), (
                case, k2[s] / finger.l2, th[s], want, looked)
    print(f'{case}: predict {exact_ok / STATES:.1%}, plane {plane_ok / STATES:.1%}')
    assert exact_ok >= 0.97 * STATES
    assert plane_ok >= 0.95 * STATES
    # The integration visits the interesting outcomes of each case, not only rest states.
    assert np.mean(travel > 0) > 0.05


def test_cases_cover_every_sliding_outcome():
    """Together the cases reach every outcome a distal-only slide can have."""
    seen = set()
    for finger, radius in _cases().values():
        rng = np.random.default_rng(1)
        k2 = rng.uniform(0.02, 0.99, 100) * finger.l2
        th = rng.uniform(finger.theta2_min, finger.theta2_max, 100)
        seen.update(_brute_force(finger, k2, th, radius, step=2e-3)[0])
    planar_only = {Outcome.STABLE_TRANSMISSION_STOP.value, Outcome.STABLE_INPUT_LIMIT.value}
    assert seen >= {o.value for o in Outcome} - {Outcome.STABLE_TWO_CONTACT.value} - planar_only
