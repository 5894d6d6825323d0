"""Where numba keeps the compiled march: next to the source, or in the user's cache.

numba caches a compiled function (``cache=True``) in the ``__pycache__`` folder next to its
source file when that folder is writable. An installed package often is not: a colcon build
without ``--symlink-install`` into a system prefix, a Debian package, a read-only image. For
the package's own files this module then puts the cache in
``$XDG_CACHE_HOME/grasp_state_monitor/numba`` (``~/.cache/grasp_state_monitor/numba``
without ``XDG_CACHE_HOME``), so that only the first process of a user compiles (a few
seconds) and every later one loads the code (tens of ms). ``NUMBA_CACHE_DIR``, when set,
wins over both, as numba documents.

:func:`configure` installs the rule before the kernel's functions are decorated;
:func:`location` says where the kernel's cache is, for the log line of the node and the
command-line tools.
"""

from __future__ import annotations

import os
from pathlib import Path
import tempfile
from typing import Any

__all__ = ['configure', 'location', 'user_cache_dir']

#: The package's source folder: the rule applies to files below it only.
_PACKAGE = Path(__file__).resolve().parents[2]
#: The file that holds the compiled march.
KERNEL_FILE = Path(__file__).resolve().with_name('kernel.py')


def user_cache_dir() -> Path:
    """Return ``$XDG_CACHE_HOME/grasp_state_monitor/numba`` (``~/.cache`` without it)."""
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'grasp_state_monitor' / 'numba'


def _writable(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (created if missing)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def location() -> Path:
    """Return the folder that holds (or will hold) the compiled march's cache.

    ``NUMBA_CACHE_DIR`` if set (numba's own sub-folder of it), else the source's
    ``__pycache__`` if writable, else :func:`user_cache_dir`.
    """
    from numba.core import caching, config

    provided = getattr(config, 'CACHE_DIR', '')
    if provided:
        sub = caching.UserProvidedCacheLocator.get_suitable_cache_subpath(str(KERNEL_FILE))
        return Path(provided) / sub
    tree = KERNEL_FILE.parent / '__pycache__'
    if _writable(tree):
        return tree
    sub = caching.UserWideCacheLocator.get_suitable_cache_subpath(str(KERNEL_FILE))
    return user_cache_dir() / sub


def _locator_class() -> Any:
    """Return numba's cache locator for the package's files in :func:`user_cache_dir`."""
    from numba.core import caching

    class PackageCacheLocator(caching.UserWideCacheLocator):
        """The package's files, cached in the user's cache when their folder is read-only."""

        def __init__(self, py_func: Any, py_file: str) -> None:
            super().__init__(py_func, py_file)
            self._cache_path = str(user_cache_dir()
                                   / self.get_suitable_cache_subpath(py_file))

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not Path(py_file).resolve().is_relative_to(_PACKAGE):
                return None
            return super().from_function(py_func, py_file)

    return PackageCacheLocator


def configure() -> None:
    """Install the package's cache rule in numba (once; before the kernel is decorated).

    numba tries its locators in order: ``NUMBA_CACHE_DIR``, the source's ``__pycache__``,
    then (inserted here, for the package's files) :func:`user_cache_dir`, before numba's own
    user-wide folder.
    """
    from numba.core import caching

    classes = caching.CacheImpl._locator_classes
    if any(getattr(c, '__name__', '') == 'PackageCacheLocator' for c in classes):
        return
    where = classes.index(caching.InTreeCacheLocator) + 1
    classes.insert(where, _locator_class())
