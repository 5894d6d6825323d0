"""Test configuration shared by the whole suite: DDS on loopback, ROS context fixtures.

At import time, before any test module can call ``rclpy.init``, the environment of this
pytest process is confined to 127.0.0.1 by
:func:`grasp_state_monitor.ros.loopback.confine_dds_to_loopback`. Subprocesses started by tests
inherit it, so nodes started as separate processes are confined too.
"""

from collections.abc import Callable, Iterator
import hashlib
import os
import time

from grasp_state_monitor.ros.loopback import confine_dds_to_loopback
import pytest


def _test_domain_id() -> int:
    """Return the ROS_DOMAIN_ID of this pytest process, in 40..89.

    It is derived from the process id so that two test runs on one machine (or a test run
    and nodes on the default domain 0) do not discover each other; under pytest-xdist, from
    the run's id and the worker's number, so that the workers of one run never share one.
    Domains up to 101 keep every Fast DDS port below the Linux ephemeral port range (32768
    and up).
    """
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    if not worker.startswith('gw'):
        return 40 + os.getpid() % 50
    count = max(int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1')), 1)
    run = int(hashlib.sha256(os.environ.get('PYTEST_XDIST_TESTRUNUID', '').encode())
              .hexdigest(), 16)
    return 40 + (run % max(50 // count, 1)) * count + int(worker[2:]) % 50


#: ROS_DOMAIN_ID of this pytest process (see :func:`_test_domain_id`).
TEST_DOMAIN_ID = _test_domain_id()

confine_dds_to_loopback(TEST_DOMAIN_ID)

import rclpy  # noqa: E402  (only after the environment above is set)
from rclpy.context import Context  # noqa: E402
from rclpy.executors import Executor  # noqa: E402


@pytest.fixture(scope='module')
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Return a plane cache directory shared by the tests of one module."""
    return str(tmp_path_factory.mktemp('plane_cache'))


@pytest.fixture
def ros_context() -> Iterator[Context]:
    """Yield an initialised rclpy context of its own, shut down after the test.

    Create nodes with ``rclpy.create_node(name, context=ros_context)`` and executors with
    ``SingleThreadedExecutor(context=ros_context)``.
    """
    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


def _spin_until(
    executor: Executor, predicate: Callable[[], bool], timeout_s: float,
) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout_s`` seconds have passed.

    Args:
        executor: Executor with the nodes to spin added.
        predicate: Condition checked before every spin.
        timeout_s: Longest time to spin, in seconds.

    Returns:
        True if the predicate became true, False on time-out.
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            return False
        executor.spin_once(timeout_sec=min(0.05, remaining))
    return True


@pytest.fixture
def spin_until() -> Callable[[Executor, Callable[[], bool], float], bool]:
    """Provide a function that spins an executor until a condition holds.

    The function, ``spin_until(executor, predicate, timeout_s)``, spins ``executor`` until
    ``predicate()`` is true (and returns True) or until ``timeout_s`` seconds have passed
    (and returns False), so a test can ``assert spin_until(executor, lambda: msgs, 10.0)``.
    """
    return _spin_until
