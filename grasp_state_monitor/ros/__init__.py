"""The rclpy adapters: the node, DDS on loopback, the run helper, the bag player/recorder.

Floor 4 of the package: the only floor that imports rclpy. It drives
:mod:`grasp_state_monitor.supervision` and converts messages to its records and back.
"""
