"""Write rosbag2 bags (sqlite3 or mcap) with rosbags and the ROS 2 Jazzy typestore.

Two levels:

* ``write_messages``: any ``(topic, msgtype, timestamp_ns, message)`` tuples, with the
  message built from the typestore (e.g. with ``joint_state``, ``point_stamped``,
  ``clock``); a replay tool can write a node's outputs with it.
* ``write_bag``: a simulated run's samples as the monitor node subscribes to them:
  ``/joint_states`` (sensor_msgs/msg/JointState), ``/<finger>/contact/proximal`` and
  ``/<finger>/contact/distal`` (geometry_msgs/msg/PointStamped, point.x = contact location
  from the phalanx's joint in config units, NaN = no contact, frame_id
  ``<finger>_proximal_link`` / ``<finger>_distal_link``) and ``/clock``
  (rosgraph_msgs/msg/Clock), all at the sample rate.  Stamps are simulation time plus
  ``EPOCH_NS`` (1 s) so that no stamp is zero.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from grasp_state_monitor.bags.mcap import write_crcs
from grasp_state_monitor.bags.reader import BagError
import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from rosbags.typesys.store import Typestore

__all__ = [
    'EPOCH_NS',
    'STORAGES',
    'BagWriteError',
    'clock',
    'imu_message',
    'jazzy_typestore',
    'joint_state',
    'point_stamped',
    'pressure_image',
    'samples_to_messages',
    'stamp',
    'write_bag',
    'write_ground_truth',
    'write_messages',
]

#: Offset (ns) added to simulation time for header and bag stamps.
EPOCH_NS = 1_000_000_000

#: Storage names accepted by the writers.
STORAGES = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}

JOINT_STATE = 'sensor_msgs/msg/JointState'
POINT_STAMPED = 'geometry_msgs/msg/PointStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'
IMAGE = 'sensor_msgs/msg/Image'
IMU = 'sensor_msgs/msg/Imu'

_TYPESTORE: Typestore | None = None


class BagWriteError(BagError, ValueError):
    """A bag or ground-truth file cannot be written; the message names the cause."""


def jazzy_typestore() -> Typestore:
    """Return the (cached) ROS 2 Jazzy typestore."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def stamp(timestamp_ns: int, typestore: Typestore | None = None) -> Any:
    """Return a builtin_interfaces/msg/Time for a timestamp in nanoseconds."""
    ts = typestore or jazzy_typestore()
    sec, nanosec = divmod(int(timestamp_ns), 1_000_000_000)
    return ts.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)


def _header(timestamp_ns: int, frame_id: str, ts: Typestore) -> Any:
    """Return a std_msgs/msg/Header."""
    return ts.types['std_msgs/msg/Header'](stamp=stamp(timestamp_ns, ts), frame_id=frame_id)


def joint_state(timestamp_ns: int, names: Sequence[str], position: Sequence[float],
                velocity: Sequence[float], effort: Sequence[float], frame_id: str = '',
                typestore: Typestore | None = None) -> Any:
    """Build a sensor_msgs/msg/JointState (rad, rad/s, N m).

    Args:
        timestamp_ns: Header stamp (ns).
        names: Joint names.
        position: Positions (rad), one per name.
        velocity: Velocities (rad/s), one per name, or none (a driver that reports none).
        effort: Efforts (N m), one per name (NaN: not measured), or none.
        frame_id: Header frame.
        typestore: Typestore (default: ROS 2 Jazzy).

    Raises:
        BagWriteError: The arrays do not match the names.
    """
    ts = typestore or jazzy_typestore()
    arrays = [np.asarray(a, dtype=np.float64) for a in (position, velocity, effort)]
    if arrays[0].shape != (len(names),) or any(
            a.shape not in ((len(names),), (0,)) for a in arrays[1:]):
        raise BagWriteError('joint_state: position must have one entry per name '
                            f'({len(names)}), velocity and effort one each or none')
    return ts.types[JOINT_STATE](header=_header(timestamp_ns, frame_id, ts), name=list(names),
                                 position=arrays[0], velocity=arrays[1], effort=arrays[2])


def point_stamped(timestamp_ns: int, frame_id: str, x: float, y: float = 0.0, z: float = 0.0,
                  typestore: Typestore | None = None) -> Any:
    """Build a geometry_msgs/msg/PointStamped."""
    ts = typestore or jazzy_typestore()
    point = ts.types['geometry_msgs/msg/Point'](x=float(x), y=float(y), z=float(z))
    return ts.types[POINT_STAMPED](header=_header(timestamp_ns, frame_id, ts), point=point)


def pressure_image(timestamp_ns: int, frame: Any, frame_id: str = '',
                   typestore: Typestore | None = None) -> Any:
    """Build a tactile pad's sensor_msgs/msg/Image: ``mono16``, little-endian, mN per taxel.

    ``frame`` is the ``(rows, columns)`` array of taxel counts (row 0 at the pad's inner end).
    """
    ts = typestore or jazzy_typestore()
    counts = np.asarray(frame).astype('<u2')
    rows, cols = counts.shape
    return ts.types[IMAGE](header=_header(timestamp_ns, frame_id, ts), height=rows,
                           width=cols, encoding='mono16', is_bigendian=0, step=2 * cols,
                           data=np.frombuffer(counts.tobytes(), dtype=np.uint8))


def imu_message(timestamp_ns: int, angular_velocity: Sequence[float],
                linear_acceleration: Sequence[float], frame_id: str = '',
                typestore: Typestore | None = None) -> Any:
    """Build a tactile pad IMU's sensor_msgs/msg/Imu: rad/s and m/s^2, no orientation.

    The orientation is not estimated (its covariance's first element is -1, as REP 145
    says for an IMU without one); the other covariances are unknown (zeros).
    """
    ts = typestore or jazzy_typestore()
    vector = ts.types['geometry_msgs/msg/Vector3']
    w = [float(v) for v in angular_velocity]
    a = [float(v) for v in linear_acceleration]
    orientation_covariance = np.zeros(9)
    orientation_covariance[0] = -1.0
    return ts.types[IMU](
        header=_header(timestamp_ns, frame_id, ts),
        orientation=ts.types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=orientation_covariance,
        angular_velocity=vector(x=w[0], y=w[1], z=w[2]), angular_velocity_covariance=np.zeros(9),
        linear_acceleration=vector(x=a[0], y=a[1], z=a[2]),
        linear_acceleration_covariance=np.zeros(9))


def clock(timestamp_ns: int, typestore: Typestore | None = None) -> Any:
    """Build a rosgraph_msgs/msg/Clock."""
    ts = typestore or jazzy_typestore()
    return ts.types[CLOCK](clock=stamp(timestamp_ns, ts))


def write_messages(path: str | Path, messages: Iterable[tuple[str, str, int, Any]], *,
                   storage: str = 'sqlite3',
                   typestore: Typestore | None = None) -> dict[str, int]:
    """Write ``(topic, msgtype, timestamp_ns, message)`` tuples to a new rosbag2 bag.

    Connections are created on first use of a topic.  Messages are written in the order
    given (give them in time order). An mcap file gets the CRC-32 of its chunks and data
    section, as rosbag2 writes them.

    Args:
        path: Bag directory to create (must not exist).
        messages: The messages; ``message`` is a typestore object of ``msgtype``.
        storage: 'sqlite3' or 'mcap'.
        typestore: Typestore (default: ROS 2 Jazzy).

    Returns:
        Number of messages written per topic.

    Raises:
        BagWriteError: Unknown storage, existing path, a topic reused with another type,
            an unknown type or a message that does not serialize.
    """
    if storage not in STORAGES:
        raise BagWriteError(f'storage: unknown storage {storage!r} '
                            f'(expected one of {", ".join(STORAGES)})')
    path = Path(path)
    if path.exists():
        raise BagWriteError(f'{path}: bag path already exists')
    ts = typestore or jazzy_typestore()
    counts: dict[str, int] = {}
    connections: dict[str, tuple[str, Any]] = {}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
            for topic, msgtype, timestamp_ns, message in messages:
                known = connections.get(topic)
                if known is None:
                    if msgtype not in ts.types:
                        raise BagWriteError(f'{topic}: unknown message type {msgtype!r}')
                    known = (msgtype, writer.add_connection(topic, msgtype, typestore=ts))
                    connections[topic] = known
                elif known[0] != msgtype:
                    raise BagWriteError(f'{topic}: type {msgtype!r} differs from the '
                                        f'connection type {known[0]!r}')
                try:
                    data = ts.serialize_cdr(message, msgtype)
                except Exception as exc:
                    raise BagWriteError(f'{topic}: cannot serialize {msgtype}: {exc}') from exc
                writer.write(known[1], int(timestamp_ns), data)
                counts[topic] = counts.get(topic, 0) + 1
        for file in path.glob('*.mcap'):
            write_crcs(file)          # rosbags leaves them at 0 (no CRC); rosbag2 writes them
    except OSError as exc:
        raise BagWriteError(f'{path}: {exc}') from exc
    return counts


def samples_to_messages(samples: Any, *, finger: str = 'finger',
                        include_actuator: bool = True, epoch_ns: int = EPOCH_NS,
                        typestore: Typestore | None = None
                        ) -> Iterator[tuple[str, str, int, Any]]:
    """Yield the bag messages of a run's samples, in time order.

    Joint names are ``<finger>_joint_1``, ``<finger>_joint_2`` and, with
    ``include_actuator``, ``<finger>_actuator`` whose effort is Ta (the finger joints'
    effort is NaN: not measured), unless the samples name them (``joint_names``, ``frames``
    and ``finger`` of a gripper run, e.g. the Menagerie 2F-85's ``right_spring_link_joint``,
    ``right_follower_joint``, ``right_driver_joint``, topics ``/right/contact/...``).
    Dropped samples (``*_valid`` False) are skipped; ``/clock`` is always written.

    Args:
        samples: A ``grasp_state_monitor.sim.simulate.Samples``.
        finger: Finger name (topic, joint and frame prefix).
        include_actuator: Add the actuator joint to /joint_states.
        epoch_ns: Offset (ns) added to simulation time.
        typestore: Typestore (default: ROS 2 Jazzy).

    Yields:
        (topic, msgtype, timestamp_ns, message).
    """
    ts = typestore or jazzy_typestore()
    finger = getattr(samples, 'finger', None) or finger
    names = list(getattr(samples, 'joint_names', None)
                 or (f'{finger}_joint_1', f'{finger}_joint_2', f'{finger}_actuator'))
    if not include_actuator:
        names = names[:2]
    prox_topic, dist_topic = f'/{finger}/contact/proximal', f'/{finger}/contact/distal'
    prox_frame, dist_frame = (getattr(samples, 'frames', None)
                              or (f'{finger}_proximal_link', f'{finger}_distal_link'))
    nan = math.nan
    for i in range(len(samples.t)):
        t_ns = epoch_ns + round(float(samples.t[i]) * 1e9)
        yield '/clock', CLOCK, t_ns, clock(t_ns, ts)
        if samples.joint_valid[i]:
            pos = [samples.theta1[i], samples.theta2[i]]
            vel = [samples.omega1[i], samples.omega2[i]]
            eff = [nan, nan]
            if include_actuator:
                pos.append(samples.actuator_position[i])
                vel.append(samples.actuator_velocity[i])
                eff.append(samples.effort[i])
            yield '/joint_states', JOINT_STATE, t_ns, joint_state(t_ns, names, pos, vel, eff,
                                                                  typestore=ts)
        if samples.proximal_valid[i]:
            yield prox_topic, POINT_STAMPED, t_ns, point_stamped(t_ns, prox_frame,
                                                                 samples.k1[i], typestore=ts)
        if samples.distal_valid[i]:
            yield dist_topic, POINT_STAMPED, t_ns, point_stamped(t_ns, dist_frame,
                                                                 samples.k2[i], typestore=ts)


def write_bag(samples: Any, path: str | Path, storage: str = 'sqlite3',
              finger: str = 'finger', *, include_actuator: bool = True) -> dict[str, int]:
    """Write a run's samples as a rosbag2 bag (see ``samples_to_messages``).

    Args:
        samples: A ``grasp_state_monitor.sim.simulate.Samples``.
        path: Bag directory to create (must not exist).
        storage: 'sqlite3' or 'mcap'.
        finger: Finger name (topic, joint and frame prefix).
        include_actuator: Add the actuator joint (effort = Ta) to /joint_states.

    Returns:
        Number of messages written per topic.

    Raises:
        BagWriteError: See ``write_messages``.
    """
    return write_messages(path, samples_to_messages(samples, finger=finger,
                                                    include_actuator=include_actuator),
                          storage=storage)


def write_ground_truth(truth: Any, path: str | Path) -> Path:
    """Write a run's ground truth as JSON (NaN and inf written as null).

    Times in the truth are simulation seconds since the start; the file also records
    ``bag_epoch_ns`` (EPOCH_NS), the offset of the bag stamps written by ``write_bag``.

    Args:
        truth: A ``GroundTruth`` (anything with ``to_mapping()``), a dataclass or a mapping.
        path: File to write, or an existing directory (-> ``path/ground_truth.json``).

    Returns:
        The file written.

    Raises:
        BagWriteError: The truth is not serializable or the file cannot be written.
    """
    if hasattr(truth, 'to_mapping'):
        data = truth.to_mapping()
    elif dataclasses.is_dataclass(truth) and not isinstance(truth, type):
        data = dataclasses.asdict(truth)
    elif isinstance(truth, Mapping):
        data = dict(truth)
    else:
        raise BagWriteError(f'truth: expected GroundTruth or a mapping, got '
                            f'{type(truth).__name__}')
    data.setdefault('bag_epoch_ns', EPOCH_NS)
    path = Path(path)
    if path.is_dir():
        path = path / 'ground_truth.json'
    try:
        text = json.dumps(_finite(data), indent=2, sort_keys=False, allow_nan=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + '\n', encoding='utf-8')
    except (TypeError, ValueError) as exc:
        raise BagWriteError(f'{path}: ground truth is not JSON-serializable: {exc}') from exc
    except OSError as exc:
        raise BagWriteError(f'{path}: {exc}') from exc
    return path


def _finite(value: Any) -> Any:
    """Replace NaN/inf by None and numpy scalars/arrays by builtins, recursively."""
    if isinstance(value, Mapping):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, np.ndarray):
        return _finite(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
