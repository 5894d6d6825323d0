"""The documentation site tells what the code does: generated tables, shell lines, paths.

The site's pages are read with the site's own conf.py and extensions (docs/_ext) by Sphinx
in this process, the API pages left out (scripts/test.sh builds the whole site with warnings
as errors); the tests read the tables of the resulting doctrees.
"""

from __future__ import annotations

from collections.abc import Iterator
import io
import os
from pathlib import Path
import re
import sys

from docutils import nodes
import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / 'docs'
#: myst-parser 5.2 reads an attribute that Sphinx 9 deprecates (its own warning, not ours).
pytestmark = pytest.mark.filterwarnings(
    "ignore:'myst_parser.sphinx_ext.myst_refs.MystReferenceResolver.app' is deprecated")
#: The pages that are read as Markdown: the README and every page of the site.
PAGES = [ROOT / 'README.md', *sorted(DOCS.glob('*.md'))]


class Site:
    """The doctrees of the site's pages and the warnings of reading them."""

    def __init__(self, app: object, warnings: str) -> None:
        self.app = app
        self.warnings = warnings

    def tables(self, page: str) -> list[list[tuple[str, ...]]]:
        """Return the tables of ``page``, each as rows of cell texts, header first."""
        doctree = self.app.env.get_doctree(page)  # type: ignore[attr-defined]
        return [[tuple(entry.astext() for entry in row.children)
                 for row in table.findall(nodes.row)]
                for table in doctree.findall(nodes.table)]

    def rows(self, page: str, header: tuple[str, ...]) -> list[tuple[str, ...]]:
        """Return the body rows of every table of ``page`` with ``header``, in page order."""
        return [row for table in self.tables(page) if table[0] == header for row in table[1:]]


@pytest.fixture(scope='module')
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Site]:
    """Read every page of docs/ but the API reference (a dummy build, no output files)."""
    from sphinx.application import Sphinx
    from sphinx.util.docutils import docutils_namespace, patch_docutils

    out = tmp_path_factory.mktemp('docs')
    warnings = io.StringIO()
    saved_path = list(sys.path)
    try:  # as sphinx-build does: the roles and directives registered stay in the build
        with patch_docutils(str(DOCS)), docutils_namespace():
            app = Sphinx(str(DOCS), str(DOCS), str(out / 'dummy'), str(out / 'doctrees'),
                         'dummy', status=None, warning=warnings, freshenv=True,
                         confoverrides={'exclude_patterns': ['_build', 'api']})
            app.build()
        yield Site(app, warnings.getvalue())
    finally:
        sys.path[:] = saved_path


PARAMETER_HEADER = ('parameter', 'type', 'default', 'rule', 'meaning')
TOPIC_HEADER = ('topic', 'in/out', 'type', 'QoS', 'meaning')


def test_every_parameter_is_in_the_parameter_tables_as_the_code_gives_it(site: Site) -> None:
    from grasp_state_monitor.supervision import parameters

    rows = parameters.table_rows()
    assert len(rows) > 20
    shown = site.rows('parameters', PARAMETER_HEADER)
    assert sorted(shown) == sorted(rows)  # every row once, each cell the code's own words


def test_every_guard_parameter_is_in_the_guard_page(site: Site) -> None:
    from grasp_state_monitor.supervision import guard_policy

    rows = guard_policy.table_rows()
    assert len(rows) > 10
    assert site.rows('guard', PARAMETER_HEADER) == rows


def test_no_parameter_is_left_out_of_the_site(site: Site) -> None:
    assert 'parameters that no parameter-table' not in site.warnings


def test_the_completeness_check_names_a_parameter_left_out() -> None:
    sys.path.insert(0, str(DOCS / '_ext'))
    try:
        from gsm_tables import missing_parameters, parameter_rows
    finally:
        sys.path.remove(str(DOCS / '_ext'))
    every = {(node, name) for node in ('monitor', 'guard', 'bridge')
             for name, *_ in parameter_rows(node)}
    assert missing_parameters(every) == []
    assert missing_parameters(every - {('guard', 'enabled')}) == ['guard: enabled']


def test_the_topic_tables_are_the_nodes_topic_tables(site: Site) -> None:
    from grasp_state_monitor.ros.topics import (
        BRIDGE_TOPICS,
        GUARD_TOPICS,
        MONITOR_TOPICS,
        TACTILE_TOPICS,
    )

    for page, table in (('node', MONITOR_TOPICS + TACTILE_TOPICS), ('guard', GUARD_TOPICS),
                        ('robotiq_bridge', BRIDGE_TOPICS)):
        shown = site.rows(page, TOPIC_HEADER)
        assert [(name, way, kind, qos) for name, way, kind, qos, _ in shown] == [
            (t.name, t.direction, t.type_name, t.qos_text) for t in table]
    names = [row[0] for row in site.rows('node', TOPIC_HEADER)]
    assert {'~/<finger>/outcome', '~/<finger>/grasp_state', '~/<finger>/grasp_plane'} <= set(
        names)


def test_every_report_field_and_outcome_is_in_a_table(site: Site) -> None:
    from grasp_state_monitor.core.outcome import Outcome
    from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS, REPORT_FIELDS

    fields = site.rows('node', ('report field', 'diagnostic key', 'timeline.csv column',
                                'grasp_state index'))
    assert [row[0] for row in fields] == [f.attr for f in REPORT_FIELDS]
    assert {row[1] for row in fields} - {''} == set(DIAGNOSTIC_KEYS.values())
    outcomes = site.rows('paper', ('outcome', 'code', 'stable', 'meaning'))
    assert [row[0] for row in outcomes] == [o.value for o in Outcome] + ['NO_CONTACT', 'STALE',
                                                                         'NOT_CLOSING']
    assert all(row[3] for row in outcomes)  # each with the code's description


def test_the_floor_table_is_the_floor_tests(site: Site) -> None:
    from test_floors import FLOORS

    floors = site.rows('architecture', ('floor', 'part', 'what it holds', 'modules',
                                        'may import'))
    assert len(floors) == len(FLOORS)
    core = next(row for row in floors if row[1] == 'core/')
    assert core[0] == f"{FLOORS['core']:g}" and 'outcome' in core[3].split(', ')
    model = next(row for row in floors if row[1] == 'core/model/')
    assert model[0] == f"{FLOORS['core.model']:g}" and 'statics' in model[3].split(', ')
    sim = next(row for row in floors if row[1] == 'sim/')
    assert sim[4] == 'conventions, errors only'


def test_documented_loopback_environment_is_the_one_the_package_sets() -> None:
    """The shell lines that confine DDS by hand set what confine_dds_to_loopback sets."""
    from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

    saved = dict(os.environ)
    try:
        confine_dds_to_loopback(7)
        expected = os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
    finally:
        os.environ.clear()
        os.environ.update(saved)
    found = {page.name: re.findall(r'ROS_AUTOMATIC_DISCOVERY_RANGE=(\w+)',
                                   page.read_text(encoding='utf-8')) for page in PAGES}
    assert found['analyse_your_own_bags.md']
    assert {name: set(values) for name, values in found.items() if values} == {
        name: {expected} for name, values in found.items() if values}


def test_every_path_the_pages_name_exists() -> None:
    """Repository paths in code spans, module paths and relative links point at files."""
    in_repo = re.compile(r'`((?:test|scripts|bench|config|docs|grasp_state_monitor)/[\w./-]*)`')
    in_package = re.compile(
        r'`((?:core|supervision|bags|viz|sim|replay|ros|validation|demo|cli)/[\w/]*(?:\.py)?)`')
    link = re.compile(r'\]\(([^)\s]+)\)')
    missing, named = [], 0
    for page in PAGES:
        text = page.read_text(encoding='utf-8')
        paths = [ROOT / p for p in in_repo.findall(text)]
        paths += [ROOT / 'grasp_state_monitor' / p for p in in_package.findall(text)]
        paths += [page.parent / target.partition('#')[0] for target in link.findall(text)
                  if not re.match(r'[a-z]+:|#', target)]
        named += len(paths)
        missing += [f'{page.name}: {p.relative_to(ROOT)}' for p in paths if not p.exists()]
    assert named > 100
    assert missing == []


def test_every_console_script_is_named_in_the_readme_or_the_docs() -> None:
    setup = (ROOT / 'setup.py').read_text()
    scripts = re.findall(r"'([\w-]+) = grasp_state_monitor\.", setup)
    assert len(scripts) >= 8
    text = '\n'.join(page.read_text(encoding='utf-8') for page in PAGES)
    assert [s for s in scripts if f'`{s}' not in text] == []


def test_the_progress_delay_is_documented_with_its_default() -> None:
    from grasp_state_monitor.replay.fleet import PROGRESS_DELAY_S

    page = (DOCS / 'analyse_your_own_bags.md').read_text(encoding='utf-8')
    said = re.search(r'`GRASP_STATE_PROGRESS_DELAY` seconds, an environment variable\s+'
                     r'\(default ([\d.]+);', page)
    assert said and float(said[1]) == PROGRESS_DELAY_S
