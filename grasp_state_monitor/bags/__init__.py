"""Bags with rosbags: read the monitor's inputs, record simulated runs and node outputs.

* :mod:`~grasp_state_monitor.bags.reader`: read joint states, contacts and /clock from
  rosbag2 (sqlite3, mcap) and ROS 1 bags (:func:`read_samples`, :class:`TopicMap`);
* :mod:`~grasp_state_monitor.bags.salvage`: recover the readable part of a damaged rosbag2
  bag from its sqlite3 or mcap bytes, and read bags with that fallback and the checks of
  :mod:`~grasp_state_monitor.bags.integrity` (mcap CRCs, metadata message counts)
  (:func:`iter_bag_samples`);
* :mod:`~grasp_state_monitor.bags.mcap`: the records, chunks and CRCs of an mcap file;
* :mod:`~grasp_state_monitor.bags.writer`: write rosbag2 bags (ROS 2 Jazzy types; its names
  are imported here when one is first used, so that reading a bag does not import it);
* :mod:`~grasp_state_monitor.ros.player`: play a bag into a running node over DDS and
  record the node's outputs (imports rclpy when used; not imported here).
"""

from typing import Any, TYPE_CHECKING

from grasp_state_monitor.bags.reader import (
    BagError,
    ClockSample,
    ContactSample,
    JointSample,
    read_samples,
    TopicMap,
)
from grasp_state_monitor.bags.salvage import iter_bag_samples, salvage_messages

if TYPE_CHECKING:
    from grasp_state_monitor.bags.writer import (
        BagWriteError,
        clock,
        EPOCH_NS,
        joint_state,
        point_stamped,
        samples_to_messages,
        STORAGES,
        write_bag,
        write_ground_truth,
        write_messages,
    )

#: The names of :mod:`~grasp_state_monitor.bags.writer`, loaded with it when first used (a
#: reader of bags does not pay for the writer's imports).
_WRITER_NAMES = ('EPOCH_NS', 'STORAGES', 'BagWriteError', 'clock', 'joint_state',
                 'point_stamped', 'samples_to_messages', 'write_bag', 'write_ground_truth',
                 'write_messages')

__all__ = [
    'EPOCH_NS',
    'STORAGES',
    'BagError',
    'BagWriteError',
    'ClockSample',
    'ContactSample',
    'JointSample',
    'TopicMap',
    'clock',
    'iter_bag_samples',
    'joint_state',
    'point_stamped',
    'read_samples',
    'salvage_messages',
    'samples_to_messages',
    'write_bag',
    'write_ground_truth',
    'write_messages',
]


def __getattr__(name: str) -> Any:
    """Return a name of :mod:`~grasp_state_monitor.bags.writer`, importing it when first used."""
    if name in _WRITER_NAMES:
        from grasp_state_monitor.bags import writer

        return getattr(writer, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
