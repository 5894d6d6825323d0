"""The paper's analysis, numpy and numba only: one finger model, one compiled march, the plane.

* :mod:`~grasp_state_monitor.core.model`: the finger (the paper's description and the
  general planar finger it is one case of), its transmission, contact shapes and
  trajectories, and the statics (paper eq. 1-2, 6, 15);
* :mod:`~grasp_state_monitor.core.march`: the compiled march of a sliding state to its end
  (paper sect. 4.1, 4.3) and the predictions built on it;
* :mod:`~grasp_state_monitor.core.plane`: the grasp-state plane (paper Figs. 5, 9-12) of any
  finger, the theta1 slices of those whose answers depend on theta1;
* :mod:`~grasp_state_monitor.core.advice`: what to do and when: the advisor's search, the
  time to event of the damped slide, the loss probability under sensor noise.

:mod:`~grasp_state_monitor.core.outcome` is the vocabulary they share.

Floor 1 of the package (above :mod:`grasp_state_monitor.errors`), in four steps that import
only the steps below them (model, march, plane, advice): nothing of ROS, rosbags, matplotlib
or MuJoCo. Every function that implements an equation of Birglen and Gosselin (2006) cites
it; SI units and radians at every interface.
"""
