"""The node on config/robotiq_2f85.yaml over real DDS: the Menagerie's joint names, live Ta.

A driver node publishes sensor_msgs/JointState with the Menagerie 2F-85's joint names (the
driver's position and effort included) and the contacts on the default topics
``right/contact/proximal|distal``; the node's outputs must be those of the planar finger at
the live (theta1, k2, theta2) and the live Ta, the driver's effort.
"""

from __future__ import annotations

import math
from pathlib import Path
import time
from typing import Any

from geometry_msgs.msg import PointStamped
from grasp_state_monitor.core.march.prediction import predict_planar
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.supervisor import GRASP_STATE_LABEL
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64, String
from test_node import Harness, harness_factory  # noqa: F401 (the fixture)

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'
NAMES = ['right_driver_joint', 'right_spring_link_joint', 'right_follower_joint']
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
FIELDS = GRASP_STATE_LABEL.split(',')


def _publish(h: Harness, theta1: float, theta2: float, effort: float, x1: float,
             x2: float) -> None:
    """Publish the contacts, then the joint state, of one instant (Menagerie names)."""
    stamp = Time(nanoseconds=int(h.now_s() * 1e9)).to_msg()
    for which, x, frame in (('proximal', x1, 'right_spring_link'),
                            ('distal', x2, 'right_follower')):
        msg = PointStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = frame
        msg.point.x = float(x)
        h.contacts[('right', which)].publish(msg)
    msg = JointState(name=NAMES, position=[0.3, float(theta1), float(theta2)],
                     effort=[float(effort), 0.0, 0.0])
    msg.header.stamp = stamp
    h.joints.publish(msg)


def _states(h: Harness, code: int) -> list[dict[str, float]]:
    """Return the grasp_state messages received so far with that outcome code."""
    states = [dict(zip(FIELDS, values, strict=True)) for _, values, _ in h.states['right']]
    return [s for s in states if s['outcome_code'] == code]


def _latest_state(h: Harness, code: int) -> dict[str, float]:
    """Wait for a grasp_state with that outcome code and return the newest one."""
    assert h.spin_until(lambda: bool(_states(h, code)), timeout_s=10.0), h.latest('right')
    return _states(h, code)[-1]


def _hold(h: Harness, seconds: float, *state: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        _publish(h, *state)
        h.spin_for(0.05)


def test_node_follows_the_2f85_in_menagerie_joint_names(
        harness_factory, tmp_path: Path) -> None:  # noqa: F811 (the fixture)
    overrides: dict[str, Any] = {
        'right.model.friction': 0.0, 'plane.k2_steps': 40, 'plane.theta2_steps': 40,
        'plane.theta1_step': 0.3, 'plane.cache_dir': str(tmp_path), 'image_rate': 10.0,
        'image_size': 64}
    h = harness_factory([CONFIG], overrides, fingers=('right',))
    node = h.node
    assert node.get_parameter('right.model.transmission.type').value == 'crank'
    assert node.get_parameter('right.model.friction').value == 0.0        # -p override
    assert node.get_parameter('right.joints.actuator').value == 'right_driver_joint'
    sup = node.supervisor.fingers['right']
    planar = sup.model.planar
    assert planar is not None and planar.friction == 0.0
    assert len(sup.model.slices) == 5                                  # -0.30 .. 0.80 rad
    outcomes: list[str] = []
    torques: list[float] = []
    images: list[Image] = []
    h.io.create_subscription(String, '/grasp_state_monitor/right/outcome',
                             lambda m: outcomes.append(m.data), LATCHED)
    h.io.create_subscription(Float64, '/grasp_state_monitor/right/recommended_actuator_torque',
                             lambda m: torques.append(m.data), LATCHED)
    h.io.create_subscription(Image, '/grasp_state_monitor/right/grasp_plane', images.append, 5)

    # A distal-only start in encompassing mode, Ta = 0.5 N m live (1.25 configured).
    theta1, k2, theta2, ta = 0.097, 0.0200, 0.525, 0.5
    expected = predict_planar(planar, theta1, k2, theta2, ta)
    assert expected.outcome is Outcome.STABLE_EQUILIBRIUM and expected.travel > 0.02
    _hold(h, 0.8, theta1, theta2, ta, math.nan, k2)
    state = _latest_state(h, expected.outcome.code)
    assert h.spin_until(lambda: expected.outcome.value in outcomes, timeout_s=3.0)
    f1, f2 = planar.contact_forces(0.5 * planar.l1, k2, theta1, theta2, torque=ta)
    assert state['k2_over_l2'] == pytest.approx(k2 / planar.l2)
    assert state['theta2'] == pytest.approx(theta2)
    assert state['f1'] == pytest.approx(float(f1)) and state['f2'] == pytest.approx(float(f2))
    assert state['final_theta2'] == pytest.approx(expected.final_theta2)
    assert state['final_k2_over_l2'] == pytest.approx(expected.final_k2 / planar.l2)
    assert state['outcome_code'] == expected.outcome.code
    assert state['distal_contact'] == 1.0 and state['proximal_contact'] == 0.0
    diag = h.latest('right')
    assert diag is not None and diag.values['outcome'] == 'STABLE_EQUILIBRIUM'
    assert sup.theta1 == pytest.approx(theta1)
    assert sup.model.plane_at(theta1) is sup.model.slices[1][1]       # the live slice
    assert h.spin_until(lambda: bool(images), timeout_s=2.0)
    assert (images[-1].height, images[-1].width) == (64, 64)

    # Both phalanges touch, both forces >= 0: held, and the current Ta is kept.
    k1 = 0.03
    f1, f2 = planar.contact_forces(k1, k2, theta1, theta2, torque=ta)
    assert f1 >= 0.0 and f2 >= 0.0
    _hold(h, 0.6, theta1, theta2, ta, k1, k2)
    state = _latest_state(h, Outcome.STABLE_TWO_CONTACT.code)
    assert h.spin_until(lambda: outcomes[-1] == 'STABLE_TWO_CONTACT', timeout_s=3.0)
    assert state['f1'] == pytest.approx(float(f1)) and state['f2'] == pytest.approx(float(f2))
    assert state['proximal_contact'] == 1.0
    assert h.latest('right').level == 0
    assert h.spin_until(lambda: bool(torques) and torques[-1] == pytest.approx(ta), 5.0)
