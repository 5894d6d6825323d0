"""Command-line tools of grasp_state_monitor, installed as console scripts (see setup.py).

For example, ``grasp-state-plane`` (:mod:`~grasp_state_monitor.cli.plane`) computes a
finger's grasp-state plane from a parameter file and exports it as CSV, PNG or a JSON summary.
"""
