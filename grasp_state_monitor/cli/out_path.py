"""Where a command writes its results, checked before the work that fills them.

A search, a fleet replay or a fit can take minutes; an ``--out`` that cannot take the results
(an existing file where a directory goes, a directory where a file goes, a folder without
write permission, the command's own input file) is refused at once, naming it, rather than
after the work.
"""

from __future__ import annotations

from collections.abc import Sequence
import errno
import os
from pathlib import Path

__all__ = ['out_dir_problem', 'out_file_problem']


def out_dir_problem(path: str, files: Sequence[str] = (), *, create: bool = True
                    ) -> str | None:
    """Return why directory ``path`` cannot hold the outputs ``files``, None if it can.

    The directory is created (with its parents) if it does not exist; with ``create``
    false it is left to the first output, and only its nearest existing parent is checked
    (a directory this process may write into).

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = open(os.path.join(d, 'f'), 'w').close()
    ...     os.mkdir(os.path.join(d, 'out'))
    ...     os.mkdir(os.path.join(d, 'out', 'fleet.csv'))
    ...     for p in (out_dir_problem(os.path.join(d, 'new', 'run')),
    ...               out_dir_problem(os.path.join(d, 'f')),
    ...               out_dir_problem(os.path.join(d, 'out'), ['fleet.csv'])):
    ...         print(p and p.split(os.sep)[-1])
    None
    f: it exists and is not a directory
    fleet.csv: is a directory, where an output file goes
    """
    folder = Path(path or '.')
    if folder.exists() and not folder.is_dir():
        return f'{folder}: it exists and is not a directory'
    if not create and not folder.exists():
        return _creatable(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f'cannot create {folder}: {exc.strerror or exc}'
    if not os.access(folder, os.W_OK | os.X_OK):
        return f'{folder}: not writable'
    for name in files:
        if (folder / name).is_dir():
            return f'{folder / name}: is a directory, where an output file goes'
    return None


def _creatable(folder: Path) -> str | None:
    """Return why ``folder`` (which does not exist) cannot be created, None if it can be."""
    parent = folder.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f'cannot create {folder}: {os.strerror(errno.ENOTDIR)}'
    if not os.access(parent, os.W_OK | os.X_OK):
        return f'cannot create {folder}: {os.strerror(errno.EACCES)}'
    return None


def out_file_problem(path: str, inputs: Sequence[str] = ()) -> str | None:
    """Return why file ``path`` cannot be written (its folder is created), None if it can.

    ``inputs`` are the command's input files: writing over one of them is refused.
    """
    target = Path(path)
    if target.is_dir():
        return f'{target}: is a directory, where the output file goes'
    real = os.path.realpath(target)
    for name in inputs:
        if os.path.realpath(name) == real:
            return f'{target}: is the input file {name}; write the result elsewhere'
    return out_dir_problem(str(target.parent))
