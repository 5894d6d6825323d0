"""Where does a grasp of a planar finger end up? The exact prediction of one distal-only state.

:func:`predict_planar` is :func:`~grasp_state_monitor.core.prediction.predict` for a
:class:`~grasp_state_monitor.core.planar.PlanarFinger`: the state marches (theta1, theta2)
along its contact trajectory (:mod:`~grasp_state_monitor.core.planar_sliding`) and the end is
named in the :class:`~grasp_state_monitor.core.outcome.Outcome` vocabulary, with two outcomes
of the transmission: ``STABLE_TRANSMISSION_STOP`` and ``STABLE_INPUT_LIMIT``. A slide that
reaches the input's travel limit rests there (``STABLE_INPUT_LIMIT``) or, where the locked
finger's springs pull it off the object, ends ``DISTAL_CONTACT_LOST`` (derivation in
:mod:`~grasp_state_monitor.core.planar_sliding`). The march is the fast one of
:mod:`~grasp_state_monitor.core.planar_kernel` (about 1/100 of the reference's time, the
same answers; test/core/test_planar_kernel.py).

Units: m, rad, N m.
"""

from __future__ import annotations

import dataclasses
import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.planar_kernel import prepared
from grasp_state_monitor.core.planar_sliding import (
    EVENT_INPUT_LIMIT,
    EVENT_STOP,
    input_limit_end,
    PlanarMarch,
)
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.core.sliding import EVENT_BASE, event_outcome

__all__ = ['planar_march_fast', 'planar_outcome', 'predict_planar']

_TRANSMISSION_OUTCOME = {
    EVENT_STOP: Outcome.STABLE_TRANSMISSION_STOP,
    EVENT_INPUT_LIMIT: Outcome.STABLE_INPUT_LIMIT,
}


def planar_outcome(march: PlanarMarch, finger: PlanarFinger | None = None) -> Outcome:
    """Name the end of a planar slide (the events of the transmission included).

    A contact that reaches the distal joint (k2 = 0) rests on both phalanges, as for the
    paper's finger; one that slides below the start of a distal surface that begins further
    out (``ContactSurface.start > 0``, the 2F-85's pad) leaves it: ``DISTAL_CONTACT_LOST``.
    """
    if march.event in _TRANSMISSION_OUTCOME:
        return _TRANSMISSION_OUTCOME[march.event]
    if march.event == EVENT_BASE and finger is not None and finger.distal_surface.start > 0:
        return Outcome.DISTAL_CONTACT_LOST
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
    m = planar_march_fast(finger, *values, torque=torque, radius=radius)
    return Prediction(planar_outcome(m, finger), m.final_k2, m.final_theta2, m.travel,
                      m.theta1_direction, m.theta2_direction)


def planar_march_fast(finger: PlanarFinger, theta1: float, k2: float, theta2: float,
                      torque: float | None = None, radius: float = 0.0) -> PlanarMarch:
    """:func:`~grasp_state_monitor.core.planar_sliding.planar_march`, fast.

    The slide of :mod:`~grasp_state_monitor.core.planar_kernel` with its end on the input
    limit resolved by :func:`~grasp_state_monitor.core.planar_sliding.input_limit_end`;
    arguments and result as the reference's (rad, m, N m).
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    kernel = prepared(finger)
    m = PlanarMarch(*kernel.march(float(theta1), float(k2), float(theta2), ta, float(radius)))
    if m.event != EVENT_INPUT_LIMIT:
        return m
    state = (m.final_theta1, m.final_k2, m.final_theta2)
    event = input_limit_end(finger, ta, *state,
                            transmission=kernel.transmission_at(state[0], state[2]))
    return m if event == m.event else dataclasses.replace(m, event=event)
