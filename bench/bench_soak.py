"""Soak at 1 kHz: instants answered, memory and CPU of the live node against a pass-through.

What is measured (the ``run()`` rows of ``bench/run_all.py``), for every variant (a node and
the executor that spins it, see Variants):

* ``soak_answered[<variant>]``: instants answered / sent. An instant is a JointState and both
  contacts with one header stamp; it is answered when an output reflecting all three arrived
  here. ``soak_unanswered[<variant>]`` counts the others (target 0 where the pass-through
  loses none), ``soak_longest_gap[<variant>]`` their longest run of consecutive instants.
* ``soak_cpu_per_instant[<variant>]``: CPU time (user + system, all threads) of the node's
  process during its segments, per instant sent (us); the monitor's rows have the
  pass-through's as baseline (target ratio <= 1.1).
* ``soak_rss_start/end/max[<variant>]`` (MiB) and ``soak_rss_slope[<variant>]`` (MiB/min, a
  least-squares line through one sample per second after the warm-up; target: no growth,
  <= 0.05 MiB/min, i.e. < 1.5 MiB over 30 min).
* ``soak_other_instant_contact[<variant>]``: answers of the monitor that paired the joint
  angles of instant k with a contact of another instant (the k2/l2 or the presence of the
  proximal contact differs from what was sent at k): the README promises none
  (issue 9, item 4).

Variants (``--variants``, default :data:`DEFAULT_VARIANTS`), ``<node>:<executor>``:

* ``pass:single`` - a pass-through rclpy node (this file, ``--serve pass``): three
  subscriptions with the monitor's QoS, trivial callbacks, one Float64MultiArray per
  JointState (the monitor too answers once per instant); it wakes once per message;
* ``take:single`` - a pass-through that wakes once per joined instant: only its JointState
  subscription is spun, the contacts are taken (``take_message``) from a second node that no
  executor waits on;
* ``node:single`` and ``node:events`` - the grasp-state monitor (``GraspStateMonitorNode``
  on Table 1 set 2, 80 x 80 plane, images and diagnostics at their default rates), spun by
  ``rclpy.executors.SingleThreadedExecutor`` (what ``rclpy.spin`` uses) or by
  :func:`grasp_state_monitor.ros.node.spin` (``rclpy.experimental.EventsExecutor``, what the
  node's ``main()`` runs);
* ``pass:events`` and ``take:events``: the pass-throughs on the EventsExecutor.

Each variant runs in its own process, in its own namespace (``/soak_<i>``); they are driven
one at a time in interleaved segments of ``--segment`` s (round robin, each variant's load
adding up to ``--duration`` s), so that every variant sees the same machine load on average,
after a warm-up segment each. The stream is bench_node's (a two-contact hold, then a
distal-only slide, 2 s cycle), the tick number in the low mantissa bits of theta2.

Run: ``python bench/bench_soak.py`` (default 300 s per variant, about 21 min for the four
default variants), ``--duration 20`` for a smoke run, or ``GSM_SOAK_S=20 python
bench/run_all.py soak``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import contextlib
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
for _path in (str(ROOT), str(BENCH)):
    if _path not in sys.path:
        sys.path.insert(0, _path)

from bench_node import (  # noqa: E402
    decode_tick,
    encode_tick,
    GraspStream,
    KIND_JOINTS,
    probe_node,
    process_cpu_s,
    publish_contacts,
    stop_processes,
)
from grasp_state_monitor.ros.loopback import confine_dds_to_loopback  # noqa: E402
from grasp_state_monitor.supervision import parameters  # noqa: E402
import numpy as np  # noqa: E402

#: ROS domain of the soak (outside the test range 40..89 and the demo range 90..101).
DOMAIN_ID = int(os.environ.get('BENCH_SOAK_DOMAIN_ID', '32'))
#: Seconds of 1 kHz load per variant (the soak's length), and of one segment.
DURATION_S = float(os.environ.get('GSM_SOAK_S', '300'))
SEGMENT_S = 10.0
RATE_HZ = 1000.0
WARMUP_S = 2.0
DRAIN_S = 0.3
STARTUP_TIMEOUT_S = 60.0
RSS_PERIOD_S = 1.0
CONFIG = ROOT / 'config' / 'set2.yaml'
PLANE_STEPS = 80
DEFAULT_VARIANTS = ('pass:single', 'take:single', 'node:single', 'node:events')
BASELINE = 'pass:single'
CPU_RATIO_TARGET = 1.1
RSS_SLOPE_TARGET = 0.05  # MiB/min

# -- the nodes under test (their own processes) ------------------------------------------------


def _executor(kind: str, context: Any) -> Any:
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


def _echo_node(context: Any, mode: str) -> list[Any]:
    """Return the pass-through nodes of ``mode`` ('pass' or 'take'), the spun one first.

    Both answer each JointState with one Float64MultiArray (like the monitor, once per
    instant): ``[2, stamp sec, stamp nanosec, theta2, latest proximal x, 0...]``. 'pass'
    wakes for every message (three subscriptions; the contact callbacks keep the latest x);
    'take' wakes once per instant: the contacts are taken, when the JointState arrives, from
    a second node that no executor waits on.
    """
    from geometry_msgs.msg import PointStamped
    from grasp_state_monitor.ros.node import INPUT_QOS, STREAM_QOS
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    node = rclpy.create_node('pass_through', context=context)
    pub = node.create_publisher(Float64MultiArray, 'finger/grasp_state', STREAM_QOS)
    latest = [math.nan, math.nan]
    nodes = [node]
    if mode == 'pass':
        for i, which in enumerate(('proximal', 'distal')):
            node.create_subscription(PointStamped, f'finger/contact/{which}',
                                     lambda m, i=i: latest.__setitem__(i, m.point.x), INPUT_QOS)
        subs = []
    else:
        quiet = rclpy.create_node('pass_through_contacts', context=context)
        nodes.append(quiet)
        subs = [quiet.create_subscription(PointStamped, f'finger/contact/{w}', lambda m: None,
                                          INPUT_QOS) for w in ('proximal', 'distal')]

    def on_joints(msg: JointState) -> None:
        for i, sub in enumerate(subs):
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                latest[i] = taken[0].point.x
        stamp = msg.header.stamp
        pub.publish(Float64MultiArray(data=[
            KIND_JOINTS, float(stamp.sec), float(stamp.nanosec), msg.position[1], latest[0],
            latest[1], 0.0, 0.0, 0.0, 0.0]))

    node.create_subscription(JointState, 'joint_states', on_joints, INPUT_QOS)
    return nodes


def serve(mode: str, executor_kind: str, args: list[str]) -> int:
    """Run one node under test until SIGINT (``mode``: 'pass', 'take' or 'node')."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException

    context = Context()
    rclpy.init(args=args, context=context)
    nodes: list[Any] = []
    try:
        if mode == 'node':
            from grasp_state_monitor.ros import node as monitor

            nodes = [monitor.GraspStateMonitorNode(context=context)]
            if executor_kind == 'events':
                monitor.spin(nodes[0])  # what the node's main() runs
                return 0
        else:
            nodes = _echo_node(context, mode)
        executor = _executor(executor_kind, context)
        executor.add_node(nodes[0])
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


# -- the probe (this process) ------------------------------------------------------------------


def _rss_mib(pid: int) -> float:
    """Resident set size (MiB) of a process."""
    with open(f'/proc/{pid}/status', encoding='ascii') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return math.nan


@dataclass
class Variant:
    """One node under test: its process, publishers, what was sent and what came back."""

    name: str
    namespace: str
    proc: Any = None
    pubs: dict[str, Any] = field(default_factory=dict)
    sub: Any = None
    active: bool = False
    tick: int = 0
    sent: list[tuple[int, int, float, float]] = field(default_factory=list)  # tick, ns, x1, x2
    measured: set[int] = field(default_factory=set)
    outputs: list[tuple[float, ...]] = field(default_factory=list)
    cpu_s: float = 0.0
    wall_s: float = 0.0
    late: int = 0
    rss: list[tuple[float, float]] = field(default_factory=list)  # (s since start, MiB)

    @property
    def kind(self) -> str:
        """'pass', 'take' or 'node'."""
        return self.name.split(':')[0]


class Soak:
    """Start every variant, stream to each in turn, collect outputs, CPU and memory."""

    def __init__(self, variants: tuple[str, ...] = DEFAULT_VARIANTS,
                 duration_s: float = DURATION_S, segment_s: float = SEGMENT_S,
                 domain_id: int = DOMAIN_ID,
                 log: Callable[[str], None] | None = None) -> None:
        self.variants = [Variant(name, f'/soak_{i}') for i, name in enumerate(variants)]
        self.duration_s = duration_s
        self.segment_s = min(segment_s, duration_s)
        self.domain_id = domain_id
        self.log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        config = parameters.config_from_overrides(parameters.read_parameters_file(CONFIG))
        self.settings = config.monitor.fingers[0]
        self.l2 = self.settings.finger.l2
        self.stream = GraspStream(self.settings.finger, self.settings.shape)
        self._stop = threading.Event()

    def _command(self, variant: Variant, tmp: Path) -> list[str]:
        mode, executor = variant.name.split(':')
        ros = ['--ros-args', '-r', f'__ns:={variant.namespace}']
        if mode == 'node':
            params = tmp / 'set2_any_namespace.yaml'
            params.write_text(CONFIG.read_text().replace('grasp_state_monitor:', '/**:', 1))
            ros += ['--params-file', str(params), '-p', f'plane.k2_steps:={PLANE_STEPS}',
                    '-p', f'plane.theta2_steps:={PLANE_STEPS}',
                    '-p', f'plane.cache_dir:={tmp / "cache"}']
        return [sys.executable, str(Path(__file__).resolve()), '--serve', mode, '--executor',
                executor, '--domain-id', str(self.domain_id), *ros]

    def _start(self, tmp: Path) -> None:
        for variant in self.variants:
            out = open(tmp / f'{variant.namespace[1:]}.log', 'wb')  # noqa: SIM115
            variant.proc = subprocess.Popen(self._command(variant, tmp), stdout=out,
                                            stderr=subprocess.STDOUT, cwd=str(ROOT),
                                            env=os.environ.copy())
            out.close()

    def _endpoints(self, node: Any) -> None:
        from geometry_msgs.msg import PointStamped
        from rclpy.qos import HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        probe_qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL,
                               reliability=ReliabilityPolicy.RELIABLE)
        for v in self.variants:
            ns = v.namespace
            v.pubs = {'joints': node.create_publisher(JointState, f'{ns}/joint_states',
                                                      qos_profile_sensor_data)}
            for which in ('proximal', 'distal'):
                v.pubs[which] = node.create_publisher(
                    PointStamped, f'{ns}/finger/contact/{which}', qos_profile_sensor_data)
            out = (f'{ns}/{parameters.NODE_NAME}/finger/grasp_state' if v.kind == 'node'
                   else f'{ns}/finger/grasp_state')

            def on_output(msg: Any, v: Variant = v) -> None:
                if v.active:
                    d = msg.data
                    v.outputs.append((d[0], d[1], d[2], d[3], d[4], d[7]))

            v.sub = node.create_subscription(Float64MultiArray, out, on_output, probe_qos)

    def _wait_ready(self, tmp: Path) -> None:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while not all(all(p.get_subscription_count() >= 1 for p in v.pubs.values())
                      and v.sub.get_publisher_count() >= 1 for v in self.variants):
            for v in self.variants:
                if v.proc.poll() is not None:
                    log = (tmp / f'{v.namespace[1:]}.log').read_text(errors='replace')
                    raise RuntimeError(f'{v.name} exited with {v.proc.returncode}: {log[-2000:]}')
            if time.monotonic() > deadline:
                raise RuntimeError(f'variants not discovered within {STARTUP_TIMEOUT_S:g} s')
            time.sleep(0.05)
        time.sleep(0.5)

    def _sample_rss(self, t0: float) -> None:
        while not self._stop.wait(RSS_PERIOD_S):
            now = time.monotonic() - t0
            for v in self.variants:
                with contextlib.suppress(OSError):
                    v.rss.append((now, _rss_mib(v.proc.pid)))

    def _segment(self, v: Variant, seconds: float, measured: bool, t_start: int) -> None:
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState

        s = self.settings
        joints = JointState(name=[s.proximal_joint, s.distal_joint])
        contacts = {w: PointStamped() for w in ('proximal', 'distal')}
        for which, msg in contacts.items():
            msg.header.frame_id = s.frame(which)
        period_ns = int(1e9 / RATE_HZ)
        v.active = True
        cpu0, wall0 = process_cpu_s(v.proc.pid), time.perf_counter_ns()
        next_ns = time.perf_counter_ns()
        for _ in range(round(seconds * RATE_HZ)):
            now = time.perf_counter_ns()
            if now < next_ns:
                time.sleep((next_ns - now) * 1e-9)
            elif now - next_ns > period_ns:
                v.late += measured
                next_ns = now
            next_ns += period_ns
            tick = v.tick
            v.tick += 1
            sample = self.stream.sample((time.perf_counter_ns() - t_start) * 1e-9)
            rt_ns = time.time_ns()
            stamp = joints.header.stamp
            stamp.sec, stamp.nanosec = divmod(rt_ns, 1_000_000_000)
            publish_contacts(v.pubs, contacts, stamp, sample.x1, sample.x2)
            joints.position = [sample.theta1, encode_tick(sample.theta2, tick)]
            joints.velocity = [sample.theta1_rate, 0.0]
            v.pubs['joints'].publish(joints)
            v.sent.append((tick, rt_ns, sample.x1, sample.x2))
            if measured:
                v.measured.add(tick)
        time.sleep(DRAIN_S)
        v.active = False
        if measured:
            v.cpu_s += process_cpu_s(v.proc.pid) - cpu0
            v.wall_s += (time.perf_counter_ns() - wall0) * 1e-9

    def _schedule(self) -> list[tuple[Variant, float, bool]]:
        plan = [(v, WARMUP_S, False) for v in self.variants]
        rounds = max(1, math.ceil(self.duration_s / self.segment_s - 1e-9))
        for r in range(rounds):
            seconds = min(self.segment_s, self.duration_s - r * self.segment_s)
            order = self.variants if r % 2 == 0 else self.variants[::-1]
            plan += [(v, seconds, True) for v in order]
        return plan

    def run(self) -> dict[str, Any]:
        """Run the soak; return the raw results (see :func:`analyse`)."""
        confine_dds_to_loopback(self.domain_id)
        with tempfile.TemporaryDirectory(prefix='bench_soak_') as tmp_name:
            tmp = Path(tmp_name)
            self._start(tmp)
            sampler = threading.Thread(target=self._sample_rss, args=(time.monotonic(),),
                                       daemon=True)
            with probe_node('bench_soak_probe') as (node, spinner):
                try:
                    self._endpoints(node)
                    spinner.start()
                    self._wait_ready(tmp)
                    sampler.start()
                    t_start = time.perf_counter_ns()
                    for v, seconds, measured in self._schedule():
                        self._segment(v, seconds, measured, t_start)
                        if measured:
                            self.log(f'  {v.name:<12} {v.tick:7d} instants  '
                                     f'{len(v.outputs):7d} outputs  '
                                     f'rss {v.rss[-1][1]:.1f} MiB')
                finally:
                    self._stop.set()
                    stop_processes([v.proc for v in self.variants if v.proc is not None],
                                   10.0)
        return {'variants': self.variants, 'l2': self.l2, 'warmup_s': WARMUP_S * len(
            self.variants)}


# -- analysis -----------------------------------------------------------------------------------


@dataclass
class Result:
    """What one variant did over its measured instants."""

    instants: int
    answered: int
    longest_gap: int
    cpu_us: float
    rss_start: float
    rss_end: float
    rss_max: float
    rss_slope: float  # MiB/min
    other_instant: int  # answers pairing the angles with another instant's contact
    late: int

    @property
    def unanswered(self) -> int:
        """Measured instants without an answer."""
        return self.instants - self.answered


def _answered_ticks(v: Variant, l2: float) -> tuple[set[int], int]:
    """Ticks answered by the outputs, and the answers pairing another instant's contact."""
    done, other = set(), 0
    sent = {tick: (x1, x2) for tick, _, x1, x2 in v.sent}
    for k2_over_l2, theta2, _, echoed, _, prox_flag in v.outputs:
        if v.kind != 'node':
            theta2 = echoed
        if not (theta2 > 0.0 and math.isfinite(theta2)):
            continue
        tick = decode_tick(theta2)
        if tick not in sent or tick in done:
            continue
        done.add(tick)
        x1, x2 = sent[tick]
        if v.kind == 'node' and _other_instant(x1, x2, k2_over_l2, prox_flag, l2):
            other += 1
    return done, other


def _other_instant(x1: float, x2: float, k2_over_l2: float, prox_flag: float,
                   l2: float) -> bool:
    """Whether an answer's contacts differ from the instant's (k2/l2 to 1e-9, proximal)."""
    if math.isnan(x2) != math.isnan(k2_over_l2):
        return True
    if not math.isnan(x2) and abs(min(max(x2, 1e-9 * l2), l2) / l2 - k2_over_l2) > 1e-9:
        return True
    return bool(prox_flag) != (not math.isnan(x1))


def _longest_run(ticks: list[int], done: set[int]) -> int:
    best = run = 0
    for tick in ticks:
        run = 0 if tick in done else run + 1
        best = max(best, run)
    return best


def _rss(samples: list[tuple[float, float]], skip_s: float) -> tuple[float, ...]:
    kept = [(t, m) for t, m in samples if t >= skip_s and math.isfinite(m)] or samples
    if not kept:
        return (math.nan,) * 4
    t = np.array([s[0] for s in kept]) / 60.0
    m = np.array([s[1] for s in kept])
    slope = float(np.polyfit(t, m, 1)[0]) if len(kept) >= 3 else math.nan
    return float(m[0]), float(m[-1]), float(m.max()), slope


def analyse(raw: dict[str, Any]) -> dict[str, Result]:
    """Return the counts, CPU and memory of each variant."""
    results = {}
    for v in raw['variants']:
        done, other = _answered_ticks(v, raw['l2'])
        measured = sorted(v.measured)
        answered = sum(1 for k in measured if k in done)
        start, end, top, slope = _rss(v.rss, raw['warmup_s'] + 5.0)
        results[v.name] = Result(
            instants=len(measured), answered=answered, longest_gap=_longest_run(measured, done),
            cpu_us=v.cpu_s / max(len(measured), 1) * 1e6, rss_start=start, rss_end=end,
            rss_max=top, rss_slope=slope, other_instant=other, late=v.late)
    return results


def rows_from(results: dict[str, Result]) -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring)."""
    base = results.get(BASELINE)
    rows: list[dict[str, Any]] = []
    for name, r in results.items():
        rows.append({'name': f'soak_answered[{name}]', 'value': r.answered, 'unit': 'instants',
                     'baseline': 'instants sent', 'baseline_value': r.instants,
                     'ratio': r.answered / max(r.instants, 1)})
        unanswered = {'name': f'soak_unanswered[{name}]', 'value': r.unanswered,
                      'unit': 'instants'}
        if base is not None and name != BASELINE and base.unanswered == 0:
            unanswered['target'] = 0
        rows += [unanswered,
                 {'name': f'soak_longest_gap[{name}]', 'value': r.longest_gap,
                  'unit': 'instants'}]
        cpu = {'name': f'soak_cpu_per_instant[{name}]', 'value': r.cpu_us, 'unit': 'us'}
        if base is not None and name != BASELINE:
            cpu.update(baseline=f'{BASELINE} CPU per instant', baseline_value=base.cpu_us,
                       ratio=r.cpu_us / base.cpu_us)
            if name.startswith('node:'):
                cpu['target'] = f'ratio <= {CPU_RATIO_TARGET:g}'
        rows.append(cpu)
        rows += [{'name': f'soak_rss_{key}[{name}]', 'value': value, 'unit': 'MiB'}
                 for key, value in (('start', r.rss_start), ('end', r.rss_end),
                                    ('max', r.rss_max))]
        rows.append({'name': f'soak_rss_slope[{name}]', 'value': r.rss_slope,
                     'unit': 'MiB/min', 'target': RSS_SLOPE_TARGET})
        if name.startswith('node:'):
            rows.append({'name': f'soak_other_instant_contact[{name}]',
                         'value': r.other_instant, 'unit': 'answers', 'target': 0})
    return rows


def details(results: dict[str, Result]) -> str:
    """Return one line per variant, for the printed report."""
    lines = ['variant       instants  answered  unanswered  longest_gap  cpu/instant (us)  '
             'rss start/end/max (MiB)  slope (MiB/min)  other_instant  late']
    for name, r in results.items():
        lines.append(f'{name:<12} {r.instants:9d} {r.answered:9d} {r.unanswered:11d} '
                     f'{r.longest_gap:12d} {r.cpu_us:17.1f}  {r.rss_start:6.1f}/{r.rss_end:6.1f}/'
                     f'{r.rss_max:6.1f}     {r.rss_slope:15.3f} {r.other_instant:14d} {r.late:5d}')
    return '\n'.join(lines)


def run() -> list[dict[str, Any]]:
    """Return the benchmark rows (``GSM_SOAK_S`` s per variant, default 300)."""
    return rows_from(analyse(Soak().run()))


def main(argv: list[str] | None = None) -> int:
    """Run the soak and print a table, or serve one node under test (``--serve``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--serve', choices=('pass', 'take', 'node'),
                        help='run one node under test (used by the soak itself)')
    parser.add_argument('--executor', choices=('single', 'events'), default='single')
    parser.add_argument('--domain-id', type=int, default=DOMAIN_ID)
    parser.add_argument('--duration', type=float, default=DURATION_S,
                        help='seconds of 1 kHz load per variant (default: $GSM_SOAK_S or 300)')
    parser.add_argument('--segment', type=float, default=SEGMENT_S,
                        help='seconds of one interleaved segment')
    parser.add_argument('--variants', nargs='+', default=list(DEFAULT_VARIANTS))
    parser.add_argument('--json', metavar='FILE', help='also write the rows as JSON')
    args, rest = parser.parse_known_args(argv)
    if args.serve:
        confine_dds_to_loopback(args.domain_id)
        return serve(args.serve, args.executor, rest)
    from run_all import print_report

    soak = Soak(tuple(args.variants), args.duration, args.segment, args.domain_id)
    print(f'bench_soak: {args.duration:g} s at {RATE_HZ:g} Hz per variant, segments of '
          f'{args.segment:g} s, DDS on 127.0.0.1 domain {args.domain_id}', file=sys.stderr,
          flush=True)
    results = analyse(soak.run())
    print_report(rows_from(results), details(results), args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
