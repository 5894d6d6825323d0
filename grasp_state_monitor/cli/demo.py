"""``grasp-state-demo``: the live monitor on a MuJoCo scenario, over DDS on loopback.

Examples::

    grasp-state-demo
    grasp-state-demo --scenario set1_opening_ejection --rate 0.25 --out demo_output
    grasp-state-demo --list
    grasp-state-demo --scripted --duration 10

By default the demo confines DDS to 127.0.0.1 (a domain id of its own), simulates a scenario
of the MuJoCo catalogue (Table 1 set 2, closing ejection, by default), writes its rosbag2 bag
to ``DIR/<scenario>/bag`` and MuJoCo's ground truth to ``DIR/<scenario>/ground_truth.json``,
starts the grasp-state monitor node in this process with the scenario's finger
(``DIR/<scenario>/config.yaml``, or the bundled ``config/set2.yaml`` when the finger is the
same) and ``use_sim_time``, and plays the bag into it with
:class:`~grasp_state_monitor.ros.player.BagPlayer` and ``/clock``, slowed down by
``--rate`` (the catalogue runs last less than a second of simulated time). The terminal shows
the monitor's outcome and its changes as they arrive on /diagnostics (bag time in s since the
start of the run, finger, level, outcome, message), then a verdict: the monitor's predicted
outcome, its first warning, the loss of the object in MuJoCo and the lead time. The plane
image the node publishes is saved as ``DIR/grasp_plane.png`` (and one snapshot per outcome,
``DIR/grasp_plane_<OUTCOME>.png``).

``--scripted`` runs the former demo, which needs no MuJoCo: a second node plays a scripted
finger over the same DDS (joint states and the two contact topics at 50 Hz): (1) a stable
two-contact grasp; (2) the proximal contact is lost at a state of the closing-ejection
region and the contact slides along its trajectory (paper eq. 14) to the fingertip, where
the object is ejected; (3) the finger opens; (4) a regrasp with the distal contact only
slides to the equilibrium locus and rests there. Times are then wall-clock seconds.

Exit status: 0 on success and when stopped by Ctrl-C or SIGTERM, 1 if MuJoCo is not
available, a file cannot be written, the node refuses the parameter file or no report
arrived, 2 for bad options or an unknown scenario.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
import math
import os
from pathlib import Path
import shutil
import sys
import threading
import time
from typing import Any

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.prediction import predict
from grasp_state_monitor.core.sliding import ContactFamily
from grasp_state_monitor.core.statics import contact_forces
from grasp_state_monitor.ros.loopback import confine_dds_to_loopback
from grasp_state_monitor.ros.run import RosRun
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS as KEYS
from grasp_state_monitor.supervision.supervisor import (
    build_model,
    FingerModel,
    FingerSettings,
    PlaneSettings,
)
import numpy as np

__all__ = ['DEFAULT_SCENARIO', 'Change', 'DemoError', 'FingerScript', 'build_parser',
           'default_config', 'main', 'scenario_parameters']

PROG = 'grasp-state-demo'
#: Catalogue scenario of the default run: Table 1 set 2, region 2 of Fig. 10.
DEFAULT_SCENARIO = 'set2_closing_ejection'
#: Default playback speed factor of the scenario's bag (bag seconds per wall second).
DEFAULT_RATE = 0.1
#: Sample rate of the simulated sensors (Hz), as ``grasp-state-sim`` records by default.
SIM_RATE_HZ = 200.0
#: Plane images per second asked of the node (Hz).
IMAGE_RATE_HZ = 5.0
#: Publication rate of the scripted finger (Hz).
STREAM_RATE_HZ = 50.0
_LEVELS = ('OK', 'WARN', 'ERROR', 'STALE')
_OUTCOMES = frozenset(o.value for o in Outcome)
_LOSSES = frozenset(o.value for o in Outcome if not o.is_stable)
_TERMINATIONS = {'tip': 'the object left at the fingertip',
                 'separated': 'the distal contact separated',
                 'rest': 'the finger came to rest', 'timeout': 'no rest and no loss'}


def default_config(name: str = 'set2.yaml') -> Path:
    """Bundled config file: from the package share directory if installed, else the repo."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory('grasp_state_monitor')) / 'config' / name
        if path.is_file():
            return path
    except (ImportError, KeyError, ValueError, OSError):
        pass
    return Path(__file__).resolve().parents[2] / 'config' / name


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``grasp-state-demo``."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description='Run the grasp-state monitor live (DDS on 127.0.0.1 only) on a MuJoCo '
                    'scenario played from its bag, and compare its prediction with what '
                    'MuJoCo did; or, with --scripted, on a scripted finger.')
    parser.add_argument('--scenario', default=DEFAULT_SCENARIO, metavar='NAME',
                        help=f'catalogue scenario to simulate (default: {DEFAULT_SCENARIO}; '
                             'see --list)')
    parser.add_argument('--list', action='store_true',
                        help='list the catalogue scenarios and exit')
    parser.add_argument('--rate', type=float, default=DEFAULT_RATE, metavar='F',
                        help='playback speed factor of the bag (default: '
                             f'{DEFAULT_RATE:g}, i.e. ten times slower than real time)')
    parser.add_argument('--out', type=Path, default=Path('demo_output'),
                        help='directory for the bag, ground truth and grasp_plane.png '
                             '(default: ./demo_output)')
    parser.add_argument('--domain-id', type=int, default=90 + os.getpid() % 12,
                        help='ROS_DOMAIN_ID of the demo (default: 90..101, from the pid)')
    scripted = parser.add_argument_group('scripted finger (no MuJoCo needed)')
    scripted.add_argument('--scripted', action='store_true',
                          help='play the scripted finger instead of a MuJoCo scenario')
    scripted.add_argument('--config', type=Path, default=None,
                          help='ROS 2 parameter file of the finger (default: bundled '
                               'set2.yaml)')
    scripted.add_argument('--duration', type=float, default=None,
                          help='length of the script in seconds (default: 10)')
    return parser


def scenario_parameters(scenario: Any) -> dict[str, Any]:
    """Return the node's parameter-file mapping for a catalogue scenario's finger.

    The finger is named ``finger``; its model and contact are the scenario's, and the
    actuator joint ``finger_actuator`` of the bag gives the live Ta.

    Args:
        scenario: A :class:`~grasp_state_monitor.sim.simulate.Scenario`.

    Returns:
        ``{'grasp_state_monitor': {'ros__parameters': {...}}}``.
    """
    ros = {
        'fingers': ['finger'],
        'finger': {'model': _plain(scenario.model), 'contact': _plain(scenario.contact),
                   'joints': {'actuator': 'finger_actuator'}},
    }
    return {parameters.NODE_NAME: {'ros__parameters': ros}}


def _plain(value: Any) -> Any:
    """Return nested mappings and sequences as dicts and lists (for YAML)."""
    if isinstance(value, dict) or hasattr(value, 'items'):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# -- the scripted finger (ROS-free) -----------------------------------------------------------


@dataclass(frozen=True)
class Sample:
    """One scripted sample: joint angles (rad), rate (rad/s), contacts (m, NaN = none)."""

    theta1: float
    theta2: float
    theta1_rate: float
    x1: float
    x2: float


class FingerScript:
    """The scripted finger: states chosen with the core, motion along contact trajectories.

    Args:
        model: The finger model (finger, shape, plane) the node uses.
        duration_s: Length of the script (s).
    """

    def __init__(self, model: FingerModel, duration_s: float) -> None:
        self.model = model
        self.duration = float(duration_s)
        finger = model.finger
        radius = model.shape.radius if model.shape.kind == 'circle' else 0.0
        self.family = ContactFamily(finger.l1, radius)
        self.grasp = self._two_contact_state()
        self.eject = self._ejection_state()
        self.regrasp = self._regrasp_state()
        self.ejects = predict(finger, model.shape, *self.eject).outcome is (
            Outcome.EJECTION_CLOSING)
        slide = ('the contact slides toward the tip' if self.ejects else
                 'this finger has no closing-ejection region: the contact slides to its end')
        d = self.duration
        self.phases = [(0.0, 'stable two-contact grasp'),
                       (0.25 * d, f'proximal contact lost; {slide}'),
                       (0.6 * d, 'the finger opens: no contact'),
                       (0.65 * d, 'regrasp with the distal contact only'),
                       (0.9 * d, 'the finger holds still')]

    # state selection with the core
    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        f = self.model.finger
        lo, hi = f.theta2_min, f.theta2_max
        u, th = np.meshgrid(np.linspace(0.2, 0.95, 16), np.linspace(lo + 0.05 * (hi - lo),
                                                                    hi - 0.05 * (hi - lo), 16))
        return u.ravel() * f.l2, th.ravel()

    def _two_contact_state(self) -> tuple[float, float, float]:
        f = self.model.finger
        k2, th = self._grid()
        f1, f2 = contact_forces(f, 0.5 * f.l1, k2, th)
        i = int(np.argmax(np.minimum(f1, f2)))
        return 0.5 * f.l1, float(k2[i]), float(th[i])

    def _ejection_state(self) -> tuple[float, float]:
        f, shape = self.model.finger, self.model.shape
        best, best_travel = (0.9 * f.l2, f.theta2_min + 0.13 * (f.theta2_max - f.theta2_min)), 0.0
        for k2, th in zip(*self._grid(), strict=True):
            p = predict(f, shape, float(k2), float(th))
            if p.outcome is Outcome.EJECTION_CLOSING and p.travel > best_travel:
                best, best_travel = (float(k2), float(th)), p.travel
        return best

    def _regrasp_state(self) -> tuple[float, float]:
        f, shape = self.model.finger, self.model.shape
        best, best_travel = (0.3 * f.l2, 0.5 * (f.theta2_min + f.theta2_max)), -1.0
        for k2, th in zip(*self._grid(), strict=True):
            p = predict(f, shape, float(k2), float(th))
            if (p.outcome is Outcome.STABLE_EQUILIBRIUM and 0.05 < p.travel < 0.4
                    and not self.model.near_unstable(p.final_k2, p.final_theta2, 6)
                    and p.travel > best_travel):
                best, best_travel = (float(k2), float(th)), p.travel
        return best

    def _slide(self, k2: float, theta2: float, theta1: float, u: float,
               to_tip: bool) -> tuple[float, float, float, float]:
        """Return (theta1, theta2, k2, d theta1/du) at fraction ``u`` of a slide from a state.

        The slide follows the contact trajectory through (k2, theta2) to the predicted end
        (or to the fingertip with ``to_tip``); theta1 = phi - beta (the object is fixed).
        """
        f = self.model.finger
        pred = predict(f, self.model.shape, k2, theta2)
        dc, beta0 = (float(v) for v in self.family.to_param(np.array(k2), np.array(theta2)))
        if to_tip:
            sign = -pred.theta1_direction or 1
            beta1 = sign * float(self.family.beta_max(np.array(dc), f.l2))
        else:
            beta1 = float(self.family.to_param(np.array(pred.final_k2),
                                               np.array(pred.final_theta2))[1])
        beta = beta0 + (beta1 - beta0) * u
        sk2, sth = (float(v) for v in self.family.to_state(np.array(dc), np.array(beta)))
        return theta1 + beta0 - beta, sth, sk2, -(beta1 - beta0)

    def sample(self, t: float) -> Sample:
        """Return the scripted sample at time ``t`` (s) since the start."""
        d = self.duration
        k1, k2g, thg = self.grasp
        if t < 0.25 * d:
            return Sample(0.8, thg, 0.0, k1, k2g)
        k2e, the = self.eject
        if t < 0.6 * d:
            u = min((t - 0.25 * d) / (0.3 * d), 1.0)
            th1, th2, k2, per_u = self._slide(k2e, the, 0.8, u, to_tip=self.ejects)
            # Past the fingertip the object is gone.
            x2 = k2 if u < 1.0 or not self.ejects else math.nan
            return Sample(th1, th2, per_u / (0.3 * d) if u < 1.0 else 0.0, math.nan, x2)
        if t < 0.65 * d:
            return Sample(0.3, the, 0.0, math.nan, math.nan)
        k2r, thr = self.regrasp
        u = min((t - 0.65 * d) / (0.25 * d), 1.0)
        th1, th2, k2, per_u = self._slide(k2r, thr, 0.6, u, to_tip=False)
        return Sample(th1, th2, per_u / (0.25 * d) if u < 1.0 else 0.0, math.nan, k2)


# -- the ROS part ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Change:
    """A change of a finger's level or outcome, as the monitor reported it.

    Attributes:
        t: Time of the report (s): bag time since the start of the run, or wall-clock time
            since the start of the demo with ``--scripted``; None before the first input.
        level: 'OK', 'WARN', 'ERROR' or 'STALE'.
        outcome: An :class:`~grasp_state_monitor.core.outcome.Outcome` value, NO_CONTACT or STALE.
        message: The monitor's message.
    """

    t: float | None
    level: str
    outcome: str
    message: str


def _save_png(msg: Any, path: Path) -> None:
    from PIL import Image as PilImage

    array = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)
    tmp = path.with_name(path.name + '.tmp.png')
    PilImage.fromarray(array, 'RGB').save(tmp)
    os.replace(tmp, path)


def _stamp(t: float | None) -> str:
    return '[     -- s]' if t is None else f'[{t:7.3f} s]'


class _Console:
    """Print one finger's /diagnostics changes and live state; save the plane images.

    Args:
        finger: Finger name (the status' hardware id).
        out: Directory of the PNG files.
        clock: Time (s) of a status from its key-values (None if unknown).
        live_period_s: Wall-clock seconds between two lines of live state.
    """

    def __init__(self, finger: str, out: Path, clock: Callable[[dict[str, str]], float | None],
                 live_period_s: float) -> None:
        self.finger = finger
        self.out = out
        self.clock = clock
        self.live_period_s = live_period_s
        self.changes: list[Change] = []
        self.outcome = ''
        self.images = 0
        self._shown: tuple[int, str] | None = None
        self._saved: set[str] = set()
        self._next_live = math.inf
        self._lock = threading.Lock()

    def on_diagnostics(self, msg: Any) -> None:
        """Print a status of the finger if its level or outcome changed, or live state."""
        for status in msg.status:
            if status.hardware_id != self.finger:
                continue
            values = {kv.key: kv.value for kv in status.values}
            outcome = values.get(KEYS['outcome'], '?')
            code = status.level[0]
            level = _LEVELS[code] if code < len(_LEVELS) else str(code)
            t = self.clock(values)
            head = f'{_stamp(t)} {self.finger:<8} {level:<5} {outcome:<20}'
            with self._lock:
                self.outcome = outcome
                wall = time.monotonic()
                if self._shown != (code, outcome):
                    self._shown = (code, outcome)
                    self._next_live = wall + self.live_period_s
                    self.changes.append(Change(t, level, outcome, status.message))
                    print(f'{head} {status.message}', flush=True)
                elif wall >= self._next_live:
                    self._next_live = wall + self.live_period_s
                    print(f"{head}   live: k2/l2 = {values.get(KEYS['k2_over_l2'], '?')}, "
                          f"theta2 = {values.get(KEYS['theta2'], '?')} rad, "
                          f"time to event {values.get(KEYS['time_to_event'], '?')} s",
                          flush=True)

    def on_image(self, msg: Any) -> None:
        """Save the plane image, and a snapshot for an outcome not seen in an image yet."""
        _save_png(msg, self.out / 'grasp_plane.png')
        self.images += 1
        outcome = self.outcome
        if outcome and outcome not in self._saved:
            self._saved.add(outcome)
            _save_png(msg, self.out / f'grasp_plane_{outcome}.png')


def _run_scripted(args: argparse.Namespace, config: Path) -> int:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Image, JointState

    values = parameters.read_parameters_file(config)
    node_config = parameters.config_from_overrides(values)
    settings: FingerSettings = node_config.monitor.fingers[0]
    model = build_model(settings, PlaneSettings(80, 80, node_config.monitor.plane.cache_dir))
    script = FingerScript(model, args.duration)
    name = settings.name
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()

    def elapsed() -> float:
        return time.monotonic() - start

    console = _Console(name, out, lambda _values: elapsed(), live_period_s=1.0)
    with RosRun(PROG, config) as ros:
        monitor = ros.add(GraspStateMonitorNode(
            context=ros.context, parameter_overrides=[Parameter('image_rate', value=2.0)]))
        monitor.get_logger().set_level(LoggingSeverity.WARN)  # the demo prints the changes
        driver = ros.add(rclpy.create_node('grasp_state_demo', context=ros.context))
        joints = driver.create_publisher(JointState, node_config.joint_states_topic, 10)
        contacts = {w: driver.create_publisher(PointStamped, settings.topic(w), 10)
                    for w in ('proximal', 'distal')}
        driver.create_subscription(DiagnosticArray, '/diagnostics', console.on_diagnostics, 50)
        driver.create_subscription(Image, f'/{monitor.get_name()}/{name}/grasp_plane',
                                   console.on_image, 5)
        phase = {'index': -1}

        def on_stream() -> None:
            t = elapsed()
            index = max(i for i, (t0, _) in enumerate(script.phases) if t >= t0)
            if index != phase['index']:
                phase['index'] = index
                print(f'{_stamp(t)} script   {script.phases[index][1]}', flush=True)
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

        executor = SingleThreadedExecutor(context=ros.context)
        executor.add_node(monitor)
        executor.add_node(driver)
        ros.on_exit(executor.shutdown)
        print(f'{PROG} --scripted: {config.name}, finger {name!r} ({settings.shape}), '
              f'{args.duration:g} s, DDS on 127.0.0.1 domain {args.domain_id}', flush=True)
        start = time.monotonic()
        driver.create_timer(1.0 / STREAM_RATE_HZ, on_stream)
        while elapsed() < script.duration + 0.3:
            executor.spin_once(timeout_sec=0.02)
        ros.completed = True
    if not ros.completed:
        return ros.exit_status
    _print_png(out)
    return 0


def _print_png(out: Path) -> None:
    png = out / 'grasp_plane.png'
    if png.is_file():
        print(f'plane image: {png}', flush=True)
    else:
        print('no plane image was received', flush=True)


# -- the MuJoCo scenario -----------------------------------------------------------------------


class DemoError(Exception):
    """The demo cannot run (a file cannot be written, MuJoCo is missing); exit status 1."""


def _write_scenario_files(scenario: Any, target: Path) -> tuple[Any, Path, bool]:
    """Simulate the scenario and write its bag, ground truth and the node's parameter file.

    Returns:
        (SimResult, parameter file, whether it is the bundled set2.yaml).

    Raises:
        DemoError: A file cannot be written, or the output is in the way.
    """
    from grasp_state_monitor.bags.writer import BagWriteError, write_bag, write_ground_truth
    from grasp_state_monitor.sim import SimConfigError, simulate
    import yaml

    bag = target / 'bag'
    if bag.exists():
        if not (bag / 'metadata.yaml').is_file():
            raise DemoError(f'{bag}: exists and is not a rosbag2 bag; choose another --out')
        shutil.rmtree(bag)  # the bag of an earlier demo run
    try:
        run = simulate(scenario, rate=SIM_RATE_HZ)
        write_bag(run.samples, bag)
        write_ground_truth(run.truth, target / 'ground_truth.json')
    except (SimConfigError, BagWriteError) as exc:
        raise DemoError(str(exc)) from exc
    params = scenario_parameters(scenario)
    values = parameters.flatten_parameters(params[parameters.NODE_NAME]['ros__parameters'])
    ours = parameters.config_from_overrides(values).monitor.fingers[0]
    bundled = default_config()
    if bundled.is_file():
        theirs = parameters.config_from_overrides(
            parameters.read_parameters_file(bundled)).monitor.fingers[0]
        if (theirs.finger, theirs.shape) == (ours.finger, ours.shape):
            return run, bundled, True
    config = target / 'config.yaml'
    try:
        config.write_text(f'# Node parameters of the MuJoCo scenario {scenario.name} '
                          f'(written by {PROG}).\n' + yaml.safe_dump(params, sort_keys=False),
                          encoding='utf-8')
    except OSError as exc:
        raise DemoError(f'{config}: {exc}') from exc
    return run, config, False


def _run_scenario(args: argparse.Namespace, scenario: Any) -> int:
    from diagnostic_msgs.msg import DiagnosticArray
    from grasp_state_monitor.bags.writer import EPOCH_NS
    from grasp_state_monitor.ros.node import GraspStateMonitorNode
    from grasp_state_monitor.ros.player import BagPlayer
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Image

    out: Path = args.out
    target = out / scenario.name
    run, config, bundled = _write_scenario_files(scenario, target)
    truth = run.truth
    node_config = parameters.config_from_overrides(parameters.read_parameters_file(config))
    settings: FingerSettings = node_config.monitor.fingers[0]
    name = settings.name
    epoch_s = EPOCH_NS * 1e-9

    def bag_time(values: dict[str, str]) -> float | None:
        try:
            t = float(values.get(KEYS['stamp_s'], 'nan')) - epoch_s
        except ValueError:
            return None
        return t if t >= -1e-9 else None

    console = _Console(name, out, bag_time, live_period_s=0.5)
    duration = run.sim_time
    print(f'{PROG}: scenario {scenario.name}: {scenario.description}', flush=True)
    print(f'  MuJoCo: {duration:.3f} s simulated, {len(run.samples)} samples at '
          f'{SIM_RATE_HZ:g} Hz -> {target / "bag"} (+ ground_truth.json)', flush=True)
    print(f'  node: {parameters.NODE_NAME} in this process, '
          f'{"bundled " if bundled else ""}{config}, finger {name!r} ({settings.shape}), '
          f'use_sim_time, DDS on 127.0.0.1 domain {args.domain_id}', flush=True)

    with RosRun(PROG, config) as ros:
        # The player's publishers exist before the node, so that the node's best-effort
        # readers match them during its start-up.
        driver = ros.add(rclpy.create_node('grasp_state_demo', context=ros.context))
        player = BagPlayer(driver, target / 'bag', rate=args.rate)
        diagnostics = driver.create_subscription(DiagnosticArray, '/diagnostics',
                                                 console.on_diagnostics, 50)
        monitor = ros.add(GraspStateMonitorNode(
            context=ros.context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                      Parameter('image_rate',
                                                                value=IMAGE_RATE_HZ)]))
        monitor.get_logger().set_level(LoggingSeverity.WARN)  # the demo prints the changes
        images = driver.create_subscription(
            Image, f'/{monitor.get_name()}/{name}/grasp_plane', console.on_image, 5)
        executor = SingleThreadedExecutor(context=ros.context)
        executor.add_node(monitor)
        executor.add_node(driver)
        ros.spin_in_thread(executor, 'demo_spin')
        matched = player.wait_for_subscribers(10.0)
        deadline = time.monotonic() + 10.0
        while (diagnostics.get_publisher_count() == 0 or images.get_publisher_count() == 0) \
                and time.monotonic() < deadline:
            time.sleep(0.02)
        if not matched:
            print(f'{PROG}: warning: the node has not subscribed to every topic of the bag; '
                  'playing anyway', file=sys.stderr, flush=True)
        time.sleep(0.3)
        print(f'  playing {duration:.3f} s of bag time at rate {args.rate:g} '
              f'({duration / args.rate:.1f} s); bag time in s since the start of the run:',
              flush=True)
        stats = player.play()
        if stats.stopped:  # a signal shut the run down
            ros.stopped()
            return ros.exit_status
        time.sleep(max(0.5, 2.0 / IMAGE_RATE_HZ))  # the last reports and a last image
        ros.completed = True
    if not ros.completed:
        return ros.exit_status
    print(f'  played {stats.total} messages in {stats.wall_duration_s:.2f} s', flush=True)
    if not console.changes:
        print(f'{PROG}: no report of the monitor was received', file=sys.stderr)
        return 1
    _print_verdict(console.changes, truth, args.rate)
    _print_png(out)
    return 0


def _print_verdict(changes: list[Change], truth: Any, rate: float) -> None:
    """Print the monitor's prediction next to MuJoCo's ground truth (bag seconds)."""
    lost = truth.time_lost
    before = [c for c in changes if c.outcome in _OUTCOMES and c.t is not None
              and (lost is None or c.t < lost)]
    predicted = before[-1] if before else None
    warning = next((c for c in changes if c.level in ('WARN', 'ERROR')
                    and c.outcome in _LOSSES and c.t is not None), None)
    agree = predicted is not None and predicted.outcome == truth.outcome
    print(f'verdict: {"the monitor agrees with MuJoCo" if agree else "MISMATCH"}', flush=True)
    if predicted is None:
        print('  predicted outcome:  none (no grasp state was reported)')
    else:
        print(f'  predicted outcome:  {predicted.outcome} (since t = {predicted.t:.3f} s)')
    ended = _TERMINATIONS.get(truth.termination, truth.termination)
    print(f'  ground truth:       {truth.outcome} (MuJoCo: {ended})')
    if warning is None:
        print('  first warning:      none')
    else:
        print(f'  first warning:      t = {warning.t:.3f} s ({warning.level} '
              f'{warning.outcome})')
    if lost is None:
        print('  observed loss:      none (the object is held)')
    else:
        print(f'  observed loss:      t = {lost:.3f} s (ground truth)')
    if lost is not None and warning is not None and warning.t is not None:
        lead = lost - warning.t
        print(f'  lead time:          {lead:.3f} s ({lead / rate:.2f} s on the terminal at '
              f'rate {rate:g})')
    else:
        print('  lead time:          -')
    sys.stdout.flush()


def _load_catalogue() -> Any:
    """Return the scenario catalogue module (imports MuJoCo).

    Raises:
        DemoError: MuJoCo cannot be imported.
    """
    try:
        from grasp_state_monitor.sim import scenarios
    except (ImportError, OSError) as exc:
        raise DemoError(f'MuJoCo is not available ({type(exc).__name__}: {exc}); install it '
                        f'(pip install mujoco) or run `{PROG} --scripted`, which needs no '
                        'MuJoCo') from None
    return scenarios


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return the exit status (0 ok, 1 failure, 2 usage)."""
    args = build_parser().parse_args(argv)
    if args.scripted:
        if args.duration is None:
            args.duration = 10.0
        if not args.duration > 0.0:
            print(f'{PROG}: --duration must be > 0', file=sys.stderr)
            return 2
    else:
        given = [o for o, v in (('--config', args.config), ('--duration', args.duration))
                 if v is not None]
        if given:
            print(f'{PROG}: {" and ".join(given)} apply to --scripted only', file=sys.stderr)
            return 2
        if not args.rate > 0.0:
            print(f'{PROG}: --rate must be > 0', file=sys.stderr)
            return 2
    try:
        if args.scripted:
            scenario = None
        else:
            catalogue = _load_catalogue()
            if args.list:
                width = max(len(n) for n in catalogue.CATALOGUE)
                for name, item in catalogue.CATALOGUE.items():
                    print(f'{name:<{width}}  {item.expected or "-":<20}  {item.description}')
                return 0
            if args.scenario not in catalogue.CATALOGUE:
                print(f'{PROG}: unknown scenario {args.scenario!r}; known scenarios:\n  '
                      + '\n  '.join(catalogue.scenario_names()), file=sys.stderr)
                return 2
            scenario = catalogue.get_scenario(args.scenario)
        try:
            confine_dds_to_loopback(args.domain_id)
        except ValueError as exc:
            print(f'{PROG}: --domain-id: {exc}', file=sys.stderr)
            return 2
        if scenario is None:
            return _run_scripted(args, args.config or default_config())
        return _run_scenario(args, scenario)
    except DemoError as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 1
    except parameters.ParameterError as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


if __name__ == '__main__':
    sys.exit(main())
