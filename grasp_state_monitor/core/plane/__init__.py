"""The grasp-state plane of any finger (paper Figs. 5, 9-12).

:class:`~grasp_state_monitor.core.plane.plane.GraspPlane` is the raster over (k2, theta2)
with its curves; :mod:`~grasp_state_monitor.core.plane.classify` names the outcome of every
cell (from a table of trajectories when no answer depends on theta1, else by the compiled
march of each cell); :mod:`~grasp_state_monitor.core.plane.slices` gives the theta1 slices of
a finger whose answers depend on theta1.
"""

__all__: list[str] = []
