"""``grasp-state-demo``: the live monitor on a scripted finger, over DDS on loopback.

Examples::

    grasp-state-demo
    grasp-state-demo --config config/set2.yaml --out demo_output --duration 10

The demo confines DDS to 127.0.0.1 (a domain id of its own), starts the grasp-state monitor
node in this process on a bundled finger (Table 1 set 2 by default) and a second node that
plays a scripted finger over the same DDS: joint states and the two contact topics at 50 Hz.

The script: (1) a stable two-contact grasp; (2) the proximal contact is lost at a state of
the closing-ejection region and the contact slides along its trajectory (paper eq. 14) to
the fingertip, where the object is ejected; (3) the finger opens; (4) a regrasp with the
distal contact only slides to the equilibrium locus and rests there. The terminal shows the
monitor's outcome and its changes as they arrive on /diagnostics (time, finger, level,
outcome, message); the plane image the node publishes is saved as ``DIR/grasp_plane.png``
(and one snapshot per outcome, ``DIR/grasp_plane_<OUTCOME>.png``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import math
import os
from pathlib import Path
import sys
import time
from typing import Any

from grasp_state_monitor import parameters
from grasp_state_monitor.loopback import confine_dds_to_loopback
from grasp_state_monitor.outcome import Outcome
from grasp_state_monitor.prediction import predict
from grasp_state_monitor.sliding import ContactFamily
from grasp_state_monitor.statics import contact_forces
from grasp_state_monitor.supervisor import build_model, FingerModel, FingerSettings, PlaneSettings
import numpy as np

__all__ = ['FingerScript', 'build_parser', 'default_config', 'main']

#: Publication rate of the scripted finger (Hz).
STREAM_RATE_HZ = 50.0
_LEVELS = ('OK', 'WARN', 'ERROR', 'STALE')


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
        prog='grasp-state-demo',
        description='Run the grasp-state monitor live on a scripted finger (DDS on 127.0.0.1 '
                    'only): a stable grasp, a closing ejection, a regrasp that converges.')
    parser.add_argument('--config', type=Path, default=None,
                        help='ROS 2 parameter file of the finger (default: bundled set2.yaml)')
    parser.add_argument('--out', type=Path, default=Path('demo_output'),
                        help='directory for grasp_plane.png (default: ./demo_output)')
    parser.add_argument('--duration', type=float, default=10.0,
                        help='length of the script in seconds (default: 10)')
    parser.add_argument('--domain-id', type=int, default=90 + os.getpid() % 12,
                        help='ROS_DOMAIN_ID of the demo (default: 90..101, from the pid)')
    return parser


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


def _save_png(msg: Any, path: Path) -> None:
    from PIL import Image as PilImage

    array = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)
    tmp = path.with_name(path.name + '.tmp.png')
    PilImage.fromarray(array, 'RGB').save(tmp)
    os.replace(tmp, path)


def _run(args: argparse.Namespace, config: Path) -> int:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from grasp_state_monitor.node import ConfigurationError, GraspStateMonitorNode
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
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

    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(config)], context=context)
    monitor = None
    driver = None
    try:
        monitor = GraspStateMonitorNode(
            context=context, parameter_overrides=[Parameter('image_rate', value=2.0)])
        monitor.get_logger().set_level(LoggingSeverity.WARN)  # the demo prints the changes
        driver = rclpy.create_node('grasp_state_demo', context=context)
        joints = driver.create_publisher(JointState, node_config.joint_states_topic, 10)
        contacts = {w: driver.create_publisher(PointStamped, settings.topic(w), 10)
                    for w in ('proximal', 'distal')}
        start = time.monotonic()
        shown: dict[str, tuple[int, str]] = {}
        images: dict[str, Any] = {}
        saved: set[str] = set()
        current = {'outcome': ''}
        live = {'next': 1.0}

        def elapsed() -> float:
            return time.monotonic() - start

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                if status.hardware_id != name:
                    continue
                values = {kv.key: kv.value for kv in status.values}
                outcome = values.get('outcome', '?')
                key = (status.level[0], outcome)
                current['outcome'] = outcome
                level = _LEVELS[key[0]] if key[0] < len(_LEVELS) else str(key[0])
                head = f'[{elapsed():6.2f} s] {name:<8} {level:<5} {outcome:<20}'
                if shown.get(name) != key:
                    shown[name] = key
                    live['next'] = elapsed() + 1.0
                    print(f'{head} {status.message}', flush=True)
                elif elapsed() >= live['next']:
                    live['next'] += 1.0
                    print(f"{head}   live: k2/l2 = {values.get('k2_over_l2', '?')}, "
                          f"theta2 = {values.get('theta2 (rad)', '?')} rad, "
                          f"time to event {values.get('time_to_event (s)', '?')} s",
                          flush=True)

        def on_image(msg: Image) -> None:
            images['latest'] = msg
            _save_png(msg, out / 'grasp_plane.png')
            outcome = current['outcome']
            if outcome and outcome not in saved:
                saved.add(outcome)
                _save_png(msg, out / f'grasp_plane_{outcome}.png')

        driver.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 50)
        driver.create_subscription(Image, f'/{monitor.get_name()}/{name}/grasp_plane',
                                   on_image, 5)
        phase = {'index': -1}

        def on_stream() -> None:
            t = elapsed()
            index = max(i for i, (t0, _) in enumerate(script.phases) if t >= t0)
            if index != phase['index']:
                phase['index'] = index
                print(f'[{t:6.2f} s] script   {script.phases[index][1]}', flush=True)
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

        driver.create_timer(1.0 / STREAM_RATE_HZ, on_stream)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(monitor)
        executor.add_node(driver)
        print(f'grasp-state-demo: {config.name}, finger {name!r} ({settings.shape}), '
              f'{args.duration:g} s, DDS on 127.0.0.1 domain {args.domain_id}', flush=True)
        while elapsed() < script.duration + 0.3:
            executor.spin_once(timeout_sec=0.02)
        executor.shutdown()
    except ConfigurationError:
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except Exception:
        if context.ok():
            raise
        return 0  # a signal shut the context down while a callback ran
    finally:
        for node in (driver, monitor):
            if node is not None:
                node.destroy_node()
        context.try_shutdown()
    png = out / 'grasp_plane.png'
    if png.is_file():
        print(f'plane image: {png}', flush=True)
    else:
        print('no plane image was received', flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return the exit status (0 ok, 1 bad config, 2 usage)."""
    args = build_parser().parse_args(argv)
    if not args.duration > 0.0:
        print('grasp-state-demo: --duration must be > 0', file=sys.stderr)
        return 2
    config = args.config or default_config()
    try:
        confine_dds_to_loopback(args.domain_id)
    except ValueError as exc:
        print(f'grasp-state-demo: --domain-id: {exc}', file=sys.stderr)
        return 2
    try:
        return _run(args, config)
    except parameters.ParameterError as exc:
        print(f'grasp-state-demo: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


if __name__ == '__main__':
    sys.exit(main())
