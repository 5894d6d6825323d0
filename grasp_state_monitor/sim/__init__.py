"""MuJoCo ground truth for the grasp-state monitor: models, runs and named scenarios.

The simulator reads the finger 'model' mapping with its own parser and never imports the
numerical core, so that its outcomes are an independent check of the equations.

* :mod:`~grasp_state_monitor.sim.mjcf`: mapping parser and MJCF builder;
* :mod:`~grasp_state_monitor.sim.simulate`: run a scenario, sample it, judge its outcome;
* :mod:`~grasp_state_monitor.sim.scenarios`: the catalogue of named scenarios.
"""

from grasp_state_monitor.sim.mjcf import ObjectPose, SimConfigError, SimFinger, SimObject
from grasp_state_monitor.sim.scenarios import (
    CATALOGUE,
    circle_pose_for_two_contact,
    finger_model,
    FINGERS,
    get_scenario,
    scenario_names,
)
from grasp_state_monitor.sim.simulate import (
    ClosingStart,
    Command,
    Controller,
    DistalStart,
    GroundTruth,
    measure_joint_torques,
    OUTCOMES,
    Samples,
    Scenario,
    SimResult,
    simulate,
)

__all__ = [
    'CATALOGUE',
    'FINGERS',
    'OUTCOMES',
    'ClosingStart',
    'Command',
    'Controller',
    'DistalStart',
    'GroundTruth',
    'ObjectPose',
    'Samples',
    'Scenario',
    'SimConfigError',
    'SimFinger',
    'SimObject',
    'SimResult',
    'circle_pose_for_two_contact',
    'finger_model',
    'get_scenario',
    'measure_joint_torques',
    'scenario_names',
    'simulate',
]
