"""The 2F-85 closed loop through its own protocol: MuJoCo, Modbus, bridge, monitor, guard.

One case of the 2F-85 closed-loop catalogue (:data:`~grasp_state_monitor.demo.
closed_loop_2f85.GRIPPER_CASES`) run end to end, in one process, over DDS confined to
loopback by the caller::

    MuJoCo 2F-85 (sim/robotiq_servo.py) -> Modbus device (sim/robotiq_device.py, RTU over
    TCP on 127.0.0.1) -> grasp_state_robotiq (pyrobotiqgripper) -> /joint_states (the
    driver alone, effort from gCU) + the simulator's true spring-link and follower angles
    and pad contact -> grasp_state_monitor -> grasp_state_guard -> the bridge -> rFR /
    the regrasp's rPR on Modbus -> MuJoCo

The monitor's passive joint angles are the simulator's true ones (the observer of the
tactile pad is another piece of work): the simulator publishes ``right_spring_link_joint``
and ``right_follower_joint`` on ``joint_states`` and the contact location on
``right/contact/distal`` at 200 Hz of simulated time; the driver's angle and effort come
from the bridge alone. The gripper starts closed onto the object under the case's torque
(rPR 255, rFR of the case's Ta through the bridge's force map, the servo stalled), the
simulation paused until every node runs; then it runs at the wall clock's pace.

Policies: ``open`` (the guard disabled: it logs only), ``guard`` (enabled, the direct
loop's limits :data:`~grasp_state_monitor.demo.closed_loop_2f85.LIMITS`), ``naive`` (this
harness ramps the effort command to torque_max at the rate limit from the monitor's first
WARN or ERROR on). A run ends when the object is lost (no contact for ``LOSS_HOLD_S``),
at a regrasp's opening write (released intact if the object still touched the pad then),
at rest with the contact, or after ``seconds``. Its :class:`LoopResult` has the register
trace (every accepted write, simulated time), the first warning and the first request
written after it. Times are simulated s unless a name says wall.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import threading
import time
from typing import Any

from grasp_state_monitor.conventions import LOSS_HOLD_S
from grasp_state_monitor.demo.closed_loop_2f85 import (
    FINGER,
    GripperCase,
    GripperLoop,
    LIMITS,
    PLANE,
)
from grasp_state_monitor.demo.scenario import default_config
from grasp_state_monitor.sim.robotiq_device import RobotiqDevice
from grasp_state_monitor.sim.robotiq_servo import (
    force_limit,
    object_on_pad,
    RobotiqServo,
    ServoCommand,
)
from grasp_state_monitor.supervision import guard_policy, parameters

__all__ = ['CURRENT_MAP', 'LoopResult', 'format_loop_table', 'run_loop']

#: The simulated device's gCU map, as calibrating it gives (gCU 80 counts per N m).
CURRENT_MAP = {'current_counts': [0.0, 255.0], 'current_torques': [0.0, 255.0 / 80.0]}
#: Simulated sample period of the simulator's own topics (s).
SAMPLE_S = 0.005
#: Rest: the chain slower than this (rad/s) for REST_S with the contact (after REST_AFTER_S).
REST_SPEED, REST_S, REST_AFTER_S = 1e-2, 0.05, 0.1
#: Wall-clock s to wait for the nodes to be up and connected.
READY_TIMEOUT_S = 30.0
#: Guard decisions per second in the loop (Hz).
CONTROL_RATE_HZ = 100.0


@dataclass
class LoopResult:
    """What one policy did on one case through Modbus.

    Attributes:
        case: Case name.
        policy: 'open', 'guard' or 'naive'.
        rate: The gripper's simulated s per wall s.
        outcome: 'lost', 'released intact', 'held' or 'timeout'.
        time_lost: Last contact before the loss (s), or None.
        first_warning: Simulated time of the monitor's first WARN or ERROR, or None.
        first_write: Simulated time of the first request written after the start, or None.
        first_write_wall_s: Wall-clock s from the first warning's arrival to that write.
        to_bridge_wall_s: Wall-clock s from the first warning's arrival to the bridge's
            receipt of the first command or regrasp (the monitor, the guard and DDS).
        writes: The register trace: (t, rPR, rSP, rFR) of each accepted request write.
        realtime_factor: Simulated over wall time of the run.
    """

    case: str
    policy: str
    rate: float = 1.0
    outcome: str = 'timeout'
    time_lost: float | None = None
    first_warning: float | None = None
    first_write: float | None = None
    first_write_wall_s: float | None = None
    to_bridge_wall_s: float | None = None
    writes: list[tuple[float, int, int, int]] = field(default_factory=list)
    realtime_factor: float = math.nan

    @property
    def reaction_s(self) -> float | None:
        """Simulated time from the first warning to the first register write (s)."""
        if self.first_warning is None or self.first_write is None:
            return None
        return self.first_write - self.first_warning


def _monitor_overrides(case: GripperCase) -> dict[str, Any]:
    s = case.start
    values = parameters.read_parameters_file(default_config('robotiq_2f85.yaml'))
    values.update({**PLANE, 'image_rate': 0.0, f'{FINGER}.model.friction': s.friction,
                   f'{FINGER}.contact.shape': 'circle', f'{FINGER}.contact.radius': s.radius})
    return values


def _guard_overrides(case: GripperCase, enabled: bool) -> dict[str, Any]:
    p = f'{FINGER}.'
    return {'fingers': [FINGER], 'enabled': enabled, 'control_rate': CONTROL_RATE_HZ,
            'monitor_timeout': 0.0, f'{p}torque_min': LIMITS.torque_min,
            f'{p}torque_max': LIMITS.torque_max, f'{p}rate_limit': LIMITS.rate_limit,
            f'{p}initial_torque': case.start.torque, f'{p}open_torque': LIMITS.open_torque}


def _warm_up(case: GripperCase) -> None:
    """Make one prediction of the case in this process, as the monitor node will.

    The first prediction of a process loads the compiled sample walk (numba's cache; about
    0.3 s here): without this, the monitor's first report of the run came 0.9 s (wall) late.
    """
    s = case.start
    GripperLoop(case, 'open')(0.0, {
        'theta1': s.theta1, 'theta2': s.theta2, 'omega1': 0.0, 'omega2': 0.0,
        'actuator_position': 0.0, 'actuator_velocity': 0.0, 'effort': s.torque,
        'k1': math.nan, 'k2': s.k2})


def _servo(case: GripperCase, force: int) -> RobotiqServo:
    """Return the gripper closed onto the case's object under rFR ``force`` (ramp done)."""
    s = case.start
    servo = RobotiqServo(object_on_pad(s.theta1, s.k2, s.theta2, s.radius, s.shape, s.friction),
                         damping=max(0.02, 0.1 * abs(s.torque)))
    servo.place(s.theta1, s.theta2)
    servo.activate(instantly=True)
    servo.set_command(ServoCommand(True, True, 255, 255, force), ramped=True)
    return servo


class _Sampler:
    """The simulator's topics every SAMPLE_S and the run's judge, on the device's thread."""

    def __init__(self, pubs: tuple[Any, Any], node: Any) -> None:
        self.pubs, self.node = pubs, node
        self.next_t = 0.0
        self.last_touch = 0.0
        self.touching: list[tuple[float, bool]] = []
        self.still = 0.0
        self.ended = threading.Event()
        self.end = ''

    def __call__(self, servo: RobotiqServo) -> None:
        t = servo.time
        if t + 1e-9 < self.next_t or self.ended.is_set():
            return
        self.next_t = t + SAMPLE_S
        contacts = servo.pad_contacts('right')
        k2 = _weighted(contacts)
        self.touching.append((t, bool(contacts)))
        if contacts:
            self.last_touch = t
        self._publish(servo, k2)
        self._judge(servo, t, bool(contacts))

    def _publish(self, servo: RobotiqServo, k2: float) -> None:
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState

        stamp = self.node.get_clock().now().to_msg()
        chain = servo.chains['right']
        dofs = [int(servo.model.jnt_dofadr[j]) for j in (chain.proximal, chain.distal)]
        q1, q2, _, _ = servo.joints('right')
        msg = JointState(name=['right_spring_link_joint', 'right_follower_joint'],
                         position=[q1, q2], velocity=[float(servo.data.qvel[d]) for d in dofs])
        msg.header.stamp = stamp
        for which, x in (('proximal', math.nan), ('distal', k2)):
            point = PointStamped()
            point.header.stamp = stamp
            point.header.frame_id = f'right_{"spring_link" if which == "proximal" else "follower"}'
            point.point.x = x
            self.pubs[1][which].publish(point)
        self.pubs[0].publish(msg)

    def _judge(self, servo: RobotiqServo, t: float, touching: bool) -> None:
        chain = servo.chains['right']
        speed = max(abs(float(servo.data.qvel[servo.model.jnt_dofadr[j]]))
                    for j in (chain.proximal, chain.distal, chain.actuator, chain.coupler))
        self.still = self.still + SAMPLE_S if speed < REST_SPEED and touching else 0.0
        if t - self.last_touch >= LOSS_HOLD_S:
            self.end = 'lost'
        elif t > REST_AFTER_S and self.still >= REST_S:
            self.end = 'held'
        if self.end:
            self.ended.set()

    def touched_at(self, t: float) -> bool:
        """Whether the object touched the pad at the last sample at or before ``t``."""
        before = [touching for ts, touching in self.touching if ts <= t + 1e-9]
        return bool(before and before[-1])


def _weighted(contacts: list[Any]) -> float:
    if not contacts:
        return math.nan
    total = sum(c.normal_force for c in contacts)
    if total <= 1e-9:
        return sum(c.k for c in contacts) / len(contacts)
    return sum(c.k * c.normal_force for c in contacts) / total


class _Watcher:
    """The monitor's level from /diagnostics; the naive policy's effort commands."""

    def __init__(self, node: Any, device: RobotiqDevice, naive: bool, start_torque: float
                 ) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import Float64MultiArray

        self.device, self.naive = device, naive
        self.first_warning: float | None = None
        self.first_warning_wall: float | None = None
        self.command = start_torque
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.pub = node.create_publisher(Float64MultiArray, f'{FINGER}/effort_controller/'
                                         'commands', 10)
        if naive:
            node.create_timer(1.0 / CONTROL_RATE_HZ, self._ramp)
        self.running = False

    def _on_diag(self, msg: Any) -> None:
        if not self.running or self.first_warning is not None:
            return
        for status in msg.status:
            if status.name == f'{parameters.NODE_NAME}: {FINGER}' and status.level[0] in (1, 2):
                self.first_warning = self.device.sim_time
                self.first_warning_wall = time.monotonic()

    def _ramp(self) -> None:
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

        if self.first_warning is None or self.command >= LIMITS.torque_max:
            return
        self.command = guard_policy.ramp(self.command, LIMITS.torque_max, LIMITS.rate_limit,
                                         1.0 / CONTROL_RATE_HZ)
        layout = MultiArrayLayout(dim=[MultiArrayDimension(label=FINGER, size=1, stride=1)])
        self.pub.publish(Float64MultiArray(layout=layout, data=[self.command]))


def _nodes(context: Any, case: GripperCase, policy: str, port: int, lock_dir: str
           ) -> list[Any]:
    from grasp_state_monitor.ros.guard import GraspStateGuardNode
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    from grasp_state_monitor.ros.robotiq import GraspStateRobotiqNode
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter

    def params(values: dict[str, Any]) -> list[Any]:
        return [Parameter(k, value=v) for k, v in values.items()]

    monitor = GraspStateMonitorNode(context=context,
                                    parameter_overrides=params(_monitor_overrides(case)))
    monitor.get_logger().set_level(LoggingSeverity.ERROR)
    nodes: list[Any] = [monitor]
    if policy != 'naive':
        guard = GraspStateGuardNode(context=context, parameter_overrides=params(
            _guard_overrides(case, policy == 'guard')))
        guard.get_logger().set_level(LoggingSeverity.ERROR)
        nodes.append(guard)
    bridge = GraspStateRobotiqNode(context=context, parameter_overrides=params(
        {'tcp_port': port, 'lock_dir': lock_dir, **CURRENT_MAP}))
    bridge.get_logger().set_level(LoggingSeverity.ERROR)
    return [*nodes, bridge]


def run_loop(case: GripperCase, policy: str, port: int, lock_dir: str,
             seconds: float = 2.0, rate: float = 1.0) -> LoopResult:
    """Run one case with one policy through Modbus and DDS (module docstring).

    The caller confines DDS to loopback and picks a free ``port``; ``lock_dir`` holds the
    bridge's lock file. ``rate``: simulated s per wall s of the gripper (1: real time; 0.2
    makes every latency of the nodes and the link count a fifth in simulated time).
    """
    from grasp_state_monitor.robotiq.settings import config_from_overrides
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor

    if policy not in ('open', 'guard', 'naive'):
        raise ValueError(f'policy: one of open, guard, naive (got {policy!r})')
    force = config_from_overrides({}).force.count(case.start.torque)
    _warm_up(case)
    context = Context()
    rclpy.init(context=context)
    result = LoopResult(case.name, policy, rate)
    device = RobotiqDevice(_servo(case, force), port, paused=True, rate=rate)
    nodes: list[Any] = []
    executor = MultiThreadedExecutor(num_threads=3, context=context)
    try:
        harness = rclpy.create_node('robotiq_loop', context=context)
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState

        pubs = (harness.create_publisher(JointState, 'joint_states', 10),
                {w: harness.create_publisher(PointStamped, f'{FINGER}/contact/{w}', 10)
                 for w in ('proximal', 'distal')})
        sampler = _Sampler(pubs, harness)
        device._on_step = sampler  # the device's thread publishes the simulator's topics
        device.start()
        nodes = _nodes(context, case, policy, device.port, lock_dir)
        watcher = _Watcher(harness, device, policy == 'naive', case.start.torque)
        for node in [*nodes, harness]:
            executor.add_node(node)
        spin = threading.Thread(target=_spin, args=(executor, context), daemon=True)
        spin.start()
        bridge = nodes[-1]
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not (bridge.health.connected and pubs[0].get_subscription_count() > 0):
            if time.monotonic() > deadline:
                raise RuntimeError('the loop did not come up within '
                                   f'{READY_TIMEOUT_S:g} s')
            time.sleep(0.01)
        time.sleep(0.3)  # discovery of the guard's and the monitor's topics settles
        start_writes = len(device.writes)
        wall0 = time.monotonic()
        watcher.running = True
        device.resume()
        _wait_end(device, sampler, seconds, start_writes)
        device.pause()
        result.realtime_factor = device.sim_time / max(time.monotonic() - wall0, 1e-9) / rate
        _finish(result, device, sampler, watcher, start_writes)
        received = [t for t, _ in bridge.commands] + [t for t, _ in bridge.regrasps]
        if received and watcher.first_warning_wall is not None:
            result.to_bridge_wall_s = min(received) - watcher.first_warning_wall
    finally:
        device.close()  # first: its thread publishes the simulator's topics
        for node in nodes:
            if hasattr(node, 'stop'):
                node.stop()
        context.try_shutdown()
        executor.shutdown(timeout_sec=5.0)
        for node in nodes:
            node.destroy_node()
    return result


def _spin(executor: Any, context: Any) -> None:
    while context.ok():
        try:
            executor.spin_once(timeout_sec=0.05)
        except Exception:  # a callback racing the shutdown
            if context.ok():
                raise


def _wait_end(device: RobotiqDevice, sampler: _Sampler, seconds: float,
              start_writes: int) -> None:
    """Wait until the run ends (module docstring) or ``seconds`` of simulated time passed."""
    while device.sim_time < seconds and not sampler.ended.is_set():
        if any(w.command.position < 255 for w in device.writes[start_writes:]
               if w.function_code == 23):
            time.sleep(0.05)  # the opening: released, or not
            sampler.end = 'opened'
            return
        time.sleep(0.002)


def _finish(result: LoopResult, device: RobotiqDevice, sampler: _Sampler, watcher: _Watcher,
            start_writes: int) -> None:
    writes = [w for w in device.writes[start_writes:] if w.function_code == 23]
    result.writes = [(round(w.sim_time, 4), w.command.position, w.command.speed,
                      w.command.force) for w in writes]
    result.first_warning = watcher.first_warning
    if writes:
        result.first_write = writes[0].sim_time
        if watcher.first_warning_wall is not None:
            result.first_write_wall_s = writes[0].wall_time - watcher.first_warning_wall
    if sampler.end == 'opened':
        opening = next(w for w in writes if w.command.position < 255)
        result.outcome = 'released intact' if sampler.touched_at(opening.sim_time) else 'lost'
    elif sampler.end:
        result.outcome = sampler.end
    elif sampler.touched_at(device.sim_time):
        result.outcome = 'held'  # in contact, still creeping at the end (friction)
    if result.outcome == 'lost':
        result.time_lost = sampler.last_touch


def format_loop_table(results: list[LoopResult]) -> str:
    """Return the results as a table: outcome, reaction and the register trace per run."""
    lines = [f"{'case':<22} {'policy':<6} {'rate':>4} {'outcome':<22} {'warn (s)':>8} "
             f"{'write (s)':>9} {'react (ms)':>10} {'wall (ms)':>9} {'bridge (ms)':>11}  "
             'register writes (t s: rPR rSP rFR)']
    for r in results:
        lost = f' {r.time_lost:.3f}' if r.time_lost is not None else ''
        warn = '-' if r.first_warning is None else f'{r.first_warning:.3f}'
        write = '-' if r.first_write is None else f'{r.first_write:.3f}'
        react = '-' if r.reaction_s is None else f'{r.reaction_s * 1e3:.0f}'
        wall = '-' if r.first_write_wall_s is None else f'{r.first_write_wall_s * 1e3:.0f}'
        got = '-' if r.to_bridge_wall_s is None else f'{r.to_bridge_wall_s * 1e3:.0f}'
        trace = ', '.join(f'{t:.3f}: {p} {s} {f} ({force_limit(f):.3g} N m)'
                          for t, p, s, f in r.writes[:6])
        more = f' ... ({len(r.writes)} writes)' if len(r.writes) > 6 else ''
        lines.append(f'{r.case:<22} {r.policy:<6} {r.rate:>4g} {r.outcome + lost:<22} {warn:>8} '
                     f'{write:>9} {react:>10} {wall:>9} {got:>11}  {trace or "none"}{more}')
    return '\n'.join(lines)
