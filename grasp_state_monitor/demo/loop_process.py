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

__all__ = ['ChildProcess', 'LoopProcessError', 'Spinner', 'matched_publishers', 'serve_nodes',
           'spin_until']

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


def matched_publishers(nodes: list[Any]) -> dict[str, int]:
    """Return, per topic the nodes subscribe to, the publishers DDS has matched (fewest).

    A match, not the ROS graph: the graph names a subscription a moment before its
    reader is matched with the writers, and a message sent in between is lost.
    """
    counts: dict[str, int] = {}
    for node in nodes:
        for sub in node.subscriptions:
            n = sub.get_publisher_count()
            counts[sub.topic_name] = min(n, counts.get(sub.topic_name, n))
    return counts


class Spinner:
    """An rclpy context of its own, its nodes and an executor spinning them on a thread.

    :meth:`close` stops the spinning first, then destroys the nodes, then shuts the context
    down, so that with a single-threaded executor (whose callbacks run inside its
    ``spin_once``) no callback meets a node being destroyed (the order whose absence printed
    "The following exception was never retrieved: cannot use Destroyable because
    destruction was requested" at every teardown).

    Args:
        executor_type: An rclpy executor class.
        **kwargs: Its arguments besides the context.
    """

    def __init__(self, executor_type: Any, **kwargs: Any) -> None:
        import rclpy
        from rclpy.context import Context

        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = executor_type(context=self.context, **kwargs)
        self.nodes: list[Any] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=spin_until, args=(self.executor, self._stop),
                                        daemon=True)

    def add(self, *nodes: Any) -> None:
        """Spin these nodes too (they are destroyed by :meth:`close`)."""
        for node in nodes:
            self.nodes.append(node)
            self.executor.add_node(node)

    def start(self) -> None:
        """Start spinning."""
        self._thread.start()

    def close(self) -> None:
        """Stop spinning, destroy the nodes, shut the context down."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        self.context.try_shutdown()


def serve_nodes(conn: Connection, make: Callable[[Any], list[Any]]) -> None:
    """Run the nodes ``make(context)`` builds, on a single-threaded executor, until stopped.

    Sends ``'ready'`` once they spin; answers ``('matched',)`` with
    :func:`matched_publishers` of the nodes and every other request but ``('stop',)`` with
    None; tears down as :meth:`Spinner.close` does.
    """
    from rclpy.executors import SingleThreadedExecutor

    spinner = Spinner(SingleThreadedExecutor)
    try:
        spinner.add(*make(spinner.context))
        spinner.start()
        conn.send('ready')
        while (request := conn.recv()) != ('stop',):
            conn.send(matched_publishers(spinner.nodes) if request == ('matched',) else None)
    finally:
        spinner.close()
    conn.send('stopped')
