"""A build without a C compiler installs the package without the ahead-of-time kernel.

numba's pycc needs the C compiler that numpy's build tools find; without one (``CC`` and
``LDSHARED`` pointing at a program that fails), ``setup.py`` says why it builds no extension
and builds the rest, and the package compiles the march on demand at run time instead.
"""

from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


def _copy(target: Path) -> None:
    shutil.copy(REPO / 'setup.py', target)
    for folder in ('grasp_state_monitor', 'resource', 'config'):
        shutil.copytree(REPO / folder, target / folder,
                        ignore=shutil.ignore_patterns('__pycache__', '*.so'))


def test_a_build_without_a_c_compiler_builds_no_extension_and_says_why(tmp_path):
    _copy(tmp_path)
    env = {'PATH': '/usr/bin:/bin', 'CC': '/bin/false', 'LDSHARED': '/bin/false',
           'HOME': str(tmp_path)}
    out = subprocess.run([sys.executable, 'setup.py', '-q', 'build_ext', '--inplace'],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert 'grasp_state_monitor: no ahead-of-time kernel' in out.stderr
    assert 'compiler' in out.stderr
    assert not list((tmp_path / 'grasp_state_monitor' / 'core' / 'march').glob('_aot_kernel*'))
