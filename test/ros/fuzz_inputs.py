"""Hostile inputs for the grasp-state monitor, published from a process of their own.

Run by ``test_fuzz.py``::

    python test/ros/fuzz_inputs.py --domain-id 57 --seed 1 --steps 1000 --exclude huge_angle

It waits until the node's subscriptions are matched, sends valid instants for a short warm-up
(so that every stream has an accepted sample), then ``--steps`` steps of a seeded random
mix of hostile messages and valid instants (the two contacts and the JointState of one stamp),
in bursts, each followed by a valid instant whose answer it awaits, and prints one JSON line:
how many messages of each class it sent, how many awaited instants were answered.

Each class of :data:`CLASSES` has exactly one fault (or none), so its expected effect on the
node is known: the problem kind it must be counted as, :data:`ANY` (it must be counted, under
a kind not fixed yet), :data:`HARMLESS` (it must not be counted) or :data:`AMBIGUOUS` (it may
be counted, at most once). There is no class with an unset (zero) stamp: the node replaces
it by its clock time, after which every sample of the stream stamped earlier is rightly
rejected, so that its effect has no bound. Angles are in rad, contact locations in the
finger's length unit (Table 1 set 2: l1 = 1, l2 = 2/3, 0 <= theta2 <= pi/2), stamps in s.
"""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Callable
import json
import math
from pathlib import Path
import random
import sys
import time
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from grasp_state_monitor.ros.loopback import confine_dds_to_loopback  # noqa: E402

#: Effect: must be counted in the inputs status, under a kind still to be decided.
ANY = '*'
#: Effect: accepted, never counted.
HARMLESS = ''
#: Effect: may be counted (at most once per message), e.g. it makes a later sample older.
AMBIGUOUS = '?'

L1, L2 = 1.0, 2.0 / 3.0
THETA2_MIN, THETA2_MAX = 0.0, math.pi / 2
FINGER = 'finger'
JOINTS = (f'{FINGER}_joint_1', f'{FINGER}_joint_2')
FRAMES = {'proximal': f'{FINGER}_proximal_link', 'distal': f'{FINGER}_distal_link'}
LENGTHS = {'proximal': L1, 'distal': L2}
#: Steps (messages or valid instants) between two awaited valid instants.
BURST = 40
#: Longest wait for the answer to an awaited valid instant (s).
ACK_TIMEOUT_S = 1.0

#: Class -> expected effect (a problem kind of the inputs status, ANY, HARMLESS, AMBIGUOUS).
CLASSES: dict[str, str] = {
    'valid': HARMLESS,
    'joint_non_finite': 'non_finite',
    'joint_unequal_arrays': 'unequal_arrays',
    'joint_no_names': 'unequal_arrays',
    'joint_missing_name': 'missing_joint',
    'joint_foreign_names': HARMLESS,
    'joint_many_names': HARMLESS,
    'joint_nan_velocity': HARMLESS,
    'joint_past_stamp': 'non_monotonic',
    'joint_huge_theta1': AMBIGUOUS,
    'contact_infinite': 'non_finite',
    'contact_out_of_range': 'contact_out_of_range',
    'contact_wrong_frame': 'frame_mismatch',
    'contact_any_frame': HARMLESS,
    'contact_no_contact': HARMLESS,
    'contact_junk_yz': HARMLESS,
    'contact_past_stamp': 'non_monotonic',
    # Known defects (issue 9): the test excludes them while their fixes are open.
    'huge_angle': ANY,             # item 1: |theta2| > 1.4e306 crashes FingerModel.cell
    'future_stamp': ANY,           # item 2: one far-future stamp poisons its stream
    'angle_out_of_range': ANY,     # item 3: theta2 = 100 rad is accepted silently
}


class Send:
    """One message to publish: topic key ('joints', 'proximal', 'distal') and fields."""

    __slots__ = ('fields', 'key', 'stamp')

    def __init__(self, key: str, stamp: tuple[int, int], **fields: Any) -> None:
        self.key = key
        self.stamp = stamp
        self.fields = fields


def _stamp(t: float) -> tuple[int, int]:
    sec = math.floor(t)
    return sec, min(int((t - sec) * 1e9), 999_999_999)


def _valid_state(rng: random.Random) -> tuple[float, float, float, float]:
    theta1 = rng.uniform(0.0, 1.2)
    theta2 = rng.uniform(THETA2_MIN, THETA2_MAX)
    x1 = math.nan if rng.random() < 0.4 else rng.uniform(0.05, 0.95) * L1
    x2 = math.nan if rng.random() < 0.1 else rng.uniform(0.05, 0.95) * L2
    return theta1, theta2, x1, x2


def valid_instant(rng: random.Random, now: float) -> list[Send]:
    """Both contacts, then the JointState, of one random valid state, stamped ``now``."""
    theta1, theta2, x1, x2 = _valid_state(rng)
    stamp = _stamp(now)
    return [Send('proximal', stamp, x=x1, frame=FRAMES['proximal']),
            Send('distal', stamp, x=x2, frame=FRAMES['distal']),
            Send('joints', stamp, names=list(JOINTS), positions=[theta1, theta2],
                 velocities=[rng.uniform(-1.0, 1.0), 0.0])]


def _joints(now: float, positions: list[float], names: list[str] | None = None,
            velocities: list[float] | None = None,
            efforts: list[float] | None = None) -> Send:
    return Send('joints', _stamp(now), names=list(JOINTS) if names is None else names,
                positions=positions, velocities=velocities or [], efforts=efforts or [])


def _contact(rng: random.Random, now: float, x: float | None = None,
             frame: str | None = None, stamp: tuple[int, int] | None = None,
             which: str | None = None, **extra: Any) -> Send:
    which = which or rng.choice(('proximal', 'distal'))
    if x is None:
        x = rng.uniform(0.0, 1.0) * LENGTHS[which]
    return Send(which, stamp or _stamp(now), x=x,
                frame=FRAMES[which] if frame is None else frame, **extra)


def _angles(rng: random.Random) -> list[float]:
    return list(_valid_state(rng)[:2])


def _joint_faults(cls: str, rng: random.Random, now: float, a: list[float]) -> list[Send]:
    """Messages of a JointState class of :data:`CLASSES` (empty if ``cls`` is not one)."""
    if cls == 'joint_non_finite':
        a[rng.randrange(2)] = rng.choice((math.nan, math.inf, -math.inf))
        return [_joints(now, a)]
    if cls == 'joint_unequal_arrays':
        return [rng.choice((_joints(now, a[:1]), _joints(now, [*a, 0.1, 0.2]),
                            _joints(now, a, velocities=[0.0]),
                            _joints(now, a, efforts=[1.0, 2.0, 3.0])))]
    if cls == 'joint_no_names':
        return [_joints(now, a, names=[])]
    if cls == 'joint_missing_name':
        return [_joints(now, [a[0], 0.3], names=[rng.choice(JOINTS), 'wrist_joint'])]
    if cls == 'joint_foreign_names':
        return [_joints(now, a, names=['wrist_joint', 'elbow_joint'], efforts=[5.0, -1e308])]
    if cls == 'joint_many_names':
        names = [f'j{i}' for i in range(2000)]
        positions = [rng.uniform(-1e308, 1e308) for _ in names]
        i, j = rng.sample(range(2000), 2)
        names[i], names[j] = JOINTS
        positions[i], positions[j] = a
        return [_joints(now, positions, names=names)]
    if cls == 'joint_nan_velocity':
        return [_joints(now, a, velocities=[math.nan, math.nan])]
    if cls == 'joint_past_stamp':
        past = rng.choice((now - rng.uniform(1.0, 1e6), -rng.uniform(1.0, 2.0 ** 31), 1.0))
        return [_joints(past, a)]
    if cls == 'joint_huge_theta1':
        return [_joints(now, [rng.choice((1.0, -1.0)) * 10.0 ** rng.uniform(300, 308), a[1]])]
    return []


def _contact_faults(cls: str, rng: random.Random, now: float) -> list[Send]:
    """Messages of a PointStamped class of :data:`CLASSES` (empty if ``cls`` is not one)."""
    if cls == 'contact_infinite':
        return [_contact(rng, now, x=rng.choice((math.inf, -math.inf)))]
    if cls == 'contact_out_of_range':
        which = rng.choice(('proximal', 'distal'))
        length = LENGTHS[which]
        x = rng.choice((-rng.uniform(1e-6, 1.0) * length, length * rng.uniform(1.001, 100.0),
                        rng.choice((1.0, -1.0)) * 10.0 ** rng.uniform(10, 308)))
        return [_contact(rng, now, x=x, which=which)]
    if cls == 'contact_wrong_frame':
        frame = rng.choice(('world', 'finger_distal_link ', 'FINGER_PROXIMAL_LINK',
                            '\u00fc' * rng.randrange(1, 50), 'x' * 10_000))
        return [_contact(rng, now, frame=frame)]
    if cls == 'contact_any_frame':
        return [_contact(rng, now, frame='')]
    if cls == 'contact_no_contact':
        return [_contact(rng, now, x=math.nan)]
    if cls == 'contact_junk_yz':
        return [_contact(rng, now, y=rng.choice((math.nan, math.inf, 1e308)),
                         z=rng.choice((math.nan, -math.inf, -1e308)))]
    if cls == 'contact_past_stamp':
        return [_contact(rng, now, stamp=_stamp(now - rng.uniform(1.0, 1e6)))]
    return []


def _open_faults(cls: str, rng: random.Random, now: float, a: list[float]) -> list[Send]:
    """Messages of a class with an open defect (issue 9 items 1-3)."""
    if cls == 'huge_angle':
        a[1] = rng.choice((1.0, -1.0)) * 10.0 ** rng.uniform(306.2, 308.2)
        return [_joints(now, a)]
    if cls == 'future_stamp':
        t = rng.choice((2.0 ** 31 - 1, now + 3600.0, now + rng.uniform(60.0, 1e6)))
        key = rng.choice(('joints', 'proximal', 'distal'))
        if key == 'joints':
            return [_joints(t, a, velocities=[math.nan, 0.0])]
        return [_contact(rng, now, which=key, stamp=_stamp(t))]
    if cls == 'angle_out_of_range':
        a[1] = rng.choice((100.0, -100.0, THETA2_MAX + rng.uniform(1.0, 1e6),
                           THETA2_MIN - rng.uniform(1.0, 1e6)))
        return [_joints(now, a)]
    return []


def _build(cls: str, rng: random.Random, now: float) -> list[Send]:
    """Messages of one hostile class (see :data:`CLASSES`), stamped about ``now``."""
    a = _angles(rng)
    sends = (_joint_faults(cls, rng, now, a) or _contact_faults(cls, rng, now)
             or _open_faults(cls, rng, now, a))
    if not sends:
        raise ValueError(f'unknown class {cls!r}')
    return sends


def hostile_stream(seed: int, exclude: frozenset[str] = frozenset(),
                   valid_share: float = 0.3) -> Callable[[float], tuple[str, list[Send]]]:
    """Return ``next(now) -> (class, messages)``: a seeded random mix of the classes.

    Args:
        seed: Seed of the choice of classes and of every value.
        exclude: Classes not to send.
        valid_share: Probability of a valid instant at each step.
    """
    rng = random.Random(seed)
    hostile = sorted(c for c in CLASSES if c != 'valid' and c not in exclude)

    def step(now: float) -> tuple[str, list[Send]]:
        if rng.random() < valid_share:
            return 'valid', valid_instant(rng, now)
        cls = rng.choice(hostile)
        return cls, _build(cls, rng, now)

    return step


# -- publishing (rclpy) -----------------------------------------------------------------------


def _publishers(node: Any) -> dict[str, Any]:
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    pubs = {'joints': node.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)}
    for which in ('proximal', 'distal'):
        pubs[which] = node.create_publisher(PointStamped, f'{FINGER}/contact/{which}',
                                            qos_profile_sensor_data)
    return pubs


def _message(send: Send) -> Any:
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    f = send.fields
    if send.key == 'joints':
        msg = JointState(name=f['names'], position=[float(v) for v in f['positions']],
                         velocity=[float(v) for v in f.get('velocities', [])],
                         effort=[float(v) for v in f.get('efforts', [])])
    else:
        msg = PointStamped()
        msg.header.frame_id = f['frame']
        msg.point.x = float(f['x'])
        msg.point.y = float(f.get('y', 0.0))
        msg.point.z = float(f.get('z', 0.0))
    sec, nanosec = send.stamp
    msg.header.stamp.sec = max(min(int(sec), 2 ** 31 - 1), -2 ** 31)
    msg.header.stamp.nanosec = int(nanosec)
    return msg


def _wait_for_subscribers(pubs: dict[str, Any], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(pub.get_subscription_count() > 0 for pub in pubs.values()):
            return True
        time.sleep(0.05)
    return False


class _Acks:
    """The theta2 values of the node's grasp_state outputs, to wait for an instant's answer."""

    def __init__(self, node: Any) -> None:
        from std_msgs.msg import Float64MultiArray

        self.node = node
        self.seen: set[float] = set()
        node.create_subscription(Float64MultiArray, f'/grasp_state_monitor/{FINGER}/grasp_state',
                                 lambda m: self.seen.add(m.data[1]), 100)

    def wait(self, executor: Any, theta2: float, timeout_s: float) -> bool:
        """Spin until an output carries ``theta2`` (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        while theta2 not in self.seen:
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.005)
        self.seen.clear()
        return True


def publish(seed: int, steps: int, rate_hz: float, exclude: frozenset[str],
            warmup_s: float = 0.5) -> dict[str, Any]:
    """Publish the warm-up and the hostile stream; return what was sent (see :func:`main`).

    Every :data:`BURST` steps, a valid instant is sent and its answer (a grasp_state carrying
    its theta2) awaited, for at most :data:`ACK_TIMEOUT_S`: the node's input queues then never
    hold more than a burst, so that what the node counts is what it was sent. The stream is
    ``steps`` hostile steps, paced at ``rate_hz`` messages per second at most: the same
    messages for a seed however fast the machine is.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node('grasp_state_fuzzer')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    sent: Counter[str] = Counter()
    answered, unanswered = 0, 0
    try:
        pubs = _publishers(node)
        acks = _Acks(node)
        if not _wait_for_subscribers(pubs, 20.0):
            raise RuntimeError('the monitor did not subscribe within 20 s')
        rng = random.Random(seed ^ 0x5EED)
        end = time.time() + warmup_s
        while time.time() < end:
            for send in valid_instant(rng, time.time()):
                pubs[send.key].publish(_message(send))
            executor.spin_once(timeout_sec=0.01)
        step = hostile_stream(seed, exclude)
        period = 1.0 / rate_hz
        start = time.monotonic()
        n = 0
        while n < steps:
            if n and n % BURST == 0:
                sends = valid_instant(rng, time.time())
                for send in sends:
                    pubs[send.key].publish(_message(send))
                sent['valid'] += len(sends)
                ok = acks.wait(executor, sends[-1].fields['positions'][1], ACK_TIMEOUT_S)
                answered, unanswered = answered + ok, unanswered + (not ok)
            cls, sends = step(time.time())
            for send in sends:
                pubs[send.key].publish(_message(send))
            sent[cls] += len(sends) if cls == 'valid' else 1
            n += 1
            ahead = sum(sent.values()) * period - (time.monotonic() - start)
            if ahead > 0.0:
                time.sleep(ahead)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return {'sent': dict(sent), 'answered': answered, 'unanswered': unanswered}


def main(argv: list[str] | None = None) -> int:
    """Publish the hostile stream; print a JSON line: messages sent per class, and answers.

    The line is ``{"sent": {class: messages}, "answered": n, "unanswered": n}``, where
    answered and unanswered count the awaited valid instants (see :func:`publish`).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--domain-id', type=int, required=True)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--steps', type=int, default=1000, help='hostile steps (messages)')
    parser.add_argument('--rate', type=float, default=1500.0, help='messages per second')
    parser.add_argument('--exclude', nargs='*', default=[], choices=sorted(CLASSES))
    args = parser.parse_args(argv)
    confine_dds_to_loopback(args.domain_id)
    summary = publish(args.seed, args.steps, args.rate, frozenset(args.exclude))
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
