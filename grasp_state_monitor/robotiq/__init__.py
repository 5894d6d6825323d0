"""The 2F-85 bridge's ROS-free parts: maps, link, requests, driver joint, health, parameters.

The node :mod:`grasp_state_monitor.ros.robotiq` drives them:

* :mod:`~grasp_state_monitor.robotiq.maps`: register counts <-> SI values, as tables;
* :mod:`~grasp_state_monitor.robotiq.link`: ``pyrobotiqgripper`` over serial or
  RTU-over-TCP, its failures as error kinds, the lock file against a second bridge;
* :mod:`~grasp_state_monitor.robotiq.commands`: the guard's commands as register requests,
  the regrasp sequence, the write slots;
* :mod:`~grasp_state_monitor.robotiq.joint`: the driver joint of ``/joint_states``;
* :mod:`~grasp_state_monitor.robotiq.health`: the ``/diagnostics`` status;
* :mod:`~grasp_state_monitor.robotiq.settings`: the parameter table.
"""

__all__: list[str] = []
