"""Where does a grasp of a planar finger end up? The exact prediction of one distal-only state.

:func:`predict_planar` is :func:`~grasp_state_monitor.core.prediction.predict` for a
:class:`~grasp_state_monitor.core.planar.PlanarFinger`: the state marches (theta1, theta2)
along its contact trajectory (:mod:`~grasp_state_monitor.core.planar_sliding`) and the end is
named in the :class:`~grasp_state_monitor.core.outcome.Outcome` vocabulary, with two outcomes
of the transmission: ``STABLE_TRANSMISSION_STOP`` and ``STABLE_INPUT_LIMIT``.

Units: m, rad, N m.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.planar_sliding import (
    EVENT_INPUT_LIMIT,
    EVENT_STOP,
    planar_march,
    PlanarMarch,
)
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.core.sliding import event_outcome

__all__ = ['planar_outcome', 'predict_planar']

_TRANSMISSION_OUTCOME = {
    EVENT_STOP: Outcome.STABLE_TRANSMISSION_STOP,
    EVENT_INPUT_LIMIT: Outcome.STABLE_INPUT_LIMIT,
}


def planar_outcome(march: PlanarMarch) -> Outcome:
    """Name the end of a planar slide (the events of the transmission included)."""
    if march.event in _TRANSMISSION_OUTCOME:
        return _TRANSMISSION_OUTCOME[march.event]
    return event_outcome(march.event, march.theta2_direction)


def predict_planar(finger: PlanarFinger, theta1: float, k2: float, theta2: float,
                   torque: float | None = None, radius: float = 0.0) -> Prediction:
    """Predict the end of a distal-only state of a planar finger.

    Args:
        finger: The planar finger.
        theta1: Proximal joint angle (rad), the paper's convention.
        k2: Distal contact location along the distal contact surface (m), in (0, l2].
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta on the input (N m); the configured Ta if None.
        radius: Radius of a circular object (m); 0 for a point.

    Raises:
        ValueError: if a value is not finite or k2 is outside (0, l2].
    """
    values = (float(theta1), float(k2), float(theta2))
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f'grasp state must be finite (got theta1, k2, theta2 = {values})')
    if not 0.0 < values[1] <= finger.l2 * (1 + 1e-9):
        raise ValueError(f'k2 = {values[1]:.6g} lies outside the distal phalanx '
                         f'(0, {finger.l2:g}]')
    m = planar_march(finger, *values, torque=torque, radius=radius)
    return Prediction(planar_outcome(m), m.final_k2, m.final_theta2, m.travel,
                      m.theta1_direction, m.theta2_direction)
