"""How many local processes a command's ``--jobs N`` runs: at most one per usable CPU.

The work of ``grasp-state-replay`` and ``grasp-state-design`` is single-threaded Python that
keeps a CPU busy: processes beyond the CPUs this process may run on only share them, each
with its own copy of the models in memory. A larger ``--jobs`` is lowered to that count,
with a one-line note.
"""

from __future__ import annotations

import os

__all__ = ['capped_jobs', 'usable_cpus']


def usable_cpus() -> int:
    """Return the CPUs this process may run on (its affinity, where the system gives one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # no affinity on this system (macOS, Windows)
        return os.cpu_count() or 1


def capped_jobs(jobs: int, cpus: int | None = None) -> tuple[int, str | None]:
    """Return the local processes to run for ``--jobs jobs``, and the note if fewer.

    Args:
        jobs: The ``--jobs`` asked for (>= 1).
        cpus: The CPUs to run on; :func:`usable_cpus` if None.

    >>> capped_jobs(99, 2)
    (2, '--jobs 99: this machine has 2 usable CPUs: 2 processes run')
    >>> capped_jobs(2, 8)
    (2, None)
    """
    cpus = usable_cpus() if cpus is None else cpus
    if jobs <= cpus:
        return jobs, None
    return cpus, f'--jobs {jobs}: this machine has {cpus} usable CPUs: {cpus} processes run'
