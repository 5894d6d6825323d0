"""Live replay: catalogue bags played into the monitor node over DDS, compared with offline.

For every MuJoCo catalogue scenario the node runs as its own process
(``python -m grasp_state_monitor.ros.node --params-file <scenario config> -p use_sim_time:=true``,
DDS confined to 127.0.0.1 by test/conftest.py, which the process inherits). A
:class:`~grasp_state_monitor.ros.player.BagPlayer` in this process publishes the bag with
its timing and ``/clock``; a :class:`~grasp_state_monitor.ros.player.BagRecorder` records
every topic the node publishes into a new bag. The recorded ``~/finger/grasp_state`` stream
(one message per supervisor update, as the offline timeline has one row per update) is read
back with rosbags and compared with the offline replay of the same bag.

What is compared, per finger, by report index (the recorder's stamps are bag time at
reception, which lags when this process is busy, so times are not compared). The node
reports once per new joined instant of a finger's three streams, so the number of reports
depends on the order in which the node takes the messages of one instant from its three
subscriptions; with N offline reports and M live ones, ``missing = N - M`` may be positive
(lost messages) or negative (an instant joined in two steps), and each such report can shift
the later indices by one:

1. the final predicted outcome: offline, ``summary.predicted_outcome``, the outcome of the
   last report before the observed contact loss (index f, or the last report); live, the
   outcome of the last live report with an outcome among indices 0 .. f - max(missing, 0);
2. the sequence of outcome changes: the outcome of every report, consecutive repeats
   collapsed into runs, runs shorter than ``MIN_RUN`` reports dropped (a blip that one
   reordered, late or lost message causes, e.g. a first contact message sent
   before the node's reader matched the player) and neighbours merged; the sequences must
   be equal, and the k-th changes must lie within ``|missing| + 3`` reports of each other
   (3 = the three messages of one sample, each of which can make a report);
3. the stream itself: ``|missing| <= (1 - MIN_DELIVERED) N``; when M = N, whether every
   report is identical (all ten grasp_state values) is printed (it usually is).
"""

import contextlib
import math
import os
import signal
import subprocess
import sys
import threading
import time

from conftest import TEST_DOMAIN_ID
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.ros.player import BagPlayer, BagRecorder, node_output_topics
from grasp_state_monitor.sim import CATALOGUE
from grasp_state_monitor.supervision.supervisor import GRASP_STATE_LABEL
import numpy as np
from processes import running
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from test_replay import catalogue

pytestmark = pytest.mark.ros

RATE = 1.0
MIN_RUN = 6
MIN_DELIVERED = 0.95
NODE = 'grasp_state_monitor'
STATE_TOPIC = f'/{NODE}/finger/grasp_state'
JAZZY = get_typestore(Stores.ROS2_JAZZY)
_OUTCOMES = {o.value for o in Outcome}
IDENTICAL = {}


@pytest.fixture(scope='module')
def scenarios(tmp_path_factory):
    return catalogue(tmp_path_factory)


@contextlib.contextmanager
def monitor_node(config, log_dir):
    """Run the monitor node as a process with ``use_sim_time``; stop it with SIGINT."""
    log_dir.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, 'ROS_LOG_DIR': str(log_dir)}
    with open(log_dir / 'node.log', 'w', encoding='utf-8') as log:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args', '--params-file',
             str(config), '-p', 'use_sim_time:=true'], stdout=log, stderr=subprocess.STDOUT,
            env=env)
        try:
            yield proc
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@contextlib.contextmanager
def driver(context):
    """Spin a node of this process (use_sim_time) in a thread, for the player and recorder."""
    node = rclpy.create_node('live_replay_driver', context=context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown()
        node.destroy_node()
        thread.join(timeout=5)


def play_into_node(context, bag, config, out, tmp_path, expected=None, storage='sqlite3',
                   rate=RATE):
    """Play ``bag`` into a node running ``config``; record its outputs into ``out``.

    Returns:
        (player stats, recorded counts per topic).
    """
    # The player's publishers exist before the node starts, so that the node's readers
    # match them during its own start-up (a best-effort reader drops data from a writer it
    # has not matched yet).
    with driver(context) as node:
        player = BagPlayer(node, bag, rate=rate)
        with monitor_node(config, tmp_path / 'log'):
            topics = node_output_topics(node, NODE, timeout_s=20.0, expect=[STATE_TOPIC])
            recorder = BagRecorder(node, out, topics, storage=storage)
            assert player.wait_for_subscribers(20.0, topics=list(player.topics))
            assert recorder.wait_for_publishers(20.0)
            time.sleep(0.3)
            stats = player.play()
            deadline = time.monotonic() + 10.0
            while expected is not None and recorder.counts[STATE_TOPIC] < expected:
                if time.monotonic() > deadline:
                    break
                time.sleep(0.02)
            recorder.wait_quiet(0.25 if expected is not None else 0.5, topic=STATE_TOPIC)
            counts = recorder.close()
    return stats, counts


def read_bag(path):
    """Return {topic: (msgtype, [(stamp_s, message), ...])} of a recorded bag."""
    out = {}
    with AnyReader([path], default_typestore=JAZZY) as reader:
        for conn in reader.connections:
            out.setdefault(conn.topic, (conn.msgtype, []))
        for conn, t_ns, raw in reader.messages():
            out[conn.topic][1].append((t_ns * 1e-9, reader.deserialize(raw, conn.msgtype)))
    return out


def outcome_name(code):
    code = int(code)
    return {-1: 'NO_CONTACT', -2: 'STALE'}.get(code) or Outcome.from_code(code).value


def changes(outcomes):
    """Outcome changes ``[(report index, outcome)]``, runs shorter than MIN_RUN dropped."""
    runs = []
    for i, outcome in enumerate(outcomes):
        if runs and runs[-1][1] == outcome:
            runs[-1][2] += 1
        else:
            runs.append([i, outcome, 1])
    out = []
    for i, outcome, length in runs:
        if length >= MIN_RUN and (not out or out[-1][1] != outcome):
            out.append((i, outcome))
    return out


def compare(name, result, recorded):
    """Assert that the live stream agrees with the offline result (see the module doc)."""
    offline = [row[3] for row in result.rows]
    live_msgs = recorded[STATE_TOPIC][1]
    live = [outcome_name(m.data[9]) for _, m in live_msgs]
    missing = len(offline) - len(live)
    assert abs(missing) <= (1.0 - MIN_DELIVERED) * len(offline), (len(live), len(offline))
    summary = result.fingers['finger']
    loss = summary.contact_loss_s
    f = max(i for i, row in enumerate(result.rows)
            if row[3] in _OUTCOMES and (loss is None or row[0] < loss))
    assert offline[f] == summary.predicted_outcome
    assert [o for o in live[:f - max(missing, 0) + 1] if o in _OUTCOMES][-1] == offline[f]
    off_changes, live_changes = changes(offline), changes(live)
    assert [o for _, o in live_changes] == [o for _, o in off_changes]
    for (il, _), (io, _) in zip(live_changes, off_changes, strict=True):
        assert abs(il - io) <= abs(missing) + 3, (il, io)
    pairs = zip(live_msgs, result.rows, strict=False)
    identical = missing == 0 and all(
        all(a == b or (math.isnan(a) and math.isnan(b))
            for a, b in zip(m.data, vector(row), strict=True))
        for (_, m), row in pairs)
    IDENTICAL[name] = identical
    print(f'\n{name}: offline {len(offline)} reports, live {len(live)}; changes '
          f'{[o for _, o in off_changes]}; final {summary.predicted_outcome}; identical '
          f'streams: {identical} ({sum(IDENTICAL.values())}/{len(IDENTICAL)} so far)')


def vector(row):
    """Return the grasp_state array of an offline timeline row (GRASP_STATE_LABEL order)."""
    code = {'NO_CONTACT': -1, 'STALE': -2}.get(row[3])
    if code is None:
        code = Outcome(row[3]).code
    return [row[4], row[5], row[6], row[7], row[12], row[10], row[11], float(row[8]),
            float(row[9]), float(code)]


@pytest.mark.parametrize('name', list(CATALOGUE))
def test_live_node_agrees_with_offline_replay(ros_context, scenarios, tmp_path, name):
    item = scenarios[name]
    stats, counts = play_into_node(ros_context, item['bag'], item['config'], tmp_path / 'rec',
                                   tmp_path, expected=len(item['result'].rows))
    # Every message of the bag was published; /clock once per bag time (as the bag has it).
    assert stats.total == item['result'].messages
    assert stats.counts['/clock'] == len(item['run'].samples)
    recorded = read_bag(tmp_path / 'rec')
    assert {t: len(m) for t, (_, m) in recorded.items()} == counts
    compare(name, item['result'], recorded)


def test_recorded_bag_reads_back_with_topics_types_and_counts(ros_context, scenarios,
                                                              tmp_path):
    item = scenarios['set2_closing_ejection']
    _, counts = play_into_node(ros_context, item['bag'], item['config'], tmp_path / 'rec',
                               tmp_path, storage='mcap', expected=len(item['result'].rows))
    assert next((tmp_path / 'rec').glob('*.mcap'))
    recorded = read_bag(tmp_path / 'rec')
    types = {t: m for t, (m, _) in recorded.items()}
    prefix = f'/{NODE}/finger'
    assert types == {
        '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
        f'{prefix}/outcome': 'std_msgs/msg/String',
        f'{prefix}/grasp_state': 'std_msgs/msg/Float64MultiArray',
        f'{prefix}/advice': 'std_msgs/msg/Float64MultiArray',
        f'{prefix}/recommended_actuator_torque': 'std_msgs/msg/Float64',
        f'{prefix}/recommended_spring_stiffness': 'std_msgs/msg/Float64',
        f'{prefix}/low_margin_actuator_torque': 'std_msgs/msg/Float64',
        f'{prefix}/grasp_plane': 'sensor_msgs/msg/Image',
    }
    assert {t: len(m) for t, (_, m) in recorded.items()} == counts
    assert counts[f'{prefix}/grasp_state'] >= MIN_DELIVERED * len(item['result'].rows)
    assert counts['/diagnostics'] >= 1 and counts[f'{prefix}/grasp_plane'] == 0
    states = recorded[f'{prefix}/grasp_state'][1]
    assert states[0][1].layout.dim[0].label == GRASP_STATE_LABEL
    assert all(len(m.data) == 10 for _, m in states)
    # Stamped in bag time (the recorder's clock follows the player's /clock).
    start, end = item['result'].start_s, item['result'].end_s
    assert all(start <= t <= end + 0.1 for t, _ in states)
    outcomes = [m.data for _, m in recorded[f'{prefix}/outcome'][1]]
    assert 'EJECTION_CLOSING' in outcomes
    names = {s.name for _, m in recorded['/diagnostics'][1] for s in m.status}
    assert names >= {f'{NODE}: finger', f'{NODE}: inputs'}
    compare('set2_closing_ejection (mcap recording)', item['result'], recorded)


def test_ros1_bag_plays_into_the_node_like_its_rosbag2_twin(ros_context, scenarios,
                                                            tmp_path):
    from test_bag_reader import write_ros1_bag

    item = scenarios['soft_gripper_opening_ejection']
    bag = write_ros1_bag(item['run'].samples, tmp_path / 'run.bag')
    play_into_node(ros_context, bag, item['config'], tmp_path / 'rec', tmp_path,
                   expected=len(item['result'].rows))
    compare('soft_gripper_opening_ejection (ROS 1 bag)', item['result'],
            read_bag(tmp_path / 'rec'))


@pytest.mark.parametrize('rate', [0.5, 3.0])
def test_player_keeps_the_bag_timing_at_the_rate_factor(ros_context, scenarios, tmp_path,
                                                        rate):
    item = scenarios['set1_hyperextension']          # 0.29 s of bag time
    with driver(ros_context) as node:
        recorder = BagRecorder(node, tmp_path / 'rec', {
            '/clock': 'rosgraph_msgs/msg/Clock',
            '/finger/contact/distal': 'geometry_msgs/msg/PointStamped'})
        player = BagPlayer(node, item['bag'], rate=rate)
        wall = []
        assert player.wait_for_subscribers(10.0, topics=['/finger/contact/distal'])
        assert recorder.wait_for_publishers(10.0)
        time.sleep(0.2)
        stats = player.play(on_message=lambda topic, t_ns: wall.append(
            (time.monotonic(), t_ns)))
        recorder.wait_quiet(0.3)
        counts = recorder.close()
    duration = item['result'].end_s - item['result'].start_s
    assert stats.bag_duration_s == pytest.approx(duration, abs=1e-9)
    assert stats.wall_duration_s == pytest.approx(duration / rate, abs=0.1)
    # Each message goes out at start + (t - t0) / rate. Judged by the trend of the lag over
    # the bag, not by single messages (a loaded machine delays some callbacks, the first one
    # included): the lag's slope against bag time is 0 for a player that keeps the rate,
    # 1 - 1/rate for one that plays at bag speed (+0.67 at 3x, -1 at 0.5x) and -1/rate for
    # one that sends everything at once.
    slope = _theil_sen_slope([(t - wall[0][1]) * 1e-9 for _, t in wall],
                             [w - wall[0][0] for w, _ in wall], rate)
    assert abs(slope) < 0.25, slope
    stamps = {t for _, t in wall}
    assert stats.counts['/clock'] == len(stamps)
    recorded = read_bag(tmp_path / 'rec')
    clock = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in recorded['/clock'][1]]
    assert counts['/clock'] == len(clock) >= MIN_DELIVERED * len(stamps)
    assert all(min(abs(c - t * 1e-9) for t in stamps) < 1e-9 for c in clock)


def _theil_sen_slope(bag_s, wall_s, rate, pairs=4000):
    """Median slope of the lag ``wall - bag / rate`` against bag time, over message pairs."""
    lag = np.asarray(wall_s) - np.asarray(bag_s) / rate
    t = np.asarray(bag_s)
    rng = np.random.default_rng(0)
    i, j = rng.integers(0, t.size, (2, pairs))
    keep = np.abs(t[j] - t[i]) > 0.02
    return float(np.median((lag[j] - lag[i])[keep] / (t[j] - t[i])[keep]))


def play_command(bag, out, rate):
    """Return the grasp-state-play command that plays ``bag`` and records into ``out``."""
    return [sys.executable, '-m', 'grasp_state_monitor.cli.play', str(bag), '--rate',
            str(rate), '--record', str(out), '--domain-id', str(TEST_DOMAIN_ID), '--storage',
            'mcap', '--wait', '20']


def test_play_command_records_the_node_outputs(scenarios, tmp_path):
    item = scenarios['set1_opening_ejection']
    out = tmp_path / 'live'
    with monitor_node(item['config'], tmp_path / 'log'):
        done = subprocess.run(play_command(item['bag'], out, 1), capture_output=True,
                              text=True, timeout=120,
                              env={**os.environ, 'ROS_LOG_DIR': str(tmp_path / 'log')})
    assert done.returncode == 0, done.stderr
    assert f'{item["bag"]}: played' in done.stdout and f'{out}: recorded' in done.stdout
    recorded = read_bag(out)
    compare('set1_opening_ejection (grasp-state-play)', item['result'], recorded)


def test_a_bag_played_again_into_a_running_node_is_warned_of(scenarios, tmp_path):
    """Its stamps are older than what the node accepted: no grasp_state, and a warning."""
    item = scenarios['set1_opening_ejection']
    env = {**os.environ, 'ROS_LOG_DIR': str(tmp_path / 'log')}
    with monitor_node(item['config'], tmp_path / 'log'):
        runs = [subprocess.run(play_command(item['bag'], tmp_path / f'live{i}', 1),
                               capture_output=True, text=True, timeout=120, env=env)
                for i in range(2)]
    assert [r.returncode for r in runs] == [0, 0]
    assert 'published no grasp_state' not in runs[0].stderr
    assert 'the node published no grasp_state while the bag played' in runs[1].stderr
    assert STATE_TOPIC not in read_bag(tmp_path / 'live1') or not read_bag(
        tmp_path / 'live1')[STATE_TOPIC][1]


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_play_command_stopped_by_a_signal_keeps_the_recording(scenarios, tmp_path, sig):
    """A signal while the bag plays: exit 1, no traceback, the recording so far reads back."""
    item = scenarios['set1_opening_ejection']
    out = tmp_path / 'live'
    env = {**os.environ, 'ROS_LOG_DIR': str(tmp_path / 'log')}
    with (monitor_node(item['config'], tmp_path / 'log'),
          running(play_command(item['bag'], out, 0.02), env=env) as proc):
        deadline = time.monotonic() + 30.0
        while not out.exists() and time.monotonic() < deadline:  # recording started
            time.sleep(0.1)
        time.sleep(3.0)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=15)
    assert proc.returncode == 1, stdout + stderr
    assert 'Traceback' not in stderr, stderr
    if sig == signal.SIGTERM:  # Ctrl-C interrupts the playing as KeyboardInterrupt
        assert f'{item["bag"]}: stopped after ' in stdout, stdout + stderr
    assert f'{out}: recorded ' in stdout, stdout
    recorded = read_bag(out)
    states = recorded[STATE_TOPIC][1]
    assert len(states) > 0
    assert {outcome_name(m.data[9]) for _, m in states} <= _OUTCOMES | {'NO_CONTACT', 'STALE'}


def test_what_a_recording_does_not_find_is_said(ros_context):
    """No such node, a node that publishes nothing, a node without an expected topic."""
    from grasp_state_monitor.bags.reader import BagError
    from std_msgs.msg import String

    with driver(ros_context) as node:
        silent = rclpy.create_node('silent_node', context=ros_context)
        talker = rclpy.create_node('talker_node', namespace='/arm', context=ros_context)
        talker.create_publisher(String, 'chatter', 10)
        try:
            cases = [('no_such_node', '/', (),
                      'node /no_such_node: not found after 1 s (is it running, on the same '
                      'ROS_DOMAIN_ID?)'),
                     ('silent_node', '/', (), 'node /silent_node: publishes no topic after 1 s'),
                     ('talker_node', '/arm/', ('/arm/outcome',),
                      'node /arm/talker_node: does not publish /arm/outcome after 1 s')]
            for name, namespace, expect, message in cases:
                with pytest.raises(BagError) as info:
                    node_output_topics(node, name, namespace, timeout_s=1.0, expect=expect)
                assert str(info.value) == message
        finally:
            silent.destroy_node()
            talker.destroy_node()
