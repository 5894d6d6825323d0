"""The topics of the monitor node and of the guard node: one table each, for the docs.

Each :class:`Topic` names a topic as a user writes it (``~/<finger>/outcome``), its message
type (the rclpy class itself), its QoS (the very profile the node uses, from
:mod:`~grasp_state_monitor.ros.node` and :mod:`~grasp_state_monitor.ros.guard`), its direction
and what it carries. A topic whose name is a parameter names that parameter, and its default
name is the parameter's default. The documentation's topic tables are generated from
:data:`MONITOR_TOPICS` and :data:`GUARD_TOPICS`; ``test/ros/test_topics.py`` starts both
nodes and checks that they create exactly these topics, with these types and QoS.

>>> [t.name for t in MONITOR_TOPICS][:2]
['joint_states', '<finger>/contact/proximal']
>>> MONITOR_TOPICS[4].type_name, MONITOR_TOPICS[4].qos_text
('std_msgs/String', 'reliable, transient local, depth 1')
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from grasp_state_monitor.ros.guard import COMMAND_QOS
from grasp_state_monitor.ros.node import INPUT_QOS, LATCHED_QOS, STREAM_QOS
from grasp_state_monitor.supervision import guard_policy, parameters
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image, Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, String

__all__ = ['GUARD_TOPICS', 'MONITOR_TOPICS', 'Topic', 'qos_text', 'type_name']


@dataclass(frozen=True)
class Topic:
    """One topic of a node.

    Attributes:
        name: The name as documented: ``~`` is the node's name, ``<finger>`` a finger's,
            ``<monitor>`` the guard's ``monitor`` parameter; for a topic set by a parameter,
            that parameter's default.
        msg_type: The message class.
        qos: The QoS profile the node creates the topic with.
        direction: ``'in'`` (subscribed) or ``'out'`` (published).
        meaning: What the topic carries, units included.
        parameter: The parameter that sets the name, '' if none.
    """

    name: str
    msg_type: Any
    qos: QoSProfile
    direction: str
    meaning: str
    parameter: str = ''

    @property
    def type_name(self) -> str:
        """Return the message type as ROS writes it, e.g. ``'std_msgs/String'``."""
        return type_name(self.msg_type)

    @property
    def qos_text(self) -> str:
        """Return the QoS in words: reliability, durability and depth."""
        return qos_text(self.qos)


def type_name(msg_type: Any) -> str:
    """Return the name of a message class as ROS writes it.

    >>> type_name(String)
    'std_msgs/String'
    """
    return f"{msg_type.__module__.split('.')[0]}/{msg_type.__name__}"


def qos_text(qos: QoSProfile) -> str:
    """Return a QoS profile in words: reliability, durability and depth.

    >>> qos_text(LATCHED_QOS)
    'reliable, transient local, depth 1'
    """
    words = [qos.reliability.name.lower().replace('_', ' '),
             qos.durability.name.lower().replace('_', ' ')]
    return f"{', '.join(words)}, depth {qos.depth}"


_MONITOR_DEFAULTS = {name: default for name, _kind, default, *_ in parameters.table_rows()}
_GUARD_DEFAULTS = {name: default for name, _kind, default, *_ in guard_policy.table_rows()}


def _named_by(defaults: dict[str, str], parameter: str) -> str:
    """Return the default name of a topic set by ``parameter`` (its quotes removed)."""
    return defaults[parameter].strip("'")


#: The monitor's topics (``grasp_state_monitor``, :mod:`~grasp_state_monitor.ros.node`).
MONITOR_TOPICS: tuple[Topic, ...] = (
    Topic(_named_by(_MONITOR_DEFAULTS, 'joint_states_topic'), JointState, INPUT_QOS, 'in',
          'theta1, theta2 (rad) of each finger by joint name; velocity (rad/s) optional; the '
          "optional actuator joint's effort is the live Ta (N m)",
          'joint_states_topic'),
    Topic(_named_by(_MONITOR_DEFAULTS, '<finger>.topics.proximal'), PointStamped, INPUT_QOS,
          'in', '`point.x` = contact location along the proximal phalanx from its joint (m); '
          'NaN = no contact; `frame_id` checked against `<finger>.frames.proximal` '
          "('' accepted)", '<finger>.topics.proximal'),
    Topic(_named_by(_MONITOR_DEFAULTS, '<finger>.topics.distal'), PointStamped, INPUT_QOS,
          'in', '`point.x` = contact location along the distal phalanx from its joint (m); '
          'NaN = no contact; `frame_id` checked against `<finger>.frames.distal` '
          "('' accepted)", '<finger>.topics.distal'),
    Topic('/diagnostics', DiagnosticArray, STREAM_QOS, 'out',
          'one status per finger, `grasp_state_monitor: <finger>` (hardware_id = finger), and '
          '`grasp_state_monitor: inputs`; at `diagnostics_rate` and on each change'),
    Topic('~/<finger>/outcome', String, LATCHED_QOS, 'out',
          'outcome name, on change and at `outcome_rate`'),
    Topic('~/<finger>/recommended_actuator_torque', Float64, LATCHED_QOS, 'out',
          'recommended Ta (N m); NaN when no torque within limits helps'),
    Topic('~/<finger>/recommended_spring_stiffness', Float64, LATCHED_QOS, 'out',
          'recommended K (N m/rad); NaN when none'),
    Topic('~/<finger>/low_margin_actuator_torque', Float64, LATCHED_QOS, 'out',
          'when no setting meets the margin: the torque within limits predicted to hold '
          'with the largest margin (N m), flagged low-margin; NaN otherwise'),
    Topic('~/<finger>/advice', Float64MultiArray, LATCHED_QOS, 'out',
          'the outcome and its advice in one message, for a guard that decides on it without '
          'waiting for the advice: [outcome_code, recommended Ta (N m), recommended K '
          '(N m/rad), low-margin Ta (N m)], labelled by their names; on each change, before '
          'the separate topics'),
    Topic('~/<finger>/grasp_state', Float64MultiArray, STREAM_QOS, 'out',
          'on every update: the fields of the `grasp_state` array (the label of '
          '`layout.dim[0]`); outcome_code = `Outcome.code`, -1 NO_CONTACT, -2 STALE'),
    Topic('~/<finger>/grasp_plane', Image, STREAM_QOS, 'out',
          'rgb8 image of the precomputed plane with the live state, its predicted path and '
          'end point, at `image_rate` (rendered from a cached raster, no matplotlib in the '
          'loop)'),
)

#: The monitor's inputs of a finger read from its actuator and a tactile pad
#: (``<finger>.inputs: driver_tactile``, ``config/robotiq_2f85_tsf85.yaml``), instead of its
#: two contact topics (its joint state then carries the actuator joint alone).
TACTILE_TOPICS: tuple[Topic, ...] = (
    Topic(_named_by(_MONITOR_DEFAULTS, '<finger>.topics.tactile'), Image, INPUT_QOS, 'in',
          "the pad's pressure frames: mono16, height 7, width 4, row-major, one uint16 per "
          'taxel holding its normal force (mN), row 0 at the inner end; turned into the '
          "distal contact's location and force", '<finger>.topics.tactile'),
    Topic('<finger>.topics.imu', Imu, INPUT_QOS, 'in',
          "the pad's IMU, where it has one: its gyroscope about `<finger>.tactile.gyro_axis` "
          "measures a fast free closing's flex (none by default)", '<finger>.topics.imu'),
)

#: The guard's topics (``grasp_state_guard``, :mod:`~grasp_state_monitor.ros.guard`).
GUARD_TOPICS: tuple[Topic, ...] = (
    Topic('<monitor>/<finger>/advice', Float64MultiArray, LATCHED_QOS, 'in',
          "the monitor's outcome with its advice; once heard, the guard decides on it at once "
          '(no wait for a recommendation still on its way) and reads the four topics below '
          'only to refresh the outcome'),
    Topic('<monitor>/<finger>/outcome', String, LATCHED_QOS, 'in', "the monitor's outcome"),
    Topic('<monitor>/<finger>/recommended_actuator_torque', Float64, LATCHED_QOS, 'in',
          "the monitor's recommended Ta (N m), NaN = none"),
    Topic('<monitor>/<finger>/recommended_spring_stiffness', Float64, LATCHED_QOS, 'in',
          "the monitor's recommended stiffness (N m/rad), NaN = none; subscribed only with a "
          'stiffness command topic'),
    Topic('<monitor>/<finger>/low_margin_actuator_torque', Float64, LATCHED_QOS, 'in',
          "the monitor's low-margin torque (N m), NaN = none; followed or answered with a "
          'regrasp by `<finger>.low_margin`'),
    Topic(_named_by(_GUARD_DEFAULTS, '<finger>.command_topic'), Float64MultiArray,
          COMMAND_QOS, 'out',
          '`data` = one torque (N m) per finger on that topic, in the order of `fingers`; '
          '`layout.dim[0].label` = the finger names joined by commas; sent on each change of '
          'a command only', '<finger>.command_topic'),
    Topic('<finger>.stiffness_command_topic', Float64MultiArray, COMMAND_QOS, 'out',
          'the same for the spring stiffness (N m/rad) of the fingers with that topic; none '
          'by default', '<finger>.stiffness_command_topic'),
    Topic('~/<finger>/regrasp', String, COMMAND_QOS, 'out',
          'the reason, once when a regrasp starts'),
    Topic('/diagnostics', DiagnosticArray, STREAM_QOS, 'out',
          'one status per finger (`grasp_state_guard: <finger>`, `hardware_id` its command '
          "topic): the decision's reason, "
          'WARN while it regrasps or holds for a STALE or silent monitor, or is disabled '
          '(logging only), OK otherwise; its command, target and the outcome as values; '
          'every second and on each change of decision'),
)

#: The Robotiq bridge's topics (``grasp_state_robotiq``, :mod:`~grasp_state_monitor.ros.robotiq`).
BRIDGE_TOPICS: tuple[Topic, ...] = (
    Topic('joint_states', JointState, STREAM_QOS, 'out',
          'the driver joint alone (`joint`, rad) from gPO through the position map, its '
          'velocity (rad/s) over `velocity_window`, its effort (N m) from gCU through the '
          'current map (empty without one); no mimic joints', 'joint_states_topic'),
    Topic('/diagnostics', DiagnosticArray, STREAM_QOS, 'out',
          'the link and the gripper: STALE while disconnected, ERROR on gFLT (named) or '
          'another master, WARN while activating or after a refused or malformed reply; at '
          '`diagnostics_rate` and on each change'),
    Topic(_named_by(_GUARD_DEFAULTS, '<finger>.command_topic'), Float64MultiArray,
          COMMAND_QOS, 'in',
          "the guard's effort command; the finger's value (by the layout's label) becomes "
          'rFR through the inverse force map, clamped to it', 'command_topic'),
    Topic('<guard>/<finger>/regrasp', String, COMMAND_QOS, 'in',
          "the guard's regrasp: open to `regrasp_position`, wait until stopped, close again "
          'with the force in use'),
)
