"""The motion model a user can have: damping fitted to recorded slides, and the online clock.

The slides are MuJoCo runs of the set-2 finger (catalogue units: the MuJoCo finger's damping
is 0.04 at the joints and 0.002 at the input link, in the finger's torque unit times s/rad),
recorded as bags and replayed; the calibration must find that damping from them, time the
slides it did not learn from, and write a parameter file the replay starts on.
"""

from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

from grasp_state_monitor.bags import write_bag
from grasp_state_monitor.bags.writer import EPOCH_NS
from grasp_state_monitor.cli.calibrate import main as calibrate_main
from grasp_state_monitor.core.advice.motion import Inertia
from grasp_state_monitor.replay.bag_replay import (
    build_supervisor,
    load_config,
    replay_bag,
    topic_map,
)
from grasp_state_monitor.sim import CATALOGUE, simulate
from grasp_state_monitor.sim.simulate import DistalStart
from grasp_state_monitor.supervision.calibration import (
    calibrate,
    fit_damping,
    observed_slides,
)
from grasp_state_monitor.supervision.wording import UNKNOWN_TIME
import numpy as np
import pytest
from test_replay import write_scenario_config

BASE = CATALOGUE['set2_closing_ejection']
L2 = BASE.model['l2']
#: Distal starts (k2/l2, theta2 deg): slides to the locus and closing ejections.
STARTS = ((0.8, 10), (0.9, 20), (0.95, 10), (0.7, 30), (0.85, 20), (0.9, 10))
#: The MuJoCo finger's damping in the catalogue's units (scripts/time_to_event_table.py).
JOINT, INPUT = 0.04, 0.002


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('calibration')
    config = write_scenario_config(BASE, root / 'config.yaml', root / 'cache')
    out = []
    for k2, deg in STARTS:
        scenario = replace(BASE, start=DistalStart(k2=k2 * L2, theta2=math.radians(deg)))
        run = simulate(scenario, rate=200.0)
        write_bag(run.samples, root / f'bag_{k2}_{deg}')
        out.append((root / f'bag_{k2}_{deg}', run))
    return config, out


def test_non_negative_fit():
    a = np.array([0.0, 1.0, 2.0, 3.0])
    b = np.array([0.0, 1.0, 1.0, 0.5])
    damping, rms = fit_damping([(a, b, 0.03 * a - 0.01 * b)])   # no positive split
    assert damping.actuator == 0.0 and damping.joint > 0.0 and rms > 0.0


def test_the_damping_of_the_mujoco_finger_is_found_and_times_held_out_slides(bags):
    config_path, runs = bags
    config = load_config(config_path)
    topics = topic_map(config)
    sup = build_supervisor(config, topics)
    model = sup.fingers['finger'].model
    slides = []
    for bag, _ in runs:
        result = replay_bag(bag, config, topics, supervisor=sup, keep_reports=True)
        slides += observed_slides(result.reports, result.grasps, L2, 0.02, bag.name)
    assert len(slides) == len(runs)
    assert all(s.end_s is not None for s in slides)
    cal = calibrate('finger', model.finger, model.shape, slides, 0.02)
    print(f'\n{cal.summary()}')
    # The joint damping carries the slides' time; the input link's share is small.
    assert cal.damping.joint == pytest.approx(JOINT, rel=0.05)
    assert cal.damping.actuator < 5 * INPUT
    assert cal.residual_s < 2e-3
    errors = cal.errors()
    assert len(errors) == len(runs) and np.abs(errors).max() < 0.15
    assert cal.torque_scale is None          # no spring: not fixed by the timing


def test_an_out_that_cannot_be_written_is_refused_before_the_fit(bags, tmp_path, capsys):
    config_path, runs = bags
    out = tmp_path / 'a_directory'
    out.mkdir()
    assert calibrate_main([str(runs[0][0]), '--config', str(config_path),
                           '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert f'--out: {out}: is a directory, where the output file goes' in err
    assert 'joint_damping' not in capsys.readouterr().out   # refused before any replay


def test_the_config_itself_and_a_bag_twice_are_refused(bags, tmp_path, capsys):
    """Writing over --config would lose it; a bag twice would be fitted and held out."""
    config_path, runs = bags
    before = config_path.read_text()
    assert calibrate_main([str(runs[0][0]), '--config', str(config_path),
                           '--out', str(config_path)]) == 2
    assert f'is the input file {config_path}' in capsys.readouterr().err
    assert config_path.read_text() == before
    link = tmp_path / 'same_bag'
    link.symlink_to(runs[0][0])
    assert calibrate_main([str(runs[0][0]), str(link), '--config', str(config_path),
                           '--out', str(tmp_path / 'c.yaml')]) == 2
    assert f'{link} is given more than once' in capsys.readouterr().err


def test_the_written_file_is_what_the_replay_starts_on(bags, tmp_path, capsys):
    config_path, runs = bags
    out = tmp_path / 'calibrated.yaml'
    assert calibrate_main([*(str(b) for b, _ in runs), '--config', str(config_path),
                           '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'finger finger: joint_damping' in text and 'held out (6 slides)' in text
    config = load_config(out)
    damping = config.monitor.fingers[0].damping
    assert damping.joint == pytest.approx(JOINT, rel=0.05)
    assert out.read_text().startswith('# Written by grasp-state-calibrate')
    assert 'joint_inertia:' in out.read_text() and 'actuator_inertia:' in out.read_text()
    assert config.monitor.fingers[0].finger == load_config(config_path).monitor.fingers[0].finger
    # The calibrated replay times an ejection from its first warning; the plain one cannot.
    bag, run = runs[1]
    assert run.truth.outcome == 'EJECTION_CLOSING'
    end = run.truth.time_lost + EPOCH_NS * 1e-9
    timed = replay_bag(bag, config, topic_map(config), keep_reports=True)
    plain = replay_bag(bag, load_config(config_path), topic_map(config), keep_reports=True)
    first = next(r for r in timed.reports if r.level.name == 'ERROR')
    assert first.time_to_event == pytest.approx(end - first.now_s, rel=0.15)
    bare = next(r for r in plain.reports if r.level.name == 'ERROR')
    assert math.isnan(bare.time_to_event) and UNKNOWN_TIME in bare.message


def test_no_inertia_writes_the_quasi_static_fit(bags, tmp_path, capsys):
    """--no-inertia: the linear fit's dampings, both inertias written as 0."""
    config_path, runs = bags
    out = tmp_path / 'quasi.yaml'
    assert calibrate_main([*(str(b) for b, _ in runs), '--config', str(config_path),
                           '--out', str(out), '--no-inertia',
                           '-p', 'finger.motion.actuator_inertia=0.001']) == 0
    assert 'with inertia' not in capsys.readouterr().out
    finger = load_config(out).monitor.fingers[0]
    assert finger.inertia == Inertia() and finger.damping.joint == pytest.approx(JOINT, rel=0.05)


def test_a_bag_that_fails_or_gives_no_slide_is_reported(bags, tmp_path, capsys):
    config_path, runs = bags
    assert calibrate_main([str(tmp_path / 'missing'), '--config', str(config_path),
                           '--out', str(tmp_path / 'x.yaml')]) == 1
    assert 'no slide to fit' in capsys.readouterr().err
    assert not (tmp_path / 'x.yaml').exists()
    assert calibrate_main([str(runs[0][0]), '--config', str(tmp_path / 'nope.yaml'),
                           '--out', str(tmp_path / 'x.yaml')]) == 2


def test_the_uncalibrated_clock_is_never_an_order_of_magnitude_off(bags):
    """Every report of every slide: unknown, or within a factor of ten of MuJoCo's time."""
    config_path, runs = bags
    config = load_config(config_path)
    topics = topic_map(config)
    known = 0
    for bag, run in runs:
        result = replay_bag(bag, config, topics, keep_reports=True)
        s = run.samples
        if run.truth.outcome == 'EJECTION_CLOSING':
            end = run.truth.time_lost
        else:   # theta1 within rest_travel of its rest
            far = np.flatnonzero(np.abs(s.theta1 - s.theta1[-1]) > 0.02)
            end = float(s.t[far[-1] + 1])
        end += EPOCH_NS * 1e-9
        moving = [r for r in result.reports if r.distal_contact and r.level.name != 'OK'
                  and end - r.now_s > 0.02]
        assert math.isnan(moving[0].time_to_event)           # the first warning
        for r in moving:
            if math.isfinite(r.time_to_event):
                known += 1
                assert 0.1 < r.time_to_event / (end - r.now_s) < 10.0, (bag.name, r.now_s)
    assert known > 50


def test_the_2f85_is_calibrated_from_its_slides_in_the_menagerie_model(tmp_path):
    """The 2F-85's damping is fitted to four slides of the Menagerie model, each timed held out.

    Frictionless cylinder slides at Ta = 0.5 N m; MuJoCo's damping is 0.05 N m s/rad on each
    of the chain's four joints.
    """
    from grasp_state_monitor.sim.gripper_runs import run_gripper
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE
    from grasp_state_monitor.supervision.parameters import config_from_files

    start = GRIPPER_CATALOGUE['robotiq_2f85_cylinder_equilibrium'].start
    config = config_from_files(
        [Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'],
        {'plane.k2_steps': 40, 'plane.theta2_steps': 40, 'plane.theta1_step': 0.3,
         'plane.cache_dir': str(tmp_path / 'cache'), 'right.model.friction': 0.0,
         'right.contact.shape': 'circle', 'right.contact.radius': start.radius})
    topics = topic_map(config)
    sup = build_supervisor(config, topics)
    model = sup.fingers['right'].model
    slides = []
    for k, dk in enumerate((-0.002, 0.0, 0.002, 0.001)):
        run = run_gripper(replace(start, k2=start.k2 + dk), rate=200.0)
        assert run.outcome == 'STABLE_EQUILIBRIUM'
        write_bag(run.samples, tmp_path / f'bag{k}')
        result = replay_bag(tmp_path / f'bag{k}', config, topics, supervisor=sup,
                            keep_reports=True)
        slides += observed_slides(result.reports, result.grasps, model.finger.l2, 0.02,
                                  f'bag{k}')
    assert len(slides) == 4 and all(s.end_s is not None for s in slides)
    cal = calibrate('right', model.planar, model.shape, slides, 0.02)
    print(f'\n{cal.summary()}')
    assert cal.damping.joint + cal.damping.actuator > 0.0
    assert np.abs(cal.errors()).max() < 0.25
    assert cal.torque_scale is not None      # a spring: the scale was tried


#: The 2F-85's motion fitted by ``scripts/motion_calibration.py`` on its 9 training bags:
#: dampings (N m s/rad), inertias (kg m^2) and the contact separation (m).
FITTED_2F85 = {'right.motion.joint_damping': 0.05419, 'right.motion.actuator_damping': 0.09099,
               'right.motion.joint_inertia': 0.00126, 'right.motion.actuator_inertia': 0.00212,
               'right.motion.contact_separation': 18.6e-6}


def test_the_2f85s_short_loss_from_rest_is_timed_with_its_inertia(tmp_path):
    """The 34 ms MuJoCo loss on the driver's limit, timed from the first warning.

    With the fitted inertia the replay's first time to event is within 25 % of MuJoCo's;
    the same dampings without the inertia say less than half of it (the slide from rest).
    """
    from grasp_state_monitor.sim.gripper_runs import run_gripper
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE
    from grasp_state_monitor.supervision.parameters import config_from_files

    start = GRIPPER_CATALOGUE['robotiq_2f85_input_limit_peeled'].start
    start = replace(start, k2=start.k2 + 0.002, theta2=start.theta2 + 0.03)
    run = run_gripper(start, rate=200.0)
    assert run.outcome == 'DISTAL_CONTACT_LOST' and run.time_lost is not None
    write_bag(run.samples, tmp_path / 'bag')
    end = run.time_lost + EPOCH_NS * 1e-9
    first = {}
    for inertial in (True, False):
        overrides = {**FITTED_2F85, 'plane.cache_dir': str(tmp_path / 'cache'),
                     'right.model.friction': 0.0, 'right.contact.shape': 'circle',
                     'right.contact.radius': start.radius}
        if not inertial:
            overrides.update({'right.motion.joint_inertia': 0.0,
                              'right.motion.actuator_inertia': 0.0})
        config = config_from_files(
            [Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'], overrides)
        reports = replay_bag(tmp_path / 'bag', config, topic_map(config),
                             keep_reports=True).reports
        warned = next(r for r in reports if r.distal_contact
                      and r.level.name in ('WARN', 'ERROR'))
        first[inertial] = warned.time_to_event / (end - warned.now_s) - 1.0
    print(f'\nfirst warning: {first}')
    assert abs(first[True]) < 0.25
    assert first[False] < -0.4


def test_slides_the_model_does_not_explain_are_warned_of(bags, tmp_path, capsys):
    """Fitted against another linkage, the slides are warned of; against their own, not."""
    config_path, runs = bags
    argv = [*(str(b) for b, _ in runs[:3]), '--config', str(config_path)]
    assert calibrate_main([*argv, '--out', str(tmp_path / 'a.yaml')]) == 0
    assert 'does not explain' not in capsys.readouterr().err
    calibrate_main([*argv, '--out', str(tmp_path / 'b.yaml'),
                    '-p', 'finger.model.transmission.a=0.5'])
    err = capsys.readouterr().err
    assert '% of a slide' in err and 'the model does not explain these slides' in err
    calibrate_main([*argv, '--out', str(tmp_path / 'c.yaml'),
                    '-p', 'finger.model.transmission.c=0.25', '-p', 'finger.model.l2=0.8'])
    err = capsys.readouterr().err   # a residual of nothing, but the held-out ends never come
    assert "held-out slides' time to event is off by +inf %" in err


def test_the_written_file_keeps_the_other_nodes_sections(bags, tmp_path, capsys):
    """A file shared with the guard: its section stays; the fit goes into the monitor's."""
    import yaml

    config_path, runs = bags
    document = yaml.safe_load(config_path.read_text())
    document['grasp_state_guard'] = {'ros__parameters': {'enabled': True}}
    shared = tmp_path / 'shared.yaml'
    shared.write_text(yaml.safe_dump(document))
    out = tmp_path / 'calibrated.yaml'
    assert calibrate_main([str(runs[0][0]), '--config', str(shared), '--out', str(out)]) == 0
    written = yaml.safe_load(out.read_text())
    assert written['grasp_state_guard'] == {'ros__parameters': {'enabled': True}}
    monitor = next(v for k, v in written.items() if k != 'grasp_state_guard')
    assert monitor['ros__parameters']['finger']['motion']['joint_damping'] > 0.0


def test_one_slide_says_it_has_no_held_out_check(bags, tmp_path, capsys):
    config_path, runs = bags
    assert calibrate_main([str(runs[0][0]), '--config', str(config_path),
                           '--out', str(tmp_path / 'one.yaml')]) == 0
    out = capsys.readouterr().out
    assert 'N m s/rad from 1 slide, residual' in out
    assert 'no held-out check (it needs two slides or more)' in out
