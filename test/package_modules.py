"""The modules of the package, found by walking it: a new module is covered when it exists."""

import importlib
import importlib.util
import pkgutil

PACKAGE = 'grasp_state_monitor'


def _raise(name: str) -> None:
    raise ImportError(f'cannot walk {name}')


def _source(name: str) -> bool:
    """Whether a module is Python source (not the built ahead-of-time kernel extension)."""
    spec = importlib.util.find_spec(name)
    return spec is not None and str(spec.origin).endswith('.py')


def package_modules() -> list[str]:
    """Return the name of every source module and subpackage of the package, the package first."""
    package = importlib.import_module(PACKAGE)
    walk = pkgutil.walk_packages(package.__path__, prefix=f'{PACKAGE}.', onerror=_raise)
    return [PACKAGE, *sorted(info.name for info in walk if _source(info.name))]
