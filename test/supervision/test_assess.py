"""Assessment steps: rate, live torque, contact locations, forces, time to event, frontier."""

from __future__ import annotations

import math

from core_fixtures import load_finger
from grasp_state_monitor.core.march.prediction import (
    forces_and_prediction,
    predict_grasp,
    Prediction,
)
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.statics import contact_forces
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.assess import (
    actuator_torque,
    assess,
    contact_locations,
    estimate_rate,
    near_frontier,
    on_axis,
    RATE_SMOOTHING,
    time_to_event,
)
from grasp_state_monitor.supervision.join import ContactSample, JointSample
from grasp_state_monitor.supervision.model import build_model
from grasp_state_monitor.supervision.settings import (
    FingerSettings,
    MonitorSettings,
    PlaneSettings,
)
import numpy as np
import pytest

FINGER = load_finger('set1')
MONITOR = MonitorSettings(rest_travel=0.02, frontier_margin=2)


def test_rate_is_measured_else_a_smoothed_difference() -> None:
    first = JointSample(1.0, 0.10, 0.3, None)
    assert estimate_rate(None, 1.0, 0.1, None, 0.5) is None
    assert estimate_rate(first, 1.1, 0.2, 0.7, 0.5) == 0.7           # measured wins
    assert estimate_rate(first, 1.1, 0.2, math.nan, 0.5) == pytest.approx(1.0)
    second = JointSample(1.1, 0.2, 0.3, 1.0)
    expected = 1.0 + RATE_SMOOTHING * (3.0 - 1.0)
    assert estimate_rate(second, 1.2, 0.5, None, 0.5) == pytest.approx(expected)
    assert estimate_rate(second, 1.1, 0.5, None, 0.5) == 1.0         # same stamp: last rate
    assert estimate_rate(second, 2.0, 0.5, None, 0.5) is None        # gap over joint_timeout


def test_live_torque_needs_an_actuator_joint_a_finite_effort_and_a_near_stamp() -> None:
    configured = (FINGER.actuator.torque, 'configured')
    assert actuator_torque(FINGER, (1.0, 0.3), 'act', 1.2, 0.5) == (0.3, 'live')
    assert actuator_torque(FINGER, (1.0, 0.3), '', 1.2, 0.5) == configured
    # An effort <= 0 is live too: an actuator that does not close, not "no effort".
    assert actuator_torque(FINGER, (1.0, -0.3), 'act', 1.2, 0.5) == (-0.3, 'live')
    assert actuator_torque(FINGER, (1.0, 0.0), 'act', 1.2, 0.5) == (0.0, 'live')
    assert actuator_torque(FINGER, (1.0, math.nan), 'act', 1.2, 0.5) == configured
    assert actuator_torque(FINGER, (1.0, 0.3), 'act', 1.6, 0.5) == configured
    assert actuator_torque(FINGER, None, 'act', 1.0, 0.5) == configured


def test_contact_locations_are_clamped_onto_the_phalanges() -> None:
    l1, l2 = FINGER.l1, FINGER.l2
    assert contact_locations(FINGER, None, ContactSample(0.0, 2 * l2)) == (None, l2)
    k1, k2 = contact_locations(FINGER, ContactSample(0.0, 2 * l1), ContactSample(0.0, 0.0))
    assert k1 == l1 and k2 == pytest.approx(1e-9 * l2)


def test_a_proximal_contact_on_the_joint_axis_is_no_constraint() -> None:
    l1 = FINGER.l1
    on = ContactSample(0.0, 0.0)
    assert on_axis(FINGER, on) and not on_axis(FINGER, None)
    assert contact_locations(FINGER, on, ContactSample(0.0, 0.01)) == (None, 0.01)
    off = ContactSample(0.0, 2e-9 * l1)
    assert not on_axis(FINGER, off)
    assert contact_locations(FINGER, off, ContactSample(0.0, 0.01))[0] == 2e-9 * l1


def test_forces_and_prediction_are_those_of_the_core() -> None:
    k2, theta2 = 0.6 * FINGER.l2, 0.5
    shape = ContactShape.point()
    f1, f2, pred = forces_and_prediction(FINGER, shape, None, k2, 0.3, theta2,
                                         FINGER.actuator.torque)
    e1, e2 = (float(x) for x in contact_forces(FINGER, 0.5 * FINGER.l1, k2, theta2))
    assert (f1, f2) == (pytest.approx(e1), pytest.approx(e2))
    assert pred == predict_grasp(FINGER, shape, None, k2, theta2, FINGER.actuator.torque)


def test_time_to_event() -> None:
    slide = Prediction(Outcome.EJECTION_CLOSING, 0.1, 0.2, 0.3, 1)
    assert time_to_event(slide, 0.6, 0.02) == pytest.approx(0.5)
    assert time_to_event(slide, -0.6, 0.02) == pytest.approx(0.5)    # |rate|
    assert time_to_event(slide, None, 0.02) == math.inf
    assert time_to_event(slide, 0.0, 0.02) == math.inf
    short_stable = Prediction(Outcome.STABLE_EQUILIBRIUM, 0.1, 0.2, 0.01, 1)
    assert time_to_event(short_stable, 0.6, 0.02) == 0.0              # at rest
    short_loss = Prediction(Outcome.EJECTION_OPENING, 0.1, 0.2, 0.01, -1)
    assert time_to_event(short_loss, 0.5, 0.02) == pytest.approx(0.02)
    assert time_to_event(Prediction(Outcome.DEGENERATE, 0.1, 0.2, 0.0, 0), None, 0.02) == 0.0


@pytest.fixture(scope='module')
def model(tmp_path_factory: pytest.TempPathFactory):
    settings = FingerSettings.default('finger', load_finger('set2'))
    return build_model(settings, PlaneSettings(40, 40, str(tmp_path_factory.mktemp('cache'))))


def test_frontier_test_only_for_a_resting_unheld_non_friction_grasp(model) -> None:
    plane = model.plane
    unstable = ~np.array([Outcome.from_code(int(c)).is_stable for c in plane.outcome.ravel()]
                         ).reshape(plane.outcome.shape)
    i, j = np.argwhere(unstable)[0]
    l2 = model.finger.l2
    k2 = float(plane.k2_over_l2[j]) * l2
    theta2 = float(plane.theta2[i])
    rest = Prediction(Outcome.STABLE_EQUILIBRIUM, k2, theta2, 0.0, 0)
    assert near_frontier(model, rest, False, k2, theta2, MONITOR)
    assert not near_frontier(model, rest, True, k2, theta2, MONITOR)          # held
    slide = Prediction(Outcome.STABLE_EQUILIBRIUM, k2, theta2, 0.5, 1)
    assert not near_frontier(model, slide, False, k2, theta2, MONITOR)        # not at rest
    friction = Prediction(Outcome.STABLE_FRICTION, k2, theta2, 0.0, 0)
    assert not near_frontier(model, friction, False, k2, theta2, MONITOR)
    # A resting state whose neighbourhood (frontier_margin cells) is all stable.
    far = np.argwhere(~unstable)
    far = [(a, b) for a, b in far if not unstable[max(a - 2, 0):a + 3, max(b - 2, 0):b + 3].any()]
    a, b = far[0]
    k2, theta2 = float(plane.k2_over_l2[b]) * l2, float(plane.theta2[a])
    assert not near_frontier(model, rest, False, k2, theta2, MONITOR)


def test_assessment_of_a_held_two_contact_grasp(model) -> None:
    pred = Prediction(Outcome.STABLE_TWO_CONTACT, 0.5, 0.4, 0.0, 0)
    a = assess(model, MONITOR, 0.5, 0.5, 0.4, (1.0, 2.0, pred), None)
    assert a.held and a.at_rest and a.time_to_event == 0.0 and not a.near_frontier
    assert (a.k1, a.k2, a.f1, a.f2, a.prediction) == (0.5, 0.5, 1.0, 2.0, pred)
    not_held = assess(model, MONITOR, 0.5, 0.5, 0.4, (-1.0, 2.0, pred), None)
    assert not not_held.held
    distal_only = assess(model, MONITOR, None, 0.5, 0.4, (1.0, 2.0, pred), None)
    assert not distal_only.held
