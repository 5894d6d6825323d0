"""Every entry point gives the same verdict on a parameter file.

The node (``--params-file``), the replay (``load_config``), the demo (``--config``) and
``grasp-state-plane`` (``--config``) read parameter files with the one reader,
:func:`~grasp_state_monitor.supervision.parameters.config_from_files`. Each case below was a
disagreement between two readers: one refused the file, the other ran on defaults.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import os
from pathlib import Path
import subprocess
import sys

from grasp_state_monitor.cli import plane
from grasp_state_monitor.replay.bag_replay import load_config, ReplayError
from grasp_state_monitor.supervision.parameters import config_from_files, ParameterError
import pytest

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
SET1 = (REPO / 'config' / 'set1.yaml').read_text()


def _without(key: str) -> str:
    """Set 1 without the first line that gives ``key``."""
    lines = SET1.splitlines(keepends=True)
    index = next(i for i, line in enumerate(lines) if line.strip().startswith(f'{key}:'))
    return ''.join(lines[:index] + lines[index + 1:])


#: name -> (file content, what every entry point says).
CASES = {
    'no_l1': (_without('l1'),
              'finger.model.l1: missing: a parameter file must give it'),
    'no_l2': (_without('l2'),
              'finger.model.l2: missing: a parameter file must give it'),
    'no_c': (_without('c'),
             'finger.model.transmission.c: missing: a linkage transmission needs it'),
    'empty': ('', 'not a ROS 2 parameter file'),
    'comments_only': ('# nothing here\n', 'not a ROS 2 parameter file'),
    'other_node': (SET1.replace('grasp_state_monitor:', 'other_node:', 1),
                   "no section for node 'grasp_state_monitor' or '/**' (the file has: "
                   'other_node)'),
    'twice': (SET1.replace('fingers: [finger]', 'fingers: [finger, finger]'),
              "fingers: finger name 'finger' appears twice"),
    'typo': (SET1 + '      joints: {proximl: j1}\n',
             'finger.joints.proximl: unknown parameter (did you mean finger.joints.proximal?)'),
}


@pytest.fixture(scope='module')
def files(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp('verdicts')
    out = {}
    for name, (text, _) in CASES.items():
        out[name] = folder / f'{name}.yaml'
        out[name].write_text(text)
    return out


def _env() -> dict[str, str]:
    env = dict(os.environ)  # conftest.py confined DDS to loopback in this environment
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    return env


def _run(argv: list[str]) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, '-m', *argv], env=_env(), capture_output=True,
                          text=True, timeout=90, cwd=REPO)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.fixture(scope='module')
def processes(files: dict[str, Path], tmp_path_factory) -> dict[tuple[str, str], tuple]:
    """Run the node and the demo on every file (three at a time)."""
    out = tmp_path_factory.mktemp('demo')
    domain = os.environ['ROS_DOMAIN_ID']
    runs = {}
    for name, path in files.items():
        runs[('node', name)] = ['grasp_state_monitor.ros.node', '--ros-args', '--params-file',
                                str(path)]
        runs[('demo', name)] = ['grasp_state_monitor.cli.demo', '--scripted', '--config',
                                str(path), '--out', str(out / name), '--domain-id', domain]
    with ThreadPoolExecutor(max_workers=3) as pool:
        results = dict(zip(runs, pool.map(_run, runs.values()), strict=True))
    return results


@pytest.mark.parametrize('name', CASES)
def test_every_entry_point_refuses_with_the_same_message(capsys, files, processes,
                                                         name: str) -> None:
    path = files[name]
    message = f'{path}: {CASES[name][1]}'
    with pytest.raises(ParameterError) as reader:
        config_from_files([path])
    assert str(reader.value).startswith(message)

    with pytest.raises(ReplayError) as replay:
        load_config(path)
    assert str(replay.value) == str(reader.value)

    code = plane.main(['--config', str(path), '--no-cache', '--json'])
    out, err = capsys.readouterr()
    assert (code, out) == (2, '')
    assert err == f'{plane.PROG}: error: {reader.value}\n'

    code, output = processes[('node', name)]
    assert code == 1, output
    assert f'refusing to start: {reader.value}' in output
    assert 'Traceback' not in output

    code, output = processes[('demo', name)]
    assert code == 1, output
    assert f'grasp-state-demo: {reader.value}' in output
    assert 'Traceback' not in output


def test_the_shipped_files_are_accepted_everywhere(capsys, tmp_path: Path) -> None:
    for path in sorted((REPO / 'config').glob('*.yaml')):
        config = config_from_files([path])
        assert load_config(path) == config
        code = plane.main(['--config', str(path), '--no-cache', '--json', '--k2-steps', '20',
                           '--theta2-steps', '20'])
        assert code == 0, capsys.readouterr().err
    capsys.readouterr()
