"""The words of a finger's message, from its assessment."""

from __future__ import annotations

import math

from grasp_state_monitor.core.march.prediction import Prediction
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.assess import Assessment
from grasp_state_monitor.supervision.wording import describe, no_contact_text, when

L2 = 0.04


def assessment(outcome: Outcome, travel: float, *, held: bool = False, tte: float = 1.5,
               near: bool = False, direction: int = 1, f2: float = 0.25) -> Assessment:
    pred = Prediction(outcome, 0.5 * L2, 0.75, travel, direction)
    return Assessment(None, 0.2 * L2, 0.125, f2, pred, held, travel <= 0.02, tte, near)


def test_when() -> None:
    assert when(0.0) == 'now'
    assert when(1.234) == 'in 1.23 s'
    assert when(math.inf) == 'once the finger moves (no motion observed)'


def test_no_contact_text() -> None:
    assert no_contact_text(False) == 'no object in contact'
    assert no_contact_text(True) == ('no object in contact at the distal phalanx '
                                     '(proximal contact only)')


def test_held_and_stable_grasps() -> None:
    held = assessment(Outcome.STABLE_TWO_CONTACT, 0.0, held=True)
    assert describe(held, L2, 2, 'x') == 'stable two-contact grasp: f1 = 0.125 N, f2 = 0.25 N'
    rest = assessment(Outcome.STABLE_EQUILIBRIUM, 0.0)
    assert describe(rest, L2, 2, 'x') == ('object at rest on the equilibrium locus at '
                                          'k2/l2 = 0.50, theta2 = 0.75 rad')
    friction = assessment(Outcome.STABLE_FRICTION, 0.0, near=True)
    assert describe(friction, L2, 3, 'x') == (
        'object held by friction at k2/l2 = 0.50, theta2 = 0.75 rad: it slides if friction '
        'drops; near a frontier: a non-stable outcome lies within 3 plane cells')
    slide = assessment(Outcome.STABLE_JOINT_LIMIT, 0.3, direction=-1)
    assert describe(slide, L2, 2, 'x') == (
        'object slides (opening) and is stopped by the distal joint limit in 1.50 s at '
        'k2/l2 = 0.50, theta2 = 0.75 rad')


def test_losses_end_with_the_advice() -> None:
    eject = assessment(Outcome.EJECTION_CLOSING, 0.3)
    assert describe(eject, L2, 2, 'raise Ta') == (
        'object will be ejected while closing in 1.50 s at k2/l2 = 0.50; raise Ta')
    losing = assessment(Outcome.DISTAL_CONTACT_LOST, 0.0, tte=0.0, f2=-0.5)
    assert describe(losing, L2, 2, 'a') == (
        'distal contact is being lost: f2 = -0.5 N < 0 (hyperflexion or hyperextension); a')
    lost = assessment(Outcome.DISTAL_CONTACT_LOST, 0.3, tte=math.inf)
    assert describe(lost, L2, 2, 'a') == (
        'distal contact will be lost (f2 < 0: hyperflexion or hyperextension) once the '
        'finger moves (no motion observed) at theta2 = 0.75 rad; a')
    degenerate = assessment(Outcome.DEGENERATE, 0.3, tte=0.0)
    assert describe(degenerate, L2, 2, 'a') == (
        'spring degeneracy now at theta2 = 0.75 rad: no equilibrium can be reached; a')


def test_a_contact_below_the_pads_face_says_so_not_a_negative_force() -> None:
    from grasp_state_monitor.supervision.parameters import config_from_files
    from grasp_state_monitor.supervision.supervisor import (
        ContactRecord,
        JointStateRecord,
        Supervisor,
    )

    sup = Supervisor(config_from_files(['config/robotiq_2f85.yaml']).monitor)
    for which in ('proximal', 'distal'):     # both at their phalanx's origin
        sup.on_contact('right', which, ContactRecord(1.0, 0.0, ''), 1.0)
    joints = ['right_spring_link_joint', 'right_follower_joint', 'right_driver_joint']
    report = sup.on_joint_state(JointStateRecord(joints, [0.3, -0.2, 0.4], [], [0, 0, 1.0],
                                                 1.0), 1.0).reports['right']
    assert report.outcome == 'DISTAL_CONTACT_LOST' and report.f2 > 0.0
    assert report.message.startswith('distal contact is being lost: it lies at k2 = 0.0 mm, '
                                     'below the pad face that starts at 7.0 mm')
