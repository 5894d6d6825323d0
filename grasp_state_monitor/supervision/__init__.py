"""The ROS-free runtime: settings, the parameter reader and the supervisor of a hand.

Floor 2 of the package: it imports :mod:`grasp_state_monitor.core` (and PyYAML for parameter
files), never rclpy or rosbags. The live node and the offline replay both drive it, so each
decision (staleness, the join by stamp, level, outcome, wording) is made here only.
"""
