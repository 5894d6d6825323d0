"""Code style of the whole package, checked with ament_flake8 (run from the repository root)."""

from ament_flake8.main import main_with_errors
import pytest

#: Directories made by tools, not part of the source (.venv and other dot-directories are
#: skipped by ament_flake8 itself).
EXCLUDED = ['build', 'install', 'log']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=['--exclude', *EXCLUDED])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
