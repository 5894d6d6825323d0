"""One rclpy run of a command: its own context, signal handling, cleanup and exit status.

``grasp-state-demo`` and ``grasp-state-play`` each run nodes in a context of their own:

    with RosRun(PROG, params_file) as ros:
        node = ros.add(rclpy.create_node('name', context=ros.context))
        ...
        ros.spin_in_thread(executor)
        ...
        ros.completed = True
    if not ros.completed:
        return ros.exit_status

rclpy installs its SIGINT and SIGTERM handlers only for the default context; a run
installs them for its own, so that both signals shut the context down and the run ends
through its cleanup (without them SIGTERM kills the process, and a recording in progress
is lost). On leaving, the :meth:`RosRun.on_exit` callbacks run (last registered first), the
nodes given to :meth:`RosRun.add` are destroyed and the context is shut down. How the run
ended gives ``status``: a node's refusal of its parameters (which it has logged) or a bag
error is 1, an interruption (Ctrl-C, SIGTERM, external shutdown) is ``interrupted_status``;
those exceptions are swallowed and ``completed`` stays False. Any other error propagates.
"""

from __future__ import annotations

from collections.abc import Callable
import os
import sys
import threading
from typing import Any

from grasp_state_monitor.supervision import parameters

__all__ = ['RosRun']


class RosRun:
    """The rclpy context of one command run (see the module docstring).

    Args:
        prog: The command's name, for its error messages.
        params_file: A ROS parameter file for the context's ``--ros-args`` (None: none).
        interrupted_status: Exit status of a run ended by a signal.
    """

    def __init__(self, prog: str, params_file: str | os.PathLike[str] | None = None, *,
                 interrupted_status: int = 0) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions

        self.prog = prog
        self.interrupted_status = interrupted_status
        args: list[str] = []
        if params_file is not None:
            args = ['--ros-args', '--params-file', os.fspath(params_file), '--log-level',
                    f'{parameters.NODE_NAME}:=warn']
        self.context = Context()
        rclpy.init(args=args, context=self.context,
                   signal_handler_options=SignalHandlerOptions.ALL)
        #: Set by the caller when the run's work is done.
        self.completed = False
        #: Exit status of a run that did not complete (see the module docstring).
        self.status = 0
        self._nodes: list[Any] = []
        self._exits: list[Callable[[], Any]] = []

    @property
    def exit_status(self) -> int:
        """The command's exit status: 0 for a completed run, else :attr:`status`."""
        return 0 if self.completed else self.status

    def stopped(self) -> None:
        """Note that the run was stopped before its end (e.g. its context shut down)."""
        self.completed = False
        self.status = max(self.status, self.interrupted_status)

    def add(self, node: Any) -> Any:
        """Destroy ``node`` when the run ends; return it."""
        self._nodes.append(node)
        return node

    def on_exit(self, callback: Callable[[], Any]) -> None:
        """Call ``callback`` when the run ends, before the nodes are destroyed."""
        self._exits.append(callback)

    def spin_in_thread(self, executor: Any, name: str = 'spin') -> threading.Thread:
        """Spin ``executor`` in a daemon thread until the run ends; return the thread.

        A signal shuts the context down asynchronously: a callback running at that moment
        may fail to publish, which is part of the shutdown, not an error.
        """
        from rclpy.executors import ExternalShutdownException

        def spin() -> None:
            try:
                executor.spin()
            except ExternalShutdownException:
                pass
            except Exception:
                if self.context.ok():
                    raise

        thread = threading.Thread(target=spin, name=name, daemon=True)
        thread.start()

        def stop() -> None:
            executor.shutdown()
            thread.join(timeout=5.0)

        self.on_exit(stop)
        return thread

    def __enter__(self) -> RosRun:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: Any) -> bool:
        from grasp_state_monitor.bags.reader import BagError
        from grasp_state_monitor.ros.node import ConfigurationError
        from rclpy.executors import ExternalShutdownException

        ok = self.context.ok()
        for callback in reversed(self._exits):
            try:
                callback()
            except BagError as error:  # e.g. a recording that cannot be finished
                print(f'{self.prog}: error: {error}', file=sys.stderr)
                self.completed = False
                self.status = 1
        for node in reversed(self._nodes):
            node.destroy_node()
        self.context.try_shutdown()
        if exc is None:
            return False
        if isinstance(exc, ConfigurationError):
            self.status = 1
        elif isinstance(exc, BagError):
            print(f'{self.prog}: error: {exc}', file=sys.stderr)
            self.status = 1
        elif isinstance(exc, (KeyboardInterrupt, ExternalShutdownException)) or (
                isinstance(exc, Exception) and not ok):
            # not ok: a signal shut the context down while the run published
            self.stopped()
        else:
            return False
        return True
