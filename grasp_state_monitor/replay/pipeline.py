"""The replay of one bag as a pipeline of processes: read, supervise, write, side by side.

A batch replay (:mod:`~grasp_state_monitor.replay.batch`) does three kinds of work on each
piece of a bag: it makes the piece ready (reads and decodes its messages, checks and joins
them in columns, predicts the joined states), it decides them (every finger's reports, in
the order of the messages), and it writes the timeline's rows into ``timeline.csv``. Only
the decisions carry a state made of what was decided before; the preparation depends on
the bag alone, and the writing on the rows alone. So on a machine with a second core the
preparation and the writing run in processes of their own, forked from the replay's once
it is set up, while it decides (each piece goes through pipes, pickled: the prepared
columns in, the timeline's columns out):

* :func:`forked_items` runs a generator (the pieces of the bag, decoded) in a child process
  and yields its items here, one piece ahead at most (a pipe holds one piece in flight, so
  the memory is still set by the piece);
* :class:`ForkedConsumer` runs a timeline consumer (the CSV writer) in a child process:
  :meth:`~ForkedConsumer.feed` hands it a piece, :meth:`~ForkedConsumer.finish` waits for it
  and takes back the consumer as it ended (its ``rows``, its ``error``), which the proxy
  then answers for.

The children run :data:`CHILD_NICENESS` nicer than the replay's process: the supervision is
the longest stage, and with three busy processes on two cores each would otherwise get two
thirds of a core. The outputs are those of the replay in one process, byte for byte (the
same code, the same order of pieces); the tests hold them to it.

What does not fork: a process without a second usable CPU or without the ``fork`` start
method (:func:`can_fork`), a bag shorter than :data:`FORK_MIN_BYTES` (:func:`worth_forking`:
the children's start would cost more than they save), and the fleet's workers, which
already run one bag per CPU. A
child that fails or dies is a refusal for the reader (the replay falls back on the
messages, which reads the bag again and names its problem) and an ``error`` for the
writer; a child never outlives the replay (:meth:`ForkedConsumer.discard`, and the
children are daemons).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
import contextlib
import multiprocessing
import os
from pathlib import Path
import pickle
from typing import Any, TypeVar

__all__ = ['CHILD_NICENESS', 'FORK_MIN_BYTES', 'ForkedConsumer', 'can_fork', 'forked_items',
           'worth_forking']

_Item = TypeVar('_Item')
#: Message kinds through the pipes.
_ITEM, _END, _FAILED = 0, 1, 2


#: Storage bytes from which a bag is worth forking for (about 60 000 set-2 messages). Below,
#: the children's start (a process, rosbags' import, the bag's types) outweighs the reading
#: and writing they take off the supervision.
FORK_MIN_BYTES = 8 << 20


def worth_forking(bag: str | os.PathLike[str]) -> bool:
    """Whether a bag is long enough for its reading and writing to go to processes of their own.

    Its storage files (a rosbag2 directory's ``.db3`` and ``.mcap``, or a ROS 1 file) hold
    at least :data:`FORK_MIN_BYTES`; False for a path that is neither.
    """
    path = Path(bag)
    try:
        files = ([p for p in path.iterdir() if p.suffix in ('.db3', '.mcap')]
                 if path.is_dir() else [path])
        return sum(p.stat().st_size for p in files) >= FORK_MIN_BYTES
    except OSError:
        return False


def can_fork() -> bool:
    """Whether a replay can put its reading and writing in processes of their own.

    It needs a second CPU usable by this process and the ``fork`` start method (Linux).
    """
    if 'fork' not in multiprocessing.get_all_start_methods():
        return False
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        cpus = os.cpu_count() or 1
    return cpus >= 2


def _context() -> Any:
    return multiprocessing.get_context('fork')


def _produce(make: Callable[[], Iterator[Any]], conn: Any) -> None:
    """Send every item of ``make()``, then the end or the failure (the reading child)."""
    _yield_to_parent()
    try:
        for item in make():
            conn.send_bytes(pickle.dumps((_ITEM, item), pickle.HIGHEST_PROTOCOL))
        conn.send_bytes(pickle.dumps((_END, None)))
    except BrokenPipeError:    # the replay stopped reading: nothing to tell it
        pass
    except BaseException as exc:   # anything: the parent is told, and falls back
        with contextlib.suppress(OSError):
            conn.send_bytes(pickle.dumps((_FAILED, f'{type(exc).__name__}: {exc}')))
    conn.close()
    _leave()


#: How much nicer than the replay's process its children run (``os.nice``).
CHILD_NICENESS = 10


def _yield_to_parent() -> None:
    """Lower this child's priority, so that the replay's own process keeps a core.

    The supervision is the pipeline's longest stage; with three busy processes on two
    cores, the scheduler would otherwise give each two thirds of a core.
    """
    with contextlib.suppress(OSError):
        os.nice(CHILD_NICENESS)


def _leave() -> None:
    """End a child at once: no exit handlers or stream flushes inherited from the parent.

    They are the parent's to run (a lock that another of its threads held at the fork
    would never be released here).
    """
    os._exit(0)


def forked_items(make: Callable[[], Iterator[_Item]], failed: Callable[[str], _Item]
                 ) -> Generator[_Item, None, None]:
    """Yield the items of ``make()``, made in a forked child process, one ahead at most.

    Args:
        make: Makes the generator (called in the child; its items must pickle).
        failed: Makes the last item when the child fails or dies, from the reason.

    Closing this generator early (the caller stops reading) ends the child.
    """
    ctx = _context()
    mine, theirs = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_produce, args=(make, theirs), daemon=True,
                        name='grasp-state-replay-read')
    child.start()
    theirs.close()
    try:
        while True:
            try:
                kind, value = pickle.loads(mine.recv_bytes())
            except EOFError:
                child.join()
                yield failed(f'the reading process ended (exit code {child.exitcode})')
                return
            if kind == _END:
                return
            if kind == _FAILED:
                yield failed(f'the reading process failed: {value}')
                return
            yield value
    finally:
        mine.close()
        if child.is_alive():
            child.kill()
        child.join()


def _consume(consumer: Any, conn: Any) -> None:
    """Feed every piece to ``consumer``; at the end, send it back (the writing child)."""
    _yield_to_parent()
    try:
        while True:
            kind, value = pickle.loads(conn.recv_bytes())
            if kind == _END:
                consumer.finish()
                conn.send_bytes(pickle.dumps((_END, consumer), pickle.HIGHEST_PROTOCOL))
                return
            consumer.feed(value)
    except EOFError:    # discarded
        pass
    except BaseException as exc:   # anything: the parent is told at the end
        with contextlib.suppress(OSError):
            conn.send_bytes(pickle.dumps((_FAILED, f'{type(exc).__name__}: {exc}')))
    conn.close()
    _leave()


class ForkedConsumer:
    """A timeline consumer run in a forked child process (see the module docstring).

    Args:
        consumer: The consumer (it and what it ends with must pickle). It is forked at
            once, as it is; this object then stands for it.

    Attributes:
        consumer: The consumer: as given until :meth:`finish`, then as it ended in the
            child. Its attributes are this object's (``rows``, ``error``, ``path``, ...).
    """

    def __init__(self, consumer: Any) -> None:
        self.consumer = consumer
        ctx = _context()
        self._conn, theirs = ctx.Pipe(duplex=True)
        self._child = ctx.Process(target=_consume, args=(consumer, theirs), daemon=True,
                                  name='grasp-state-replay-write')
        self._child.start()
        theirs.close()
        self._failure: str | None = None

    def __getattr__(self, name: str) -> Any:
        if name == 'consumer':   # not set yet (unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.consumer, name)

    def feed(self, columns: Any) -> None:
        """Hand a piece of the timeline to the child."""
        if self._failure is not None:
            return
        try:
            self._conn.send_bytes(pickle.dumps((_ITEM, columns), pickle.HIGHEST_PROTOCOL))
        except OSError as exc:   # the child is gone: finish() says why
            self._failure = f'the writing process is gone ({type(exc).__name__})'

    def finish(self) -> None:
        """Let the child finish its consumer; take the consumer back as it ended.

        If the child failed or died, the consumer's ``error`` (where it has one) says so.
        """
        if self._failure is None:
            try:
                self._conn.send_bytes(pickle.dumps((_END, None)))
                kind, value = pickle.loads(self._conn.recv_bytes())
            except (OSError, EOFError) as exc:
                kind, value = _FAILED, f'the writing process ended ({type(exc).__name__})'
            if kind == _END:
                self.consumer = value
            else:
                self._failure = value
        self._close()
        if self._failure is not None and hasattr(self.consumer, 'error'):
            self.consumer.error = OSError(self._failure)

    def discard(self) -> None:
        """End the child at once, without finishing (the replay drops this consumer).

        Nothing it still holds is written after this returns.
        """
        self._child.kill()
        self._close()

    def _close(self) -> None:
        self._conn.close()
        self._child.join(timeout=5.0)
        if self._child.is_alive():
            self._child.kill()
            self._child.join()
