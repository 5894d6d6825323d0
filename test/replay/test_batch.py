"""The batch replay gives the live supervisor's reports, value for value; the CDR decoder.

The batch replay reads a bag in pieces (:data:`~grasp_state_monitor.replay.batch.
PIECE_MESSAGES` messages at a time, carrying the join's, the supervisor's and the analysis'
state across); the same suite runs with pieces of 1, 2, 3, 7, ... messages, so that a piece
boundary falls on every message of a short bag, and on bags cut at chosen awkward places.

The equality suite: every catalogue bag (MuJoCo, clean and with noise and dropouts, sqlite3
and mcap) and randomized bags (gaps, stale streams, NaN contacts and angles, contacts beyond
the fingertip, wrong frames, reordered messages, stamps older than their stream's last, two
fingers, efforts in their own messages, empty velocity arrays) are replayed in columns
(``method='batch'``) and message by message as the node's callbacks feed the supervisor
(``method='messages'``); every field of every report (all of
:data:`~grasp_state_monitor.supervision.fields.REPORT_FIELDS`, so a field added there is
compared with no change here), the timeline rows (:data:`TIMELINE_COLUMNS`) and the summary
must be equal. The decoder is compared with rosbags' deserialization on every message of
the test bags, in both storages.
"""

import math
from pathlib import Path
import random
import shutil

from grasp_state_monitor.bags import write_bag
from grasp_state_monitor.bags.cdr import decode_joint_states, decode_point_stamped
from grasp_state_monitor.bags.reader import JOINT_STATE, POINT_STAMPED
from grasp_state_monitor.bags.writer import (
    clock,
    EPOCH_NS,
    jazzy_typestore,
    joint_state,
    point_stamped,
    write_messages,
)
from grasp_state_monitor.replay import batch as batch_module
from grasp_state_monitor.replay.bag_replay import load_config, replay_bag, topic_map
from grasp_state_monitor.sim import CATALOGUE, simulate
from grasp_state_monitor.supervision.checks import (
    contact_problem,
    contacts_accepted,
    joint_problem,
    joints_accepted,
)
from grasp_state_monitor.supervision.fields import REPORT_FIELDS, TIMELINE_COLUMNS
import numpy as np
import pytest
from test_replay import catalogue, cli, scenario_parameters, write_scenario_config
import yaml


def same(a, b):
    """Equal, with NaN equal to NaN (and of the same type)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def assert_same_replay(bag, config, method_expected='batch', piece=None, live=None):
    """Replay ``bag`` both ways; assert every report field, row and summary value equal.

    ``piece``: the batch replay's piece (messages), None for its default; ``live``: the
    per-message replay already made.
    """
    topics = topic_map(config)
    if live is None:
        live = replay_bag(bag, config, topics, method='messages', keep_reports=True)
    saved = batch_module.PIECE_MESSAGES
    batch_module.PIECE_MESSAGES = piece or saved
    try:
        batch = replay_bag(bag, config, topics, method='batch', keep_reports=True)
    finally:
        batch_module.PIECE_MESSAGES = saved
    assert batch.method == method_expected, batch.fallback
    assert len(batch.reports) == len(live.reports) == len(live.rows) == len(batch.rows)
    for i, (r, s) in enumerate(zip(live.reports, batch.reports, strict=True)):
        for f in REPORT_FIELDS:
            a, b = getattr(r, f.attr), getattr(s, f.attr)
            assert same(a, b), f'{bag}: report {i}: {f.attr}: {a!r} (live) != {b!r} (batch)'
    for i, (r, s) in enumerate(zip(live.rows, batch.rows, strict=True)):
        assert len(r) == len(s) == len(TIMELINE_COLUMNS)
        for c, a, b in zip(TIMELINE_COLUMNS, r, s, strict=True):
            assert same(a, b), f'{bag}: row {i}: {c}: {a!r} != {b!r}'
    one, two = live.summary(), batch.summary()
    one.pop('wall_time_s'), two.pop('wall_time_s')
    assert one == two
    assert live.error == batch.error and live.warnings == batch.warnings
    return batch


# -- the catalogue ----------------------------------------------------------------------------


@pytest.mark.parametrize('name', sorted(CATALOGUE))
def test_batch_replay_of_the_catalogue_is_the_live_supervisors(tmp_path_factory, name):
    item = catalogue(tmp_path_factory)[name]
    assert_same_replay(item['bag'], load_config(item['config']))


NOISY = ('set1_proximal_loss', 'set2_closing_ejection', 'set1_line_equilibrium',
         'soft_gripper_circle_equilibrium', 'example_friction', 'set1_hyperextension')


def noisy_bag(tmp_path_factory, name):
    """Write a noisy mcap bag of a catalogue scenario; return it and its configuration."""
    root = tmp_path_factory.mktemp(f'noisy_{name}')
    scenario = CATALOGUE[name]
    run = simulate(scenario, rate=200.0, noise_std=0.002, dropout=0.05, seed=3)
    write_bag(run.samples, root / 'bag', storage='mcap')
    config = write_scenario_config(scenario, root / 'config.yaml',
                                   tmp_path_factory.getbasetemp() / 'plane_cache')
    return root / 'bag', load_config(config)


@pytest.mark.parametrize('name', NOISY)
def test_batch_replay_of_noisy_mcap_bags_is_the_live_supervisors(tmp_path_factory, name):
    """Noise, 5 % dropouts (gaps, sample-and-hold), mcap storage; pieces of 1 and 7."""
    bag, config = noisy_bag(tmp_path_factory, name)
    live = assert_same_replay(bag, config)
    for piece in (1, 7):
        assert_same_replay(bag, config, piece=piece)
    assert live.messages > 100


# -- randomized bags --------------------------------------------------------------------------

FINGERS = ('index', 'thumb')


def random_config(path, cache, rng, two_fingers):
    """Write a parameter file of one or two catalogue fingers, with an actuator joint."""
    scenarios = [CATALOGUE[s] for s in rng.sample(sorted(CATALOGUE), 2)]
    names = FINGERS if two_fingers else FINGERS[:1]
    ros = {'fingers': list(names), 'plane': {'k2_steps': 60, 'theta2_steps': 60,
                                             'cache_dir': str(cache)},
           'image_rate': 0.0, 'contact_timeout': rng.choice([0.05, 0.25]),
           'joint_timeout': rng.choice([0.1, 0.5])}
    for name, scenario in zip(names, scenarios, strict=False):
        ros[name] = scenario_parameters(scenario, cache)['grasp_state_monitor'][
            'ros__parameters']['finger']
        ros[name]['joints'] = {'actuator': f'{name}_actuator'}
        ros[name]['frames'] = {'proximal': f'{name}_proximal_link',
                               'distal': f'{name}_distal_link'}
    path.write_text(yaml.safe_dump({'grasp_state_monitor': {'ros__parameters': ros}}))
    return load_config(path), scenarios


def random_messages(rng, config, scenarios, hostile):
    """Messages of a random grasp: a slide of the contacts with gaps, stalls and faults.

    ``hostile`` adds samples the checks refuse (NaN angles, contacts beyond the tip, wrong
    frames); ``'order'`` adds stamps older than their stream's last.
    """
    ts = jazzy_typestore()
    fingers = config.monitor.fingers
    t_ns, out = 1_000_000_000, []
    n = rng.randint(150, 300)
    stall = {f.name: rng.randint(20, n) for f in fingers}     # a contact stream stops there
    state = {f.name: [0.3, rng.uniform(0.1, 1.2), rng.uniform(0.2, 0.95)] for f in fingers}
    for i in range(n):
        t_ns += rng.choice([2_000_000, 5_000_000, 5_000_000, 80_000_000 if i % 50 == 7 else
                            5_000_000])
        batch = []
        names, pos, vel, eff = [], [], [], []
        for f, sc in zip(fingers, scenarios, strict=False):
            th1, th2, k = state[f.name]
            th1 += rng.uniform(-0.01, 0.02)
            th2 += rng.uniform(-0.01, 0.01)
            k = min(max(k + rng.uniform(-0.02, 0.03), 0.0), 1.05)
            state[f.name] = [th1, th2, k]
            bad = hostile and rng.random() < 0.03
            names += [f.proximal_joint, f.distal_joint]
            pos += [th1, math.nan if bad else th2]
            vel += [math.nan if rng.random() < 0.5 else rng.uniform(-1, 1), 0.0]
            if rng.random() < 0.8:
                names.append(f.actuator_joint)
                pos.append(0.0)
                vel.append(0.0)
                eff.extend([math.nan, math.nan, rng.choice([math.nan, 0.0, 0.5, 1.0, 2.0])])
            else:
                eff.extend([math.nan, math.nan])
            l1, l2 = sc.model['l1'], sc.model['l2']
            stamp = t_ns - rng.choice([0, 0, 0, 1_000_000])
            for which, length, x in (('proximal', l1, 0.5 * l1 if rng.random() < 0.6
                                      else math.nan), ('distal', l2, k * l2)):
                if rng.random() < 0.07 or (which == 'distal' and i > stall[f.name]
                                           and i < stall[f.name] + 40):
                    continue                                   # lost message, or a stall
                if rng.random() < 0.1:
                    x = math.nan                               # no contact
                frame = f'{f.name}_{which}_link' if not (hostile and rng.random() < 0.02) \
                    else 'elsewhere'
                if hostile and rng.random() < 0.02:
                    x = 1.5 * length                           # beyond the phalanx
                topic = f'/{f.name}/contact/{which}'
                batch.append((topic, POINT_STAMPED, stamp, point_stamped(stamp, frame, x,
                                                                         typestore=ts)))
        if len(eff) != len(names):
            eff = eff[:len(names)]
        jstamp = t_ns - (300_000_000 if hostile == 'order' and (i == n // 2 or rng.random() < 0.02)
                         else 0)
        if rng.random() > 0.05 or jstamp != t_ns:
            if rng.random() < 0.2:
                msg = ts.types[JOINT_STATE](header=joint_state(jstamp, [], [], [], [],
                                                               typestore=ts).header,
                                            name=names, position=np.array(pos),
                                            velocity=np.zeros(0), effort=np.zeros(0))
            else:
                msg = joint_state(jstamp, names, pos, vel, eff, typestore=ts)
            batch.append(('/joint_states', JOINT_STATE, t_ns, msg))
        if rng.random() < 0.1:
            actuators = [f.actuator_joint for f in fingers]
            batch.append(('/joint_states', JOINT_STATE, t_ns, joint_state(
                t_ns, actuators, [0.0] * len(actuators), [0.0] * len(actuators),
                [rng.uniform(0.1, 2.0)] * len(actuators), typestore=ts)))
        rng.shuffle(batch)                          # contacts before the joint state, etc.
        out.append(('/clock', 'rosgraph_msgs/msg/Clock', t_ns, clock(t_ns, ts)))
        out += [(topic, kind, t_ns, msg) for topic, kind, _, msg in batch]
    return out


@pytest.mark.parametrize('seed', range(12))
def test_batch_replay_of_randomized_bags_is_the_live_supervisors(tmp_path, seed):
    rng = random.Random(seed)
    hostile = [False, True, 'order'][seed % 3]
    config, scenarios = random_config(tmp_path / 'config.yaml', tmp_path / 'cache', rng,
                                      two_fingers=seed % 2 == 1)
    messages = random_messages(rng, config, scenarios, hostile)
    bag = tmp_path / 'bag'
    write_messages(bag, messages, storage=['sqlite3', 'mcap'][seed % 2])
    expected = 'messages' if hostile == 'order' else 'batch'
    batch = assert_same_replay(bag, config, expected, piece=[1, 2, 3, 50][seed % 4])
    if hostile == 'order':
        assert 'stamp refused' in batch.fallback
    if hostile:   # what the checks refused reaches the summary, counted, both ways
        assert any(' input samples were refused (' in w for w in batch.warnings)
    assert len(batch.rows) > 50
    levels = {row[2] for row in batch.rows}
    assert 'STALE' in levels and len(levels) >= 2


# -- fallbacks --------------------------------------------------------------------------------


def write_held_grasp(bag, instants, extra):
    """Write ``instants`` of a held set-1 grasp at 200 Hz; ``extra(k)``: more joints at k.

    ``extra`` returns the ``(names, positions)`` added to instant k's JointState.
    """
    def messages():
        for k in range(instants):
            t = EPOCH_NS + k * 5_000_000
            names, positions = extra(k)
            yield '/joint_states', JOINT_STATE, t, joint_state(
                t, ['finger_joint_1', 'finger_joint_2', *names], [0.4, 0.5, *positions], [], [])
            for which, x in (('proximal', 0.5), ('distal', 0.4)):
                yield (f'/finger/contact/{which}', POINT_STAMPED, t,
                       point_stamped(t, f'finger_{which}_link', x))

    write_messages(bag, messages())
    return bag


def test_a_joint_state_naming_a_joint_twice_is_refused_both_ways(tmp_path_factory, tmp_path):
    config = load_config(catalogue(tmp_path_factory)['set1_equilibrium']['config'])
    # now and then a joint named twice
    bag = write_held_grasp(tmp_path / 'bag', 300, lambda k: (
        (['finger_joint_2'], [1.4]) if k % 50 == 49 else ([], [])))
    result = assert_same_replay(bag, config, 'messages')
    assert 'names a joint twice' in result.fallback
    assert any('6 input samples were refused (duplicate_joint 6)' in w for w in result.warnings)


def test_a_joint_state_wider_than_a_hand_is_left_to_the_messages(tmp_path_factory, tmp_path):
    # decoded in columns, one JointState of N names made every message of its piece N wide
    from grasp_state_monitor.bags.cdr import JOINTS_MAX

    config = load_config(catalogue(tmp_path_factory)['set1_equilibrium']['config'])
    wide = [f'other_{i}' for i in range(JOINTS_MAX + 1)]
    bag = write_held_grasp(tmp_path / 'bag', 100, lambda k: (
        (wide, [0.0] * len(wide)) if k == 50 else ([], [])))
    result = assert_same_replay(bag, config, 'messages')
    assert 'cannot be decoded' in result.fallback and result.error is None


def test_bags_the_batch_does_not_take_are_replayed_message_by_message(tmp_path_factory,
                                                                      tmp_path):
    item = catalogue(tmp_path_factory)['set2_closing_ejection']
    config = load_config(item['config'])
    bag = tmp_path / 'bag'
    shutil.copytree(item['bag'], bag)
    meta = bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('message_count: ', 'message_count: 1', 1))
    result = assert_same_replay(bag, config, 'messages')
    assert 'message counts' in result.fallback and result.error


def test_the_command_replays_in_columns_unless_asked_per_message(tmp_path_factory, tmp_path):
    item = catalogue(tmp_path_factory)['set1_proximal_loss']
    for flag, out in (((), 'a'), (('--per-message',), 'b')):
        assert cli(item['bag'], '--config', item['config'], '--out', tmp_path / out,
                   '--no-report', *flag) == 0
    for name in ('timeline.csv', 'summary.json'):
        one = (tmp_path / 'a' / 'bag' / name).read_text().splitlines()
        two = (tmp_path / 'b' / 'bag' / name).read_text().splitlines()
        assert [x for x in one if 'wall_time_s' not in x] == [
            x for x in two if 'wall_time_s' not in x]
    with pytest.raises(ValueError, match='method'):
        replay_bag(item['bag'], load_config(item['config']),
                   topic_map(load_config(item['config'])), method='fast')


# -- the column checks are the scalar ones ----------------------------------------------------


def test_column_checks_accept_what_the_scalar_checks_accept():
    rng = np.random.default_rng(0)
    th1 = rng.choice([0.1, np.nan, np.inf, -0.3], 400)
    th2 = rng.uniform(-3.5, 5.0, 400)
    th2[::17] = np.nan
    got = joints_accepted(th1, th2, (0.0, 1.5))
    want = [joint_problem('f', a, b, (0.0, 1.5)) is None for a, b in zip(th1, th2, strict=True)]
    assert got.tolist() == want
    x = rng.uniform(-0.1, 1.2, 400)
    x[::7] = np.nan
    x[::11] = np.inf
    x[3] = 1.0 + 1e-10
    frames = rng.choice(['', 'a', 'b'], 400)
    ok = np.array([not (f and f != 'a') for f in frames])
    got = contacts_accepted(x, ok, 1.0)
    want = [contact_problem('c', 'distal', v, f, 'a', 1.0) is None
            for v, f in zip(x, frames, strict=True)]
    assert got.tolist() == want


# -- the decoder against rosbags --------------------------------------------------------------


def rosbags_messages(bag):
    """Every message of a bag: (topic, raw, deserialized) with rosbags."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        return [(c.topic, c.msgtype, raw, r.deserialize(raw, c.msgtype))
                for c, _, raw in r.messages()]


def assert_decoded_like_rosbags(messages):
    joints = [(raw, m) for _, kind, raw, m in messages if kind == JOINT_STATE]
    points = [(raw, m) for _, kind, raw, m in messages if kind == POINT_STAMPED]
    cols = decode_joint_states([raw for raw, _ in joints])
    for i, (_, m) in enumerate(joints):
        names, npos, nvel, neff = cols.layouts[cols.layout[i]]
        assert names == tuple(m.name)
        assert (npos, nvel, neff) == (len(m.position), len(m.velocity), len(m.effort))
        assert cols.stamp[i] == m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        for values, array in ((cols.position, m.position), (cols.velocity, m.velocity),
                              (cols.effort, m.effort)):
            assert np.array_equal(values[i, :len(array)], np.asarray(array), equal_nan=True)
            assert np.isnan(values[i, len(array):]).all()
        for name in set(m.name):
            j = max(k for k, n in enumerate(m.name) if n == name)   # the last one counts
            want = float(m.position[j]) if j < len(m.position) else math.nan
            assert same(float(cols.column(name, cols.position)[i]), want)
    p = decode_point_stamped([raw for raw, _ in points])
    for i, (_, m) in enumerate(points):
        assert same(float(p.x[i]), float(m.point.x))
        assert p.frame_id[i] == m.header.frame_id
        assert p.stamp[i] == m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    return len(joints), len(points)


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_decoder_gives_rosbags_values_on_every_message_of_the_test_bags(
        tmp_path_factory, tmp_path, storage):
    total = [0, 0]
    for name, item in sorted(catalogue(tmp_path_factory).items())[::3]:
        bag = item['bag']
        if storage == 'mcap':
            bag = tmp_path / name
            write_bag(item['run'].samples, bag, storage='mcap')
        for k, v in enumerate(assert_decoded_like_rosbags(rosbags_messages(bag))):
            total[k] += v
    # Randomized layouts: names of several lengths, empty arrays, frames, NaN, big endian.
    rng = random.Random(5)
    ts = jazzy_typestore()
    msgs = []
    for i in range(300):
        n = rng.randint(0, 4)
        names = [''.join(rng.choice('abcxyz_') for _ in range(rng.randint(1, 9)))
                 for _ in range(n)]
        arrays = [np.array([rng.choice([rng.uniform(-9, 9), math.nan]) for _ in range(n)])
                  if rng.random() < 0.7 else np.zeros(0) for _ in range(3)]
        frame = rng.choice(['', 'f', 'frame_of_seven', 'x' * rng.randint(1, 12)])
        header = point_stamped(1_000_000_000 + i * 1_234_567, frame, 0.0, typestore=ts).header
        msgs.append(('/joint_states', JOINT_STATE, 0, ts.types[JOINT_STATE](
            header=header, name=names, position=arrays[0], velocity=arrays[1],
            effort=arrays[2])))
        msgs.append(('/p', POINT_STAMPED, 0, point_stamped(
            rng.randint(0, 2**40), frame, rng.choice([math.nan, rng.uniform(-1, 1)]),
            typestore=ts)))
    random_messages_ = [(t, kind, bytes(ts.serialize_cdr(m, kind)), m) for t, kind, _, m in msgs]
    big = [(t, kind, bytes(ts.serialize_cdr(m, kind, little_endian=False)), m)
           for t, kind, _, m in msgs[:40]]
    assert assert_decoded_like_rosbags(random_messages_) == (300, 300)
    assert assert_decoded_like_rosbags(big) == (20, 20)
    assert total[0] > 500 and total[1] > 1000


# -- the batch replay's predictions, many states in one call -----------------------------------


def test_many_states_predicted_at_once_are_predicted_as_one_by_one():
    """The batch's call (predict_many) gives forces_and_prediction's answers, value for value.

    Slides with jumps, two-contact states and a signed zero theta2, for every shape.
    """
    from grasp_state_monitor.core.march.prediction import forces_and_prediction, predict_many
    from grasp_state_monitor.core.model.contact import ContactShape

    config = load_config(Path(__file__).resolve().parents[2] / 'config' / 'set2.yaml')
    finger = config.monitor.fingers[0].finger
    rng = np.random.default_rng(2)
    run = [(rng.choice([None, 0.3 * finger.l1]), k, th, float(rng.choice([0.6, 1.0])))
           for k, th in zip(np.linspace(0.2, 0.95, 40) * finger.l2,
                            np.linspace(0.1, 1.2, 40), strict=True)]
    run += [(None, 0.6 * finger.l2, 0.0, 1.0), (None, 0.6 * finger.l2, -0.0, 1.0)]
    states = [run[i] for i in rng.integers(0, len(run), 300)] + run
    k1, k2, th, ta = (np.array([math.nan if v is None else v for v in col], dtype=float)
                      for col in zip(*states, strict=True))
    for shape in (ContactShape.point(), ContactShape.circle(0.2 * finger.l2),
                  ContactShape.line(0.1 * finger.l2)):
        many = predict_many(finger, shape, k1, k2, 0.0, th, ta)
        for i, (a, b, c, d) in enumerate(states):
            f1, f2, one = forces_and_prediction(finger, shape, a, b, 0.0, c, d)
            assert (many.f1[i], many.f2[i], many.at(i)) == (f1, f2, one), (shape, i)
