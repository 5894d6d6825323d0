"""The topic tables of ros/topics.py are the topics the real nodes create (rclpy, real DDS).

The documentation's topic tables are generated from those tables, so a topic added to a
node without a row there, or a QoS changed in the node alone, fails here.
"""

from __future__ import annotations

from typing import Any

from grasp_state_monitor.ros.guard import GraspStateGuardNode
from grasp_state_monitor.ros.node import GraspStateMonitorNode
from grasp_state_monitor.ros.topics import (
    GUARD_TOPICS,
    MONITOR_TOPICS,
    qos_text,
    Topic,
    type_name,
)
import pytest
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

#: Topics every rclpy node creates itself.
RCLPY_OWN = {'/parameter_events'}
#: A tiny plane, so that the monitor starts in a fraction of a second.
SMALL_PLANE = {'plane.k2_steps': 8, 'plane.theta2_steps': 8, 'image_rate': 0.0}


def _resolved(topic: Topic, node: str, values: dict[str, str]) -> str:
    """Return the full name of ``topic`` for finger 'finger' of node ``node``."""
    name = values.get(topic.parameter, topic.name)
    name = name.replace('<monitor>', values.get('monitor', '')).replace('<finger>', 'finger')
    name = name.replace('~', f'/{node}', 1)
    return name if name.startswith('/') else f'/{name}'


def _expected(table: tuple[Topic, ...], node: str, values: dict[str, str]
              ) -> dict[tuple[str, str], tuple[str, str]]:
    """Return ``{(direction, name): (type, qos)}`` of a table for one finger."""
    return {(t.direction, _resolved(t, node, values)): (t.type_name, t.qos_text) for t in table}


def _created(node: Node) -> dict[tuple[str, str], tuple[str, str]]:
    """Return ``{(direction, name): (type, qos)}`` of what ``node`` created."""
    made = [('out', p) for p in node.publishers] + [('in', s) for s in node.subscriptions]
    return {(way, e.topic_name): (type_name(e.msg_type), qos_text(e.qos_profile))
            for way, e in made if e.topic_name not in RCLPY_OWN}


def test_the_monitor_creates_the_topics_of_its_table(ros_context: Context,
                                                     cache_dir: str) -> None:
    overrides = {**SMALL_PLANE, 'plane.cache_dir': cache_dir}
    node = GraspStateMonitorNode(
        context=ros_context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
    try:
        assert _created(node) == _expected(MONITOR_TOPICS, node.get_name(), {})
    finally:
        node.destroy_node()


def test_the_guard_creates_the_topics_of_its_table(ros_context: Context) -> None:
    values = {'monitor': '/grasp_state_monitor',
              '<finger>.stiffness_command_topic': 'finger/stiffness_controller/commands'}
    node = GraspStateGuardNode(context=ros_context, parameter_overrides=[
        Parameter('finger.stiffness_command_topic',
                  value=values['<finger>.stiffness_command_topic'])])
    try:
        assert _created(node) == _expected(GUARD_TOPICS, node.get_name(), values)
    finally:
        node.destroy_node()


def test_a_topic_named_by_a_parameter_shows_its_default() -> None:
    from grasp_state_monitor.supervision import parameters

    defaults = {name: default for name, _, default, *_ in parameters.table_rows()}
    named = [t for t in MONITOR_TOPICS if t.parameter]
    assert [t.parameter for t in named] == ['joint_states_topic', '<finger>.topics.proximal',
                                            '<finger>.topics.distal']
    assert all(defaults[t.parameter] == repr(t.name) for t in named)


def test_the_robotiq_bridge_creates_the_topics_of_its_table(ros_context: Context,
                                                            tmp_path: Any) -> None:
    from grasp_state_monitor.ros.robotiq import GraspStateRobotiqNode
    from grasp_state_monitor.ros.topics import BRIDGE_TOPICS

    # start=False: the node's topics without a link to a gripper.
    node = GraspStateRobotiqNode(start=False, context=ros_context, parameter_overrides=[
        Parameter('lock_dir', value=str(tmp_path))])
    values = {'joint_states_topic': 'joint_states', 'command_topic':
              'right/effort_controller/commands'}
    try:
        expected = _expected(BRIDGE_TOPICS, node.get_name(), values)
        named = {'/finger/': '/right/', '/<guard>': '/grasp_state_guard'}
        for old, new in named.items():
            expected = {(way, name.replace(old, new)): kind
                        for (way, name), kind in expected.items()}
        assert _created(node) == expected
    finally:
        node.destroy_node()


def test_a_tactile_finger_subscribes_to_its_pad_instead_of_its_contacts(
        cache_dir: str) -> None:
    """config/robotiq_2f85_tsf85.yaml: finger 'right', read from its driver and its pad."""
    from pathlib import Path

    from grasp_state_monitor.ros.topics import TACTILE_TOPICS
    import rclpy

    config = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85_tsf85.yaml'
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(config)], context=context)
    try:
        overrides = {**SMALL_PLANE, 'plane.cache_dir': cache_dir, 'plane.theta1_step': 1.0}
        node = GraspStateMonitorNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        try:
            contacts = {'<finger>.topics.proximal', '<finger>.topics.distal'}
            table = tuple(t for t in MONITOR_TOPICS if t.parameter not in contacts)
            values = {'<finger>.topics.imu': 'right/tactile/imu',
                      '<finger>.topics.tactile': 'right/tactile/pressure'}
            expected = {(way, name.replace('/finger/', '/right/')): kind for (way, name), kind
                        in _expected(table + TACTILE_TOPICS, node.get_name(), values).items()}
            assert _created(node) == expected
        finally:
            node.destroy_node()
    finally:
        context.try_shutdown()
