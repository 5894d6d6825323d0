"""The replay as a pipeline of processes: the same files and reports as in one process.

The reading child (:func:`~grasp_state_monitor.replay.pipeline.forked_items`) and the writing
child (:class:`~grasp_state_monitor.replay.pipeline.ForkedConsumer`) are real forked
processes here: their items, their failures and their deaths are held to what the replay in
one process gives, and a replay forked is held to one that is not, report for report and
file for file, on noisy bags cut into many pieces and on a bag that falls back on the
messages half-way.
"""

import math
import os
import random
import signal

from grasp_state_monitor.bags.writer import write_messages
from grasp_state_monitor.replay import batch as batch_module
from grasp_state_monitor.replay.bag_replay import load_config, replay_bag, topic_map
from grasp_state_monitor.replay.fleet import timeline_consumers
from grasp_state_monitor.replay.pipeline import (
    can_fork,
    CHILD_NICENESS,
    FORK_MIN_BYTES,
    forked_items,
    ForkedConsumer,
    worth_forking,
)
from grasp_state_monitor.replay.timeline import TimelineWriter
from grasp_state_monitor.supervision.fields import (
    REPORT_FIELDS,
    row_columns,
    TIMELINE_COLUMNS,
    timeline_kind,
)
import numpy as np
import pytest
from test_batch import noisy_bag, random_config, random_messages, same

pytestmark = pytest.mark.skipif(not can_fork(), reason='needs fork and a second CPU')


def numbers(n, fail_at=None):
    for i in range(n):
        if i == fail_at:
            raise ValueError(f'bad item {i}')
        yield {'i': i, 'values': np.arange(i, dtype=float)}


def test_the_items_come_in_order_from_the_child():
    got = list(forked_items(lambda: numbers(50), str))
    assert [g['i'] for g in got] == list(range(50))
    assert all(np.array_equal(g['values'], np.arange(g['i'], dtype=float)) for g in got)


def niceness():
    yield os.nice(0)


def test_the_children_yield_the_cpu_to_the_supervision():
    """The reading child runs CHILD_NICENESS nicer than this process (the supervision)."""
    mine = os.nice(0)
    assert list(forked_items(niceness, str)) == [min(mine + CHILD_NICENESS, 19)]


def test_a_failure_in_the_child_is_the_last_item_naming_it():
    got = list(forked_items(lambda: numbers(10, fail_at=4), str))
    assert [g['i'] for g in got[:4]] == [0, 1, 2, 3]
    assert got[4] == 'the reading process failed: ValueError: bad item 4'
    assert len(got) == 5


def killed_after(n):
    yield from range(n)
    os.kill(os.getpid(), signal.SIGKILL)
    yield n


def test_a_child_that_dies_is_the_last_item_with_its_exit_code():
    got = list(forked_items(lambda: killed_after(3), str))
    assert got == [0, 1, 2, f'the reading process ended (exit code {-signal.SIGKILL})']


def test_closing_early_ends_the_child():
    items = forked_items(lambda: numbers(10**6), str)
    assert next(items)['i'] == 0
    frame = items.gi_frame
    items.close()
    child = frame.f_locals['child']
    assert not child.is_alive() and child.exitcode is not None


def random_columns(rng, n):
    """Return ``n`` timeline rows as columns, with -0.0, NaN, inf and texts to quote."""
    def value(kind):
        if kind == 'number':
            return rng.choice([0.0, -0.0, math.nan, math.inf, 1 / 3, 1e16, rng.random()])
        if kind == 'flag':
            return rng.random() < 0.5
        if kind == 'level':
            return rng.choice(['OK', 'WARN', 'STALE'])
        return rng.choice(['', 'plain', 'a, b', 'say "so"', 'two\nlines'])

    kinds = [timeline_kind(c) for c in TIMELINE_COLUMNS]
    return row_columns([tuple(value(k) for k in kinds) for _ in range(n)])


def test_the_writer_in_a_child_writes_the_file_of_one_in_this_process(tmp_path):
    rng = random.Random(4)
    pieces = [random_columns(rng, n) for n in (0, 1, 17, 300, 5)]
    here = TimelineWriter(tmp_path / 'here.csv')
    there = ForkedConsumer(TimelineWriter(tmp_path / 'there.csv'))
    for piece in pieces:
        here.feed(piece)
        there.feed(piece)
    here.finish()
    there.finish()
    assert (tmp_path / 'there.csv').read_bytes() == (tmp_path / 'here.csv').read_bytes()
    assert there.rows == here.rows == 323 and there.error is None
    assert there.path == tmp_path / 'there.csv'


def test_a_discarded_writer_writes_nothing_more(tmp_path):
    rng = random.Random(5)
    there = ForkedConsumer(TimelineWriter(tmp_path / 'there.csv'))
    header = (tmp_path / 'there.csv').read_bytes()
    there.discard()
    there.feed(random_columns(rng, 50))   # gone: nothing written, no error raised
    assert (tmp_path / 'there.csv').read_bytes() == header


class Failing:
    """A consumer that fails on its first piece."""

    error = None

    def feed(self, columns):
        """Fail."""
        raise RuntimeError('cannot take it')

    def finish(self):
        """Nothing to finish."""


def test_a_writer_that_fails_in_its_child_says_so_in_its_error():
    there = ForkedConsumer(Failing())
    there.feed({'x': np.zeros(2)})
    there.finish()
    assert isinstance(there.error, OSError)
    assert str(there.error) == 'RuntimeError: cannot take it'


def replayed(bag, config, out, fork, piece=None):
    saved = batch_module.PIECE_MESSAGES
    batch_module.PIECE_MESSAGES = piece or saved
    try:
        result = replay_bag(bag, config, topic_map(config), keep_reports=True, fork=fork,
                            consumers=lambda: timeline_consumers(out, None, False, fork))
    finally:
        batch_module.PIECE_MESSAGES = saved
    return result


def assert_same(one, two, out_one, out_two):
    assert len(one.reports) == len(two.reports) > 0
    for i, (r, s) in enumerate(zip(one.reports, two.reports, strict=True)):
        for f in REPORT_FIELDS:
            a, b = getattr(r, f.attr), getattr(s, f.attr)
            assert same(a, b), f'report {i}: {f.attr}: {a!r} != {b!r}'
    a, b = one.summary(), two.summary()
    a.pop('wall_time_s'), b.pop('wall_time_s')
    assert a == b and one.method == two.method and one.fallback == two.fallback
    assert (out_one / 'timeline.csv').read_bytes() == (out_two / 'timeline.csv').read_bytes()
    assert two.consumers[0].rows == one.consumers[0].rows == len(one.reports)


@pytest.mark.parametrize('piece', [None, 97])
def test_a_forked_replay_is_the_replay_in_one_process(tmp_path_factory, tmp_path, piece):
    bag, config = noisy_bag(tmp_path_factory, 'set2_closing_ejection')
    one = replayed(bag, config, tmp_path / 'one', False, piece)
    two = replayed(bag, config, tmp_path / 'two', True, piece)
    assert two.method == 'batch'
    assert_same(one, two, tmp_path / 'one', tmp_path / 'two')


def test_a_forked_replay_that_falls_back_on_the_messages_is_the_same(tmp_path):
    """A stamp refused half-way: the forked pieces so far are dropped, the writer too."""
    rng = random.Random(2)
    config, scenarios = random_config(tmp_path / 'config.yaml', tmp_path / 'cache', rng,
                                      two_fingers=False)
    bag = tmp_path / 'bag'
    write_messages(bag, random_messages(rng, config, scenarios, 'order'), storage='mcap')
    one = replayed(bag, config, tmp_path / 'one', False, 20)
    two = replayed(bag, config, tmp_path / 'two', True, 20)
    assert two.method == 'messages' and 'stamp refused' in two.fallback
    assert_same(one, two, tmp_path / 'one', tmp_path / 'two')
    assert isinstance(two.consumers[0], ForkedConsumer)


def test_a_bag_the_reading_child_cannot_open_is_left_to_the_messages(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9')
    config = load_config('config/set2.yaml')
    result = replay_bag(bag, config, topic_map(config), fork=True)
    assert result.method == 'messages' and result.fallback.startswith('rosbags: ')
    assert result.error


def test_a_bag_is_worth_forking_from_its_storage_size(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}')
    with (bag / 'bag_0.mcap').open('wb') as fh:
        fh.truncate(FORK_MIN_BYTES - 1)
    assert not worth_forking(bag)
    with (bag / 'bag_1.db3').open('wb') as fh:
        fh.truncate(1)
    assert worth_forking(bag)
    ros1 = tmp_path / 'run.bag'
    with ros1.open('wb') as fh:
        fh.truncate(FORK_MIN_BYTES)
    assert worth_forking(ros1) and not worth_forking(tmp_path / 'nothing')


def test_the_command_forks_for_a_long_bag_and_writes_the_files_of_one_process(
        tmp_path_factory, tmp_path, monkeypatch):
    """Every bag long enough here: the command's files equal the per-message replay's."""
    from grasp_state_monitor.replay import pipeline
    from test_replay import cli

    bag, _ = noisy_bag(tmp_path_factory, 'set1_proximal_loss')
    path = bag.parent / 'config.yaml'
    made = []
    real = pipeline.ForkedConsumer.__init__

    def counted(self, consumer):
        made.append(consumer)
        real(self, consumer)

    monkeypatch.setattr(pipeline, 'FORK_MIN_BYTES', 0)
    monkeypatch.setattr(pipeline.ForkedConsumer, '__init__', counted)
    assert cli(bag, '--config', path, '--out', tmp_path / 'a', '--no-report') == 0
    assert len(made) == 1
    monkeypatch.setattr(pipeline, 'FORK_MIN_BYTES', 1 << 62)
    assert cli(bag, '--config', path, '--out', tmp_path / 'b', '--no-report') == 0
    assert len(made) == 1
    for name in ('timeline.csv', 'grasps.csv', 'summary.json'):
        one, two = ([x for x in (tmp_path / d / 'bag' / name).read_text().splitlines()
                     if 'wall_time_s' not in x] for d in 'ab')
        assert one == two and len(one) >= 2


@pytest.mark.parametrize('seed', [0, 1, 3, 4])
def test_every_joined_state_is_predicted_ahead_of_its_instant(tmp_path, seed, monkeypatch):
    """The preparation's states are the instants' own: no instant predicts for itself.

    Randomized bags (two fingers, efforts in and out of their timeout, NaN contacts,
    contacts on the joint's axis, refused samples), in this process and forked.
    """
    from grasp_state_monitor.supervision import finger as finger_module

    rng = random.Random(seed)
    config, scenarios = random_config(tmp_path / 'config.yaml', tmp_path / 'cache', rng,
                                      two_fingers=seed % 2 == 1)
    bag = tmp_path / 'bag'
    write_messages(bag, random_messages(rng, config, scenarios, seed % 3 == 1),
                   storage=['sqlite3', 'mcap'][seed % 2])
    real = finger_module.forces_and_prediction
    own = []

    def counted(*args, **kwargs):
        own.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(finger_module, 'forces_and_prediction', counted)
    for fork in (False, True):
        result = replay_bag(bag, config, topic_map(config), keep_reports=True, fork=fork)
        assert result.method == 'batch' and len(result.reports) > 50
        assert own == []
