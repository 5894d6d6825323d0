"""General planar finger: reduction to the paper's finger, virtual work, statics, validation."""

import copy
import math

from core_fixtures import load_finger, modified, offset_crank, robotiq, robotiq_model
from grasp_state_monitor.core.model.planar import (
    as_planar,
    CoaxialTransmission,
    ContactSurface,
    CrankTransmission,
    GradientTableTransmission,
    JointMap,
    JointSpring,
    LIMIT_TOLERANCE,
    PlanarFinger,
)
from grasp_state_monitor.core.model.statics import contact_forces, equilibrium_locus
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.errors import FingerConfigError
import numpy as np
import pytest

#: Coaxial reduction: the general formulas and the paper's agree to rounding (relative).
REDUCTION_RTOL = 1e-12


def grid(finger: PlanarFinger, n: int = 25, reachable: bool = True):
    t1, t2 = np.meshgrid(np.linspace(finger.theta1_min, finger.theta1_max, n),
                         np.linspace(finger.theta2_min, finger.theta2_max, n), indexing='ij')
    if reachable:
        keep = finger.reachable(t1, t2)
        return t1[keep], t2[keep]
    return t1.ravel(), t2.ravel()


def central_differences(f, t1, t2, h: float = 1e-6):
    """Return ``(df/d theta1, df/d theta2)`` of ``f(theta1, theta2)`` by central differences."""
    return ((f(t1 + h, t2) - f(t1 - h, t2)) / (2 * h),
            (f(t1, t2 + h) - f(t1, t2 - h)) / (2 * h))


# -- (1) a coaxial crank is the paper's finger ----------------------------------------------

PAPER_FINGERS = {
    'set1': lambda: load_finger('set1'),
    'set2': lambda: load_finger('set2'),
    'set1_spring_friction': lambda: modified(
        load_finger('set1'), spring={'stiffness': 0.3, 'rest_angle': -0.2}, friction=0.5),
    'soft_gripper': lambda: load_finger('soft_gripper'),
    'example_finger': lambda: load_finger('example_finger'),
}


@pytest.mark.parametrize('name', list(PAPER_FINGERS))
def test_coaxial_crank_has_the_papers_transmission_factor(name):
    finger = PAPER_FINGERS[name]()
    planar = PlanarFinger.from_finger(finger)
    th2 = np.linspace(finger.theta2_min, finger.theta2_max, 401)
    for th1 in (0.0, 0.3, 1.2):
        ga1, ga2 = planar.gradient(th1, th2)
        np.testing.assert_allclose(ga1, 1.0, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ga2, -finger.R(th2), rtol=REDUCTION_RTOL, atol=1e-14)
        np.testing.assert_allclose(planar.transmission_factor(th1, th2), finger.R(th2),
                                   rtol=REDUCTION_RTOL, atol=1e-14)


@pytest.mark.parametrize('name', list(PAPER_FINGERS))
def test_coaxial_crank_has_the_papers_contact_forces_and_locus(name):
    finger = PAPER_FINGERS[name]()
    planar = PlanarFinger.from_finger(finger)
    k1, k2, th2, mu = np.meshgrid(np.linspace(0.1, 1.0, 6) * finger.l1,
                                  np.linspace(0.05, 1.0, 9) * finger.l2,
                                  np.linspace(finger.theta2_min, finger.theta2_max, 31),
                                  [-finger.friction, 0.0, finger.friction], indexing='ij')
    for th1, ta in ((0.0, None), (0.7, 0.6 * finger.actuator.torque)):
        f1, f2 = planar.contact_forces(k1, k2, th1, th2, mu, ta)
        g1, g2 = contact_forces(finger, k1, k2, th2, mu, ta)
        scale = np.max(np.abs(g1)) + np.max(np.abs(g2))
        np.testing.assert_allclose(f1, g1, rtol=REDUCTION_RTOL, atol=REDUCTION_RTOL * scale)
        np.testing.assert_allclose(f2, g2, rtol=REDUCTION_RTOL, atol=REDUCTION_RTOL * scale)
        e = planar.equilibrium_locus(th1, th2[0, 0], mu[0, 0], ta)
        e_paper = equilibrium_locus(finger, th2[0, 0], mu[0, 0], ta)
        finite = np.isfinite(e_paper)
        assert np.array_equal(finite, np.isfinite(e))
        np.testing.assert_allclose(e[finite], e_paper[finite], rtol=REDUCTION_RTOL,
                                   atol=REDUCTION_RTOL * finger.l1)


@pytest.mark.parametrize('name', list(PAPER_FINGERS))
def test_the_papers_finger_is_a_planar_finger_of_its_own_exact_transmission(name):
    """Hold the paper's finger to its own R: no table in between.

    The coaxial transmission's ga2 is the paper's -R, bit for bit, whatever theta1, and the
    finger has no theta1 limit and no proximal spring.
    """
    finger = PAPER_FINGERS[name]()
    planar = as_planar(finger)
    assert as_planar(finger) is planar and as_planar(planar) is planar
    tr = planar.transmission
    assert isinstance(tr, CoaxialTransmission) and tr.factor is finger.transmission
    assert planar.theta1_free and planar.distal_spring is finger.spring
    th2 = np.linspace(finger.theta2_min, finger.theta2_max, 101)
    for th1 in (-3.0, 0.0, 0.4, 7.0):
        ga1, ga2 = planar.gradient(th1, th2)
        assert np.array_equal(ga1, np.ones_like(th2))
        assert np.array_equal(ga2, -finger.R(th2))
        assert [tr.gradient_at(th1, float(t))[1] for t in th2] == (-finger.R(th2)).tolist()


def test_a_crank_on_the_proximal_axis_is_the_papers_linkage_to_rounding():
    """The paper's four-bar as a crank pivoting at O: the same R (paper eq. 3) to 1e-12."""
    finger = load_finger('set1')
    tr = finger.transmission
    crank = PlanarFinger(finger.l1, finger.l2, CrankTransmission(
        finger.l1, 0.0, 0.0, tr.a, tr.b, tr.c, tr.psi, -1.0))
    th2 = np.linspace(finger.theta2_min, finger.theta2_max, 101)
    for th1 in (0.0, 0.3, 1.2):
        np.testing.assert_allclose(crank.transmission_factor(th1, th2), finger.R(th2),
                                   rtol=REDUCTION_RTOL, atol=1e-14)


# -- (2) virtual work: tau equals finite differences of the loop closure --------------------

FINGERS = {'offset_crank': offset_crank, 'robotiq_2f85': robotiq,
           'set2_coaxial': lambda: PlanarFinger.from_finger(load_finger('set2'), 0.0,
                                                            math.pi / 2)}


@pytest.mark.parametrize('name', list(FINGERS))
def test_gradient_equals_central_differences_of_the_loop_closure(name):
    finger = FINGERS[name]()
    t1, t2 = grid(finger)
    assert t1.size > 50
    ga1, ga2 = finger.gradient(t1, t2)
    fd1, fd2 = central_differences(finger.theta_a, t1, t2)
    np.testing.assert_allclose(ga1, fd1, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(ga2, fd2, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize('name', list(FINGERS))
def test_joint_torques_do_the_actuators_virtual_work(name):
    """Without springs, tau . d theta = Ta d theta_a for small joint displacements."""
    finger = FINGERS[name]()
    t1, t2 = grid(finger, 11)
    rng = np.random.default_rng(3)
    d1, d2 = rng.normal(size=(2, t1.size)) * 1e-6
    ta = 0.8
    tau1, tau2 = finger.joint_torques(t1, t2, ta)
    tau1 = tau1 - finger.proximal_spring.torque(t1)
    tau2 = tau2 - finger.distal_spring.torque(t2)
    work = ta * (finger.theta_a(t1 + d1, t2 + d2) - finger.theta_a(t1 - d1, t2 - d2)) / 2
    np.testing.assert_allclose(tau1 * d1 + tau2 * d2, work, rtol=1e-6, atol=1e-15)


@pytest.mark.parametrize('name', ['offset_crank', 'robotiq_2f85'])
def test_coupler_angle_gradient_equals_central_differences(name):
    finger = FINGERS[name]()
    tr = finger.transmission
    t1, t2 = grid(finger)
    g1, g2 = tr.coupler_angle_gradient(t1, t2)
    fd1, fd2 = central_differences(tr.coupler_angle, t1, t2)
    np.testing.assert_allclose(g1, fd1, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(g2, fd2, rtol=1e-7, atol=1e-8)


# -- (3) closed forms equal J^-T T^-T t ------------------------------------------------------


@pytest.mark.parametrize('name', list(FINGERS))
def test_closed_forms_equal_the_matrix_form(name):
    finger = FINGERS[name]()
    t1, t2 = grid(finger, 9)
    rng = np.random.default_rng(5)
    for th1, th2 in zip(t1, t2, strict=True):
        k1, k2 = rng.uniform(0.005, 0.04), rng.uniform(0.005, finger.l2)
        mu, mu1, ta = rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5), rng.uniform(0.1, 2)
        ga1, ga2 = (float(g) for g in finger.gradient(th1, th2))
        # T^-T t with t = [Ta, T1, T2]: tau = [[ga1, 1, 0], [ga2, 0, 1]] t (generalised eq. 9).
        t = np.array([ta, float(finger.proximal_spring.torque(th1)),
                      float(finger.distal_spring.torque(th2))])
        tau = np.array([[ga1, 1.0, 0.0], [ga2, 0.0, 1.0]]) @ t
        j11, j21, j22 = (float(v) for v in finger.jacobian(k1, k2, th2, mu, mu1))
        f = np.linalg.solve(np.array([[j11, 0.0], [j21, j22]]).T, tau)
        got = finger.contact_forces(k1, k2, th1, th2, mu, ta, mu1)
        np.testing.assert_allclose([float(v) for v in got], f, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize('name', list(FINGERS))
def test_jacobian_is_the_virtual_work_of_forces_on_the_offset_surfaces(name):
    """Row i of J is (n_i + mu_i u_i) . d p_i / d theta, p_i on the offset contact surface."""
    finger = FINGERS[name]()
    t1, t2 = grid(finger, 7)
    h = 1e-7
    for th1, th2 in zip(t1, t2, strict=True):
        k1, k2, mu, mu1 = 0.012, 0.02, 0.4, -0.3
        j11, j21, j22 = (float(v) for v in finger.jacobian(k1, k2, th2, mu, mu1))
        rows = []
        for phalanx, k, m, s, angle in (
                (1, k1, mu1, finger.proximal_surface, th1),
                (2, k2, mu, finger.distal_surface, th1 + th2)):
            a = angle + s.angle
            direction = np.array([-math.sin(a), math.cos(a)]) + m * np.array(
                [math.cos(a), math.sin(a)])
            row = []
            for dt1, dt2 in ((h, 0.0), (0.0, h)):
                hi = np.array(finger.contact_point(phalanx, k, th1 + dt1, th2 + dt2))
                lo = np.array(finger.contact_point(phalanx, k, th1 - dt1, th2 - dt2))
                row.append(float(direction @ (hi - lo)) / (2 * h))
            rows.append(row)
        np.testing.assert_allclose(rows, [[j11, 0.0], [j21, j22]], rtol=1e-7, atol=1e-9)


def test_offset_enters_the_jacobian_through_friction_only():
    finger = offset_crank()
    plain = PlanarFinger(**{**finger.__dict__, 'distal_surface': ContactSurface(0.0, 0.7),
                            'proximal_surface': ContactSurface(0.0, 0.1)})
    np.testing.assert_allclose(finger.jacobian(0.01, 0.02, 0.3),
                               plain.jacobian(0.01, 0.02, 0.3), rtol=0, atol=0)
    j11, j21, j22 = finger.jacobian(0.01, 0.02, 0.3, mu=0.5, mu1=0.5)
    assert float(j22) == pytest.approx(0.02 - 0.5 * 0.0075)
    assert float(j11) == pytest.approx(0.01 - 0.5 * 0.006)
    assert float(j21) == pytest.approx(0.02 - 0.5 * 0.0075 + 0.05 * (
        math.cos(1.0) + 0.5 * math.sin(1.0)))


def test_equilibrium_locus_zeroes_the_proximal_force():
    finger = offset_crank()
    t1, t2 = grid(finger, 15)
    for mu in (-0.4, 0.0, 0.4):
        e = finger.equilibrium_locus(t1, t2, mu, 0.9)
        ok = np.isfinite(e) & (np.abs(e) > 1e-4)
        f1, _ = finger.contact_forces(0.01, e[ok], t1[ok], t2[ok], mu, 0.9)
        tau1, _ = finger.joint_torques(t1[ok], t2[ok], 0.9)
        np.testing.assert_allclose(f1, 0.0, atol=1e-9 * np.max(np.abs(tau1)) / 0.01)


# -- contact trajectories on offset surfaces -------------------------------------------------


@pytest.mark.parametrize('radius', [0.0, 0.01])
@pytest.mark.parametrize('name', ['offset_crank', 'robotiq_2f85'])
def test_trajectory_keeps_the_object_fixed(name, radius):
    """Along (dc, beta) with theta1 = phi - beta, the contact point (or circle centre) stays."""
    finger = FINGERS[name]()
    s = finger.distal_surface
    rng = np.random.default_rng(8)
    th1 = rng.uniform(finger.theta1_min, finger.theta1_max, 40)
    k2 = rng.uniform(0.01, finger.l2, 40)
    th2 = rng.uniform(finger.theta2_min, finger.theta2_max, 40)

    def centre(k, t1, t2):
        x, y = finger.contact_point(2, k, t1, t2)
        a = t1 + t2 + s.angle      # outward normal of the surface in the palm frame
        return np.stack([x - radius * np.sin(a), y + radius * np.cos(a)])

    dc, beta = finger.trajectory(k2, th2, radius)
    k_back, th_back = finger.trajectory_state(dc, beta, radius)
    np.testing.assert_allclose(k_back, k2, atol=1e-12)
    np.testing.assert_allclose(th_back, th2, atol=1e-12)
    start = centre(k2, th1, th2)
    for step in (-0.05, 0.03):
        k_new, th_new = finger.trajectory_state(dc, beta + step, radius)
        np.testing.assert_allclose(centre(k_new, th1 - step, th_new), start, atol=1e-12)


@pytest.mark.parametrize('radius', [0.0, 0.01])
@pytest.mark.parametrize('name', ['offset_crank', 'robotiq_2f85'])
def test_one_states_trajectory_is_the_arrays_bit_for_bit(name, radius):
    """point_trajectory (floats, for one live state) gives trajectory's values exactly."""
    finger = FINGERS[name]()
    rng = np.random.default_rng(9)
    k2 = rng.uniform(1e-4, finger.l2, 2000)
    th2 = rng.uniform(finger.theta2_min - 1.0, finger.theta2_max + 1.0, 2000)
    dc, beta = finger.trajectory(k2, th2, radius)
    states = zip(k2.tolist(), th2.tolist(), strict=True)
    one = [finger.point_trajectory(k, t, radius) for k, t in states]
    assert all(type(d) is float and type(b) is float for d, b in one)
    np.testing.assert_array_equal(np.array(one), np.column_stack([dc, beta]))


def test_coaxial_trajectories_are_the_papers():
    finger = load_finger('set2')
    planar = PlanarFinger.from_finger(finger)
    k2, th2 = np.meshgrid(np.linspace(0.05, 0.6, 5), np.linspace(0.0, 1.5, 5))
    family = planar.contact_family(0.1)
    assert family == ContactFamily(finger.l1, 0.1)
    np.testing.assert_array_equal(planar.trajectory(k2, th2, 0.1), family.to_param(k2, th2))


# -- (4) springs and preloads ----------------------------------------------------------------


def test_springs_at_both_joints_add_their_torques():
    finger = offset_crank()
    t1, t2 = grid(finger, 9)
    tau1, tau2 = finger.joint_torques(t1, t2, 0.0)
    np.testing.assert_allclose(tau1, -0.04 * (t1 - 2.0), rtol=1e-15)
    np.testing.assert_allclose(tau2, -0.02 * (t2 + 0.3), rtol=1e-15)
    ga1, ga2 = finger.gradient(t1, t2)
    full1, full2 = finger.joint_torques(t1, t2, 1.5)
    np.testing.assert_allclose(full1, 1.5 * ga1 + tau1, rtol=1e-14)
    np.testing.assert_allclose(full2, 1.5 * ga2 + tau2, rtol=1e-14)


def test_robotiq_proximal_spring_is_a_preload():
    """0.05 N m/rad towards 2.62 rad: 0.091 N m at theta1 = 0.8, 0.146 N m at -0.297."""
    finger = robotiq()
    tau1, tau2 = finger.joint_torques(np.array([0.8, 0.0, -0.296706]), 0.0, 0.0)
    np.testing.assert_allclose(tau1, [0.091, 0.131, 0.1458353], rtol=1e-6)
    np.testing.assert_array_equal(tau2, 0.0)
    assert JointSpring(0.05, 2.62).torque(2.62).item() == 0.0


# -- the 2F-85 file --------------------------------------------------------------------------


def test_robotiq_file_reads_and_round_trips():
    finger = robotiq()
    tr = finger.transmission
    assert isinstance(tr, CrankTransmission)
    assert finger.l1 == pytest.approx(0.0575, abs=5e-5)
    assert math.hypot(tr.pivot_x, tr.pivot_y) == pytest.approx(0.0184, abs=5e-5)
    assert (tr.a, tr.b, tr.c) == pytest.approx((0.0318, 0.0480, 0.0191), abs=5e-5)
    assert finger.input_map == JointMap(1.0, -1.00103483)
    assert PlanarFinger.from_mapping(finger.to_mapping()) == finger


def test_robotiq_transmission_depends_on_theta1():
    """b/a = 0.375, 0.409, 0.498 at theta1 = 0, 0.4, 0.8 and theta2 = 0 (issue 10)."""
    finger = robotiq()
    ga1, ga2 = finger.gradient(np.array([0.0, 0.4, 0.8]), 0.0)
    np.testing.assert_allclose(ga2 / ga1, [0.375, 0.409, 0.498], atol=5e-4)
    t1, t2 = grid(finger, 61)
    ga1, _ = finger.gradient(t1, t2)
    assert 1.3 < ga1.min() < ga1.max() < 1.75


def test_robotiq_stop_and_input_travel_bound_the_reachable_states():
    finger = robotiq()
    # qpos0: the coupler rests on its stop, the driver at the start of its travel.
    assert float(finger.stop_margin(0.0, 0.0)) == pytest.approx(0.0, abs=LIMIT_TOLERANCE)
    assert float(finger.input_margin(0.0, 0.0)) == pytest.approx(0.0, abs=LIMIT_TOLERANCE)
    assert finger.reachable(0.0, 0.0)
    assert finger.reachable(0.0, 0.3)
    assert not finger.reachable(0.0, -0.3)      # the coupler would pass its stop
    assert not finger.reachable(0.8, 0.5)       # the driver would pass its travel (1.82 rad)
    assert float(finger.theta_a(0.8, 0.5)) - finger.input_map.offset == pytest.approx(
        1.8205, abs=1e-4)


def test_joint_map_converts_both_ways():
    jmap = JointMap(-1.0, 0.25)
    assert float(jmap.angle(0.5)) == -0.25
    assert float(jmap.joint(jmap.angle(0.3))) == pytest.approx(0.3)
    # The effort's virtual work is the same in both coordinates: T d theta = effort d q.
    q, dq, effort = 0.3, 1e-3, 0.7
    d_theta = float(jmap.angle(q + dq) - jmap.angle(q))
    assert float(jmap.torque(effort)) * d_theta == pytest.approx(effort * dq)


SCALAR_FINGERS = {**FINGERS,
                  'soft_gripper_table': lambda: PlanarFinger.from_mapping(
                      tendon_table_mapping())}


@pytest.mark.parametrize('name', list(SCALAR_FINGERS))
def test_scalar_contact_forces_equal_the_array_path(name):
    finger = SCALAR_FINGERS[name]()
    t1, t2 = grid(finger, 13, reachable=False)        # off-assembly states give NaN
    rng = np.random.default_rng(5)
    k1 = rng.uniform(0.0, finger.l1, t1.size)
    k2 = rng.uniform(0.0, finger.l2, t1.size)
    k2[:3] = 0.0                                      # zero arm: inf or NaN, as the arrays
    for torque in (None, 0.3, 2.0):
        f1, f2 = finger.contact_forces(k1, k2, t1, t2, torque=torque)
        got = np.array([finger.contact_forces_at(*v, torque=torque)
                        for v in zip(k1, k2, t1, t2, strict=True)])
        assert got.dtype == float
        np.testing.assert_allclose(got[:, 0], f1, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(got[:, 1], f2, rtol=1e-10, atol=1e-9)
    if name != 'soft_gripper_table':
        ga = np.array([finger.transmission.gradient_at(a, b)
                       for a, b in zip(t1, t2, strict=True)])
        np.testing.assert_allclose(ga.T, finger.gradient(t1, t2), rtol=1e-12, atol=1e-12)


def tendon_table_mapping() -> dict:
    """Return the soft gripper (tendon, R = -1/3) as a gradient table over theta1 0..1."""
    finger = load_finger('soft_gripper')
    th2 = [finger.theta2_min, finger.theta2_max]
    return {'l1': finger.l1, 'l2': finger.l2, 'theta1_min': 0.0, 'theta1_max': 1.0,
            'theta2_min': th2[0], 'theta2_max': th2[1],
            'transmission': {'type': 'gradient_table', 'theta1_samples': [0.0, 1.0],
                             'theta2_samples': th2,
                             'theta_a_samples': [t1 + t2 / 3.0 for t1 in (0.0, 1.0)
                                                 for t2 in th2],
                             'ga1_samples': [1.0] * 4, 'ga2_samples': [1.0 / 3.0] * 4}}


def test_gradient_table_interpolates_bilinearly():
    finger = PlanarFinger.from_mapping(tendon_table_mapping())
    tr = finger.transmission
    assert isinstance(tr, GradientTableTransmission)
    ga1, ga2 = finger.gradient(0.4, np.linspace(0.0, 1.5, 7))
    np.testing.assert_allclose(ga1, 1.0)
    np.testing.assert_allclose(ga2, 1.0 / 3.0)
    assert float(finger.theta_a(0.4, 0.9)) == pytest.approx(0.4 + 0.9 / 3.0)


# -- (5) validation --------------------------------------------------------------------------


def _set(mapping, path, value):
    mapping = copy.deepcopy(mapping)
    *parents, last = path.split('.')
    node = mapping
    for key in parents:
        node = node.setdefault(key, {})
    node[last] = value
    return mapping


BAD = [
    ('l1', -0.01, r'^l1: must be > 0'),
    ('l2', 'long', r'^l2: must be a number'),
    ('theta1_min', 0.9, r'^theta1_min: must be < theta1_max'),
    ('theta2_max', 4.0, r'^theta2_max: must be <= 3.14159'),
    ('friction', -0.1, r'^friction: must be >= 0'),
    ('transmission.type', 'linkage', r'^transmission.type: must be one of crank, '),
    ('transmission.a', 0.0, r'^transmission.a: must be > 0'),
    ('transmission.branch', 0, r'^transmission.branch: must be -1 or 1'),
    ('transmission.input_min', 0.0, r'^transmission.input_min: must be < input_max'),
    ('transmission.stop_max', -1.0, r'^transmission.stop_min: must be < stop_max'),
    ('transmission.bogus', 1.0, r'^transmission.bogus: unknown field'),
    ('springs.proximal.stiffness', -0.05, r'^springs.proximal.stiffness: must be >= 0'),
    ('springs.middle', {}, r'^springs.middle: unknown field'),
    ('surfaces.distal.angle', 2.0, r'^surfaces.distal.angle: must lie within \(-pi/2, pi/2\)'),
    ('surfaces.distal.offset', None, r'^surfaces.distal.offset: must be a number'),
    ('joint_map.input.sign', 2, r'^joint_map.input.sign: must be -1 or 1'),
    ('joint_map.input', 1.0, r'^joint_map.input: must be a mapping'),
    ('actuator.torque', 3.0, r'^actuator.torque: must lie within \[torque_min, torque_max\]'),
    ('transmission.b', 0.2, r'^transmission: no state of the joint ranges is reachable'),
]


@pytest.mark.parametrize(('path', 'value', 'message'), BAD, ids=[b[0] for b in BAD])
def test_validation_names_the_field_and_rule(path, value, message):
    with pytest.raises(FingerConfigError, match=message):
        PlanarFinger.from_mapping(_set(robotiq_model(), path, value))


def test_unlimited_crank_must_assemble_over_the_joint_box():
    mapping = offset_crank().to_mapping()
    mapping['transmission']['b'] = 0.09
    with pytest.raises(FingerConfigError, match=r'^transmission: crank chain cannot be '
                                                r'assembled at theta1 = .*\(\|a - b\|, a \+ b\)'):
        PlanarFinger.from_mapping(mapping)


def test_gradient_table_validation():
    table = PlanarFinger.from_mapping(tendon_table_mapping()).to_mapping()
    short = _set(table, 'transmission.ga2_samples', [0.3])
    with pytest.raises(FingerConfigError, match=r'^transmission.ga2_samples: needs '
                                                r'len\(theta1_samples\) x len\(theta2_samples\)'):
        PlanarFinger.from_mapping(short)
    narrow = _set(table, 'theta1_max', 2.0)
    with pytest.raises(FingerConfigError, match=r'^transmission.theta1_samples: must cover'):
        PlanarFinger.from_mapping(narrow)
    unsorted = _set(table, 'transmission.theta2_samples', [1.0, 0.0])
    with pytest.raises(FingerConfigError, match=r'^transmission.theta2_samples: must be at '
                                                r'least 2 strictly increasing'):
        PlanarFinger.from_mapping(unsorted)


def test_fields_of_other_transmission_types_are_ignored():
    """As in the paper finger's parser: ROS declares every type's fields for every finger."""
    mapping = robotiq_model()
    mapping['transmission'].update({'r1': 1.0, 'r2': 0.5, 'R_samples': [0.1],
                                    'ga1_samples': [1.0]})
    assert PlanarFinger.from_mapping(mapping) == robotiq()


def test_a_missing_field_is_named():
    mapping = robotiq_model()
    del mapping['transmission']['pivot_x']
    with pytest.raises(FingerConfigError, match=r'^transmission.pivot_x: required field'):
        PlanarFinger.from_mapping(mapping)
