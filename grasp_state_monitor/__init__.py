"""Grasp-state plane analysis and live supervision of two-phalanx underactuated fingers.

Implements L. Birglen and C. M. Gosselin, "Grasp-state plane analysis of two-phalanx
underactuated fingers", Mechanism and Machine Theory, 2006.

The top-level package is the ROS-free numerical core (numpy only):

* :mod:`~grasp_state_monitor.finger` and :mod:`~grasp_state_monitor.transmission`: the finger
  description and its validation;
* :mod:`~grasp_state_monitor.statics`: contact forces, equilibrium locus, degeneracy;
* :mod:`~grasp_state_monitor.sliding`: contact trajectories and the direction of sliding;
* :mod:`~grasp_state_monitor.line_contact`: the line-contact rules;
* :mod:`~grasp_state_monitor.prediction`: the outcome of one live state;
* :mod:`~grasp_state_monitor.plane`: the precomputed plane with O(1) lookup and disk cache;
* :mod:`~grasp_state_monitor.advisor`: actuator-torque and spring recommendations.

The ROS adapters (``node``, ``bags``, ``cli``) import rclpy or rosbags only when used.
"""

from grasp_state_monitor.contact import ContactShape
from grasp_state_monitor.errors import FingerConfigError, GraspStateError
from grasp_state_monitor.finger import Finger
from grasp_state_monitor.outcome import Outcome
from grasp_state_monitor.plane import GraspPlane
from grasp_state_monitor.prediction import predict, predict_grasp, Prediction

__all__ = [
    'ContactShape',
    'Finger',
    'FingerConfigError',
    'GraspPlane',
    'GraspStateError',
    'Outcome',
    'Prediction',
    'predict',
    'predict_grasp',
]

__version__ = '0.1.0'
