"""Inputs of the supervisor as plain data: joint states, contacts, and rejected samples.

The node converts its messages into these records, the replay its bag messages; neither
needs rclpy here. Units: rad, rad/s, N m, m (or the finger's length unit), s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

__all__ = ['PROBLEM_KINDS', 'ContactRecord', 'ImuRecord', 'InputProblem', 'JointStateRecord',
           'TactileRecord']

#: Kinds of input problem, as counted in the ``inputs`` status.
PROBLEM_KINDS = ('non_finite', 'missing_joint', 'unequal_arrays', 'contact_out_of_range',
                 'frame_mismatch', 'non_monotonic', 'joint_out_of_range', 'future_stamp',
                 'bad_frame', 'saturated', 'two_contacts', 'duplicate_joint')


@dataclass(frozen=True)
class JointStateRecord:
    """A sensor_msgs/JointState as plain data.

    Attributes:
        names: Joint names.
        positions: Joint positions (rad), one per name.
        velocities: Joint velocities (rad/s), one per name or empty.
        efforts: Joint efforts (N m), one per name or empty.
        stamp_s: Header stamp (s).
    """

    names: Sequence[str]
    positions: Sequence[float]
    velocities: Sequence[float] = ()
    efforts: Sequence[float] = ()
    stamp_s: float = 0.0


@dataclass(frozen=True)
class ContactRecord:
    """A geometry_msgs/PointStamped contact sample as plain data.

    Attributes:
        stamp_s: Header stamp (s).
        x: Contact location along the phalanx from its own joint (m); NaN = no contact.
        frame_id: Header frame id; '' is accepted for any phalanx.
    """

    stamp_s: float
    x: float
    frame_id: str = ''


class TactileRecord(NamedTuple):
    """A tactile pad's sensor_msgs/Image pressure frame as plain data (a named tuple).

    Attributes:
        stamp_s: Header stamp (s).
        height: Image rows (taxel rows along the pad).
        width: Image columns (taxels across the pad).
        encoding: Image encoding ('mono16').
        is_bigendian: Whether the 16-bit values are big-endian.
        step: Bytes per image row.
        data: The taxel values, row-major (mN each, by the convention).
        frame_id: Header frame id.
    """

    stamp_s: float
    height: int
    width: int
    encoding: str
    is_bigendian: bool
    step: int
    data: bytes
    frame_id: str = ''


class ImuRecord(NamedTuple):
    """A tactile pad's sensor_msgs/Imu sample as plain data (a named tuple).

    Attributes:
        stamp_s: Header stamp (s).
        angular_velocity: The gyroscope's (x, y, z) in the IMU's frame (rad/s).
        linear_acceleration: The accelerometer's (x, y, z) (m/s^2).
        frame_id: Header frame id.
    """

    stamp_s: float
    angular_velocity: tuple[float, float, float]
    linear_acceleration: tuple[float, float, float]
    frame_id: str = ''


@dataclass(frozen=True)
class InputProblem:
    """A rejected input sample.

    Attributes:
        kind: One of :data:`PROBLEM_KINDS`.
        source: Where it came from: 'joint_states' or the contact topic.
        message: What is wrong, in words.
        finger: The finger concerned, '' if the whole message is bad.
    """

    kind: str
    source: str
    message: str
    finger: str = ''
