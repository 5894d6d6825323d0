"""The paper's analysis, numpy only: finger, statics, sliding, prediction, plane, advisor.

:mod:`~grasp_state_monitor.core.planar` generalises the finger to any planar two-phalanx
finger (a crank off the proximal axis, springs at both joints, offset pads, stops).

Floor 1 of the package (above :mod:`grasp_state_monitor.errors`): it imports numpy and
nothing of ROS, rosbags, matplotlib or MuJoCo. Every function that implements an equation
of Birglen and Gosselin (2006) cites it; SI units and radians at every interface.
"""
