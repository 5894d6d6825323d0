"""``grasp-state-demo --closed-loop``: one predicted ejection twice, without and with the guard.

The monitor node and the guard node run in this process, over DDS that the caller has
confined to loopback, within one :class:`~grasp_state_monitor.ros.run.RosRun`. MuJoCo
simulates the case (:mod:`grasp_state_monitor.demo.closed_loop`, by default
``spring_0.93_0.20``: Table 1 set 2 at l1 = 0.05 m with a distal spring, Ta = 0.02 N m) in
real time (or slowed down by ``rate``) and at each 200 Hz sample publishes ``/clock``, the
joint states (the actuator's effort is the live Ta) and the contacts to the monitor; the
monitor's outcome and recommendation go to the guard, whose effort command
(``finger/effort_controller/commands``) the simulator applies from the next sample on. So
the loop is closed over DDS, with its latencies. Both nodes run on the simulated clock
(``use_sim_time``): the guard's rate limit is per simulated second at every ``rate``. Each
sample waits until the monitor has reported it and the guard has decided after it (at most
``LOOP_TIMEOUT_S``), so a machine that falls behind slows the simulation down rather than
letting MuJoCo run ahead of the loop; without load the waits take about a millisecond.

Run 1 has the guard disabled (it logs what it would do, publishes nothing): the object is
lost. Run 2 enables it (``enabled: true``, from the hand's Ta): it lowers Ta at its rate
limit and the object is held. For a case without a spring the guard's open-and-regrasp
(``~/finger/regrasp``) makes the simulator open the finger and grasp again from the case's
regrasp start, which is simulated without DDS. The terminal shows the monitor's changes and
the guard's decisions (simulated time in s), then a summary; ``DIR/closed_loop.png`` plots
the contact location k2/l2 and the torque of both runs. Between the runs the object is taken
away (a sample without contacts ``GONE_AFTER_S`` after the last), and run 2 starts once the
monitor has reported NO_CONTACT and the guard has received it; enabling the guard then starts
its commands from the hand's torque.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import math
from pathlib import Path
import sys
import threading
import time
from typing import Any

from grasp_state_monitor.demo.closed_loop import Case, ROD_RADIUS
from grasp_state_monitor.demo.console import Console, print_line
from grasp_state_monitor.demo.scenario import DemoError, PROG
from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.ros.run import RosRun
from grasp_state_monitor.sim.simulate import Command
from grasp_state_monitor.supervision import guard_policy, parameters
from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS as KEYS
from grasp_state_monitor.supervision.report import NO_CONTACT

__all__ = ['COMMAND_TOPIC', 'DEFAULT_CASE', 'LoopRun', 'closed_loop_parameters',
           'run_closed_loop']

#: The case the demo shows.
DEFAULT_CASE = 'spring_0.93_0.20'
#: The guard's effort command topic, which the simulator follows.
COMMAND_TOPIC = 'finger/effort_controller/commands'
#: Decisions per second of the guard (Hz).
CONTROL_RATE_HZ = 100.0
#: Bag-like start of the stamps (s): the node clock never reads 0 during a run.
STAMP_START_S = 100.0
JOINTS = ('finger_joint_1', 'finger_joint_2', 'finger_actuator')
#: Wall-clock s that a sample waits at most for the monitor and the guard to catch up.
LOOP_TIMEOUT_S = 2.0
#: Wall-clock s to wait at most for discovery, and for NO_CONTACT between the runs.
SETTLE_TIMEOUT_S = 10.0
#: Polling period of those waits (wall-clock s).
WAIT_STEP_S = 0.0005
#: Simulated s after a run's last sample at which the object is taken away.
GONE_AFTER_S = 0.1


class _InterruptedError(GraspStateError):
    """A signal shut the run's context down while MuJoCo was running."""


def closed_loop_parameters(case: Case) -> dict[str, Any]:
    """Return the parameter file of both nodes for ``case`` (monitor and guard).

    The monitor's finger is the case's, its object a circle of the simulator's rod radius,
    the actuator joint's effort the live Ta. The guard follows it with the case's limits and
    starts disabled. Both nodes run on the simulated clock (``use_sim_time``), so the guard's
    rate limit is per simulated s at every simulation rate.
    """
    limits = case.limits
    monitor = {
        'use_sim_time': True, 'fingers': ['finger'],
        'plane': {'k2_steps': 100, 'theta2_steps': 100},
        'image_rate': 0.0,
        'finger': {'model': case.scenario().model,
                   'contact': {'shape': 'circle', 'radius': ROD_RADIUS},
                   'joints': {'actuator': JOINTS[2]}},
    }
    guard = {
        'use_sim_time': True, 'fingers': ['finger'], 'enabled': False,
        'control_rate': CONTROL_RATE_HZ,
        'monitor': f'/{parameters.NODE_NAME}', 'monitor_timeout': 0.0,
        'finger': {'command_topic': COMMAND_TOPIC, 'torque_min': limits.torque_min,
                   'torque_max': limits.torque_max,
                   'rate_limit': limits.rate_limit,
                   'initial_torque': case.initial_state().command,
                   'open_torque': limits.open_torque},
    }
    return {parameters.NODE_NAME: {'ros__parameters': monitor},
            guard_policy.NODE_NAME: {'ros__parameters': guard}}


@dataclass
class LoopRun:
    """What one run did (times in s of simulated time since its start).

    Attributes:
        title: 'without the guard' or 'with the guard'.
        t, k2, effort: The samples: time, k2/l2 (NaN without distal contact), Ta (N m).
        outcome: MuJoCo's outcome; time_lost: when the object was lost, or None.
        first_warning: The monitor's first WARN or ERROR; first_command: the first effort
            command (or regrasp) the simulator received, or None.
        decisions: How many decisions of the guard were shown.
        lagged: For each sample after which the monitor or the guard had not caught up
            within ``LOOP_TIMEOUT_S`` (the simulation paused meanwhile), which of the two.
        regrasp_time, released_time: When the guard's regrasp reached the simulator and when
            the opening finger released the object (the second grasp is simulated without
            DDS), or None.
    """

    title: str
    t: list[float] = field(default_factory=list)
    k2: list[float] = field(default_factory=list)
    effort: list[float] = field(default_factory=list)
    outcome: str | None = None
    time_lost: float | None = None
    first_warning: float | None = None
    first_command: float | None = None
    decisions: int = 0
    lagged: list[str] = field(default_factory=list)
    regrasp_time: float | None = None
    released_time: float | None = None


class _Wiring:
    """The demo's publishers and subscriptions, made once (never destroyed while spinning).

    The simulator publishes ``/clock``, the joint states and the contacts; the guard's effort
    commands and regrasps go to the run in progress (:attr:`loop`).
    """

    def __init__(self, driver: Any) -> None:
        from geometry_msgs.msg import PointStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, String

        self._types = (Clock, JointState, PointStamped)
        self.pubs = (driver.create_publisher(Clock, '/clock', 10),
                     driver.create_publisher(JointState, 'joint_states', 10),
                     driver.create_publisher(PointStamped, 'finger/contact/proximal', 10),
                     driver.create_publisher(PointStamped, 'finger/contact/distal', 10))
        self.subs = (
            driver.create_subscription(Float64MultiArray, COMMAND_TOPIC, self._on_command, 10),
            driver.create_subscription(String, f'/{guard_policy.NODE_NAME}/finger/regrasp',
                                       self._on_regrasp, 10))
        self.loop: _Loop | None = None

    def matched(self) -> bool:
        """Tell whether every publisher has a subscriber and every subscription a publisher."""
        return (all(pub.get_subscription_count() > 0 for pub in self.pubs)
                and all(sub.get_publisher_count() > 0 for sub in self.subs))

    def _on_command(self, msg: Any) -> None:
        if self.loop is not None:
            self.loop.on_command(msg)

    def _on_regrasp(self, msg: Any) -> None:
        if self.loop is not None:
            self.loop.on_regrasp(msg)

    def publish(self, stamp_s: float, sample: Mapping[str, float]) -> None:
        """Publish ``/clock``, the contacts and the joint states of ``sample`` at ``stamp_s``."""
        clock_t, joint_t, point_t = self._types
        sec = int(stamp_s)
        nsec = round((stamp_s - sec) * 1e9)
        clock = clock_t()
        clock.clock.sec, clock.clock.nanosec = sec, nsec
        self.pubs[0].publish(clock)
        for pub, which in ((self.pubs[2], 'k1'), (self.pubs[3], 'k2')):
            point = point_t()
            point.header.stamp = clock.clock
            point.header.frame_id = f"finger_{'proximal' if which == 'k1' else 'distal'}_link"
            point.point.x = float(sample[which])
            pub.publish(point)
        state = joint_t(name=list(JOINTS),
                        position=[sample['theta1'], sample['theta2'], 0.0],
                        velocity=[sample['omega1'], sample['omega2'], 0.0],
                        effort=[0.0, 0.0, sample['effort']])
        state.header.stamp = clock.clock
        self.pubs[1].publish(state)


@dataclass(frozen=True)
class _Nodes:
    """The nodes of the demo, the spinning thread and the wiring of the simulator."""

    monitor: Any
    guard: Any
    wiring: _Wiring
    spin: threading.Thread

    def behind(self, stamp_s: float) -> str:
        """Name the node that has not caught up with ``stamp_s`` ('' when both have).

        The monitor has caught up once it reported ``stamp_s``; the guard, once it ticked
        within one control period of it.
        """
        report = self.monitor.latest_report('finger')
        if report is None or report.stamp_s < stamp_s - 1e-9:
            return 'monitor'
        if self.guard.last_tick_s < stamp_s - 1.0 / CONTROL_RATE_HZ - 1e-9:
            return 'guard'
        return ''

    def wait(self, ready: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (wall clock) until ``ready()``; False on timeout.

        Raises:
            _InterruptedError: a signal shut the context down meanwhile.
            DemoError: the thread that spins the nodes has stopped otherwise.
        """
        deadline = time.monotonic() + timeout_s
        while not ready():
            if not self.monitor.context.ok():
                raise _InterruptedError('interrupted')
            if not self.spin.is_alive():
                raise DemoError('the nodes stopped spinning (see the error above)')
            if time.monotonic() >= deadline:
                return False
            time.sleep(WAIT_STEP_S)
        return True


class _Loop:
    """The simulator's controller: publish each sample over DDS, apply the guard's command.

    Each sample waits until the monitor and the guard have caught up with it (at most
    ``LOOP_TIMEOUT_S``), then keeps pace with the wall clock at ``rate``: a loaded machine
    slows the run down instead of letting MuJoCo run ahead of the loop.
    """

    def __init__(self, ros: RosRun, nodes: _Nodes, run: LoopRun, offset: float,
                 rate: float, l2: float) -> None:
        self.ros, self.nodes, self.run, self.offset, self.rate, self.l2 = (
            ros, nodes, run, offset, rate, l2)
        self.command: float | None = None
        self.regrasp = False
        self.t = 0.0
        self.last: dict[str, float] = {}
        self._lock = threading.Lock()
        self._shown: tuple[Any, ...] = ()
        self._wall0: float | None = None

    def on_command(self, msg: Any) -> None:
        """Keep the guard's latest effort command (N m)."""
        with self._lock:
            self.command = float(msg.data[0])
            if self.run.first_command is None:
                self.run.first_command = self.t

    def on_regrasp(self, msg: Any) -> None:
        """Note the guard's open-and-regrasp: the simulator opens the finger next."""
        with self._lock:
            self.regrasp = True
            if self.run.first_command is None:
                self.run.first_command = self.t

    def __call__(self, t: float, sample: Mapping[str, float]) -> float | Command | None:
        """Publish the sample at stamp offset + t, keep pace, return the latest command."""
        if not self.ros.context.ok():
            raise _InterruptedError('interrupted')
        self.t = t
        self.last = dict(sample)
        self.nodes.wiring.publish(self.offset + t, sample)
        run = self.run
        run.t.append(t)
        run.k2.append(sample['k2'] / self.l2)
        run.effort.append(sample['effort'])
        stamp = self.offset + t
        if (not self.nodes.wait(lambda: not self.nodes.behind(stamp), LOOP_TIMEOUT_S)
                and (late := self.nodes.behind(stamp))):
            run.lagged.append(late)
        self._show_decision(t)
        self._keep_pace(t)
        with self._lock:
            return Command(regrasp=True) if self.regrasp else self.command

    def _keep_pace(self, t: float) -> None:
        """Sleep until ``t / rate`` wall-clock s after the start; behind, go on from now."""
        now = time.monotonic()
        if self._wall0 is None:
            self._wall0 = now - t / self.rate
        delay = self._wall0 + t / self.rate - now
        if delay > 0.0:
            time.sleep(delay)
        else:
            self._wall0 -= delay

    def take_away(self, console: Console) -> bool:
        """Take the object away: the last joint sample, GONE_AFTER_S later, without contacts.

        Returns True once the monitor reported NO_CONTACT and both the guard and ``console``
        received it, so that the next run starts from there, not from this run's advice.
        """
        if not self.last:
            return True
        self.nodes.wiring.publish(self.offset + self.t + GONE_AFTER_S,
                                  {**self.last, 'k1': math.nan, 'k2': math.nan})
        monitor, guard = self.nodes.monitor, self.nodes.guard

        def gone() -> bool:
            report = monitor.latest_report('finger')
            return (report is not None and report.outcome == NO_CONTACT
                    and guard.monitor_outcome('finger') == NO_CONTACT
                    and console.outcome == NO_CONTACT)

        return self.nodes.wait(gone, SETTLE_TIMEOUT_S)

    def _show_decision(self, t: float) -> None:
        """Print the guard's decision when its action, target or outcome changed."""
        guard = self.nodes.guard
        decision = guard.decision('finger')
        if decision is None or decision.action is guard_policy.Action.WAIT:
            return
        key = (decision.action, f'{decision.target:.3g}', decision.reason.partition(':')[0])
        if key == self._shown:
            return
        self._shown = key
        self.run.decisions += 1
        if guard.config.enabled:
            print_line(f'[{t:7.3f} s] guard    {decision.action.value:<7} {decision.reason}')
        else:
            print_line(f'[{t:7.3f} s] guard    off     would {decision.action.value}: '
                       f'{decision.reason}')


def _run_once(ros: RosRun, nodes: _Nodes, case: Case, run: LoopRun, offset: float,
              rate: float, console: Console, last: bool) -> float:
    """Simulate the case once in closed loop over DDS; return its simulated duration (s).

    ``console`` prints the monitor's changes of this run (a new one for each run); unless
    ``last``, the object is then taken away (the monitor sees no contact).

    Raises:
        DemoError: the monitor did not report NO_CONTACT after the object was taken away.
    """
    from grasp_state_monitor.sim import simulate

    scenario = case.scenario()
    loop = _Loop(ros, nodes, run, offset, rate, float(scenario.model['l2']))
    nodes.wiring.loop = loop
    try:
        result = simulate(scenario, controller=loop)
        if not last and not loop.take_away(console):
            raise DemoError(f'the monitor did not report {NO_CONTACT} within '
                            f'{SETTLE_TIMEOUT_S:g} s of the object being taken away')
    finally:
        nodes.wiring.loop = None
    truth = result.truth
    run.outcome, run.time_lost = truth.outcome, truth.time_lost
    run.regrasp_time, run.released_time = truth.regrasp_time, truth.released_time
    warnings = [c.t for c in console.changes if c.level in ('WARN', 'ERROR') and c.t is not None]
    run.first_warning = min(warnings) if warnings else None
    return result.sim_time


def _print_result(run: LoopRun) -> None:
    if run.lagged:
        waits = ', '.join(f'{n} for the {who}' for who, n in Counter(run.lagged).items())
        print_line(f'  note: of {len(run.t)} samples, {len(run.lagged)} waited the full '
                   f'{LOOP_TIMEOUT_S:g} s (wall clock; the simulation paused): {waits}')
    if run.regrasp_time is not None:
        released = ('not released' if run.released_time is None
                    else f'released at t = {run.released_time:.3f} s')
        print_line(f'  MuJoCo: open and regrasp at t = {run.regrasp_time:.3f} s, the object '
                   f'{released}; the second grasp, from deeper in the hand:')
    if run.time_lost is not None:
        print_line(f'  MuJoCo: {run.outcome}: the object is lost at t = {run.time_lost:.3f} s')
    else:
        print_line(f'  MuJoCo: {run.outcome}: the object is held (Ta = {run.effort[-1]:.4g} N m)')


def _summary(runs: list[LoopRun]) -> None:
    print_line('summary:')
    for run in runs:
        kept = (f'lost at t = {run.time_lost:.3f} s' if run.time_lost is not None
                else 'regrasped, held' if run.regrasp_time is not None
                else f'held, Ta {run.effort[0]:.4g} -> {run.effort[-1]:.4g} N m')
        warn = '-' if run.first_warning is None else f'{run.first_warning:.3f} s'
        action = ('-' if run.first_command is None or run.first_warning is None
                  else f'{(run.first_command - run.first_warning) * 1e3:.0f} ms after it')
        print_line(f'  {run.title + ":":<19} {run.outcome} ({kept}); first warning {warn}, '
                   f'first command {action}')


def _figure(runs: list[LoopRun], path: Path, case: Case) -> None:
    """Plot k2/l2 and Ta against time for both runs."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 5.0))
    for run, color in zip(runs, ('tab:red', 'tab:green'), strict=True):
        label = f'{run.title}: {"lost" if run.time_lost is not None else "held"}'
        ax1.plot(run.t, run.k2, color=color, label=label)
        ax2.plot(run.t, run.effort, color=color, label=label)
        if run.time_lost is not None:
            ax1.axvline(run.time_lost, color=color, linestyle=':')
    ax1.axhline(1.0, color='0.4', linewidth=0.8)
    ax1.text(0.0, 0.999, 'fingertip', va='top', fontsize=8, color='0.3')
    ax1.set_ylabel('contact k2 / l2')
    ax1.set_title(f'{case.name}: closed loop over DDS (MuJoCo, monitor, guard)', fontsize=10)
    ax1.legend(loc='lower right', fontsize=8)
    ax2.set_ylabel('actuator torque Ta (N m)')
    ax2.set_xlabel('simulated time (s)')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write_parameters(case: Case, out: Path) -> Path:
    import yaml

    path = out / 'closed_loop.yaml'
    try:
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(f'# Parameters of grasp-state-demo --closed-loop ({case.name}).\n'
                        + yaml.safe_dump(closed_loop_parameters(case), sort_keys=False),
                        encoding='utf-8')
    except OSError as exc:
        raise DemoError(f'{path}: {exc}') from exc
    return path


def _start_nodes(ros: RosRun, consoles: list[Console]) -> _Nodes:
    """Start the monitor, the guard and the demo's driver node; spin them in a thread.

    Raises:
        DemoError: the nodes did not discover each other within ``SETTLE_TIMEOUT_S``.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from grasp_state_monitor.ros.guard import GraspStateGuardNode
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity

    driver = ros.add(rclpy.create_node('grasp_state_demo', context=ros.context))
    monitor = ros.add(GraspStateMonitorNode(context=ros.context))
    monitor.get_logger().set_level(LoggingSeverity.WARN)
    guard = ros.add(GraspStateGuardNode(context=ros.context))
    guard.get_logger().set_level(LoggingSeverity.ERROR)  # the demo prints the decisions
    driver.create_subscription(DiagnosticArray, '/diagnostics',
                               lambda msg: consoles[-1].on_diagnostics(msg), 50)
    wiring = _Wiring(driver)
    executor = SingleThreadedExecutor(context=ros.context)
    for node in (monitor, guard, driver):
        executor.add_node(node)
    nodes = _Nodes(monitor, guard, wiring, ros.spin_in_thread(executor, 'demo_spin'))
    if not nodes.wait(wiring.matched, SETTLE_TIMEOUT_S):
        raise DemoError(f'the nodes did not discover each other on loopback within '
                        f'{SETTLE_TIMEOUT_S:g} s')
    return nodes


def _enable(guard: Any) -> None:
    from rclpy.parameter import Parameter

    result = guard.set_parameters([Parameter('enabled', value=True)])[0]
    if not result.successful:
        raise DemoError(f'the guard refused enabled = true: {result.reason}')


def _clock(offsets: list[float]) -> Callable[[dict[str, str]], float | None]:
    """Return the simulated time of a status (its stamp less the current run's offset)."""
    def at(values: dict[str, str]) -> float | None:
        try:
            t = float(values.get(KEYS['stamp_s'], 'nan')) - offsets[-1]
        except ValueError:
            return None
        return t if math.isfinite(t) and t >= -1e-9 else None

    return at


def run_closed_loop(case: Case, rate: float, out: Path, domain_id: int) -> int:
    """Run the case twice over DDS, without and with the guard; print and plot both.

    Args:
        case: The closed-loop case.
        rate: Simulated seconds per wall-clock second (1: real time).
        out: Output directory (``closed_loop.yaml``, ``closed_loop.png``).
        domain_id: The ROS_DOMAIN_ID the caller confined DDS to (printed).

    Returns:
        The exit status: 0, 1 if the guard did not hold what the open loop lost, or the
        run's status when a signal stopped it.

    Raises:
        DemoError: a file cannot be written.
    """
    config = _write_parameters(case, out)
    limits = case.limits
    start = case.scenario().start
    print_line(f'{PROG} --closed-loop: case {case.name}: Table 1 set 2 at l1 = 0.05 m, '
               f'{case.kind} finger, Ta = {case.initial_state().command:g} N m in '
               f'[{limits.torque_min:g}, {limits.torque_max:g}] N m at '
               f'{limits.rate_limit:g} N m/s; '
               f'distal-only start k2/l2 = {case.start[0]:g}, theta2 = {start.theta2:g} rad')
    print_line(f'  nodes: {parameters.NODE_NAME} and {guard_policy.NODE_NAME} in this process '
               f'({config}), both on the simulated clock; MuJoCo at 200 Hz, rate {rate:g}; DDS on '
               f'127.0.0.1 domain {domain_id}')
    offsets = [STAMP_START_S]
    consoles = [Console('finger', out, _clock(offsets), live_period_s=math.inf)]
    runs = [LoopRun('without the guard'), LoopRun('with the guard')]
    with RosRun(PROG, config) as ros:
        try:
            nodes = _start_nodes(ros, consoles)
            for i, run in enumerate(runs):
                print_line(f'run {i + 1} of 2: {run.title} (guard enabled: {i == 1})')
                if i == 1:
                    _enable(nodes.guard)
                    consoles.append(Console('finger', out, _clock(offsets),
                                            live_period_s=math.inf))
                duration = _run_once(ros, nodes, case, run, offsets[-1], rate, consoles[-1],
                                     i == len(runs) - 1)
                _print_result(run)
                offsets.append(offsets[-1] + duration + 1.0)
        except _InterruptedError:
            ros.stopped()
            return ros.exit_status
        ros.completed = True
    if not ros.completed:
        return ros.exit_status
    _summary(runs)
    png = out / 'closed_loop.png'
    _figure(runs, png, case)
    print_line(f'figure: {png}')
    if runs[0].time_lost is None or runs[1].time_lost is not None:
        print(f'{PROG}: the guard did not hold what the open loop lost', file=sys.stderr)
        return 1
    return 0
