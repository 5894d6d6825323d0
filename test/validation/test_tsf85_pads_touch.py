"""The 2F-85 closed on nothing, its TSF-85 pads feeling each other: no object is reported.

:func:`~grasp_state_monitor.sim.sensed_grasp.run_empty_closing` closes the Menagerie 2F-85
under its servo with the object out of reach; the pad's frames hold the other pad's
pressure, as a real TSF-85 measures it. The monitor, fed what the gripper and the pad
report (``config/robotiq_2f85_tsf85.yaml``), reads that pressure as a contact; the hand's
mirror plane (``right.hand``) tells it that the contact is the other pad.
"""

from __future__ import annotations

from grasp_state_monitor.core.model.mirror import pad_end_gap
from grasp_state_monitor.replay.bag_replay import BagReplay
from grasp_state_monitor.sim.sensed_grasp import run_empty_closing
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import Supervisor
from grasp_state_monitor.validation.tsf85 import estimated_samples, TORQUE_PER_COUNT
import numpy as np
import pytest

TSF85 = 'config/robotiq_2f85_tsf85.yaml'


@pytest.fixture(scope='module')
def slow():
    return run_empty_closing(force=128, speed=128)


def _replay(run, overrides=None):
    given = {'right.estimator.effort_to_torque': TORQUE_PER_COUNT, **(overrides or {})}
    replay = BagReplay(Supervisor(config_from_files([TSF85], given).monitor),
                       keep_reports=True)
    for sample in estimated_samples(run):
        replay.feed(sample)
    return replay.finish()['right'], list(replay.reports or [])


def test_mujocos_pads_meet_at_the_tip_on_the_mirror_plane(slow) -> None:
    assert slow.pads_meet_s is not None and slow.pads_force[-1] > 10.0
    assert np.isnan(slow.k2).all()            # no object touched
    s = config_from_files([TSF85]).monitor.fingers[0]
    theta1, theta2 = (float(v) for v in slow.joints[-1, :2])
    gap, end = pad_end_gap(s.planar, s.pads_touch.plane, theta1, theta2)
    assert end == s.planar.l2                 # the tips meet first
    assert abs(gap) < 1.5e-3                  # on the plane, within MuJoCo's soft contact


def test_closed_on_nothing_the_pads_are_not_an_object(slow) -> None:
    summary, reports = _replay(slow)
    touching = [r for r in reports if 'the pads touch each other' in r.message]
    assert len(touching) > 50                 # every frame after the pads meet
    assert all(r.outcome in ('NO_CONTACT', 'STALE') for r in reports)
    assert not any(r.proximal_contact or r.distal_contact for r in reports)
    assert summary.grasp_tally['grasps'] == 0


def test_without_the_mirror_plane_the_other_pad_is_a_grasp(slow) -> None:
    summary, reports = _replay(slow, {'right.hand.mirror_plane': [0.0, 0.0, 0.0]})
    held = [r for r in reports if r.distal_contact]
    assert len(held) > 50 and summary.grasp_tally['grasps'] == 1
    assert {r.outcome for r in held} & {'STABLE_TRANSMISSION_STOP', 'STABLE_TWO_CONTACT'}
