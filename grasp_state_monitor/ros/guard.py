"""The grasp guard node: closes the loop from the monitor's advice to a hand controller.

Run it next to the monitor::

    python -m grasp_state_monitor.ros.guard --ros-args -p enabled:=true -p finger.torque_max:=0.04
    ros2 run grasp_state_monitor grasp_state_guard --ros-args --params-file ...

It is a thin rclpy adapter around
:mod:`~grasp_state_monitor.supervision.guard_policy`, which makes every decision (wait, hold,
ramp to the recommended torque within the limits and the rate limit, or open and regrasp).
It declares the parameters of :func:`~.guard_policy.parameter_table` with descriptors,
validates them (a bad file: ``fatal`` log and exit code 1; a bad runtime change: rejected with
its reason), and decides at ``control_rate`` Hz on the steady clock, or on the ROS clock
(``/clock``) when the node starts with ``use_sim_time`` true, so that its rate limit and
``monitor_timeout`` are per simulated second next to a simulator. It is **off unless
enabled**: with ``enabled`` false it makes the same decisions and logs them ("would ...")
but publishes nothing; switching ``enabled`` on at runtime starts from the last commands it
sent, which the controller still holds (``initial_torque``, the hand's own setting, before
any). Every change of action, target or outcome is logged with its reason. An outcome that
the monitor never publishes, or an advice array that is malformed or holds an infinite
value, is ignored (the last one stands) and warned of, counted, at most once per
:data:`INPUT_WARNING_PERIOD_S` per kind and finger. Topic names that rclpy cannot resolve,
and a stiffness command topic that is also an effort command topic, are refused at start.

``monitor_timeout`` takes the monitor's outcome for its heartbeat: the monitor repeats it at
its ``outcome_rate``. Once the monitor's parameter service answers (and again after the
monitor has left and come back), the guard reads that rate and warns when it is too slow
for ``monitor_timeout`` (:func:`~.guard_policy.heartbeat_problem`; at 0 the monitor sends
its outcome on change only, and every steady grasp would be held as for a silent monitor);
a hold for a silent monitor then says so in its reason.

It reads the monitor's outcome and its advice from the monitor's ``~/<finger>/advice`` array
(:mod:`~grasp_state_monitor.supervision.advice_message`), which carries them in one message:
a losing outcome without a recommendation is then answered at once (the regrasp), and each
change of the array is decided on when it arrives, not at the next tick. From a monitor
without that array it reads the four separate topics and waits
:data:`~.guard_policy.ADVICE_GRACE_S` for a recommendation that may be on its way.

Topics (``<monitor>`` is the parameter ``monitor``, ``~`` the guard's name): the table
:data:`~grasp_state_monitor.ros.topics.GUARD_TOPICS` gives each with its type, QoS and
meaning; the documentation's topic table is generated from it.

The effort command is what ros2_control's ``forward_command_controller`` (an
``effort_controllers/JointGroupEffortController``) takes: ``data`` holds one torque (N m) per
finger on that topic, in the order of the ``fingers`` parameter, with a single layout
dimension labelled ``'<finger>,<finger>,...'``. It is sent on each change of a command (each
tick of a ramp), never while the commands stay where they are; a finger of a shared topic that
the guard has not acted on carries its ``initial_torque``. A finger with a
``stiffness_command_topic`` (a spring that changes at runtime) also gets its spring stiffness
command (N m/rad) there, in the same layout, and follows the recommended spring stiffness
(subscribed only then) when the torque does not help. A regrasp sends, once when it
starts, the reason on ``~/<finger>/regrasp`` (for the hand's regrasp sequence), and ramps the
finger's command to ``open_torque``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
import functools
import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_state_monitor.ros.executable import run_node
from grasp_state_monitor.ros.node import ConfigurationError, LATCHED_QOS, STREAM_QOS
from grasp_state_monitor.ros.node_parameters import (
    naming_the_change,
    parameter_descriptor,
    ScreenedNode,
)
from grasp_state_monitor.supervision import guard_policy
from grasp_state_monitor.supervision.advice_message import read_advice, read_outcome
from grasp_state_monitor.supervision.guard_policy import (
    Action,
    Decision,
    GuardConfig,
    GuardState,
    MonitorView,
)
from grasp_state_monitor.supervision.parameters import ParameterError
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import (
    Float64,
    Float64MultiArray,
    MultiArrayDimension,
    MultiArrayLayout,
    String,
)

__all__ = ['GraspStateGuardNode', 'main']

#: Reliable, volatile, depth 10: the commands and the regrasp events.
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
#: A tick later than this many control periods moves a command by at most this many steps.
MAX_TICK_PERIODS = 2.0
#: Diagnostic levels (diagnostic_msgs/DiagnosticStatus), as bytes.
OK, WARN = DiagnosticStatus.OK, DiagnosticStatus.WARN
#: Seconds between two warnings of the same kind of ignored input of one finger.
INPUT_WARNING_PERIOD_S = 5.0
#: Period (s) of the check that one monitor publishes each finger's advice, and of the
#: guard's /diagnostics.
GRAPH_CHECK_PERIOD_S = 1.0


class _Inputs:
    """The latest monitor outputs of one finger, with the guard's clock time of the outcome."""

    def __init__(self) -> None:
        self.outcome = ''
        self.torque = math.nan
        self.stiffness = math.nan
        self.low_margin = math.nan
        self.outcome_time = -math.inf
        self.atomic = False  # the advice array heard: the separate topics are not read

    def view(self, now: float) -> MonitorView:
        return MonitorView(self.outcome, self.torque, now - self.outcome_time, self.stiffness,
                           self.low_margin, self.atomic)


class GraspStateGuardNode(ScreenedNode):
    """ROS 2 node that follows the monitor and commands the actuators (module docstring).

    Args:
        node_name: Node name; parameter files are keyed by it.
        **kwargs: Passed to :class:`rclpy.node.Node` (context, namespace,
            parameter_overrides, ...).

    Raises:
        ConfigurationError: if a parameter breaks a rule (logged with ``fatal`` first).
    """

    def __init__(self, node_name: str = guard_policy.NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        config = self._configured()
        self._config = config
        self._ignored: dict[tuple[str, str], list[float]] = {}  # (finger, kind): [count, last]
        self._table = {s.name: s for s in guard_policy.parameter_table(
            [f.name for f in config.fingers])}
        for spec in self._table.values():
            self.declare_parameter(spec.name, config.values[spec.name],
                                   parameter_descriptor(spec), ignore_override=True)
        self._inputs = {f.name: _Inputs() for f in config.fingers}
        self._decisions: dict[str, Decision] = {}
        self._logged: dict[str, tuple[Any, ...]] = {}
        self._reset_commands()
        self._subscribe(config)
        self._create_publishers(config)
        self._outcome_rate: float | None = None   # the monitor's, once it has answered
        self._heartbeat: str | None = None        # why that rate cannot keep monitor_timeout
        self._rate_asked = False
        self._rate_client = self.create_client(
            GetParameters, f"{config.monitor.rstrip('/')}/get_parameters")
        self._tick_clock = _decision_clock(self)
        self._last_tick = self._now()
        self.create_timer(1.0 / config.control_rate, self._on_tick, clock=self._tick_clock)
        self._publishers_seen: dict[str, int] = {}
        self.create_timer(GRAPH_CHECK_PERIOD_S, self._on_second,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        groups = '; '.join(f"{t} <- [{', '.join(n)}]"
                           for t, n in (config.command_groups()
                                        | config.stiffness_groups()).items())
        self.get_logger().info(
            f"{'enabled' if config.enabled else 'disabled (logging only)'}: following "
            f"{config.monitor} for {', '.join(self._inputs)}; commands: {groups}")

    def _configured(self) -> GuardConfig:
        """Return the configuration of the node's parameters and topic names.

        Raises:
            ConfigurationError: naming the parameter that breaks a rule (logged ``fatal``).
        """
        raw = getattr(self, '_parameter_overrides', {})
        try:
            config = guard_policy.config_from_overrides(
                {name: p.value for name, p in raw.items()})
            _check_topic_names(self, config)
        except ParameterError as exc:
            self.get_logger().fatal(f'refusing to start: {exc}')
            self.destroy_node()
            raise ConfigurationError(str(exc)) from None
        return config

    def _subscribe(self, config: GuardConfig) -> None:
        """Subscribe to each finger's advice from the monitor (the topic table's inputs)."""
        for fg in config.fingers:
            inputs: list[tuple[Any, str, Any]] = [
                (Float64MultiArray, 'advice', self._on_advice),
                (String, 'outcome', self._on_outcome),
                (Float64, 'recommended_actuator_torque', self._on_torque),
                (Float64, 'low_margin_actuator_torque', self._on_low_margin)]
            if fg.stiffness_topic:
                inputs.append((Float64, 'recommended_spring_stiffness', self._on_stiffness))
            for msg_type, output, callback in inputs:
                self.create_subscription(msg_type, config.topic(fg.name, output),
                                         functools.partial(callback, fg.name), LATCHED_QOS)

    def _create_publishers(self, config: GuardConfig) -> None:
        """Create the command, regrasp and diagnostics publishers (the topic table's outputs)."""
        self._command_pubs = {topic: self.create_publisher(Float64MultiArray, topic,
                                                           COMMAND_QOS)
                              for topic in config.command_groups()}
        self._stiffness_pubs = {topic: self.create_publisher(Float64MultiArray, topic,
                                                             COMMAND_QOS)
                                for topic in config.stiffness_groups()}
        self._regrasp_pubs = {f.name: self.create_publisher(String, f'~/{f.name}/regrasp',
                                                            COMMAND_QOS)
                              for f in config.fingers}
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', STREAM_QOS)

    @property
    def config(self) -> GuardConfig:
        """The configuration in use."""
        return self._config

    def decision(self, finger: str) -> Decision | None:
        """Return the latest decision for ``finger`` (None before the first tick)."""
        return self._decisions.get(finger)

    @property
    def last_tick_s(self) -> float:
        """The guard's clock time of its latest decision (s; see :func:`_decision_clock`)."""
        return self._last_tick

    def advice_publishers(self, finger: str) -> int:
        """Return the publishers of ``finger``'s advice at the last check (1 before one)."""
        return self._publishers_seen.get(self._config.topic(finger, 'advice'), 1)

    @property
    def monitor_outcome_rate(self) -> float | None:
        """The monitor's ``outcome_rate`` (Hz) once it answered; NaN if it has none."""
        return self._outcome_rate

    @property
    def heartbeat_problem(self) -> str | None:
        """Why the monitor's outcome_rate cannot keep ``monitor_timeout``, None if it can."""
        return self._heartbeat

    def monitor_outcome(self, finger: str) -> str:
        """Return the latest outcome received from the monitor for ``finger`` ('' before one)."""
        return self._inputs[finger].outcome

    def command(self, finger: str) -> float:
        """Return the current torque command of ``finger`` (N m), sent or (disabled) not."""
        return self._states[finger].command

    def stiffness_command(self, finger: str) -> float:
        """Return the current stiffness command of ``finger`` (N m/rad), NaN without one."""
        return self._states[finger].stiffness

    # -- inputs and parameters ------------------------------------------------------------------

    def _on_advice(self, finger: str, msg: Float64MultiArray) -> None:
        """Take the outcome and its advice together, and decide at once on a change."""
        label = msg.layout.dim[0].label if msg.layout.dim else ''
        try:
            advice = read_advice(label, list(msg.data))
        except ValueError as exc:
            self._ignore(finger, exc)
            return
        inputs = self._inputs[finger]
        before = (inputs.outcome, inputs.torque, inputs.low_margin, inputs.stiffness)
        inputs.outcome, inputs.torque = advice.outcome, advice.torque
        inputs.low_margin, inputs.stiffness = advice.low_margin, advice.stiffness
        inputs.outcome_time, inputs.atomic = self._now(), True
        if repr(before) != repr((advice.outcome, advice.torque, advice.low_margin,
                                 advice.stiffness)):
            self._on_tick()  # not up to a control period later

    def _on_outcome(self, finger: str, msg: String) -> None:
        inputs = self._inputs[finger]
        if inputs.atomic and msg.data != inputs.outcome:
            return  # its advice array comes with it
        try:
            inputs.outcome = read_outcome(msg.data)
        except ValueError as exc:
            self._ignore(finger, exc)
            return
        inputs.outcome_time = self._now()

    def _on_second(self) -> None:
        self._check_monitors()
        self._ask_outcome_rate()
        self._publish_diagnostics()

    def _ask_outcome_rate(self) -> None:
        """Ask the monitor for its ``outcome_rate`` once its parameter service is there."""
        if (self._outcome_rate is not None or self._rate_asked
                or not self._rate_client.service_is_ready()):
            return
        self._rate_asked = True
        future = self._rate_client.call_async(GetParameters.Request(names=['outcome_rate']))
        future.add_done_callback(self._on_outcome_rate)

    def _on_outcome_rate(self, future: Any) -> None:
        """Take the monitor's answer (asked again later if there is none) and check it."""
        self._rate_asked = False
        response = None if future.exception() is not None else future.result()
        if response is None:
            return
        values = list(response.values)
        double = bool(values) and values[0].type == ParameterType.PARAMETER_DOUBLE
        self._outcome_rate = values[0].double_value if double else math.nan  # NaN: none
        self._check_heartbeat()

    def _check_heartbeat(self) -> None:
        """Warn when the monitor's outcome_rate is too slow for ``monitor_timeout``."""
        rate, timeout = self._outcome_rate, self._config.monitor_timeout
        if rate is None or math.isnan(rate):
            return
        problem = guard_policy.heartbeat_problem(rate, timeout)
        if problem == self._heartbeat:
            return
        self._heartbeat = problem
        if problem is not None:
            self.get_logger().warning(f'{self._config.monitor} {problem}')
        elif timeout > 0.0:   # a problem before, not now
            self.get_logger().info(
                f'monitor_timeout {timeout:g} s: {self._config.monitor} sends its outcome '
                f'{guard_policy.outcome_period(rate)}, in time')
        else:
            self.get_logger().info('monitor_timeout 0: no hold for a silent monitor')

    def _silence_note(self, decision: Decision) -> Decision:
        """Add to a hold for a silent monitor that the monitor's outcome_rate explains it."""
        rate = self._outcome_rate
        if (self._heartbeat is None or rate is None
                or not decision.reason.startswith('no outcome from the monitor')):
            return decision
        return replace(decision, reason=f'{decision.reason}; {self._config.monitor} sends its '
                                        f'outcome {guard_policy.outcome_period(rate)}')

    def _publish_diagnostics(self) -> None:
        """Publish one status per finger: its decision, and why (the topic table's words)."""
        msg = DiagnosticArray(status=[self._finger_status(f.name) for f in self._config.fingers])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)

    def _finger_status(self, finger: str) -> DiagnosticStatus:
        decision = self._decisions.get(finger)
        if decision is None:
            level, message, values = WARN, 'no decision yet', []
        else:
            silent = decision.reason.startswith('no outcome from the monitor')
            warn = (decision.action is Action.REGRASP or silent or not self._config.enabled
                    or self._inputs[finger].outcome == guard_policy.STALE)
            level = WARN if warn else OK
            prefix = '' if self._config.enabled else 'disabled, would '
            message = f'{prefix}{decision.action.value}: {decision.reason}'
            values = [KeyValue(key='Command (N m)', value=f'{decision.command:.4g}'),
                      KeyValue(key='Target (N m)', value=f'{decision.target:.4g}'),
                      KeyValue(key='Monitor outcome', value=self._inputs[finger].outcome)]
        values.append(KeyValue(key='Enabled', value=str(self._config.enabled).lower()))
        # hardware_id: the actuator it commands (the finger's id is the monitor's status).
        topic = next(f.command_topic for f in self._config.fingers if f.name == finger)
        return DiagnosticStatus(level=level, name=f'{self.get_name()}: {finger}',
                                hardware_id=topic, message=message, values=values)

    def _check_monitors(self) -> None:
        """Warn when a finger's advice has more publishers than one monitor (or again one).

        Two monitors of the same name in the domain publish contradicting advice, and the
        guard would follow whichever changed last.
        """
        for fg in self._config.fingers:
            topic = self._config.topic(fg.name, 'advice')
            count = self.count_publishers(topic)
            before = self._publishers_seen.get(topic, 1)
            self._publishers_seen[topic] = count
            if count > 1 and count != before:
                self.get_logger().warning(
                    f'{fg.name}: {count} publishers of {topic}: two monitors of the same name? '
                    'The guard follows whichever advice changed last')
            elif count <= 1 < before:
                self.get_logger().info(f'{fg.name}: one publisher of {topic} again')
            if count == 0 < before:   # the monitor has left: ask the next one its rate
                self._outcome_rate, self._heartbeat = None, None

    def _ignore(self, finger: str, exc: ValueError) -> None:
        """Warn of an ignored input, at most once per kind and finger per period, counted."""
        text = str(exc)
        kind = text.split(':', 1)[0] + (':inf' if 'finite' in text else '')
        seen = self._ignored.setdefault((finger, kind), [0, -math.inf])
        seen[0] += 1
        now = time.monotonic()
        if now - seen[1] >= INPUT_WARNING_PERIOD_S:
            seen[1] = now
            self.get_logger().warning(f'{finger}: {text}: ignored ({int(seen[0])} so far)')

    def _on_torque(self, finger: str, msg: Float64) -> None:
        if not self._inputs[finger].atomic:
            self._inputs[finger].torque = float(msg.data)

    def _on_low_margin(self, finger: str, msg: Float64) -> None:
        if not self._inputs[finger].atomic:
            self._inputs[finger].low_margin = float(msg.data)

    def _on_stiffness(self, finger: str, msg: Float64) -> None:
        if not self._inputs[finger].atomic:
            self._inputs[finger].stiffness = float(msg.data)

    def _reset_commands(self) -> None:
        """Start every finger from its initial torque, as the hand is when the guard starts."""
        self._states = {f.name: f.initial_state() for f in self._config.fingers}
        self._sent = {topic: [self._states[n].command for n in names]
                      for topic, names in self._config.command_groups().items()}
        self._sent_stiffness = {topic: [self._states[n].stiffness for n in names]
                                for topic, names in self._config.stiffness_groups().items()}

    def _resume_commands(self) -> None:
        """Start every finger from its last command sent: the controller holds it still.

        The decisions made while disabled moved only the guard's own states; before any
        command was sent, the last ones are the initial torques (:meth:`_reset_commands`).
        """
        for topic, names in self._config.command_groups().items():
            for name, command in zip(names, self._sent[topic], strict=True):
                self._states[name] = GuardState(command, False, self._states[name].stiffness)
        for topic, names in self._config.stiffness_groups().items():
            for name, stiffness in zip(names, self._sent_stiffness[topic], strict=True):
                state = self._states[name]
                self._states[name] = GuardState(state.command, False, stiffness)

    def _on_set_parameters(self, params: Sequence[Parameter]) -> SetParametersResult:
        ours = [p for p in params if p.name in self._table]
        if not ours:
            return SetParametersResult(successful=True)
        values = dict(self._config.values)
        values.update({p.name: p.value for p in ours})
        try:
            config = guard_policy.build_config(guard_policy.resolve_values(values))
        except ParameterError as exc:
            return self._reject(naming_the_change(exc, ours))
        was_enabled = self._config.enabled
        self._config = config
        changes = ', '.join(f'{p.name} = {p.value!r}' for p in ours)
        self.get_logger().info(f'parameters changed: {changes}')
        self._check_heartbeat()
        if config.enabled and not was_enabled:
            self._resume_commands()
            self._logged.clear()
            self.get_logger().info('enabled: commands start from the last ones sent (the '
                                   'initial torques before any)')
        elif was_enabled and not config.enabled:
            self.get_logger().info('disabled: the last commands stay with the controller')
        return SetParametersResult(successful=True)

    # -- decisions ------------------------------------------------------------------------------

    def _now(self) -> float:
        return self._tick_clock.now().nanoseconds * 1e-9

    def _on_tick(self) -> None:
        now = self._now()
        config = self._config
        dt = min(now - self._last_tick, MAX_TICK_PERIODS / config.control_rate)
        self._last_tick = now
        for fg in config.fingers:
            state, decision = guard_policy.step(self._inputs[fg.name].view(now),
                                                self._states[fg.name], fg.limits, dt,
                                                config.monitor_timeout)
            decision = self._silence_note(decision)
            self._states[fg.name] = state
            self._decisions[fg.name] = decision
            self._log(fg.name, decision)
            if config.enabled and decision.regrasp_started:
                self._regrasp_pubs[fg.name].publish(String(data=decision.reason))
        if config.enabled:
            self._publish_commands()

    def _log(self, finger: str, decision: Decision) -> None:
        silent = decision.reason.startswith('no outcome from the monitor')
        key = (decision.action, decision.target, decision.stiffness_target,
               self._inputs[finger].outcome, silent)
        if self._logged.get(finger) == key:
            return
        self._logged[finger] = key
        self._publish_diagnostics()
        prefix = '' if self._config.enabled else 'disabled, would '
        text = f'{finger}: {prefix}{decision.action.value}: {decision.reason}'
        if decision.action is Action.REGRASP or silent:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def _publish_commands(self) -> None:
        config = self._config
        self._publish(config.command_groups(), self._command_pubs, self._sent,
                      lambda n: self._states[n].command)
        self._publish(config.stiffness_groups(), self._stiffness_pubs, self._sent_stiffness,
                      lambda n: self._states[n].stiffness)

    @staticmethod
    def _publish(groups: dict[str, list[str]], pubs: dict[str, Any],
                 sent: dict[str, list[float]], value: Any) -> None:
        """Send each topic's commands (one value per finger) when one of them changed."""
        for topic, names in groups.items():
            commands = [value(n) for n in names]
            if commands == sent[topic]:
                continue
            sent[topic] = commands
            layout = MultiArrayLayout(
                dim=[MultiArrayDimension(label=','.join(names), size=len(names), stride=1)],
                data_offset=0)
            pubs[topic].publish(Float64MultiArray(layout=layout, data=commands))


def _check_topic_names(node: Node, config: GuardConfig) -> None:
    """Check every topic name of the parameters as rclpy would expand it for ``node``.

    Raises:
        ParameterError: naming the parameter whose topic is not a valid ROS name.
    """
    named = [('monitor', config.topic(f.name, 'advice')) for f in config.fingers]
    for f in config.fingers:
        named.append((f'{f.name}.command_topic', f.command_topic))
        if f.stiffness_topic:
            named.append((f'{f.name}.stiffness_command_topic', f.stiffness_topic))
    for name, topic in named:
        try:
            node.resolve_topic_name(topic)
        except Exception as exc:   # rclpy's RCLError, which rclpy does not export
            raise ParameterError(name, f'{topic!r} is not a valid ROS topic name '
                                       f'({_rcl_reason(exc)})') from None


def _rcl_reason(exc: Exception) -> str:
    """Return the rule of an rcl name error, without its prefix and source location.

    >>> _rcl_reason(RuntimeError("failed to resolve name: topic name must not contain "
    ...                          "repeated '/', at /project/src/rcl/node_resolve_name.c:102"))
    "topic name must not contain repeated '/'"
    """
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    text = text.removeprefix('failed to resolve name: ')
    return text.split(', at /', 1)[0]


def _decision_clock(node: Node) -> Clock:
    """Return the clock of the guard's decisions: the node's ROS clock with ``use_sim_time``.

    Otherwise the steady clock, which no change of the system time moves. The choice is made
    when the node starts.
    """
    if node.get_parameter('use_sim_time').value:
        return node.get_clock()
    return Clock(clock_type=ClockType.STEADY_TIME)


def main(args: list[str] | None = None) -> int:
    """Run the guard until Ctrl-C or SIGTERM.

    Args:
        args: Command-line arguments (``--ros-args ...``); ``sys.argv`` if None.

    Returns:
        0 after a clean shutdown, 1 if the parameters were refused.
    """
    rclpy.init(args=args)
    return run_node(GraspStateGuardNode, refusals=(ConfigurationError,))


if __name__ == '__main__':
    sys.exit(main())
