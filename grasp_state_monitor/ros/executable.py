"""The main loop of the package's node executables.

``grasp_state_monitor``, ``grasp_state_guard``, ``grasp_state_robotiq`` and
``grasp_state_tsf85`` each run one node in rclpy's default context, whose SIGINT and
SIGTERM handlers rclpy installs: :func:`run_node` makes the node, spins it until a signal
shuts the context down, and cleans up (commands that run nodes in a context of their own
use :class:`~grasp_state_monitor.ros.run.RosRun`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ['run_node']


def run_node(make: Callable[[], Any], spin: Callable[[Any], None] | None = None,
             refusals: tuple[type[BaseException], ...] = ()) -> int:
    """Make a node in the initialised default context, spin it until Ctrl-C or SIGTERM.

    Args:
        make: Returns the node, or None when it refused to start (having said why).
        spin: Runs the node's callbacks until the context shuts down (``rclpy.spin`` if
            None).
        refusals: Exceptions of ``make`` that are a refusal the node has logged.

    Returns:
        0 after a clean shutdown, 1 after a refusal. An error raised while a signal shuts
        the context down (a callback that can no longer publish) is part of the shutdown;
        any other propagates. The node is destroyed and the context shut down either way.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    node = None
    try:
        node = make()
        if node is None:
            return 1
        (spin or rclpy.spin)(node)
    except refusals:
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
