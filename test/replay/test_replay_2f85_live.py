"""The live planar predictor on a MuJoCo 2F-85 run's recorded states: predict_planar's answers.

The states are what the monitor sees from the bag of ``mujoco_2f85.record`` (the Menagerie
model, a sphere fixed against the pad, frictionless): the joint coordinates mapped to theta1
and theta2 by config/robotiq_2f85.yaml's joint maps, k2 from the distal contact point. Each
is answered by one :class:`PlanarLivePredictor`, in the run's order, and by a fresh
``predict_planar``: the outcomes are the same and the ends agree to 1e-9 (rad; m relative to
l2). The contact's compliance moves these states off one trajectory (over the first 10
instants dc spans about 1e-5 m and phi about 3e-4 rad), beyond the predictor's tolerances, so
here it marches every state afresh: the states of an exactly fixed object are those of
test/core/test_planar_live.py.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from grasp_state_monitor.core.planar_prediction import PlanarLivePredictor, predict_planar
from grasp_state_monitor.supervision.parameters import config_from_files
from mujoco_2f85 import NAMES, RADIUS, record
import pytest
from rosbags.highlevel import AnyReader
from test_replay_2f85 import CONFIG, OVERRIDES, STARTS


def _states(bag: Path, finger) -> list[tuple[float, float, float]]:
    """Return (theta1, k2, theta2) (rad, m, rad) of every instant with a distal contact."""
    contacts: dict[int, float] = {}
    joints: dict[int, tuple[float, float]] = {}
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            if conn.topic == '/right/contact/distal':
                contacts[stamp] = float(reader.deserialize(raw, conn.msgtype).point.x)
            elif conn.topic == '/joint_states':
                msg = reader.deserialize(raw, conn.msgtype)
                q = dict(zip(msg.name, msg.position, strict=True))
                joints[stamp] = (float(finger.proximal_map.angle(q[NAMES[1]])),
                                 float(finger.distal_map.angle(q[NAMES[2]])))
    return [(joints[t][0], contacts[t], joints[t][1]) for t in sorted(joints)
            if math.isfinite(contacts.get(t, math.nan))]


@pytest.mark.parametrize('name', sorted(STARTS))
def test_live_predictor_on_a_mujoco_run(tmp_path: Path, name: str) -> None:
    start = STARTS[name]
    run = record(tmp_path / 'bag', start, seconds=0.3, period=0.01)
    config = config_from_files([CONFIG], {**OVERRIDES, 'plane.cache_dir': str(tmp_path)})
    finger = dataclasses.replace(config.monitor.fingers[0].planar, friction=0.0)
    states = _states(run.bag, finger)
    assert len(states) >= 20
    live = PlanarLivePredictor(finger, RADIUS)
    for state in states:
        a = live.predict(*state, torque=start[3])
        b = predict_planar(finger, *state, torque=start[3], radius=RADIUS)
        assert a.outcome is b.outcome
        assert a.final_theta2 == pytest.approx(b.final_theta2, abs=1e-9)
        assert a.final_k2 == pytest.approx(b.final_k2, abs=1e-9 * finger.l2)
        assert a.travel == pytest.approx(b.travel, abs=1e-9)
    assert live.reused + live.marched <= len(states)
