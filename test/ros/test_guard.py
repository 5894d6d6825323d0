"""The grasp guard node over real DDS (confined to 127.0.0.1 by conftest.py).

A driver node stands in for the monitor: it publishes ``/grasp_state_monitor/<finger>/outcome``
and ``.../recommended_actuator_torque`` with the monitor's latched QoS, and records what the
guard sends on the command topics and on ``/grasp_state_guard/<finger>/regrasp``.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterator
import contextlib
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.ros.guard import GraspStateGuardNode
from grasp_state_monitor.ros.node import ConfigurationError, LATCHED_QOS
from grasp_state_monitor.supervision.advice_message import ADVICE_LABEL
from grasp_state_monitor.supervision.guard_policy import Action
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import (
    Float64,
    Float64MultiArray,
    MultiArrayDimension,
    MultiArrayLayout,
    String,
)

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
#: Issue 11's actuator: [0.002, 0.04] N m, Ta = 0.02 N m; 0.05 N m/s, 50 Hz decisions.
ACTUATOR = {'finger.torque_min': 0.002, 'finger.torque_max': 0.04,
            'finger.initial_torque': 0.02, 'finger.rate_limit': 0.05,
            'finger.open_torque': 0.0, 'control_rate': 50.0}
#: Largest step of a command: the rate limit over two control periods (a late tick).
MAX_STEP = 0.05 * 2.0 / 50.0


class Harness:
    """The guard under test plus a driver node standing in for the monitor."""

    def __init__(self, overrides: dict[str, Any], fingers: tuple[str, ...] = ('finger',),
                 command_topics: tuple[str, ...] = ('finger/effort_controller/commands',)
                 ) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.guard = GraspStateGuardNode(
            context=self.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        io = rclpy.create_node('test_monitor', context=self.context)
        self.io = io
        self.outcome = {f: io.create_publisher(String, f'/grasp_state_monitor/{f}/outcome',
                                               LATCHED_QOS) for f in fingers}
        self.torque = {f: io.create_publisher(
            Float64, f'/grasp_state_monitor/{f}/recommended_actuator_torque', LATCHED_QOS)
            for f in fingers}
        self.stiffness = {f: io.create_publisher(
            Float64, f'/grasp_state_monitor/{f}/recommended_spring_stiffness', LATCHED_QOS)
            for f in fingers}
        self.commands: dict[str, list[tuple[float, list[float], str]]] = defaultdict(list)
        self.regrasps: dict[str, list[str]] = defaultdict(list)
        for topic in command_topics:
            io.create_subscription(
                Float64MultiArray, topic,
                lambda m, t=topic: self.commands[t].append(
                    (time.monotonic(), list(m.data), m.layout.dim[0].label)), 100)
        for f in fingers:
            io.create_subscription(String, f'/grasp_state_guard/{f}/regrasp',
                                   lambda m, f=f: self.regrasps[f].append(m.data), 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.guard)
        self.executor.add_node(io)

    def advise(self, outcome: str, torque: float, finger: str = 'finger',
               stiffness: float = math.nan) -> None:
        """Publish the monitor's outcome, recommended torque (N m) and stiffness (N m/rad)."""
        self.torque[finger].publish(Float64(data=float(torque)))
        self.stiffness[finger].publish(Float64(data=float(stiffness)))
        self.outcome[finger].publish(String(data=outcome))

    def spin_for(self, seconds: float) -> None:
        """Spin both nodes for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0.0:
            self.executor.spin_once(timeout_sec=min(remaining, 0.005))

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 5.0) -> bool:
        """Spin until ``predicate()`` holds (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def sent(self, topic: str = 'finger/effort_controller/commands') -> list[float]:
        """Return the first element of every command received on ``topic`` (N m)."""
        return [data[0] for _, data, _ in self.commands[topic]]

    def close(self) -> None:
        """Destroy the nodes and shut the context down."""
        self.executor.shutdown()
        self.guard.destroy_node()
        self.io.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def harness_factory() -> Iterator[Callable[..., Harness]]:
    made: list[Harness] = []

    def make(*args: Any, **kwargs: Any) -> Harness:
        made.append(Harness(*args, **kwargs))
        return made[-1]

    yield make
    for harness in made:
        harness.close()


def _assert_ramp(values: list[float], start: float, target: float) -> None:
    """Assert a monotone ramp from ``start`` to ``target`` in steps of at most MAX_STEP."""
    assert values, 'no command received'
    steps = [b - a for a, b in zip([start, *values], values, strict=False)]
    assert all(abs(s) <= MAX_STEP + 1e-12 for s in steps), steps
    assert all(math.copysign(1.0, s) == math.copysign(1.0, target - start) for s in steps)
    assert values[-1] == target


def test_ejection_ramps_the_command_to_the_recommendation(harness_factory) -> None:
    h = harness_factory({**ACTUATOR, 'enabled': True})
    h.spin_for(0.2)
    assert h.sent() == []  # nothing to act on: the hand keeps its own torque
    h.advise('EJECTION_CLOSING', 0.0113)
    assert h.spin_until(lambda: h.sent()[-1:] == [0.0113], timeout_s=5.0)
    values = h.sent()
    _assert_ramp(values, 0.02, 0.0113)
    # 0.0087 N m at 0.05 N m/s: at least 0.0087 / MAX_STEP = 4.35 steps, 0.17 s of ramp.
    assert len(values) >= 5
    times = [t for t, _, _ in h.commands['finger/effort_controller/commands']]
    assert times[-1] - times[0] >= (0.0087 - 2 * MAX_STEP) / 0.05 - 0.02
    assert {label for _, _, label in h.commands['finger/effort_controller/commands']} == {
        'finger'}
    # At the recommendation the guard holds: no further command.
    h.spin_for(0.3)
    assert h.sent() == values
    assert h.guard.decision('finger').action is Action.HOLD
    assert h.regrasps['finger'] == []


def test_with_use_sim_time_the_guard_decides_and_ramps_on_the_simulated_clock(
        harness_factory) -> None:
    from rosgraph_msgs.msg import Clock

    h = harness_factory({**ACTUATOR, 'enabled': True, 'use_sim_time': True})
    clock = h.io.create_publisher(Clock, '/clock', 10)

    def publish_clock(t: float) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(t), round((t - int(t)) * 1e9)
        clock.publish(msg)

    assert h.spin_until(lambda: clock.get_subscription_count() > 0)
    publish_clock(100.0)
    assert h.spin_until(lambda: h.guard.last_tick_s >= 100.0 - 1e-9)
    h.advise('EJECTION_CLOSING', 0.0113)
    assert h.spin_until(lambda: h.guard.monitor_outcome('finger') == 'EJECTION_CLOSING')
    # The simulated clock stands still: however long the wall clock runs, no tick, no ramp.
    tick = h.guard.last_tick_s
    h.spin_for(0.3)
    assert h.guard.last_tick_s == tick and h.sent() == []
    # 0.1 simulated s in steps of 5 ms: the ramp moves 0.05 N m/s x 0.1 s = 0.005 N m.
    for i in range(1, 21):
        publish_clock(100.0 + 0.005 * i)
        assert h.spin_until(lambda i=i: h.guard.last_tick_s >= 100.0 + 0.005 * i - 0.02 - 1e-9)
    h.spin_for(0.1)
    assert h.guard.last_tick_s <= 100.1 + 1e-9
    assert 0.02 - h.guard.command('finger') == pytest.approx(0.005, abs=2 * MAX_STEP)


def test_recommendation_beyond_the_limits_is_clamped(harness_factory) -> None:
    h = harness_factory({**ACTUATOR, 'enabled': True, 'finger.initial_torque': 0.038})
    h.advise('STABLE_EQUILIBRIUM', 0.06)
    assert h.spin_until(lambda: h.sent()[-1:] == [0.04], timeout_s=5.0)
    h.spin_for(0.2)
    values = h.sent()
    _assert_ramp(values, 0.038, 0.04)
    assert max(values) == 0.04
    assert 'clamped to [0.002, 0.04] N m' in h.guard.decision('finger').reason


def test_ejection_that_no_torque_saves_opens_and_regrasps(harness_factory) -> None:
    h = harness_factory({**ACTUATOR, 'enabled': True})
    h.advise('EJECTION_CLOSING', math.nan)
    assert h.spin_until(lambda: bool(h.regrasps['finger']) and h.sent()[-1:] == [0.0],
                        timeout_s=5.0)
    h.spin_for(0.2)
    assert h.regrasps['finger'] == [
        "EJECTION_CLOSING: no torque within the monitor's limits saves the grasp: open "
        '(Ta -> 0 N m) and regrasp']
    _assert_ramp(h.sent(), 0.02, 0.0)
    # The object is then lost: the guard keeps the finger open, with no new announcement.
    h.advise('NO_CONTACT', math.nan)
    h.spin_for(0.2)
    assert len(h.regrasps['finger']) == 1
    assert h.guard.decision('finger').action is Action.REGRASP


def _advice_array(outcome: str, torque: float) -> Float64MultiArray:
    layout = MultiArrayLayout(dim=[MultiArrayDimension(label=ADVICE_LABEL, size=4, stride=4)])
    return Float64MultiArray(layout=layout, data=[
        float(Outcome(outcome).code), torque, math.nan, math.nan])


def test_an_outcome_with_its_advice_in_one_array_is_decided_on_at_once(
        harness_factory) -> None:
    """No wait for advice on its way, nor for the next tick (one every 100 s here)."""
    h = harness_factory({**ACTUATOR, 'enabled': True, 'control_rate': 0.01})
    advice = h.io.create_publisher(Float64MultiArray, '/grasp_state_monitor/finger/advice',
                                   LATCHED_QOS)
    h.spin_for(0.2)
    advice.publish(_advice_array('EJECTION_CLOSING', math.nan))
    assert h.spin_until(lambda: bool(h.regrasps['finger']), timeout_s=5.0)
    assert h.guard.decision('finger').action is Action.REGRASP
    advice.publish(_advice_array('EJECTION_CLOSING', 0.03))  # a recommendation after all
    assert h.spin_until(lambda: h.guard.decision('finger').action is Action.RAMP)
    # A malformed array is ignored (logged), the last decision stands.
    advice.publish(Float64MultiArray(data=[1.0]))
    h.spin_for(0.1)
    assert h.guard.decision('finger').action is Action.RAMP


def test_disabled_guard_sends_nothing_then_starts_from_the_initial_torque(
        harness_factory) -> None:
    h = harness_factory(ACTUATOR)  # enabled defaults to false
    assert h.guard.get_parameter('enabled').value is False
    h.advise('EJECTION_CLOSING', 0.0113)
    h.spin_for(0.5)
    assert h.commands['finger/effort_controller/commands'] == []
    decision = h.guard.decision('finger')
    assert decision is not None and decision.action is Action.HOLD
    assert decision.target == 0.0113  # it would have ramped there, and says so in its log
    h.advise('EJECTION_CLOSING', math.nan)
    h.spin_for(0.3)
    assert h.regrasps['finger'] == [] and h.commands['finger/effort_controller/commands'] == []
    # Enabled at runtime: the ramp starts from the hand's own torque, 0.02 N m.
    h.advise('EJECTION_CLOSING', 0.0113)
    result = h.guard.set_parameters([Parameter('enabled', value=True)])[0]
    assert result.successful
    assert h.spin_until(lambda: h.sent()[-1:] == [0.0113], timeout_s=5.0)
    _assert_ramp(h.sent(), 0.02, 0.0113)


def test_spring_stiffness_is_ramped_on_its_own_topic_when_the_torque_does_not_help(
        harness_factory) -> None:
    stiffness = 'finger/stiffness_controller/commands'
    h = harness_factory({**ACTUATOR, 'enabled': True,
                         'finger.stiffness_command_topic': stiffness,
                         'finger.stiffness_min': 0.0005, 'finger.stiffness_max': 0.01,
                         'finger.stiffness_rate_limit': 0.02,
                         'finger.initial_stiffness': 0.001},
                        command_topics=('finger/effort_controller/commands', stiffness))
    h.advise('EJECTION_CLOSING', math.nan, stiffness=0.0028)
    assert h.spin_until(lambda: h.sent(stiffness)[-1:] == [0.0028], timeout_s=5.0)
    values = h.sent(stiffness)
    steps = [b - a for a, b in zip([0.001, *values], values, strict=False)]
    assert all(0.0 < d <= 0.02 * 2.0 / 50.0 + 1e-12 for d in steps), steps
    assert len(values) >= 4  # 0.0018 N m/rad at 0.02 N m/rad/s: 0.09 s
    assert h.commands[stiffness][-1][2] == 'finger'
    assert h.sent() == [] and h.regrasps['finger'] == []  # the torque holds: no regrasp
    assert h.guard.stiffness_command('finger') == 0.0028
    assert h.guard.command('finger') == 0.02


def test_fingers_sharing_a_command_topic_get_one_array(harness_factory) -> None:
    topic = 'hand/effort_controller/commands'
    h = harness_factory({'fingers': ['left', 'right'], 'enabled': True,
                         'left.command_topic': topic, 'right.command_topic': topic,
                         'left.torque_max': 0.04, 'right.torque_max': 0.04,
                         'left.initial_torque': 0.02, 'right.initial_torque': 0.03,
                         'left.rate_limit': 0.05, 'right.rate_limit': 0.05},
                        fingers=('left', 'right'), command_topics=(topic,))
    h.advise('EJECTION_CLOSING', 0.015, finger='left')
    h.advise('STABLE_EQUILIBRIUM', 0.03, finger='right')  # already there: holds
    assert h.spin_until(lambda: h.commands[topic][-1:] != [] and
                        h.commands[topic][-1][1] == [0.015, 0.03], timeout_s=5.0)
    assert {label for _, _, label in h.commands[topic]} == {'left,right'}
    assert all(data[1] == 0.03 for _, data, _ in h.commands[topic])
    _assert_ramp([data[0] for _, data, _ in h.commands[topic]], 0.02, 0.015)


def test_bad_parameters_are_refused_in_process_and_at_runtime(harness_factory) -> None:
    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigurationError, match=r'finger.rate_limit: must be > 0'):
            GraspStateGuardNode(context=context,
                                parameter_overrides=[Parameter('finger.rate_limit', value=0.0)])
    finally:
        context.try_shutdown()
    h = harness_factory(ACTUATOR)
    result = h.guard.set_parameters([Parameter('finger.torque_max', value=0.001)])[0]
    assert not result.successful
    assert result.reason == 'finger.torque_max: must be > torque_min (0.001 <= 0.002)'
    assert h.guard.config.fingers[0].limits.torque_max == 0.04
    ok = h.guard.set_parameters([Parameter('finger.rate_limit', value=0.1)])[0]
    assert ok.successful and h.guard.config.fingers[0].limits.rate_limit == 0.1
    descriptor = h.guard.describe_parameter('finger.rate_limit')
    assert 'N m/s' in descriptor.description and descriptor.additional_constraints == '> 0'


def _refusal(overrides: dict[str, Any]) -> str:
    """Return the reason a guard made with ``overrides`` refuses to start."""
    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigurationError) as info:
            GraspStateGuardNode(context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in overrides.items()])
    finally:
        context.try_shutdown()
    return str(info.value)


@pytest.mark.parametrize(('overrides', 'reason'), [
    ({'finger.stiffness_command_topic': 'finger/effort_controller/commands'},
     'finger.stiffness_command_topic: must differ from every command_topic (got '
     "'finger/effort_controller/commands': the effort controller would take spring "
     'stiffnesses for torques)'),
    ({'finger.command_topic': 'bad topic!'},
     "finger.command_topic: 'bad topic!' is not a valid ROS topic name (topic name must not "
     "contain characters other than alphanumerics, '_', '~', '{', or '}')"),
    ({'finger.command_topic': '/a//b'}, "repeated '/'"),
    ({'finger.stiffness_command_topic': '1abc'},
     "finger.stiffness_command_topic: '1abc' is not a valid ROS topic name (topic name "
     'token must not start with a number)'),
    ({'monitor': '/bad-name'}, "monitor: '/bad-name/finger/advice' is not a valid ROS topic"),
    ({'control_rate': 1e-300}, 'control_rate: must be >= 1e-06 (got 1e-300)'),
    ({'finger.torque_max': 1e300}, 'finger.torque_max: must be <= 1e+06'),
    ({'fingers': None}, 'fingers: must name at least one finger (got no value: an empty '
                        'list?)'),
])
def test_a_guard_with_unusable_names_or_values_refuses_to_start_naming_them(
        overrides: dict[str, Any], reason: str) -> None:
    """A topic rclpy cannot name, an unbounded value or a clash of topics: no traceback."""
    assert reason in _refusal(overrides)


def test_unknown_outcomes_are_ignored_and_counted(harness_factory) -> None:
    """An outcome string the monitor never sends is not acted on; the last one stands."""
    h = harness_factory({**ACTUATOR, 'enabled': True})
    h.advise('STABLE_EQUILIBRIUM', 0.03)
    assert h.spin_until(lambda: h.sent()[-1:] == [0.03], timeout_s=5.0)
    for text in ('FOO', 'STALE ', 'ejection_closing', 'STABLE_EQUILIBRIUM\n[FATAL] x',
                 'x' * 1_000_000):
        h.outcome['finger'].publish(String(data=text))
        h.spin_for(0.1)   # a latched topic of depth 1: one at a time
    assert h.guard.monitor_outcome('finger') == 'STABLE_EQUILIBRIUM'
    assert h.guard.decision('finger').reason.startswith('STABLE_EQUILIBRIUM: at the recomm')
    assert h.guard._ignored[('finger', 'outcome')][0] == 5


def test_non_finite_advice_is_malformed(harness_factory) -> None:
    """+inf is not 'no torque' (NaN): the array is ignored, not read as a regrasp."""
    h = harness_factory({**ACTUATOR, 'enabled': True, 'control_rate': 0.01})
    advice = h.io.create_publisher(Float64MultiArray, '/grasp_state_monitor/finger/advice',
                                   LATCHED_QOS)
    h.spin_for(0.2)
    advice.publish(_advice_array('EJECTION_CLOSING', math.inf))
    h.spin_for(0.3)
    assert h.regrasps['finger'] == [] and h.guard.decision('finger') is None
    assert h.guard._ignored[('finger', 'advice:inf')][0] == 1


def test_enabled_again_the_guard_resumes_from_its_last_command(harness_factory) -> None:
    """Disabled, the controller keeps the last command: enabled again, ramps start there."""
    h = harness_factory({**ACTUATOR, 'enabled': True})
    h.advise('STABLE_EQUILIBRIUM', 0.04)
    assert h.spin_until(lambda: h.sent()[-1:] == [0.04], timeout_s=5.0)
    assert h.guard.set_parameters([Parameter('enabled', value=False)])[0].successful
    h.advise('STABLE_EQUILIBRIUM', 0.03)
    h.spin_for(0.3)
    sent = len(h.sent())
    assert h.guard.set_parameters([Parameter('enabled', value=True)])[0].successful
    assert h.spin_until(lambda: h.sent()[-1:] == [0.03], timeout_s=5.0)
    _assert_ramp(h.sent()[sent:], 0.04, 0.03)   # not a step to 0.02, the initial torque


def test_a_lowered_torque_max_brings_a_held_command_inside(harness_factory) -> None:
    h = harness_factory({**ACTUATOR, 'enabled': True})
    h.advise('STABLE_EQUILIBRIUM', 0.03)
    assert h.spin_until(lambda: h.sent()[-1:] == [0.03], timeout_s=5.0)
    h.advise('NO_CONTACT', math.nan)   # hold
    h.spin_for(0.1)
    assert h.guard.set_parameters([Parameter('finger.torque_max', value=0.025)])[0].successful
    assert h.spin_until(lambda: h.sent()[-1:] == [0.025], timeout_s=5.0)
    assert 'lies outside [0.002, 0.025] N m' in h.guard.decision('finger').reason \
        or h.guard.decision('finger').action is Action.HOLD


def _env() -> dict[str, str]:
    env = dict(os.environ)  # conftest.py confined DDS to loopback in this environment
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def test_guard_process_logs_what_it_would_do_and_stops_on_sigint(ros_context) -> None:
    proc = subprocess.Popen(
        [sys.executable, '-m', 'grasp_state_monitor.ros.guard', '--ros-args',
         *[a for k, v in ACTUATOR.items() for a in ('-p', f'{k}:={v}')]],
        env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    logged = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if 'would ramp' in line:
                logged.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    io = rclpy.create_node('test_monitor', context=ros_context)
    torque = io.create_publisher(
        Float64, '/grasp_state_monitor/finger/recommended_actuator_torque', LATCHED_QOS)
    outcome = io.create_publisher(String, '/grasp_state_monitor/finger/outcome', LATCHED_QOS)
    try:
        torque.publish(Float64(data=0.0113))
        outcome.publish(String(data='EJECTION_CLOSING'))
        assert logged.wait(30.0), ''.join(lines)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20.0) == 0, ''.join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        io.destroy_node()
    reader.join(5.0)
    text = ''.join(lines)
    assert 'disabled (logging only): following /grasp_state_monitor for finger' in text
    assert ('finger: disabled, would ramp: EJECTION_CLOSING: lower Ta from 0.02 to 0.0113 N m '
            'at 0.05 N m/s (0.174 s)') in text
    assert 'Traceback' not in text


def test_guard_process_with_bad_parameters_exits_1() -> None:
    proc = subprocess.run(
        [sys.executable, '-m', 'grasp_state_monitor.ros.guard', '--ros-args', '-p',
         'finger.torque_max:=0.0'], env=_env(), capture_output=True, text=True, timeout=60)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 1, output
    assert 'finger.torque_max: must be > torque_min (0 <= 0)' in output
    assert '[FATAL]' in output and 'refusing to start' in output
    assert 'Traceback' not in output


#: Issue 11's finger (l1 = 0.05 m) as the monitor's parameters, its actuator joint wired.
L1 = 0.05
ISSUE_11_MONITOR = {
    **{f'finger.model.{k}': v for k, v in {
        'l1': L1, 'l2': L1 * 2 / 3, 'transmission.a': L1 * 2 / 3, 'transmission.b': L1,
        'transmission.c': L1 / 3, 'transmission.psi': math.pi / 2, 'spring.stiffness': 0.001,
        'actuator.torque': 0.02, 'actuator.torque_min': 0.002,
        'actuator.torque_max': 0.04}.items()},
    'finger.joints.actuator': 'finger_actuator', 'plane.k2_steps': 60,
    'plane.theta2_steps': 60, 'image_rate': 0.0}


@contextlib.contextmanager
def real_monitor(h: Harness, tmp_path: Path, **overrides: Any) -> Iterator[Callable[..., None]]:
    """Run the monitor (issue 11's finger) beside the guard; yield what feeds it a grasp.

    The grasp: a distal contact at 0.93 l2, theta = (0.3, 0.2) rad, and the actuator's
    effort ``effort()`` (N m; the configured torque if None).
    """
    from geometry_msgs.msg import PointStamped
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    values = {**ISSUE_11_MONITOR, 'plane.cache_dir': str(tmp_path), **overrides}
    monitor = GraspStateMonitorNode(
        context=h.context,
        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    h.executor.add_node(monitor)
    joints = h.io.create_publisher(JointState, 'joint_states', 10)
    contacts = {w: h.io.create_publisher(PointStamped, f'finger/contact/{w}',
                                         qos_profile_sensor_data) for w in ('proximal', 'distal')}

    def publish(effort: Callable[[], float] | None = None) -> None:
        stamp = h.io.get_clock().now().to_msg()
        for which, x in (('proximal', math.nan), ('distal', 0.93 * L1 * 2 / 3)):
            msg = PointStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = f'finger_{which}_link'
            msg.point.x = x
            contacts[which].publish(msg)
        names = ['finger_joint_1', 'finger_joint_2']
        msg = JointState(name=names, position=[0.3, 0.2])
        if effort is not None:
            msg = JointState(name=[*names, 'finger_actuator'], position=[0.3, 0.2, 0.0],
                             effort=[0.0, 0.0, effort()])
        msg.header.stamp = stamp
        joints.publish(msg)

    try:
        yield publish
    finally:
        h.executor.remove_node(monitor)
        monitor.destroy_node()


def test_guard_follows_the_real_monitor_to_a_held_grasp(harness_factory, tmp_path: Path) -> None:
    """The monitor (issue 11's finger) and the guard over DDS, the effort echoing the command."""
    h = harness_factory({**ACTUATOR, 'enabled': True})
    with real_monitor(h, tmp_path) as publish:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            publish(lambda: h.guard.command('finger'))  # the hand applies what it commands
            h.spin_for(0.02)
            decision = h.guard.decision('finger')
            if h.sent() and decision is not None and decision.action is Action.HOLD:
                break
        # The decision is seen in process at once; its last command may still be in flight.
        assert h.spin_until(lambda: h.sent()[-1:] == [h.guard.command('finger')])
        values = h.sent()
        assert values, 'the guard sent no command'
        # Ramp from 0.02 N m down to the advice with margin (0.0076 N m = frontier / 1.2),
        # then the monitor, predicting with the live torque, finds the grasp stable.
        assert values[-1] == pytest.approx(0.0076, abs=0.0003)
        _assert_ramp(values, 0.02, values[-1])
        assert h.guard.decision('finger').reason.startswith('STABLE_EQUILIBRIUM: at the '
                                                            'recommended torque')
        # The monitor's outcome, once a second by default, keeps monitor_timeout's 3 s.
        assert h.spin_until(lambda: h.guard.monitor_outcome_rate is not None, timeout_s=10.0)
        assert h.guard.monitor_outcome_rate == 1.0
        assert h.guard.heartbeat_problem is None


def test_a_monitor_that_sends_its_outcome_on_change_only_is_warned_of(harness_factory,
                                                                      tmp_path: Path) -> None:
    """outcome_rate 0: a steady grasp's outcome is not repeated, and monitor_timeout ends."""
    h = harness_factory({**ACTUATOR, 'enabled': True, 'monitor_timeout': 0.5})
    with real_monitor(h, tmp_path, outcome_rate=0.0) as publish:
        assert h.spin_until(lambda: h.guard.monitor_outcome_rate is not None, timeout_s=10.0)
        assert h.guard.monitor_outcome_rate == 0.0
        assert h.guard.heartbeat_problem == (
            'sends its outcome on change only (outcome_rate 0): a steady grasp looks like a '
            'silent monitor, and the guard holds after monitor_timeout 0.5 s; set the '
            "monitor's outcome_rate above 2 Hz, or monitor_timeout to 0")

        def held_for_silence() -> bool:
            publish()   # a steady grasp: the monitor is fed, its outcome does not change
            h.spin_for(0.02)
            decision = h.guard.decision('finger')
            return decision is not None and decision.reason.startswith('no outcome from')

        assert h.spin_until(held_for_silence, timeout_s=20.0)
        assert h.guard.decision('finger').action is Action.HOLD
        assert h.guard.decision('finger').reason.endswith(
            '; /grasp_state_monitor sends its outcome on change only (outcome_rate 0)')
        assert h.guard.set_parameters([Parameter('monitor_timeout', value=0.0)])[0].successful
        assert h.guard.heartbeat_problem is None


@pytest.mark.parametrize(('param', 'reason'), [
    (Parameter('finger.torque_max', value='x'),
     "finger.torque_max: must be a double (a number with a decimal point) (got a string 'x')"),
    (Parameter('finger.torque_mx', value=0.1),
     'finger.torque_mx: unknown parameter (did you mean finger.torque_max?)'),
    (Parameter('', value=0.1), "'': a parameter name must not be empty"),
    (Parameter('finger.rate_limit', value=math.nan), 'finger.rate_limit: must be'),
    (Parameter('finger.torque_min', value=0.05),
     'finger.torque_max: must be > torque_min (0.04 <= 0.05) (setting finger.torque_min)'),
])
def test_runtime_changes_are_refused_naming_the_parameter(harness_factory, param,
                                                          reason) -> None:
    """As the monitor refuses them: the reason names the parameter, and the change it broke."""
    h = harness_factory(ACTUATOR)
    result = h.guard.set_parameters([param])[0]
    assert not result.successful
    assert reason in result.reason
    assert h.guard.config.fingers[0].limits.torque_max == 0.04


def test_two_monitors_of_one_name_are_noticed(harness_factory) -> None:
    """Two publishers of a finger's advice: two monitors answer, the guard says so."""
    h = harness_factory(ACTUATOR)
    topic = '/grasp_state_monitor/finger/advice'
    h.io.create_publisher(Float64MultiArray, topic, LATCHED_QOS)
    assert h.spin_until(lambda: h.guard.advice_publishers('finger') == 1 and
                        h.guard.count_publishers(topic) == 1, timeout_s=5.0)
    other = rclpy.create_node('second_monitor', context=h.context)
    try:
        other.create_publisher(Float64MultiArray, topic, LATCHED_QOS)
        assert h.spin_until(lambda: h.guard.advice_publishers('finger') == 2, timeout_s=10.0)
    finally:
        other.destroy_node()


def test_a_regrasp_given_up_for_a_recommendation_is_announced_again(harness_factory) -> None:
    """Regrasp, a late recommendation followed, then no torque again: a second announcement."""
    h = harness_factory({**ACTUATOR, 'enabled': True, 'control_rate': 0.01})
    advice = h.io.create_publisher(Float64MultiArray, '/grasp_state_monitor/finger/advice',
                                   LATCHED_QOS)
    h.spin_for(0.2)
    advice.publish(_advice_array('EJECTION_CLOSING', math.nan))
    assert h.spin_until(lambda: len(h.regrasps['finger']) == 1, timeout_s=5.0)
    advice.publish(_advice_array('EJECTION_CLOSING', 0.03))
    assert h.spin_until(lambda: h.guard.decision('finger').action is Action.RAMP)
    advice.publish(_advice_array('EJECTION_CLOSING', math.nan))
    assert h.spin_until(lambda: len(h.regrasps['finger']) == 2, timeout_s=5.0)
    assert h.guard.decision('finger').action is Action.REGRASP


def test_use_sim_time_is_not_changed_at_runtime(harness_factory) -> None:
    h = harness_factory(ACTUATOR)
    result = h.guard.set_parameters([Parameter('use_sim_time', value=True)])[0]
    assert not result.successful
    assert result.reason.startswith('use_sim_time: is chosen when the node starts')
    assert h.guard.set_parameters([Parameter('use_sim_time', value=False)])[0].successful


def test_each_finger_s_decision_is_on_diagnostics(harness_factory) -> None:
    """A regrasp is a WARN status naming it; following a recommendation is OK."""
    from diagnostic_msgs.msg import DiagnosticArray

    h = harness_factory({**ACTUATOR, 'enabled': True})
    seen = []
    h.io.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda m: seen.extend(s for s in m.status
                                                   if s.name == 'grasp_state_guard: finger'), 50)
    h.advise('EJECTION_CLOSING', math.nan)
    assert h.spin_until(lambda: any(s.level == b'\x01' and 'regrasp' in s.message
                                    for s in seen), timeout_s=5.0)
    h.advise('STABLE_EQUILIBRIUM', 0.03)
    assert h.spin_until(lambda: seen[-1].level == b'\x00' and seen[-1].message.startswith(
        ('ramp: STABLE_EQUILIBRIUM', 'hold: STABLE_EQUILIBRIUM')), timeout_s=5.0)
    values = {kv.key: kv.value for kv in seen[-1].values}
    assert values['Monitor outcome'] == 'STABLE_EQUILIBRIUM' and values['Enabled'] == 'true'
    # Not the finger's id: that is the monitor's status of the finger (consoles key on it).
    assert seen[-1].hardware_id == 'finger/effort_controller/commands'
