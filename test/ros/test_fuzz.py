"""The monitor attacked from outside: hostile messages from another process, parameter fuzz.

Both tests start the real node as deployed (``python -m grasp_state_monitor.ros.node`` with
Table 1 set 2, over DDS confined to 127.0.0.1 by conftest.py) and check from this process,
over DDS, that it stays up, counts or refuses every bad input, and answers right afterwards.

Both are seeded (``GSM_FUZZ_SEED``, default :data:`SEED`). The classes of input whose fixes are
still open (issue 9) are listed in :data:`KNOWN_OPEN` and :data:`KNOWN_OPEN_PARAMS`; they are
not sent (or not checked) until the fixes are in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import fuzz_inputs
from geometry_msgs.msg import PointStamped
from grasp_state_monitor.supervision import parameters
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config' / 'set2.yaml'
FUZZER = Path(fuzz_inputs.__file__)
SEED = int(os.environ.get('GSM_FUZZ_SEED', '1'))
#: Hostile steps of the stream (one message of a random class each; the same for a seed on
#: a loaded machine) and its rate at most (messages per second).
FUZZ_STEPS = 1000
FUZZ_RATE_HZ = 1500.0
#: Share of the bad messages that must reach the node and be counted: its inputs are best
#: effort (sensor data QoS), so a loaded machine may lose a few on the way.
MIN_DELIVERED = 0.9

#: Message classes of fuzz_inputs.CLASSES with an open defect (issue 9); not sent until fixed.
#: Remove each one once its fix is merged.
KNOWN_OPEN: set[str] = set()
#: Parameter inputs with an open defect (issue 9); not sent, or not checked, until fixed.
KNOWN_OPEN_PARAMS: set[str] = set()

OK, WARN, ERROR, STALE = 0, 1, 2, 3
L2 = fuzz_inputs.L2
#: A distal-only grasp of set 2 that is being ejected while closing (see test_node.py).
PROBE = {'theta1': 0.6, 'theta2': 0.2, 'x1': math.nan, 'x2': 0.9 * L2, 'rate': -0.5}


# -- the node under test, in its own process ------------------------------------------------


@dataclass
class NodeProcess:
    """The monitor's process and the lines it printed."""

    proc: subprocess.Popen[str]
    lines: list[str] = field(default_factory=list)

    @property
    def output(self) -> str:
        """Everything the node printed so far."""
        return ''.join(self.lines)


@contextlib.contextmanager
def monitor_process(tmp_path: Path) -> Iterator[NodeProcess]:
    """Start the monitor on set 2 with an 80 x 80 plane; stop it with SIGINT at exit.

    Its working directory and plane cache are in ``tmp_path`` (a parameter fuzz may point the
    cache at relative paths). Exiting checks that it stops with code 0 and no traceback.
    """
    env = dict(os.environ)  # conftest.py confined DDS to loopback in this environment
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    env['PYTHONUNBUFFERED'] = '1'
    env['GRASP_STATE_CACHE'] = str(tmp_path / 'default_cache')
    cmd = [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args',
           '--params-file', str(CONFIG), '-p', 'plane.k2_steps:=80',
           '-p', 'plane.theta2_steps:=80', '-p', f'plane.cache_dir:={tmp_path / "cache"}',
           '-p', 'image_rate:=0.0']
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    node = NodeProcess(proc)
    ready = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            node.lines.append(line)
            if 'ready: fingers finger' in line:
                ready.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert ready.wait(60.0), node.output
        yield node
        assert proc.poll() is None, f'the node exited ({proc.returncode}):\n{node.output}'
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20.0) == 0, node.output
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        reader.join(5.0)
    assert 'Traceback' not in node.output, node.output


# -- this process: diagnostics, grasp states, probe, parameter client ----------------------


class Observer:
    """A node of this process, spun in a thread: records diagnostics, sends the probe."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fuzz_observer', context=self.context)
        self.lock = threading.Lock()
        self.diag: dict[str, list[tuple[int, str, dict[str, str]]]] = {}
        self.states: list[list[float]] = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.node.create_subscription(
            Float64MultiArray, '/grasp_state_monitor/finger/grasp_state',
            lambda m: self.states.append(list(m.data)), 100)
        self.joints = self.node.create_publisher(JointState, 'joint_states', 10)
        self.contacts = {w: self.node.create_publisher(PointStamped, f'finger/contact/{w}',
                                                       qos_profile_sensor_data)
                         for w in ('proximal', 'distal')}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.02)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        with self.lock:
            for s in msg.status:
                self.diag.setdefault(s.name, []).append(
                    (s.level[0], s.message, {kv.key: kv.value for kv in s.values}))

    def latest(self, name: str) -> tuple[int, str, dict[str, str]] | None:
        """Latest status called ``'grasp_state_monitor: <name>'``, None before the first."""
        with self.lock:
            history = self.diag.get(f'grasp_state_monitor: {name}')
            return history[-1] if history else None

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Wait until ``predicate()`` holds (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def publish_state(self, theta1: float, theta2: float, x1: float, x2: float,
                      rate: float) -> None:
        """Publish both contacts, then the joint state, stamped now."""
        stamp = Time(nanoseconds=time.time_ns()).to_msg()
        for which, x in (('proximal', x1), ('distal', x2)):
            msg = PointStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = f'finger_{which}_link'
            msg.point.x = float(x)
            self.contacts[which].publish(msg)
        msg = JointState(name=['finger_joint_1', 'finger_joint_2'],
                         position=[float(theta1), float(theta2)], velocity=[float(rate), 0.0])
        msg.header.stamp = stamp
        self.joints.publish(msg)

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down."""
        self._stop.set()
        self._thread.join(5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def observer() -> Iterator[Observer]:
    obs = Observer()
    yield obs
    obs.close()


def _counts(values: dict[str, str]) -> dict[str, int]:
    """Problem counts of an inputs status: kind -> count (every ``'<kind> (count)'`` key)."""
    return {k[:-len(' (count)')]: int(v) for k, v in values.items() if k.endswith(' (count)')}


def _probe(obs: Observer, node: NodeProcess) -> dict[str, str]:
    """Publish :data:`PROBE` for 0.6 s; return the finger status that answers it."""
    obs.states.clear()
    deadline = time.monotonic() + 0.6
    while time.monotonic() < deadline:
        obs.publish_state(**PROBE)
        time.sleep(0.02)

    def answered() -> bool:
        latest = obs.latest('finger')
        return (latest is not None and latest[2].get('outcome') == 'EJECTION_CLOSING'
                and latest[2].get('theta2 (rad)') == f"{PROBE['theta2']:.4g}")

    assert obs.wait_for(answered, 5.0), (obs.latest('finger'), node.output[-3000:])
    level, message, values = obs.latest('finger')
    assert level == ERROR, message
    assert message.startswith('object will be ejected while closing'), message
    assert values['contacts'] == 'distal'
    return values


# -- hostile messages ------------------------------------------------------------------------


def _run_fuzzer(obs: Observer, node: NodeProcess, seed: int) -> dict[str, int]:
    cmd = [sys.executable, str(FUZZER), '--domain-id', os.environ['ROS_DOMAIN_ID'],
           '--seed', str(seed), '--steps', str(FUZZ_STEPS), '--rate', str(FUZZ_RATE_HZ),
           '--exclude', *sorted(KNOWN_OPEN)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=90.0)
    assert done.returncode == 0, done.stdout + done.stderr
    assert node.proc.poll() is None, f'the node exited:\n{node.output}'
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    # The node kept answering: every awaited valid instant (but a few lost on the way).
    answered, unanswered = summary['answered'], summary['unanswered']
    assert answered >= 10 and unanswered <= 0.1 * answered, summary
    return summary['sent']


def test_hostile_messages_from_another_process(tmp_path: Path, observer: Observer) -> None:
    with monitor_process(tmp_path) as node:
        assert observer.wait_for(lambda: observer.latest('inputs') is not None, 10.0)
        sent = _run_fuzzer(observer, node, SEED)
        # Every class of fuzz_inputs.CLASSES but the excluded ones was sent, many times.
        assert set(sent) == set(fuzz_inputs.CLASSES) - KNOWN_OPEN
        assert min(sent.values()) >= 20, sent

        # Once the last samples are in, the counts stop changing (the timer runs at 5 Hz).
        time.sleep(0.5)
        before = _counts(observer.latest('inputs')[2])
        expected: dict[str, int] = {}
        must_any, may = 0, 0
        for cls, n in sent.items():
            effect = fuzz_inputs.CLASSES[cls]
            if effect == fuzz_inputs.AMBIGUOUS:
                may += n
            elif effect == fuzz_inputs.ANY:
                must_any += n
            elif effect:
                expected[effect] = expected.get(effect, 0) + n
        # Each class with a known kind is counted under it (all but a few lost on the way).
        for kind, n in expected.items():
            assert before.get(kind, 0) >= MIN_DELIVERED * n, json.dumps([kind, n, before, sent])
        # The others are counted too, under any kind; nothing else is.
        total = sum(before.values())
        known = sum(min(before.get(kind, 0), n) for kind, n in expected.items())
        assert total - known >= MIN_DELIVERED * must_any, json.dumps([total, before, sent])
        assert total <= sum(expected.values()) + must_any + may, json.dumps([total, before, sent])
        assert observer.latest('inputs')[0] == WARN

        # A known valid state gets the right answer, and counts no problem.
        values = _probe(observer, node)
        assert values['k2_over_l2'] == f"{PROBE['x2'] / L2:.4g}"
        probe_states = [s for s in observer.states if s[1] == PROBE['theta2']]
        assert probe_states and probe_states[-1][0] == pytest.approx(0.9)
        assert _counts(observer.latest('inputs')[2]) == before


# -- parameters ------------------------------------------------------------------------------

_JUNK_NAMES = ['nope', 'finger.model.l3', 'finger..model.l2', 'finger.model.l2 ', ' ',
               '/finger/model/l2', 'finger.model', 'fingers.finger', '\u00fc\u00df', 'x' * 300,
               'plane', 'use_sim_time ', 'finger.model.l2.x', '.', 'finger.model.l2\n']
_GOOD_STRINGS = {
    'finger.model.transmission.type': ['linkage', 'tendon', 'table'],
    'finger.contact.shape': ['point', 'circle', 'line'],
}
#: Parameters that change the plane: values kept small, a recompute must stay quick.
_PLANE_SIZES = ('plane.k2_steps', 'plane.theta2_steps')


def _junk_value(rng: random.Random) -> Any:
    return rng.choice([
        True, False, 0, -1, 7, 2 ** 63 - 1, -2 ** 63, math.nan, math.inf, -math.inf, 1e308,
        -1e308, 5e-324, -0.0, '', 'x' * 1_000_000, '\u2603' * 100, 'point ', 'NaN', [],
        [1.0, math.nan], [1, 2, 3], ['a', ''], [True, False], b'\x00\xff' * 10,
    ])


def _plausible(rng: random.Random, spec: parameters.ParamSpec) -> Any:
    """Return a value of the right type: inside, at or beyond the spec's range, or special."""
    kind = spec.param_type
    if kind == 'double':
        lo = spec.minimum if spec.minimum is not None else -10.0
        hi = spec.maximum if spec.maximum is not None and math.isfinite(spec.maximum) else 10.0
        if rng.random() < 0.4:
            return rng.uniform(lo, hi)
        return rng.choice([lo, hi, lo - 1.0, hi * 2 + 1, math.nan, math.inf, -math.inf, 1e308,
                           -1e308, 5e-324, 0.0, -0.0])
    if kind == 'integer':
        if spec.name in _PLANE_SIZES:
            return rng.choice([-1, 0, 1, 2, 3, 40, 80, 120])
        lo, hi = int(spec.minimum or 0), int(spec.maximum or 100)
        return rng.choice([rng.randint(lo, hi), lo, hi, lo - 1, hi + 1, 2 ** 63 - 1, -2 ** 63])
    if kind == 'string':
        if spec.name == 'plane.cache_dir':
            return rng.choice(['', 'relative/cache', 'c' * 200])
        return rng.choice([*_GOOD_STRINGS.get(spec.name, ['finger_joint_1', 'world']), '',
                           ' ', '\u00fc', 'x' * 10_000])
    if kind == 'bool':
        return rng.random() < 0.5
    if kind == 'double_array':
        n = rng.randrange(0, 6)
        return rng.choice([sorted(rng.uniform(-1.0, 2.0) for _ in range(n)),
                           [rng.uniform(-1.0, 1.0) for _ in range(n)], [math.nan] * n,
                           [0.0, math.pi / 2], [1e308, -1e308]])
    return [rng.choice(['finger', '', 'a' * 100]) for _ in range(rng.randrange(0, 4))]


def _param(name: str, value: Any) -> Parameter:
    if isinstance(value, bytes):
        return Parameter(name, Parameter.Type.BYTE_ARRAY, [bytes([b]) for b in value])
    if isinstance(value, list) and value and isinstance(value[0], bool):
        return Parameter(name, Parameter.Type.BOOL_ARRAY, value)
    if isinstance(value, list) and value and isinstance(value[0], int):
        return Parameter(name, Parameter.Type.INTEGER_ARRAY, value)
    if isinstance(value, list) and not value:
        return Parameter(name, Parameter.Type.DOUBLE_ARRAY, value)
    return Parameter(name, value=value)


def _random_change(rng: random.Random, table: dict[str, parameters.ParamSpec]) -> Parameter:
    if rng.random() < 0.2:
        return _param(rng.choice(_JUNK_NAMES), _junk_value(rng))
    name = rng.choice(sorted(table))
    if rng.random() < 0.03:
        return Parameter(name, Parameter.Type.NOT_SET)
    value = _plausible(rng, table[name]) if rng.random() < 0.65 else _junk_value(rng)
    if name in _PLANE_SIZES and isinstance(value, int) and not isinstance(value, bool) and (
            value > 120 and 'heavy_plane' in KNOWN_OPEN_PARAMS):
        value = 120
    if name == 'plane.cache_dir' and isinstance(value, str) and len(value) > 200 and (
            'unusable_cache' in KNOWN_OPEN_PARAMS):
        value = 'relative/cache'
    if name == 'finger.contact.radius' and value == 1e308 and (
            'huge_radius' in KNOWN_OPEN_PARAMS):
        value = 1.0
    return _param(name, value)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, (list, tuple)) or hasattr(a, 'tolist'):
        a, b = list(a), list(b)
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


class ParameterFuzz:
    """Random SetParameters calls on the node, and what it answered."""

    def __init__(self, obs: Observer) -> None:
        self.client = AsyncParameterClient(obs.node, 'grasp_state_monitor')
        assert self.client.wait_for_services(timeout_sec=10.0)
        self.obs = obs

    def _wait(self, future: Any) -> Any:
        assert self.obs.wait_for(future.done, 20.0), 'no answer from the node'
        return future.result()

    def set_params(self, params: list[Parameter]) -> list[Any]:
        """Set ``params`` through the SetParameters service; return one result each."""
        return list(self._wait(self.client.set_parameters(params)).results)

    def set_atomically(self, params: list[Parameter]) -> Any:
        """Set ``params`` through the SetParametersAtomically service."""
        return self._wait(self.client.set_parameters_atomically(params)).result

    def get_values(self, names: list[str]) -> list[Any]:
        """Return the values of ``names``."""
        values = self._wait(self.client.get_parameters(names)).values
        return [parameter_value_to_python(value) for value in values]


def _check_reason(param: Parameter, result: Any) -> None:
    assert result.reason.strip(), f'{param.name!r} rejected without a reason'
    if 'reasons' in KNOWN_OPEN_PARAMS:
        return
    assert len(result.reason) <= 2000, (param.name, len(result.reason))
    if param.name.strip():
        assert param.name.strip()[:100] in result.reason, (param.name, result.reason)


def _fuzz_parameters(fuzz: ParameterFuzz, node: NodeProcess, rng: random.Random,
                     table: dict[str, parameters.ParamSpec], calls: int) -> dict[str, Any]:
    """Make ``calls`` random SetParameters calls; return the values accepted, by name."""
    accepted: dict[str, Any] = {}
    rejected = 0
    for _ in range(calls):
        params = [_random_change(rng, table) for _ in range(rng.randrange(1, 4))]
        for param, result in zip(params, fuzz.set_params(params), strict=True):
            if result.successful:
                if param.name in table:
                    accepted[param.name] = param.value
            else:
                rejected += 1
                _check_reason(param, result)
        assert node.proc.poll() is None, node.output
    assert rejected >= calls // 2 and len(accepted) >= 10, (rejected, accepted)
    return accepted


def _must_refuse() -> list[list[Parameter]]:
    """Return the changes to refuse (each set atomically; the reason names the first)."""
    changes = []
    if 'empty_name' not in KNOWN_OPEN_PARAMS:
        changes.append([Parameter('', value=1.0)])
    if 'huge_radius' not in KNOWN_OPEN_PARAMS:
        changes.append([Parameter('finger.contact.radius', value=1e308),
                        Parameter('finger.contact.shape', value='circle')])
    if 'heavy_plane' not in KNOWN_OPEN_PARAMS:
        changes += [[Parameter('plane.k2_steps', value=4000)],
                    [Parameter('plane.theta2_steps', value=4000)]]
    return changes


def test_parameter_fuzz_through_set_parameters(tmp_path: Path, observer: Observer) -> None:
    table = {spec.name: spec for spec in parameters.parameter_table(['finger'])}
    with monitor_process(tmp_path) as node:
        fuzz = ParameterFuzz(observer)
        original = dict(zip(table, fuzz.get_values(list(table)), strict=True))
        accepted = _fuzz_parameters(fuzz, node, random.Random(SEED), table, 60)
        # Accepted changes took effect; rejected ones left the value alone.
        names = sorted(accepted)
        for name, value in zip(names, fuzz.get_values(names), strict=True):
            assert _same(value, accepted[name]), (name, value, accepted[name])

        # Back to the start, as one atomic change (a valid configuration), where the changes
        # that must be refused are refused (after the fuzz, l2 may be 1e300 and a radius of
        # 1e308 within 1e4 l2); then a valid change takes effect: the plane is recomputed.
        back = fuzz.set_atomically([_param(n, v) for n, v in original.items()
                                    if not table[n].read_only])
        assert back.successful, back.reason
        for change in _must_refuse():
            result = fuzz.set_atomically(change)
            assert not result.successful, change[0].name
            _check_reason(change[0], result)
        if 'unusable_cache' not in KNOWN_OPEN_PARAMS:
            # An unusable cache is skipped: the plane is still recomputed.
            long_dir = str(tmp_path / ('d' * 5000))
            result = fuzz.set_params([Parameter('plane.cache_dir', value=long_dir)])
            assert result[0].successful or result[0].reason.strip()
        results = fuzz.set_params([Parameter('finger.contact.radius', value=0.05),
                                   Parameter('finger.contact.shape', value='circle')])
        assert all(r.successful for r in results), [r.reason for r in results]
        assert observer.wait_for(
            lambda: (observer.latest('finger') or (0, '', {}))[2].get('contact_shape')
            == 'circle (Rc = 0.05)', 30.0), (observer.latest('finger'), node.output[-3000:])
        assert 'recomputing' not in observer.latest('finger')[2]['plane']
