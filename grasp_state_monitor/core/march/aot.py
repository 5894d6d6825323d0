"""The compiled kernels ahead of time: one extension module, and no numba at run time.

numba compiles the march when a process first calls it, or loads it from its cache; either
way a process pays numba's own fixed cost before its first answer (about 0.45 s on an idle
2-core host: importing numba and setting up its compiler), which a replay of a short bag or
a fleet of them pays again in every process. This module compiles the same functions once,
when the package is built, into the extension ``grasp_state_monitor.core.march._aot_kernel``
(numba's ``pycc``: the same numba front end and LLVM, the same options of every callee, so
the same machine code and the same floats; the tests hold the two to bit equality), which a
process imports in under a millisecond without numba.

* Every kernel module (:data:`MODULES`) names the functions that Python calls, each with its
  one numba signature, in a module-level ``EXPORTS`` dict. Callees that only compiled code
  calls are compiled into the extension with their callers.
* :func:`compile_extension` builds the extension into a folder (``python -m
  grasp_state_monitor.core.march.aot``); :func:`extension` gives setuptools the same build
  (``setup.py``), so a ``pip install`` or a ``colcon build`` makes it.
* :func:`bindings` is what :class:`~grasp_state_monitor.core.march.loading.Kernel` uses on
  the first call of a kernel function: the extension's functions, if it is there and was
  built from the kernel sources of this install (:func:`fingerprint`), else None, and the
  kernel falls back to numba (compiled on demand, or from numba's cache). The extension
  does not check its arguments' types as numba's dispatcher does, so each binding checks
  the arrays it is given (dtype, dimensions, C order, writable where the kernel writes) and
  its integers, and raises :class:`TypeError` naming the argument rather than read memory
  wrongly or truncate a float.
* ``GSM_KERNEL`` chooses: ``auto`` (default: the extension when it matches, else numba),
  ``jit`` (numba always: for working on the kernel's code) or ``aot`` (the extension or an
  error).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import functools
import hashlib
import importlib
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.errors import GraspStateError

__all__ = ['EXTENSION', 'MODULES', 'KernelBuildError', 'bindings', 'compile_extension',
           'extension', 'fingerprint', 'mode', 'status']

#: The kernel modules whose ``EXPORTS`` the extension holds (the build imports them by name:
#: the march, and the TSF-85 estimator's kernel of the supervision).
MODULES = ('grasp_state_monitor.core.march.kernel',
           'grasp_state_monitor.supervision.estimator_kernel')
#: The extension's module name (a file ``_aot_kernel.<platform>.so`` next to this one).
EXTENSION = 'grasp_state_monitor.core.march._aot_kernel'
#: The environment variable that chooses the compiled code: auto, jit or aot.
MODE_VARIABLE = 'GSM_KERNEL'
MODES = ('auto', 'jit', 'aot')
#: The extension's function that returns the fingerprint it was built from.
FINGERPRINT_FUNCTION = 'kernel_fingerprint'


class KernelBuildError(GraspStateError):
    """The extension is required (``GSM_KERNEL=aot``) but missing or stale."""


def mode() -> str:
    """Return ``GSM_KERNEL`` (auto, jit or aot); auto when unset.

    Raises:
        KernelBuildError: for any other value, naming the variable and the choices.
    """
    value = os.environ.get(MODE_VARIABLE, 'auto').strip().lower() or 'auto'
    if value not in MODES:
        raise KernelBuildError(f'{MODE_VARIABLE}={value!r}: expected one of {", ".join(MODES)}')
    return value


def _source(module: str) -> Path:
    """Return the source file of a kernel module (found without importing it)."""
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise KernelBuildError(f'kernel module {module} not found')
    return Path(spec.origin)


def fingerprint() -> int:
    """Return a 60-bit hash of the kernel modules' sources (what the extension was built from).

    >>> 0 < fingerprint() < 2 ** 60
    True
    """
    digest = hashlib.sha256()
    for module in MODULES:
        digest.update(module.encode())
        digest.update(_source(module).read_bytes())
    return int(digest.hexdigest()[:15], 16)


def exported_name(module: str, name: str) -> str:
    """Return the extension's name of a kernel module's function.

    >>> exported_name('grasp_state_monitor.core.march.kernel', 'grasp')
    'kernel__grasp'
    """
    return f'{module.rsplit(".", 1)[-1]}__{name}'


# -- the build -------------------------------------------------------------------------------


def _exports(module: str) -> Mapping[str, tuple[str, str]]:
    """Return a kernel module's ``EXPORTS``: name -> (numba's result type, argument kinds)."""
    exports: Mapping[str, tuple[str, str]] = importlib.import_module(module).EXPORTS
    return exports


def _forwarder(target: Any, arity: int) -> Callable[..., Any]:
    """Return a Python function of ``arity`` arguments that calls the dispatcher ``target``.

    The extension exports this forwarder, not the kernel function itself, so that the
    kernel function is compiled with its own options (``error_model='numpy'``) as a callee.
    """
    names = ', '.join(f'a{i}' for i in range(arity))
    namespace: dict[str, Any] = {'target': target}
    exec(f'def forward({names}):\n    return target({names})\n', namespace)
    return namespace['forward']


def _stamp(value: int) -> Callable[[], int]:
    """Return a function that returns ``value`` (a compile-time constant for numba)."""
    namespace: dict[str, Any] = {}
    exec(f'def stamp():\n    return {int(value)}\n', namespace)
    return namespace['stamp']


def _compiler() -> Any:
    """Return numba's ``CC`` with every kernel module's exports and the fingerprint."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter('ignore')   # pycc is pending deprecation; numba is pinned
        from numba.pycc import CC

    cc = CC(EXTENSION.rsplit('.', 1)[-1], source_module=__name__)
    for module in MODULES:
        dispatchers = importlib.import_module(module).njit.__self__.dispatchers()
        for name, (result, arguments) in _exports(module).items():
            cc.export(exported_name(module, name), numba_signature(result, arguments))(
                _forwarder(dispatchers[name], len(_kinds(arguments))))
    cc.export(FINGERPRINT_FUNCTION, 'int64()')(_stamp(fingerprint()))
    return cc


def compile_extension(output_dir: str | os.PathLike[str] | None = None) -> Path:
    """Compile the extension into ``output_dir`` (default: next to this module).

    Takes 5-30 s of one core (numba compiles the kernels, or loads them from its cache).

    Returns:
        The extension file's path.
    """
    cc = _compiler()
    cc.output_dir = os.fspath(output_dir or Path(__file__).parent)
    cc.compile()
    return Path(cc.output_dir) / cc.output_file


def extension() -> Any:
    """Give setuptools the ``Extension`` that builds the kernel (for ``setup.py``)."""
    return _compiler().distutils_extension(depends=[str(_source(m)) for m in MODULES],
                                           optional=True)


# -- the run ---------------------------------------------------------------------------------


@functools.cache
def _module() -> tuple[Any | None, str]:
    """Import the extension once and check it was built from these sources.

    Returns ``(module, description)``, or ``(None, why not)``.
    """
    try:
        ext = importlib.import_module(EXTENSION)
    except ImportError as exc:
        return None, f'no ahead-of-time kernel ({exc}); build it with python -m {__name__}'
    built = getattr(ext, FINGERPRINT_FUNCTION)()
    if built != fingerprint():
        return None, (f'the ahead-of-time kernel {ext.__file__} was built from other kernel '
                      f'sources; rebuild it with python -m {__name__}')
    return ext, f'ahead-of-time kernel {ext.__file__}'


def status() -> str:
    """Return which compiled code a process uses, for the tools' log lines (no numba import).

    'ahead-of-time kernel PATH', or numba's: 'numba, cache at DIR (why)'.
    """
    chosen = mode()
    ext, why = _module() if chosen != 'jit' else (None, f'{MODE_VARIABLE}=jit')
    if ext is not None:
        return why
    from grasp_state_monitor.core.march import cache
    return f'numba, cache at {cache.location()} ({why})'


def bindings(module: str) -> dict[str, Callable[..., Any]] | None:
    """Return the extension's functions of a kernel module by name, or None for numba.

    Raises:
        KernelBuildError: with ``GSM_KERNEL=aot`` and no matching extension.
    """
    chosen = mode()
    if chosen == 'jit' or module not in MODULES:
        return None
    ext, why = _module()
    if ext is None:
        if chosen == 'aot':
            raise KernelBuildError(f'{MODE_VARIABLE}=aot: {why}')
        return None
    return {name: _checked(getattr(ext, exported_name(module, name)), name, arguments)
            for name, (_, arguments) in _exports(module).items()}


# -- the signatures ---------------------------------------------------------------------------

#: The argument kinds of ``EXPORTS`` (numba's names of the dtypes): a scalar, or a
#: C-ordered array that the kernel reads (readonly allowed) or writes (suffix ``!``).
_DTYPES = {'f8': ('float64', '<f8'), 'i8': ('int64', '<i8'), 'b1': ('boolean', '|b1'),
           'i4': ('int32', '<i4'), 'i1': ('int8', '|i1')}
#: The kinds of arrays only (the plane's tables of small integers).
_ARRAY_ONLY = ('i4', 'i1')


def _parse(token: str) -> tuple[str, int, bool]:
    """Return ``(dtype, dimensions, written)`` of an argument kind such as ``f8[:, :]!``.

    >>> _parse('f8'), _parse('i8[:, :]!'), _parse('b1[:]'), _parse('i1[:,:,:]')
    (('f8', 0, False), ('i8', 2, True), ('b1', 1, False), ('i1', 3, False))
    """
    written = token.endswith('!')
    body = token.rstrip('!')
    dtype, _, dims = body.partition('[')
    if dtype not in _DTYPES or (not dims and (written or dtype in _ARRAY_ONLY)):
        raise KernelBuildError(f'kernel argument kind {token!r}: expected f8, i8 or b1, or an '
                               'array of i4 or i1, with [:], [:, :] or [:, :, :] and ! for an '
                               'array the kernel writes')
    return dtype, dims.count(':'), written


def numba_signature(result: str, arguments: str) -> str:
    """Return numba's signature of an export (``result``: numba's type of the result).

    >>> numba_signature('none', 'f8[:] i8[:]! f8')
    "none(Array(float64, 1, 'C', readonly=True), Array(int64, 1, 'C'), float64)"
    """
    parts = []
    for dtype, dims, written in _kinds(arguments):
        name = _DTYPES[dtype][0]
        if dims == 0:
            parts.append(name)
        else:
            readonly = '' if written else ', readonly=True'
            parts.append(f"Array({name}, {dims}, 'C'{readonly})")
    return f'{result}({", ".join(parts)})'


def _kinds(arguments: str) -> list[tuple[str, int, bool]]:
    """Return the parsed kinds of every argument of an export."""
    return [_parse(t) for t in arguments.replace(', ', ',').split()]


def _checked(func: Callable[..., Any], name: str, arguments: str) -> Callable[..., Any]:
    """Return ``func`` behind a check of its arrays and integers (the extension checks none).

    The check is written out for the export's arguments (one condition each, the dtype by
    identity first: about 0.15 us an array), since a loop over them cost 1 us a call.
    """
    import numpy as np

    kinds = _kinds(arguments)
    names = [f'a{i}' for i in range(len(kinds))]
    lines = [f'def call({", ".join(names)}):']
    for i, (dtype, dims, written) in enumerate(kinds):
        a = names[i]
        if dims:
            wrong = (f'type({a}) is not ndarray or ({a}.dtype is not D{i} and {a}.dtype != D{i})'
                     f' or {a}.ndim != {dims} or not (f := {a}.flags).c_contiguous')
            if written:
                wrong += ' or not f.writeable'
            lines.append(f'    if {wrong}:\n        refuse({i}, {a})')
        elif dtype == 'i8':
            lines.append(f'    if not isinstance({a}, integers):\n        refuse({i}, {a})')
    lines.append(f'    return func({", ".join(names)})')
    namespace: dict[str, Any] = {
        'ndarray': np.ndarray, 'integers': (int, np.integer), 'func': func,
        'refuse': lambda i, value: _refuse(name, i, value, kinds[i]),
        **{f'D{i}': np.dtype(_DTYPES[d][1]) for i, (d, n, _) in enumerate(kinds) if n}}
    exec('\n'.join(lines), namespace)
    call: Callable[..., Any] = namespace['call']
    call.__name__ = call.__qualname__ = name
    call.__doc__ = f'{name} of the ahead-of-time kernel (its arrays and integers checked).'
    return call


def _refuse(name: str, position: int, value: Any, kind: tuple[str, int, bool]) -> None:
    """Raise the :class:`TypeError` that names an argument the kernel cannot take."""
    import numpy as np

    dtype, dims, written = kind
    want = 'an integer' if dims == 0 else f'a C-ordered {dims}-d {_DTYPES[dtype][0]} array'
    if written:
        want += ' (writable)'
    got = (f'{value.ndim}-d {value.dtype.name}, C-ordered: {value.flags.c_contiguous}, '
           f'writable: {value.flags.writeable}' if isinstance(value, np.ndarray)
           else type(value).__name__)
    raise TypeError(f'{name}: argument {position} must be {want}, got {got}')


def main() -> None:
    """Build the extension next to this module (``python -m ...core.march.aot [DIR]``)."""
    import sys
    import time

    start = time.perf_counter()
    path = compile_extension(sys.argv[1] if len(sys.argv) > 1 else None)
    print(f'[aot] {path} built in {time.perf_counter() - start:.1f} s')


if __name__ == '__main__':
    main()
