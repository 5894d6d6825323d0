"""The package's doctests are part of the suite (pyproject.toml: --doctest-modules)."""

import subprocess
import sys


def test_pytest_collects_the_doctests_of_the_package():
    out = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q',
                          '-p', 'no:cacheprovider', 'grasp_state_monitor'],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    items = [line for line in out.stdout.splitlines() if '::' in line]
    assert len(items) >= 11
    assert ('grasp_state_monitor/core/model/statics.py::'
            'grasp_state_monitor.core.model.statics.contact_forces') in items
