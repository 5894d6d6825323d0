"""Offline replay of recorded bags through the supervisor, with its files.

Floor 4 of the package, beside :mod:`grasp_state_monitor.ros`: it reads bags with
:mod:`grasp_state_monitor.bags`, runs them through :mod:`grasp_state_monitor.supervision` and
writes ``timeline.csv``, ``summary.json`` and ``report.png`` (:mod:`grasp_state_monitor.viz`).
No rclpy.
"""
