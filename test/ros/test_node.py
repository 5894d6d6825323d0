"""The grasp-state monitor node over real DDS (confined to 127.0.0.1 by conftest.py).

In-process tests run the node and a test driver in one executor; subprocess tests start
``python -m grasp_state_monitor.ros.node`` and check its exit code and output.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import dataclass
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.ros.node import (
    check_params_files,
    ConfigurationError,
    GraspStateMonitorNode,
    ros_args,
    RosArgs,
)
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import GRASP_STATE_LABEL
from grasp_state_monitor.supervision.wording import UNKNOWN_TIME
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64, Float64MultiArray, String

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'
OK, WARN, ERROR, STALE = 0, 1, 2, 3
L1, L2 = 1.0, 2.0 / 3.0  # Table 1 sets 1 and 2


@dataclass
class Diag:
    """One received diagnostic status."""

    level: int
    message: str
    values: dict[str, str]
    wall_s: float


class Harness:
    """The node under test plus a driver node publishing inputs and recording outputs."""

    def __init__(self, params_files: list[Path], overrides: dict[str, Any] | None = None,
                 fingers: tuple[str, ...] = ('finger',)) -> None:
        args = ['--ros-args']
        for path in params_files:
            args += ['--params-file', str(path)]
        self.context = Context()
        rclpy.init(args=args, context=self.context)
        self.node = GraspStateMonitorNode(
            context=self.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in (overrides or {}).items()])
        io = rclpy.create_node('test_driver', context=self.context)
        self.io = io
        self.joints = io.create_publisher(JointState, 'joint_states', 10)  # reliable
        self.contacts = {
            (f, w): io.create_publisher(PointStamped, f'{f}/contact/{w}',
                                        qos_profile_sensor_data)  # best effort
            for f in fingers for w in ('proximal', 'distal')}
        self.clock = io.create_publisher(Clock, '/clock', 10)
        self.diag: dict[str, list[Diag]] = defaultdict(list)
        self.states: dict[str, list[tuple[float, list[float], str]]] = defaultdict(list)
        self.outcomes: dict[str, list[str]] = defaultdict(list)
        io.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        for f in fingers:
            io.create_subscription(
                Float64MultiArray, f'/grasp_state_monitor/{f}/grasp_state',
                lambda m, f=f: self.states[f].append(
                    (time.monotonic(), list(m.data), m.layout.dim[0].label)), 50)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(io)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        now = time.monotonic()
        for status in msg.status:
            self.diag[status.name].append(Diag(
                status.level[0], status.message, {kv.key: kv.value for kv in status.values}, now))

    def latest(self, finger: str = 'finger') -> Diag | None:
        """Return the latest status of ``finger``, None before the first."""
        history = self.diag[f'grasp_state_monitor: {finger}']
        return history[-1] if history else None

    def spin_for(self, seconds: float) -> None:
        """Spin both nodes for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0.0:
            self.executor.spin_once(timeout_sec=min(remaining, 0.01))

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 5.0) -> bool:
        """Spin until ``predicate()`` holds (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def now_s(self) -> float:
        """Return the driver clock time (s)."""
        return self.io.get_clock().now().nanoseconds * 1e-9

    def publish(self, theta1: float, theta2: float, x1: float, x2: float,
                rate: float | None = None, finger: str = 'finger', stamp_s: float | None = None,
                frames: tuple[str, str] | None = None) -> None:
        """Publish both contacts, then the joint state, with one stamp."""
        stamp = Time(nanoseconds=int((self.now_s() if stamp_s is None else stamp_s) * 1e9))
        frames = frames or (f'{finger}_proximal_link', f'{finger}_distal_link')
        for which, x, frame in (('proximal', x1, frames[0]), ('distal', x2, frames[1])):
            msg = PointStamped()
            msg.header.stamp = stamp.to_msg()
            msg.header.frame_id = frame
            msg.point.x = float(x)
            self.contacts[(finger, which)].publish(msg)
        msg = JointState(name=[f'{finger}_joint_1', f'{finger}_joint_2'],
                         position=[float(theta1), float(theta2)])
        if rate is not None:
            msg.velocity = [float(rate), 0.0]
        msg.header.stamp = stamp.to_msg()
        self.joints.publish(msg)

    def hold(self, seconds: float, period: float = 0.02, **state: Any) -> None:
        """Publish one state every ``period`` s for ``seconds`` s while spinning."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.publish(**state)
            self.spin_for(period)

    def hold_until(self, predicate: Callable[[], bool], seconds: float, timeout_s: float,
                   **state: Any) -> bool:
        """Hold ``state`` for ``seconds`` s, then on until ``predicate()`` (False: timeout)."""
        self.hold(seconds, **state)
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.hold(0.1, **state)
        return True

    def close(self) -> None:
        """Destroy the nodes and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.io.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def small_plane(tmp_path: Path) -> dict[str, Any]:
    """Return overrides for quick tests: small planes, a cache of the test, short timeouts."""
    return {'plane.k2_steps': 80, 'plane.theta2_steps': 80,
            'plane.cache_dir': str(tmp_path / 'cache'), 'joint_timeout': 0.3,
            'image_rate': 0.0}


@pytest.fixture
def harness_factory() -> Iterator[Callable[..., Harness]]:
    made: list[Harness] = []

    def make(*args: Any, **kwargs: Any) -> Harness:
        made.append(Harness(*args, **kwargs))
        return made[-1]

    yield make
    for harness in made:
        harness.close()


def _slide(finger_config: str, k2_over_l2: float, theta2: float, theta1: float,
           seconds: float, period: float = 0.02):
    """Return samples of a distal-only slide on a fixed point object (paper eq. 14)."""
    values = parameters.read_parameters_file(CONFIG / f'{finger_config}.yaml')
    finger = parameters.config_from_overrides(values).monitor.fingers[0].finger
    family = ContactFamily(finger.l1)
    k2 = k2_over_l2 * finger.l2
    prediction = predict(finger, ContactShape.point(), k2, theta2)
    dc, beta0 = (float(v) for v in family.to_param(np.array(k2), np.array(theta2)))
    if prediction.outcome.is_ejection:
        beta1 = -prediction.theta1_direction * float(family.beta_max(np.array(dc), finger.l2))
    else:
        _, b = family.to_param(np.array(prediction.final_k2), np.array(prediction.final_theta2))
        beta1 = float(b)
    phi = theta1 + beta0  # theta1 = phi - beta: the object is fixed in space
    rate = -(beta1 - beta0) / seconds
    samples = []
    for beta in np.linspace(beta0, beta1, int(seconds / period) + 1):
        sk2, sth = family.to_state(np.array(dc), np.array(beta))
        samples.append({'theta1': phi - beta, 'theta2': float(sth), 'k2': float(sk2),
                        'rate': rate})
    return finger, prediction, samples


# -- parameters ------------------------------------------------------------------------------


def test_yaml_file_becomes_node_parameters(harness_factory, small_plane) -> None:
    h = harness_factory([CONFIG / 'example_finger.yaml'], small_plane)
    node = h.node
    assert node.get_parameter('fingers').value == ['finger']
    assert node.get_parameter('finger.model.l2').value == pytest.approx(0.035)
    assert node.get_parameter('finger.model.transmission.c').value == pytest.approx(0.0167)
    assert node.get_parameter('finger.model.spring.stiffness_max').value == pytest.approx(0.1)
    assert node.get_parameter('finger.contact.shape').value == 'circle'
    assert node.get_parameter('finger.joints.proximal').value == 'finger_joint_1'
    assert node.get_parameter('plane.k2_steps').value == 80
    assert node.get_parameter('contact_timeout').value == pytest.approx(0.25)
    descriptor = node.describe_parameter('finger.model.l2')
    assert descriptor.description == 'Distal phalanx length (m)'
    assert descriptor.floating_point_range[0].from_value == 0.0
    assert node.describe_parameter('image_size').integer_range[0].to_value == 1024
    assert node.describe_parameter('fingers').read_only
    model = node.supervisor.fingers['finger'].model
    assert model.finger.friction == pytest.approx(0.5)
    assert model.shape == ContactShape.circle(0.02)
    assert model.plane.outcome.shape == (80, 80)


def test_bad_file_is_refused_in_process(tmp_path: Path, small_plane) -> None:
    bad = tmp_path / 'bad.yaml'
    bad.write_text((CONFIG / 'set1.yaml').read_text().replace('l2: 0.6666666666666666',
                                                              'l2: -1.0'))
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(bad)], context=context)
    try:
        with pytest.raises(ConfigurationError, match=r'finger\.model\.l2: must be > 0'):
            GraspStateMonitorNode(context=context)
    finally:
        context.try_shutdown()


def _node_env() -> dict[str, str]:
    env = dict(os.environ)  # conftest.py confined DDS to loopback in this environment
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.mark.parametrize(('old', 'new', 'message'), [
    ('l2: 0.6666666666666666', 'l2: -1.0', 'finger.model.l2: must be > 0 (got -1)'),
    ('a: 1.0', 'a: 0.1', 'finger.model.transmission: linkage cannot be assembled'),
    ('friction: 0.0', 'friktion: 0.0', 'finger.model.friktion: unknown parameter'),
])
def test_bad_file_makes_the_node_exit_1(tmp_path: Path, old: str, new: str,
                                        message: str) -> None:
    text = (CONFIG / 'set1.yaml').read_text()
    assert old in text
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace(old, new))
    proc = subprocess.run(
        [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args', '--params-file',
         str(bad)], env=_node_env(), capture_output=True, text=True, timeout=60)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 1, output
    assert message in output
    assert '[FATAL]' in output and 'refusing to start' in output
    assert 'Traceback' not in output


def _run_node(*ros_args: str) -> tuple[int, str]:
    proc = subprocess.run(
        [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args', *ros_args],
        env=_node_env(), capture_output=True, text=True, timeout=60)
    return proc.returncode, proc.stdout + proc.stderr


def _set1_with(extra: str) -> str:
    return (CONFIG / 'set1.yaml').read_text() + extra


@pytest.mark.parametrize(('name', 'content', 'message'), [
    ('missing', None, 'missing.yaml: file not found'),
    ('malformed', 'grasp_state_monitor:\n  ros__parameters:\n    fingers: [finger\n',
     'malformed.yaml: YAML syntax error at line 4, column 1'),
    ('binary', b'\x7fELF\x02\x01\x01\x00\xff\xfe\x00\x00',
     'binary.yaml: cannot read the parameter file (not UTF-8 text: byte 8 is 0xff)'),
    ('scalar', 'grasp_state_monitor:\n  ros__parameters: 42\n',
     'scalar.yaml: grasp_state_monitor.ros__parameters: must be a mapping of parameter names '
     'to values (got int 42)'),
    ('empty', '', 'empty.yaml: not a ROS 2 parameter file'),
    ('alias', _set1_with('    joint_timeout: &t 0.5\n    contact_timeout: *t\n'),
     'alias.yaml: rclpy refused the arguments: '),
    ('radius', _set1_with('    plane: {k2_steps: 20}\n').replace(
        'contact: {shape: point, radius: 0.0', 'contact: {shape: circle, radius: 1e308'),
     'radius.yaml: finger.contact.radius: must be <= 10000 l2 = 6666.67 for this finger '
     '(got 1e+308)'),
    ('sim_time', _set1_with('    use_sim_time: null\n'),
     'sim_time.yaml: use_sim_time: must be true or false (got None)'),
])
def test_bad_parameter_file_exits_1_naming_the_file(tmp_path: Path, name: str,
                                                    content: str | bytes | None,
                                                    message: str) -> None:
    path = tmp_path / f'{name}.yaml'
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    code, output = _run_node('--params-file', str(path))
    assert code == 1, output
    assert message in output
    assert '[FATAL]' in output and 'refusing to start' in output
    assert 'Traceback' not in output
    if name == 'alias':
        assert 'aliasing at line 23' in output  # rclpy's line


def test_bad_ros_arguments_exit_1() -> None:
    code, output = _run_node('-p', 'nonsense')
    assert code == 1, output
    assert "refusing to start: rclpy refused the arguments: Couldn't parse parameter override "\
           "rule: '-p nonsense'" in output
    assert 'Traceback' not in output


def test_ros_args_of_the_command_line() -> None:
    given = ros_args(['prog', '--ros-args', '--params-file', 'a.yaml', '-p', 'x:=1.5', '-r',
                      '__node:=other', '--', 'tail', '--ros-args', '--params-file', 'b.yaml',
                      '--remap', '__ns:=/robot', '-p', 'y:=[1, 2]', '--params-file'])
    assert given == RosArgs(['a.yaml', 'b.yaml'], {'x': 1.5, 'y': [1, 2]}, 'other', '/robot')
    assert ros_args(['--params-file', 'outside.yaml']) == RosArgs()


def test_params_files_are_read_with_the_node_name_and_namespace(tmp_path: Path) -> None:
    text = (CONFIG / 'set1.yaml').read_text()
    path = tmp_path / 'named.yaml'
    path.write_text(text.replace('grasp_state_monitor:', '/robot/gripper:', 1))
    assert check_params_files(['--ros-args', '--params-file', str(path)]) == (
        f"{path}: no section for node 'grasp_state_monitor' or '/**' (the file has: "
        '/robot/gripper)')
    assert check_params_files(['--ros-args', '--params-file', str(path), '-r',
                               '__node:=gripper', '-r', '__ns:=/robot']) is None
    assert check_params_files(['--ros-args', '-p', 'finger.model.l2:=-1.0']) is None  # no file
    assert check_params_files(['--ros-args', '--params-file', str(CONFIG / 'set1.yaml'), '-p',
                               'finger.model.l2:=-1.0']) == (
        'finger.model.l2: must be > 0 (got -1)')  # the value of -p, not of the file


# -- grasp cases -----------------------------------------------------------------------------


def test_stable_two_contact_grasp_is_ok_then_stale(harness_factory, small_plane) -> None:
    h = harness_factory([CONFIG / 'set1.yaml'], small_plane)
    assert h.spin_until(lambda: h.latest() is not None)
    first = h.diag['grasp_state_monitor: finger'][0]
    assert first.level == STALE and first.message.startswith('no input yet')
    state = {'theta1': 0.4, 'theta2': 0.5, 'x1': 0.5, 'x2': 0.8 * L2}
    h.hold(0.3, **state)
    diag = h.latest()
    assert diag.level == OK, diag.message
    assert diag.values['outcome'] == 'STABLE_TWO_CONTACT'
    assert float(diag.values['f1 (N)']) > 0.0 and float(diag.values['f2 (N)']) > 0.0
    assert diag.values['contacts'] == 'proximal+distal'
    _, data, label = h.states['finger'][-1]
    assert label == GRASP_STATE_LABEL
    assert data[0] == pytest.approx(0.8) and data[1] == pytest.approx(0.5)
    assert data[7:] == [1.0, 1.0, float(Outcome.STABLE_TWO_CONTACT.code)]
    # Stop publishing: STALE once the contacts are silent for contact_timeout or the joint
    # states older than joint_timeout (here 0.25 and 0.3 s: either comes first, at 5 Hz of
    # diagnostics), then for the joint states' age.
    assert h.spin_until(lambda: h.latest().level == STALE, timeout_s=2.0)
    assert h.latest().values['outcome'] == 'STALE'
    assert h.latest().message.startswith(('no contact message on finger/contact/',
                                          'joint state is'))
    assert h.spin_until(lambda: 'joint state is' in h.latest().message, timeout_s=2.0)


def test_lost_proximal_contact_gives_closing_ejection_before_the_tip(
        harness_factory, small_plane) -> None:
    h = harness_factory([CONFIG / 'set2.yaml'], small_plane)
    finger, prediction, samples = _slide('set2', 0.9, 0.2, 0.6, seconds=1.0)
    assert prediction.outcome is Outcome.EJECTION_CLOSING
    assert samples[-1]['k2'] == pytest.approx(finger.l2)
    h.hold(0.2, theta1=0.6, theta2=0.2, x1=0.5, x2=0.9 * L2)  # both contacts, f1 < 0
    h.diag.clear()
    streamed_k2_at_error = None
    for sample in samples:
        h.publish(sample['theta1'], sample['theta2'], math.nan, sample['k2'], sample['rate'])
        h.spin_for(0.02)
        diag = h.latest()
        if diag is not None and diag.level == ERROR and streamed_k2_at_error is None:
            streamed_k2_at_error = sample['k2']
            error = diag
    assert streamed_k2_at_error is not None
    assert streamed_k2_at_error < finger.l2
    assert error.values['outcome'] == 'EJECTION_CLOSING'
    assert error.values['contacts'] == 'distal'
    # No damping is configured: the time is unknown until the slide has been seen (said so),
    # then the node times the slide it observes (this synthetic slide at a constant rate is
    # not the damped motion whose shape it scales: its end is only checked to come later).
    errors = [d for d in h.diag['grasp_state_monitor: finger'] if d.level == ERROR]
    for d in errors:
        unknown = d.values['time_to_event (s)'] == 'nan'
        assert unknown == d.message.startswith(
            f'object will be ejected while closing {UNKNOWN_TIME}'), d.message
    timed = [d for d in errors if d.values['time_to_event (s)'] != 'nan']
    assert timed, 'the slide was never timed'
    first = timed[0]
    assert float(first.values['time_to_event (s)']) > 0.0
    assert first.message.startswith('object will be ejected while closing in')


def test_converging_slide_warns_then_rests_ok(harness_factory, small_plane) -> None:
    h = harness_factory([CONFIG / 'set1.yaml'], small_plane)
    _, prediction, samples = _slide('set1', 0.3, 0.3, 0.5, seconds=1.0)
    assert prediction.outcome is Outcome.STABLE_EQUILIBRIUM
    levels = []
    for sample in samples:
        h.publish(sample['theta1'], sample['theta2'], math.nan, sample['k2'], sample['rate'])
        h.spin_for(0.02)
        if h.latest() is not None:
            levels.append((h.latest().level, h.latest().values['outcome']))
    last = samples[-1]
    h.hold(0.4, theta1=last['theta1'], theta2=last['theta2'], x1=math.nan, x2=last['k2'],
           rate=0.0)
    assert (WARN, 'STABLE_EQUILIBRIUM') in levels
    diag = h.latest()
    assert diag.level == OK, diag.message
    assert diag.values['outcome'] == 'STABLE_EQUILIBRIUM'
    assert diag.message.startswith('object at rest on the equilibrium locus')
    first_warn = levels.index((WARN, 'STABLE_EQUILIBRIUM'))
    assert all(level != ERROR for level, _ in levels[first_warn:])


def _inputs(h: Harness) -> Diag | None:
    history = h.diag['grasp_state_monitor: inputs']
    return history[-1] if history else None


def test_bad_messages_are_reported_and_the_node_keeps_answering(harness_factory,
                                                                small_plane) -> None:
    pause = {'joint_timeout': 5.0, 'contact_timeout': 5.0}   # the cases take seconds
    h = harness_factory([CONFIG / 'set1.yaml'], {**small_plane, **pause})
    good = {'theta1': 0.4, 'theta2': 0.5, 'x1': 0.5, 'x2': 0.8 * L2}
    h.hold(0.2, **good)
    assert h.latest().level == OK
    assert _inputs(h).level == OK
    t = h.now_s()

    def joint_msg(names: list[str], positions: list[float], stamp_s: float) -> JointState:
        msg = JointState(name=names, position=positions)
        msg.header.stamp = Time(nanoseconds=int(stamp_s * 1e9)).to_msg()
        return msg

    def contact(which: str, x: float, frame: str) -> None:
        msg = PointStamped()
        msg.header.stamp = h.io.get_clock().now().to_msg()
        msg.header.frame_id = frame
        msg.point.x = x
        h.contacts[('finger', which)].publish(msg)

    j = ['finger_joint_1', 'finger_joint_2']
    cases = [
        ('non_finite', lambda: h.joints.publish(joint_msg(j, [math.nan, 0.5], t + 0.5)),
         'non-finite joint position'),
        ('missing_joint', lambda: h.joints.publish(joint_msg(j[:1], [0.4], t + 0.5)),
         "joint 'finger_joint_2' is missing"),
        ('unequal_arrays', lambda: h.joints.publish(joint_msg(j, [0.4], t + 0.5)),
         '2 names but 1 positions'),
        ('contact_out_of_range', lambda: contact('distal', 2.0 * L2, 'finger_distal_link'),
         'lies outside the distal phalanx'),
        ('frame_mismatch', lambda: contact('distal', 0.5 * L2, 'world'),
         "frame_id 'world' is not the distal phalanx frame"),
        ('non_finite', lambda: contact('proximal', math.inf, ''), 'is infinite'),
        ('non_monotonic', lambda: h.joints.publish(joint_msg(j, [0.4, 0.5], t - 10.0)),
         'is older than the last accepted one'),
    ]
    expected: dict[str, int] = defaultdict(int)
    for kind, send, text in cases:
        expected[kind] += 1
        send()
        assert h.spin_until(
            lambda kind=kind: _inputs(h).values[f'{kind} (count)'] == str(expected[kind]),
            timeout_s=3.0), kind
        status = _inputs(h)
        assert status.level == WARN
        assert text in status.message, (kind, status.message)
        assert h.latest().level == OK  # the accepted grasp is kept
    # A good message afterwards yields a normal report.
    h.diag.clear()
    h.hold(0.3, **good)
    diag = h.latest()
    assert diag.level == OK and diag.values['outcome'] == 'STABLE_TWO_CONTACT'
    assert diag.values['input_problems'].startswith('6 (latest:')
    assert _inputs(h).values['non_finite (count)'] == '2'


def test_huge_angles_and_future_stamps_neither_kill_nor_freeze_the_node(harness_factory,
                                                                        small_plane) -> None:
    h = harness_factory([CONFIG / 'set1.yaml'], small_plane)
    good = {'theta1': 0.4, 'theta2': 0.5, 'x1': 0.5, 'x2': 0.8 * L2}
    h.hold(0.2, **good)
    assert h.latest().level == OK
    j = ['finger_joint_1', 'finger_joint_2']
    for theta2, stamp_s in ((1.5e306, h.now_s()), (100.0, h.now_s()), (0.6, 2.0 ** 31 - 1)):
        msg = JointState(name=j, position=[0.4, theta2])
        msg.header.stamp = Time(nanoseconds=int(stamp_s * 1e9)).to_msg()
        h.joints.publish(msg)
    assert h.spin_until(lambda: _inputs(h).values['joint_out_of_range (count)'] == '2'
                        and _inputs(h).values['future_stamp (count)'] == '1', timeout_s=3.0)
    # The node is alive and its finger follows the real samples that come after.
    h.diag.clear()
    h.hold(0.3, **{**good, 'theta2': 0.7})
    diag = h.latest()
    assert diag.level != STALE and diag.values['theta2 (rad)'] == '0.7'


# -- runtime parameters ----------------------------------------------------------------------


def _set(h: Harness, client: AsyncParameterClient, params: list[Parameter]) -> list[Any]:
    future = client.set_parameters(params)
    assert h.spin_until(future.done, timeout_s=5.0)
    return future.result().results


def test_runtime_parameter_changes(harness_factory, small_plane) -> None:
    h = harness_factory([CONFIG / 'set2.yaml'], {**small_plane, 'joint_timeout': 2.0})
    client = AsyncParameterClient(h.io, 'grasp_state_monitor')
    assert client.wait_for_services(timeout_sec=5.0)
    ejecting = {'theta1': 0.6, 'theta2': 0.2, 'x1': math.nan, 'x2': 0.9 * L2, 'rate': -0.5}
    h.hold(0.3, **ejecting)
    assert h.latest().values['outcome'] == 'EJECTION_CLOSING'

    # Invalid: rejected with the reason, the old configuration stays.
    results = _set(h, client, [Parameter('finger.model.transmission.a', value=0.1)])
    assert not results[0].successful
    assert results[0].reason.startswith(
        'finger.model.transmission: linkage cannot be assembled')
    results = _set(h, client, [Parameter('finger.contact.shape', value='line')])
    assert not results[0].successful
    assert results[0].reason.startswith('finger.contact.length: must be a finite number > 0')
    results = _set(h, client, [Parameter('finger.model.l2', value=-1.0)])
    assert not results[0].successful and 'finger.model.l2' in results[0].reason
    results = _set(h, client, [Parameter('fingers', value=['a'])])
    assert not results[0].successful and 'read-only' in results[0].reason
    assert h.node.get_parameter('finger.model.transmission.a').value == pytest.approx(2 / 3)
    h.hold(0.3, **ejecting)
    assert h.latest().values['outcome'] == 'EJECTION_CLOSING'
    assert not h.latest().values['plane'].endswith('recomputing')

    # Valid: a spring (and a finer plane, to make the recompute last): the plane is
    # recomputed in the background while the old one serves, then the outcome changes.
    h.diag.clear()
    h.states.clear()
    results = _set(h, client, [Parameter('finger.model.spring.stiffness_max', value=1.0),
                               Parameter('finger.model.spring.stiffness', value=0.3),
                               Parameter('plane.k2_steps', value=500),
                               Parameter('plane.theta2_steps', value=500)])
    answered = time.monotonic()
    assert all(r.successful for r in results), [r.reason for r in results]
    assert h.node.supervisor.fingers['finger'].model_pending  # answered before the plane

    # The 500 x 500 plane takes seconds, more on a loaded machine: hold 4 s, then until it is in.
    def swapped_in() -> bool:
        latest = h.latest()
        return latest is not None and latest.values['outcome'] == 'STABLE_EQUILIBRIUM'

    assert h.hold_until(swapped_in, 4.0, 30.0, **ejecting)
    h.hold(0.2, **ejecting)
    old_code = float(Outcome.EJECTION_CLOSING.code)
    during = [s for s in h.states['finger'] if s[0] >= answered and s[1][9] == old_code]
    assert len(during) >= 3, 'callbacks were blocked during the recompute'
    swapped = [s for s in h.states['finger']
               if s[1][9] == float(Outcome.STABLE_EQUILIBRIUM.code)]
    assert swapped and swapped[0][0] > during[-1][0]  # the old model served until the swap
    diag = h.latest()
    assert diag.values['plane'] == '500 x 500 cells, point'
    assert diag.values['outcome'] == 'STABLE_EQUILIBRIUM'
    assert diag.level == WARN  # it slides to the equilibrium
    assert h.node.supervisor.fingers['finger'].model.finger.spring.stiffness == 0.3

    # Valid: the object shape becomes a circle (radius first: a circle needs one).
    results = _set(h, client, [Parameter('finger.contact.radius', value=0.1),
                               Parameter('finger.contact.shape', value='circle')])
    assert all(r.successful for r in results)
    assert h.spin_until(lambda: h.latest().values['contact_shape'] == 'circle (Rc = 0.1)',
                        timeout_s=5.0)


def test_runtime_values_are_refused_with_a_reason_naming_the_parameter(
        harness_factory, small_plane, capfd) -> None:
    h = harness_factory([CONFIG / 'example_finger.yaml'], small_plane)
    client = AsyncParameterClient(h.io, 'grasp_state_monitor')
    assert client.wait_for_services(timeout_sec=5.0)
    huge = 'x' * 2 ** 20
    double = 'a double (a number with a decimal point)'
    cases = [
        (Parameter('finger.contact.radius', value=1e308),
         'finger.contact.radius: must be <= 10000 l2 = 350 for this finger (got 1e+308)'),
        (Parameter('plane.k2_steps', value=4000), 'plane.k2_steps: must be <= 1000 (got 4000)'),
        (Parameter('plane.theta2_steps', value=1001),
         'plane.theta2_steps: must be <= 1000 (got 1001)'),
        (Parameter('', value=1.0), "'': a parameter name must not be empty"),
        (Parameter('finger.model.l1', value='long'),
         f"finger.model.l1: must be {double} (got a string 'long')"),
        (Parameter('finger.model.l1', value=1), f'finger.model.l1: must be {double} (got an '
                                                'integer 1)'),
        (Parameter('image_size', value=[1, 2]),
         'image_size: must be an integer (got a list of integers [1, 2])'),
        (Parameter('use_sim_time', value='yes'),
         "use_sim_time: must be true or false (got a string 'yes')"),
        (Parameter('contact_timout', value=0.3),
         'contact_timout: unknown parameter (did you mean contact_timeout?)'),
        (Parameter('finger.contact.shape', value=huge),
         "finger.contact.shape: must be one of point, circle, line (got 'xxxx"),
        (Parameter(huge, value=1.0), 'xxxx'),
    ]
    results = _set(h, client, [param for param, _ in cases])
    for (param, message), result in zip(cases, results, strict=True):
        assert not result.successful, param.name[:40]
        assert result.reason.startswith(message), result.reason[:400]
        assert len(result.reason) < 500
    assert results[-1].reason.endswith(f'... ({2 ** 20} characters): unknown parameter')
    assert not h.node.has_parameter('')
    assert h.node.get_parameter('finger.contact.radius').value == pytest.approx(0.02)
    h.spin_for(0.3)
    assert h.latest().values['contact_shape'] == 'circle (Rc = 0.02)'
    assert not h.latest().values['plane'].endswith('recomputing')
    logged = capfd.readouterr().err
    assert 'parameter change rejected: finger.contact.radius: must be <= 10000 l2' in logged
    assert 'cannot compute the grasp plane' not in logged
    assert max(len(line) for line in logged.splitlines()) < 600


def _fuzz_parameter(rng: np.random.Generator, names: list[str]) -> Parameter:
    """Return a random parameter: a real, mangled, empty or huge name, any type of value."""
    name = names[int(rng.integers(len(names)))]
    pick = int(rng.integers(10))
    if pick == 0:
        name = ''
    elif pick == 1:
        name = name[:-1] + 'x'
    elif pick == 2:
        name = 'n' * 5000
    values = [True, 0, 2, 50, -5, 10 ** 12, math.nan, math.inf, -1.0, 0.0, 0.5, 1e308, 1e-300,
              '', 'circle', 'line', 'x' * 100_000, [0.0, 1.0], [1, 2], ['a', 'b'], []]
    return Parameter(name, value=values[int(rng.integers(len(values)))])


def test_parameter_fuzz_through_the_set_parameters_service(harness_factory, small_plane,
                                                           capfd) -> None:
    h = harness_factory([CONFIG / 'example_finger.yaml'], small_plane)
    client = AsyncParameterClient(h.io, 'grasp_state_monitor')
    assert client.wait_for_services(timeout_sec=5.0)
    names = [spec.name for spec in parameters.parameter_table(['finger'])]
    rng = np.random.default_rng(11)
    accepted = 0
    for _ in range(12):
        batch = [_fuzz_parameter(rng, names) for _ in range(6)]
        for param, result in zip(batch, _set(h, client, batch), strict=True):
            accepted += result.successful
            if not result.successful:
                assert len(result.reason) < 500
                assert result.reason.startswith((param.name[:40] or "''", 'Trying to set a '
                                                 'read-only parameter', 'finger.')), (
                    param.name[:40], result.reason)
    assert accepted > 0
    assert h.node.has_parameter('finger.model.l1') and not h.node.has_parameter('')
    parameters.config_from_overrides(h.node.config.values)  # still a valid configuration
    h.diag.clear()
    assert h.spin_until(lambda: h.latest() is not None, timeout_s=5.0)  # still reporting
    logged = capfd.readouterr().err
    assert 'Traceback' not in logged and 'cannot compute the grasp plane' not in logged
    assert max(len(line) for line in logged.splitlines()) < 600


def test_unusable_cache_dir_at_runtime_still_recomputes(tmp_path: Path, harness_factory,
                                                        small_plane, capfd) -> None:
    h = harness_factory([CONFIG / 'set2.yaml'], small_plane)
    client = AsyncParameterClient(h.io, 'grasp_state_monitor')
    assert client.wait_for_services(timeout_sec=5.0)
    results = _set(h, client, [Parameter('plane.cache_dir', value=str(tmp_path / ('c' * 5000))),
                               Parameter('plane.k2_steps', value=60)])
    assert all(r.successful for r in results), [r.reason for r in results]

    def replaced() -> bool:
        latest = h.latest()
        return latest is not None and latest.values['plane'] == '60 x 80 cells, point'

    assert h.spin_until(replaced, timeout_s=10.0)
    logged = capfd.readouterr().err
    assert 'cannot compute the grasp plane' not in logged
    assert 'c' * 1000 not in logged  # the path is cut in the log


# -- several fingers, sim time -----------------------------------------------------------------


def test_two_fingers_in_one_node(tmp_path: Path, harness_factory, small_plane) -> None:
    lines = ['grasp_state_monitor:', '  ros__parameters:', '    fingers: [left, right]']
    for side, name in (('left', 'set1'), ('right', 'set2')):
        text = (CONFIG / f'{name}.yaml').read_text().split('    finger:\n', 1)[1]
        lines.append(f'    {side}:')
        lines.append(text.rstrip())
    path = tmp_path / 'hand.yaml'
    path.write_text('\n'.join(lines) + '\n')
    h = harness_factory([path], {**small_plane, 'image_rate': 5.0, 'image_size': 64},
                        fingers=('left', 'right'))
    images: list[Image] = []
    h.io.create_subscription(Image, '/grasp_state_monitor/right/grasp_plane', images.append, 5)

    def both_reported() -> bool:
        left, right = h.latest('left'), h.latest('right')
        return (left is not None and right is not None
                and left.values['outcome'] == 'STABLE_TWO_CONTACT'
                and right.values['outcome'] == 'EJECTION_CLOSING')

    # Publish for 0.8 s at least, and on until both fingers report their outcome (the plane
    # image is rendered in the same executor: on a loaded machine inputs wait behind it and
    # may be judged stale meanwhile).
    deadline, give_up = time.monotonic() + 0.8, time.monotonic() + 10.0
    while time.monotonic() < deadline or (not both_reported() and time.monotonic() < give_up):
        h.publish(0.4, 0.5, 0.5, 0.8 * L2, finger='left')
        h.publish(0.6, 0.2, math.nan, 0.9 * L2, rate=-0.5, finger='right')
        h.spin_for(0.02)
    left, right = h.latest('left'), h.latest('right')
    assert left.level == OK and left.values['outcome'] == 'STABLE_TWO_CONTACT'
    assert right.level == ERROR and right.values['outcome'] == 'EJECTION_CLOSING'
    assert h.node.get_parameter('left.model.transmission.a').value == pytest.approx(1.0)
    assert h.node.get_parameter('right.model.transmission.a').value == pytest.approx(2 / 3)
    assert h.node.get_parameter('right.joints.distal').value == 'right_joint_2'
    # Late joiners get the latest outcome (transient local).
    got: list[str] = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    h.io.create_subscription(String, '/grasp_state_monitor/left/outcome',
                             lambda m: got.append(m.data), latched)
    torque: list[float] = []
    h.io.create_subscription(Float64, '/grasp_state_monitor/left/recommended_actuator_torque',
                             lambda m: torque.append(m.data), latched)
    assert h.spin_until(lambda: bool(got) and bool(torque) and bool(images), timeout_s=3.0)
    assert got[0] == 'STABLE_TWO_CONTACT'
    assert torque[-1] == pytest.approx(1.0)  # already stable: the current torque
    image = images[-1]
    assert (image.height, image.width, image.encoding) == (64, 64, 'rgb8')
    assert len(image.data) == 64 * 64 * 3


def test_use_sim_time_judges_staleness_in_clock_time(harness_factory, small_plane) -> None:
    h = harness_factory([CONFIG / 'set1.yaml'], {**small_plane, 'use_sim_time': True})
    assert h.node.get_parameter('use_sim_time').value is True

    def clock(t: float) -> None:
        h.clock.publish(Clock(clock=Time(nanoseconds=int(t * 1e9)).to_msg()))

    for _ in range(20):
        clock(100.0)
        h.publish(0.4, 0.5, 0.5, 0.8 * L2, stamp_s=100.0)
        h.spin_for(0.02)
    assert h.spin_until(lambda: h.node.get_clock().now().nanoseconds == int(100e9))
    assert h.latest().level == OK
    # The clock is frozen: wall time passes well beyond joint_timeout (0.3 s), no STALE.
    h.diag.clear()
    h.spin_for(1.0)
    history = h.diag['grasp_state_monitor: finger']
    assert len(history) >= 3  # the diagnostics timer runs on wall time
    assert all(d.level == OK for d in history)
    # Advancing /clock past the timeout makes the inputs stale.
    clock(100.5)
    assert h.spin_until(lambda: h.latest().level == STALE, timeout_s=2.0)
    assert 'joint state is 0.50 s old' in h.latest().message


# -- signals ---------------------------------------------------------------------------------


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_the_node_cleanly(tmp_path: Path, signum: int) -> None:
    extra = tmp_path / 'extra.yaml'
    extra.write_text('grasp_state_monitor:\n  ros__parameters:\n'
                     f'    plane.cache_dir: {tmp_path}\n    plane.k2_steps: 80\n'
                     '    plane.theta2_steps: 80\n')
    proc = subprocess.Popen(
        [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args', '--params-file',
         str(CONFIG / 'set2.yaml'), '--params-file', str(extra)],
        env=_node_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if 'ready: fingers finger' in line:
                ready.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert ready.wait(30.0), ''.join(lines)
        time.sleep(0.3)
        proc.send_signal(signum)
        assert proc.wait(timeout=20.0) == 0, ''.join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(5.0)
    assert 'Traceback' not in ''.join(lines)
