"""``grasp_state_robotiq``: the bridge between the guard and a Robotiq 2F-85 on Modbus.

Run it next to the monitor and the guard::

    ros2 run grasp_state_monitor grasp_state_robotiq --ros-args -p tcp_port:=15020
    ros2 run grasp_state_monitor grasp_state_robotiq --ros-args -p port:=/dev/ttyUSB0

It talks to the gripper through ``pyrobotiqgripper``
(:mod:`~grasp_state_monitor.robotiq.link`) on a thread of its own, which polls the status at
``poll_rate`` and writes the requests that :mod:`~grasp_state_monitor.robotiq.commands`
decides (the guard's effort command as rFR, its regrasp as an open-then-close sequence, at
most ``max_write_rate`` writes a second; a new command wakes the thread, so it is written at
once when its slot is free). The parameters are the table of
:mod:`~grasp_state_monitor.robotiq.settings` (all read-only; a bad value: ``fatal`` log,
exit code 1). On start it takes the gripper's lock file (a second bridge on the same gripper
is refused, exit code 1), connects and activates the gripper if it is not active; a lost
link is reconnected with a doubling wait (``reconnect_min`` to ``reconnect_max``) and the
node never stops for it.

===================================================  ===============================  =========
topic                                                type                             QoS
===================================================  ===============================  =========
``joint_states_topic`` (out)                         sensor_msgs/JointState           reliable
``/diagnostics`` (out)                               diagnostic_msgs/DiagnosticArray  reliable
``command_topic`` (in, the guard's effort, N m)      std_msgs/Float64MultiArray       reliable
``<guard>/<finger>/regrasp`` (in)                    std_msgs/String                  reliable
===================================================  ===============================  =========

``/joint_states`` carries the driver joint alone (``joint``: position from gPO through the
position map, velocity over ``velocity_window``, effort from gCU through the current map,
empty without one); no mimic joints: a rigid mimic is wrong while the finger slides. The
effort command's value for ``finger`` is found by the layout's label (the guard's
``'<finger>,<finger>,...'``), or is the single value of an unlabelled message.
``/diagnostics`` has one status, ``<node>: <finger> gripper``
(:mod:`~grasp_state_monitor.robotiq.health`: STALE while disconnected, ERROR on gFLT with the
fault named, WARN on kFLT), at ``diagnostics_rate`` and on each change.
"""

from __future__ import annotations

from collections import deque
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_state_monitor.robotiq import health as health_mod
from grasp_state_monitor.robotiq.commands import Commander, Phase
from grasp_state_monitor.robotiq.health import LinkHealth
from grasp_state_monitor.robotiq.joint import DriverJoint, DriverSample
from grasp_state_monitor.robotiq.link import (
    ACTIVATED,
    DeviceLock,
    GripperLink,
    GripperStatus,
    LinkBusyError,
    LinkError,
    LinkLostError,
    LinkMalformedError,
    LinkRefusedError,
    Request,
)
from grasp_state_monitor.robotiq.settings import (
    BridgeConfig,
    config_from_overrides,
    MAY_BE_EMPTY,
    NODE_NAME,
    parameter_table,
)
from grasp_state_monitor.ros.executable import run_node
from grasp_state_monitor.ros.guard import COMMAND_QOS
from grasp_state_monitor.ros.node import ConfigurationError, STREAM_QOS
from grasp_state_monitor.ros.node_parameters import parameter_descriptor
from grasp_state_monitor.supervision.parameters import ParameterError
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

__all__ = ['MALFORMED_LIMIT', 'GraspStateRobotiqNode', 'main']

#: Unanswered requests in a row after which the link counts as lost (and is reconnected).
MALFORMED_LIMIT = 3
#: Seconds between two log lines of refused or malformed exchanges (each one is counted).
FAILURE_LOG_PERIOD_S = 1.0
#: A regrasp's opening that has not ended after this long (s) is a WARN on /diagnostics.
REGRASP_OPENING_WARN_S = 5.0
#: Writes and status reads kept for inspection (tests, benchmarks).
LOG_LENGTH = 10000


class GraspStateRobotiqNode(Node):
    """The bridge node (module docstring).

    Args:
        node_name: Node name.
        start: Start the link's thread at once (False: call :meth:`start`).
        **kwargs: Passed to :class:`rclpy.node.Node` (context, parameter_overrides, ...).

    Raises:
        ConfigurationError: for a bad parameter or a gripper another bridge holds (logged
            with ``fatal`` first).
    """

    def __init__(self, node_name: str = NODE_NAME, start: bool = True, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        raw = getattr(self, '_parameter_overrides', {})
        try:
            config = config_from_overrides({n: p.value for n, p in raw.items()})
            self._lock = DeviceLock(config.link_key, config['lock_dir'])
            self._lock.acquire()
        except (ParameterError, LinkBusyError) as exc:
            self.get_logger().fatal(f'refusing to start: {exc}')
            self.destroy_node()
            raise ConfigurationError(str(exc)) from None
        self.config = config
        self._declare(config)
        self._guard = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self.commander = Commander(config.position, config.force, config['close_position'],
                                   config['regrasp_position'], config['speed'],
                                   config['max_write_rate'])
        self.health = LinkHealth(config.link_key, activating=config['activate'])
        self._joint = DriverJoint(config.position, config.current, config['velocity_window'])
        self._phase_seen: tuple[Phase, float] = (Phase.IDLE, time.monotonic())
        self._link = GripperLink(config['port'], config['tcp_host'], config['tcp_port'],
                                 config['device_id'], config['baudrate'],
                                 config['reply_timeout'])
        self.writes: deque[tuple[float, Request]] = deque(maxlen=LOG_LENGTH)
        self.samples: deque[DriverSample] = deque(maxlen=LOG_LENGTH)
        self.commands: deque[tuple[float, float]] = deque(maxlen=LOG_LENGTH)
        self.regrasps: deque[tuple[float, str]] = deque(maxlen=LOG_LENGTH)
        self._reads: deque[float] = deque(maxlen=LOG_LENGTH)
        self._sent_diag: tuple[int, str] | None = None
        self._malformed = 0
        self._next_poll = 0.0
        self._joint_pub = self.create_publisher(JointState, config['joint_states_topic'],
                                                STREAM_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', STREAM_QOS)
        self.create_subscription(Float64MultiArray, config.command_topic, self._on_command,
                                 COMMAND_QOS)
        self.create_subscription(String, config.regrasp_topic, self._on_regrasp, COMMAND_QOS)
        self.create_timer(1.0 / config['diagnostics_rate'], self._publish_diagnostics)
        self._thread = threading.Thread(target=self._run, daemon=True, name='robotiq-link')
        self.get_logger().info(
            f"bridging {config.link_key}: '{config.command_topic}' and "
            f"'{config.regrasp_topic}' -> rFR / regrasp; '{config['joint']}' -> "
            f"'{config['joint_states_topic']}' (effort: "
            f"{'from gCU' if config.current else 'none, no current map'})")
        if start:
            self.start()

    def _declare(self, config: BridgeConfig) -> None:
        for spec in parameter_table():
            value = config[spec.name]
            if spec.name in MAY_BE_EMPTY and not value:
                self.declare_parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                       parameter_descriptor(spec))
            else:
                self.declare_parameter(spec.name, value, parameter_descriptor(spec),
                                       ignore_override=True)

    def start(self) -> None:
        """Start the link's thread."""
        self._thread.start()

    def stop(self) -> None:
        """Stop the link's thread and close the link (the gripper keeps its last request)."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        self._link.close()

    def destroy_node(self) -> None:
        """Stop the link (:meth:`stop`), give the gripper's lock back, destroy the node."""
        if hasattr(self, '_stop'):
            self.stop()
            self._lock.release()
        super().destroy_node()

    # -- the guard's side ------------------------------------------------------------------------

    def _on_command(self, msg: Float64MultiArray) -> None:
        value = self._finger_value(msg)
        if value is None:
            return
        with self._guard:
            note = self.commander.on_effort(value)
            self.commands.append((time.monotonic(), value))
        if note:
            self.get_logger().warning(note)
        self._wake.set()

    def _finger_value(self, msg: Float64MultiArray) -> float | None:
        data = list(msg.data)
        labels = [x for x in msg.layout.dim[0].label.split(',') if x] if msg.layout.dim else []
        finger = self.config['finger']
        if finger in labels and labels.index(finger) < len(data):
            return float(data[labels.index(finger)])
        if not labels and len(data) == 1:
            return float(data[0])
        self.get_logger().warning(
            f"effort command without a value for '{finger}' (labels {labels}, "
            f'{len(data)} values): ignored', throttle_duration_sec=5.0)
        return None

    def _on_regrasp(self, msg: String) -> None:
        with self._guard:
            note = self.commander.on_regrasp(msg.data)
            self.regrasps.append((time.monotonic(), msg.data))
        self.get_logger().warning(note)
        self._wake.set()

    # -- the link's thread -----------------------------------------------------------------------

    def _run(self) -> None:
        wait = self.config['reconnect_min']
        while not self._stop.is_set():
            try:
                wait = self._step(wait)
            except Exception as exc:   # the link's thread never dies of a reply it did not expect
                self._link.close()
                reason = f'unexpected {type(exc).__name__} from the link: {exc}'
                with self._guard:
                    self.health.connected, self.health.lost_reason = False, reason
                self.get_logger().error(f'{self.config.link_key}: {reason}; reconnecting')
                self._publish_diagnostics()
                self._stop.wait(wait)
                wait = min(2.0 * wait, self.config['reconnect_max'])

    def _step(self, wait: float) -> float:
        """One exchange, or one connection attempt; return the next reconnection wait (s)."""
        if self._link.connected:
            self._cycle()
            return wait
        if self._connect():
            return float(self.config['reconnect_min'])
        self._stop.wait(wait)
        wait = min(2.0 * wait, self.config['reconnect_max'])
        with self._guard:
            self.health.retry_in = wait
        return wait

    def _connect(self) -> bool:
        """Connect (and activate); return whether the link is up."""
        try:
            status = self._link.connect()
            if self.config['activate'] and status.activation != ACTIVATED:
                self.get_logger().info('activating the gripper')
                with self._guard:   # WARN "activating" meanwhile, not "not connected"
                    self.health.connected, self.health.status = True, status
                self._publish_diagnostics()
                status = self._link.activate()
        except LinkError as exc:
            self._link.close()
            with self._guard:
                first = self.health.lost_reason != str(exc)
                self.health.connected, self.health.lost_reason = False, str(exc)
            if first:
                self.get_logger().warning(f'{self.config.link_key}: {exc}')
            self._publish_diagnostics()
            return False
        with self._guard:
            self.commander.reconnected()
            self.health.connected, self.health.lost_reason = True, ''
            self.health.status = status
        self._joint.reset()
        self._malformed = 0
        self.get_logger().info(f'{self.config.link_key}: connected (gSTA {status.activation})')
        self._on_status(status)
        return True

    def _cycle(self) -> None:
        """One exchange with the gripper (a due write, else a status read), then the wait."""
        now = time.monotonic()
        with self._guard:
            status = self.health.status
            request = self.commander.due(now, status is None or status.activation == ACTIVATED)
        try:
            status = self._link.write(request) if request else self._link.read()
        except LinkError as exc:
            self._failure(exc, request, now)
        else:
            self._malformed = 0
            if request is not None:
                # The slot counts from the reply: the next request reaches the gripper at
                # least 1 / max_write_rate after this one did, however late this one was.
                with self._guard:
                    self.commander.written(request, time.monotonic())
                self.writes.append((now, request))
            self._on_status(status)
        self._pause(now)

    def _failure(self, exc: LinkError, request: Request | None, now: float) -> None:
        what = 'write' if request else 'status read'
        if isinstance(exc, LinkMalformedError):
            self._malformed += 1
        if isinstance(exc, LinkLostError) or self._malformed >= MALFORMED_LIMIT:
            self._link.close()
            with self._guard:
                self.health.failed('lost', f'{what}: {exc}', now)
                self.health.connected, self.health.lost_reason = False, str(exc)
                self.health.retry_in = self.config['reconnect_min']
            self.get_logger().error(f'{self.config.link_key}: link lost ({exc}); reconnecting;'
                                    ' the gripper holds its last request meanwhile')
            self._publish_diagnostics()
            return
        kind = 'refused' if isinstance(exc, LinkRefusedError) else 'malformed'
        with self._guard:
            if request is not None:
                self.commander.failed(time.monotonic())
            self.health.failed(kind, f'{what} {kind}: {exc}', now)
        self.get_logger().warning(
            f'{what} {kind}: {exc}; '
            f"{'written again at the next slot' if request else 'skipped'} "
            f'({self.health.errors.get(kind, 0)} {kind} so far)',
            throttle_duration_sec=FAILURE_LOG_PERIOD_S)
        self._publish_diagnostics(only_on_change=True)

    def _on_status(self, status: GripperStatus) -> None:
        before = self.health.status
        if before is not None and before.activation == ACTIVATED and status.activation == 0:
            self._deactivated()
        with self._guard:
            note = self.commander.on_status(status)
            self.health.status, self.health.foreign = status, self.commander.foreign
        if note:
            log = self.get_logger()
            (log.error if 'another master' in note else log.info)(note)
        self._reads.append(status.t)
        sample = self._joint.sample(status)
        self.samples.append(sample)
        self._publish_joint(sample)
        self._publish_diagnostics(only_on_change=True)

    def _deactivated(self) -> None:
        """Answer gSTA 0 on a live link: a power loss or a reset deactivated the gripper.

        With ``activate`` the link is closed, so that the reconnection activates it again (a
        full opening and closing); without, the status says so (ERROR) and nothing is written
        until it is activated.
        """
        reason = ('the gripper lost its activation (gSTA 0) on a live link: a power loss or '
                  'a reset')
        if not self.config['activate']:
            self.get_logger().error(f'{reason}; activate it (activate is false)')
            return
        self.get_logger().error(f'{reason}; reconnecting to activate it again')
        self._link.close()
        with self._guard:
            self.health.connected, self.health.lost_reason = False, reason

    def _pause(self, since: float) -> None:
        """Wait for the next poll, a new command or the next write slot, whichever is first.

        The polls keep a fixed grid of ``1 / poll_rate`` (a late one does not shift the
        next ones, nor are missed ones made up in a burst).
        """
        rate = self.config['poll_rate']
        period = 1.0 / rate if rate > 0.0 else 0.0
        self._next_poll = max(self._next_poll + period, since)
        until = self._next_poll
        with self._guard:
            if self.commander.wanted is not None and (
                    self.commander.wanted != self.commander.acknowledged):
                until = min(until, self.commander.next_slot(since))
        delay = until - time.monotonic()
        if delay > 0.0 and self._wake.wait(delay):
            self._wake.clear()
            with self._guard:
                slot = self.commander.next_slot(time.monotonic())
            self._stop.wait(max(0.0, slot - time.monotonic()))

    # -- outputs ---------------------------------------------------------------------------------

    def _publish_joint(self, sample: DriverSample) -> None:
        msg = JointState(name=[self.config['joint']], position=[sample.position],
                         velocity=[sample.velocity],
                         effort=[] if sample.effort is None else [sample.effort])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._publish(self._joint_pub, msg)

    def status_rate(self, now: float | None = None) -> float:
        """Return the status reads per second over the last second (Hz)."""
        now = time.monotonic() if now is None else now
        return float(sum(1 for t in self._reads if t > now - 1.0))

    def diagnostic(self) -> tuple[int, str, list[tuple[str, str]]]:
        """Return the level, message and key-values of the bridge's status now."""
        now = time.monotonic()
        with self._guard:
            level, message = health_mod.assess(self.health, now)
            s, c, h = self.health.status, self.commander, self.health
            level, message = self._regrasp_overdue(level, message, now)
            values = [('Link', self.config.link_key),
                      ('Status rate (Hz)', f'{self.status_rate(now):.0f}'),
                      ('Writes', str(len(self.writes))),
                      ('Regrasp', c.phase.value),
                      ('Torque command (N m)', f'{c.torque:.4g}'),
                      *((f'Failures: {k}', str(v)) for k, v in sorted(h.errors.items()))]
            if c.acknowledged is not None:
                values.append(('rFR', str(c.acknowledged.force)))
                values.append(('Stall torque (N m)',
                               f'{self.config.force.value(c.acknowledged.force):.4g}'))
            if s is not None:
                values += [('gSTA', str(s.activation)), ('gOBJ', str(s.object_status)),
                           ('gFLT', str(s.fault)), ('kFLT', str(s.controller_fault)),
                           ('gPO', str(s.position)),
                           ('gCU', str(s.current))]
        return level, message, values

    def _regrasp_overdue(self, level: int, message: str, now: float) -> tuple[int, str]:
        """Return the status raised to WARN for a regrasp's opening that does not end.

        The sequence waits for the gripper to report its motion's end (gOBJ not 0); one that
        never comes (a jam, a device that never reports it) is said after
        :data:`REGRASP_OPENING_WARN_S`, the sequence still waiting.
        """
        phase = self.commander.phase
        if phase is not self._phase_seen[0]:
            self._phase_seen = (phase, now)
        since = now - self._phase_seen[1]
        if phase is not Phase.OPENING or since < REGRASP_OPENING_WARN_S or level > 1:
            return level, message
        gobj = 'no status' if self.health.status is None else (
            f'gOBJ {self.health.status.object_status}')
        return 1, (f'regrasp: opening for {since:.3g} s and the gripper has not reported its '
                   f'end ({gobj}); still waiting')

    def _publish_diagnostics(self, only_on_change: bool = False) -> None:
        level, message, values = self.diagnostic()
        if only_on_change and (level, message) == self._sent_diag:
            return
        self._sent_diag = (level, message)
        status = DiagnosticStatus(level=bytes([level]),
                                  name=f"{self.get_name()}: {self.config['finger']} gripper",
                                  message=message, hardware_id=self.config.link_key,
                                  values=[KeyValue(key=k, value=v) for k, v in values])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._publish(self._diag_pub, msg)

    def _publish(self, publisher: Any, msg: Any) -> None:
        """Publish from either thread; a publish racing the context's shutdown is dropped."""
        try:
            publisher.publish(msg)
        except Exception:
            if self.context.ok():
                raise


def main(args: list[str] | None = None) -> int:
    """Run the bridge until Ctrl-C or SIGTERM.

    Returns:
        0 after a clean shutdown, 1 if it refused to start (parameters, a held gripper).
    """
    rclpy.init(args=args)
    return run_node(GraspStateRobotiqNode, refusals=(ConfigurationError,))


if __name__ == '__main__':
    sys.exit(main())
