"""The design objectives of core/design.py against hand-computed cases and sect. 3.2."""

import math

from core_fixtures import load_finger
from grasp_state_monitor.core import design
from grasp_state_monitor.core.design import DesignObjectiveError, Region
from grasp_state_monitor.core.model.finger import Actuator, Finger, Spring
from grasp_state_monitor.core.model.statics import contact_forces
from grasp_state_monitor.core.model.transmission import (
    LinkageTransmission,
    TableTransmission,
    TendonTransmission,
)
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.errors import FingerConfigError
import numpy as np
import pytest

HALF_PI = math.pi / 2
STABLE = Outcome.STABLE_EQUILIBRIUM.code
CLOSING = Outcome.EJECTION_CLOSING.code


def forces_over_k1(finger, plane, k1_steps=8):
    """f1, f2 over (k1, theta2, k2): k1 cell-centred on (0, l1], the plane's grid."""
    k1 = ((np.arange(k1_steps) + 0.5) / k1_steps * finger.l1)[:, None, None]
    return contact_forces(finger, k1, (plane.k2_over_l2 * finger.l2)[None, None, :],
                          plane.theta2[None, :, None])


NO_SPRING = Spring()


def paper_finger(transmission, spring=NO_SPRING):
    return Finger(1.0, 1.0, transmission, spring, 0.0, 0.0, HALF_PI, Actuator())


def test_stable_share_counts_stable_cells_and_weights_them():
    outcome = np.array([[STABLE, CLOSING, CLOSING], [STABLE, STABLE, Outcome.DEGENERATE.code]])
    assert design.stable_share(outcome) == pytest.approx(3 / 6)
    weights = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 1.0]])
    # (1 * 1 + 2 * 0 + 1 * 1 + 1 * 0) / 5
    assert design.stable_share(outcome, weights) == pytest.approx(2 / 5)


@pytest.mark.parametrize(('weights', 'match'), [
    (np.zeros((2, 3)), 'no weight'), (-np.ones((2, 3)), '>= 0'), (np.ones((3, 2)), 'shape')])
def test_stable_share_refuses_bad_weights(weights, match):
    with pytest.raises(DesignObjectiveError, match=match):
        design.stable_share(np.full((2, 3), STABLE), weights)


def test_region_and_table_weights_on_the_plane_grid():
    u, th = np.array([0.125, 0.375, 0.625, 0.875]), np.array([0.25, 0.75])
    w = design.region_weights(u, th, Region(0.3, 0.7, 0.0, 0.5))
    assert w.tolist() == [[0, 1, 1, 0], [0, 0, 0, 0]]
    table = [[0.0, 0.0, 1.0], [0.3, 0.9, 2.0], [0.3, 0.9, 0.5], [1.0, 1.0, 4.0], [0.5, 1.2, 9]]
    w = design.table_weights(u, th, (0.0, 1.0), table)
    assert w.tolist() == [[1, 0, 0, 0], [0, 2.5, 0, 4]]  # the last row is off the plane


def test_soft_gripper_positive_share_is_the_share_above_the_equilibrium_curve():
    # Tendon, no spring (eq. 10): f2 = -R Ta / k2 > 0 everywhere, and f1 > 0 exactly where
    # k2 (1 + R) + R l1 cos theta2 > 0, i.e. above e = -R l1 cos theta2 / (1 + R) (eq. 6).
    # R = -1/3, l1 = l2 = 1: e = cos(theta2) / 2; over 0..pi/2 the share above it is
    # 1 - (2 / pi) (1 / 2) = 1 - 1 / pi in the continuum.
    finger = load_finger('soft_gripper')
    plane = GraspPlane.compute(finger, k2_steps=400, theta2_steps=400)
    f1, f2 = forces_over_k1(finger, plane)
    assert np.all(f2 > 0.0)
    assert design.positive_share(f1, f2) == pytest.approx(1.0 - 1.0 / math.pi, abs=2e-3)
    assert design.positive_share(f1, f2) == pytest.approx(plane.positive_fraction())


def random_linkages(rng, count):
    """Linkages of l1 = 1 drawn within +-60 % of set 1 that assemble over 0..pi/2."""
    found = []
    while len(found) < count:
        a, b, c = rng.uniform(0.4, 1.6), rng.uniform(0.4, 1.6), rng.uniform(0.13, 0.53)
        psi = rng.uniform(0.3, 2.8)
        tr = LinkageTransmission(1.0, a, b, c, psi)
        try:
            tr.check(0.0, HALF_PI)
        except FingerConfigError:
            continue
        found.append(tr)
    return found


def test_no_design_reaches_a_positive_share_of_one():
    # Paper sect. 3.2: f2 > 0 needs R < 0 (eq. 11), f1 > 0 as k2 -> 0 needs R > 0 (eq. 13).
    rng = np.random.default_rng(3)
    transmissions = [*random_linkages(rng, 25),
                     *(TendonTransmission(1.0, r) for r in rng.uniform(0.01, 2.0, 15))]
    shares = []
    for tr in transmissions:
        spring = Spring(stiffness=float(rng.uniform(0.0, 0.3)),
                        rest_angle=float(rng.uniform(-1.0, 1.5)))
        finger = paper_finger(tr, spring)
        with np.errstate(invalid='ignore'):  # the plane code meets inf - inf near a toggle
            plane = GraspPlane.compute(finger, k2_steps=80, theta2_steps=80)
        shares.append(design.positive_share(*forces_over_k1(finger, plane)))
    assert len(shares) == 40
    assert max(shares) < 1.0
    assert min(shares) >= 0.0


def test_tendon_with_r_zero_has_no_distal_force():
    # R = 0 (r2 = 0): f2 = (T2 - R Ta) / k2 = 0 without spring, so nothing is positive.
    for transmission in (TendonTransmission(1.0, 0.0), TableTransmission((0.0, HALF_PI),
                                                                         (0.0, 0.0))):
        finger = paper_finger(transmission)
        plane = GraspPlane.compute(finger, k2_steps=50, theta2_steps=50)
        f1, f2 = forces_over_k1(finger, plane)
        assert design.force_quality(plane.f2) == (0.0, 0.0)
        assert np.all(f2 == 0.0)
        assert np.all(f1 > 0.0)  # f1 = Ta / k1 carries the whole grasp
        assert design.positive_share(f1, f2) == 0.0


def test_force_quality_of_the_soft_gripper_is_the_hyperbola_of_eq_10():
    finger = load_finger('soft_gripper')
    plane = GraspPlane.compute(finger, k2_steps=100, theta2_steps=20)
    f2_min, f2_mean = design.force_quality(plane.f2)
    k2 = plane.k2_over_l2 * finger.l2
    assert f2_min == pytest.approx((1 / 3) / k2.max())  # -R Ta / k2 at the tip cell
    assert f2_mean == pytest.approx(np.mean((1 / 3) / k2))
    mask = np.zeros_like(plane.f2, dtype=bool)
    mask[:, 50:] = True
    assert design.force_quality(plane.f2, mask)[1] == pytest.approx(np.mean((1 / 3) / k2[50:]))
    with pytest.raises(DesignObjectiveError, match='no state'):
        design.force_quality(plane.f2, np.zeros_like(mask))


def test_ejection_margin_of_set2_is_the_gap_to_its_closing_ejection_region():
    finger = load_finger('set2')
    plane = GraspPlane.compute(finger, k2_steps=200, theta2_steps=200)
    lost = design.loss_mask(plane.outcome)
    u_grid = np.broadcast_to(plane.k2_over_l2, lost.shape)
    first = float(u_grid[lost].min())  # the region 2 of Fig. 10 starts near k2/l2 = 0.84
    assert 0.8 < first < 0.9
    # A region spanning the joint range up to k2/l2 = 0.5: the gap is along k2 only.
    region = Region(0.0, 0.5, 0.0, HALF_PI)
    margin = design.ejection_margin(plane.outcome, plane.k2_over_l2, plane.theta2,
                                    (0.0, HALF_PI), region)
    assert margin == pytest.approx(first - 0.5)
    # A region over the ejecting cells has no margin; set 1 has no losing cell at all.
    assert design.ejection_margin(plane.outcome, plane.k2_over_l2, plane.theta2,
                                  (0.0, HALF_PI), Region(0.8, 1.0, 0.0, 0.3)) == 0.0
    set1 = GraspPlane.compute(load_finger('set1'), k2_steps=60, theta2_steps=60)
    assert design.ejection_margin(set1.outcome, set1.k2_over_l2, set1.theta2, (0.0, HALF_PI),
                                  region) == design.NO_LOSS_MARGIN


def test_ejection_margin_is_the_distance_to_the_rectangle():
    # One losing cell at (u, v) = (0.875, 0.875); region [0, 0.5] x [0, 0.5] (v = theta2 / 2).
    outcome = np.full((4, 4), STABLE)
    outcome[3, 3] = CLOSING
    u = th = np.array([0.125, 0.375, 0.625, 0.875])
    margin = design.ejection_margin(outcome, u, 2 * th, (0.0, 2.0), Region(0.0, 0.5, 0.0, 1.0))
    assert margin == pytest.approx(math.hypot(0.375, 0.375))


def test_transmission_angle_of_set1_at_theta2_zero_by_hand():
    # Set 1 (a = b = 1, c = 1/3, psi = pi/2) at theta2 = 0: P2 = (1, -1/3), |O P2| = s =
    # sqrt(10) / 3. Triangle O P1 P2 is isosceles (a = b), its angle at P2 is acos(s / 2)
    # = 58.19 deg; the angle at P2 between P2->O and P2->O1 = (0, 1/3) is acos((1/3) / s)
    # = 71.57 deg. P1 lies on the other side of the line O P2 than O1 (DESIGN.md sect. 1:
    # O->P2 turned by -90 deg), so the angle between the coupler P2->P1 and the distal link
    # P2->O1 is their sum, 129.76 deg, and the worst angle pi - mu = 50.24 deg.
    s = math.sqrt(10) / 3
    expected = math.acos(s / 2) + math.acos((1 / 3) / s)
    tr = LinkageTransmission(1.0, 1.0, 1.0, 1 / 3, HALF_PI)
    p1, p2, _ = tr.joints(np.array([0.0]))
    assert p1[0, 1] < 0.0  # below the line O P2, O1 above it
    mu = design.transmission_angles(np.array([[1.0, 0.0]]), p2, p1)
    assert float(mu[0]) == pytest.approx(expected, abs=1e-12)
    assert math.degrees(float(mu[0])) == pytest.approx(129.76, abs=0.01)
    assert design.worst_transmission_angle(mu) == pytest.approx(math.pi - expected)


def test_worst_transmission_angle_near_toggle_goes_to_zero():
    angles = design.transmission_angles(np.array([[1.0, 0.0]] * 3),
                                        np.array([[0.0, 0.0]] * 3),
                                        np.array([[2.0, 1e-9], [0.0, 1.0], [-1.0, 0.0]]))
    assert angles.tolist() == pytest.approx([0.0, HALF_PI, math.pi])
    assert design.worst_transmission_angle(angles) == pytest.approx(0.0)


@pytest.mark.parametrize('bounds', [(0.5, 0.2, 0.0, 1.0), (0.0, 1.0, 1.0, 0.0),
                                    (0.0, math.nan, 0.0, 1.0)])
def test_region_refuses_bad_bounds(bounds):
    with pytest.raises(DesignObjectiveError, match='region'):
        Region(*bounds)
