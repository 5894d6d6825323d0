"""The README stays true and short: the paper, the two commands, the CI command, the tools.

The reference moved to the documentation site (docs/); test_docs.py checks its generated
tables and the shell lines it gives.
"""

from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / 'README.md').read_text(encoding='utf-8')
#: The README is the front page: what it is, two commands, a tour and links (about 300 lines).
MAX_README_LINES = 320


def test_the_paper_is_cited():
    assert 'Grasp-state plane analysis of two-phalanx underactuated' in README
    assert 'Mechanism and Machine Theory' in README
    assert 'Birglen and C. M. Gosselin' in README


def test_ci_runs_the_readme_test_command():
    lines = [line.strip() for line in (ROOT / '.ci' / 'run').read_text().splitlines()
             if line.strip() and not line.lstrip().startswith('#')]
    assert lines[-1] == 'bash scripts/test.sh'
    assert 'bash scripts/test.sh' in README
    assert 'bash scripts/demo.sh' in README


def test_the_test_command_builds_the_docs_with_warnings_as_errors():
    script = (ROOT / 'scripts' / 'test.sh').read_text()
    build = [line for line in script.splitlines() if 'sphinx-build' in line
             and not line.lstrip().startswith(('#', 'echo'))]
    assert len(build) == 1 and ' -W ' in build[0] and ' docs ' in build[0], build
    assert 'docs_rc' in script.rpartition('if [')[2]  # its exit status counts


def test_every_console_script_is_in_the_readme():
    setup = (ROOT / 'setup.py').read_text()
    scripts = re.findall(r"'([\w-]+) = grasp_state_monitor\.", setup)
    assert 'grasp_state_monitor' in scripts and 'grasp-state-plane' in scripts
    assert [s for s in scripts if f'| `{s}` |' not in README] == []


def test_the_readme_stays_short():
    assert len(README.splitlines()) <= MAX_README_LINES
