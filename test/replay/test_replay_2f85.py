"""A bag of the Menagerie 2F-85 in MuJoCo, replayed on config/robotiq_2f85.yaml.

MuJoCo runs the unmodified Menagerie model (servo replaced by a torque on the right driver, a
sphere fixed against the pad, frictionless: ``-p right.model.friction=0.0``); the bag holds
what the finger's sensors would give, in the Menagerie's joint names (mujoco_2f85.py). The
replay must give MuJoCo's outcome: the slide that ends off the coupler's stop (the coupler
joint below 0) is STABLE_EQUILIBRIUM, the one that ends on it STABLE_TRANSMISSION_STOP, and
the predicted end is where MuJoCo's finger came to rest. These encompassing-mode starts end
stable in MuJoCo and in the prediction, so there is no ejection whose lead time to check.
"""

from __future__ import annotations

import math
from pathlib import Path

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.replay.bag_replay import replay_bag
from grasp_state_monitor.replay.config import topic_map
from grasp_state_monitor.supervision.fields import TIMELINE_COLUMNS
from grasp_state_monitor.supervision.parameters import config_from_files
from mujoco_2f85 import record
import pytest

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'
#: Coarse slices: the outcome is the exact prediction's; the plane serves the frontier test.
OVERRIDES = {'right.model.friction': 0.0, 'plane.k2_steps': 40, 'plane.theta2_steps': 40,
             'plane.theta1_step': 0.3}

# (theta1, k2 (m), theta2, Ta (N m)): distal-only starts off the stop (test_torque_grasp.py).
STARTS = {
    'equilibrium': (0.097, 0.0200, 0.525, 0.5),
    'stop': (-0.096, 0.0356, 0.311, 0.5),
}


@pytest.mark.parametrize('name', sorted(STARTS))
def test_replayed_2f85_bag_gives_mujocos_outcome(tmp_path: Path, name: str) -> None:
    run = record(tmp_path / 'bag', STARTS[name], seconds=0.8, period=0.01)
    assert run.contact
    truth = (Outcome.STABLE_TRANSMISSION_STOP if abs(run.q_coupler) < 1e-3
             else Outcome.STABLE_EQUILIBRIUM)
    assert truth is (Outcome.STABLE_TRANSMISSION_STOP if name == 'stop'
                     else Outcome.STABLE_EQUILIBRIUM)
    config = config_from_files([CONFIG], {**OVERRIDES, 'plane.cache_dir': str(tmp_path)})
    assert config.monitor.fingers[0].planar.friction == 0.0
    result = replay_bag(run.bag, config, topic_map(config))
    assert result.error is None and result.warnings == []
    summary = result.fingers['right']
    assert summary.initial_predicted_outcome == truth.value
    assert summary.predicted_outcome == truth.value
    assert summary.final_outcome == truth.value and summary.final_level == 'OK'
    assert summary.first_warning_s is None and summary.contact_loss_s is None
    assert summary.level_counts.get('ERROR', 0) == 0
    # The first prediction, made at the start, names where MuJoCo's finger came to rest.
    col = {c: i for i, c in enumerate(TIMELINE_COLUMNS)}
    grasp = [r for r in result.rows if r[col['outcome']] == truth.value]
    first, last = grasp[0], grasp[-1]
    # Uncalibrated: the slide's time is unknown at first, then timed from the slide seen.
    times = [r[col['time_to_event_s']] for r in grasp]
    assert math.isnan(times[0]) and last[col['time_to_event_s']] == 0.0
    assert any(t > 0.0 for t in times)
    assert first[col['final_theta2_rad']] == pytest.approx(run.theta2, abs=0.01)
    assert last[col['theta2_rad']] == pytest.approx(run.theta2, abs=1e-6)
    assert first[col['final_k2_over_l2']] * 0.04452 == pytest.approx(run.k2, abs=1e-3)
