"""Tables of the documentation generated from the code at build time, never written by hand.

Directives (MyST: ```` ```{parameter-table} ````):

* ``parameter-table``: the monitor's parameters (:func:`~grasp_state_monitor.supervision.
  parameters.table_rows`) or, with ``:node: guard``, the guard's (``guard_policy``); rows
  chosen by ``:select:`` and ``:exclude:`` (name patterns, ``fnmatch``). After reading, the
  build warns (an error under ``-W``) about any parameter that no table of the site shows.
* ``topic-table``: the topics of the monitor or, with ``:node: guard``, of the guard
  (:mod:`grasp_state_monitor.ros.topics`, checked against the live nodes by a test).
* ``report-field-table``: where each field of a finger report goes: diagnostic key, timeline
  column, ``grasp_state`` index (:data:`~grasp_state_monitor.supervision.fields.
  REPORT_FIELDS`).
* ``outcome-table``: the outcome vocabulary with the code's own descriptions (the docstrings
  of :class:`~grasp_state_monitor.core.outcome.Outcome`'s members), and the node's two
  outcomes of its own.
* ``floor-table``: the layers of the package as ``test/package/test_floors.py`` enforces them
  (its ``FLOORS`` and ``ONLY``), with each part's summary line and modules.
* ``error-table``: every exception type defined in the package, its bases and summary.
* ``bench-table``: the modules of ``bench/`` with the first line of their docstrings.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Iterable, Sequence
import fnmatch
import importlib
import inspect
from pathlib import Path
import pkgutil
import re
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

PACKAGE = 'grasp_state_monitor'
logger = logging.getLogger(__name__)

#: A cell: plain text in which `backticks` mark code, or a ``nodes.Node`` as it is.
Cell = str | nodes.Node


def inline(text: str) -> list[nodes.Node]:
    """Return the nodes of ``text``: `backticked` spans as literals, the rest as text.

    A reST literal (two backticks on each side, as in docstrings) counts as one span.
    """
    parts = re.split(r'`([^`]*)`', re.sub(r'``(.+?)``', r'`\1`', text))
    return [nodes.literal(p, p) if i % 2 else nodes.Text(p)
            for i, p in enumerate(parts) if p]


def code(text: str) -> nodes.Node:
    """Return ``text`` as one literal."""
    return nodes.literal(text, text)


def table(header: Sequence[str], rows: Iterable[Sequence[Cell]]) -> nodes.table:
    """Return a docutils table of ``header`` and ``rows``."""
    body = [_row(r) for r in rows]
    tgroup = nodes.tgroup(cols=len(header))
    tgroup += [nodes.colspec(colwidth=_width(h, body, i)) for i, h in enumerate(header)]
    tgroup += nodes.thead('', _row(header))
    tgroup += nodes.tbody('', *body)
    return nodes.table('', tgroup, classes=['gsm-generated'])


def _width(title: str, body: Sequence[nodes.row], column: int) -> int:
    """Return a column's width in characters (the text builder's; HTML sizes itself)."""
    widest = max([len(title), *(len(r.children[column].astext()) for r in body)])
    return max(min(widest, 48), 4)


def _row(cells: Sequence[Cell]) -> nodes.row:
    row = nodes.row()
    for cell in cells:
        content = [cell] if isinstance(cell, nodes.Node) else inline(cell)
        row += nodes.entry('', nodes.paragraph('', '', *content))
    return row


# -- parameters ------------------------------------------------------------------------------


def parameter_rows(node: str) -> list[tuple[str, str, str, str, str]]:
    """Return the parameter table of ``node`` (monitor, guard, bridge) as the code gives it."""
    if node == 'bridge':
        from grasp_state_monitor.robotiq import settings
        return settings.table_rows()
    if node == 'guard':
        from grasp_state_monitor.supervision import guard_policy
        return guard_policy.table_rows()
    from grasp_state_monitor.supervision import parameters
    return parameters.table_rows()


def _patterns(text: str | None) -> list[str]:
    return text.split() if text else []


def _node_option(text: str | None) -> str:
    return directives.choice(text or 'monitor', ('monitor', 'guard', 'bridge'))


class ParameterTable(SphinxDirective):
    """The rows of a node's parameter table whose names match ``:select:`` (default all)."""

    option_spec: ClassVar[dict[str, Callable[[str | None], Any]]] = {
        'node': _node_option, 'select': directives.unchanged, 'exclude': directives.unchanged}

    def run(self) -> list[nodes.Node]:
        """Return the table, and record which parameters it shows."""
        node = self.options.get('node', 'monitor')
        select = _patterns(self.options.get('select')) or ['*']
        exclude = _patterns(self.options.get('exclude'))
        rows = [r for r in parameter_rows(node)
                if any(fnmatch.fnmatchcase(r[0], p) for p in select)
                and not any(fnmatch.fnmatchcase(r[0], p) for p in exclude)]
        if not rows:
            logger.warning(f'parameter-table selects no parameter of the {node}',
                           location=self.get_location())
        shown = _shown(self.env).setdefault(self.env.docname, set())
        shown.update((node, name) for name, *_ in rows)
        return [table(('parameter', 'type', 'default', 'rule', 'meaning'),
                      [(code(n), kind, code(default), rule, meaning)
                       for n, kind, default, rule, meaning in rows])]


def _shown(env: BuildEnvironment) -> dict[str, set[tuple[str, str]]]:
    """Return ``{docname: {(node, parameter)}}`` of the tables read so far."""
    if not hasattr(env, 'gsm_parameters_shown'):
        env.gsm_parameters_shown = {}
    shown: dict[str, set[tuple[str, str]]] = env.gsm_parameters_shown
    return shown


def _purge(app: Sphinx, env: BuildEnvironment, docname: str) -> None:
    _shown(env).pop(docname, None)


def _merge(app: Sphinx, env: BuildEnvironment, docnames: Any,
           other: BuildEnvironment) -> None:
    _shown(env).update(_shown(other))


def missing_parameters(shown: Iterable[tuple[str, str]]) -> list[str]:
    """Return ``'node: name'`` of every parameter that is not in ``shown``."""
    seen = set(shown)
    return [f'{node}: {name}' for node in ('monitor', 'guard', 'bridge')
            for name, *_ in parameter_rows(node) if (node, name) not in seen]


def _check_every_parameter_shown(app: Sphinx, env: BuildEnvironment) -> None:
    shown = set().union(*_shown(env).values())
    missing = missing_parameters(shown)
    if missing:
        logger.warning('parameters that no parameter-table of the site shows: '
                       + ', '.join(missing), type='gsm', subtype='parameters')


# -- topics, report fields, outcomes ---------------------------------------------------------


def _topic_node_option(text: str | None) -> str:
    return directives.choice(text or 'monitor', ('monitor', 'guard', 'bridge', 'tactile'))


class TopicTable(SphinxDirective):
    """The topics of the monitor (default), guard, bridge, or a tactile finger's inputs."""

    option_spec: ClassVar[dict[str, Callable[[str | None], Any]]] = {
        'node': _topic_node_option}

    def run(self) -> list[nodes.Node]:
        """Return the table of the node's topics."""
        from grasp_state_monitor.ros import topics
        node = self.options.get('node', 'monitor')
        rows = []
        table_of = {'monitor': topics.MONITOR_TOPICS, 'guard': topics.GUARD_TOPICS,
                    'bridge': topics.BRIDGE_TOPICS, 'tactile': topics.TACTILE_TOPICS}
        for t in table_of[node]:
            meaning = t.meaning + (f'; the name is the parameter `{t.parameter}`'
                                   if t.parameter else '')
            rows.append((code(t.name), t.direction, t.type_name, t.qos_text, meaning))
        return [table(('topic', 'in/out', 'type', 'QoS', 'meaning'), rows)]


class ReportFieldTable(SphinxDirective):
    """Each report field and its three forms: diagnostic key, timeline column, array index."""

    def run(self) -> list[nodes.Node]:
        """Return the table of :data:`REPORT_FIELDS`, in its order."""
        from grasp_state_monitor.supervision.fields import REPORT_FIELDS

        def maybe(text: object) -> Cell:
            return code(str(text)) if text not in ('', None) else ''

        rows = [(code(f.attr), maybe(f.key), maybe(f.column), maybe(f.state_index))
                for f in REPORT_FIELDS]
        return [table(('report field', 'diagnostic key', 'timeline.csv column',
                       'grasp_state index'), rows)]


def attribute_docs(module: str) -> dict[tuple[str, str], str]:
    """Return the documentation comments and strings of a module's attributes, joined."""
    docs = ModuleAnalyzer.for_module(module).find_attr_docs()
    return {key: ' '.join(line.strip() for line in lines if line.strip())
            for key, lines in docs.items()}


def outcome_rows() -> list[tuple[str, str, str, str]]:
    """Return ``(outcome, code, stable, meaning)`` of every outcome, the node's three last."""
    from grasp_state_monitor.core.outcome import Outcome
    from grasp_state_monitor.supervision import report

    core = attribute_docs('grasp_state_monitor.core.outcome')
    rows = [(o.value, str(o.code), 'yes' if o.is_stable else 'no', core[('Outcome', o.name)])
            for o in Outcome]
    node = attribute_docs('grasp_state_monitor.supervision.report')
    rows += [(name, str(getattr(report, f'{name}_CODE')), '-', node[('', name)])
             for name in (report.NO_CONTACT, report.STALE, report.NOT_CLOSING)]
    return rows


class OutcomeTable(SphinxDirective):
    """The outcome vocabulary: the core's outcomes, then the node's three."""

    def run(self) -> list[nodes.Node]:
        """Return the table of outcomes with the code's descriptions."""
        rows = [(code(name), number, stable, meaning)
                for name, number, stable, meaning in outcome_rows()]
        return [table(('outcome', 'code', 'stable', 'meaning'), rows)]


# -- floors and errors -----------------------------------------------------------------------


def _literal(node: ast.expr) -> Any:
    """Evaluate a literal, or ``frozenset({...})`` of one."""
    if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'frozenset':
        return frozenset(ast.literal_eval(node.args[0]) if node.args else ())
    if isinstance(node, ast.Dict):
        return {ast.literal_eval(k): _literal(v) for k, v in zip(node.keys, node.values,
                                                                 strict=True) if k}
    return ast.literal_eval(node)


def floor_rules(source: str) -> tuple[dict[str, float], dict[str, frozenset[str]]]:
    """Return ``FLOORS`` and ``ONLY`` as assigned in the floor test's ``source``."""
    found: dict[str, Any] = {}
    for stmt in ast.parse(source).body:
        target = getattr(stmt, 'target', None)
        if (isinstance(stmt, ast.AnnAssign) and isinstance(target, ast.Name)
                and target.id in ('FLOORS', 'ONLY') and stmt.value is not None):
            found[target.id] = _literal(stmt.value)
    return found['FLOORS'], found.get('ONLY', {})


def summary(obj: Any) -> str:
    """Return the first line of an object's docstring."""
    return (inspect.getdoc(obj) or '').partition('\n')[0]


def _modules_of(name: str, parts: Iterable[str] = ()) -> str:
    """Return the modules under package ``name``, relative to it, or '' for a module.

    Modules of a subpackage that is a part of its own (``parts``, dotted under the package:
    the core's steps) are that part's row, not this one's.
    """
    module = importlib.import_module(name)
    if not hasattr(module, '__path__') or name == PACKAGE:
        return ''
    own = [f'{PACKAGE}.{p}' for p in parts if p and f'{PACKAGE}.{p}'.startswith(name + '.')]
    walk = pkgutil.walk_packages(module.__path__, prefix=f'{name}.')
    return ', '.join(sorted(i.name[len(name) + 1:] for i in walk
                            if not any(i.name == o or i.name.startswith(o + '.')
                                       for o in own)))


def _may_import(part: str, floors: dict[str, float],
                only: dict[str, frozenset[str]]) -> str:
    if part in only:
        return ', '.join(sorted(only[part])) + ' only'
    lower = sorted({f for f in floors.values() if f < floors[part]})
    if not lower:
        return 'nothing of the package'
    return f'floor {lower[0]:g}' if len(lower) == 1 else f'floors {lower[0]:g}-{lower[-1]:g}'


class FloorTable(SphinxDirective):
    """The floors of the package, from the floor test's own table."""

    def run(self) -> list[nodes.Node]:
        """Return one row per part, from the lowest floor up."""
        path = self.env.srcdir.parent / 'test' / 'package' / 'test_floors.py'
        self.env.note_dependency(str(path))
        floors, only = floor_rules(path.read_text(encoding='utf-8'))
        rows = []
        for part, floor in sorted(floors.items(), key=lambda item: item[1]):
            name = f'{PACKAGE}.{part}' if part else PACKAGE
            modules = _modules_of(name, floors)
            shown = f"{part.replace('.', '/')}/" if modules else f'{part}.py'
            rows.append((f'{floor:g}', code(shown if part else f'{PACKAGE}/__init__.py'),
                         summary(importlib.import_module(name)), modules,
                         _may_import(part, floors, only)))
        return [table(('floor', 'part', 'what it holds', 'modules', 'may import'), rows)]


def package_exceptions(modules: Callable[[], Iterable[str]]) -> list[type[BaseException]]:
    """Return the public exception types defined in ``modules()``, in module order."""
    found = []
    for name in modules():
        module = importlib.import_module(name)
        found += [cls for _, cls in inspect.getmembers(module, inspect.isclass)
                  if issubclass(cls, BaseException) and cls.__module__ == name
                  and not cls.__name__.startswith('_')]
    return found


def _all_modules() -> list[str]:
    package = importlib.import_module(PACKAGE)
    return [PACKAGE, *sorted(i.name for i in pkgutil.walk_packages(package.__path__,
                                                                   prefix=f'{PACKAGE}.'))]


class ErrorTable(SphinxDirective):
    """Every exception type of the package, where it is defined and what it derives from."""

    def run(self) -> list[nodes.Node]:
        """Return one row per exception type."""
        rows = [(code(cls.__name__), code(cls.__module__[len(PACKAGE) + 1:] or PACKAGE),
                 ', '.join(b.__name__ for b in cls.__bases__), summary(cls))
                for cls in package_exceptions(_all_modules)]
        return [table(('exception', 'module', 'bases', 'meaning'), rows)]


def bench_rows(bench: Path) -> list[tuple[str, str]]:
    """Return ``(command, summary)`` of every script in ``bench`` (read, not imported)."""
    rows = []
    for path in sorted(bench.glob('*.py')):
        doc = ast.get_docstring(ast.parse(path.read_text(encoding='utf-8'))) or ''
        rows.append((f'python bench/{path.name}', doc.partition('\n')[0]))
    return rows


class BenchTable(SphinxDirective):
    """The benchmark scripts of ``bench/`` and what each measures."""

    def run(self) -> list[nodes.Node]:
        """Return one row per script."""
        bench = self.env.srcdir.parent / 'bench'
        rows = [(code(command), text) for command, text in bench_rows(bench)]
        for path in bench.glob('*.py'):
            self.env.note_dependency(str(path))
        return [table(('script', 'what it measures'), rows)]


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directives and the check that every parameter is shown."""
    app.add_directive('parameter-table', ParameterTable)
    app.add_directive('topic-table', TopicTable)
    app.add_directive('report-field-table', ReportFieldTable)
    app.add_directive('outcome-table', OutcomeTable)
    app.add_directive('floor-table', FloorTable)
    app.add_directive('error-table', ErrorTable)
    app.add_directive('bench-table', BenchTable)
    app.connect('env-purge-doc', _purge)
    app.connect('env-merge-info', _merge)
    app.connect('env-check-consistency', _check_every_parameter_shown)
    return {'parallel_read_safe': True, 'parallel_write_safe': True}
