"""A piece of a demo loop in a process of its own, as a user runs each node: one GIL each.

In one process, a simulated device's physics, its Modbus server, the bridge's link thread and
the executors of the monitor and the guard share one interpreter lock: a report of the
monitor then stalls the gripper's clock (the 2F-85 loop measured a realtime factor of
0.07-0.21 over the grasp's first 60 ms, 120-205 ms of wall time between two 5 ms samples).
:class:`ChildProcess` starts a function in a fresh interpreter (``spawn``: no rclpy state is
inherited; the environment, and so the caller's DDS confinement, is) and talks to it over a
pipe: the child sends one message when it is ready, then answers each request the parent
sends with one reply; ``('stop',)`` ends it. :func:`serve_nodes` is the child of one or more
rclpy nodes spun until the parent stops them, torn down in an order that leaves no callback
running on a destroyed node.
"""

from __future__ import annotations

from collections.abc import Callable
import multiprocessing
from multiprocessing.connection import Connection
import threading
import traceback
from typing import Any

from grasp_state_monitor.errors import GraspStateError

__all__ = ['ChildProcess', 'LoopProcessError', 'serve_nodes', 'spin_until']

_SPAWN = multiprocessing.get_context('spawn')
#: Wall-clock s a child may take to stop before it is terminated.
STOP_TIMEOUT_S = 10.0


class LoopProcessError(GraspStateError, RuntimeError):
    """A child of the loop failed, or did not answer in time (its traceback in the text)."""


class ChildProcess:
    """A function run in a spawned process, with a request-reply pipe (module docstring).

    Args:
        target: A module-level function ``target(conn, *args)``; it sends one message when
            ready, then one reply per request until ``('stop',)``.
        *args: Its arguments (picklable).
        ready_timeout: Wall-clock s to wait for the ready message.

    Raises:
        LoopProcessError: if the child failed or was not ready in time.
    """

    def __init__(self, target: Callable[..., None], *args: Any,
                 ready_timeout: float = 60.0) -> None:
        self._conn, child = _SPAWN.Pipe()
        self._proc = _SPAWN.Process(target=_guarded, args=(target, child, *args), daemon=True,
                                    name=getattr(target, '__name__', 'child'))
        self._proc.start()
        child.close()
        self.ready = self._receive(ready_timeout)

    def ask(self, *request: Any, timeout: float = 30.0) -> Any:
        """Send a request; return the child's reply (raise its failure)."""
        self._conn.send(request)
        return self._receive(timeout)

    def _receive(self, timeout: float) -> Any:
        if not self._conn.poll(timeout):
            raise LoopProcessError(f'{self._proc.name}: no answer within {timeout:g} s')
        try:
            reply = self._conn.recv()
        except EOFError:
            raise LoopProcessError(f'{self._proc.name}: the process ended (exit code '
                                   f'{self._proc.exitcode})') from None
        if isinstance(reply, LoopProcessError):
            raise reply
        return reply

    def close(self) -> None:
        """Stop the child (its own teardown), terminate it if it does not stop."""
        if self._proc.is_alive():
            try:
                self._conn.send(('stop',))
                self._conn.poll(STOP_TIMEOUT_S)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self._proc.join(STOP_TIMEOUT_S)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(STOP_TIMEOUT_S)
        self._conn.close()


def _guarded(target: Callable[..., None], conn: Connection, *args: Any) -> None:
    try:
        target(conn, *args)
    except Exception:  # the parent raises it: the child has no one to tell but the pipe
        conn.send(LoopProcessError(traceback.format_exc()))


def spin_until(executor: Any, stop: threading.Event) -> None:
    """Spin ``executor`` until ``stop`` is set (at most 50 ms later)."""
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)


def serve_nodes(conn: Connection, make: Callable[[Any], list[Any]]) -> None:
    """Run the nodes ``make(context)`` builds, on a single-threaded executor, until stopped.

    Sends ``'ready'`` once they spin; answers every request but ``('stop',)`` with None.
    The teardown: the spinning stops first, then the nodes are destroyed, then the context
    is shut down, so no callback meets a node being destroyed.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes: list[Any] = []
    stop = threading.Event()
    spin = threading.Thread(target=spin_until, args=(executor, stop), daemon=True)
    try:
        nodes = make(context)
        for node in nodes:
            executor.add_node(node)
        spin.start()
        conn.send('ready')
        while conn.recv() != ('stop',):
            conn.send(None)
    finally:
        stop.set()
        if spin.is_alive():
            spin.join()
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        context.try_shutdown()
    conn.send('stopped')
