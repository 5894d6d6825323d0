"""A MuJoCo 2F-85 run's recorded states predicted in one call: predict_planar's answers.

The states are what the monitor sees from the bag of ``mujoco_2f85.record`` (the Menagerie
model, a sphere fixed against the pad, frictionless): the joint coordinates mapped to theta1
and theta2 by config/robotiq_2f85.yaml's joint maps, k2 from the distal contact point. All
are answered by one :func:`predict_many` (what the batch replay calls) and each by
``predict_planar``: the same answers, value for value (one compiled function).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from grasp_state_monitor.core.march.prediction import predict_many, predict_planar
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.supervision.parameters import config_from_files
from mujoco_2f85 import NAMES, RADIUS, record
import numpy as np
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
def test_many_states_at_once_on_a_mujoco_run(tmp_path: Path, name: str) -> None:
    start = STARTS[name]
    run = record(tmp_path / 'bag', start, seconds=0.3, period=0.01)
    config = config_from_files([CONFIG], {**OVERRIDES, 'plane.cache_dir': str(tmp_path)})
    finger = dataclasses.replace(config.monitor.fingers[0].planar, friction=0.0)
    states = _states(run.bag, finger)
    assert len(states) >= 20
    th1, k2, th2 = (np.array(v) for v in zip(*states, strict=True))
    many = predict_many(finger, ContactShape.circle(RADIUS), np.nan, k2, th1, th2, start[3])
    for i, state in enumerate(states):
        assert many.at(i) == predict_planar(finger, *state, torque=start[3], radius=RADIUS)
