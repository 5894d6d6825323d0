"""Where a search's evaluations run: this process, local processes or a Dask cluster.

An engine maps :func:`~grasp_state_monitor.design.evaluate.evaluate` over a batch of designs
and returns the records **in the batch's order**, whatever order they finish in, so the
search (and so its result for a seed) does not depend on the engine. ``--jobs N`` runs N
local processes (``spawn``: they start clean), ``--scheduler ADDRESS`` the workers of an
existing ``dask.distributed`` cluster, which must import this package (DESIGN.md sect. 6:
a local cluster binds 127.0.0.1 only).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import as_completed, Executor, ProcessPoolExecutor
import contextlib
import multiprocessing
from typing import Any

from grasp_state_monitor.design.evaluate import DesignProblem, evaluate
from grasp_state_monitor.design.space import DesignError

__all__ = ['Mapper', 'engine']

#: Evaluates a batch of designs; calls ``tick()`` as each one finishes; returns the records
#: in the batch's order.
Mapper = Callable[[Sequence[Sequence[float]], Callable[[], None]], list[dict[str, Any]]]


def _serial(problem: DesignProblem) -> Mapper:
    def run(batch: Sequence[Sequence[float]], tick: Callable[[], None]) -> list[dict[str, Any]]:
        out = []
        for values in batch:
            out.append(evaluate(problem, tuple(values)))
            tick()
        return out

    return run


def _on(executor: Executor, problem: DesignProblem) -> Mapper:
    def run(batch: Sequence[Sequence[float]], tick: Callable[[], None]) -> list[dict[str, Any]]:
        futures = [executor.submit(evaluate, problem, tuple(float(v) for v in values))
                   for values in batch]
        for _ in as_completed(futures):
            tick()
        return [f.result() for f in futures]

    return run


def _dask_executor(address: str, timeout_s: float) -> contextlib.AbstractContextManager[Any]:
    """Return a context that connects to the scheduler and yields its executor."""
    try:
        from distributed import Client

        client = Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise DesignError(f'--scheduler {address}: cannot connect to the Dask scheduler: '
                          f'{exc}') from None

    @contextlib.contextmanager
    def session() -> Iterator[Any]:
        try:
            yield client.get_executor(pure=False)
        finally:
            client.close()

    return session()


@contextlib.contextmanager
def engine(problem: DesignProblem, jobs: int = 1, scheduler: str | None = None,
           timeout_s: float = 10.0) -> Iterator[Mapper]:
    """Yield the mapper of a search: Dask if ``scheduler``, else ``jobs`` local processes.

    Raises:
        DesignError: naming ``--scheduler`` if the scheduler cannot be reached.
    """
    if scheduler:
        with _dask_executor(scheduler, timeout_s) as executor:
            yield _on(executor, problem)
    elif jobs > 1:
        context = multiprocessing.get_context('spawn')
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            yield _on(pool, problem)
    else:
        yield _serial(problem)
