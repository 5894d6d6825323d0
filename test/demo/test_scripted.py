"""The scripted finger of the demo and the node benchmark (ROS-free)."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

from grasp_state_monitor.core.march.prediction import predict, predict_grasp
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.demo.scenario import default_config
from grasp_state_monitor.demo.scripted import FingerScript
from grasp_state_monitor.supervision.parameters import config_from_overrides, read_parameters_file
from grasp_state_monitor.supervision.supervisor import build_model, PlaneSettings
import pytest


def test_script_plays_a_grasp_an_ejection_and_a_regrasp(tmp_path: Path) -> None:
    config = config_from_overrides(read_parameters_file(default_config()))
    model = build_model(config.monitor.fingers[0], PlaneSettings(80, 80, str(tmp_path)))
    script = FingerScript(model, 10.0)
    finger, shape = model.finger, model.shape
    grasp = script.sample(1.0)
    assert predict_grasp(finger, shape, grasp.x1, grasp.x2, grasp.theta2).outcome is (
        Outcome.STABLE_TWO_CONTACT)
    lost = script.sample(2.6)
    assert lost.x1 != lost.x1  # NaN: the proximal contact is lost
    assert predict(finger, shape, lost.x2, lost.theta2).outcome is Outcome.EJECTION_CLOSING
    assert lost.theta1_rate < 0.0
    assert script.sample(5.9).x2 != script.sample(5.9).x2  # ejected: no contact
    rest = script.sample(9.5)
    end = predict(finger, shape, rest.x2, rest.theta2)
    assert end.outcome is Outcome.STABLE_EQUILIBRIUM and end.travel < 1e-3


FLOOR_SCRIPT = r"""
import sys
import importlib
name = sys.argv[1]
importlib.import_module(name)
ours = sorted({m.split('.')[1] for m in sys.modules
               if m.startswith('grasp_state_monitor.') and m.count('.') >= 1})
others = sorted(m for m in ('rclpy', 'rosbags', 'matplotlib', 'mujoco') if m in sys.modules)
print(' '.join(ours), '|', ' '.join(others))
"""


@pytest.mark.parametrize('module, floors, libraries', [
    ('grasp_state_monitor.demo.scripted', 'core demo errors supervision', ''),
    ('grasp_state_monitor.supervision.analysis', 'conventions core errors supervision', ''),
    ('grasp_state_monitor.bags.salvage', 'bags errors', ''),
])
def test_moved_modules_load_only_the_floors_below_them(module, floors, libraries):
    out = subprocess.run([sys.executable, '-c', FLOOR_SCRIPT, module], capture_output=True,
                         text=True, check=True, timeout=120)
    assert out.stdout.split('|')[0].split() == floors.split()
    assert out.stdout.split('|')[1].split() == libraries.split()
