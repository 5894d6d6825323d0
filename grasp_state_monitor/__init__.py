"""Grasp-state plane analysis and live supervision of two-phalanx underactuated fingers.

Implements L. Birglen and C. M. Gosselin, "Grasp-state plane analysis of two-phalanx
underactuated fingers", Mechanism and Machine Theory, 2006.

The package is built in floors; a module imports only from its own floor or the ones below:

0. :mod:`~grasp_state_monitor.errors`: the exception types;
   :mod:`~grasp_state_monitor.conventions`: definitions shared by floors that must not import
   each other (the rule of a lost object, for the analysis and the MuJoCo judge);
1. :mod:`~grasp_state_monitor.core`: the paper, numpy only (finger, transmission, statics,
   sliding, line contact, prediction, plane, advisor, outcome, contact shape);
2. :mod:`~grasp_state_monitor.supervision`: the ROS-free runtime shared by the node and the
   replay (settings, the parameter reader, the finger supervisor, reports, analysis);
3. :mod:`~grasp_state_monitor.bags` (rosbags), :mod:`~grasp_state_monitor.viz` (figures) and
   :mod:`~grasp_state_monitor.sim` (MuJoCo, independent of the core);
4. :mod:`~grasp_state_monitor.replay` (offline bag analysis, files) and
   :mod:`~grasp_state_monitor.ros` (the rclpy node, loopback DDS, the bag player);
5. :mod:`~grasp_state_monitor.demo`: the live demonstration (scripted finger, MuJoCo runs);
6. :mod:`~grasp_state_monitor.cli`: the command-line tools (parsing and exit codes).

This module re-exports the core's main types. It imports them on first use (PEP 562), so that
importing a lower floor, such as ``grasp_state_monitor.errors``, does not load the core;
``from grasp_state_monitor import Finger`` loads the core (numpy) and nothing else.
"""

from __future__ import annotations

import importlib
from typing import Any, TYPE_CHECKING

from grasp_state_monitor.errors import FingerConfigError, GraspStateError

if TYPE_CHECKING:
    from grasp_state_monitor.core.march.prediction import predict, predict_grasp, Prediction
    from grasp_state_monitor.core.model.contact import ContactShape
    from grasp_state_monitor.core.model.finger import Finger
    from grasp_state_monitor.core.outcome import Outcome
    from grasp_state_monitor.core.plane.plane import GraspPlane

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

#: The module of each name re-exported from the core, imported when the name is first used.
_CORE_EXPORTS = {
    'ContactShape': 'grasp_state_monitor.core.model.contact',
    'Finger': 'grasp_state_monitor.core.model.finger',
    'GraspPlane': 'grasp_state_monitor.core.plane.plane',
    'Outcome': 'grasp_state_monitor.core.outcome',
    'Prediction': 'grasp_state_monitor.core.march.prediction',
    'predict': 'grasp_state_monitor.core.march.prediction',
    'predict_grasp': 'grasp_state_monitor.core.march.prediction',
}


def __getattr__(name: str) -> Any:
    """Import a re-exported core name on first use (PEP 562) and keep it in the module."""
    module = _CORE_EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the module's names, the lazily imported ones included."""
    return sorted(set(globals()) | set(__all__))
