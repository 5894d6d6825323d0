"""The package's floors: a module loads only modules of its own floor or of the floors below.

Every module of the package, found by walking it (so a new module is covered as soon as it
exists), is imported in a fresh interpreter, and the package's modules that this loaded are
checked against :data:`FLOORS`. The import statements of every module, those inside
functions included, are checked against the same table, and the graph they draw must have
no cycle. test_core_imports.py checks, beside this, that the core runs without ROS.
"""

import ast
from collections.abc import Iterator
import importlib
import json
from pathlib import Path
import subprocess
import sys

from package_modules import PACKAGE, package_modules
import pytest

#: Floor of each part of the package (the name after ``grasp_state_monitor.``; '' is the
#: package itself, which re-exports the core), from low to high. A part may load its own
#: floor and the floors below. A new subpackage is one more line.
FLOORS: dict[str, float] = {
    'errors': 0,
    'conventions': 0,
    # The core in steps: its vocabulary (core/outcome.py), the model, the march, the plane,
    # what to do (advisor, motion, probability).
    'core': 1,
    'core.model': 1.1,
    'core.march': 1.2,
    'core.plane': 1.3,
    'core.advice': 1.4,
    '': 1.5,
    'supervision': 2,
    'bags': 3,
    'viz': 3,
    'sim': 3,
    'robotiq': 3,
    'tsf85': 3,
    'replay': 4,
    'design': 4,
    'ros': 4,
    'validation': 4,
    'demo': 5,
    'cli': 6,
}

#: Parts that may load only the parts named here (and themselves), whatever their floor:
#: the simulator is an independent check of the core's equations, so it never loads them.
ONLY: dict[str, frozenset[str]] = {
    'sim': frozenset({'errors', 'conventions'}),
}

#: Run in a fresh interpreter: import one module, print the package's modules then loaded.
LOADED_SCRIPT = r"""
import importlib
import json
import sys

importlib.import_module(sys.argv[1])
if 'rclpy' in sys.modules:
    import rclpy
    assert not rclpy.ok(), 'importing the module initialised rclpy'
print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == sys.argv[2])))
"""


#: Parts whose subpackages are parts of their own (a step of the part's floor).
STEPPED = frozenset({'core'})


def part(module: str) -> str:
    """Return the part of the package a module belongs to.

    'supervision' for ...supervision.model; a stepped part's subpackage is a part of its
    own: 'core.plane' for ...core.plane.classify, 'core' for ...core.outcome.
    """
    names = module.split('.')
    if len(names) > 2 and names[1] in STEPPED:
        sub = f'{names[1]}.{names[2]}'
        return sub if sub in FLOORS else names[1]
    return names[1] if len(names) > 1 else ''


def allowed(importer: str, imported: str) -> bool:
    """Whether a module of part ``importer`` may load a module of part ``imported``."""
    if importer == imported:
        return True
    if importer in ONLY:
        return imported in ONLY[importer]
    return FLOORS[imported] <= FLOORS[importer]


def loaded_by(module: str) -> list[str]:
    """Import ``module`` in a fresh interpreter; return the package's modules it loaded."""
    out = subprocess.run([sys.executable, '-c', LOADED_SCRIPT, module, PACKAGE],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, f'importing {module} failed:\n{out.stderr}'
    return json.loads(out.stdout.splitlines()[-1])


def module_file(module: str) -> Path:
    """Return the source file of a module or subpackage (its __init__.py)."""
    spec = importlib.util.find_spec(module)
    assert spec is not None and spec.origin is not None, module
    return Path(spec.origin)


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """Return the absolute name of the module a ``from ... import`` reads from."""
    if not node.level:
        return node.module or ''
    base = module.split('.')
    base = base[:len(base) - node.level + (1 if is_package else 0)]
    return '.'.join(base + ([node.module] if node.module else []))


def imported_modules(module: str, known: set[str]) -> Iterator[str]:
    """Yield the package's modules that ``module`` names in an import statement, anywhere.

    ``from a.b import c`` names the module ``a.b.c`` if there is one, else ``a.b``; a name
    that the package re-exports lazily from the core names the module that defines it.
    """
    path = module_file(module)
    lazy = importlib.import_module(PACKAGE)._CORE_EXPORTS
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            source = _resolve(node, module, path.name == '__init__.py')
            names = []
            for alias in node.names:
                if f'{source}.{alias.name}' in known:
                    names.append(f'{source}.{alias.name}')
                elif source == PACKAGE and alias.name in lazy:
                    names.append(lazy[alias.name])
                else:
                    names.append(source)
        else:
            continue
        yield from (name for name in names if name in known)


MODULES = package_modules()


def test_every_module_has_a_floor():
    assert MODULES[0] == PACKAGE and f'{PACKAGE}.errors' in MODULES
    unknown = sorted({part(m) for m in MODULES} - set(FLOORS))
    assert not unknown, f'parts without a floor (add them to FLOORS): {unknown}'


@pytest.mark.parametrize('floor_part', sorted(FLOORS, key=lambda name: (FLOORS[name], name)),
                         ids=lambda name: name or PACKAGE)
def test_a_fresh_import_loads_only_its_floor_and_below(floor_part):
    modules = [m for m in MODULES if part(m) == floor_part]
    assert modules, f'no module of {floor_part!r} was found'
    wrong = {}
    for module in modules:
        loaded = loaded_by(module)
        assert module in loaded
        bad = [m for m in loaded if m != PACKAGE and not allowed(floor_part, part(m))]
        if bad:
            wrong[module] = bad
    assert not wrong, f'modules that load a floor above them (or a forbidden one): {wrong}'


def test_import_statements_point_only_down():
    known = set(MODULES)
    wrong = {module: bad for module in MODULES
             if (bad := sorted({m for m in imported_modules(module, known)
                                if not allowed(part(module), part(m))}))}
    assert not wrong, f'imports of a floor above (or a forbidden part): {wrong}'


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """Return one cycle of a directed graph as a list of nodes, or [] if it has none."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        path.append(node)
        for succ in sorted(graph.get(node, ())):
            if state.get(succ) == 1:
                return [*path[path.index(succ):], succ]
            if succ not in state and (found := visit(succ)):
                return found
        path.pop()
        state[node] = 2
        return []

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return []


def test_cycle_finder_finds_a_cycle():
    assert _cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}}) == ['a', 'b', 'c', 'a']
    assert _cycle({'a': {'b'}, 'b': {'c'}, 'd': {'a', 'c'}}) == []


def test_no_import_cycles_between_modules_or_parts():
    known = set(MODULES)
    modules = {m: set(imported_modules(m, known)) - {m} for m in MODULES}
    assert _cycle(modules) == []
    parts: dict[str, set[str]] = {}
    for module, targets in modules.items():
        parts.setdefault(part(module), set()).update(part(t) for t in targets)
    assert _cycle({name: targets - {name} for name, targets in parts.items()}) == []


def test_the_floor_rules():
    assert part('grasp_state_monitor.core.plane.classify') == 'core.plane'
    assert part('grasp_state_monitor.core.outcome') == 'core'
    assert allowed('core.plane', 'core.march') and not allowed('core.march', 'core.plane')
    assert allowed('core.model', 'core') and not allowed('core.model', 'core.advice')
    assert allowed('supervision', 'core.advice') and not allowed('core.advice', 'supervision')
    assert allowed('cli', 'errors') and allowed('ros', 'replay') and allowed('viz', 'core')
    assert not allowed('core', 'supervision') and not allowed('errors', 'core')
    assert not allowed('sim', 'core') and not allowed('sim', 'supervision')
    assert allowed('sim', 'errors') and allowed('sim', 'sim')
