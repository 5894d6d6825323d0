"""rosbag2 recording of simulated runs and of node outputs (rosbags, ROS 2 Jazzy types)."""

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

__all__ = [
    'EPOCH_NS',
    'STORAGES',
    'BagWriteError',
    'clock',
    'joint_state',
    'point_stamped',
    'samples_to_messages',
    'write_bag',
    'write_ground_truth',
    'write_messages',
]
