"""Every 2F-85 run of grasp-state-sim's catalogue, recorded as a bag and replayed.

Each ``robotiq_2f85_*`` scenario is run in MuJoCo and written by ``grasp-state-sim`` itself
(the unmodified Menagerie model, the Menagerie's joint names); the bag is replayed on
``config/robotiq_2f85.yaml`` with the scenario's friction (``right.model.friction``) and
object (a circle of the scenario's radius). The replay must predict MuJoCo's outcome, and
where MuJoCo loses the object (the 2F-85 cannot eject: its losses are
DISTAL_CONTACT_LOST) the first loss warning must come before the contact loss seen in the
bag: a positive lead time (:func:`grasp_state_monitor.supervision.analysis.lead_time`).
"""

from __future__ import annotations

import json
from pathlib import Path

from grasp_state_monitor.bags.writer import EPOCH_NS
from grasp_state_monitor.cli.sim import main as sim_main
from grasp_state_monitor.replay.bag_replay import replay_bag
from grasp_state_monitor.replay.config import topic_map
from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE
from grasp_state_monitor.supervision.analysis import LOSS_OUTCOMES
from grasp_state_monitor.supervision.parameters import config_from_files
import pytest

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'
RATE_HZ = 200.0
#: Coarse slices: the outcome is the exact prediction's.
PLANE = {'plane.k2_steps': 40, 'plane.theta2_steps': 40, 'plane.theta1_step': 0.3}


@pytest.fixture(scope='module')
def replays(tmp_path_factory):
    """Record every 2F-85 scenario with grasp-state-sim and replay it: name -> (truth, result)."""
    out = tmp_path_factory.mktemp('2f85')
    assert sim_main([*GRIPPER_CATALOGUE, '--out', str(out), '--rate', str(RATE_HZ)]) == 0
    runs = {}
    for name, scenario in GRIPPER_CATALOGUE.items():
        start = scenario.start
        truth = json.loads((out / name / 'ground_truth.json').read_text())
        config = config_from_files([CONFIG], {
            **PLANE, 'plane.cache_dir': str(out / 'cache'),
            'right.model.friction': start.friction,
            'right.contact.shape': 'circle', 'right.contact.radius': start.radius})
        runs[name] = truth, replay_bag(out / name / 'bag', config, topic_map(config))
    return runs


@pytest.mark.parametrize('name', sorted(GRIPPER_CATALOGUE))
def test_replayed_2f85_catalogue_bag_predicts_mujocos_outcome(replays, name):
    truth, result = replays[name]
    assert truth['outcome'] == GRIPPER_CATALOGUE[name].expected
    assert result.error is None and result.warnings == []
    summary = result.fingers['right']
    print(f'\n{name}: MuJoCo {truth["outcome"]}, predicted {summary.predicted_outcome} '
          f'(first {summary.initial_predicted_outcome}), lead {summary.lead_time_s}')
    assert summary.predicted_outcome == truth['outcome']
    assert summary.initial_predicted_outcome == truth['outcome']


def test_every_2f85_loss_is_warned_before_the_contact_is_lost(replays):
    lost = {n: r for n, r in replays.items() if r[0]['outcome'] in LOSS_OUTCOMES}
    assert set(lost) == {'robotiq_2f85_input_limit_peeled'}
    assert all(r[0]['outcome'] == 'DISTAL_CONTACT_LOST' for r in lost.values())
    for name, (truth, result) in lost.items():
        summary = result.fingers['right']
        assert summary.first_warning_outcome == 'DISTAL_CONTACT_LOST', name
        assert summary.contact_loss_kind == 'separated'
        # The loss seen in the bag is MuJoCo's (its last touch), to the sample period.
        assert summary.contact_loss_s == pytest.approx(
            truth['time_lost'] + EPOCH_NS * 1e-9, abs=2.0 / RATE_HZ + 1e-3)
        assert summary.lead_time_s is not None and summary.lead_time_s > 0.0
        assert summary.lead_time_s == pytest.approx(
            summary.contact_loss_s - summary.first_warning_s)


def test_stable_2f85_grasps_raise_no_loss_warning(replays):
    for name, (truth, result) in replays.items():
        if truth['outcome'] in LOSS_OUTCOMES:
            continue
        summary = result.fingers['right']
        assert summary.first_warning_s is None, name
        assert summary.contact_loss_s is None and summary.lead_time_s is None, name
