"""End-to-end latency and sample accounting of the live node, against a pass-through node.

What is measured (the ``run()`` rows of ``bench/run_all.py``):

* ``node_latency_p50/p99[<node>, 500 Hz]``: time from the publication of the inputs of one
  instant (two contacts, then the JointState, one header stamp) to the node's publication of
  the ``~/finger/grasp_state`` message that first reflects all three, for the grasp-state
  monitor and for a pass-through node. The p99 row of the monitor has the pass-through p99
  as baseline; ``node_latency_p99_ratio`` is that ratio. Target: <= 1.5.
* ``probe_latency_p50/p99[<node>, 500 Hz]``: the same, up to the probe's callback here (adds
  the output transport and this process's executor, shared by both nodes).
* ``node_cpu_per_tick[<node>, 500 Hz]``: CPU time (user + system, all threads) of the node's
  process per instant (three inputs, three outputs), less sensitive to the machine's load than
  the latency tails.
* ``joint_states_answered[<node>, 1 kHz]``: instants sent at 1 kHz for which an output
  reflecting all three inputs arrived (answered / sent); ``drops_node[1 kHz]``: instants lost
  by the monitor beyond what the pass-through loses at the same rate (target 0);
  ``drops_dds[1 kHz]``: the monitor's losses explained by the transport (the pass-through's
  loss rate).

Design choices:

* Layout. The monitor runs in its own process, exactly as deployed
  (``python -m grasp_state_monitor.ros.node --ros-args --params-file config/set2.yaml`` with an
  80 x 80 plane in a temporary cache). The pass-through runs in its own process too, from this
  file (``python bench/bench_node.py --pass-through``): an rclpy node spun by the monitor's
  own executor loop (:func:`grasp_state_monitor.ros.node.spin`, rclpy's ``EventsExecutor``),
  with the monitor's QoS (best effort in, reliable depth 10 out) and message types; like the
  monitor it answers each finger's instant once, with one Float64MultiArray of 10 values,
  when the JointState and that finger's two contacts of one stamp are in
  (:class:`InstantJoin`): the same inputs, executor and outputs as the monitor, without the
  supervision. (Before, it echoed every input, 1 + 2 N outputs an instant, from
  ``rclpy.spin``'s ``SingleThreadedExecutor``: with three fingers at 1 kHz that measured
  the slower executor and seven publications an instant, and it lost half the instants.)
  The load generator and the probe share this process: a paced loop publishes, a second
  thread spins the probe's subscriptions (reliable, keep all). DDS is confined to 127.0.0.1
  (domain ``BENCH_NODE_DOMAIN_ID``, default 31) before anything creates a participant.
* The two nodes are driven one at a time, on separate topics, in interleaved segments
  (pass-through, monitor, monitor, pass-through at 500 Hz, then the reverse at 1 kHz), so
  that both see the same machine load on average and never compete for the 2 cores. Each
  node gets a 1 s warm-up segment first; each segment starts with a 0.25 s lead-in (not
  measured) and ends with a 0.3 s drain.
* The stream. Table 1 set 2, point contact, a 2 s cycle: 0.8 s of a held two-contact grasp (the
  state of largest min(f1, f2)), then the proximal contact is lost (x = NaN) and the distal
  contact slides for 0.9 s along its contact trajectory (dc constant,
  :class:`~grasp_state_monitor.core.model.trajectory.ContactFamily`, theta1 = phi - beta) from a
  state that slides to the equilibrium locus, and rests there for 0.3 s. The velocity of theta1
  is in the JointState. Per instant the two contacts are published first, then the JointState,
  all with the same header stamp (the send time, CLOCK_REALTIME). Pacing sleeps until the next
  deadline of a fixed grid (perf_counter_ns); a tick later than one period is sent at once and
  the grid restarts from it (no burst of catch-up ticks, as a sensor driver would behave), so the
  achieved rate can be slightly below the nominal one; none is skipped.
* Correlation. grasp_state has no header, but it carries theta2 of the joined joint sample
  bit for bit (float64 all the way). The low 20 bits of the mantissa of theta2 carry the tick
  number (a change below 3e-10 rad). The monitor joins samples by stamp, so the first
  grasp_state carrying tick k is the one computed once the JointState and both contacts of
  instant k are in, whatever order the executor takes them in; before that its updates
  report the previous instant. The pass-through answers with the finger and the header
  stamp of the instant; its tick k completes with its last finger's answer. Both latencies
  are thus
  "inputs of instant k published -> output reflecting all of them published".
* Clocks. The node's publication time is the DDS source timestamp of the output sample
  (``MessageInfo``, CLOCK_REALTIME, stamped by the writer of the node); the receive time of
  the sample here is the DDS reception timestamp. Both are compared with the send time taken
  with ``time.time_ns()`` just before the first publication of the instant. The probe
  latency uses ``time.perf_counter_ns()`` at both ends.
* Counting. The monitor publishes one grasp_state each time the joined time of a finger
  advances (normally once per instant, when the last of its three inputs arrives); the
  pass-through once per finger's instant. An instant counts as answered when an output
  reflecting all three of its inputs arrived. The pass-through at the same rate, with a trivial
  callback, measures what transport and rclpy alone lose; the monitor's losses beyond that
  rate are attributed to the node. (The ``in_lost`` column of the printed details compares
  inputs with outputs, 1 + 2 N against N an instant for both nodes: it is not a loss.)

Several fingers: ``--fingers N`` runs the monitor on N copies of the file's first finger
(named ``finger``, ``finger_2``, ...; each copy's joints, frames and topics are the parameter
table's defaults of its name), one JointState naming all their joints, each finger's two
contacts, the fingers a part of the 2 s cycle apart; an instant is answered by the monitor
when every finger has published an output reflecting it, and by the pass-through (which then
subscribes every finger's contacts) alike. The rows' names end in ``N fingers``. With
``--process-per-finger`` the monitor runs as N processes of one finger each (the same node
name, so the same topics; their CPU summed), the pass-through as one: the rows' names end in
``N fingers, a monitor process each``. ``--high-seconds 600`` makes the 1 kHz segments a
10-minute soak of each node (the same rows; the pass-through's and the monitor's alternate
in 300 s segments).
``node_latency_p99[..., 1000 Hz]`` gives the tail at 1 kHz of the instants each node
answered; ``node_latency_p99[..., 1000 Hz, instants both answered]`` the tail of both over
the measured instants that both answered (each node's k-th instant; target ratio <= 1.0),
and ``instants_both_answered`` how many those are, with each node's count.

Another finger: ``--config FILE`` (default ``config/set2.yaml``) runs the monitor on that
parameter file; its first finger gives the joint names, the frames and the contact topics.
A planar finger (``config/robotiq_2f85.yaml``) gets :class:`PlanarStream` and joint states
in its own names with its input joint first (the Menagerie 2F-85's driver, spring link,
follower), the driver's position from the loop closure and its effort the file's Ta.

Run: ``python bench/bench_node.py`` (about 25 s; ``--json FILE`` writes the rows), or
``python bench/run_all.py node``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator, Sequence
import contextlib
import dataclasses
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import struct
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from grasp_state_monitor.core.march.prediction import (  # noqa: E402
    event_outcome,
    march_state,
    predict,
)
from grasp_state_monitor.core.model.statics import contact_forces  # noqa: E402
from grasp_state_monitor.core.model.trajectory import ContactFamily  # noqa: E402
from grasp_state_monitor.core.outcome import Outcome  # noqa: E402
from grasp_state_monitor.demo.scripted import Sample  # noqa: E402
from grasp_state_monitor.ros.loopback import confine_dds_to_loopback  # noqa: E402
from grasp_state_monitor.supervision import parameters  # noqa: E402
import numpy as np  # noqa: E402

#: ROS domain of the benchmark (outside the test range 40..89 and the demo range 90..101).
DOMAIN_ID = int(os.environ.get('BENCH_NODE_DOMAIN_ID', '31'))
CONFIG = ROOT / 'config' / 'set2.yaml'
#: Plane grid of the monitor under test (cells along k2/l2 and theta2).
PLANE_STEPS = 80
RATE_LOW_HZ = 500.0
RATE_HIGH_HZ = 1000.0
WARMUP_S = 1.0
#: Measured seconds per node at each rate, split over two interleaved segments.
LOW_S = 5.0
HIGH_S = 3.0
LEAD_IN_S = 0.25
DRAIN_S = 0.3
P99_RATIO_TARGET = 1.5
#: Target of the p99 ratio at 1 kHz (issue 18: three fingers at 1 kHz, <= 1.0).
P99_RATIO_TARGET_HIGH = 1.0
#: Low mantissa bits of theta2 that carry the tick number.
SEQ_BITS = 20
SEQ_MASK = (1 << SEQ_BITS) - 1
CYCLE_S = 2.0
HOLD_S = 0.8
SLIDE_S = 0.9
STARTUP_TIMEOUT_S = 60.0

GRASP = 'grasp_state_monitor'
PASS = 'pass_through'
PASS_PREFIX = '/bench_pass_through'
KIND_PROXIMAL, KIND_DISTAL, KIND_JOINTS = 0.0, 1.0, 2.0


def pass_finger(i: int) -> str:
    """Name of the pass-through's i-th finger (0: 'finger')."""
    return 'finger' if i == 0 else f'finger_{i + 1}'


# -- the stream (ROS-free) --------------------------------------------------------------------


def encode_tick(value: float, tick: int) -> float:
    """Return ``value`` (a positive normal float) with ``tick`` in its low mantissa bits."""
    bits = struct.unpack('<q', struct.pack('<d', value))[0]
    return struct.unpack('<d', struct.pack('<q', (bits & ~SEQ_MASK) | (tick & SEQ_MASK)))[0]


def decode_tick(value: float) -> int:
    """Return the tick number carried by a value of :func:`encode_tick`."""
    return struct.unpack('<q', struct.pack('<d', value))[0] & SEQ_MASK


class GraspStream:
    """A realistic grasp of a finger, cyclic: a two-contact hold, then a distal-only slide.

    Args:
        finger: The finger (m, rad, N m).
        shape: Local object shape at the distal contact.
    """

    def __init__(self, finger: Any, shape: Any) -> None:
        self.finger = finger
        lo, hi = finger.theta2_min, finger.theta2_max
        u, th = np.meshgrid(np.linspace(0.2, 0.95, 16),
                            np.linspace(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo), 16))
        k2, th = u.ravel() * finger.l2, th.ravel()
        f1, f2 = contact_forces(finger, 0.5 * finger.l1, k2, th)
        i = int(np.argmax(np.minimum(f1, f2)))
        self.hold = Sample(0.8, float(th[i]), 0.0, 0.5 * finger.l1, float(k2[i]))
        start, best = None, -1.0
        for a, b in zip(k2, th, strict=True):
            p = predict(finger, shape, float(a), float(b))
            if (p.outcome is Outcome.STABLE_EQUILIBRIUM and 0.05 < p.travel < 0.4
                    and p.travel > best):
                start, best = (float(a), float(b), p), p.travel
        if start is None:
            raise RuntimeError('no distal-only state of this finger slides to equilibrium')
        k2s, ths, pred = start
        radius = shape.radius if shape.kind == 'circle' else 0.0
        self.family = ContactFamily(finger.l1, radius)
        dc, beta0 = (float(v) for v in self.family.to_param(np.array(k2s), np.array(ths)))
        beta1 = float(self.family.to_param(np.array(pred.final_k2),
                                           np.array(pred.final_theta2))[1])
        self._dc, self._beta0, self._beta1 = dc, beta0, beta1
        self.slide_outcome = pred.outcome

    def sample(self, t: float) -> Sample:
        """Return the grasp at time ``t`` (s) since the start of the stream."""
        u = t % CYCLE_S
        if u < HOLD_S:
            return self.hold
        s = min((u - HOLD_S) / SLIDE_S, 1.0)
        beta = self._beta0 + (self._beta1 - self._beta0) * s
        k2, th2 = self.family.state_at(self._dc, beta)
        rate = -(self._beta1 - self._beta0) / SLIDE_S if s < 1.0 else 0.0
        return Sample(0.6 + self._beta0 - beta, th2, rate, math.nan, k2)


class PlanarStream:
    """A realistic grasp of a planar finger (e.g. the 2F-85), cyclic: a distal-only slide.

    The finger's springs act at the joints and its contacts are distal-only in encompassing
    mode, so the cycle is a rest at the equilibrium where a slide ends (HOLD_S, the proximal
    contact absent), a slide from a start that ends there (SLIDE_S, along the start's contact
    trajectory of the fixed object: dc and phi = theta1 + beta constant, beta interpolated
    between the start and the predicted end, as in a real slide), and the rest again. The start is
    the state of a grid, with theta2 > 0 throughout, whose predicted slide to the equilibrium
    locus is the longest under 0.4 rad of theta1, frictionless: with the pads' friction
    (0.6 for the 2F-85) nearly every state is held where it is and its prediction ends at
    once, so the benchmark runs the node frictionless (``-p NAME.model.friction:=0.0``) and
    every instant of the slide marches to the locus, the hot path's worst case.

    Args:
        finger: The planar finger (m, rad, N m).
        radius: Radius of the object at the distal contact (m), 0 for a point.
    """

    def __init__(self, finger: Any, radius: float = 0.0) -> None:
        self.finger = finger = dataclasses.replace(finger, friction=0.0)
        best: tuple[float, tuple[float, ...], tuple[float, ...]] | None = None
        for th1 in np.linspace(finger.theta1_min + 0.05, finger.theta1_max - 0.05, 8):
            for u in np.linspace(0.3, 0.9, 7):
                for th2 in np.linspace(0.1, finger.theta2_max - 0.05, 8):
                    state = (float(th1), float(u * finger.l2), float(th2))
                    m = march_state(finger, state[1], state[2], theta1=state[0], radius=radius)
                    end = (m.final_theta1, m.final_k2, m.final_theta2)
                    if (event_outcome(m.event, m.theta2_direction) is Outcome.STABLE_EQUILIBRIUM
                            and 0.05 < m.travel < 0.4 and end[2] > 0.05
                            and (best is None or m.travel > best[0])):
                        best = (m.travel, state, end)
        if best is None:
            raise RuntimeError('no distal-only state of this finger slides to equilibrium')
        _, self._start, self._end = best
        self.radius = radius
        dc, beta = (float(v) for v in finger.trajectory(self._start[1], self._start[2], radius))
        self._path = (dc, beta, self._start[0] + beta)   # dc (m), start beta, phi (rad)
        self.slide_outcome = Outcome.STABLE_EQUILIBRIUM

    def sample(self, t: float) -> Sample:
        """Return the grasp at time ``t`` (s) since the start of the stream.

        ``Sample.theta1`` is theta1 here (not the paper's phi), ``x1`` is NaN.
        """
        u = t % CYCLE_S
        s = min(max((u - HOLD_S) / SLIDE_S, 0.0), 1.0) if u >= HOLD_S else 1.0
        dc, beta0, phi = self._path
        beta = beta0 + (phi - self._end[0] - beta0) * s
        k2, th2 = (float(v) for v in self.finger.trajectory_state(dc, beta, self.radius))
        th1 = phi - beta
        rate = (self._end[0] - self._start[0]) / SLIDE_S if 0.0 < s < 1.0 else 0.0
        return Sample(th1, th2, rate, math.nan, k2)

    def proximal_joint(self, theta1: float) -> float:
        """Return the proximal joint's coordinate (the robot's, rad) at theta1."""
        return float(self.finger.proximal_map.joint(theta1))

    def input_angle(self, theta1: float, theta2: float) -> float:
        """Return the input joint's coordinate (the robot's, rad) at (theta1, theta2)."""
        theta_a = float(self.finger.transmission.theta_a(theta1, theta2))
        return float(self.finger.input_map.joint(theta_a))


# -- the pass-through node (its own process) --------------------------------------------------


class InstantJoin:
    """The pass-through's join: which fingers an input completes (ROS-free).

    A finger's instant is complete once the JointState and its two contacts of one header
    stamp (ns) are in, in any order; each completes once. Only the latest
    :attr:`KEPT` stamps are remembered (an input lost by the transport leaves its instant
    incomplete).

    >>> join = InstantJoin(2)
    >>> join.contact(0, 5), join.contact(0, 5), join.joints(5), join.contact(1, 5)
    ([], [], [0], [])
    >>> join.contact(1, 5)
    [1]
    """

    KEPT = 256

    def __init__(self, fingers: int) -> None:
        self.fingers = fingers
        self._seen: dict[int, list[int]] = {}     # stamp -> inputs in, per finger

    def _counts(self, stamp: int) -> list[int]:
        counts = self._seen.get(stamp)
        if counts is None:
            counts = self._seen[stamp] = [0] * self.fingers
            if len(self._seen) > self.KEPT:
                del self._seen[next(iter(self._seen))]
        return counts

    def contact(self, finger: int, stamp: int) -> list[int]:
        """Count a contact of ``finger``; return ``[finger]`` if it completes its instant."""
        counts = self._counts(stamp)
        counts[finger] += 1
        return [finger] if counts[finger] == 3 else []

    def joints(self, stamp: int) -> list[int]:
        """Count the JointState (every finger's); return the fingers it completes."""
        counts = self._counts(stamp)
        done = []
        for finger in range(self.fingers):
            counts[finger] += 1
            if counts[finger] == 3:
                done.append(finger)
        return done


def pass_through_main(domain_id: int, prefix: str, fingers: int = 1) -> int:
    """Run the pass-through node of ``fingers`` fingers until SIGINT/SIGTERM (module doc)."""
    confine_dds_to_loopback(domain_id)
    from geometry_msgs.msg import PointStamped
    from grasp_state_monitor.ros.node import INPUT_QOS, spin, STREAM_QOS
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

    class PassThrough(Node):
        """Subscribe like the monitor; answer each finger's instant with one message."""

        def __init__(self) -> None:
            super().__init__('bench_pass_through')
            self._pub = self.create_publisher(Float64MultiArray, f'{prefix}/finger/grasp_state',
                                              STREAM_QOS)
            self._layout = MultiArrayLayout(
                dim=[MultiArrayDimension(label='finger,stamp_sec,stamp_nanosec,value', size=10,
                                         stride=10)], data_offset=0)
            self._join = InstantJoin(fingers)
            self.create_subscription(JointState, f'{prefix}/joint_states', self._on_joints,
                                     INPUT_QOS)
            for i in range(fingers):
                for which in ('proximal', 'distal'):
                    self.create_subscription(
                        PointStamped, f'{prefix}/{pass_finger(i)}/contact/{which}',
                        lambda msg, f=i: self._answer(self._join.contact(f, _ns(msg)),
                                                      msg.header.stamp, msg.point.x),
                        INPUT_QOS)

        def _on_joints(self, msg: JointState) -> None:
            self._answer(self._join.joints(_ns(msg)), msg.header.stamp, msg.position[1])

        def _answer(self, complete: list[int], stamp: Any, value: float) -> None:
            for finger in complete:
                self._pub.publish(Float64MultiArray(
                    layout=self._layout,
                    data=[float(finger), float(stamp.sec), float(stamp.nanosec), value, 0.0,
                          0.0, 0.0, 0.0, 0.0, 0.0]))

    def _ns(msg: Any) -> int:
        return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

    node = None
    try:
        rclpy.init(args=sys.argv)
        node = PassThrough()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- the probe (this process) -----------------------------------------------------------------


@dataclass
class Segment:
    """One streaming period of one node."""

    node: str
    rate_hz: float
    duration_s: float
    measured: bool
    first_tick: int = 0
    measured_tick: int = 0
    end_tick: int = 0
    cpu_s: float = math.nan
    wall_s: float = math.nan
    late_ticks: int = 0
    records: list[tuple[int, int, int, int, float, float, float, int]] = field(
        default_factory=list)


@dataclass
class Target:
    """The probe's side of one node under test: publishers, sends, received outputs."""

    name: str
    pids: tuple[int, ...]
    pubs: dict[str, Any]
    sends: dict[int, tuple[int, int]] = field(default_factory=dict)  # tick -> (rt ns, pc ns)
    tick: int = 0
    current: Segment | None = None
    subs: list[Any] = field(default_factory=list)


@contextlib.contextmanager
def probe_node(name: str) -> Iterator[tuple[Any, threading.Thread]]:
    """Yield a node ``name`` of an rclpy context of its own and its spinner thread.

    The thread (:func:`spin_until_shutdown`, a daemon) is not started; on leaving, the
    executor, the node and the context are shut down.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    context = Context()
    rclpy.init(args=[], context=context)
    executor = SingleThreadedExecutor(context=context)
    node = rclpy.create_node(name, context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=spin_until_shutdown, args=(executor, context),
                               daemon=True)
    try:
        yield node, spinner
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def stop_processes(procs: Sequence[Any], timeout_s: float) -> None:
    """Interrupt (SIGINT) the processes still running; kill those not ended in ``timeout_s``."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(2)
    for proc in procs:
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def publish_contacts(pubs: dict[str, Any], contacts: dict[str, Any], stamp: Any, x1: float,
                     x2: float) -> None:
    """Publish the proximal (``x1``) and distal (``x2``) contact messages stamped ``stamp``."""
    for which, x in (('proximal', x1), ('distal', x2)):
        msg = contacts[which]
        msg.header.stamp = stamp
        msg.point.x = x
        pubs[which].publish(msg)


def spin_until_shutdown(executor: Any, context: Any) -> None:
    """Spin ``executor`` until its rclpy ``context`` shuts down (a spinner thread's body)."""
    from rclpy.executors import ExternalShutdownException

    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (ExternalShutdownException, RuntimeError):
        pass


def process_cpu_s(*pids: int) -> float:
    """User + system CPU time (s) of processes so far, summed."""
    total = 0
    for pid in pids:
        with open(f'/proc/{pid}/stat', encoding='ascii') as fh:
            fields = fh.read().rsplit(')', 1)[1].split()
        total += int(fields[11]) + int(fields[12])
    return total / os.sysconf('SC_CLK_TCK')


def _schedule(high_s: float = HIGH_S) -> list[Segment]:
    low, high = LOW_S / 2, high_s / 2
    return [Segment(PASS, RATE_LOW_HZ, WARMUP_S, False),
            Segment(GRASP, RATE_LOW_HZ, WARMUP_S, False),
            Segment(PASS, RATE_LOW_HZ, low, True), Segment(GRASP, RATE_LOW_HZ, low, True),
            Segment(GRASP, RATE_LOW_HZ, low, True), Segment(PASS, RATE_LOW_HZ, low, True),
            Segment(GRASP, RATE_HIGH_HZ, high, True), Segment(PASS, RATE_HIGH_HZ, high, True),
            Segment(PASS, RATE_HIGH_HZ, high, True), Segment(GRASP, RATE_HIGH_HZ, high, True)]


class Bench:
    """Start both nodes, stream the grasp to each in turn and collect what comes back."""

    def __init__(self, domain_id: int = DOMAIN_ID, node_cmd: list[str] | None = None,
                 log: Callable[[str], None] | None = None, config_file: Path = CONFIG,
                 fingers: int = 1, per_finger: bool = False, high_s: float = HIGH_S) -> None:
        self.domain_id = domain_id
        self.fingers = fingers
        #: One monitor process per finger (each with a parameter file of its finger alone).
        self.per_finger = per_finger and fingers > 1
        self.node_cmd = node_cmd or [sys.executable, '-m', 'grasp_state_monitor.ros.node']
        self.log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        self.config_path = Path(config_file).resolve()
        config = parameters.config_from_files([self.config_path])
        self.settings = config.monitor.fingers[0]
        name = self.settings.name
        #: The monitor's fingers: the file's first, and copies of it (its joints and topics
        #: named after each copy, the parameter table's defaults).
        self.names = [name] + [f'{name}_{i + 1}' for i in range(1, fingers)]
        planar = self.settings.planar
        shape = self.settings.shape
        self.stream: GraspStream | PlanarStream = (
            GraspStream(self.settings.finger, shape) if planar is None else
            PlanarStream(planar, shape.radius if shape.kind == 'circle' else 0.0))
        self.joint_topic = '/' + config.joint_states_topic.lstrip('/')
        self.segments = _schedule(high_s)

    # processes
    def _params_file(self, tmp: Path, names: Sequence[str]) -> Path:
        """Return a parameter file of the monitor's fingers ``names``: copies of the first."""
        if list(names) == self.names[:1]:
            return self.config_path
        import copy

        import yaml

        document = yaml.safe_load(self.config_path.read_text())
        values = next(iter(document.values()))['ros__parameters']
        first = values.pop(self.names[0])
        values['fingers'] = list(names)
        for name in names:
            values[name] = copy.deepcopy(first)
        path = tmp / f'fingers_{"_".join(names)}.yaml'
        path.write_text(yaml.safe_dump(document))
        return path

    def _monitor_cmds(self, tmp: Path, cache: Path) -> dict[str, list[str]]:
        """Return the monitor's command lines: one, or one per finger (``per_finger``)."""
        groups = [[n] for n in self.names] if self.per_finger else [self.names]
        cmds = {}
        for group in groups:
            cmd = [*self.node_cmd, '--ros-args', '--params-file',
                   str(self._params_file(tmp, group)),
                   '-p', f'plane.k2_steps:={PLANE_STEPS}',
                   '-p', f'plane.theta2_steps:={PLANE_STEPS}',
                   '-p', f'plane.cache_dir:={cache}']
            if isinstance(self.stream, PlanarStream):
                cmd += ['-p', f'{group[0]}.model.friction:=0.0']     # see PlanarStream
            cmds[GRASP if len(groups) == 1 else f'{GRASP}-{group[0]}'] = cmd
        return cmds

    def _start(self, tmp: Path) -> dict[str, subprocess.Popen[bytes]]:
        cache = tmp / 'plane_cache'
        cache.mkdir()
        pass_cmd = [sys.executable, str(Path(__file__).resolve()), '--pass-through',
                    '--domain-id', str(self.domain_id), '--fingers', str(self.fingers)]
        procs = {}
        for key, cmd in (*self._monitor_cmds(tmp, cache).items(), (PASS, pass_cmd)):
            out = open(tmp / f'{key}.log', 'wb')  # noqa: SIM115 (closed with the process)
            procs[key] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                          cwd=str(ROOT), env=os.environ.copy())
            out.close()
        first = self.settings
        grasp = {'joints': self.joint_topic, 'out': [
            f'/{parameters.NODE_NAME}/{n}/grasp_state' for n in self.names]}
        passing = {'joints': f'{PASS_PREFIX}/joint_states',
                   'out': [f'{PASS_PREFIX}/finger/grasp_state']}
        for i, n in enumerate(self.names):
            for which in ('proximal', 'distal'):
                topic = first.topic(which) if i == 0 else f'{n}/contact/{which}'
                grasp[(which, i)] = '/' + topic.lstrip('/')
                passing[(which, i)] = f'{PASS_PREFIX}/{pass_finger(i)}/contact/{which}'
        self.topics = {GRASP: grasp, PASS: passing}
        return procs

    def run(self) -> dict[str, Any]:
        """Run the whole benchmark; return the raw results (see :func:`analyse`)."""
        confine_dds_to_loopback(self.domain_id)
        with tempfile.TemporaryDirectory(prefix='bench_node_') as tmp_name:
            tmp = Path(tmp_name)
            procs = self._start(tmp)
            with probe_node('bench_node_probe') as (node, spinner):
                try:
                    targets = self._targets(node, procs)
                    spinner.start()
                    self._wait_ready(targets, procs, tmp)
                    self._stream(targets)
                    time.sleep(DRAIN_S)
                finally:
                    stop_processes(list(procs.values()), 5.0)
            logs = {key: (tmp / f'{key}.log').read_text(errors='replace') for key in procs}
        return {'segments': self.segments, 'targets': targets, 'logs': logs,
                'fingers': self.fingers}

    def _targets(self, node: Any, procs: dict[str, Any]) -> dict[str, Target]:
        from geometry_msgs.msg import PointStamped
        from rclpy.qos import (
            HistoryPolicy,
            qos_profile_sensor_data,
            QoSProfile,
            ReliabilityPolicy,
        )
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        probe_qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL,
                               reliability=ReliabilityPolicy.RELIABLE)
        targets = {}
        for key in (GRASP, PASS):
            topics = self.topics[key]
            pubs: dict[Any, Any] = {'joints': node.create_publisher(
                JointState, topics['joints'], qos_profile_sensor_data)}
            for i in range(self.fingers):
                for which in ('proximal', 'distal'):
                    pubs[(which, i)] = node.create_publisher(PointStamped, topics[(which, i)],
                                                             qos_profile_sensor_data)
            target = Target(key, tuple(p.pid for k, p in procs.items()
                                       if k.partition('-')[0] == key), pubs)

            def on_output(msg: Any, info: dict[str, Any], t: Target = target,
                          finger: int = 0) -> None:
                now = time.perf_counter_ns()
                segment = t.current
                if segment is not None:
                    data = msg.data
                    segment.records.append(
                        (now, info['source_timestamp'], info['received_timestamp'],
                         info['publication_sequence_number'], data[0], data[1], data[2],
                         finger))

            target.subs = [node.create_subscription(
                Float64MultiArray, topic,
                lambda m, i, f=f, record=on_output: record(m, i, finger=f), probe_qos)
                for f, topic in enumerate(topics['out'])]
            targets[key] = target
        return targets

    def _wait_ready(self, targets: dict[str, Target], procs: dict[str, Any],
                    tmp: Path) -> None:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while True:
            ready = all(p.get_subscription_count() >= 1 for t in targets.values()
                        for p in t.pubs.values())
            ready = ready and all(sub.get_publisher_count() >= 1 for t in targets.values()
                                  for sub in t.subs)
            if ready:
                break
            for key, proc in procs.items():
                if proc.poll() is not None:
                    text = (tmp / f'{key}.log').read_text(errors='replace')
                    raise RuntimeError(f'{key} exited with {proc.returncode}: {text[-2000:]}')
            if time.monotonic() > deadline:
                raise RuntimeError('nodes not discovered within '
                                   f'{STARTUP_TIMEOUT_S:g} s')
            time.sleep(0.05)
        time.sleep(0.5)  # let the matched endpoints settle (reliable handshakes)

    def _stream(self, targets: dict[str, Target]) -> None:
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState

        s = self.settings
        planar = self.stream if isinstance(self.stream, PlanarStream) else None
        # A planar finger's joint states carry its input joint first, with the effort that is
        # the live Ta (the Menagerie 2F-85's order: driver, spring link, follower).
        names = [s.proximal_joint, s.distal_joint]
        if planar is not None and s.actuator_joint:
            names = [s.actuator_joint, *names]
        if planar is not None and self.fingers > 1:
            raise ValueError('several fingers: paper fingers only (a planar stream has one)')
        # The copies' joints and frames: the parameter table's defaults of their names.
        for n in self.names[1:]:
            names += [f'{n}_joint_1', f'{n}_joint_2']
        joints = JointState(name=names)
        torque = s.planar.actuator.torque if s.planar is not None else 0.0
        contacts = []
        for i, n in enumerate(self.names):
            found = {}
            for which in ('proximal', 'distal'):
                found[which] = PointStamped()
                found[which].header.frame_id = (s.frame(which) if i == 0
                                                else f'{n}_{which}_link')
            contacts.append(found)
        t_start = time.perf_counter_ns()
        for segment in self.segments:
            target = targets[segment.node]
            target.current = segment
            period_ns = int(1e9 / segment.rate_hz)
            lead = int(LEAD_IN_S * segment.rate_hz) if segment.measured else 0
            count = lead + round(segment.duration_s * segment.rate_hz)
            segment.first_tick = target.tick
            segment.measured_tick = target.tick + lead
            cpu0, wall0 = process_cpu_s(*target.pids), time.perf_counter_ns()
            pubs, sends = target.pubs, target.sends
            next_ns = time.perf_counter_ns()
            for _ in range(count):
                now = time.perf_counter_ns()
                if now < next_ns:
                    time.sleep((next_ns - now) * 1e-9)
                elif now - next_ns > period_ns:
                    segment.late_ticks += 1
                    next_ns = now  # re-anchor the grid: no burst of catch-up ticks
                next_ns += period_ns
                tick = target.tick
                target.tick += 1
                elapsed = (time.perf_counter_ns() - t_start) * 1e-9
                # The fingers a part of the cycle apart: not all in the same phase at once.
                samples = [self.stream.sample(elapsed + i * CYCLE_S / self.fingers)
                           for i in range(self.fingers)]
                sample = samples[0]
                rt_ns, pc_ns = time.time_ns(), time.perf_counter_ns()
                stamp = joints.header.stamp
                stamp.sec, stamp.nanosec = divmod(rt_ns, 1_000_000_000)
                for i, one in enumerate(samples):
                    publish_contacts({w: pubs[(w, i)] for w in ('proximal', 'distal')},
                                     contacts[i], stamp, one.x1, one.x2)
                theta2 = encode_tick(sample.theta2, tick)
                if self.fingers > 1:
                    joints.position = [v for one in samples
                                       for v in (one.theta1, encode_tick(one.theta2, tick))]
                    joints.velocity = [v for one in samples for v in (one.theta1_rate, 0.0)]
                elif len(names) == 3 and planar is not None:
                    joints.position = [planar.input_angle(sample.theta1, sample.theta2),
                                       planar.proximal_joint(sample.theta1), theta2]
                    joints.velocity = [0.0, sample.theta1_rate, 0.0]
                    joints.effort = [torque, math.nan, math.nan]
                else:
                    joints.position = [sample.theta1, theta2]
                    joints.velocity = [sample.theta1_rate, 0.0]
                pubs['joints'].publish(joints)
                sends[tick] = (rt_ns, pc_ns)
            segment.end_tick = target.tick
            time.sleep(DRAIN_S)
            segment.cpu_s = process_cpu_s(*target.pids) - cpu0
            segment.wall_s = (time.perf_counter_ns() - wall0) * 1e-9
            target.current = None
            self.log(f'  {segment.node:<20} {segment.rate_hz:6.0f} Hz  '
                     f'{segment.end_tick - segment.first_tick:5d} ticks  '
                     f'{len(segment.records):5d} outputs  late {segment.late_ticks}')


# -- analysis ---------------------------------------------------------------------------------


@dataclass
class Result:
    """Latencies (us) and counts of one node at one rate, over its measured segments."""

    latency_us: list[float] = field(default_factory=list)     # send -> node publishes
    probe_us: list[float] = field(default_factory=list)       # send -> probe callback
    ticks: int = 0
    inputs: int = 0
    published: int = 0
    received: int = 0
    answered: int = 0          # JointStates that produced an output
    by_tick: dict[int, float] = field(default_factory=dict)   # measured tick -> latency us
    cpu_s: float = 0.0
    wall_s: float = 0.0
    late_ticks: int = 0

    @property
    def input_losses(self) -> int:
        """Inputs that the node did not process (transport or its reader queue)."""
        return self.inputs - self.published

    @property
    def output_losses(self) -> int:
        """Outputs published but not received here."""
        return self.published - self.received


def _completions(node: str, segment: Segment,
                 fingers: int = 1) -> dict[int, tuple[int, int, int]]:
    """Tick -> (probe ns, source ns, reception ns) of the output completing that tick.

    The monitor completes a tick with the first output reflecting it of its last finger;
    the pass-through with the first answer of its last finger (each finger answers once,
    see :class:`InstantJoin`).
    """
    done: dict[int, tuple[int, int, int]] = {}
    if node == GRASP:
        answered: dict[int, set[int]] = {}
        for now, src, rcv, _, _, theta2, _, finger in segment.records:
            if theta2 > 0.0 and math.isfinite(theta2):
                tick = decode_tick(theta2)
                got = answered.setdefault(tick, set())
                if finger not in got:
                    got.add(finger)
                    if len(got) == fingers:
                        done[tick] = (now, src, rcv)
        return done
    seen: dict[int, set[float]] = {}
    for now, src, rcv, _, finger_code, sec, nsec, _ in segment.records:
        key = int(sec) * 1_000_000_000 + int(nsec)
        got = seen.setdefault(key, set())
        if finger_code not in got:
            got.add(finger_code)
            if len(got) == fingers:
                done[key] = (now, src, rcv)
    return done


def analyse(raw: dict[str, Any]) -> dict[tuple[str, float], Result]:
    """Latencies and counts of each node at each rate."""
    targets: dict[str, Target] = raw['targets']
    fingers = raw.get('fingers', 1)
    results: dict[tuple[str, float], Result] = {}
    last_seq: dict[tuple[str, int], int] = {}
    for segment in raw['segments']:
        target = targets[segment.node]
        published = 0
        for finger in range(len(target.subs) or 1):    # one writer per output topic
            seqs = [r[3] for r in segment.records if r[7] == finger]
            before = last_seq.get((segment.node, finger), 0)
            top = max(seqs, default=before)
            published += top - before
            last_seq[(segment.node, finger)] = top
        if not segment.measured:
            continue
        res = results.setdefault((segment.node, segment.rate_hz), Result())
        done = _completions(segment.node, segment, fingers)
        ticks = range(segment.first_tick, segment.end_tick)
        res.ticks += len(ticks)
        res.inputs += (1 + 2 * fingers) * len(ticks)
        res.published += published
        res.received += len(segment.records)
        res.cpu_s += segment.cpu_s
        res.wall_s += segment.wall_s
        res.late_ticks += segment.late_ticks
        if segment.node == GRASP:
            res.answered += sum(1 for k in ticks if k in done)
        else:
            res.answered += sum(1 for k in ticks if target.sends[k][0] in done)
        for k in range(segment.measured_tick, segment.end_tick):
            rt_ns, pc_ns = target.sends[k]
            key = k if segment.node == GRASP else rt_ns
            if key in done:
                now, src, _ = done[key]
                res.latency_us.append((src - rt_ns) * 1e-3)
                res.by_tick[k] = res.latency_us[-1]
                res.probe_us.append((now - pc_ns) * 1e-3)
    return results


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def rows_from(results: dict[tuple[str, float], Result],
              fingers: int = 1, per_finger: bool = False) -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring); names tell several fingers."""
    rows = _rows(results)
    if fingers > 1:
        tag = f'{fingers} fingers' + (', a monitor process each' if per_finger else '')
        for row in rows:
            row['name'] = row['name'].replace(' Hz]', f' Hz, {tag}]')
    return rows


def _rows(results: dict[tuple[str, float], Result]) -> list[dict[str, Any]]:
    lo, hi = RATE_LOW_HZ, RATE_HIGH_HZ
    g, p = results[(GRASP, lo)], results[(PASS, lo)]
    rows: list[dict[str, Any]] = []
    for kind, attr in (('node_latency', 'latency_us'), ('probe_latency', 'probe_us')):
        gv, pv = getattr(g, attr), getattr(p, attr)
        p99_g, p99_p = _pct(gv, 99), _pct(pv, 99)
        rows += [
            {'name': f'{kind}_p50[{PASS}, {lo:g} Hz]', 'value': _pct(pv, 50), 'unit': 'us'},
            {'name': f'{kind}_p99[{PASS}, {lo:g} Hz]', 'value': p99_p, 'unit': 'us'},
            {'name': f'{kind}_p50[{GRASP}, {lo:g} Hz]', 'value': _pct(gv, 50), 'unit': 'us',
             'baseline': f'{PASS} p50', 'baseline_value': _pct(pv, 50),
             'ratio': _pct(gv, 50) / _pct(pv, 50)},
            {'name': f'{kind}_p99[{GRASP}, {lo:g} Hz]', 'value': p99_g, 'unit': 'us',
             'baseline': f'{PASS} p99', 'baseline_value': p99_p, 'ratio': p99_g / p99_p},
        ]
        if kind == 'node_latency':
            rows.append({'name': f'{kind}_p99_ratio[{GRASP} / {PASS}, {lo:g} Hz]',
                         'value': p99_g / p99_p, 'unit': '', 'target': P99_RATIO_TARGET})
    cpu_g, cpu_p = g.cpu_s / g.ticks * 1e6, p.cpu_s / p.ticks * 1e6
    rows += [
        {'name': f'node_cpu_per_tick[{PASS}, {lo:g} Hz]', 'value': cpu_p, 'unit': 'us'},
        {'name': f'node_cpu_per_tick[{GRASP}, {lo:g} Hz]', 'value': cpu_g, 'unit': 'us',
         'baseline': f'{PASS} CPU per tick', 'baseline_value': cpu_p, 'ratio': cpu_g / cpu_p},
    ]
    gh, ph = results[(GRASP, hi)], results[(PASS, hi)]
    p99_g, p99_p = _pct(gh.latency_us, 99), _pct(ph.latency_us, 99)
    rows += [
        {'name': f'node_latency_p99[{PASS}, {hi:g} Hz]', 'value': p99_p, 'unit': 'us'},
        {'name': f'node_latency_p99[{GRASP}, {hi:g} Hz]', 'value': p99_g, 'unit': 'us',
         'baseline': f'{PASS} p99', 'baseline_value': p99_p, 'ratio': p99_g / p99_p,
         'target': f'ratio <= {P99_RATIO_TARGET_HIGH:g}'},
    ]
    rows += _common_rows(gh, ph, hi)
    for name, res in ((PASS, ph), (GRASP, gh)):
        row = {'name': f'joint_states_answered[{name}, {hi:g} Hz]', 'value': res.answered,
               'unit': 'msgs', 'baseline': 'JointStates sent', 'baseline_value': res.ticks,
               'ratio': res.answered / res.ticks}
        if name == GRASP:
            row['target'] = 'ratio >= 1'
        rows.append(row)
    # An instant is lost if no output reflects all three of its inputs. The pass-through's
    # loss rate at the same rate is what transport and rclpy lose; beyond it, the node.
    transport_rate = (ph.ticks - ph.answered) / ph.ticks
    expected = round(transport_rate * gh.ticks)
    lost = gh.ticks - gh.answered
    node_drops = max(lost - expected, 0)
    dds_drops = min(lost, expected)
    rows.append({'name': f'drops_node[{GRASP}, {hi:g} Hz]', 'value': node_drops,
                 'unit': 'instants', 'baseline': f'{PASS} loss rate x instants',
                 'baseline_value': expected, 'target': 0})
    rows.append({'name': f'drops_dds[{GRASP}, {hi:g} Hz]', 'value': dds_drops,
                 'unit': 'instants', 'baseline': 'instants sent', 'baseline_value': gh.ticks})
    return rows


def _common_rows(g: Result, p: Result, rate: float) -> list[dict[str, Any]]:
    """Return the p99 of both nodes over the measured instants both answered, and shares.

    Each node's ticks are numbered in its own stream, whose segments have the same lengths
    in the same order: tick k is the k-th instant sent to either node. A node that loses
    its slowest instants would otherwise have a p99 over an easier set.
    """
    common = sorted(g.by_tick.keys() & p.by_tick.keys())
    p99_g = _pct([g.by_tick[k] for k in common], 99)
    p99_p = _pct([p.by_tick[k] for k in common], 99)
    shares = {name: len(r.by_tick) for name, r in ((PASS, p), (GRASP, g))}
    measured = max(len(g.by_tick.keys() | p.by_tick.keys()), 1)
    tag = f'{rate:g} Hz, instants both answered'
    return [
        {'name': f'node_latency_p99[{PASS}, {tag}]', 'value': p99_p, 'unit': 'us'},
        {'name': f'node_latency_p99[{GRASP}, {tag}]', 'value': p99_g, 'unit': 'us',
         'baseline': f'{PASS} p99, same instants', 'baseline_value': p99_p,
         'ratio': p99_g / p99_p, 'target': f'ratio <= {P99_RATIO_TARGET_HIGH:g}'},
        {'name': f'instants_both_answered[{rate:g} Hz]', 'value': len(common),
         'unit': 'instants', 'baseline': f'measured instants answered by either '
         f'({PASS} {shares[PASS]}, {GRASP} {shares[GRASP]})', 'baseline_value': measured,
         'ratio': len(common) / measured},
    ]


def details(results: dict[tuple[str, float], Result]) -> str:
    """Return the counts, CPU load and latency tails of each node, for the printed report."""
    lines = ['node                  rate   ticks  inputs  published  received  answered  '
             'in_lost  out_lost  late  node_cpu  p50/p99/max to node publish (us)']
    for (name, rate), r in sorted(results.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        lat = r.latency_us
        lines.append(
            f'{name:<20} {rate:5.0f} {r.ticks:7d} {r.inputs:7d} {r.published:10d} '
            f'{r.received:9d} {r.answered:9d} {r.input_losses:8d} {r.output_losses:9d} '
            f'{r.late_ticks:5d} {r.cpu_s / r.wall_s:8.0%}  '
            f'{_pct(lat, 50):.0f}/{_pct(lat, 99):.0f}/{max(lat, default=math.nan):.0f}')
    return '\n'.join(lines)


def run(domain_id: int = DOMAIN_ID, fingers: int = 1) -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring)."""
    return rows_from(analyse(Bench(domain_id, fingers=fingers).run()), fingers)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a table, or run the pass-through node."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--pass-through', action='store_true',
                        help='run the pass-through node (used by the benchmark itself)')
    parser.add_argument('--domain-id', type=int, default=DOMAIN_ID)
    parser.add_argument('--json', metavar='FILE', help='also write the rows as JSON')
    parser.add_argument('--node-cmd', nargs='+', default=None,
                        help='command starting the monitor (default: python -m '
                             'grasp_state_monitor.ros.node); --ros-args ... is appended')
    parser.add_argument('--fingers', type=int, default=1, metavar='N',
                        help="fingers of the monitor (copies of the file's first; 1 kHz of "
                             'each, one JointState naming them all) and of the pass-through')
    parser.add_argument('--process-per-finger', action='store_true',
                        help='with --fingers N: N monitor processes, one finger each (the '
                             "node's name and topics unchanged), against one pass-through")
    parser.add_argument('--high-seconds', type=float, default=HIGH_S, metavar='S',
                        help='seconds of the 1 kHz stream for each node, in two segments '
                             f'(default {HIGH_S:g}; 600: a 10-minute soak of each)')
    parser.add_argument('--config', type=Path, default=CONFIG, metavar='FILE',
                        help='parameter file of the monitor (default: config/set2.yaml); its '
                             'first finger gives the joint names and contact topics')
    args, _ = parser.parse_known_args(argv)
    if args.pass_through:
        return pass_through_main(args.domain_id, PASS_PREFIX, args.fingers)
    from run_all import print_report

    bench = Bench(args.domain_id, args.node_cmd, config_file=args.config, fingers=args.fingers,
                  per_finger=args.process_per_finger, high_s=args.high_seconds)
    print(f'bench_node: {args.config.name}, slide outcome {bench.stream.slide_outcome}, '
          f'DDS on 127.0.0.1 domain {args.domain_id}', file=sys.stderr, flush=True)
    results = analyse(bench.run())
    print_report(rows_from(results, args.fingers, bench.per_finger), details(results),
                 args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
