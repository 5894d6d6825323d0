"""The 2F-85 closed loop through its own protocol: MuJoCo, Modbus, bridge, monitor, guard.

One case of the 2F-85 closed-loop catalogue (:data:`~grasp_state_monitor.demo.
closed_loop_2f85.GRIPPER_CASES`) run end to end over DDS confined to loopback by the
caller, each piece in a process of its own as a user runs them (:mod:`~grasp_state_monitor.
demo.loop_process`; in one process they shared one interpreter lock and the gripper ran
at 0.07-0.21 of real time): the gripper (:func:`serve_device`: MuJoCo, the Modbus server
and the simulator's topics), the monitor (:func:`serve_monitor`), the guard
(:func:`serve_guard`), and the bridge with the harness's probes in the caller's::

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
written after it, the wall time of each hop (:data:`HOPS`) and how far the gripper fell
behind its pace (:attr:`LoopResult.max_lag_s`; a run beyond :data:`LAG_LIMIT_S` is
invalid: the gripper did not see the loop's real latencies). Times are simulated s unless
a name says wall.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
import functools
import math
from multiprocessing.connection import Connection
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
from grasp_state_monitor.demo.loop_process import (
    ChildProcess,
    matched_publishers,
    serve_nodes,
    Spinner,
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

__all__ = ['CURRENT_MAP', 'HOPS', 'LAG_LIMIT_S', 'DeviceRun', 'LoopResult', 'format_loop_summary',
           'format_loop_table', 'run_loop', 'serve_device', 'serve_guard', 'serve_monitor']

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
#: A run whose gripper fell further behind its pace than this (simulated s) is invalid: its
#: latencies in simulated time are then shorter than the loop's, by up to that much.
LAG_LIMIT_S = SAMPLE_S
#: The loop's hops, in order, as :attr:`LoopResult.hops` names them (module docstring).
HOPS = ('warning', 'losing outcome', 'guard', 'bridge', 'write')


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
        realtime_factor: Simulated over wall time of the run, over ``rate`` (1: the pace).
        max_lag_s: How far the gripper's clock fell behind its pace at worst (simulated s).
        hops: Wall-clock s from the run's first sample to the first event of each hop
            (:data:`HOPS`): the monitor's first WARN or ERROR on /diagnostics and its first
            losing outcome at the harness, the guard's first command or regrasp (or the
            naive ramp's) at the harness, its receipt by the bridge, the register write.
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
    max_lag_s: float = math.nan
    hops: dict[str, float] = field(default_factory=dict)

    @property
    def valid(self) -> bool:
        """Whether the gripper kept its pace (:data:`LAG_LIMIT_S`)."""
        return self.max_lag_s <= LAG_LIMIT_S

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
        self.clock: list[tuple[float, float]] = []
        self.still = 0.0
        self.ended = threading.Event()
        self.end = ''

    def __call__(self, servo: RobotiqServo) -> None:
        t = servo.time
        if t + 1e-9 < self.next_t or self.ended.is_set():
            return
        self.next_t = t + SAMPLE_S
        self.clock.append((t, time.monotonic()))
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


def _weighted(contacts: list[Any]) -> float:
    if not contacts:
        return math.nan
    total = sum(c.normal_force for c in contacts)
    if total <= 1e-9:
        return sum(c.k for c in contacts) / len(contacts)
    return sum(c.k * c.normal_force for c in contacts) / total


class _Watcher:
    """The harness's probes (wall times of the hops, :data:`HOPS`); the naive ramp."""

    def __init__(self, node: Any, naive: bool, start_torque: float) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from grasp_state_monitor.ros.guard import COMMAND_QOS
        from grasp_state_monitor.ros.node import LATCHED_QOS
        from std_msgs.msg import Float64MultiArray, String

        self.naive = naive
        self.walls: dict[str, float] = {}
        self.command = start_torque
        self.running = False
        monitor = f'/{parameters.NODE_NAME}/{FINGER}'
        topic = f'{FINGER}/effort_controller/commands'
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        node.create_subscription(String, f'{monitor}/outcome', self._on_outcome, LATCHED_QOS)
        if naive:
            self.pub = node.create_publisher(Float64MultiArray, topic, COMMAND_QOS)
            node.create_timer(1.0 / CONTROL_RATE_HZ, self._ramp)
            return
        guard = f'/{guard_policy.NODE_NAME}/{FINGER}/regrasp'
        for kind, name in ((Float64MultiArray, topic), (String, guard)):
            node.create_subscription(kind, name, lambda _: self._first('guard'), COMMAND_QOS)

    def _first(self, hop: str) -> None:
        if self.running and hop not in self.walls:
            self.walls[hop] = time.monotonic()

    def _on_diag(self, msg: Any) -> None:
        for status in msg.status:
            if status.name == f'{parameters.NODE_NAME}: {FINGER}' and status.level[0] in (1, 2):
                self._first('warning')

    def _on_outcome(self, msg: Any) -> None:
        if msg.data in guard_policy.LOSING_OUTCOMES:
            self._first('losing outcome')

    def _ramp(self) -> None:
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

        if 'warning' not in self.walls or self.command >= LIMITS.torque_max:
            return
        self.command = guard_policy.ramp(self.command, LIMITS.torque_max, LIMITS.rate_limit,
                                         1.0 / CONTROL_RATE_HZ)
        layout = MultiArrayLayout(dim=[MultiArrayDimension(label=FINGER, size=1, stride=1)])
        self.pub.publish(Float64MultiArray(layout=layout, data=[self.command]))
        self._first('guard')


def _monitor_node(case: GripperCase, context: Any) -> list[Any]:
    from grasp_state_monitor.ros.node import GraspStateMonitorNode

    _warm_up(case)
    return [_quiet(GraspStateMonitorNode(context=context, parameter_overrides=_params(
        _monitor_overrides(case))))]


def _guard_node(case: GripperCase, enabled: bool, context: Any) -> list[Any]:
    from grasp_state_monitor.ros.guard import GraspStateGuardNode

    return [_quiet(GraspStateGuardNode(context=context, parameter_overrides=_params(
        _guard_overrides(case, enabled))))]


def _params(values: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in values.items()]


def _quiet(node: Any) -> Any:
    from rclpy.logging import LoggingSeverity

    node.get_logger().set_level(LoggingSeverity.ERROR)
    return node


def serve_monitor(conn: Connection, case: GripperCase) -> None:
    """Run the monitor's process (:func:`~grasp_state_monitor.demo.loop_process.serve_nodes`)."""
    serve_nodes(conn, functools.partial(_monitor_node, case))


def serve_guard(conn: Connection, case: GripperCase, enabled: bool) -> None:
    """Run the guard's process (:func:`~grasp_state_monitor.demo.loop_process.serve_nodes`)."""
    serve_nodes(conn, functools.partial(_guard_node, case, enabled))


@dataclass(frozen=True)
class DeviceRun:
    """What the device's process saw of one run (simulated s; wall: ``time.monotonic()``).

    Attributes:
        end: 'lost', 'held', 'opened' or '' (the time ran out).
        sim_time: The simulated clock at the end.
        last_touch: Last sample with the contact.
        clock: (simulated, wall) time of every sample.
        touching: (simulated time, contact) of every sample.
        writes: (simulated, wall, rPR, rSP, rFR) of every request written (code 23).
    """

    end: str
    sim_time: float
    last_touch: float
    clock: list[tuple[float, float]]
    touching: list[tuple[float, bool]]
    writes: list[tuple[float, float, int, int, int]]

    def sim_at(self, wall: float) -> float:
        """Return the simulated time of the last sample computed at or before ``wall``."""
        i = bisect.bisect_right([w for _, w in self.clock], wall)
        return self.clock[i - 1][0] if i else self.clock[0][0] if self.clock else 0.0

    def max_lag(self, rate: float) -> float:
        """Largest delay of a sample behind the pace of ``rate`` (simulated s), >= 0."""
        if not self.clock:
            return math.nan
        t0, w0 = self.clock[0]
        return max(0.0, max((w - w0) * rate - (t - t0) for t, w in self.clock))

    def touched_at(self, t: float) -> bool:
        """Whether the object touched the pad at the last sample at or before ``t``."""
        before = [touching for ts, touching in self.touching if ts <= t + 1e-9]
        return bool(before and before[-1])


def serve_device(conn: Connection, case: GripperCase, force: int, port: int, rate: float,
                 seconds: float) -> None:
    """Run the gripper's process: the Modbus device, MuJoCo and the simulator's topics.

    Sends ``('ready', port)``; answers ``('subscribed',)`` (whether the monitor reads the
    joint states), ``('run',)`` (the run, a :class:`DeviceRun`) and ``('stop',)``.
    """
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('robotiq_loop_sim', context=context)
    device = RobotiqDevice(_servo(case, force), port, paused=True, rate=rate)
    try:
        sampler = _Sampler(_sim_publishers(node), node)
        device._on_step = sampler  # the device's thread publishes the simulator's topics
        device.start()
        conn.send(('ready', device.port))
        while (request := conn.recv()) != ('stop',):
            if request == ('subscribed',):
                conn.send(min(p.get_subscription_count() for p in (
                    sampler.pubs[0], *sampler.pubs[1].values())) > 0)
            elif request == ('run',):
                conn.send(_device_run(device, sampler, seconds))
    finally:
        device.close()
        node.destroy_node()
        context.try_shutdown()
    conn.send('stopped')


def _sim_publishers(node: Any) -> tuple[Any, Any]:
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    return (node.create_publisher(JointState, 'joint_states', 10),
            {w: node.create_publisher(PointStamped, f'{FINGER}/contact/{w}', 10)
             for w in ('proximal', 'distal')})


def _device_run(device: RobotiqDevice, sampler: _Sampler, seconds: float) -> DeviceRun:
    start_writes = len(device.writes)
    device.resume()
    _wait_end(device, sampler, seconds, start_writes)
    device.pause()
    writes = [(w.sim_time, w.wall_time, w.command.position, w.command.speed, w.command.force)
              for w in device.writes[start_writes:] if w.function_code == 23]
    return DeviceRun(sampler.end, device.sim_time, sampler.last_touch, list(sampler.clock),
                     list(sampler.touching), writes)


def run_loop(case: GripperCase, policy: str, port: int, lock_dir: str,
             seconds: float = 2.0, rate: float = 1.0) -> LoopResult:
    """Run one case with one policy through Modbus and DDS (module docstring).

    The caller confines DDS to loopback (the processes inherit it) and picks a free
    ``port``; ``lock_dir`` holds the bridge's lock file. ``rate``: simulated s per wall s of
    the gripper (1: real time; 0.2 makes every latency of the nodes and the link count a
    fifth in simulated time).
    """
    from grasp_state_monitor.robotiq.settings import config_from_overrides

    if policy not in ('open', 'guard', 'naive'):
        raise ValueError(f'policy: one of open, guard, naive (got {policy!r})')
    force = config_from_overrides({}).force.count(case.start.torque)
    children: dict[str, ChildProcess] = {}
    try:
        children['device'] = ChildProcess(serve_device, case, force, port, rate, seconds)
        children['monitor'] = ChildProcess(serve_monitor, case)
        if policy != 'naive':
            children['guard'] = ChildProcess(serve_guard, case, policy == 'guard')
        return _run_with_bridge(case, policy, children, rate, lock_dir)
    finally:
        for child in reversed(children.values()):
            child.close()


def _run_with_bridge(case: GripperCase, policy: str, children: dict[str, ChildProcess],
                     rate: float, lock_dir: str) -> LoopResult:
    """Run the bridge and the harness's probes in this process, the run, the teardown."""
    from grasp_state_monitor.ros.robotiq import GraspStateRobotiqNode
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    device = children['device']
    nodes = {k: v for k, v in children.items() if k != 'device'}
    # Single-threaded: a callback runs inside spin_once, so none is left running when the
    # spinning stops (a thread pool's was, and met its node destroyed).
    spinner = Spinner(SingleThreadedExecutor)
    bridge: Any = None
    try:
        harness = rclpy.create_node('robotiq_loop', context=spinner.context)
        spinner.add(harness)
        bridge = _quiet(GraspStateRobotiqNode(
            context=spinner.context, parameter_overrides=_params(
                {'tcp_port': device.ready[1], 'lock_dir': lock_dir, **CURRENT_MAP})))
        spinner.add(bridge)
        watcher = _Watcher(harness, policy == 'naive', case.start.torque)
        spinner.start()
        _wait_ready(harness, bridge, device, nodes)
        watcher.running = True
        run = device.ask('run', timeout=READY_TIMEOUT_S + 10.0 / rate)
        return _finish(LoopResult(case.name, policy, rate), run, watcher, bridge)
    finally:
        if bridge is not None:
            bridge.stop()  # the bridge's link, before the device goes away
        spinner.close()


def _wait_ready(harness: Any, bridge: Any, device: ChildProcess,
                nodes: dict[str, ChildProcess]) -> None:
    """Wait until the bridge is connected and DDS matched every reader of the loop.

    The pieces run in four processes; a reader not yet matched with its writer loses the
    first samples of a run (a run of 0.06 s is over before a late match), and the ROS
    graph names an endpoint before it is matched.
    """
    deadline = time.monotonic() + READY_TIMEOUT_S
    while not (bridge.health.connected and device.ask('subscribed')
               and _matched(harness, bridge, nodes)):
        if time.monotonic() > deadline:
            raise RuntimeError(f'the loop did not come up within {READY_TIMEOUT_S:g} s')
        time.sleep(0.01)
    time.sleep(0.1)  # the matches seen from the readers' side are seen from the writers'


def _matched(harness: Any, bridge: Any, nodes: dict[str, ChildProcess]) -> bool:
    """Whether every reader of the loop has its writers (module docstring: the topics)."""
    monitor, guard = f'/{parameters.NODE_NAME}/{FINGER}', f'/{guard_policy.NODE_NAME}/{FINGER}'
    wanted = {'monitor': {'/joint_states': 2, f'/{FINGER}/contact/distal': 1},
              'guard': {f'{monitor}/advice': 1, f'{monitor}/outcome': 1},
              'here': {f'{monitor}/outcome': 1, '/diagnostics': 2,
                       f'/{FINGER}/effort_controller/commands': 1}}
    if 'guard' in nodes:
        wanted['here'][f'{guard}/regrasp'] = 1
    counts = {name: child.ask('matched') for name, child in nodes.items()}
    counts['here'] = matched_publishers([harness, bridge])
    return all(counts.get(name, {}).get(topic, 0) >= n
               for name, topics in wanted.items() if name in counts
               for topic, n in topics.items())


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


def _finish(result: LoopResult, run: DeviceRun, watcher: _Watcher, bridge: Any
            ) -> LoopResult:
    result.writes = [(round(t, 4), p, s, f) for t, _, p, s, f in run.writes]
    result.max_lag_s = run.max_lag(result.rate)
    if len(run.clock) > 1:
        (t0, w0), (t1, w1) = run.clock[0], run.clock[-1]
        result.realtime_factor = (t1 - t0) / max(w1 - w0, 1e-9) / result.rate
    received = [t for t, _ in bridge.commands] + [t for t, _ in bridge.regrasps]
    walls = {**watcher.walls, 'bridge': min(received, default=math.nan),
             'write': run.writes[0][1] if run.writes else math.nan}
    start = run.clock[0][1] if run.clock else math.nan
    result.hops = {k: w - start for k, w in walls.items() if math.isfinite(w)}
    warned = watcher.walls.get('warning')
    if warned is not None:
        result.first_warning = run.sim_at(warned)
        result.to_bridge_wall_s = walls['bridge'] - warned if received else None
    if run.writes:
        result.first_write = run.writes[0][0]
        if warned is not None:
            result.first_write_wall_s = run.writes[0][1] - warned
    if run.end == 'opened':
        opening = next(w for w in run.writes if w[2] < 255)
        result.outcome = 'released intact' if run.touched_at(opening[0]) else 'lost'
    elif run.end:
        result.outcome = run.end
    elif run.touched_at(run.sim_time):
        result.outcome = 'held'  # in contact, still creeping at the end (friction)
    if result.outcome == 'lost':
        result.time_lost = run.last_touch
    return result


def format_loop_table(results: list[LoopResult]) -> str:
    """Return the results as a table: outcome, reaction, hops and register trace per run.

    ``lag`` is :attr:`LoopResult.max_lag_s` (ms simulated; a run over :data:`LAG_LIMIT_S`
    says ``INVALID``); ``hops`` the wall ms from the first sample to each of :data:`HOPS`
    (warning, losing outcome, guard, bridge, write).
    """
    lines = [f"{'case':<22} {'policy':<6} {'rate':>4} {'outcome':<22} {'warn (s)':>8} "
             f"{'write (s)':>9} {'react (ms)':>10} {'wall (ms)':>9} {'bridge (ms)':>11} "
             f"{'lag (ms)':>13} {'hops w/o/g/b/w (wall ms)':<25} "
             'register writes (t s: rPR rSP rFR)']
    for r in results:
        lost = f' {r.time_lost:.3f}' if r.time_lost is not None else ''
        lag = f'{r.max_lag_s * 1e3:.1f}' + ('' if r.valid else ' INVALID')
        hops = '/'.join(f'{r.hops[h] * 1e3:.0f}' if h in r.hops else '-' for h in HOPS)
        trace = ', '.join(f'{t:.3f}: {p} {s} {f} ({force_limit(f):.3g} N m)'
                          for t, p, s, f in r.writes[:6])
        more = f' ... ({len(r.writes)} writes)' if len(r.writes) > 6 else ''
        lines.append(f'{r.case:<22} {r.policy:<6} {r.rate:>4g} {r.outcome + lost:<22} '
                     f'{_opt(r.first_warning, 1.0, ".3f"):>8} '
                     f'{_opt(r.first_write, 1.0, ".3f"):>9} '
                     f'{_opt(r.reaction_s, 1e3, ".0f"):>10} '
                     f'{_opt(r.first_write_wall_s, 1e3, ".0f"):>9} '
                     f'{_opt(r.to_bridge_wall_s, 1e3, ".0f"):>11} {lag:>13} {hops:<25} '
                     f'{trace or "none"}{more}')
    return '\n'.join(lines)


def _opt(value: float | None, scale: float, spec: str) -> str:
    return '-' if value is None else format(value * scale, spec)


def format_loop_summary(results: list[LoopResult]) -> str:
    """Return the outcomes of each rate, case and policy, counted over the valid runs.

    >>> r = LoopResult('2f85_x', 'guard', outcome='released intact', max_lag_s=0.0)
    >>> print(format_loop_summary([r, LoopResult('2f85_x', 'guard', outcome='lost')]))
    rate 1 2f85_x guard: released intact 1 of 1 valid (1 invalid)
    """
    groups: dict[tuple[float, str, str], list[LoopResult]] = {}
    for r in results:
        groups.setdefault((r.rate, r.case, r.policy), []).append(r)
    lines = []
    for (rate, case, policy), runs in groups.items():
        valid = [r for r in runs if r.valid]
        counts: dict[str, int] = {}
        for r in valid:
            counts[r.outcome] = counts.get(r.outcome, 0) + 1
        text = ', '.join(f'{k} {n} of {len(valid)}' for k, n in counts.items()) or 'none'
        invalid = len(runs) - len(valid)
        lines.append(f'rate {rate:g} {case} {policy}: {text} valid'
                     + (f' ({invalid} invalid)' if invalid else ''))
    return '\n'.join(lines)
