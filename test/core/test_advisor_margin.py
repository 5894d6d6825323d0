"""The margin of the advisor's recommendations, against the prediction and against MuJoCo.

Scenario of issue 11: Table 1 set 2 scaled to l1 = 0.05 m, a distal spring K = 0.001 N m/rad
with rest angle 0, Ta = 0.02 N m within [0.002, 0.04] N m, a point contact. The lattice is the
distal-only starts (k2/l2 in {0.90, 0.93, 0.96}, theta2 in {0.05, 0.2, 0.35} rad) that the
prediction gives as EJECTION_CLOSING: 8 of the 9.

Measured on 2026-12-15 (mujoco 4.0.1), by bisecting in MuJoCo the largest torque at which it
holds each start (the frontier T*) and comparing with the advice without margin (Ta0):
T* / Ta0 = 0.929, 0.935, 0.973, 0.985, 0.979, 1.006, 1.019, 1.018 (same order as LATTICE).
Without margin, MuJoCo holds 3 of the 8 starts at the advised torque; with the default margin
(advice = Ta0 / 1.2 = 0.833 Ta0 here, the torque margin binding) it holds all 8.
On a denser grid (k2/l2 = 0.89, 0.90, ..., 0.99 by theta2 = 0, 0.05, ..., 0.6 rad: 96 starts
predicted EJECTION_CLOSING), MuJoCo holds 49 and loses 45 at the advice without margin (2 get
none); with the margin it holds 93 and loses 0 (3 get none: open and regrasp). Each margin
alone, on that grid (held / lost / no advice):

==========================  ====  ====  =========
margin                      held  lost  no advice
==========================  ====  ====  =========
none                          49    45          2
end 0.005 only                93     0          3
torque 0.05 only              83    11          2
torque 0.10 only              91     2          3
torque 0.15 only              93     0          3
default: end 0.005, 0.2       93     0          3
torque 0.30 only              92     0          4
==========================  ====  ====  =========

A torque margin of 0.15 is the least that loses none here; 0.2 also covers the frontier at
0.88 Ta0 that issue 11 measured in an independent simulation (0.88 * 1.2 > 1).
"""

from __future__ import annotations

import math

from core_fixtures import load_finger, modified, SPRING_SET2_L1, SPRING_SET2_MODEL
from grasp_state_monitor.core.advice.advisor import (
    DEFAULT_MARGIN,
    Margin,
    meets_margin,
    NO_MARGIN,
    recommend,
)
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
import pytest

L1, MODEL = SPRING_SET2_L1, SPRING_SET2_MODEL
FINGER = Finger.from_mapping(MODEL)
POINT = ContactShape.point()
#: Distal-only starts (k2/l2, theta2 in rad) predicted EJECTION_CLOSING.
LATTICE = [(0.90, 0.05), (0.90, 0.20), (0.93, 0.05), (0.93, 0.20), (0.93, 0.35),
           (0.96, 0.05), (0.96, 0.20), (0.96, 0.35)]
#: Starts MuJoCo holds at the advice without margin (its frontier lies above Ta0 there).
HELD_WITHOUT_MARGIN = {(0.96, 0.05), (0.96, 0.20), (0.96, 0.35)}


def _advice(u: float, theta2: float, margin: Margin = DEFAULT_MARGIN) -> float:
    rec = recommend(FINGER, POINT, u * FINGER.l2, theta2, margin=margin)
    assert rec.torque is not None
    return rec.torque


def test_lattice_is_predicted_to_eject() -> None:
    outcomes = {start: predict(FINGER, POINT, start[0] * FINGER.l2, start[1]).outcome
                for start in LATTICE}
    assert set(outcomes.values()) == {Outcome.EJECTION_CLOSING}
    assert predict(FINGER, POINT, 0.90 * FINGER.l2, 0.35).outcome.is_stable  # the 9th


@pytest.mark.parametrize('start', LATTICE)
def test_advice_without_margin_ends_on_the_fingertip(start: tuple[float, float]) -> None:
    u, theta2 = start
    ta0 = _advice(u, theta2, NO_MARGIN)
    end = predict(FINGER, POINT, u * FINGER.l2, theta2, ta0)
    assert end.outcome is Outcome.STABLE_EQUILIBRIUM
    assert end.final_k2 / FINGER.l2 > 0.9999
    assert not meets_margin(FINGER, POINT, None, u * FINGER.l2, theta2, ta0)


@pytest.mark.parametrize('start', LATTICE)
def test_advice_with_margin_ends_inside_the_margin(start: tuple[float, float]) -> None:
    u, theta2 = start
    k2 = u * FINGER.l2
    ta = _advice(u, theta2)
    rec = recommend(FINGER, POINT, k2, theta2)
    assert rec.torque_outcome is Outcome.STABLE_EQUILIBRIUM
    assert 'lower Ta from 0.02' in rec.message
    end = predict(FINGER, POINT, k2, theta2, ta)
    assert end.outcome.is_stable
    assert end.final_k2 <= (1.0 - DEFAULT_MARGIN.end) * FINGER.l2
    assert end.final_k2 / FINGER.l2 < 0.995  # 0.991-0.994 on this lattice
    for factor in (0.8, 1.2):
        assert predict(FINGER, POINT, k2, theta2, ta * factor).outcome.is_stable
    # Here the torque margin binds: the advice is the frontier torque / 1.2.
    assert ta / _advice(u, theta2, NO_MARGIN) == pytest.approx(1.0 / 1.2, abs=0.005)


def test_default_margin_values() -> None:
    assert (DEFAULT_MARGIN.end, DEFAULT_MARGIN.torque) == (0.005, 0.2)
    assert (NO_MARGIN.end, NO_MARGIN.torque) == (0.0, 0.0)


@pytest.mark.parametrize('field, value', [('end', 1.0), ('end', -0.1), ('torque', math.nan),
                                          ('torque', 1.5), ('end', True), ('torque', '0.1')])
def test_bad_margin_is_refused_with_its_name(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=f'margin.{field}: must be a number in'):
        Margin(**{field: value})


def test_stable_within_the_margin_needs_no_change() -> None:
    k2, theta2 = 0.88 * FINGER.l2, 0.15
    rec = recommend(FINGER, POINT, k2, theta2)
    assert rec.outcome is Outcome.STABLE_EQUILIBRIUM
    assert rec.torque == 0.02
    assert rec.message == 'STABLE_EQUILIBRIUM: no change needed (Ta = 0.02 N m)'


def test_stable_near_the_fingertip_is_moved_inside_the_margin() -> None:
    # Stable at Ta = 0.02, but the slide ends at k2/l2 = 0.9994.
    k2, theta2 = 0.89 * FINGER.l2, 0.15
    assert predict(FINGER, POINT, k2, theta2).final_k2 / FINGER.l2 > 0.999
    rec = recommend(FINGER, POINT, k2, theta2)
    assert rec.outcome is Outcome.STABLE_EQUILIBRIUM
    assert rec.torque is not None and 0.015 < rec.torque < 0.02
    assert 'within the margin of a frontier: lower Ta from 0.02' in rec.message
    assert meets_margin(FINGER, POINT, None, k2, theta2, rec.torque)
    # Without margin the same state needs no change, as before the margin existed.
    assert recommend(FINGER, POINT, k2, theta2, margin=NO_MARGIN).torque == 0.02


def test_stable_with_no_setting_meeting_the_margin_keeps_the_settings() -> None:
    actuator = {'torque': 0.02, 'torque_min': 0.0195, 'torque_max': 0.0205}
    narrow = Finger.from_mapping({**MODEL, 'actuator': actuator})
    k2, theta2 = 0.89 * FINGER.l2, 0.15
    rec = recommend(narrow, POINT, k2, theta2)
    assert rec.outcome is Outcome.STABLE_EQUILIBRIUM
    assert rec.torque == 0.02  # stable: no regrasp, keep the torque
    assert rec.message.endswith('keep the settings')


def test_ejection_with_no_setting_meeting_the_margin_is_a_regrasp() -> None:
    # Without margin Ta0 = 0.0136 N m saves (0.90, 0.05); the margin asks for at most
    # Ta0 / 1.2 = 0.0113 N m, below torque_min = 0.013 N m.
    actuator = {'torque': 0.02, 'torque_min': 0.013, 'torque_max': 0.04}
    limited = Finger.from_mapping({**MODEL, 'actuator': actuator})
    k2 = 0.90 * limited.l2
    assert recommend(limited, POINT, k2, 0.05, margin=NO_MARGIN).torque is not None
    rec = recommend(limited, POINT, k2, 0.05)
    assert rec.torque is None and rec.torque_outcome is None
    assert rec.message.endswith('open and regrasp')


def test_positional_signature_is_kept() -> None:
    rec = recommend(FINGER, POINT, 0.93 * FINGER.l2, 0.2, 0.02, None, 17)
    assert rec.torque == pytest.approx(_advice(0.93, 0.2))


def _mujoco_holds(u: float, theta2: float, torque: float) -> bool:
    """Run the start in MuJoCo at ``torque`` (N m); True if the object stays in the hand."""
    from grasp_state_monitor.sim import DistalStart, Scenario, simulate

    model = {**MODEL, 'actuator': {'torque': torque}}
    scenario = Scenario(name='margin', model=model, contact={'shape': 'point'},
                        start=DistalStart(k2=u * FINGER.l2, theta2=theta2), duration=6.0)
    truth = simulate(scenario).truth
    return truth.outcome is not None and Outcome(truth.outcome).is_stable


@pytest.mark.slow
def test_mujoco_holds_every_lattice_start_at_the_advice_with_margin() -> None:
    pytest.importorskip('mujoco')
    without = {s for s in LATTICE if _mujoco_holds(*s, _advice(*s, NO_MARGIN))}
    assert without == HELD_WITHOUT_MARGIN  # 3 of 8: the defect of issue 11
    with_margin = {s for s in LATTICE if _mujoco_holds(*s, _advice(*s))}
    assert with_margin == set(LATTICE)  # 8 of 8


def test_without_spring_only_the_end_margin_counts() -> None:
    # Table 1 set 2 without spring: the outcome does not depend on Ta (paper eq. 10).
    set2 = Finger.from_mapping({**MODEL, 'l1': 1.0, 'l2': 2.0 / 3.0,
                                'transmission': {'type': 'linkage', 'a': 2.0 / 3.0, 'b': 1.0,
                                                 'c': 1.0 / 3.0, 'psi': math.pi / 2},
                                'spring': {'stiffness': 0.0, 'rest_angle': 0.0},
                                'actuator': {'torque': 1.0, 'torque_min': 0.5,
                                             'torque_max': 2.0}})
    assert meets_margin(set2, POINT, None, 0.3 * set2.l2, 0.5, 1.0)
    k2 = 0.85 * set2.l2  # stable, but the slide ends at k2/l2 = 0.9975
    assert predict(set2, POINT, k2, 0.15).final_k2 / set2.l2 > 0.995
    assert not meets_margin(set2, POINT, None, k2, 0.15, 1.0)
    rec = recommend(set2, POINT, k2, 0.15)
    assert (rec.torque, rec.stiffness) == (1.0, 0.0)
    assert rec.message == ('STABLE_EQUILIBRIUM: stable, within the margin of a frontier: no '
                           'spring: the equilibrium does not depend on Ta; keep the settings')


def test_every_lever_of_the_search_meets_the_margin() -> None:
    """Torque, stiffness and rest angle of test_advisor.py's state, with and without margin."""
    spring = {'stiffness': 0.04, 'rest_angle': 0.0, 'stiffness_min': 0.0, 'stiffness_max': 1.0,
              'rest_angle_adjustable': True, 'rest_angle_min': -1.0, 'rest_angle_max': 0.0}
    set2 = modified(load_finger('set2'), spring=spring)
    k2, theta2 = 0.9 * set2.l2, 0.2
    rec = recommend(set2, POINT, k2, theta2)
    frontier = recommend(set2, POINT, k2, theta2, margin=NO_MARGIN)
    assert (frontier.torque, frontier.stiffness, frontier.rest_angle) == pytest.approx(
        (0.7056, 0.0567, -0.2552), abs=5e-4)
    assert (rec.torque, rec.stiffness, rec.rest_angle) == pytest.approx(
        (0.5879, 0.0680, -0.4286), abs=5e-4)
    assert {rec.torque_outcome} == {Outcome.STABLE_EQUILIBRIUM}
    for lever in (rec, frontier):
        met = [meets_margin(set2, POINT, None, k2, theta2, lever.torque),
               meets_margin(set2.with_spring(stiffness=lever.stiffness), POINT, None, k2,
                            theta2, 1.0),
               meets_margin(set2.with_spring(rest_angle=lever.rest_angle), POINT, None, k2,
                            theta2, 1.0)]
        assert met == ([True] * 3 if lever is rec else [False] * 3)
