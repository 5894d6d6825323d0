"""The grasp-state-demo command: a short run over DDS on loopback, terminal and PNG."""

from __future__ import annotations

import os
from pathlib import Path
import re
import subprocess
import sys

from grasp_state_monitor.cli.demo import build_parser, default_config, FingerScript
from grasp_state_monitor.outcome import Outcome
from grasp_state_monitor.parameters import config_from_overrides, read_parameters_file
from grasp_state_monitor.prediction import predict, predict_grasp
from grasp_state_monitor.supervisor import build_model, PlaneSettings
import pytest

REPO = Path(__file__).resolve().parents[1]


def test_default_config_is_the_bundled_set2() -> None:
    path = default_config()
    assert path.name == 'set2.yaml' and path.is_file()
    args = build_parser().parse_args([])
    assert args.out == Path('demo_output') and args.duration == 10.0
    assert 90 <= args.domain_id <= 101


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


@pytest.mark.ros
def test_demo_runs_and_saves_the_plane_image(tmp_path: Path) -> None:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    env['GRASP_STATE_CACHE'] = str(tmp_path / 'cache')
    out = tmp_path / 'out'
    proc = subprocess.run(
        [sys.executable, '-m', 'grasp_state_monitor.cli.demo', '--out', str(out),
         '--duration', '5'], env=env, capture_output=True, text=True, timeout=90)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    pattern = re.compile(r'\[ *\d+\.\d\d s\] finger +(\w+) +(\w+) +(.*)')
    matches = [pattern.match(line) for line in proc.stdout.splitlines()]
    changes = [[m.group(1), m.group(2)] for m in matches
               if m and not m.group(3).startswith('live:')]
    assert ['OK', 'STABLE_TWO_CONTACT'] in changes
    assert ['ERROR', 'EJECTION_CLOSING'] in changes
    assert changes.index(['OK', 'STABLE_TWO_CONTACT']) < changes.index(
        ['ERROR', 'EJECTION_CLOSING'])
    after = changes[changes.index(['ERROR', 'EJECTION_CLOSING']):]
    assert ['OK', 'STABLE_EQUILIBRIUM'] in after  # the regrasp converges
    assert 'Traceback' not in proc.stderr
    png = out / 'grasp_plane.png'
    assert png.is_file()
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    from PIL import Image

    with Image.open(png) as image:
        assert image.size == (320, 320) and image.mode == 'RGB'
    assert (out / 'grasp_plane_EJECTION_CLOSING.png').is_file()
