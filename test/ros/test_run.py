"""Tests of RosRun, the rclpy run of a command: cleanup, exit status and signals."""

import os
from pathlib import Path
import signal
import sys
import time

from grasp_state_monitor.bags import BagError
from grasp_state_monitor.ros.node import ConfigurationError
from grasp_state_monitor.ros.run import RosRun
from grasp_state_monitor.supervision import parameters
from processes import running
import pytest
import rclpy
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import uninstall_signal_handlers

pytestmark = pytest.mark.ros


@pytest.fixture(autouse=True)
def _restore_signal_handlers():
    """Give pytest its own SIGINT and SIGTERM handlers back (a run installs rclpy's)."""
    yield
    uninstall_signal_handlers()


def test_a_completed_run_cleans_up_in_order_and_exits_0():
    calls = []
    with RosRun('prog', interrupted_status=130) as ros:
        assert ros.context.ok()
        node = ros.add(rclpy.create_node('run_test', context=ros.context))
        ros.on_exit(lambda: calls.append(('first', node.get_name())))
        ros.on_exit(lambda: calls.append(('second', node.get_name())))
        ros.completed = True
    # last registered first, and both before the node is destroyed
    assert calls == [('second', 'run_test'), ('first', 'run_test')]
    assert not ros.context.ok()
    with pytest.raises(InvalidHandle):                   # the node was destroyed
        node.get_node_names()
    assert (ros.status, ros.exit_status) == (0, 0)


def test_a_run_left_without_completing_exits_with_its_status():
    with RosRun('prog', interrupted_status=130) as ros:
        pass
    assert (ros.completed, ros.exit_status) == (False, 0)
    with RosRun('prog', interrupted_status=130) as ros:
        ros.stopped()
    assert (ros.completed, ros.status, ros.exit_status) == (False, 130, 130)


def test_stopped_keeps_the_larger_status():
    with RosRun('prog', interrupted_status=0) as ros:
        ros.status = 1
        ros.completed = True
        ros.stopped()
    assert (ros.completed, ros.exit_status) == (False, 1)


def test_a_refused_configuration_exits_1_quietly(capsys):
    with RosRun('prog', interrupted_status=130) as ros:
        raise ConfigurationError('the node logged why')
    assert (ros.status, ros.exit_status) == (1, 1)
    assert capsys.readouterr().err == ''
    assert not ros.context.ok()


def test_a_bag_error_is_printed_and_exits_1(capsys):
    with RosRun('prog') as ros:
        raise BagError('in.db3: cannot open bag')
    assert ros.exit_status == 1
    assert capsys.readouterr().err == 'prog: error: in.db3: cannot open bag\n'


def test_a_bag_error_in_a_cleanup_fails_a_completed_run(capsys):
    calls = []

    def fail() -> None:
        raise BagError('out: recording failed')

    with RosRun('prog') as ros:
        node = ros.add(rclpy.create_node('run_cleanup', context=ros.context))
        ros.on_exit(lambda: calls.append('after'))
        ros.on_exit(fail)
        ros.completed = True
    assert calls == ['after']                    # the other cleanups still run
    assert (ros.completed, ros.exit_status) == (False, 1)
    assert capsys.readouterr().err == 'prog: error: out: recording failed\n'
    with pytest.raises(InvalidHandle):
        node.get_node_names()


@pytest.mark.parametrize('interruption', [KeyboardInterrupt, ExternalShutdownException])
def test_an_interruption_exits_with_the_interrupted_status(interruption):
    with RosRun('prog', interrupted_status=130) as ros:
        raise interruption()
    assert (ros.completed, ros.exit_status) == (False, 130)


def test_other_errors_propagate_after_the_cleanup():
    calls = []
    with pytest.raises(RuntimeError, match=r'^a defect$'), RosRun('prog') as ros:
        ros.on_exit(lambda: calls.append('cleanup'))
        raise RuntimeError('a defect')
    assert calls == ['cleanup']
    assert not ros.context.ok()


def test_an_error_after_the_context_shut_down_counts_as_a_stop():
    """A signal shuts the context down while the run publishes: that is a stop, not a crash."""
    with RosRun('prog', interrupted_status=130) as ros:
        ros.context.shutdown()
        raise RuntimeError('publish failed: context is not valid')
    assert ros.exit_status == 130


def test_spin_in_thread_spins_until_the_run_ends():
    ticks = []
    with RosRun('prog') as ros:
        node = ros.add(rclpy.create_node('run_spin', context=ros.context))
        node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
        executor = SingleThreadedExecutor(context=ros.context)
        executor.add_node(node)
        thread = ros.spin_in_thread(executor, 'test_spin')
        assert thread.name == 'test_spin' and thread.daemon
        deadline = time.monotonic() + 10.0
        while len(ticks) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        ros.completed = True
    assert len(ticks) >= 3
    assert not thread.is_alive()


def test_the_parameter_file_reaches_the_monitor_node(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text(f'{parameters.NODE_NAME}:\n  ros__parameters:\n    answer: 42\n')
    with RosRun('prog', params) as ros:
        node = ros.add(rclpy.create_node(
            parameters.NODE_NAME, context=ros.context,
            automatically_declare_parameters_from_overrides=True))
        assert node.get_parameter('answer').value == 42
        ros.completed = True


SIGNAL_SCRIPT = r"""
import os
import sys
import time

from grasp_state_monitor.ros.loopback import confine_dds_to_loopback

confine_dds_to_loopback(int(os.environ['ROS_DOMAIN_ID']))

from grasp_state_monitor.ros.run import RosRun
import rclpy
from rclpy.executors import SingleThreadedExecutor

with RosRun('prog', interrupted_status=int(sys.argv[1])) as ros:
    node = ros.add(rclpy.create_node('run_signal', context=ros.context))
    executor = SingleThreadedExecutor(context=ros.context)
    executor.add_node(node)
    ros.spin_in_thread(executor)
    ros.on_exit(lambda: print('cleanup', flush=True))
    print('ready', flush=True)
    deadline = time.monotonic() + 60.0
    while ros.context.ok() and time.monotonic() < deadline:
        time.sleep(0.02)
    if ros.context.ok():
        ros.completed = True
    else:
        ros.stopped()
print('status', ros.exit_status, flush=True)
sys.exit(ros.exit_status)
"""


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_run_through_its_cleanup(signum, tmp_path):
    script = Path(tmp_path) / 'run_signal.py'
    script.write_text(SIGNAL_SCRIPT)
    with running([sys.executable, str(script), '130'], env=dict(os.environ)) as proc:
        assert proc.stdout.readline() == 'ready\n'
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert out.splitlines() == ['cleanup', 'status 130']
