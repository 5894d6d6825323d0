"""The API reference: every module of a part of the package, documented from its docstrings.

``.. automodules:: grasp_state_monitor.core`` (in an ``api/*.rst`` page) documents the part's
own docstring, then every module and subpackage under it, found by walking the package (so a
new module or subpackage appears without an edit here), each in a section of its own with
``automodule``: a subpackage's ``__init__`` by its docstring alone (what it re-exports is
documented where it is defined, once), a module with its members.

The role ``{module}`core/statics.py``` names a module of the package by its path: it is
checked at build time (a path that names no module any more is a warning, so an error under
``-W``) and links to the module's API entry. Tables that name modules (paper -> code) use it,
so that a module moved by a change fails the build at the row to edit.

The package's docstrings are Google style and write magnitudes as ``|O O1|``; reST would
read those as substitutions, so :func:`escape_bars` escapes every bar outside a literal
before autodoc parses a docstring. Napoleon reads the Google sections of modules, classes and
functions; the docstring of a constant or an attribute is left as written, since napoleon
would take its first words before a colon ("Seconds before ...: ...") for a type.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.ext.napoleon import _process_docstring as napoleon_docstring
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective, SphinxRole
from sphinx.util.nodes import nested_parse_with_titles

PACKAGE = 'grasp_state_monitor'
logger = logging.getLogger(__name__)

#: A literal (``...``) or an interpreted text with a role (:mod:`...`): kept as written.
_VERBATIM = re.compile(r'``.+?``|:[\w:]+:`[^`]*`')


def escape_bars(line: str) -> str:
    r"""Return ``line`` with every ``|`` outside literals and roles escaped for reST.

    >>> escape_bars('Length |O O1| (m), not ``a|b``')
    'Length \\|O O1\\| (m), not ``a|b``'
    """
    out, last = [], 0
    for match in _VERBATIM.finditer(line):
        out.append(line[last:match.start()].replace('|', r'\|'))
        out.append(match.group())
        last = match.end()
    out.append(line[last:].replace('|', r'\|'))
    return ''.join(out)


def _escape_docstring(app: Sphinx, what: str, name: str, obj: Any, options: Any,
                      lines: list[str]) -> None:
    """Escape the bars of a docstring in place (``autodoc-process-docstring``)."""
    lines[:] = [escape_bars(line) for line in lines]


def _napoleon_for_code(app: Sphinx, what: str, name: str, obj: Any, options: Any,
                       lines: list[str]) -> None:
    """Napoleon's ``autodoc-process-docstring``, except for constants and attributes."""
    if what not in ('data', 'attribute', 'property'):
        napoleon_docstring(app, what, name, obj, options, lines)


def part_modules(name: str) -> list[tuple[str, bool]]:
    """Return ``(module, is_package)`` for ``name`` and every module under it, sorted."""
    top = importlib.import_module(name)
    found = [(name, hasattr(top, '__path__'))]
    if hasattr(top, '__path__'):
        walk = pkgutil.walk_packages(top.__path__, prefix=f'{name}.')
        found += sorted((info.name, info.ispkg) for info in walk)
    return found


def module_name(path: str) -> str:
    """Return the dotted name of the package's module at ``path``.

    >>> module_name('core/statics.py'), module_name('bags/')
    ('grasp_state_monitor.core.statics', 'grasp_state_monitor.bags')
    """
    parts = [p for p in path.removesuffix('.py').split('/') if p]
    return '.'.join([PACKAGE, *parts])


class ModuleRole(SphinxRole):
    """``{module}`core/statics.py```: the module's path as code, checked, linked to its API."""

    def run(self) -> tuple[list[nodes.Node], list[nodes.system_message]]:
        """Return a reference to the module, after checking that it exists."""
        name = module_name(self.text)
        try:
            importlib.import_module(name)
        except ImportError as exc:
            logger.warning(f'{self.text!r} names no module of the package ({exc})',
                           location=self.get_location())
        ref = addnodes.pending_xref('', nodes.literal(self.text, self.text),
                                    refdomain='py', reftype='mod', reftarget=name,
                                    refexplicit=True, refwarn=False)
        return [ref], []


class AutoModules(SphinxDirective):
    """``.. automodules:: PACKAGE``: ``automodule`` for PACKAGE and every module under it."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        """Return the nodes of the generated ``automodule`` directives."""
        lines = StringList()
        source = self.get_source_info()[0]
        for i, (module, is_package) in enumerate(part_modules(self.arguments[0])):
            if i:  # the part itself is the page's own title
                title = f'``{module}``'
                lines.extend(StringList([title, '-' * len(title), ''], source))
            lines.append(f'.. automodule:: {module}', source)
            lines.append('   :no-members:' if is_package else '   :members:', source)
            lines.append('', source)
        container = nodes.section()
        nested_parse_with_titles(self.state, lines, container, self.content_offset)
        return list(container.children)


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directive, the role and the docstring hooks (after napoleon's setup)."""
    app.add_directive('automodules', AutoModules)
    app.add_role('module', ModuleRole())
    app.connect('autodoc-process-docstring', _escape_docstring)
    for listener in list(app.events.listeners['autodoc-process-docstring']):
        if listener.handler is napoleon_docstring:
            app.disconnect(listener.id)
            app.connect('autodoc-process-docstring', _napoleon_for_code, listener.priority)
    return {'parallel_read_safe': True, 'parallel_write_safe': True}
