"""The README stays true to the code: parameters, executables, topics and the CI command."""

from pathlib import Path
import re

from grasp_state_monitor.supervision import parameters

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / 'README.md').read_text()
#: The README and the documentation pages under docs/ (where new pages go).
DOCS = '\n'.join([README, *(p.read_text() for p in sorted((ROOT / 'docs').glob('*.md')))])


def test_every_parameter_is_in_the_parameter_table():
    rows = parameters.table_rows()
    assert len(rows) > 20
    missing = [name for name, *_ in rows if f'| `{name}` |' not in README]
    assert missing == []


def test_parameter_rows_in_the_table_match_the_code():
    """Type, default, rule and meaning of every row are the code's own words."""
    for name, kind, default, rule, meaning in parameters.table_rows():
        row = next(line for line in README.splitlines() if line.startswith(f'| `{name}` |'))
        assert row == f'| `{name}` | {kind} | `{default}` | {rule} | {meaning} |', row


def test_every_console_script_is_documented():
    setup = (ROOT / 'setup.py').read_text()
    scripts = re.findall(r"'([\w-]+) = grasp_state_monitor\.", setup)
    assert 'grasp_state_monitor' in scripts and 'grasp-state-plane' in scripts
    assert [s for s in scripts if s not in DOCS] == []


def test_ci_runs_the_readme_test_command():
    lines = [line.strip() for line in (ROOT / '.ci' / 'run').read_text().splitlines()
             if line.strip() and not line.lstrip().startswith('#')]
    assert lines[-1] == 'bash scripts/test.sh'
    assert 'bash scripts/test.sh' in README
    assert 'bash scripts/demo.sh' in README


def test_output_topics_are_documented():
    node = (ROOT / 'grasp_state_monitor' / 'ros' / 'node.py').read_text()
    topics = set(re.findall(r"f'~/\{name\}/(\w+)'", node))
    assert {'outcome', 'grasp_state', 'grasp_plane'} <= topics
    assert [t for t in topics if f'~/<finger>/{t}' not in DOCS] == []


def test_the_paper_is_cited():
    assert 'Grasp-state plane analysis of two-phalanx underactuated' in README
    assert 'Mechanism and Machine Theory' in README


def test_documented_loopback_environment_is_the_one_the_package_sets():
    """The shell lines that confine DDS by hand set what confine_dds_to_loopback sets."""
    import os

    from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

    saved = dict(os.environ)
    try:
        confine_dds_to_loopback(7)
        expected = os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
    finally:
        os.environ.clear()
        os.environ.update(saved)
    docs = {'README.md': README,
            'docs/analyse_your_own_bags.md': (ROOT / 'docs' / 'analyse_your_own_bags.md'
                                              ).read_text(encoding='utf-8')}
    for name, text in docs.items():
        found = re.findall(r'ROS_AUTOMATIC_DISCOVERY_RANGE=(\w+)', text)
        assert found and set(found) == {expected}, (name, found)


def test_every_guard_parameter_is_in_the_grasp_guard_section():
    from grasp_state_monitor.supervision import guard_policy

    section = README.partition('### Grasp guard')[2].partition('\n## ')[0]
    assert section, 'README has no "### Grasp guard" section'
    # ... and the guard's rows that a documentation page under docs/ adds.
    section += ''.join(page.partition('### Grasp guard')[2].partition('\n## ')[0]
                       for page in DOCS.split('\n# ')[1:])
    missing = [f'`{name}`' for name, kind, default, *_ in guard_policy.table_rows()
               if f'| `{name}` | {kind} | `{default}` |' not in section]
    assert missing == []
