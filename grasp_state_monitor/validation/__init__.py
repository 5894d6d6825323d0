"""Validation of the core against physics that it does not share: real grippers in MuJoCo.

:mod:`~grasp_state_monitor.validation.robotiq`: the Robotiq 2F-85 agreement catalogue.
"""
