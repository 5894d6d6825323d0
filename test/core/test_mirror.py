"""The hand's mirror plane: the pad's gap to it, its deviation, and the other pad's contact.

Geometry of ``config/robotiq_2f85.yaml`` (its derivation: the Menagerie 2F-85, the left
finger the mirror image of the right one about the base's y = 0 plane). MuJoCo's own place
of the pads' meeting is held in ``test/validation/test_tsf85_pads_touch.py``.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.model.mirror import (
    _gap_gradient,
    MirrorPlane,
    pad_end_gap,
    pads_touch,
    point_gap,
    wall_balance,
)
from grasp_state_monitor.supervision.parameters import config_from_files, ParameterError
import pytest

CONFIG = 'config/robotiq_2f85.yaml'


@pytest.fixture(scope='module')
def hand():
    s = config_from_files([CONFIG]).monitor.fingers[0]
    assert s.pads_touch is not None
    return s.planar, s.pads_touch


@pytest.mark.parametrize('values, words', [
    ([0.6, -0.8], 'three finite values'), ([0.6, math.nan, 0.01], 'three finite values'),
    ([0.0, 0.0, 0.01], 'must not be zero'), ([0.6, -0.8, 0.0], 'd must be > 0'),
    ([0.6, -0.8, -0.01], 'd must be > 0')])
def test_a_bad_plane_is_refused_with_the_rule(values, words) -> None:
    with pytest.raises(ValueError, match=words):
        MirrorPlane.from_values(values)


def test_the_normal_is_normalised() -> None:
    plane = MirrorPlane.from_values([3.0, -4.0, 0.01])
    assert (plane.normal_x, plane.normal_y) == pytest.approx((0.6, -0.8))
    assert plane.gap(0.0, 0.0) == pytest.approx(0.01)


def test_open_the_pad_lies_parallel_to_the_plane_at_the_fingers_half_stroke(hand) -> None:
    planar, touch = hand
    ends = [point_gap(planar, touch.plane, 0.0, 0.0, k)
            for k in (planar.distal_surface.start, planar.l2)]
    # 42.7 mm: the 2F-85's 85.4 mm between the pads, open (half of it on each side)
    assert ends == pytest.approx([0.0427, 0.0427], abs=2e-5)


def test_a_contact_at_the_tip_of_a_pad_on_the_plane_is_the_other_pad(hand) -> None:
    planar, touch = hand
    theta1, theta2 = 0.779, -0.753      # MuJoCo's rest of the 2F-85 closed on nothing
    gap, end = pad_end_gap(planar, touch.plane, theta1, theta2)
    assert end == planar.l2 and abs(gap) < 1e-4
    found = pads_touch(planar, touch.plane, theta1, theta2, 0.0418, touch.gap, touch.span)
    assert found == pytest.approx(gap)
    # an object in the pad's middle is not the other pad; nor one on a pad far from it
    assert math.isnan(pads_touch(planar, touch.plane, theta1, theta2, 0.025, touch.gap,
                                 touch.span))
    assert math.isnan(pads_touch(planar, touch.plane, 0.5, -0.45, 0.0418, touch.gap,
                                 touch.span))


def test_a_contact_inside_a_pad_pressed_past_the_plane_is_an_object(hand) -> None:
    planar, touch = hand
    theta1, theta2 = 0.769, -0.656      # the tip 3.3 mm past the plane (a fast closing)
    gap, end = pad_end_gap(planar, touch.plane, theta1, theta2)
    assert end == planar.l2 and gap < -touch.gap
    assert pads_touch(planar, touch.plane, theta1, theta2, 0.0418, touch.gap,
                      touch.span) == pytest.approx(gap)
    # where the pad crosses the plane a thin object may be pinched too: not the other pad
    crossing = min((abs(point_gap(planar, touch.plane, theta1, theta2, k / 1e4)), k / 1e4)
                   for k in range(70, 445))[1]
    assert 0.01 < crossing < planar.l2 - touch.span
    assert math.isnan(pads_touch(planar, touch.plane, theta1, theta2, crossing, touch.gap,
                                 touch.span))


def test_the_gap_is_the_distance_along_the_planes_normal(hand) -> None:
    planar, touch = hand
    x, y = (float(v) for v in planar.contact_point(2, 0.03, 0.6, -0.5))
    plane = touch.plane
    assert point_gap(planar, plane, 0.6, -0.5, 0.03) == pytest.approx(
        plane.normal_x * x + plane.normal_y * y + plane.distance)


@pytest.mark.parametrize('override, words', [
    ({'right.hand.mirror_plane': [0.6, -0.8]}, 'three finite values'),
    ({'right.hand.mirror_plane': [0.6, -0.8, -0.01]}, 'd must be > 0'),
    ({'right.hand.touch_gap': -0.001}, 'touch_gap')])
def test_a_bad_hand_parameter_names_itself(override, words) -> None:
    with pytest.raises(ParameterError, match=words):
        config_from_files([CONFIG], override)


def test_a_paper_finger_takes_no_mirror_plane() -> None:
    with pytest.raises(ParameterError, match=r'finger\.hand\.mirror_plane: needs a planar finger'):
        config_from_files(['config/set2.yaml'], {'finger.hand.mirror_plane': [0.6, -0.8, 0.01]})


def test_without_a_plane_no_contact_is_the_other_pad() -> None:
    monitor = config_from_files([CONFIG], {'right.hand.mirror_plane': [0.0, 0.0, 0.0]}).monitor
    assert monitor.fingers[0].pads_touch is None


STATES = [(0.0, 0.0), (0.3, -0.2), (0.6, -0.5), (0.779, -0.753), (0.5, 0.2)]


@pytest.mark.parametrize('theta1, theta2', STATES)
def test_the_gap_gradient_is_that_of_the_gap(hand, theta1, theta2) -> None:
    planar, touch = hand
    h = 1e-6
    for k in (planar.distal_surface.start, 0.02, planar.l2):
        d1 = (point_gap(planar, touch.plane, theta1 + h, theta2, k)
              - point_gap(planar, touch.plane, theta1 - h, theta2, k)) / (2 * h)
        d2 = (point_gap(planar, touch.plane, theta1, theta2 + h, k)
              - point_gap(planar, touch.plane, theta1, theta2 - h, k)) / (2 * h)
        assert _gap_gradient(planar, touch.plane, theta1, theta2, k) == pytest.approx(
            (d1, d2), abs=1e-8)


def _pad_normal(planar, theta1: float, theta2: float) -> tuple[float, float]:
    """Return the distal surface's normal, away from the phalanx (the way an object resists)."""
    phi = theta1 + theta2 + planar.distal_surface.angle
    return -math.sin(phi), math.cos(phi)


@pytest.mark.parametrize('theta1, theta2', STATES[1:])
@pytest.mark.parametrize('k2', [0.012, 0.025])
def test_the_two_contacts_balance_the_joint_torques_by_virtual_work(hand, theta1, theta2,
                                                                    k2) -> None:
    """Check tau . d theta = f2 (dp . n) - w d gap for small motions (virtual work).

    The contact point and the gap come from their own code, not from the balance's Jacobians.
    """
    planar, touch = hand
    ta = 1.7
    f2, w = wall_balance(planar, touch.plane, theta1, theta2, k2, planar.l2, ta)
    assert math.isfinite(f2) and math.isfinite(w)
    tau = [float(t) for t in planar.joint_torques(theta1, theta2, ta)]
    nx, ny = _pad_normal(planar, theta1, theta2)
    h = 1e-6
    for d1, d2 in ((h, 0.0), (0.0, h), (h, -h)):
        x0, y0 = (float(v) for v in planar.contact_point(2, k2, theta1, theta2))
        x1, y1 = (float(v) for v in planar.contact_point(2, k2, theta1 + d1, theta2 + d2))
        dgap = (point_gap(planar, touch.plane, theta1 + d1, theta2 + d2, planar.l2)
                - point_gap(planar, touch.plane, theta1, theta2, planar.l2))
        work = f2 * ((x1 - x0) * nx + (y1 - y0) * ny) - w * dgap
        assert work == pytest.approx(tau[0] * d1 + tau[1] * d2, rel=1e-4, abs=1e-9)


def test_on_the_locus_the_other_pad_carries_nothing(hand) -> None:
    planar, touch = hand
    theta1, theta2, ta = 0.5, -0.3, 1.0
    k2 = float(planar.equilibrium_locus(theta1, theta2, torque=ta))
    assert planar.distal_surface.start < k2 < planar.l2
    f2, w = wall_balance(planar, touch.plane, theta1, theta2, k2, planar.l2, ta)
    assert w == pytest.approx(0.0, abs=1e-9)
    assert f2 == pytest.approx(float(planar.contact_forces(0.0, k2, theta1, theta2,
                                                           torque=ta)[1]))


def test_no_balance_where_both_contacts_push_alike(hand) -> None:
    """The other pad parallel to this one and at the object's place: one force, two unknowns."""
    planar, _ = hand
    theta1, theta2, k2 = 0.6, -0.5, 0.02
    nx, ny = _pad_normal(planar, theta1, theta2)
    parallel = MirrorPlane.from_values([-nx, -ny, 0.05])
    f2, _ = wall_balance(planar, parallel, theta1, theta2, k2, k2, 1.0)
    assert math.isnan(f2) or abs(f2) > 1e9
