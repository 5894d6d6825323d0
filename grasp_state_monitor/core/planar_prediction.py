"""Where does a grasp of a planar finger end up? The exact prediction of one distal-only state.

:func:`predict_planar` is :func:`~grasp_state_monitor.core.prediction.predict` for a
:class:`~grasp_state_monitor.core.planar.PlanarFinger`: the state marches (theta1, theta2)
along its contact trajectory (:mod:`~grasp_state_monitor.core.planar_sliding`) and the end is
named in the :class:`~grasp_state_monitor.core.outcome.Outcome` vocabulary, with two outcomes
of the transmission: ``STABLE_TRANSMISSION_STOP`` and ``STABLE_INPUT_LIMIT``. A slide that
reaches the input's travel limit rests there (``STABLE_INPUT_LIMIT``) or, where the locked
finger's springs pull it off the object, ends ``DISTAL_CONTACT_LOST`` (derivation in
:mod:`~grasp_state_monitor.core.planar_sliding`). The march is the fast one of
:mod:`~grasp_state_monitor.core.planar_kernel` (about 1/300 of the reference's time, the
same answers; test/core/test_planar_kernel.py).

Units: m, rad, N m.
"""

from __future__ import annotations

import dataclasses
import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.planar_kernel import prepared, PreparedPlanar
from grasp_state_monitor.core.planar_sliding import (
    EVENT_INPUT_LIMIT,
    EVENT_STOP,
    input_limit_end,
    PlanarMarch,
)
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.core.sliding import DC_TOLERANCE, EVENT_BASE, event_outcome

__all__ = ['PHI_TOLERANCE', 'PlanarLivePredictor', 'planar_march_fast', 'planar_outcome',
           'predict_planar']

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
    return _outcome(march.event, march.theta2_direction, finger)


def _outcome(event: int, theta2_direction: int, finger: PlanarFinger | None) -> Outcome:
    """:func:`planar_outcome` of an event code and the sign of d theta2/dt at the end."""
    if event in _TRANSMISSION_OUTCOME:
        return _TRANSMISSION_OUTCOME[event]
    if event == EVENT_BASE and finger is not None and finger.distal_surface.start > 0:
        return Outcome.DISTAL_CONTACT_LOST
    return event_outcome(event, theta2_direction)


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
    th1, k, th2 = _checked_state(finger, theta1, k2, theta2)
    ta = finger.actuator.torque if torque is None else float(torque)
    kernel = prepared(finger)
    fields = kernel.march(th1, k, th2, ta, float(radius))
    event = _resolved_event(finger, kernel, ta, fields)
    return Prediction(_outcome(event, fields[6], finger), *fields[2:])


def _checked_state(finger: PlanarFinger, theta1: float, k2: float,
                   theta2: float) -> tuple[float, float, float]:
    values = (float(theta1), float(k2), float(theta2))
    if not (math.isfinite(values[0]) and math.isfinite(values[1])
            and math.isfinite(values[2])):
        raise ValueError(f'grasp state must be finite (got theta1, k2, theta2 = {values})')
    if not 0.0 < values[1] <= finger.l2 * (1 + 1e-9):
        raise ValueError(f'k2 = {values[1]:.6g} lies outside the distal phalanx '
                         f'(0, {finger.l2:g}]')
    return values


def _prediction(finger: PlanarFinger, m: PlanarMarch) -> Prediction:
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
    return _resolved(finger, kernel, ta,
                     kernel.march(float(theta1), float(k2), float(theta2), ta, float(radius)))


def _resolved(finger: PlanarFinger, kernel: PreparedPlanar, ta: float,
              fields: tuple[int, float, float, float, float, int, int]) -> PlanarMarch:
    """Return the kernel's march (``fields``) with its end on the input limit resolved."""
    m = PlanarMarch(*fields)
    event = _resolved_event(finger, kernel, ta, fields)
    return m if event == m.event else dataclasses.replace(m, event=event)


def _resolved_event(finger: PlanarFinger, kernel: PreparedPlanar, ta: float,
                    fields: tuple[int, float, float, float, float, int, int]) -> int:
    """Return the event of the kernel's march, an end on the input limit resolved."""
    if fields[0] != EVENT_INPUT_LIMIT:
        return fields[0]
    return input_limit_end(finger, ta, *fields[1:4],
                           transmission=kernel.transmission_at(fields[1], fields[3]))


#: Largest change (rad) of a state's phi = theta1 + beta that :class:`PlanarLivePredictor`
#: counts as the kept trajectory's. The states of one slide (object fixed) have one phi to
#: rounding (about 1e-16 rad); a change of phi by delta moves the end by about delta
#: (theta1 = phi - beta), so within 1e-9 rad a reused end stays within the fast march's own
#: agreement with the reference (1e-9, test/core/test_planar_kernel.py), as
#: :data:`~grasp_state_monitor.core.sliding.DC_TOLERANCE` does for dc.
PHI_TOLERANCE = 1e-9


class PlanarLivePredictor:
    """:func:`predict_planar` for the successive distal-only states of one live planar finger.

    During a slide the object is fixed, so the successive states lie on one contact
    trajectory, (dc, phi = theta1 + beta) of :meth:`PlanarFinger.trajectory`, and end at the
    same event. The predictor keeps the last march that slid: the torque, the trajectory,
    the direction of motion (sign of d beta/dt), the start's beta, the end's beta and its
    :class:`PlanarMarch`. A new state is answered from it without marching when the torque
    is the same, ``|dc - dc_kept| <= DC_TOLERANCE (l1 + dc_kept)``, ``|phi - phi_kept| <=``
    :data:`PHI_TOLERANCE`, it moves the same way (same sign of f1), does not start on a
    limit or the stop, and its beta lies between the kept start (inclusive) and the end
    (exclusive) in the direction of motion: the answer is the kept outcome and end state,
    with ``travel = |theta1 - final theta1|``. Every other state (a new torque, another
    trajectory, one past the end or behind the start) is marched afresh and kept if it
    slides. The start test is the march's own, so states at rest are answered exactly as
    :func:`predict_planar` answers them.

    Accuracy: a fresh march from a later state of the slide samples the rest of the same
    trajectory on another grid and locates the same event crossing; the two ends agree to
    the march's accuracy (test/core/test_planar_live.py: along the slides of the 2F-85, the
    same outcomes, ends within 3e-11 rad and relative m).

    Args:
        finger: The planar finger.
        radius: Radius of the circular object at the distal contact (m); 0 for a point.
    """

    __slots__ = ('_kept', 'finger', 'marched', 'radius', 'reused')

    def __init__(self, finger: PlanarFinger, radius: float = 0.0) -> None:
        self.finger = finger
        self.radius = float(radius)
        # (Ta, dc, phi, sb, start beta, end beta, march) of the last slide marched.
        self._kept: tuple[float, float, float, float, float, float, PlanarMarch] | None = None
        #: Number of states answered from the kept march, and number of marches run.
        self.reused = 0
        self.marched = 0

    def reset(self) -> None:
        """Forget the kept march."""
        self._kept = None

    def predict(self, theta1: float, k2: float, theta2: float,
                torque: float | None = None) -> Prediction:
        """Like :func:`predict_planar` with this predictor's finger and radius (rad, m, N m).

        Raises:
            ValueError: if a value is not finite or k2 is outside (0, l2].
        """
        finger = self.finger
        th1, k, th2 = _checked_state(finger, theta1, k2, theta2)
        return _prediction(finger, self.march(th1, k, th2, torque))

    def march(self, theta1: float, k2: float, theta2: float,
              torque: float | None = None) -> PlanarMarch:
        """Return what :func:`planar_march_fast` returns for this state (class docstring)."""
        finger = self.finger
        ta = finger.actuator.torque if torque is None else float(torque)
        kernel = prepared(finger)
        begin = kernel.begin(theta1, k2, theta2, ta, self.radius)
        if len(begin) == 7:   # at rest: the march's own answer
            return _resolved(finger, kernel, ta, begin)
        path, beta0, sb, start, _ = begin
        dc, phi = path[0], path[2]
        kept = self._kept
        if (kept is not None and start == 0 and kept[0] == ta and kept[3] == sb
                and abs(dc - kept[1]) <= DC_TOLERANCE * (finger.l1 + kept[1])
                and abs(phi - kept[2]) <= PHI_TOLERANCE
                and sb * (beta0 - kept[4]) >= 0.0 and sb * (kept[5] - beta0) > 0.0):
            self.reused += 1
            m = kept[6]
            return PlanarMarch(m.event, m.final_theta1, m.final_k2, m.final_theta2,
                               abs(theta1 - m.final_theta1), m.theta1_direction,
                               m.theta2_direction)
        self.marched += 1
        m = _resolved(finger, kernel, ta, kernel.slide(theta1, k2, theta2, begin))
        if start == 0 and m.travel > 0.0:
            self._kept = (ta, dc, phi, sb, beta0, phi - m.final_theta1, m)
        return m
