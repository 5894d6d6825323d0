"""The demo's runs: the live node on a MuJoCo scenario's bag, or on the scripted finger.

Both run the grasp-state monitor node in this process, over DDS that the caller has confined
to loopback (:func:`~grasp_state_monitor.ros.loopback.confine_dds_to_loopback`), within one
:class:`~grasp_state_monitor.ros.run.RosRun` (signals, cleanup and exit status), and print
the node's changes with a :class:`~grasp_state_monitor.demo.console.Console`.

* :func:`run_scenario`: plays a catalogue scenario's bag into the node with
  :class:`~grasp_state_monitor.ros.player.BagPlayer` and ``/clock`` (bag time, ``use_sim_time``)
  and prints the verdict against MuJoCo's ground truth;
* :func:`run_scripted`: a second node publishes the
  :class:`~grasp_state_monitor.demo.scripted.FingerScript` at :data:`STREAM_RATE_HZ`
  (wall-clock time).

rclpy and the message packages are imported when a run starts.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
import sys
import time
from typing import Any

from grasp_state_monitor.demo.console import (
    Console,
    format_stamp,
    print_line,
    print_png,
    print_verdict,
)
from grasp_state_monitor.demo.scenario import PROG, SIM_RATE_HZ, write_scenario_files
from grasp_state_monitor.demo.scripted import FingerScript
from grasp_state_monitor.ros.run import RosRun
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS as KEYS
from grasp_state_monitor.supervision.supervisor import (
    build_model,
    FingerSettings,
    PlaneSettings,
)

__all__ = ['IMAGE_RATE_HZ', 'STREAM_RATE_HZ', 'run_scenario', 'run_scripted', 'start_playback',
           'wait_for_matches']

#: Plane images per second asked of the node (Hz).
IMAGE_RATE_HZ = 5.0
#: Publication rate of the scripted finger (Hz).
STREAM_RATE_HZ = 50.0


def _read_config(config: Path) -> tuple[Any, FingerSettings]:
    """Return the node configuration of a parameter file and its first finger.

    Raises:
        ParameterError: the file breaks a parameter rule (the node would refuse it).
    """
    node_config = parameters.config_from_files([config])
    return node_config, node_config.monitor.fingers[0]


# -- the scripted finger ------------------------------------------------------------------------


def _scripted_stream(driver: Any, node_config: Any, settings: FingerSettings,
                     script: FingerScript, elapsed: Callable[[], float]) -> Callable[[], None]:
    """Return the timer callback that publishes the script's sample at ``elapsed()`` s."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    joints = driver.create_publisher(JointState, node_config.joint_states_topic, 10)
    contacts = {w: driver.create_publisher(PointStamped, settings.topic(w), 10)
                for w in ('proximal', 'distal')}
    phase = {'index': -1}

    def on_stream() -> None:
        t = elapsed()
        index = max(i for i, (t0, _) in enumerate(script.phases) if t >= t0)
        if index != phase['index']:
            phase['index'] = index
            print_line(f'{format_stamp(t)} script   {script.phases[index][1]}')
        s = script.sample(t)
        stamp = driver.get_clock().now().to_msg()
        for which, x in (('proximal', s.x1), ('distal', s.x2)):
            point = PointStamped()
            point.header.stamp = stamp
            point.header.frame_id = settings.frame(which)
            point.point.x = float(x)
            contacts[which].publish(point)
        state = JointState(name=[settings.proximal_joint, settings.distal_joint],
                           position=[s.theta1, s.theta2], velocity=[s.theta1_rate, 0.0])
        state.header.stamp = stamp
        joints.publish(state)

    return on_stream


def run_scripted(config: Path, duration_s: float, out: Path, domain_id: int) -> int:
    """Run the node on the scripted finger of a parameter file's first finger.

    Args:
        config: The node's parameter file.
        duration_s: Length of the script (s, wall-clock).
        out: Directory of the plane images.
        domain_id: The ROS_DOMAIN_ID the caller confined DDS to (printed).

    Returns:
        The exit status: 0, or the run's status when a signal stopped it.

    Raises:
        ParameterError: the parameter file breaks a parameter rule.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Image

    node_config, settings = _read_config(config)
    model = build_model(settings, PlaneSettings(80, 80, node_config.monitor.plane.cache_dir))
    script = FingerScript(model, duration_s)
    name = settings.name
    out.mkdir(parents=True, exist_ok=True)
    start = [time.monotonic()]

    def elapsed() -> float:
        return time.monotonic() - start[0]

    console = Console(name, out, lambda _values: elapsed(), live_period_s=1.0)
    with RosRun(PROG, config) as ros:
        monitor = ros.add(GraspStateMonitorNode(
            context=ros.context, parameter_overrides=[Parameter('image_rate', value=2.0)]))
        monitor.get_logger().set_level(LoggingSeverity.WARN)  # the demo prints the changes
        driver = ros.add(rclpy.create_node('grasp_state_demo', context=ros.context))
        on_stream = _scripted_stream(driver, node_config, settings, script, elapsed)
        driver.create_subscription(DiagnosticArray, '/diagnostics', console.on_diagnostics, 50)
        driver.create_subscription(Image, f'/{monitor.get_name()}/{name}/grasp_plane',
                                   console.on_image, 5)
        executor = SingleThreadedExecutor(context=ros.context)
        executor.add_node(monitor)
        executor.add_node(driver)
        ros.on_exit(executor.shutdown)
        print_line(f'{PROG} --scripted: {config.name}, finger {name!r} ({settings.shape}), '
                   f'{duration_s:g} s, DDS on 127.0.0.1 domain {domain_id}')
        start[0] = time.monotonic()
        driver.create_timer(1.0 / STREAM_RATE_HZ, on_stream)
        while elapsed() < script.duration + 0.3:
            executor.spin_once(timeout_sec=0.02)
        ros.completed = True
    if not ros.completed:
        return ros.exit_status
    print_png(out)
    return 0


# -- the MuJoCo scenario ------------------------------------------------------------------------


def _bag_clock() -> Callable[[dict[str, str]], float | None]:
    """Return the bag time (s since the start of the run) of a status' key-values."""
    from grasp_state_monitor.bags.writer import EPOCH_NS

    epoch_s = EPOCH_NS * 1e-9

    def bag_time(values: dict[str, str]) -> float | None:
        try:
            t = float(values.get(KEYS['stamp_s'], 'nan')) - epoch_s
        except ValueError:
            return None
        return t if t >= -1e-9 else None

    return bag_time


def wait_for_matches(player: Any, subscriptions: list[Any], timeout_s: float) -> None:
    """Wait until the node reads the bag's topics and publishes what the console reads."""
    matched = player.wait_for_subscribers(timeout_s)
    deadline = time.monotonic() + timeout_s
    while any(s.get_publisher_count() == 0 for s in subscriptions) \
            and time.monotonic() < deadline:
        time.sleep(0.02)
    if not matched:
        print(f'{PROG}: warning: the node has not subscribed to every topic of the bag; '
              'playing anyway', file=sys.stderr, flush=True)
    time.sleep(0.3)


def start_playback(ros: RosRun, bag: Path, rate: float,
                   on_diagnostics: Callable[[Any], None], overrides: dict[str, Any]
                   ) -> tuple[Any, Any, Any, Any]:
    """Start the monitor node (``use_sim_time`` and ``overrides``) and a player of ``bag``.

    The player's publishers exist before the node, so that the node's best-effort readers
    match them during its start-up; both nodes spin in a thread of ``ros``. Returns
    ``(player, driver node, monitor node, /diagnostics subscription)``.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    from grasp_state_monitor.ros.player import BagPlayer
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter

    driver = ros.add(rclpy.create_node('grasp_state_demo', context=ros.context))
    player = BagPlayer(driver, bag, rate=rate)
    diagnostics = driver.create_subscription(DiagnosticArray, '/diagnostics',
                                             on_diagnostics, 50)
    monitor = ros.add(GraspStateMonitorNode(
        context=ros.context, parameter_overrides=[Parameter('use_sim_time', value=True)] + [
            Parameter(name, value=value) for name, value in overrides.items()]))
    monitor.get_logger().set_level(LoggingSeverity.WARN)  # the demo prints the changes
    executor = SingleThreadedExecutor(context=ros.context)
    executor.add_node(monitor)
    executor.add_node(driver)
    ros.spin_in_thread(executor, 'demo_spin')
    return player, driver, monitor, diagnostics


def _play_into_node(ros: RosRun, bag: Path, rate: float, console: Console, finger: str,
                    duration_s: float) -> Any:
    """Start the node and play the bag into it; return the player's statistics."""
    from sensor_msgs.msg import Image

    player, driver, monitor, diagnostics = start_playback(
        ros, bag, rate, console.on_diagnostics, {'image_rate': IMAGE_RATE_HZ})
    images = driver.create_subscription(
        Image, f'/{monitor.get_name()}/{finger}/grasp_plane', console.on_image, 5)
    wait_for_matches(player, [diagnostics, images], 10.0)
    print_line(f'  playing {duration_s:.3f} s of bag time at rate {rate:g} '
               f'({duration_s / rate:.1f} s); bag time in s since the start of the run:')
    return player.play()


def run_scenario(scenario: Any, rate: float, out: Path, domain_id: int) -> int:
    """Simulate a catalogue scenario, play its bag into the node and print the verdict.

    Args:
        scenario: A :class:`~grasp_state_monitor.sim.simulate.Scenario`.
        rate: Playback speed factor (bag seconds per wall second).
        out: Output directory (the scenario's files go to ``out/<scenario>``).
        domain_id: The ROS_DOMAIN_ID the caller confined DDS to (printed).

    Returns:
        The exit status: 0, 1 if no report of the monitor arrived, or the run's status when
        a signal stopped it.

    Raises:
        DemoError: a file cannot be written or MuJoCo fails.
        ParameterError: the node's parameter file breaks a parameter rule.
    """
    target = out / scenario.name
    run, config, bundled = write_scenario_files(scenario, target)
    _, settings = _read_config(config)
    console = Console(settings.name, out, _bag_clock(), live_period_s=0.5)
    duration = run.sim_time
    print_line(f'{PROG}: scenario {scenario.name}: {scenario.description}')
    print_line(f'  MuJoCo: {duration:.3f} s simulated, {len(run.samples)} samples at '
               f'{SIM_RATE_HZ:g} Hz -> {target / "bag"} (+ ground_truth.json)')
    print_line(f'  node: {parameters.NODE_NAME} in this process, '
               f'{"bundled " if bundled else ""}{config}, finger {settings.name!r} '
               f'({settings.shape}), use_sim_time, DDS on 127.0.0.1 domain {domain_id}')
    with RosRun(PROG, config) as ros:
        stats = _play_into_node(ros, target / 'bag', rate, console, settings.name, duration)
        if stats.stopped:  # a signal shut the run down
            ros.stopped()
            return ros.exit_status
        time.sleep(max(0.5, 2.0 / IMAGE_RATE_HZ))  # the last reports and a last image
        ros.completed = True
    if not ros.completed:
        return ros.exit_status
    print_line(f'  played {stats.total} messages in {stats.wall_duration_s:.2f} s')
    if not console.changes:
        print(f'{PROG}: no report of the monitor was received', file=sys.stderr)
        return 1
    print_verdict(console.changes, run.truth, rate)
    print_png(out)
    return 0
