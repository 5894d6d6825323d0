"""numba on demand: the kernel's functions become numba's on the first call of any of them.

Importing numba and preparing its compiler costs a process about 0.25 s before any
compiled code is loaded. A process that never predicts (``--help``, an argument error, an
import check, a tool that only reads or writes files) should not pay it, and a process that
has the ahead-of-time extension (:mod:`~grasp_state_monitor.core.march.aot`) never pays it.
The kernel therefore declares its functions with :meth:`Kernel.njit` instead of numba's
``njit``: each name of the module holds a stand-in until the first call of any of them.

* If the extension is there and matches the sources, that call puts the extension's
  functions (those of the module's ``EXPORTS``) in the module's names: no numba.
* Otherwise, or when a function the extension does not export is called, it imports numba,
  installs the package's cache rule
  (:func:`~grasp_state_monitor.core.march.cache.configure`), decorates every function of the
  module with numba's ``njit`` (its options unchanged: the same compiled code, the same
  floats, the same cache files) and puts the dispatchers in the module's names, where the
  compiled callers find their callees and later calls find them directly.
"""

from __future__ import annotations

from collections.abc import Callable
import functools
import threading
from typing import Any

__all__ = ['Kernel']


class Kernel:
    """The njit functions of one module, decorated by numba on the first call of any.

    Args:
        namespace: The module's ``globals()``; its names are replaced by the dispatchers.
    """

    def __init__(self, namespace: dict[str, Any]) -> None:
        self._namespace = namespace
        self._pending: dict[str, tuple[Callable[..., Any], dict[str, Any]]] = {}
        self._dispatchers: dict[str, Any] | None = None
        self._compiled: dict[str, Any] | None = None
        self._lock = threading.Lock()

    def njit(self, **options: Any) -> Callable[[Callable[..., Any]], Any]:
        """Return a decorator that declares a function for numba's njit with these options."""

        def declare(func: Callable[..., Any]) -> Any:
            self._pending[func.__name__] = (func, options)
            return _StandIn(self, func)

        return declare

    @property
    def loaded(self) -> bool:
        """Whether numba has been imported for this module (a function was called)."""
        return self._dispatchers is not None

    @property
    def ahead_of_time(self) -> bool:
        """Whether the module's exported functions are the extension's (no numba for them)."""
        return self._dispatchers is None and bool(self._compiled)

    def function(self, name: str) -> Any:
        """Return the compiled function ``name``: the extension's if it has it, else numba's.

        Raises:
            grasp_state_monitor.core.march.aot.KernelBuildError: ``GSM_KERNEL=aot`` without
                a matching extension.
        """
        with self._lock:
            compiled = self._compiled
            if compiled is None and self._dispatchers is None:
                from grasp_state_monitor.core.march import aot

                compiled = self._compiled = aot.bindings(self._namespace.get('__name__', ''))
                self._namespace.update(compiled or {})
            if self._dispatchers is None and compiled and name in compiled:
                return compiled[name]
        return self.dispatchers()[name]

    def dispatchers(self) -> dict[str, Any]:
        """Import numba and return (once, for every declared function) its dispatcher."""
        with self._lock:
            if self._dispatchers is None:
                from grasp_state_monitor.core.march import cache
                from numba import njit

                cache.configure()
                made = {name: njit(**options)(func)
                        for name, (func, options) in self._pending.items()}
                self._namespace.update(made)
                self._dispatchers = made
        return self._dispatchers


class _StandIn:
    """A declared function before numba: its first call makes every dispatcher."""

    def __init__(self, kernel: Kernel, func: Callable[..., Any]) -> None:
        self._kernel = kernel
        functools.update_wrapper(self, func)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._kernel.function(self.__name__)(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        # numba's attributes of the dispatcher (stats, signatures, py_func, ...).
        if name.startswith('_'):
            raise AttributeError(name)
        return getattr(self._kernel.dispatchers()[self.__name__], name)
