"""The grasp-state monitor node: a thin rclpy adapter around :mod:`~.supervisor`.

Run it with a parameter file of ``config/``::

    python -m grasp_state_monitor.ros.node --ros-args --params-file config/set2.yaml
    ros2 run grasp_state_monitor grasp_state_monitor --ros-args --params-file ...

What it does (the decisions themselves are made by :class:`~.supervisor.Supervisor`):

* before rclpy reads them, reads its ``--params-file`` files with the one reader of
  parameter files (:func:`~.parameters.config_from_files`, as the replay, the demo and
  ``grasp-state-plane`` do): a bad file (missing, not YAML, binary, a rule broken) makes it
  print the file, the parameter and the rule with ``[FATAL]`` and exit with code 1, as do
  arguments that rclpy refuses (with rclpy's reason and line);
* declares every parameter of :func:`~.parameters.parameter_table` with a descriptor
  (description, FloatingPointRange / IntegerRange, read-only flag) and validates them with
  :func:`~.parameters.config_from_overrides`;
* validates every runtime ``set_parameters`` the same way, rejecting a bad one (unknown or
  empty name, wrong type, value out of range, a finger rule broken) with a reason that names
  the parameter, long values clipped in the reason and the log; a good change of a finger
  model, contact shape or plane grid recomputes the plane in a worker thread while the old
  plane (and model) keeps serving;
* converts messages to the supervisor's plain records (an unset, zero header stamp is
  replaced by the node clock time) and publishes what the supervisor reports.

Topics (``~`` is the node's name, /grasp_state_monitor by default): the table
:data:`~grasp_state_monitor.ros.topics.MONITOR_TOPICS` gives each with its type, QoS (the
profiles below) and meaning; the documentation's topic table is generated from it.

Timers run on the steady clock, so that /diagnostics keeps flowing while a simulated /clock
is paused; staleness is judged with the node clock (``use_sim_time`` follows /clock).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import functools
import math
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from grasp_state_monitor.core.march import aot as march_aot
from grasp_state_monitor.core.plane.classify import warm_up
from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.ros.executable import run_node
from grasp_state_monitor.ros.node_parameters import (
    naming_the_change,
    parameter_descriptor,
    plain,
    ScreenedNode,
)
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.advice_message import (
    ADVICE_FIELDS,
    ADVICE_LABEL,
    advice_vector,
)
from grasp_state_monitor.supervision.fields import GRASP_STATE_SIZE
from grasp_state_monitor.supervision.parameters import NodeConfig, ParameterError
from grasp_state_monitor.supervision.records import ImuRecord, TactileRecord
from grasp_state_monitor.supervision.supervisor import (
    build_model,
    ContactRecord,
    finger_status,
    FingerReport,
    FingerSettings,
    GRASP_STATE_LABEL,
    grasp_state_vector,
    JointStateRecord,
    PlaneSettings,
    predicted_path,
    Status,
    Supervisor,
    Update,
)
import numpy as np
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from sensor_msgs.msg import Image, Imu, JointState
from std_msgs.msg import (
    Float64,
    Float64MultiArray,
    MultiArrayDimension,
    MultiArrayLayout,
    String,
)
import yaml

RCLError = _rclpy.RCLError

__all__ = ['ConfigurationError', 'GraspStateMonitorNode', 'RosArgs', 'check_params_files', 'main',
           'ros_args', 'spin']

#: Seconds between two log lines about input problems.
PROBLEM_LOG_PERIOD_S = 2.0
#: A ROS time step back larger than this (s) resets the inputs (e.g. a bag replay looping).
CLOCK_JUMP_BACK_S = 1.0

#: Longest wait of one executor turn (s): how soon a shut-down context is noticed.
SPIN_TIMEOUT_S = 0.1
#: Period (s) at which the node's start looks for a signal while the compiled code loads.
COMPILE_POLL_S = 0.1

#: Reliable, transient-local, depth 1: late joiners get the latest value.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
#: Inputs: sensor-data QoS (best effort, volatile, so reliable and best-effort publishers
#: both connect) with a deeper queue than qos_profile_sensor_data's 5, so that a burst of
#: samples at 1 kHz waits for the callback instead of being dropped.
INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
#: Reliable, volatile, depth 10, for streams (a best-effort subscriber connects too).
STREAM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class ConfigurationError(GraspStateError, RuntimeError):
    """The node's parameters break a rule; the node refuses to start."""


def _stamp_s(msg: Any, now_s: float) -> float:
    """Header stamp in seconds; an unset (zero) stamp is replaced by the clock time."""
    stamp = msg.header.stamp
    if stamp.sec == 0 and stamp.nanosec == 0:
        return now_s
    return stamp.sec + stamp.nanosec * 1e-9


class _PlaneWorker:
    """Compute finger models in background threads; the newest request of a finger wins."""

    def __init__(self, supervisor: Supervisor, node: GraspStateMonitorNode) -> None:
        self._sup = supervisor
        self._node = node
        self._lock = threading.Lock()
        self._generation: dict[str, int] = {}
        self._threads: list[threading.Thread] = []

    def submit(self, settings: FingerSettings, plane: PlaneSettings) -> None:
        with self._lock:
            generation = self._generation.get(settings.name, 0) + 1
            self._generation[settings.name] = generation
            self._threads = [t for t in self._threads if t.is_alive()]
            thread = threading.Thread(target=self._run, args=(settings, plane, generation),
                                      name=f'grasp_plane_{settings.name}', daemon=True)
            self._threads.append(thread)
        thread.start()

    def _run(self, settings: FingerSettings, plane: PlaneSettings, generation: int) -> None:
        logger = self._node.get_logger()
        try:
            model = build_model(settings, plane)
        except Exception as exc:
            logger.error(f'{settings.name}: cannot compute the grasp plane: {exc}')
            with self._lock:
                if self._generation.get(settings.name) == generation:
                    self._sup.fingers[settings.name].cancel_model_change()
            return
        with self._lock:
            if self._generation.get(settings.name) != generation:
                return
            self._sup.set_model(settings.name, model)
        logger.info(f'{settings.name}: grasp plane ready ({model.describe()}, '
                    f'{model.compute_time_s:.2f} s)')

    def join(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        with self._lock:
            threads = list(self._threads)
        for thread in threads:
            thread.join(max(0.0, deadline - time.monotonic()))


class GraspStateMonitorNode(ScreenedNode):
    """ROS 2 node that supervises the grasps of one hand (see the module docstring).

    Args:
        node_name: Node name; parameter files are keyed by it.
        **kwargs: Passed to :class:`rclpy.node.Node` (context, namespace,
            parameter_overrides, ...).

    Raises:
        ConfigurationError: if a parameter breaks a rule (logged with ``fatal`` first).
    """

    def __init__(self, node_name: str = parameters.NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        try:
            config = parameters.config_from_overrides(self._overrides())
        except ParameterError as exc:
            self.get_logger().fatal(f'refusing to start: {exc}')
            self.destroy_node()
            raise ConfigurationError(str(exc)) from None
        self._config = config
        self._table = {spec.name: spec for spec in parameters.parameter_table(config.fingers)}
        for spec in self._table.values():
            self.declare_parameter(spec.name, config.values[spec.name],
                                   parameter_descriptor(spec), ignore_override=True)
        start = time.perf_counter()
        _warm_up_compiled(self)
        self._sup = Supervisor(config.monitor)
        plane_time = time.perf_counter() - start
        self._worker = _PlaneWorker(self._sup, self)
        self._latest: dict[str, FingerReport] = {}
        self._shown: dict[str, tuple[int, str]] = {}
        self._outcome_sent: dict[str, str] = {}
        self._advice_sent: dict[str, tuple[str, str, str]] = {}
        self._combined_sent: dict[str, tuple[str, tuple[str, str, str]]] = {}
        self._inputs_level = -1
        self._last_now_s = self._now_s()

        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', STREAM_QOS)
        self._pubs = {name: self._finger_publishers(name) for name in config.fingers}
        self._layout = MultiArrayLayout(
            dim=[MultiArrayDimension(label=GRASP_STATE_LABEL, size=GRASP_STATE_SIZE,
                                     stride=GRASP_STATE_SIZE)],
            data_offset=0)
        self._advice_layout = MultiArrayLayout(
            dim=[MultiArrayDimension(label=ADVICE_LABEL, size=len(ADVICE_FIELDS),
                                     stride=len(ADVICE_FIELDS))], data_offset=0)
        self._subscribe(config)
        self._start_timers(config)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        now = self._now_s()
        for name, report in self._sup.update_all(now).items():
            self._latest[name] = report
            self._publish_outcome(name, report)
        self._publish_diagnostics(now)
        self.get_logger().info(
            f"ready: fingers {', '.join(config.fingers)}; joint states on "
            f"'{config.joint_states_topic}'; planes and compiled march ready in "
            f'{plane_time:.2f} s (compiled march: {march_aot.status()})')

    def _finger_publishers(self, name: str) -> dict[str, Any]:
        """Create the output topics of finger ``name`` (module docstring, topic table)."""
        return {
            'outcome': self.create_publisher(String, f'~/{name}/outcome', LATCHED_QOS),
            'torque': self.create_publisher(
                Float64, f'~/{name}/recommended_actuator_torque', LATCHED_QOS),
            'stiffness': self.create_publisher(
                Float64, f'~/{name}/recommended_spring_stiffness', LATCHED_QOS),
            'low_margin': self.create_publisher(
                Float64, f'~/{name}/low_margin_actuator_torque', LATCHED_QOS),
            'state': self.create_publisher(Float64MultiArray, f'~/{name}/grasp_state',
                                           STREAM_QOS),
            'advice': self.create_publisher(Float64MultiArray, f'~/{name}/advice',
                                            LATCHED_QOS),
            'image': self.create_publisher(Image, f'~/{name}/grasp_plane', STREAM_QOS),
        }

    def _subscribe(self, config: NodeConfig) -> None:
        """Subscribe to the joint states and to each finger's two contact topics."""
        self.create_subscription(JointState, config.joint_states_topic, self._on_joint_state,
                                 INPUT_QOS)
        for fs in config.monitor.fingers:
            if fs.tactile is not None:
                self.create_subscription(Image, fs.tactile.topic,
                                         functools.partial(self._on_tactile, fs.name),
                                         INPUT_QOS)
                if fs.tactile.imu_topic:
                    self.create_subscription(Imu, fs.tactile.imu_topic,
                                             functools.partial(self._on_imu, fs.name),
                                             INPUT_QOS)
                continue
            for which in ('proximal', 'distal'):
                self.create_subscription(
                    PointStamped, fs.topic(which),
                    functools.partial(self._on_contact, fs.name, which),
                    INPUT_QOS)

    def _start_timers(self, config: NodeConfig) -> None:
        """Start the diagnostics, outcome and image timers (steady clock; rate 0: none)."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / config.diagnostics_rate, self._on_diagnostics_timer,
                          clock=steady)
        if config.outcome_rate > 0.0:
            self.create_timer(1.0 / config.outcome_rate, self._on_outcome_timer, clock=steady)
        if config.image_rate > 0.0:
            self.create_timer(1.0 / config.image_rate, self._on_image_timer, clock=steady)

    # -- parameters --------------------------------------------------------------------------

    def _overrides(self) -> dict[str, Any]:
        """Return the initial parameter values given to the node (--params-file, -p)."""
        # rclpy keeps them in Node._parameter_overrides and has no public accessor; reading
        # them before declaring lets the whole file be validated as one configuration.
        raw = getattr(self, '_parameter_overrides', {})
        return {name: param.value for name, param in raw.items()}

    @property
    def config(self) -> NodeConfig:
        """The configuration in use."""
        return self._config

    @property
    def supervisor(self) -> Supervisor:
        """The supervisor this node drives."""
        return self._sup

    def latest_report(self, finger: str) -> FingerReport | None:
        """Return the latest report published for ``finger`` (None before the first)."""
        return self._latest.get(finger)

    def _on_set_parameters(self, params: Sequence[Parameter]) -> SetParametersResult:
        ours = [p for p in params if p.name in self._table]
        if not ours:
            return SetParametersResult(successful=True)
        values = dict(self._config.values)
        for param in ours:
            values[param.name] = param.value
        try:
            config = parameters.build_config(parameters.resolve_values(values))
        except ParameterError as exc:
            return self._reject(naming_the_change(exc, ours))
        self._config = config
        for name in self._sup.apply_config(config.monitor):
            self._worker.submit(config.monitor.finger(name), config.monitor.plane)
        changes = ', '.join(
            f'{p.name} = {parameters.clip(repr(plain(p.value)), parameters.MAX_VALUE_CHARS)}'
            for p in ours)
        self.get_logger().info(f'parameters changed: {changes}')
        return SetParametersResult(successful=True)

    # -- inputs -------------------------------------------------------------------------------

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_joint_state(self, msg: JointState) -> None:
        now = self._now_s()
        record = JointStateRecord(msg.name, msg.position, msg.velocity, msg.effort,
                                  _stamp_s(msg, now))
        self._handle(self._sup.on_joint_state(record, now), now)

    def _on_contact(self, finger: str, which: str, msg: PointStamped) -> None:
        now = self._now_s()
        record = ContactRecord(_stamp_s(msg, now), msg.point.x, msg.header.frame_id)
        self._handle(self._sup.on_contact(finger, which, record, now), now)

    def _on_tactile(self, finger: str, msg: Image) -> None:
        now = self._now_s()
        record = TactileRecord(_stamp_s(msg, now), msg.height, msg.width, msg.encoding,
                               bool(msg.is_bigendian), msg.step, bytes(msg.data),
                               msg.header.frame_id)
        self._handle(self._sup.on_tactile(finger, record, now), now)

    def _on_imu(self, finger: str, msg: Imu) -> None:
        now = self._now_s()
        w, a = msg.angular_velocity, msg.linear_acceleration
        record = ImuRecord(_stamp_s(msg, now), (w.x, w.y, w.z), (a.x, a.y, a.z),
                           msg.header.frame_id)
        self._handle(self._sup.on_imu(finger, record, now), now)

    def _handle(self, update: Update, now: float) -> None:
        changed = False
        for name, report in update.reports.items():
            pubs = self._pubs[name]
            pubs['state'].publish(Float64MultiArray(layout=self._layout,
                                                    data=grasp_state_vector(report)))
            changed |= self._note(name, report)
        if update.problems:
            self.get_logger().warning(
                f'input problem: {update.problems[-1].message}',
                throttle_duration_sec=PROBLEM_LOG_PERIOD_S)
            if self._inputs_level != self._sup.inputs_status(now).level:
                changed = True
        if changed:
            self._publish_diagnostics(now)

    def _note(self, name: str, report: FingerReport) -> bool:
        """Store a report, publish what changed; True if its level or outcome changed."""
        self._latest[name] = report
        advice = (repr(report.recommended_actuator_torque),
                  repr(report.recommended_spring_stiffness),
                  repr(report.low_margin_actuator_torque))
        pubs = self._pubs[name]
        if self._combined_sent.get(name) != (report.outcome, advice):  # first (the guard's)
            self._combined_sent[name] = (report.outcome, advice)
            pubs['advice'].publish(Float64MultiArray(layout=self._advice_layout,
                                                     data=advice_vector(report)))
        if self._advice_sent.get(name) != advice:  # before the outcome that it goes with
            self._advice_sent[name] = advice
            pubs['low_margin'].publish(Float64(data=report.low_margin_actuator_torque))
            pubs['torque'].publish(Float64(data=report.recommended_actuator_torque))
            pubs['stiffness'].publish(Float64(data=report.recommended_spring_stiffness))
        self._publish_outcome(name, report)
        shown = (int(report.level), report.outcome)
        previous = self._shown.get(name)
        if previous == shown:
            return False
        self._shown[name] = shown
        if previous is not None:
            self.get_logger().info(
                f'{name}: {report.level.name} {report.outcome}: {report.message}')
        return True

    # -- outputs ------------------------------------------------------------------------------

    def _publish_outcome(self, name: str, report: FingerReport, force: bool = False) -> None:
        if force or self._outcome_sent.get(name) != report.outcome:
            self._outcome_sent[name] = report.outcome
            self._pubs[name]['outcome'].publish(String(data=report.outcome))

    def _status_msg(self, status: Status) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([int(status.level)]), name=status.name, message=status.message,
            hardware_id=status.hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in status.values])

    def _publish_diagnostics(self, now: float) -> None:
        node_name = self.get_name()
        statuses = [self._status_msg(finger_status(self._latest[name], node_name))
                    for name in self._config.fingers if name in self._latest]
        inputs = self._sup.inputs_status(now, node_name)
        self._inputs_level = inputs.level
        statuses.append(self._status_msg(inputs))
        msg = DiagnosticArray(status=statuses)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def _on_diagnostics_timer(self) -> None:
        now = self._now_s()
        if now < self._last_now_s - CLOCK_JUMP_BACK_S:
            self.get_logger().info(
                f'clock jumped back by {self._last_now_s - now:.2f} s: inputs reset')
            self._sup.reset()
        self._last_now_s = now
        for name, report in self._sup.update_all(now).items():
            self._note(name, report)
        self._publish_diagnostics(now)

    def _on_outcome_timer(self) -> None:
        for name, report in self._latest.items():
            self._publish_outcome(name, report, force=True)

    def _on_image_timer(self) -> None:
        from grasp_state_monitor.viz.plotting import overlay_state, render_plane_rgb

        size = int(self._config.image_size)
        stamp = self.get_clock().now().to_msg()
        for name, report in self._latest.items():
            finger = self._sup.fingers[name]
            model = finger.model
            # A planar finger's slice nearest the live theta1 (its reference one before any).
            plane = model.plane_at(finger.theta1)
            base = render_plane_rgb(plane, size, size)
            path = predicted_path(model, report)
            points = np.column_stack(path) if path is not None else None
            end = None
            if math.isfinite(report.final_k2_over_l2) and math.isfinite(report.final_theta2):
                end = (report.final_k2_over_l2, report.final_theta2)
            theta2 = report.theta2 if math.isfinite(report.theta2) else 0.0
            image = overlay_state(base, plane, report.k2_over_l2, theta2, path=points,
                                  end=end)
            msg = Image(height=image.shape[0], width=image.shape[1], encoding='rgb8',
                        is_bigendian=0, step=3 * image.shape[1])
            msg.header.stamp = stamp
            msg.header.frame_id = ''
            msg.data = image.tobytes()
            self._pubs[name]['image'].publish(msg)

    def destroy_node(self) -> None:
        """Wait briefly for plane computations, then destroy the node."""
        worker = getattr(self, '_worker', None)
        if worker is not None:
            worker.join(5.0)
        super().destroy_node()


@dataclass
class RosArgs:
    """What the node's command line gives to its parameters (see :func:`ros_args`).

    Attributes:
        params_files: The ``--params-file`` files, in order.
        overrides: The ``-p name:=value`` values (YAML-parsed, as ROS 2 does).
        node_name: The node name (``-r __node:=...``), else the default.
        namespace: The namespace (``-r __ns:=...``), else ``/``.
    """

    params_files: list[str] = field(default_factory=list)
    overrides: dict[str, Any] = field(default_factory=dict)
    node_name: str = parameters.NODE_NAME
    namespace: str = '/'


def ros_args(argv: Sequence[str]) -> RosArgs:
    """Pick the parameter files, ``-p`` values and node name out of ``--ros-args`` blocks.

    Malformed arguments are left to rclpy, which refuses them.
    """
    out = RosArgs()
    inside = False
    items = list(argv)
    for i, arg in enumerate(items):
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and i + 1 < len(items):
            value = items[i + 1]
            if arg == '--params-file':
                out.params_files.append(value)
            elif arg in ('-p', '--param') and ':=' in value:
                name, _, text = value.partition(':=')
                out.overrides[name] = _yaml_value(text)
            elif arg in ('-r', '--remap') and value.startswith(('__node:=', '__ns:=')):
                key, _, text = value.partition(':=')
                if key == '__node':
                    out.node_name = text
                else:
                    out.namespace = text
    return out


def _yaml_value(text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _refuse(message: str) -> int:
    print(f'[FATAL] [{parameters.NODE_NAME}]: refusing to start: {message}', file=sys.stderr)
    return 1


def check_params_files(argv: Sequence[str]) -> str | None:
    """Read the node's parameter files with the node's reader, before rclpy does.

    Returns:
        None if they are good (or there are none), else the reason, naming the file.
    """
    given = ros_args(argv)
    if not given.params_files:
        return None
    try:
        parameters.config_from_files(given.params_files, given.overrides, given.node_name,
                                     given.namespace)
    except ParameterError as exc:
        return str(exc)
    return None


def _warm_up_compiled(node: Node) -> None:
    """Load the compiled march and plane code (a first start compiles it) in a worker thread.

    This thread waits in short joins, so that Ctrl-C or SIGTERM stops a first start at once:
    a signal that lands while numba's compiler runs Python from native code would be printed
    as ignored and lost, and the start would go on compiling.

    Raises:
        ExternalShutdownException: if the context is shut down meanwhile.
    """
    worker = threading.Thread(target=warm_up, name='compile_march', daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(COMPILE_POLL_S)
        if not node.context.ok():
            raise ExternalShutdownException()


def _init(args: list[str] | None) -> str | None:
    """rclpy.init; the reason (naming the parameter files) if rclpy refuses the arguments."""
    try:
        rclpy.init(args=args)
    except RCLError as exc:
        files = ros_args(sys.argv if args is None else args).params_files
        detail = str(exc).replace('failed to initialize rcl: ', '').split(', at /')[0].strip()
        named = [name for name in files if f'--params-file {name}' in detail]
        where = f"{', '.join(named)}: " if named else ''
        return f'{where}rclpy refused the arguments: {detail}'
    return None


def _create_node() -> GraspStateMonitorNode | None:
    """Create the node; None (the reason printed) if its parameters or name are refused."""
    try:
        return GraspStateMonitorNode()
    except ConfigurationError:
        return None  # logged with fatal by the node
    except (ParameterException, NameValidationException) as exc:
        _refuse(f'rclpy refused the node: {parameters.clip(str(exc), 300)}')
        return None


def spin(node: Node) -> None:
    """Run the callbacks of ``node`` until its context is shut down (Ctrl-C, SIGTERM).

    The executor is rclpy's ``EventsExecutor`` (rclpy.experimental): each message is handed
    to its callback from the middleware's event, without the wait set that
    ``SingleThreadedExecutor`` (what ``rclpy.spin`` uses) rebuilds for every message. At 1 kHz
    (a JointState and two contacts per instant) that executor costs more CPU than the
    supervision itself, and on a loaded machine the node then loses samples (see
    ``bench/bench_soak.py``). ``EventsExecutor.spin()`` is not used: in rclpy 7.1 it never
    ran a callback here; turns of :data:`SPIN_TIMEOUT_S` do.

    Raises:
        Exception: what a callback raised while the context was still running.
    """
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok():
            try:
                executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
            except Exception:
                # A signal shuts the context down asynchronously: a callback running at that
                # moment may fail to publish. That is part of the shutdown, not an error.
                if node.context.ok():
                    raise
    finally:
        executor.shutdown()


def main(args: list[str] | None = None) -> int:
    """Run the node until Ctrl-C or SIGTERM.

    The ``--params-file`` files are first read and validated with the node's own reader
    (:func:`~grasp_state_monitor.supervision.parameters.config_from_files`), so that a bad
    file is refused with the file, the parameter and the rule, as the offline tools do.

    Args:
        args: Command-line arguments (``--ros-args ...``); ``sys.argv`` if None.

    Returns:
        0 after a clean shutdown, 1 if the parameters or the arguments were refused.
    """
    problem = check_params_files(sys.argv if args is None else args) or _init(args)
    if problem is not None:
        return _refuse(problem)
    return run_node(_create_node, spin)


if __name__ == '__main__':
    sys.exit(main())
