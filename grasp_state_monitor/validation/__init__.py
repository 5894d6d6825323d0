"""Validation of the core against physics that it does not share: real grippers in MuJoCo.

:mod:`~grasp_state_monitor.validation.robotiq`: the Robotiq 2F-85 agreement catalogue.
:mod:`~grasp_state_monitor.validation.tsf85`: the 2F-85 with TSF-85 pads, true against estimated.
:mod:`~grasp_state_monitor.validation.pads_balance`: the pad's force where the two pads meet.
"""
