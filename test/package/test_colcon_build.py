"""The package builds with colcon and installs where `ros2 run` looks for it.

colcon (colcon-core, colcon-ros, colcon-python-setup-py from requirements.txt) builds this
repository as an ament_python package into a temporary directory: nothing is written into
the repository. The checks are what `ros2 run grasp_state_monitor grasp_state_monitor` needs
(ros2cli itself is not available as a wheel): the executable in lib/<package>, the
package found in the ament index, its share directory with package.xml and config/*.yaml,
and the node starting from the installed executable.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from xml.etree import ElementTree

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = 'grasp_state_monitor'
EXECUTABLES = [
    'grasp_state_monitor', 'grasp-state-plane', 'grasp-state-demo', 'grasp-state-replay',
    'grasp-state-sim', 'grasp_state_guard', 'grasp_state_robotiq', 'grasp_state_tsf85',
]
SITE_PACKAGES = f'lib/python{sys.version_info.major}.{sys.version_info.minor}/site-packages'

pytestmark = pytest.mark.slow


def _source_tree_entries() -> set[str]:
    return {p.name for p in REPO.iterdir()}


@pytest.fixture(scope='module')
def prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build the repository with colcon and return the install prefix of the package."""
    work = tmp_path_factory.mktemp('colcon')
    colcon = Path(sys.executable).with_name('colcon')
    assert colcon.exists(), f'{colcon} is missing: run scripts/setup.sh (requirements.txt)'
    env = dict(os.environ)
    env['COLCON_HOME'] = str(work / 'colcon_home')  # no user defaults (e.g. symlink-install)
    env.pop('AMENT_PREFIX_PATH', None)
    before = _source_tree_entries()
    result = subprocess.run(
        [
            str(colcon), '--log-base', str(work / 'log'),
            'build',
            '--base-paths', str(REPO),
            '--packages-select', PACKAGE,
            '--build-base', str(work / 'build'),
            '--install-base', str(work / 'install'),
        ],
        cwd=work, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f'Finished <<< {PACKAGE}' in result.stdout, result.stdout
    assert _source_tree_entries() == before, 'colcon wrote into the repository'
    return work / 'install' / PACKAGE


def _installed_env(prefix: Path) -> dict[str, str]:
    """Return this process's environment plus what the colcon install's setup script adds."""
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = str(prefix)
    env['PYTHONPATH'] = os.pathsep.join(
        filter(None, [str(prefix / SITE_PACKAGES), env.get('PYTHONPATH')]))
    return env


def _run_python(code: str, prefix: Path) -> str:
    """Run ``code`` with the installed package (not this work tree) on the path."""
    result = subprocess.run(
        [sys.executable, '-c', code], cwd=prefix, env=_installed_env(prefix),
        capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_executables_installed_in_lib_package(prefix: Path):
    lib = prefix / 'lib' / PACKAGE
    for name in EXECUTABLES:
        assert (lib / name).is_file(), f'{lib / name} not installed'
        assert os.access(lib / name, os.X_OK), f'{lib / name} is not executable'


def test_installed_version_is_package_xml_version(prefix: Path):
    version = ElementTree.parse(REPO / 'package.xml').getroot().findtext('version')
    assert version
    egg_info = list((prefix / SITE_PACKAGES).glob(f'{PACKAGE}-*.egg-info'))
    assert [p.name.split('-')[1] for p in egg_info] == [version], 'setup.py and package.xml differ'


def test_ament_index_finds_package_and_share(prefix: Path):
    out = _run_python(
        'import json\n'
        'from ament_index_python.packages import get_package_prefix\n'
        'from ament_index_python.packages import get_package_share_directory\n'
        f'print(json.dumps([get_package_prefix({PACKAGE!r}),'
        f' get_package_share_directory({PACKAGE!r})]))\n',
        prefix)
    found_prefix, share = json.loads(out)
    assert Path(found_prefix) == prefix
    assert Path(share) == prefix / 'share' / PACKAGE
    assert (Path(share) / 'package.xml').read_text() == (REPO / 'package.xml').read_text()
    installed = sorted(p.name for p in (Path(share) / 'config').glob('*.yaml'))
    assert installed == sorted(p.name for p in (REPO / 'config').glob('*.yaml'))
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file()


def test_installed_package_ships_loopback_profile(prefix: Path):
    out = _run_python(
        'from grasp_state_monitor.ros.loopback import loopback_profile_path\n'
        'print(loopback_profile_path())\n',
        prefix)
    profile = Path(out.strip())
    relative = Path(PACKAGE, 'ros', 'resources', 'fastdds_loopback.xml')
    assert profile == prefix / SITE_PACKAGES / relative
    assert profile.read_text() == (REPO / relative).read_text()


@pytest.mark.ros
def test_installed_node_starts_and_stops_on_sigint(prefix: Path):
    params = prefix / 'share' / PACKAGE / 'config' / 'set1.yaml'
    assert params.is_file(), f'{params} not installed'
    # The environment is confined to 127.0.0.1 by conftest.py; the node inherits it.
    node = subprocess.Popen(
        [str(prefix / 'lib' / PACKAGE / PACKAGE), '--ros-args', '--params-file', str(params)],
        cwd=prefix, env=_installed_env(prefix),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(3.0)
    running = node.poll() is None
    if running:
        node.send_signal(signal.SIGINT)
    try:
        stdout, stderr = node.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        node.kill()
        stdout, stderr = node.communicate()
        pytest.fail(f'the node did not stop within 20 s of SIGINT:\n{stderr}')
    assert running, f'the node exited within 3 s (exit code {node.returncode}):\n{stderr}'
    assert node.returncode == 0, stdout + stderr
    assert 'Traceback' not in stderr, stderr


def test_installed_package_predicts_with_its_own_ahead_of_time_kernel(prefix: Path):
    out = _run_python(
        'import json, sys\n'
        'from grasp_state_monitor.core.march import aot\n'
        'from grasp_state_monitor.core.plane.classify import warm_up\n'
        'warm_up()\n'
        "print(json.dumps([aot.status(), 'numba' in sys.modules]))\n",
        prefix)
    status, numba = json.loads(out)
    kernel = prefix / SITE_PACKAGES / PACKAGE / 'core' / 'march'
    assert status.startswith(f'ahead-of-time kernel {kernel}/_aot_kernel.'), status
    assert numba is False
