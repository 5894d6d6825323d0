"""Figures: the grasp-state plane, the replay report and the node's plane raster.

Floor 3 of the package, beside :mod:`grasp_state_monitor.bags`: it reads
:mod:`grasp_state_monitor.core` and :mod:`grasp_state_monitor.supervision` and imports
matplotlib only where a figure is drawn.
"""
