"""The replay in pieces: the same files whatever the cuts, and nothing kept of the whole bag.

The batch replay reads a bag a piece at a time and hands the timeline on in pieces to its
consumers (``timeline.csv``, the figure's sample of it): the files must be those of a
whole-bag run, byte for byte, wherever the pieces are cut, in particular at awkward places
(mid-grasp, mid-slide, between a joint state and the contact of the same instant). The CSV
writer is held to the :mod:`csv` module's own writing of the same rows.
"""

import csv
import io
import itertools
import json
import math
from pathlib import Path
import random

from grasp_state_monitor.bags import write_bag
from grasp_state_monitor.bags.reader import JointSample as BagJointSample
from grasp_state_monitor.bags.salvage import iter_bag_samples
from grasp_state_monitor.replay import bag_replay, batch
from grasp_state_monitor.replay.bag_replay import BagReplay, load_config, replay_bag, topic_map
from grasp_state_monitor.replay.timeline import csv_text, TimelineWriter, write_timeline
from grasp_state_monitor.sim import CATALOGUE, simulate
from grasp_state_monitor.supervision.fields import (
    FLAG,
    LEVEL,
    row_columns,
    TEXT,
    TIMELINE_COLUMNS,
    timeline_columns,
    timeline_kind,
)
from grasp_state_monitor.viz import report as report_module
from grasp_state_monitor.viz.report import ReportTimeline
import numpy as np
import pytest
from test_batch import assert_same_replay
from test_replay import cli, write_scenario_config


def old_csv(rows):
    """Return the timeline as the csv module writes it, each cell as written before."""
    def cell(value):
        if isinstance(value, float):
            return repr(value) if value == value and value not in (math.inf, -math.inf) else (
                'nan' if value != value else ('inf' if value > 0 else '-inf'))
        return str(value)

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    writer.writerow(TIMELINE_COLUMNS)
    writer.writerows([cell(v) for v in row] for row in rows)
    return buf.getvalue()


def random_rows(rng, n):
    """Timeline rows with every kind of awkward value: -0.0, NaN, inf, texts to quote."""
    texts = ['', 'plain', 'a, b', 'say "so"', 'two\nlines', 'cr\rhere', "it's", ' lead']
    floats = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e16, 5e-324, 0.1, 1 / 3, -2.5]
    out = []
    for _ in range(n):
        row = []
        for c in TIMELINE_COLUMNS:
            if timeline_kind(c) == TEXT:
                row.append(rng.choice([*texts, f'x{rng.randint(0, 9)}']))
            elif timeline_kind(c) == LEVEL:
                row.append(rng.choice(['OK', 'WARN', 'ERROR', 'STALE']))
            elif timeline_kind(c) == FLAG:
                row.append(rng.randint(0, 1))
            else:
                row.append(rng.choice([*floats, rng.uniform(-1e3, 1e3), rng.gauss(0, 1e-9)]))
        out.append(tuple(row))
    return out


def test_the_columnar_csv_is_the_csv_modules_writing_of_the_rows(tmp_path):
    rng = random.Random(4)
    rows = random_rows(rng, 3000)
    rows += [rows[0]] * 200              # columns of few distinct values are formatted once
    expected = old_csv(rows)
    assert write_timeline(rows, tmp_path / 'a.csv').read_bytes().decode() == expected
    writer = TimelineWriter(tmp_path / 'b' / 'timeline.csv')
    start = 0
    while start < len(rows):
        stop = start + rng.choice([0, 1, 2, 65, 700])
        writer.feed(row_columns(rows[start:stop]))
        start = stop
    writer.finish()
    assert (tmp_path / 'b' / 'timeline.csv').read_bytes().decode() == expected
    assert writer.rows == len(rows) and writer.error is None
    assert csv_text(row_columns([])) == ''


def test_a_timeline_that_cannot_be_written_says_why(tmp_path):
    (tmp_path / 'file').write_text('')
    writer = TimelineWriter(tmp_path / 'file' / 'timeline.csv')
    writer.feed(row_columns(random_rows(random.Random(1), 3)))
    assert isinstance(writer.error, OSError) and writer.rows == 0


# -- bags cut at awkward places ---------------------------------------------------------------


@pytest.fixture(scope='module')
def slide(tmp_path_factory):
    """Return a noisy 1 kHz closing ejection of set 2 (grasp, slide, loss) as mcap."""
    root = tmp_path_factory.mktemp('slide')
    scenario = CATALOGUE['set2_closing_ejection']
    run = simulate(scenario, rate=1000.0, noise_std=1e-4, dropout=0.02, seed=5)
    write_bag(run.samples, root / 'bag', storage='mcap')
    config = load_config(write_scenario_config(scenario, root / 'config.yaml',
                                               tmp_path_factory.getbasetemp() / 'plane_cache'))
    return root / 'bag', config


def awkward_cuts(bag, config):
    """Return message indices after which to cut: mid-grasp, mid-slide, joint | contact.

    The messages are fed one at a time as the node is fed, to see which ones report what.
    """
    topics = topic_map(config)
    replay = BagReplay(bag_replay.build_supervisor(config, topics), keep_reports=True)
    grasp, slide, pairs = [], [], []
    previous = None
    for i, sample in enumerate(iter_bag_samples(bag, topics)):
        before = len(replay.reports)
        replay.feed(sample)
        for report in replay.reports[before:]:
            if report.distal_contact:
                grasp.append(i)
                if report.outcome == 'EJECTION_CLOSING' and report.time_to_event > 0.0:
                    slide.append(i)
        if previous is not None and type(previous) is BagJointSample and (
                type(sample) is not BagJointSample and sample.receive == previous.receive):
            pairs.append(i - 1)
        previous = sample
    assert grasp and slide and pairs
    return {'mid-grasp': grasp[len(grasp) // 3], 'mid-slide': slide[2 * len(slide) // 3],
            'joint state | its contact': pairs[len(pairs) // 2]}


def test_a_bag_cut_at_awkward_places_replays_as_a_whole(slide):
    bag, config = slide
    topics = topic_map(config)
    live = replay_bag(bag, config, topics, method='messages', keep_reports=True)
    cuts = awkward_cuts(bag, config)
    assert len(set(cuts.values())) == 3
    for where, index in cuts.items():
        result = assert_same_replay(bag, config, piece=index + 1, live=live)
        assert result.messages > 2 * (index + 1), where     # at least two cuts


@pytest.mark.parametrize('piece', [1, 3, 1000])
def test_the_files_are_the_whole_bags_wherever_the_pieces_are_cut(
        slide, tmp_path, piece, monkeypatch):
    bag = slide[0]
    config_path = bag.parent / 'config.yaml'
    assert cli(bag, '--config', config_path, '--out', tmp_path / 'whole') == 0
    monkeypatch.setattr(batch, 'PIECE_MESSAGES', piece)
    monkeypatch.setattr(bag_replay, 'PIECE_REPORTS', max(1, piece // 2))
    assert cli(bag, '--config', config_path, '--out', tmp_path / 'cut') == 0
    for name in ('timeline.csv', 'grasps.csv', 'report.png'):
        assert (tmp_path / 'cut' / 'bag' / name).read_bytes() == (
            tmp_path / 'whole' / 'bag' / name).read_bytes(), name
    one, two = ((tmp_path / out / 'bag' / 'summary.json').read_text().splitlines()
                for out in ('whole', 'cut'))
    assert [x for x in one if 'wall_time_s' not in x] == [
        x for x in two if 'wall_time_s' not in x]
    assert len(one) > 20


# -- the consumers of the timeline --------------------------------------------------------------


class Recorder:
    """A timeline consumer that keeps every piece it is fed."""

    def __init__(self, made):
        self.pieces, self.finished = [], 0
        made.append(self)

    def feed(self, columns):
        """Keep a piece."""
        assert set(columns) == set(TIMELINE_COLUMNS)
        self.pieces.append(columns)

    def finish(self):
        """Count the calls."""
        self.finished += 1


def joined(pieces):
    return {c: np.concatenate([p[c] for p in pieces]) for c in TIMELINE_COLUMNS}


def same_columns(a, b):
    for c in TIMELINE_COLUMNS:
        x, y = a[c], b[c]
        assert len(x) == len(y), c
        if x.dtype.kind == 'f':
            assert np.array_equal(x, y, equal_nan=True) and np.array_equal(
                np.signbit(x), np.signbit(y)), c
        else:
            assert x.tolist() == y.tolist(), c


@pytest.mark.parametrize('method', ['batch', 'messages'])
def test_consumers_take_the_whole_timeline_in_pieces(slide, monkeypatch, method):
    bag, config = slide
    topics = topic_map(config)
    monkeypatch.setattr(bag_replay, 'PIECE_REPORTS', 37)
    monkeypatch.setattr(batch, 'PIECE_MESSAGES', 200)
    made = []
    result = replay_bag(bag, config, topics, method=method, keep_reports=True,
                        keep_rows=False, consumers=lambda: [Recorder(made)])
    assert result.method == method and result.rows == [] and len(made) == 1
    recorder = made[0]
    assert recorder.finished == 1 and result.consumers == [recorder]
    assert len(recorder.pieces) > 3
    same_columns(joined(recorder.pieces), timeline_columns(result.reports))
    assert result.updates == len(result.reports) == result.summary()['updates'] > 100


def test_a_fallback_gives_the_timeline_to_fresh_consumers(tmp_path, monkeypatch):
    """A stamp older than its stream's last, late in the bag: the batch replay gives up."""
    from grasp_state_monitor.bags.writer import write_messages
    from test_batch import random_config, random_messages

    rng = random.Random(2)                      # seed 2: 'order', stamps that go back
    config, scenarios = random_config(tmp_path / 'config.yaml', tmp_path / 'cache', rng,
                                      two_fingers=False)
    write_messages(tmp_path / 'bag', random_messages(rng, config, scenarios, 'order'))
    monkeypatch.setattr(batch, 'PIECE_MESSAGES', 64)
    monkeypatch.setattr(bag_replay, 'PIECE_REPORTS', 5)
    made = []
    result = replay_bag(tmp_path / 'bag', config, topic_map(config), keep_reports=True,
                        consumers=lambda: [Recorder(made)])
    assert result.method == 'messages' and 'stamp refused' in result.fallback
    first, second = made
    assert first.pieces and first.finished == 0          # fed before the refusal, dropped
    assert result.consumers == [second] and second.finished == 1
    same_columns(joined(second.pieces), timeline_columns(result.reports))


# -- the figure's bounded sample of the timeline ----------------------------------------------


def long_timeline(n, rng):
    """Rows of two fingers, a level and outcome flickering often."""
    rows = []
    for i in range(n):
        finger = 'a' if i % 3 else 'b'
        level = 'WARN' if rng.random() < 0.5 else 'OK'
        rows.append((float(i), finger, level, rng.choice(['STABLE_EQUILIBRIUM', 'NO_CONTACT']),
                     rng.random(), rng.random(), 0.1, 0.2, 1, 1, 0.5, 0.4, 0.1, math.nan,
                     math.nan, 'm', 0.0, 0.0, 0.0, 0.3, 0.1, math.nan, math.nan, math.nan,
                     math.nan, ''))
    return rows


def test_the_figures_sample_is_bounded_and_does_not_depend_on_the_cuts(monkeypatch):
    monkeypatch.setattr(report_module, 'MAX_POINTS', 300)
    monkeypatch.setattr(report_module, 'MAX_CHANGES', 500)
    rng = random.Random(3)
    rows = long_timeline(20_000, rng)
    whole = ReportTimeline(['a', 'b'])
    whole.feed(row_columns(rows))
    cut = ReportTimeline(['a', 'b'])
    start = 0
    while start < len(rows):
        stop = start + rng.choice([1, 7, 500, 4096])
        cut.feed(row_columns(rows[start:stop]))
        start = stop
    for name in ('a', 'b'):
        one, two = whole.fingers[name], cut.fingers[name]
        s1, s2 = one.series(), two.series()
        assert all(np.array_equal(s1[c], s2[c], equal_nan=True) for c in s1)
        assert 150 <= len(s1['stamp_s']) <= 301
        assert s1['stamp_s'][-1] == max(r[0] for r in rows if r[1] == name)
        assert one.levels.changes == two.levels.changes
        assert one.outcomes.changes == two.outcomes.changes
        assert len(one.levels.changes) <= 500 and one.levels.thinned
    assert whole.first_s == 0.0


def test_a_short_timeline_is_drawn_from_every_row():
    rows = long_timeline(300, random.Random(5))
    kept = ReportTimeline(['a', 'b'])
    kept.feed(row_columns(rows))
    assert len(kept.fingers['a'].series()['stamp_s']) == 200
    changes = kept.fingers['b'].levels.changes
    levels = [r[2] for r in rows if r[1] == 'b']
    assert len(changes) == 1 + sum(x != y for x, y in itertools.pairwise(levels))
    assert not kept.fingers['b'].levels.thinned


def test_the_replay_keeps_nothing_of_the_whole_bag_without_rows(slide):
    bag, config = slide
    result = replay_bag(bag, config, topic_map(config), keep_rows=False)
    assert result.rows == [] and result.reports is None
    assert result.summary()['updates'] == sum(
        sum(f.level_counts.values()) for f in result.fingers.values()) > 100
    assert Path(bag).is_dir()


def test_the_fleet_task_counts_the_reports_it_did_not_keep(slide, tmp_path):
    from grasp_state_monitor.replay.fleet import process_bag

    bag = slide[0]
    result = process_bag(str(bag), str(tmp_path / 'out'), str(bag.parent / 'config.yaml'),
                         {}, {}, report=False)
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    rows = (tmp_path / 'out' / 'timeline.csv').read_text().count('\n') - 1
    assert result['updates'] == summary['updates'] == rows > 100
