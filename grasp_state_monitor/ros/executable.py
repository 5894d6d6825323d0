"""The main loop of the package's node executables.

``grasp_state_monitor``, ``grasp_state_guard``, ``grasp_state_robotiq`` and
``grasp_state_tsf85`` each run one node in rclpy's default context, whose SIGINT and
SIGTERM handlers rclpy installs: :func:`run_node` makes the node, spins it until a signal
shuts the context down, and cleans up (commands that run nodes in a context of their own
use :class:`~grasp_state_monitor.ros.run.RosRun`).

Before spinning, the heap made at start is frozen (:func:`freeze_start_heap`): the modules,
the finger models and their planes, some 25,000-50,000 objects that live as long as the
process. Python's cyclic collector otherwise walks all of them in each full collection, and
stalls the callback it interrupts: measured in the monitor with three fingers at 1 kHz
(``bench/bench_node.py --fingers 3``), a 36-40 ms collection inside a callback (a
JointState's or the diagnostics timer's) 17-20 s after the start of every traced run, which
delays the instants behind it; with the heap frozen, none while the node spins.
"""

from __future__ import annotations

from collections.abc import Callable
import gc
from typing import Any

__all__ = ['freeze_start_heap', 'run_node']


def freeze_start_heap() -> int:
    """Collect once, then move every object alive into the collector's permanent generation.

    Objects made afterwards are collected as before; the frozen ones are still freed when
    their last reference goes, and only cyclic garbage among them is never collected. Returns
    the number of objects frozen (:func:`gc.get_freeze_count`).
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def run_node(make: Callable[[], Any], spin: Callable[[Any], None] | None = None,
             refusals: tuple[type[BaseException], ...] = ()) -> int:
    """Make a node in the initialised default context, spin it until Ctrl-C or SIGTERM.

    The heap made with the node is frozen before the first callback (:func:`freeze_start_heap`).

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
        freeze_start_heap()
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
