"""The 2F-85 runs of grasp-state-sim's catalogue and their bags (Menagerie joint names)."""

import json
import math

from grasp_state_monitor.cli.sim import main as sim_main
from grasp_state_monitor.sim.gripper_runs import (
    gripper_geometry,
    GripperStart,
    JOINTS,
    object_centre,
    pad_start,
    run_gripper,
)
from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE, scenario_names
import numpy as np
import pytest
from rosbags.highlevel import AnyReader


def test_catalogue_lists_the_gripper_runs(capsys):
    assert not set(GRIPPER_CATALOGUE) & set(scenario_names())   # the demo's are apart
    assert sim_main(['--list']) == 0
    listed = capsys.readouterr().out
    for name, scenario in GRIPPER_CATALOGUE.items():
        assert name in listed and scenario.expected in listed


def test_pad_geometry_is_the_menagerie_one():
    _, geometry = gripper_geometry()
    assert pad_start() == pytest.approx(0.00702, abs=2e-5)
    assert geometry['l2'] == pytest.approx(0.04452, abs=2e-5)
    # The object touches the pad at k2: its centre is radius out of the pad's surface.
    start = GripperStart(0.2, 0.02, 0.3, 0.5, radius=0.004)
    chain, _ = gripper_geometry()
    centre = chain.plane(object_centre(start))
    a = 0.2 + 0.3 + geometry['surfaces']['distal']['angle']
    d = geometry['l1'] * np.array([math.cos(0.2), math.sin(0.2)])
    normal = np.array([-math.sin(a), math.cos(a)])
    along = np.array([math.cos(a), math.sin(a)])
    offset = geometry['surfaces']['distal']['offset']
    assert (centre - d) @ normal == pytest.approx(offset + 0.004, abs=1e-12)
    assert (centre - d) @ along == pytest.approx(0.02, abs=1e-12)


def test_a_run_measures_the_contact_along_the_pad_in_metres():
    run = run_gripper(GRIPPER_CATALOGUE['robotiq_2f85_transmission_stop'].start, rate=500)
    s = run.samples
    assert run.outcome == 'STABLE_TRANSMISSION_STOP'
    # The first contact is where the object was put, the coupler ends on its limit (0).
    first = s.k2[np.isfinite(s.k2)][0]
    assert first == pytest.approx(0.0356, abs=3e-4)
    assert run.q_coupler == pytest.approx(0.0, abs=2e-3)
    assert np.all(s.effort == 0.5) and np.all(np.isnan(s.k1))
    assert s.joint_names == JOINTS


def test_sim_writes_a_2f85_bag_with_the_menagerie_names(tmp_path):
    name = 'robotiq_2f85_transmission_stop'
    assert sim_main([name, '--out', str(tmp_path), '--rate', '200']) == 0
    truth = json.loads((tmp_path / name / 'ground_truth.json').read_text())
    assert truth['outcome'] == GRIPPER_CATALOGUE[name].expected
    assert truth['scenario']['joints'] == list(JOINTS)
    with AnyReader([tmp_path / name / 'bag']) as reader:
        topics = {c.topic for c in reader.connections}
        assert topics == {'/clock', '/joint_states', '/right/contact/proximal',
                          '/right/contact/distal'}
        joints = [c for c in reader.connections if c.topic == '/joint_states']
        msg = next(reader.deserialize(raw, c.msgtype)
                   for c, _, raw in reader.messages(connections=joints))
        distal = [c for c in reader.connections if c.topic == '/right/contact/distal']
        xs = [reader.deserialize(raw, c.msgtype).point.x
              for c, _, raw in reader.messages(connections=distal)]
        frames = {reader.deserialize(raw, c.msgtype).header.frame_id
                  for c, _, raw in reader.messages(connections=distal)}
    assert list(msg.name) == list(JOINTS)
    assert msg.effort[2] == pytest.approx(0.5) and math.isnan(msg.effort[0])
    assert msg.position[0] == pytest.approx(-0.096) and msg.position[1] == pytest.approx(0.311)
    finite = [x for x in xs if math.isfinite(x)]
    assert min(finite) > 0.007 and max(finite) < 0.0445       # on the pad, in metres
    assert frames == {'right_follower'}


@pytest.mark.parametrize('name', list(GRIPPER_CATALOGUE))
def test_each_gripper_run_gives_its_outcome_and_the_cores(name):
    """The outcome in MuJoCo is the scenario's and predict_planar's (input limit too)."""
    from grasp_state_monitor.core.march.prediction import predict_planar
    from grasp_state_monitor.validation.robotiq import finger

    scenario = GRIPPER_CATALOGUE[name]
    s = scenario.start
    predicted = predict_planar(finger(s.friction), s.theta1, s.k2, s.theta2, torque=s.torque,
                               radius=s.radius)
    run = run_gripper(s)
    assert predicted.outcome.value == run.outcome == scenario.expected
    if 'input_limit' in name:
        # MuJoCo's driver ends on its 0.8 rad limit in both cases.
        assert run.q_input == pytest.approx(0.8, abs=2e-2)
