"""Offline replay of bags (grasp-state-replay) on the MuJoCo scenario catalogue.

Every catalogue scenario is simulated, written as a rosbag2 bag in tmp_path and replayed
through the supervisor; the predicted outcome is compared with what MuJoCo did. The
command-line tool is run in-process on real bags: timelines, summaries, figures, damaged bags,
unknown topics and types, several formats and parallel jobs.
"""

import csv
import fcntl
import json
import math
import os
from pathlib import Path
import pty
import re
import shutil
import sqlite3
import struct
import subprocess
import sys
import termios

from grasp_state_monitor.bags import write_bag
from grasp_state_monitor.bags.writer import EPOCH_NS
from grasp_state_monitor.cli.replay import main as replay_main
from grasp_state_monitor.core.march.prediction import forces_and_prediction
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.replay.bag_replay import (
    bag_output_names,
    load_config,
    read_timeline,
    replay_bag,
    ReplayError,
    TIMELINE_COLUMNS,
    topic_map,
)
from grasp_state_monitor.sim import CATALOGUE, simulate
from grasp_state_monitor.supervision.supervisor import ContactRecord, JointStateRecord, Supervisor
import pytest
import yaml

#: Agreement of the final predicted outcome with MuJoCo's ground truth on the 22 catalogue
#: scenarios sampled at 200 Hz, measured when this test was written: 22 of 22 agree. The
#: test fails if the rate drops below it; disagreements (MuJoCo dynamics vs the paper's
#: quasi-static analysis near a frontier) are printed, not tuned away.
AGREEMENT_RATE = 22 / 22
#: Same with Gaussian noise of 0.002 rad on the joint angles and 0.002 l1 on the contact
#: locations, and 5 % of the joint and contact messages dropped (seed 1): 22 of 22 agree.
NOISY_AGREEMENT_RATE = 22 / 22

RATE_HZ = 200.0
NOISE = {'clean': {}, 'noisy': {'noise_std': 0.002, 'dropout': 0.05, 'seed': 1}}
LOSSES = ('EJECTION_CLOSING', 'EJECTION_OPENING', 'DISTAL_CONTACT_LOST')
_CACHE = {}


def scenario_parameters(scenario, cache_dir, **params):
    """Return the node's parameter-file mapping for a catalogue scenario's finger."""
    ros = {
        'fingers': ['finger'],
        'finger': {'model': scenario.model, 'contact': dict(scenario.contact),
                   'joints': {'actuator': 'finger_actuator'}},
        'plane': {'k2_steps': 80, 'theta2_steps': 80, 'cache_dir': str(cache_dir)},
        'image_rate': 0.0,
    }
    ros.update(params)
    return {'grasp_state_monitor': {'ros__parameters': ros}}


def write_scenario_config(scenario, path, cache_dir, **params):
    """Write the node's parameter file of a scenario; return its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(scenario_parameters(scenario, cache_dir, **params)),
                    encoding='utf-8')
    return path


def catalogue(tmp_path_factory, variant='clean'):
    """Simulate, record and replay every catalogue scenario once per test session.

    Returns:
        name -> {'scenario', 'run', 'bag', 'config', 'result'}: the MuJoCo run, its rosbag2
        bag (sqlite3), the node's parameter file and the offline replay result.
    """
    root = tmp_path_factory.getbasetemp() / f'catalogue_{variant}'
    key = str(root)
    if key not in _CACHE:
        cache = tmp_path_factory.getbasetemp() / 'plane_cache'
        out = {}
        for name, scenario in CATALOGUE.items():
            run = simulate(scenario, rate=RATE_HZ, **NOISE[variant])
            bag = root / name / 'bag'
            write_bag(run.samples, bag)
            config = write_scenario_config(scenario, root / name / 'config.yaml', cache)
            node_config = load_config(config)
            result = replay_bag(bag, node_config, topic_map(node_config),
                                config_path=str(config))
            out[name] = {'scenario': scenario, 'run': run, 'bag': bag, 'config': config,
                         'result': result}
        _CACHE[key] = out
    return _CACHE[key]


@pytest.fixture(scope='module')
def scenarios(tmp_path_factory):
    return catalogue(tmp_path_factory)


def cli(*args):
    """Run grasp-state-replay in-process without progress bar; return its exit status."""
    return replay_main([str(a) for a in args] + ['--no-progress'])


def rows_equal(a, b):
    """Compare timeline rows (tuples or CSV dicts) with NaN equal to NaN."""
    def norm(row):
        values = row.values() if isinstance(row, dict) else row
        out = []
        for v in values:
            if isinstance(v, bool):
                v = int(v)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                v = float(v)
                out.append('nan' if math.isnan(v) else v)
            else:
                out.append(v)
        return out
    return [norm(r) for r in a] == [norm(r) for r in b]


# -- agreement with MuJoCo ----------------------------------------------------------------


@pytest.mark.parametrize('variant, floor', [('clean', AGREEMENT_RATE),
                                            ('noisy', NOISY_AGREEMENT_RATE)])
def test_predicted_outcome_agrees_with_mujoco_ground_truth(tmp_path_factory, variant, floor):
    runs = catalogue(tmp_path_factory, variant)
    lines, disagree = [], []
    for name, item in runs.items():
        truth = item['run'].truth.outcome
        summary = item['result'].fingers['finger']
        ok = summary.predicted_outcome == truth
        lines.append(f'  {name:<36} truth {truth:<20} predicted '
                     f'{summary.predicted_outcome!s:<20} (first: '
                     f'{summary.initial_predicted_outcome}) {"ok" if ok else "DIFFERENT"}')
        if not ok:
            disagree.append(f'{name}: MuJoCo {truth}, predicted {summary.predicted_outcome}')
        assert item['result'].error is None
    rate = 1.0 - len(disagree) / len(runs)
    print(f'\n{variant} catalogue ({len(runs)} scenarios at {RATE_HZ:g} Hz):')
    print('\n'.join(lines))
    print(f'agreement rate {rate:.3f} ({len(runs) - len(disagree)}/{len(runs)}); '
          f'disagreements: {disagree or "none"}')
    assert rate >= floor - 1e-12, f'agreement dropped to {rate:.3f}: {disagree}'


def test_catalogue_covers_every_outcome_class(scenarios):
    truths = {item['run'].truth.outcome for item in scenarios.values()}
    assert truths >= {'STABLE_TWO_CONTACT', 'STABLE_EQUILIBRIUM', 'STABLE_JOINT_LIMIT',
                      'STABLE_FRICTION', 'EJECTION_CLOSING', 'EJECTION_OPENING',
                      'DISTAL_CONTACT_LOST'}
    assert {'set1_proximal_loss', 'soft_gripper_proximal_loss',
            'example_proximal_loss'} <= set(scenarios)


def test_a_rest_on_a_joint_limit_or_by_friction_reports_mujocos_contact_force(scenarios):
    """The rest's balance: the distal joint's limit leaves f2 = tau1 / J21, friction f1 = 0."""
    rests = {n: i for n, i in scenarios.items()
             if i['run'].truth.outcome in ('STABLE_JOINT_LIMIT', 'STABLE_FRICTION')
             and i['result'].fingers['finger'].predicted_outcome == i['run'].truth.outcome}
    assert sum('joint_limit' in n for n in rests) >= 3 and sum(
        'friction' in n for n in rests) >= 2
    for name, item in rests.items():
        s = item['run'].samples
        force = float(s.f2[-1]) * s.length_scale / s.torque_scale   # N of the config's units
        last = dict(zip(TIMELINE_COLUMNS, item['result'].rows[-1], strict=True))
        assert last['outcome'] == item['run'].truth.outcome and last['f1_N'] == 0.0, name
        assert last['f2_N'] == pytest.approx(force, rel=0.01), name
        if item['run'].truth.outcome == 'STABLE_JOINT_LIMIT':
            free = forces_and_prediction(Finger.from_mapping(item['scenario'].model),
                                         ContactShape.point(), None, float(s.k2[-1]),
                                         float(s.theta1[-1]), float(s.theta2[-1]),
                                         float(s.effort[-1]))[1]
            assert abs(free / force - 1.0) > 0.15, name    # the free finger's balance is off


# -- warnings before the loss (from summary.json) -------------------------------------------


def test_every_loss_is_warned_before_the_object_is_lost(scenarios, tmp_path):
    lost = {n: i for n, i in scenarios.items() if i['run'].truth.outcome in LOSSES}
    assert len(lost) >= 5
    print('\nlead times (contact loss observed in the bag - first loss warning):')
    for name, item in lost.items():
        assert cli(item['bag'], '--config', item['config'], '--out', tmp_path / name,
                   '--no-report') == 0
        summary = json.loads((tmp_path / name / 'bag' / 'summary.json').read_text())
        finger = summary['fingers']['finger']
        truth = item['run'].truth
        lead = finger['lead_time_s']
        print(f'  {name:<32} {truth.outcome:<20} warned at {finger["first_warning_s"]:.3f} s '
              f'({finger["first_warning_outcome"]}), lost at {finger["contact_loss_s"]:.3f} s '
              f'({finger["contact_loss_kind"]}): lead {lead:.3f} s')
        assert summary['error'] is None
        assert finger['predicted_outcome'] == truth.outcome
        assert finger['first_warning_outcome'] in LOSSES
        assert lead is not None and lead > 0.0
        assert lead == pytest.approx(finger['contact_loss_s'] - finger['first_warning_s'])
        # The loss seen in the bag data is MuJoCo's, to the sample period and the hold.
        assert finger['contact_loss_s'] == pytest.approx(
            truth.time_lost + EPOCH_NS * 1e-9, abs=2.0 / RATE_HZ + 0.001)
        assert finger['contact_loss_kind'] == ('separated' if truth.termination == 'separated'
                                               else 'tip')


def test_stable_grasps_raise_no_loss_warning_and_lose_no_contact(scenarios):
    for name, item in scenarios.items():
        if item['run'].truth.outcome in LOSSES:
            continue
        summary = item['result'].fingers['finger']
        assert summary.contact_loss_s is None, name
        assert summary.first_warning_s is None, (name, summary.first_warning_message)
        assert summary.lead_time_s is None


# -- timeline and summary -----------------------------------------------------------------


def drive_supervisor_from_arrays(config_path, samples):
    """Feed a fresh supervisor from the simulation arrays, in the bag's message order."""
    config = load_config(config_path)
    sup = Supervisor(config.monitor)
    rows = []

    def note(update):
        for name, r in update.reports.items():
            rows.append((r.now_s, name, r.level.name, r.outcome, r.k2_over_l2, r.theta2,
                         r.f1, r.f2, int(r.proximal_contact), int(r.distal_contact),
                         r.final_k2_over_l2, r.final_theta2, r.time_to_event,
                         r.recommended_actuator_torque, r.recommended_spring_stiffness,
                         r.message, r.proximal_contact_age, r.distal_contact_age,
                         r.loss_probability, r.theta1, r.actuator_effort, r.theta1_sigma,
                         r.theta2_sigma, r.k2_sigma, r.observer_residual, r.estimate_mode))

    s = samples
    nan = math.nan
    for i in range(len(s)):
        t = (EPOCH_NS + round(float(s.t[i]) * 1e9)) * 1e-9
        if s.joint_valid[i]:
            note(sup.on_joint_state(JointStateRecord(
                ['finger_joint_1', 'finger_joint_2', 'finger_actuator'],
                [s.theta1[i], s.theta2[i], s.actuator_position[i]],
                [s.omega1[i], s.omega2[i], s.actuator_velocity[i]],
                [nan, nan, s.effort[i]], t), t))
        for which, valid, x in (('proximal', s.proximal_valid, s.k1),
                                ('distal', s.distal_valid, s.k2)):
            if valid[i]:
                note(sup.on_contact('finger', which, ContactRecord(
                    t, float(x[i]), f'finger_{which}_link'), t))
    return rows


@pytest.mark.parametrize('name', ['set1_proximal_loss', 'example_friction'])
def test_timeline_is_the_supervisor_fed_with_the_recorded_messages(scenarios, tmp_path, name):
    item = scenarios[name]
    assert cli(item['bag'], '--config', item['config'], '--out', tmp_path, '--no-report') == 0
    path = tmp_path / 'bag' / 'timeline.csv'
    assert path.read_text().splitlines()[0] == ','.join(TIMELINE_COLUMNS)
    rows = read_timeline(path)
    expected = drive_supervisor_from_arrays(item['config'], item['run'].samples)
    assert len(rows) == len(expected) > 50
    assert rows_equal(rows, expected)
    summary = json.loads((tmp_path / 'bag' / 'summary.json').read_text())
    assert summary['updates'] == len(rows)
    assert summary['messages'] == sum(int(v) for v in (
        len(item['run'].samples), item['run'].samples.joint_valid.sum(),
        item['run'].samples.proximal_valid.sum(), item['run'].samples.distal_valid.sum()))


def test_summary_follows_from_the_timeline_and_the_bag(scenarios, tmp_path):
    item = scenarios['set2_closing_ejection']
    assert cli(item['bag'], '--config', item['config'], '--out', tmp_path, '--no-report') == 0
    rows = read_timeline(tmp_path / 'bag' / 'timeline.csv')
    finger = json.loads((tmp_path / 'bag' / 'summary.json').read_text())['fingers']['finger']
    # Events: every change of (level, outcome), in order.
    changes, last = [], None
    for r in rows:
        if (r['level'], r['outcome']) != last:
            last = (r['level'], r['outcome'])
            changes.append({'stamp_s': r['stamp_s'], 'level': r['level'],
                            'outcome': r['outcome'], 'message': r['message']})
    assert finger['events'] == changes and finger['event_count'] == len(changes)
    # First warning: the first WARN/ERROR row predicting a loss.
    first = next(r for r in rows if r['level'] in ('WARN', 'ERROR')
                 and r['outcome'] in LOSSES)
    assert finger['first_warning_s'] == first['stamp_s']
    assert finger['first_warning_outcome'] == first['outcome'] == 'EJECTION_CLOSING'
    # Observed loss: the end of the lost grasp, its last report with the distal contact (at
    # the fingertip within 1 % of l2), just before the first sample off the phalanx (the
    # object past the tip: the simulated sensor reads no contact).
    s = item['run'].samples
    l2 = item['scenario'].model['l2']
    last = [r for r in rows if r['distal_contact']][-1]
    assert last['k2_over_l2'] >= 0.99
    assert finger['contact_loss_s'] == last['stamp_s'] and finger['contact_loss_kind'] == 'tip'
    tip = next(i for i in range(len(s)) if s.distal_valid[i] and math.isnan(s.k2[i])
               and s.t[i] + 1.0 > finger['contact_loss_s'])
    assert s.k2[tip - 1] >= 0.99 * l2
    assert s.t[tip] + 1.0 - finger['contact_loss_s'] == pytest.approx(1.0 / RATE_HZ)
    # Final prediction: the last outcome predicted before the loss.
    before = [r for r in rows if r['stamp_s'] <= finger['contact_loss_s']
              and r['outcome'] in {o.value for o in Outcome}]
    assert finger['predicted_outcome'] == before[-1]['outcome']
    assert finger['level_counts'] == {lv: sum(r['level'] == lv for r in rows)
                                      for lv in {r['level'] for r in rows}}


def test_report_png_is_drawn(scenarios, tmp_path):
    item = scenarios['set1_opening_ejection']
    assert cli(item['bag'], '--config', item['config'], '--out', tmp_path) == 0
    png = (tmp_path / 'bag' / 'report.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n'
    width, height = int.from_bytes(png[16:20], 'big'), int.from_bytes(png[20:24], 'big')
    assert (width, height) == (1280, 576)
    assert 20_000 < len(png) < 400_000


# -- formats, names, parallel jobs --------------------------------------------------------


def test_formats_and_parallel_jobs_give_the_same_results(scenarios, tmp_path):
    from test_bag_reader import write_ros1_bag

    item = scenarios['set2_line_closing_ejection']
    bags = tmp_path / 'bags'
    write_bag(item['run'].samples, bags / 'sqlite3')
    write_bag(item['run'].samples, bags / 'mcap', storage='mcap')
    write_ros1_bag(item['run'].samples, bags / 'run.bag')
    inputs = [bags / 'sqlite3', bags / 'mcap', bags / 'run.bag']
    assert bag_output_names(inputs) == ['sqlite3', 'mcap', 'run']
    assert cli(*inputs, '--config', item['config'], '--out', tmp_path / 'par', '--jobs', '3',
               '--no-report') == 0
    assert cli(inputs[0], '--config', item['config'], '--out', tmp_path / 'seq',
               '--no-report') == 0
    reference = (tmp_path / 'seq' / 'sqlite3' / 'timeline.csv').read_text()
    assert reference == item_timeline_text(item, tmp_path)
    for name in ('sqlite3', 'mcap', 'run'):
        assert (tmp_path / 'par' / name / 'timeline.csv').read_text() == reference
        summary = json.loads((tmp_path / 'par' / name / 'summary.json').read_text())
        assert summary['fingers']['finger']['predicted_outcome'] == 'EJECTION_CLOSING'


def item_timeline_text(item, tmp_path):
    """Return the timeline CSV of the cached offline replay of a catalogue item."""
    from grasp_state_monitor.replay.bag_replay import write_timeline

    return write_timeline(item['result'].rows, tmp_path / 'cached.csv').read_text()


def test_bag_without_the_definition_of_a_standard_type_is_still_replayed(scenarios,
                                                                         tmp_path):
    # rosbags falls back on the Jazzy typestore for the three input types.
    item = scenarios['set2_two_contact']
    bag = tmp_path / 'bag'
    shutil.copytree(item['bag'], bag)
    with sqlite3.connect(next(bag.glob('*.db3'))) as conn:
        conn.execute('DELETE FROM message_definitions '
                     "WHERE topic_type = 'geometry_msgs/msg/PointStamped'")
        conn.execute("UPDATE topics SET type_description_hash = '' "
                     "WHERE type = 'geometry_msgs/msg/PointStamped'")
    config = load_config(item['config'])
    result = replay_bag(bag, config, topic_map(config))
    assert result.error is None
    assert rows_equal(result.rows, item['result'].rows)


def test_output_names_stay_unique():
    assert bag_output_names(['a/set1/bag', 'a/set2/bag', 'x.bag']) == [
        'set1_bag', 'set2_bag', 'x']
    assert bag_output_names(['r/bag', 'r/bag']) == ['bag', 'bag_1']
    # A repeat does not take the name of another bag called bag_1.
    assert bag_output_names(['r/bag', 'r/bag', 'c/bag_1']) == ['bag', 'bag_2', 'bag_1']


def test_a_repeated_bag_keeps_every_bag_its_own_row_and_directory(
        scenarios, tmp_path, capsys):
    """The same bag twice next to another bag called bag_1: three rows, three outcomes."""
    eject = scenarios['set2_closing_ejection']
    other = tmp_path / 'collide' / 'bag_1'
    other.parent.mkdir()
    shutil.copytree(scenarios['set2_two_contact']['bag'], other)
    out = tmp_path / 'out'
    assert cli(eject['bag'], eject['bag'], other, '--config', eject['config'], '--out', out,
               '--no-report') == 0
    captured = capsys.readouterr()
    assert f"{eject['bag']} repeat a bag given before" in captured.err
    with open(out / 'fleet.csv', newline='', encoding='utf-8') as fh:
        rows = list(csv.DictReader(fh))
    assert [r['bag'] for r in rows] == [str(eject['bag']), str(eject['bag']), str(other)]
    assert rows[0]['predicted_outcome'] == rows[1]['predicted_outcome'] == 'EJECTION_CLOSING'
    assert rows[2]['predicted_outcome'] == 'STABLE_TWO_CONTACT'
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ['bag', 'bag_1', 'bag_2']


def test_an_out_that_is_a_file_is_refused_before_any_bag(scenarios, tmp_path, capsys):
    item = scenarios['set2_closing_ejection']
    (tmp_path / 'f').write_text('x')
    assert cli(item['bag'], '--config', item['config'], '--out', tmp_path / 'f') == 2
    captured = capsys.readouterr()
    assert f"--out: {tmp_path / 'f'}: it exists and is not a directory" in captured.err
    assert captured.out == ''


def test_an_out_below_a_file_is_refused_before_any_bag(scenarios, tmp_path, capsys):
    item = scenarios['set2_closing_ejection']
    (tmp_path / 'f').write_text('x')
    out = tmp_path / 'f' / 'out'
    assert cli(item['bag'], '--config', item['config'], '--out', out) == 2
    assert f'--out: cannot create {out}: Not a directory' in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['f']


# -- damaged bags, unknown topics and types -----------------------------------------------


def damage(src, dst, how, fraction=0.5):
    """Copy a bag and truncate or overwrite its storage file at ``fraction`` of its size."""
    shutil.copytree(src, dst)
    file = next(p for p in Path(dst).iterdir() if p.suffix in ('.db3', '.mcap'))
    size = file.stat().st_size
    with open(file, 'r+b') as fh:
        if how == 'truncate':
            fh.truncate(int(size * fraction))
        else:
            fh.seek(int(size * fraction))
            fh.write(b'\xff' * 256)
    return Path(dst)


def test_damaged_bags_keep_the_results_of_their_readable_part(scenarios, tmp_path):
    long_run = simulate(CATALOGUE['set1_equilibrium'], rate=1000.0)
    config = scenarios['set1_equilibrium']['config']
    src = tmp_path / 'src'
    write_bag(long_run.samples, src / 'sqlite3' / 'bag')
    write_bag(long_run.samples, src / 'mcap' / 'bag', storage='mcap')
    from test_bag_reader import write_custom_type_bag

    custom = write_custom_type_bag(long_run.samples, src / 'custom' / 'bag')
    bad = {
        'truncated_sqlite3': damage(src / 'sqlite3' / 'bag', tmp_path / 'truncated_sqlite3',
                                    'truncate', 0.6),
        'corrupt_sqlite3': damage(src / 'sqlite3' / 'bag', tmp_path / 'corrupt_sqlite3',
                                  'corrupt', 0.6),
        'truncated_mcap': damage(src / 'mcap' / 'bag', tmp_path / 'truncated_mcap',
                                 'truncate'),
        'corrupt_mcap': damage(src / 'mcap' / 'bag', tmp_path / 'corrupt_mcap', 'corrupt'),
        'custom_type': custom,
    }
    good = src / 'sqlite3' / 'bag'
    out = tmp_path / 'out'
    status = cli(good, *bad.values(), '--config', config, '--out', out, '--jobs', '2')
    assert status == 1
    names = bag_output_names([good, *bad.values()])
    intact = read_timeline(out / names[0] / 'timeline.csv')
    assert json.loads((out / names[0] / 'summary.json').read_text())['error'] is None
    assert len(intact) > 500
    problems = {'truncated_sqlite3': 'missing: the file is cut short',
                'corrupt_sqlite3': '(the page cannot be read)',
                'truncated_mcap': '(the file is cut short in it)',
                'corrupt_mcap': '(the records cannot be read); the chunk around it',
                'custom_type': 'topic /finger/contact/distal has type '
                               'acme_msgs/msg/TactileContact, expected '
                               'geometry_msgs/msg/PointStamped'}
    print('\ndamaged bags:')
    for (kind, bag), name in zip(bad.items(), names[1:], strict=True):
        summary = json.loads((out / name / 'summary.json').read_text())
        rows = read_timeline(out / name / 'timeline.csv')
        print(f'  {kind}: {len(rows)} of {len(intact)} rows kept; error: {summary["error"]}')
        assert summary['error'].startswith(f'{bag}: ')
        assert problems[kind] in summary['error']
        assert summary['updates'] == len(rows)
        assert (out / name / 'report.png').stat().st_size > 10_000
        if kind in ('corrupt_sqlite3', 'corrupt_mcap'):
            # The rows after the damaged page or records are recovered too: the timeline
            # matches the intact one up to the damage (at 50-60 % of the file) and goes on
            # to its end.
            assert rows_equal(rows[:len(intact) // 2], intact[:len(intact) // 2])
            assert len(rows) > 0.95 * len(intact)
            assert rows[-1]['stamp_s'] == pytest.approx(intact[-1]['stamp_s'], abs=0.01)
            assert 'messages were read before the damage and' in summary['error']
            continue
        assert rows_equal(rows, intact[:len(rows)])
        if kind == 'custom_type':
            assert rows == []                  # refused before the first message
        else:
            assert 0.2 * len(intact) < len(rows) < len(intact)
            assert re.search(r'is damaged at bytes \d+ to \d+ .*: \d+ messages were read '
                             r'before the damage', summary['error'])


def test_unknown_topic_from_topics_file_names_the_bag_and_keeps_going(
        scenarios, tmp_path, capsys):
    a, b = scenarios['set1_equilibrium'], scenarios['set1_joint_limit']
    both = tmp_path / 'both'
    shutil.copytree(a['bag'], both / 'a')
    shutil.copytree(b['bag'], both / 'b')
    topics = tmp_path / 'topics.yaml'
    topics.write_text('fingers:\n  finger: {distal: /tactile/distal}\n')
    status = cli(both / 'a', both / 'b', '--config', a['config'], '--topics-from', topics,
                 '--out', tmp_path / 'out', '--no-report')
    assert status == 1
    err = capsys.readouterr().err
    for name in ('a', 'b'):
        summary = json.loads((tmp_path / 'out' / name / 'summary.json').read_text())
        assert summary['error'].startswith(f'{both / name}: no topic /tactile/distal')
        assert '/finger/contact/distal' in summary['error']      # what the bag has
        assert summary['error'] in err
        assert read_timeline(tmp_path / 'out' / name / 'timeline.csv') == []


def test_bad_configuration_or_topic_file_is_a_usage_error(scenarios, tmp_path, capsys):
    item = scenarios['set1_equilibrium']
    bad = tmp_path / 'bad.yaml'
    bad.write_text(item['config'].read_text().replace('l2: 0.6666666666666666', 'l2: -1.0'))
    assert cli(item['bag'], '--config', bad, '--out', tmp_path) == 2
    assert f'{bad}: finger.model.l2: must be > 0' in capsys.readouterr().err
    topics = tmp_path / 'topics.yaml'
    topics.write_text('jointstates: /x\n')
    assert cli(item['bag'], '--config', item['config'], '--topics-from', topics) == 2
    assert "unknown key 'jointstates'" in capsys.readouterr().err
    with pytest.raises(ReplayError, match='cannot read the parameter file'):
        load_config(tmp_path / 'missing.yaml')


def test_parameter_overrides_reach_the_supervisor(scenarios, tmp_path):
    item = scenarios['set1_equilibrium']
    default = [r[2] for r in item['result'].rows if r[15].startswith('object slides')]
    assert default and set(default) == {'WARN'}
    assert cli(item['bag'], '--config', item['config'], '--out', tmp_path, '--no-report',
               '-p', 'rest_travel=3.0', '-p', 'recommendation_period=1e-3') == 0
    rows = read_timeline(tmp_path / 'bag' / 'timeline.csv')
    # A slide shorter than 3 rad of theta1 now counts as at rest: OK, not WARN.
    assert not any(r['message'].startswith('object slides') for r in rows)
    assert len(rows) == len(item['result'].rows)
    assert {r['level'] for r in rows if r['outcome'] == 'STABLE_EQUILIBRIUM'} == {'OK'}


def test_a_damaged_time_cell_loses_its_message_only_and_not_the_other_bags(
        scenarios, tmp_path, capsys):
    import shutil
    import sqlite3

    item = scenarios['set1_equilibrium']
    bad, good = tmp_path / 'bad', tmp_path / 'good'
    shutil.copytree(item['bag'], bad)
    shutil.copytree(item['bag'], good)
    with sqlite3.connect(next(bad.glob('*.db3'))) as conn:
        conn.execute("UPDATE messages SET timestamp = CAST('' AS BLOB) WHERE id = 100")
    result = replay_bag(bad, load_config(item['config']), topic_map(load_config(item['config'])))
    assert result.messages == item['result'].messages - 1
    assert 'its bag time is not an integer' in result.error
    assert cli(bad, good, '--config', item['config'], '--out', tmp_path / 'out',
               '--no-report') == 1
    err = capsys.readouterr().err
    assert f'{bad}: 1 message(s) cannot be read' in err and 'Traceback' not in err
    for name in ('bad', 'good'):
        assert (tmp_path / 'out' / name / 'summary.json').is_file()


def test_a_parameter_value_that_is_not_yaml_is_a_named_error(scenarios, tmp_path, capsys):
    item = scenarios['set1_equilibrium']
    assert cli(item['bag'], '--config', item['config'], '--out', tmp_path,
               '-p', 'finger.model.l1=[1') == 2
    err = capsys.readouterr().err
    assert "-p 'finger.model.l1=[1': the value is not YAML" in err and 'Traceback' not in err


def test_a_rule_that_a_p_override_breaks_is_named_as_the_override(scenarios, tmp_path, capsys):
    item = scenarios['set1_equilibrium']
    config = str(item['config'])
    for override, rule in (('finger.model.l1=-1', 'finger.model.l1: must be > 0 (got -1)'),
                           ('finger.model.lx=1', 'finger.model.lx: unknown parameter')):
        assert cli(item['bag'], '--config', config, '--out', tmp_path, '-p', override) == 2
        err = capsys.readouterr().err
        assert f'error: -p {rule}' in err and config not in err, err
    # A value from the file is still named with the file.
    bad = tmp_path / 'bad.yaml'
    bad.write_text(Path(config).read_text().replace('l1: ', 'l1: -', 1))
    assert cli(item['bag'], '--config', bad, '--out', tmp_path) == 2
    assert f'error: {bad}: finger.model.l1: must be > 0' in capsys.readouterr().err


def test_a_yaml_alias_that_refers_to_itself_is_a_named_error(tmp_path):
    from grasp_state_monitor.supervision.parameters import config_from_files, ParameterError
    looped = tmp_path / 'looped.yaml'
    looped.write_text('grasp_state_monitor: &r {ros__parameters: {finger: *r}}\n')
    with pytest.raises(ParameterError, match='nested too deeply'):
        config_from_files([str(looped)])


def test_sensor_noise_beyond_a_metre_or_pi_is_refused():
    # a noise of 1e308 m overflowed the loss map's kernel (int of an infinite width)
    from grasp_state_monitor.supervision.parameters import config_from_files, ParameterError
    for name, value in (('finger.noise.contact', 1e308), ('finger.noise.joint', 4.0)):
        with pytest.raises(ParameterError, match=f'{name}: must be <='):
            config_from_files(['config/set2.yaml'], {name: value})


# -- foreign bags: other topics, other joints, other units --------------------------------


FOREIGN = {'/joint_states': '/hand/joint_states', '/finger/contact/proximal': '/tactile/prox',
           '/finger/contact/distal': '/tactile/dist'}


def write_foreign_bag(run, path, scale=1.0):
    """Write a run's messages on other topics, contact locations multiplied by ``scale``."""
    from grasp_state_monitor.bags.writer import samples_to_messages, write_messages

    def messages():
        for topic, msgtype, t_ns, msg in samples_to_messages(run.samples):
            if msgtype == 'geometry_msgs/msg/PointStamped':
                msg.point.x *= scale
            yield FOREIGN.get(topic, topic), msgtype, t_ns, msg

    write_messages(path, messages())
    return path


def foreign_topics(tmp_path):
    path = tmp_path / 'topics.yaml'
    path.write_text(yaml.safe_dump({'joint_states': '/hand/joint_states', 'fingers': {
        'finger': {'proximal': '/tactile/prox', 'distal': '/tactile/dist'}}}))
    return path


def test_messages_name_the_topics_of_the_bag(scenarios, tmp_path):
    item = scenarios['set2_closing_ejection']
    bag = write_foreign_bag(item['run'], tmp_path / 'bag')
    assert cli(bag, '--config', item['config'], '--topics-from', foreign_topics(tmp_path),
               '--out', tmp_path / 'out', '--no-report') == 0
    messages = {r['message'] for r in read_timeline(tmp_path / 'out' / 'bag' / 'timeline.csv')}
    waiting = [m for m in messages if m.startswith('no input yet: no contact message')]
    assert waiting and all('/tactile/' in m and 'finger/contact' not in m for m in waiting)


def test_joints_missing_from_the_bag_are_named_with_those_it_has(scenarios, tmp_path, capsys):
    item = scenarios['set2_closing_ejection']
    config = tmp_path / 'config.yaml'
    doc = yaml.safe_load(item['config'].read_text())
    doc['grasp_state_monitor']['ros__parameters']['finger']['joints'].update(
        {'proximal': 'j1', 'distal': 'j2'})
    config.write_text(yaml.safe_dump(doc))
    assert cli(item['bag'], '--config', config, '--out', tmp_path / 'out', '--no-report') == 1
    summary = json.loads((tmp_path / 'out' / 'bag' / 'summary.json').read_text())
    assert summary['error'] == (
        f"{item['bag']}: finger 'finger' never got a joint state: no JointState of the bag "
        "carries both its joints 'j1' and 'j2' (the bag's JointState carries: "
        'finger_actuator, finger_joint_1, finger_joint_2); set finger.joints.proximal and '
        'finger.joints.distal')
    assert summary['error'] in capsys.readouterr().err


def test_contacts_implausible_for_the_finger_size_are_warned(scenarios, tmp_path, capsys):
    item = scenarios['set2_closing_ejection']
    l2 = CATALOGUE['set2_closing_ejection'].model['l2']
    metres = write_foreign_bag(item['run'], tmp_path / 'metres', scale=0.03)  # l2 = 2/3 unitless
    topics = foreign_topics(tmp_path)
    assert cli(metres, '--config', item['config'], '--topics-from', topics,
               '--out', tmp_path / 'out', '--no-report') == 0
    summary = json.loads((tmp_path / 'out' / 'metres' / 'summary.json').read_text())
    assert len(summary['warnings']) == 1
    warning = summary['warnings'][0]
    assert warning.startswith(f"{metres}: finger 'finger': every distal contact lies below "
                              f'5 % of l2 (largest x = ')
    assert f'for l2 = {l2:.4g}): are the bag and the parameter file in the same length ' \
        'unit?' in warning
    assert f'warning: {warning}' in capsys.readouterr().err
    assert scenarios['set2_closing_ejection']['result'].warnings == []


# -- progress bar -------------------------------------------------------------------------


def test_progress_bar_shows_on_a_terminal_and_not_otherwise(scenarios, tmp_path):
    pytest.importorskip('tqdm')
    run = simulate(CATALOGUE['set1_equilibrium'], rate=5000.0).samples
    bag = tmp_path / 'long'
    write_bag(run, bag)
    config = scenarios['set1_equilibrium']['config']
    args = [sys.executable, '-m', 'grasp_state_monitor.cli.replay', str(bag), '--config',
            str(config), '--no-report']
    # No delay before the bar: on a fast machine the whole replay takes less than the
    # default 0.5 s.
    env = {**os.environ, 'GRASP_STATE_PROGRESS_DELAY': '0'}
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 24, 100, 0, 0))
    with subprocess.Popen([*args, '--out', str(tmp_path / 'tty')], stdout=subprocess.PIPE,
                          stderr=slave, env=env) as proc:
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
        proc.wait(timeout=60)
    os.close(master)
    shown = b''.join(chunks).decode(errors='replace')
    assert proc.returncode == 0
    assert 'long:' in shown and 'msg' in shown and '%' in shown
    quiet = subprocess.run([*args, '--out', str(tmp_path / 'pipe')], capture_output=True,
                           text=True, env=env, timeout=60, check=True)
    assert quiet.stderr == ''
    assert 'grasp: none lost; 0 false alarms' in quiet.stdout
