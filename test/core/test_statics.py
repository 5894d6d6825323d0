"""Tests of contact forces, transmission factor, equilibrium locus, spring and friction."""

import math

from core_fixtures import closed_form, load_finger, locus, model_mapping, modified
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.statics import (
    contact_forces,
    degeneracy_angles,
    distal_force_numerator,
    distal_loss_angles,
    equilibrium_locus,
    joint_torques,
    proximal_force_numerator,
)
from grasp_state_monitor.core.model.transmission import LinkageTransmission
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
import pytest

DEG = math.pi / 180


def _table_finger() -> Finger:
    th = np.linspace(-0.2, 1.8, 9)
    return Finger.from_mapping({
        'l1': 0.05, 'l2': 0.03,
        'transmission': {'type': 'table', 'theta2_samples': th.tolist(),
                         'R_samples': (-0.3 - 0.1 * np.sin(2 * th)).tolist()},
        'spring': {'stiffness': 0.01, 'rest_angle': 0.1},
        'friction': 0.6, 'theta2_min': 0.0, 'theta2_max': 1.5,
        'actuator': {'torque': 0.2, 'torque_min': 0.1, 'torque_max': 0.4},
    })


def _fingers_with_spring_and_friction() -> dict[str, Finger]:
    linkage = modified(load_finger('set1'), spring={'stiffness': 0.3, 'rest_angle': -0.2},
                       friction=0.5)
    tendon = modified(load_finger('soft_gripper'), spring={'stiffness': 0.2, 'rest_angle': 0.3},
                      friction=1.2)
    return {'linkage': linkage, 'tendon': tendon, 'table': _table_finger(),
            'example': load_finger('example_finger')}


@pytest.mark.parametrize('kind', ['linkage', 'tendon', 'table', 'example'])
def test_closed_form_equals_matrix_form(kind):
    """The closed forms equal f = J^-T T^-T t (paper eq. 1-2), solved with numpy.linalg."""
    finger = _fingers_with_spring_and_friction()[kind]
    rng = np.random.default_rng(11)
    count = 300
    k1 = rng.uniform(0.05, 1.0, count) * finger.l1
    k2 = rng.uniform(0.02, 1.0, count) * finger.l2
    th = rng.uniform(finger.theta2_min, finger.theta2_max, count)
    mu = rng.uniform(-finger.friction, finger.friction, count)
    ta = rng.uniform(finger.actuator.torque_min, finger.actuator.torque_max, count)
    assert finger.spring.stiffness > 0 and finger.friction > 0
    for i in range(count):
        r = float(finger.R(th[i]))
        t2 = -finger.spring.stiffness * (th[i] - finger.spring.rest_angle)
        jac = np.array([[k1[i], 0.0],
                        [k2[i] + finger.l1 * (math.cos(th[i]) + mu[i] * math.sin(th[i])), k2[i]]])
        trans = np.array([[1.0, r], [0.0, 1.0]])
        t = np.array([ta[i], t2])
        tau = np.linalg.solve(trans.T, t)
        f = np.linalg.solve(jac.T, tau)
        f1, f2 = contact_forces(finger, k1[i], k2[i], th[i], mu=mu[i], torque=ta[i])
        scale = np.abs(f).max()
        assert float(f1) == pytest.approx(f[0], rel=1e-9, abs=1e-9 * scale)
        assert float(f2) == pytest.approx(f[1], rel=1e-9, abs=1e-9 * scale)
        tau_a, tau_2 = joint_torques(finger, th[i], torque=ta[i])
        assert float(tau_a) == pytest.approx(tau[0], rel=1e-12)
        assert float(tau_2) == pytest.approx(tau[1], rel=1e-9, abs=1e-12)
        g = proximal_force_numerator(finger, k2[i], th[i], mu=mu[i], torque=ta[i])
        assert float(g) == pytest.approx(k1[i] * k2[i] * f[0], rel=1e-9, abs=1e-9 * scale)
    # Vectorised call, and the equilibrium locus is where the matrix-form f1 vanishes.
    f1, f2 = contact_forces(finger, k1, k2, th, mu=mu)
    c1, c2 = closed_form(finger, k1, k2, th, mu=mu)
    np.testing.assert_allclose(f1, c1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f2, c2, rtol=1e-9, atol=1e-12)
    e = equilibrium_locus(finger, th, mu=mu)
    on = np.isfinite(e) & (e > 1e-3 * finger.l2)
    assert on.sum() > count // 3
    for i in np.flatnonzero(on):
        r = float(finger.R(th[i]))
        t2 = -finger.spring.stiffness * (th[i] - finger.spring.rest_angle)
        jac = np.array([[k1[i], 0.0],
                        [e[i] + finger.l1 * (math.cos(th[i]) + mu[i] * math.sin(th[i])), e[i]]])
        tau = np.linalg.solve(np.array([[1.0, r], [0.0, 1.0]]).T, [finger.actuator.torque, t2])
        f = np.linalg.solve(jac.T, tau)
        assert abs(f[0]) <= 1e-9 * abs(f[1])


def test_reduced_forms_eq_6_to_10():
    """Without spring the locus is eq. 6, eq. 7 (linkage, h) and eq. 8 (tendon); f is eq. 10."""
    set1, soft = load_finger('set1'), load_finger('soft_gripper')
    th = np.linspace(0.0, math.pi / 2, 50)
    for mu in (0.0, 0.4, -0.4):
        r = set1.R(th)
        np.testing.assert_allclose(equilibrium_locus(set1, th, mu=mu),
                                   -r / (1 + r) * set1.l1 * (np.cos(th) + mu * np.sin(th)),
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(equilibrium_locus(set1, th, mu=mu),
                                   set1.h(th) * (np.cos(th) + mu * np.sin(th)), rtol=1e-12,
                                   atol=1e-15)
        r1, r2 = 1.0, 1.0 / 3.0
        np.testing.assert_allclose(equilibrium_locus(soft, th, mu=mu),
                                   r2 / (r1 - r2) * soft.l1 * (np.cos(th) + mu * np.sin(th)),
                                   rtol=1e-12, atol=1e-15)
    k1, k2 = 0.4, 0.3
    r = set1.R(th)
    f1, f2 = contact_forces(set1, k1, k2, th, torque=1.7)
    np.testing.assert_allclose(f1, (k2 * (1 + r) + r * set1.l1 * np.cos(th)) / (k1 * k2) * 1.7)
    np.testing.assert_allclose(f2, -r / k2 * 1.7)


def _independent_h(l1, a, b, c, psi, theta2):
    """Return h from the linkage geometry of DESIGN sect. 1, built here from scratch."""
    p2 = np.array([l1 + c * math.cos(theta2 - psi), c * math.sin(theta2 - psi)])
    s = np.linalg.norm(p2)
    u = p2 / s
    x = (a * a - b * b + s * s) / (2 * s)
    y = math.sqrt(a * a - x * x)
    p1 = x * u + y * np.array([u[1], -u[0]])   # O->P2 rotated by -90 degrees
    assert np.linalg.norm(p1) == pytest.approx(a)
    assert np.linalg.norm(p2 - p1) == pytest.approx(b)
    t = -p1[1] / (p2[1] - p1[1])          # (P1 P2) meets the line (O O1), y = 0
    return p1[0] + t * (p2[0] - p1[0]) - l1


@pytest.mark.parametrize('name', ['set1', 'set2'])
def test_linkage_r_matches_geometry(name):
    """R = -h / (h + l1) (paper eq. 3) with h from an independent construction of the loop."""
    t = model_mapping(name)['transmission']
    finger = load_finger(name)
    for th in np.linspace(-0.6, 2.6, 33):
        h = _independent_h(finger.l1, t['a'], t['b'], t['c'], t['psi'], th)
        assert float(finger.h(th)) == pytest.approx(h, rel=1e-9, abs=1e-12)
        assert float(finger.R(th)) == pytest.approx(-h / (h + finger.l1), rel=1e-9, abs=1e-12)
    p1, p2, y0 = LinkageTransmission(finger.l1, t['a'], t['b'], t['c'], t['psi']).joints(0.3)
    assert np.linalg.norm(p1) == pytest.approx(t['a'])
    assert np.linalg.norm(p2 - p1) == pytest.approx(t['b'])
    assert float(y0) > 0


def test_set1_numbers_of_the_paper():
    """Set 1: h(0), R(0), e(0)/l2 and the hyperextension/hyperflexion limits (Fig. 5)."""
    set1 = load_finger('set1')
    assert float(set1.h(0.0)) == pytest.approx(0.4007, abs=5e-5)
    assert float(set1.R(0.0)) == pytest.approx(-0.2861, abs=5e-5)
    assert float(equilibrium_locus(set1, 0.0)) / set1.l2 == pytest.approx(0.601, abs=5e-4)
    assert float(load_finger('set2').R(0.0)) == pytest.approx(-0.4873, abs=5e-5)
    roots = distal_loss_angles(set1)
    assert roots.shape == (2,)
    np.testing.assert_allclose(roots / DEG, [-41.8, 160.5], atol=0.05)
    np.testing.assert_allclose(roots / DEG, [-45.0, 160.0], atol=4.0)   # "approx." in the paper
    th = np.linspace(-math.pi, math.pi, 7201)
    _, f2 = contact_forces(set1, 0.5, 0.3, th)
    _, c2 = closed_form(set1, 0.5, 0.3, th)
    np.testing.assert_allclose(f2, c2, rtol=1e-12)
    inside = (th > roots[0] + 1e-6) & (th < roots[1] - 1e-6)
    outside = (th < roots[0] - 1e-6) | (th > roots[1] + 1e-6)
    assert np.all(f2[inside] > 0) and np.all(f2[outside] < 0)
    assert np.all((th[outside] < -41.7 * DEG) | (th[outside] > 160.4 * DEG))


def test_set2_equilibrium_leaves_the_phalanx():
    """Set 2: e(theta2) > l2 somewhere in the joint range (the Fig. 10 case)."""
    set2 = load_finger('set2')
    th = np.linspace(set2.theta2_min, set2.theta2_max, 721)
    e = equilibrium_locus(set2, th)
    np.testing.assert_allclose(e, locus(set2, th), rtol=1e-12, atol=1e-15)
    assert e.max() > 1.4 * set2.l2
    assert e[0] > set2.l2 and e[-1] < 1e-12
    e1 = equilibrium_locus(load_finger('set1'), th)
    assert e1.max() < load_finger('set1').l2


def test_soft_gripper_distal_force_always_positive():
    """Tendon finger: f2 > 0 for every theta2 in [-pi, pi] (paper sect. 3.1)."""
    soft = load_finger('soft_gripper')
    th = np.linspace(-math.pi, math.pi, 4001)
    assert distal_loss_angles(soft).size == 0
    assert np.all(distal_force_numerator(soft, th) > 0)
    k2 = np.linspace(0.01, 1.0, 50)[:, None] * soft.l2
    _, f2 = contact_forces(soft, 0.5, k2, th[None, :])
    assert np.all(f2 > 0)


def _random_transmissions(rng):
    """Random R(theta2) over (-pi/2, pi/2): smooth tables, tendons and assembling linkages."""
    lim = (-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3)
    base = {'l1': 1.0, 'l2': 0.7, 'theta2_min': lim[0], 'theta2_max': lim[1]}
    fingers = []
    grid = np.linspace(-math.pi / 2, math.pi / 2, 25)
    for i in range(25):
        coeff = rng.normal(size=4)
        offset = rng.uniform(-1.5, 0.6)
        r = offset + 0.3 * (coeff[0] * np.sin(grid) + coeff[1] * np.cos(2 * grid)
                            + coeff[2] * np.sin(3 * grid) + coeff[3] * grid ** 2)
        if i == 0:
            r = np.zeros_like(grid)   # the only R the proof leaves: f2 = 0 everywhere
        fingers.append(Finger.from_mapping(dict(base, transmission={
            'type': 'table', 'theta2_samples': grid.tolist(), 'R_samples': r.tolist()})))
    for _ in range(15):
        r1, r2 = (float(x) for x in rng.uniform(0.1, 2.0, 2))
        fingers.append(Finger.from_mapping(dict(base, transmission={
            'type': 'tendon', 'r1': r1, 'r2': r2})))
    linkages, attempts = 0, 0
    while linkages < 15 and attempts < 5000:
        attempts += 1
        t = {'type': 'linkage', 'a': float(rng.uniform(0.3, 2.0)),
             'b': float(rng.uniform(0.3, 2.0)), 'c': float(rng.uniform(0.1, 0.8)),
             'psi': float(rng.uniform(-math.pi, math.pi))}
        try:
            fingers.append(Finger.from_mapping(dict(base, transmission=t)))
        except ValueError:
            continue
        linkages += 1
    assert linkages == 15
    return fingers


def test_no_design_has_a_fully_positive_workspace():
    """Paper sect. 3.2: for every theta2 in (-pi/2, pi/2) some k2 in (0, l2] has f1 or f2 <= 0."""
    rng = np.random.default_rng(7)
    th = np.linspace(-math.pi / 2 + 0.01, math.pi / 2 - 0.01, 157)
    for finger in _random_transmissions(rng):
        assert finger.spring.stiffness == 0 and finger.friction == 0
        k2 = np.concatenate([[1e-9, 1e-6, 1e-3], np.linspace(0.01, 1.0, 100)]) * finger.l2
        f1, f2 = contact_forces(finger, 0.5 * finger.l1, k2[:, None], th[None, :])
        worst = np.minimum(f1, f2).min(axis=0)
        assert np.all(worst <= 0), finger.transmission
        # The proof's limit k2 -> 0: f1 ~ R l1 cos(theta2) Ta / (k1 k2) unless R >= 0, f2 <= 0.
        r = finger.R(th)
        tiny = np.minimum(f1[0], f2[0])
        assert np.all(tiny[r != 0] < 0)
        assert np.all(f2[:, r >= 0] <= 0) and np.all(f1[0, r < 0] < 0)


@pytest.mark.parametrize('name', ['set1', 'set2', 'soft_gripper'])
def test_spring_opposing_flexion_moves_locus_to_base(name):
    """Sect. 4.2.1: a spring with rest angle <= theta2_min lowers e on 0 < theta2 < pi/2."""
    finger = load_finger(name)
    th = np.linspace(0.01, math.pi / 2 - 0.01, 300)
    e0 = equilibrium_locus(finger, th)
    for stiffness, rest in ((0.05, 0.0), (0.2, 0.0), (0.2, -0.5), (0.5, -1.0)):
        sprung = finger.with_spring(stiffness=stiffness, rest_angle=rest)
        assert degeneracy_angles(sprung).size == 0
        e = equilibrium_locus(sprung, th)
        assert np.all(e < e0)
        np.testing.assert_allclose(e, locus(sprung, th), rtol=1e-12, atol=1e-15)


def test_spring_shrinks_closing_ejection_of_set2():
    """The stabilising effect: the closing-ejection region of set 2 shrinks with the spring."""
    set2 = load_finger('set2')
    shares = []
    for stiffness in (0.0, 0.05, 0.1):
        plane = GraspPlane.compute(set2.with_spring(stiffness=stiffness, rest_angle=0.0),
                                   k2_steps=100, theta2_steps=100)
        shares.append(plane.fractions()['EJECTION_CLOSING'])
    assert shares[0] > shares[1] > shares[2] > 0


def test_too_stiff_spring_degenerates():
    """Eq. 15: a stiff spring with its rest angle inside the range gives T2 / Ta = 1 + R."""
    set1 = load_finger('set1')
    stiff = modified(set1, spring={'stiffness': 2.0, 'rest_angle': 1.2})
    angles = degeneracy_angles(stiff)
    assert angles.size == 1
    a = float(angles[0])
    assert stiff.theta2_min < a < 1.2
    ta = stiff.actuator.torque
    assert float(stiff.spring.torque(a)) / ta == pytest.approx(1 + float(stiff.R(a)), abs=1e-6)
    assert -2.0 * (a - 1.2) / ta == pytest.approx(1 + float(stiff.R(a)), abs=1e-6)
    e = equilibrium_locus(stiff, [a - 1e-4, a + 1e-4])
    assert abs(e[0]) > 100 * stiff.l2 and abs(e[1]) > 100 * stiff.l2 and e[0] * e[1] < 0
    # Moderate stiffness with the same rest angle: no degeneracy in the joint range.
    assert degeneracy_angles(stiff.with_spring(stiffness=0.3)).size == 0
    # With another torque the angle moves, still satisfying eq. 15.
    b = degeneracy_angles(stiff, torque=1.5)
    assert b.size == 1 and b[0] < a
    ratio = float(stiff.spring.torque(b[0])) / 1.5
    assert ratio == pytest.approx(1 + float(stiff.R(b[0])), abs=1e-6)


def test_friction_band_widens_and_contains_frictionless_curve():
    """Sect. 4.2.2: the band between mu = +-mu_s widens with mu_s and holds the mu = 0 curve."""
    base = load_finger('set1')
    previous = None
    for mu_s in (0.1, 0.3, 0.6, 1.0, 2.0):
        finger = modified(base, friction=mu_s)
        plane = GraspPlane.compute(finger, ContactShape.point(), k2_steps=20, theta2_steps=20)
        th = plane.curve_theta2
        ep = equilibrium_locus(finger, th, mu=mu_s) / finger.l2
        em = equilibrium_locus(finger, th, mu=-mu_s) / finger.l2
        e0 = equilibrium_locus(finger, th) / finger.l2
        np.testing.assert_allclose(plane.band_low, np.minimum(ep, em), rtol=1e-12)
        np.testing.assert_allclose(plane.band_high, np.maximum(ep, em), rtol=1e-12)
        np.testing.assert_allclose(plane.equilibrium, e0, rtol=1e-12, atol=1e-15)
        assert np.all(plane.band_low <= plane.equilibrium + 1e-12)
        assert np.all(plane.equilibrium <= plane.band_high + 1e-12)
        width = plane.band_high - plane.band_low
        assert np.all(width[th > 0.01] > 0)
        if previous is not None:
            assert np.all(plane.band_low <= previous[0] + 1e-12)
            assert np.all(plane.band_high >= previous[1] - 1e-12)
            assert np.all(width[th > 0.01] > previous[2][th > 0.01])
        previous = (plane.band_low, plane.band_high, width)
        # States inside the band are held there by friction (the plane's stable zone).
        low = np.interp(plane.theta2, th, plane.band_low)[:, None]
        high = np.interp(plane.theta2, th, plane.band_high)[:, None]
        u = plane.k2_over_l2[None, :]
        inside = (u > low + 0.02) & (u < high - 0.02)
        assert inside.any()
        assert np.all(plane.outcome[inside] == Outcome.STABLE_FRICTION.code)
