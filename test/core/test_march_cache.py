"""numba's cache of the compiled march: in the source tree, or the user's cache when read-only.

A copy of the package whose march folder cannot hold a ``__pycache__`` (a file of that name
stands there: no process, root included, can create the folder, as in a read-only install)
puts its compiled code under ``$XDG_CACHE_HOME/grasp_state_monitor/numba``; a second process
loads it from there instead of compiling. ``NUMBA_CACHE_DIR`` wins over both.
"""

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

from grasp_state_monitor.core.march import cache
import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'grasp_state_monitor'

#: One small compiled function of the kernel, called once; prints where its cache lives
#: and whether it was loaded from there.
SCRIPT = r"""
import json
import math

import numpy as np
from grasp_state_monitor.core.march import cache, kernel

c = np.zeros(kernel.HEADER)
c[kernel.LPSI] = 0.5
kernel.two_sided(0.3, 0.0, 1.0)
stats = kernel.two_sided.stats
print(json.dumps({'location': str(cache.location()), 'hits': sum(stats.cache_hits.values()),
                  'misses': sum(stats.cache_misses.values()),
                  'file': kernel.__file__}))
"""


def run(copy: Path, env: dict[str, str]) -> dict:
    """Run :data:`SCRIPT` on the copied package; return what it printed."""
    full = {**os.environ, **env, 'PYTHONPATH': str(copy)}
    out = subprocess.run([sys.executable, '-c', SCRIPT], env=full, capture_output=True,
                         text=True, timeout=300, check=True, cwd=copy)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.fixture
def read_only_copy(tmp_path: Path) -> Path:
    """Return a copy of the package whose march folder cannot hold a ``__pycache__``."""
    copy = tmp_path / 'site'
    shutil.copytree(PACKAGE, copy / 'grasp_state_monitor',
                    ignore=shutil.ignore_patterns('__pycache__'))
    (copy / 'grasp_state_monitor' / 'core' / 'march' / '__pycache__').write_text('')
    return copy


def test_a_read_only_install_caches_in_the_users_cache_and_loads_from_it(tmp_path: Path,
                                                                         read_only_copy: Path):
    env = {'XDG_CACHE_HOME': str(tmp_path / 'xdg'), 'NUMBA_CACHE_DIR': ''}
    first = run(read_only_copy, env)
    assert first['file'].startswith(str(read_only_copy))
    where = Path(first['location'])
    assert where.is_relative_to(tmp_path / 'xdg' / 'grasp_state_monitor' / 'numba')
    assert (first['misses'], first['hits']) == (1, 0)
    assert any(where.glob('kernel.two_sided-*.nbi'))
    second = run(read_only_copy, env)
    assert (second['misses'], second['hits']) == (0, 1)    # loaded, not compiled


def test_numba_cache_dir_wins(tmp_path: Path, read_only_copy: Path):
    env = {'XDG_CACHE_HOME': str(tmp_path / 'xdg'), 'NUMBA_CACHE_DIR': str(tmp_path / 'nb')}
    got = run(read_only_copy, env)
    assert Path(got['location']).is_relative_to(tmp_path / 'nb')
    assert any(Path(got['location']).glob('kernel.two_sided-*.nbi'))
    assert not (tmp_path / 'xdg').exists()


def test_a_writable_tree_caches_next_to_the_source():
    assert cache.location() == cache.KERNEL_FILE.parent / '__pycache__'


def test_the_user_cache_folder_follows_xdg(monkeypatch, tmp_path: Path):
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    assert cache.user_cache_dir() == tmp_path / 'grasp_state_monitor' / 'numba'
    monkeypatch.delenv('XDG_CACHE_HOME')
    assert cache.user_cache_dir() == Path.home() / '.cache' / 'grasp_state_monitor' / 'numba'
