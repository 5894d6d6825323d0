"""Grasps in bags of several MuJoCo grasps: the ends MuJoCo made, the files, the fleet.

Each bag is a shift (:mod:`grasp_state_monitor.sim.shift`): MuJoCo runs of one finger back
to back, a release (the finger opened by a regrasp command once the grasp rests), ejections
at the tip and a contact lost by hyperextension among them, each end known from MuJoCo. The
replay must find every grasp and classify its end from the recorded signals.
"""

import csv
from dataclasses import replace
import itertools
import json
import math
from pathlib import Path

from grasp_state_monitor.bags import write_bag
from grasp_state_monitor.bags.writer import EPOCH_NS
from grasp_state_monitor.cli.replay import main as replay_main
from grasp_state_monitor.conventions import BAG_END, LOST_SEPARATED, LOST_TIP, RELEASED
from grasp_state_monitor.replay.bag_replay import load_config, replay_bag, topic_map
from grasp_state_monitor.replay.fleet import FLEET_COLUMNS
from grasp_state_monitor.sim import CATALOGUE
from grasp_state_monitor.sim.scenarios import circle_pose_for_two_contact
from grasp_state_monitor.sim.shift import record_shift, simulate_grasp
from grasp_state_monitor.sim.simulate import ClosingStart
from grasp_state_monitor.supervision.fields import row_columns
from grasp_state_monitor.supervision.grasps import GRASP_COLUMNS, GraspSegmenter, INPUT_COLUMNS
import numpy as np
import pytest
from test_replay import write_scenario_config

RATE_HZ = 200.0
EPOCH_S = EPOCH_NS * 1e-9
NOISE = {'clean': {}, 'noisy': {'noise_std': 0.002}}
WIDE = CATALOGUE['set1_opening_ejection'].model    # set 1, theta2 in [-pi/2, pi/2]
#: A wrap of a cylinder by the wide set-1 finger (the hold that the hand releases).
WIDE_HOLD = replace(CATALOGUE['set1_two_contact'], model=WIDE, start=ClosingStart(
    pose=circle_pose_for_two_contact(WIDE, 0.5, 0.3, math.radians(70.0))))
#: The shifts: (scenario, released by the hand) in order, and the config's scenario.
SHIFTS = {
    'set2': ([(CATALOGUE['set2_two_contact'], True), (CATALOGUE['set2_equilibrium'], True),
              (CATALOGUE['set2_closing_ejection'], False)], CATALOGUE['set2_closing_ejection']),
    'set1_wide': ([(WIDE_HOLD, True), (CATALOGUE['set1_opening_ejection'], False),
                   (CATALOGUE['set1_hyperextension'], False),
                   (CATALOGUE['set1_equilibrium'], False)], CATALOGUE['set1_opening_ejection']),
}
EXPECTED = {'set2': [RELEASED, RELEASED, LOST_TIP],
            'set1_wide': [RELEASED, LOST_TIP, LOST_SEPARATED, BAG_END]}


def record(name, variant, root):
    runs, config_scenario = SHIFTS[name]
    shift = [simulate_grasp(s, release=r, rate=RATE_HZ, seed=k, **NOISE[variant])
             for k, (s, r) in enumerate(runs)]
    samples, known = record_shift(shift, 0.6, seed=9, **NOISE[variant])
    bag = root / f'{name}_{variant}' / 'bag'
    write_bag(samples, bag)
    config = write_scenario_config(config_scenario, bag.parent / 'config.yaml',
                                   root / 'plane_cache')
    return bag, config, known


@pytest.fixture(scope='module')
def shifts(tmp_path_factory):
    root = tmp_path_factory.mktemp('shifts')
    out = {}
    for name in SHIFTS:
        for variant in NOISE:
            bag, config, known = record(name, variant, root)
            node = load_config(config)
            out[name, variant] = (bag, config, known, replay_bag(bag, node, topic_map(node)))
    return out


@pytest.mark.parametrize('variant', sorted(NOISE))
@pytest.mark.parametrize('name', sorted(SHIFTS))
def test_every_grasp_ends_as_mujoco_ended_it(shifts, name, variant):
    _bag, _config, known, result = shifts[name, variant]
    assert [k.end for k in known] == EXPECTED[name]
    assert result.error is None
    grasps = result.grasps
    print(f'\n{name} ({variant}):')
    for k, g in zip(known, grasps, strict=False):
        print(f'  MuJoCo {k.end:<15} at {k.end_s and k.end_s + EPOCH_S}  monitor {g.end:<15} '
              f'at {g.end_s:.3f} s ({g.predicted_outcome}, warned {g.warned})')
    assert [g.end for g in grasps] == EXPECTED[name]
    period = 1.0 / RATE_HZ
    for k, g in zip(known, grasps, strict=True):
        assert k.start_s + EPOCH_S <= g.start_s + 1e-9
        if k.end == BAG_END:
            continue
        truth = k.end_s + EPOCH_S
        if k.end == LOST_TIP:   # the last report on the pad, at most a few samples off
            assert g.end_s == pytest.approx(truth, abs=(2 if variant == 'clean' else 6)
                                            * period + 1e-3)
        else:                   # the first report without contact, a sample after the last
            assert truth < g.end_s <= truth + 2 * period + 1e-9


def test_losses_are_warned_and_holds_raise_no_alarm(shifts):
    for (name, variant), (_, _, _, result) in shifts.items():
        tally = result.fingers['finger'].grasp_tally
        lost = EXPECTED[name].count(LOST_TIP) + EXPECTED[name].count(LOST_SEPARATED)
        assert tally['grasps'] == len(EXPECTED[name])
        assert tally['warned_losses'] == lost and tally['missed_losses'] == 0, (name, variant)
        assert tally['false_alarms'] == 0, (name, variant)
        assert tally['min_lead_s'] > 0.0
        finger = result.fingers['finger']
        first = next(g for g in result.grasps if g.lost)
        assert (finger.contact_loss_s, finger.lead_time_s) == (first.end_s, first.lead_time_s)
        assert finger.contact_loss_kind == ('tip' if first.end == LOST_TIP else 'separated')
        assert finger.predicted_outcome == first.predicted_outcome


def test_any_cutting_of_a_replayed_timeline_gives_its_grasps(shifts):
    _, _, _, result = shifts['set1_wide', 'noisy']
    cols = {c: v for c, v in row_columns(result.rows).items() if c in INPUT_COLUMNS}
    n = len(result.rows)
    rng = np.random.default_rng(5)
    for pieces in (2, 7, 50, n):
        cuts = sorted({0, n, *rng.choice(np.arange(1, n), pieces - 1, replace=False).tolist()})
        seg = GraspSegmenter(['finger'], 0.25)
        for lo, hi in itertools.pairwise(cuts):
            seg.feed({c: v[lo:hi] for c, v in cols.items()})
        seg.finish(result.end_s)
        got = [g.row() for g in seg.grasps]
        assert [r[:-1] for r in got] == [g.row()[:-1] for g in result.grasps]
        assert [r[-1] for r in got] == pytest.approx([g.distal_only_s for g in result.grasps])


def test_message_by_message_replay_finds_the_same_grasps(shifts):
    bag, config, _, result = shifts['set2', 'noisy']
    node = load_config(config)
    messages = replay_bag(bag, node, topic_map(node), method='messages')
    assert messages.grasps == result.grasps


def summary_without_time(result):
    return {k: v for k, v in result.summary().items() if k != 'wall_time_s'}


@pytest.mark.parametrize('piece', [1, 7, 'whole'])
def test_the_grasps_do_not_depend_on_the_pieces_nor_on_the_method(
        shifts, tmp_path, monkeypatch, piece):
    """Batch pieces of 1, 7 and all messages, message by message, rows kept or not."""
    from grasp_state_monitor.replay import bag_replay, batch
    from grasp_state_monitor.replay.bag_replay import write_grasps

    bag, config, _, kept = shifts['set1_wide', 'noisy']      # every end, noisy
    size = 1 << 30 if piece == 'whole' else piece
    monkeypatch.setattr(batch, 'PIECE_MESSAGES', size)
    monkeypatch.setattr(bag_replay, 'PIECE_REPORTS', size)
    node = load_config(config)
    runs = {method: replay_bag(bag, node, topic_map(node), method=method, keep_rows=False)
            for method in ('batch', 'messages')}
    assert [r.method for r in runs.values()] == ['batch', 'messages']
    assert kept.rows and kept.grasps and [g.end for g in kept.grasps] == EXPECTED['set1_wide']
    expected = summary_without_time(kept)
    write_grasps(kept.grasps, tmp_path / 'kept.csv')
    for method, result in runs.items():
        assert result.rows == [] and result.grasps == kept.grasps, method
        assert summary_without_time(result) == expected, method
        write_grasps(result.grasps, tmp_path / f'{method}.csv')
        assert (tmp_path / f'{method}.csv').read_bytes() == (
            tmp_path / 'kept.csv').read_bytes(), method


def cli(*args):
    return replay_main([str(a) for a in args] + ['--no-progress'])


def test_the_files_say_the_grasps(shifts, tmp_path, capsys):
    bag, config, _, _result = shifts['set1_wide', 'clean']
    assert cli(bag, '--config', config, '--out', tmp_path) == 0
    line = capsys.readouterr().out
    assert ('4 grasps: 1 lost at the tip, 1 lost by separation, 2 warned, leads 0.04-0.27 s; '
            '0 false alarms') in line
    summary = json.loads((tmp_path / 'bag' / 'summary.json').read_text())
    with (tmp_path / 'bag' / 'grasps.csv').open(newline='') as fh:
        table = list(csv.DictReader(fh))
    assert tuple(table[0]) == GRASP_COLUMNS
    assert [r['end'] for r in table] == [g['end'] for g in summary['grasps']] == \
        EXPECTED['set1_wide']
    for row, g in zip(table, summary['grasps'], strict=True):
        assert float(row['end_s']) == g['end_s'] and row['warned'] == str(int(g['warned']))
        assert row['lead_time_s'] == ('' if g['lead_time_s'] is None else repr(g['lead_time_s']))
    assert summary['fingers']['finger']['grasps_text'] in line
    with (tmp_path / 'fleet.csv').open(newline='') as fh:
        (fleet,) = list(csv.DictReader(fh))
    assert tuple(fleet) == FLEET_COLUMNS
    assert (fleet['grasps'], fleet['losses_tip'], fleet['losses_separated'],
            fleet['warned_losses'], fleet['missed_losses'], fleet['false_alarms']) == (
                '4', '1', '1', '2', '0', '0')
    leads = sorted(g['lead_time_s'] for g in summary['grasps'] if g['lead_time_s'] is not None)
    assert float(fleet['min_lead_s']) == leads[0]
    assert float(fleet['median_lead_s']) == pytest.approx(np.median(leads))
    assert (tmp_path / 'bag' / 'report.png').is_file() and (tmp_path / 'fleet.png').is_file()


def test_of_several_bags_only_the_flagged_get_a_report_unless_all_are_asked(shifts, tmp_path,
                                                                            capsys):
    lossy = shifts['set2', 'clean'][0]
    node = shifts['set2', 'clean'][1]
    quiet = tmp_path / 'quiet' / 'bag'
    runs = [simulate_grasp(CATALOGUE['set2_two_contact'], release=True, rate=RATE_HZ)]
    write_bag(record_shift(runs)[0], quiet)
    assert cli(lossy, quiet, '--config', node, '--out', tmp_path / 'flagged') == 0
    last = capsys.readouterr().out.splitlines()[-1]    # the fleet's line, after the bags'
    assert last.startswith('2 bags, 4 grasps: 1 lost at the tip, 1 warned, leads ')
    assert last.endswith('; 0 false alarms')
    outs = {p.parent.name: p for p in (tmp_path / 'flagged').glob('*/summary.json')}
    assert len(outs) == 2
    drawn = {name for name in outs if (outs[name].parent / 'report.png').is_file()}
    assert drawn == {next(n for n in outs if 'quiet' not in n)}
    assert cli(lossy, quiet, '--config', node, '--out', tmp_path / 'all', '--report',
               'all') == 0
    assert len(list((tmp_path / 'all').glob('*/report.png'))) == 2
    assert cli(quiet, '--config', node, '--out', tmp_path / 'one') == 0
    assert (tmp_path / 'one' / 'bag' / 'report.png').is_file()      # the bag asked about
    assert cli(quiet, '--config', node, '--out', tmp_path / 'none', '--no-report') == 0
    assert not list(Path(tmp_path / 'none').rglob('*.png'))
