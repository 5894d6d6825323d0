"""Assess a joined grasp state: live torque, forces, prediction, time to event, frontier test.

Pure functions of a joined instant (:mod:`grasp_state_monitor.supervision.join`) and the
finger model; the forces and the exact prediction are the core's
(:func:`~grasp_state_monitor.core.march.prediction.forces_and_prediction`, one compiled call
for any finger), which the finger supervisor memoizes per joined instant.
Units: m (or the finger's length unit), rad, rad/s, N m, N, s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from grasp_state_monitor.core.march.prediction import HELD_AT_REST, Prediction, rest_force
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.join import ContactSample, JointSample
from grasp_state_monitor.supervision.model import FingerModel
from grasp_state_monitor.supervision.settings import MonitorSettings

__all__ = ['AXIS_FRACTION', 'RATE_SMOOTHING', 'Assessment', 'actuator_torque', 'assess',
           'closes', 'configured_torque', 'contact_locations', 'estimate_rate', 'near_frontier',
           'on_axis', 'time_to_event']

#: A contact within this fraction of its phalanx's length of the joint lies on the joint's
#: axis (:func:`on_axis`); a distal contact nearer is taken at this distance.
AXIS_FRACTION = 1e-9

#: Smoothing factor of the finite-difference rate (weight of the newest difference).
RATE_SMOOTHING = 0.5
#: Outcomes that end stable (a set, for the per-report hot path).
_STABLE = frozenset(o for o in Outcome if o.is_stable)


def estimate_rate(last: JointSample | None, stamp_s: float, theta1: float,
                  measured: float | None, joint_timeout: float) -> float | None:
    """Return d theta1/dt (rad/s) at a new joint sample, None if unknown.

    The measured rate when it is given and finite; else a lightly smoothed finite
    difference of theta1 against the previous sample ``last`` (within ``joint_timeout`` s),
    the previous rate for an equal stamp, and None without a usable previous sample.

    >>> last = JointSample(1.0, 0.10, 0.0, None)
    >>> round(estimate_rate(last, 1.1, 0.12, None, 0.5), 6)
    0.2
    >>> estimate_rate(last, 1.1, 0.12, -0.3, 0.5)
    -0.3
    """
    if measured is not None and math.isfinite(measured):
        return measured
    if last is None:
        return None
    dt = stamp_s - last.stamp_s
    if 0.0 < dt <= joint_timeout:
        diff = (theta1 - last.theta1) / dt
        return diff if last.rate is None else last.rate + RATE_SMOOTHING * (diff - last.rate)
    if dt == 0.0:
        return last.rate
    return None


def actuator_torque(finger: Finger, effort: tuple[float, float] | None, actuator_joint: str,
                    t: float, joint_timeout: float) -> tuple[float, str]:
    """Return the actuator torque Ta (N m) of a joined instant and its source.

    Args:
        finger: The finger (its configured actuator torque).
        effort: ``(stamp (s), effort (N m))`` of the latest actuator effort, None if none.
        actuator_joint: The actuator joint's name; '' means no live torque.
        t: Time of the joined instant (s).
        joint_timeout: The effort is used within this many seconds of ``t``.

    Returns:
        ``(Ta, 'live')`` for a finite effort stamped near ``t``, whatever its sign (an
        effort <= 0 is an actuator that does not close the finger, a state of its own:
        see :func:`closes`), else ``(configured torque, 'configured')``.
    """
    if effort is not None and actuator_joint:
        e_stamp, e_value = effort
        if math.isfinite(e_value) and abs(t - e_stamp) <= joint_timeout:
            return e_value, 'live'
    return configured_torque(finger)


def closes(torque: tuple[float, str]) -> bool:
    """Whether the actuator torque ``(Ta (N m), source)`` closes the finger: Ta > 0.

    The grasp-state plane is drawn for a closing actuator: a live Ta <= 0 (the hand opening
    the finger, or letting it go) is not predicted as if it closed.

    >>> closes((0.02, 'live')), closes((0.0, 'live')), closes((-0.01, 'live'))
    (True, False, False)
    """
    return torque[0] > 0.0


def configured_torque(finger: Finger) -> tuple[float, str]:
    """Return ``(the finger's configured actuator torque (N m), 'configured')``."""
    return finger.actuator.torque, 'configured'


def on_axis(finger: Finger, proximal: ContactSample | None) -> bool:
    """Whether a proximal contact lies on the proximal joint's axis (x <= AXIS_FRACTION l1).

    Its normal force passes through the joint: it does no work in any motion of the finger
    (the row ``[k1, 0]`` of the contact Jacobian, paper eq. 1-2, vanishes), so it holds
    nothing, and the finger moves as on its distal contact alone. The statics at such a k1
    are singular (f1 grows as 1 / k1).
    """
    return proximal is not None and proximal.x <= AXIS_FRACTION * finger.l1


def contact_locations(finger: Finger, proximal: ContactSample | None,
                      distal: ContactSample) -> tuple[float | None, float]:
    """Return (k1, k2) (m) clamped into (0, l1] and (0, l2].

    k1 is None without a proximal contact, and for one on the joint's axis
    (:func:`on_axis`), which carries no torque.
    """
    l1, l2 = finger.l1, finger.l2
    k2 = min(max(distal.x, AXIS_FRACTION * l2), l2)
    k1 = None if proximal is None or on_axis(finger, proximal) else min(proximal.x, l1)
    return k1, k2


def time_to_event(prediction: Prediction, rate: float | None, rest_travel: float) -> float:
    """Time (s) until the predicted end: ``travel / |d theta1/dt|``.

    0 at rest (no travel, or a stable end within ``rest_travel`` rad), inf when the rate is
    unknown (None) or zero.
    """
    travel = prediction.travel
    if travel == 0.0 or (prediction.outcome in _STABLE and travel <= rest_travel):
        return 0.0
    if rate is None:
        return math.inf
    return prediction.time_to_event(rate)


def near_frontier(model: FingerModel, prediction: Prediction, held: bool, k2: float,
                  theta2: float, monitor: MonitorSettings, theta1: float = math.nan) -> bool:
    """Frontier test of a resting distal-only grasp (O(1) on the plane).

    True when the grasp is not held, ends stable but not by friction within ``rest_travel``,
    and a plane cell within ``frontier_margin`` cells of (k2 (m), theta2 (rad)) has a
    non-stable outcome (on the theta1 slice nearest ``theta1`` (rad), planar fingers).
    """
    outcome = prediction.outcome
    return (not held and outcome in _STABLE and prediction.travel <= monitor.rest_travel
            and outcome is not Outcome.STABLE_FRICTION
            and model.near_unstable(k2, theta2, monitor.frontier_margin, theta1))


class Assessment(NamedTuple):
    """What a joined grasp state leads to.

    Attributes:
        k1: Proximal contact location (m), None without a proximal contact.
        k2: Distal contact location (m).
        f1: Proximal contact force (N).
        f2: Distal contact force (N).
        prediction: The exact prediction of the slide.
        held: Whether it is a two-contact grasp held with f1, f2 >= 0.
        at_rest: Whether the predicted travel is within ``rest_travel``.
        time_to_event: Time until the predicted end (s), see :func:`time_to_event`.
        near_frontier: Whether the frontier test fired, see :func:`near_frontier`.
    """

    k1: float | None
    k2: float
    f1: float
    f2: float
    prediction: Prediction
    held: bool
    at_rest: bool
    time_to_event: float
    near_frontier: bool

    def timed(self, time_to_event: float) -> Assessment:
        """Return this assessment with another ``time_to_event`` (s).

        ``_replace(time_to_event=...)`` without its keyword handling (one per joined
        instant on the hot path).
        """
        return _tuple_new(Assessment, (*self[:7], time_to_event, self[8]))


def assess(model: FingerModel, monitor: MonitorSettings, k1: float | None, k2: float,
           theta2: float, forces: tuple[float, float, Prediction],
           rate: float | None, theta1: float = math.nan,
           torque: float = math.nan) -> Assessment:
    """Assess a grasp state from its forces and prediction (:func:`forces_and_prediction`).

    A distal-only state at rest (within ``rest_travel``) on a joint limit, the transmission's
    stop or the input's travel limit, or held by friction, has the forces of that rest
    (:func:`~grasp_state_monitor.core.march.prediction.rest_force`): f1 = 0, and the f2 that
    the limit's reaction or the friction leaves.

    Args:
        model: The finger model (plane of the frontier test).
        monitor: Thresholds (``rest_travel``, ``frontier_margin``).
        k1: Proximal contact location (m), None without a proximal contact.
        k2: Distal contact location (m).
        theta2: Distal joint angle (rad).
        forces: ``(f1 (N), f2 (N), prediction)`` of the free finger at Ta.
        rate: d theta1/dt (rad/s), None if unknown.
        theta1: Proximal joint angle (rad): the plane slice of a planar finger.
        torque: Ta (N m) of ``forces``; NaN keeps the free forces of a rest on a limit.
    """
    f1, f2, prediction = forces
    at_rest = prediction.travel <= monitor.rest_travel
    if k1 is None and at_rest and prediction.outcome in HELD_AT_REST and torque == torque:
        rest = rest_force(model.model, prediction, theta1, torque, f1)
        if rest == rest:
            f1, f2 = 0.0, rest
    held = k1 is not None and f1 >= 0.0 and f2 >= 0.0
    return _tuple_new(Assessment, (k1, k2, f1, f2, prediction, held, at_rest,
                                   time_to_event(prediction, rate, monitor.rest_travel),
                                   near_frontier(model, prediction, held, k2, theta2, monitor,
                                                 theta1)))


#: Builds an :class:`Assessment` from its values in order without the Python-level
#: ``__new__`` of a NamedTuple (one per joined instant on the hot path).
_tuple_new = tuple.__new__
