"""Tests of the advisor: which torque, stiffness or rest angle makes a predicted grasp stable.

The tests of the search's nearest stable setting give ``margin=NO_MARGIN``: they check the
frontier itself (a little less ejects again); test_advisor_margin.py checks the margin.
"""

from core_fixtures import load_finger, modified
from grasp_state_monitor.core.advice.advisor import NO_MARGIN, recommend
from grasp_state_monitor.core.march.prediction import predict_grasp
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
import pytest

POINT = ContactShape.point()
#: A distal-only state of set 2 that a point contact ejects while closing (k2 = 0.9 l2).
U, THETA2 = 0.9, 0.2


def outcome(finger: Finger, torque: float | None = None) -> Outcome:
    """Outcome predicted from the test state (distal contact only)."""
    ta = finger.actuator.torque if torque is None else torque
    return predict_grasp(finger, POINT, None, U * finger.l2, THETA2, ta).outcome


def sprung(stiffness: float = 0.04, stiffness_min: float = 0.0, stiffness_max: float = 1.0,
           **actuator: float) -> Finger:
    """Set 2 with a spring K (N m/rad, rest angle 0) and the actuator limits given."""
    spring = {'stiffness': stiffness, 'rest_angle': 0.0, 'stiffness_min': stiffness_min,
              'stiffness_max': stiffness_max}
    fields = {'spring': spring}
    if actuator:
        fields['actuator'] = {'torque': 1.0, **actuator}
    return modified(load_finger('set2'), **fields)


def test_a_stable_grasp_needs_no_change():
    finger = load_finger('set2')
    rec = recommend(finger, POINT, 0.3 * finger.l2, 0.6, torque=0.8)
    assert rec.outcome is Outcome.STABLE_EQUILIBRIUM
    assert (rec.torque, rec.torque_outcome, rec.stiffness, rec.rest_angle) == (
        0.8, Outcome.STABLE_EQUILIBRIUM, 0.0, None)
    assert rec.message == 'STABLE_EQUILIBRIUM: no change needed (Ta = 0.8 N m)'


def test_without_a_spring_the_torque_is_no_lever():
    """Without a spring the outcome is independent of Ta (paper eq. 10): no torque advice."""
    finger = load_finger('set2')
    assert {outcome(finger, ta) for ta in (0.5, 1.0, 2.0)} == {Outcome.EJECTION_CLOSING}
    rec = recommend(finger, POINT, U * finger.l2, THETA2)
    assert rec.outcome is Outcome.EJECTION_CLOSING
    assert (rec.torque, rec.torque_outcome, rec.stiffness, rec.rest_angle) == (
        None, None, None, None)
    assert rec.message == ('EJECTION_CLOSING: no spring: the equilibrium does not depend on '
                           'Ta; open and regrasp')


def test_without_a_spring_a_stiffness_in_range_is_recommended():
    finger = sprung(stiffness=0.0)
    rec = recommend(finger, POINT, U * finger.l2, THETA2, margin=NO_MARGIN)
    assert rec.torque is None
    assert rec.stiffness == pytest.approx(0.0567, abs=5e-4)
    assert outcome(finger.with_spring(stiffness=rec.stiffness)) is Outcome.STABLE_EQUILIBRIUM
    # the smallest change: a little softer ejects again
    assert outcome(finger.with_spring(stiffness=0.99 * rec.stiffness)) is (
        Outcome.EJECTION_CLOSING)
    assert rec.message == ('EJECTION_CLOSING: no spring: the equilibrium does not depend on '
                           'Ta; set the spring stiffness to 0.0567 N m/rad (STABLE_EQUILIBRIUM)')


def test_with_a_spring_the_nearest_stable_torque_is_recommended():
    finger = sprung(stiffness=0.04)
    assert outcome(finger) is Outcome.EJECTION_CLOSING
    rec = recommend(finger, POINT, U * finger.l2, THETA2, margin=NO_MARGIN)
    assert rec.torque == pytest.approx(0.7056, abs=5e-4)
    assert finger.actuator.torque_min <= rec.torque < finger.actuator.torque
    assert rec.torque_outcome is Outcome.STABLE_EQUILIBRIUM
    assert outcome(finger, rec.torque) is Outcome.STABLE_EQUILIBRIUM
    assert outcome(finger, rec.torque + 0.01) is Outcome.EJECTION_CLOSING
    assert rec.stiffness == pytest.approx(0.0567, abs=5e-4)
    assert rec.message == ('EJECTION_CLOSING: lower Ta from 1 to 0.706 N m '
                           '(STABLE_EQUILIBRIUM); set the spring stiffness to 0.0567 N m/rad '
                           '(STABLE_EQUILIBRIUM)')


def test_the_torque_limits_bound_the_search():
    finger = sprung(stiffness=0.04, torque_min=0.9, torque_max=2.0)
    rec = recommend(finger, POINT, U * finger.l2, THETA2, margin=NO_MARGIN)
    assert rec.torque is None and rec.torque_outcome is None
    assert rec.message.startswith('EJECTION_CLOSING: no Ta in [0.9, 2] N m helps; ')
    # the spring is still adjustable
    assert rec.stiffness == pytest.approx(0.0567, abs=5e-4)


def test_an_adjustable_rest_angle_is_recommended_when_nothing_else_helps():
    spring = {'stiffness': 0.04, 'rest_angle': 0.0, 'stiffness_min': 0.04,
              'stiffness_max': 0.04, 'rest_angle_adjustable': True, 'rest_angle_min': -1.0,
              'rest_angle_max': 0.0}
    finger = modified(load_finger('set2'), spring=spring,
                      actuator={'torque': 1.0, 'torque_min': 0.9, 'torque_max': 2.0})
    rec = recommend(finger, POINT, U * finger.l2, THETA2, margin=NO_MARGIN)
    assert (rec.torque, rec.stiffness) == (None, None)
    assert rec.rest_angle == pytest.approx(-0.255, abs=1e-3)
    assert outcome(finger.with_spring(rest_angle=rec.rest_angle)) is Outcome.STABLE_EQUILIBRIUM
    assert outcome(finger.with_spring(rest_angle=rec.rest_angle + 0.01)) is (
        Outcome.EJECTION_CLOSING)
    assert rec.message == ('EJECTION_CLOSING: no Ta in [0.9, 2] N m helps; set the spring '
                           'rest angle to -0.255 rad (STABLE_EQUILIBRIUM)')


def test_no_advice_at_the_fingertip() -> None:
    """A state at k2 = l2 (a pad sensor's clamp) is on the frontier: no advice meets the margin.

    Issue 17: advised there without the margin, a regrasp ended and the object was lost.
    """
    finger = sprung(0.04)
    losing = recommend(finger, POINT, finger.l2, 0.6, torque=1.0)
    assert losing.outcome is Outcome.EJECTION_CLOSING and losing.torque is None
    assert losing.stiffness is None and 'at the fingertip (k2/l2 = 1)' in losing.message
    # Without the margin the frontier torque itself is found; just inside, the margin's.
    assert recommend(finger, POINT, finger.l2, 0.6, torque=1.0, margin=NO_MARGIN).torque == (
        pytest.approx(0.6325, abs=1e-3))
    assert recommend(finger, POINT, 0.99 * finger.l2, 0.6, torque=1.0).torque == (
        pytest.approx(0.6834, abs=1e-3))
    # Stable at the tip: not even the current settings are advised.
    stable = recommend(finger, POINT, finger.l2, 0.7, torque=0.5)
    assert stable.outcome is Outcome.STABLE_EQUILIBRIUM
    assert (stable.torque, stable.torque_outcome, stable.stiffness) == (None, None, None)


def test_low_margin_torque_when_none_meets_the_margin() -> None:
    """Issue 17: a torque within the limits holds, but none with the margin: say so."""
    finger = sprung(0.04, 0.04, 0.04, torque_min=0.7, torque_max=2.0)  # the spring fixed
    rec = recommend(finger, POINT, 0.99 * finger.l2, 0.6, torque=1.0)
    assert rec.outcome is Outcome.EJECTION_CLOSING and rec.torque is None
    assert rec.low_margin_torque == pytest.approx(0.7)  # farthest from the frontier, 0.82
    assert rec.message.endswith('low margin: Ta = 0.7 N m holds (STABLE_EQUILIBRIUM) without '
                                'the margin, else open and regrasp')
    held = predict_grasp(finger, POINT, None, 0.99 * finger.l2, 0.6, rec.low_margin_torque)
    assert held.outcome.is_stable
    # Where a torque meets the margin, or at the fingertip, there is no low-margin torque.
    assert recommend(sprung(0.04), POINT, 0.99 * finger.l2, 0.6, torque=1.0).low_margin_torque is (
        None)
    assert recommend(finger, POINT, finger.l2, 0.6, torque=1.0).low_margin_torque is None
