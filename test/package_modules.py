"""The modules of the package, found by walking it: a new module is covered when it exists."""

import importlib
import pkgutil

PACKAGE = 'grasp_state_monitor'


def _raise(name: str) -> None:
    raise ImportError(f'cannot walk {name}')


def package_modules() -> list[str]:
    """Return the name of every module and subpackage of the package, the package first."""
    package = importlib.import_module(PACKAGE)
    walk = pkgutil.walk_packages(package.__path__, prefix=f'{PACKAGE}.', onerror=_raise)
    return [PACKAGE, *sorted(info.name for info in walk)]
