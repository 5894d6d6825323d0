"""The live demonstration: the monitor node on a MuJoCo scenario's bag or a scripted finger.

Floor 5 of the package, above :mod:`grasp_state_monitor.ros` and below
:mod:`grasp_state_monitor.cli`:

* :mod:`~grasp_state_monitor.demo.scripted`: the scripted finger (ROS-free, the core only);
* :mod:`~grasp_state_monitor.demo.scenario`: the files of a MuJoCo scenario run (bag, ground
  truth, parameter file);
* :mod:`~grasp_state_monitor.demo.console`: the terminal (changes, plane images, verdict);
* :mod:`~grasp_state_monitor.demo.run`: the runs, with the node in this process over DDS.

Nothing is imported here, so that the scripted finger loads without rclpy.
"""

__all__: list[str] = []
