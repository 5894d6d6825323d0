"""Docstrings of the whole package, checked with ament_pep257 (run from the repository root).

The project writes Google-style docstrings, so the check uses pydocstyle's google convention
rather than ament's default (which wants the summary on the second line and numpy-style
section underlines). Missing docstrings (D1xx) are left to ruff, which requires them on the
public API of the package but not on test functions.
"""

from ament_pep257.main import main
import pytest

MISSING_DOCSTRING_CODES = ['D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107']
#: Directories made by tools, not part of the source (.venv and other dot-directories are
#: skipped by ament_pep257 itself).
EXCLUDED = ['build', 'install', 'log']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[
        '--convention', 'google',
        '--add-ignore', *MISSING_DOCSTRING_CODES,
        '--exclude', *EXCLUDED,
        '--', '.',
    ])
    assert rc == 0, 'Found code style errors / warnings'
