"""What the monitor says about one finger: the :class:`FingerReport`, and the status type.

A report is made by the finger supervisor
(:class:`~grasp_state_monitor.supervision.finger.FingerSupervisor`) and written out in
three forms, all generated from one field table
(:mod:`grasp_state_monitor.supervision.fields`): diagnostic key-values, the ``grasp_state``
array and a timeline row.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.core.advice.advisor import Recommendation
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.assess import Assessment
from grasp_state_monitor.supervision.join import ContactSample, JointSample
from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.settings import CONTACTS

__all__ = ['NOT_CLOSING', 'NOT_CLOSING_CODE', 'NO_CONTACT', 'NO_CONTACT_CODE', 'STALE',
           'STALE_CODE', 'FingerReport', 'Status', 'Texts', 'estimate_fields', 'grasp_report',
           'make_report', 'no_contact_report', 'not_closing_report', 'stale_report']

#: Outcome string of a finger with fresh inputs but no distal contact (no grasp state).
NO_CONTACT = 'NO_CONTACT'
#: Outcome string of a finger whose inputs are missing or too old.
STALE = 'STALE'
#: ``outcome_code`` of :data:`NO_CONTACT` in the grasp_state array (Outcome codes are >= 0).
NO_CONTACT_CODE = -1
#: ``outcome_code`` of :data:`STALE` in the grasp_state array.
STALE_CODE = -2
#: Outcome string of a grasp whose actuator does not close the finger (live Ta <= 0): no
#: prediction (the plane holds for a closing actuator); WARN.
NOT_CLOSING = 'NOT_CLOSING'
#: ``outcome_code`` of :data:`NOT_CLOSING` in the grasp_state array.
NOT_CLOSING_CODE = -3

_NAN = math.nan
#: Outcome code by member, for the per-report hot path (``str(outcome)`` is its value).
_CODE = {o: o.code for o in Outcome}

#: The slowly changing texts of a finger's reports: ``(contact_shape, plane, input_problems)``.
Texts = tuple[str, str, str]


@dataclass(frozen=True)
class FingerReport:
    """Everything the monitor publishes about one finger after an update.

    Attributes:
        finger: Finger name.
        level: Diagnostic level.
        outcome: An :class:`Outcome` value, :data:`NO_CONTACT` or :data:`STALE`.
        outcome_code: :attr:`Outcome.code`, :data:`NO_CONTACT_CODE` or :data:`STALE_CODE`.
        message: What happens next, in words.
        now_s: Clock time of the update (s).
        stamp_s: Newest input stamp of the finger (s), NaN if none.
        k2_over_l2: Distal contact location over l2, NaN without grasp state.
        theta2: Distal joint angle (rad), NaN without joint state.
        f1: Proximal contact force (N), NaN without grasp state. Without a proximal contact,
            the free finger's at l1/2 (its sign is the slide's direction), or 0 at rest on
            a joint limit, the transmission's stop or the input's travel limit, or held by
            friction; 0 for a proximal contact on the proximal joint's axis, which carries
            no torque (the finger then moves as on the distal contact alone, see
            :func:`~grasp_state_monitor.supervision.assess.on_axis`).
        f2: Distal contact force (N), NaN without grasp state; at rest on a limit or by
            friction, the rest's, with the limit's reaction or the friction in the
            balance.
        time_to_event: Time until the predicted end (s); 0 at rest (a stable end within
            ``rest_travel``), inf when the finger is not moving.
        final_k2_over_l2: Predicted final k2/l2, NaN without grasp state.
        final_theta2: Predicted final theta2 (rad), NaN without grasp state.
        travel: Predicted |change of theta1| until the end (rad).
        theta1_rate: Observed d theta1/dt (rad/s), NaN if unknown.
        proximal_contact: Whether the proximal contact is present.
        distal_contact: Whether the distal contact is present.
        k1: Proximal contact location (m), NaN without proximal contact.
        proximal_contact_age: How much older (s) the proximal contact used is than the
            joined instant (> 0: held from an earlier instant whose sample was lost; see
            :mod:`~grasp_state_monitor.supervision.join`), NaN without proximal contact.
        distal_contact_age: The same for the distal contact, NaN without distal contact.
        actuator_torque: Ta used for the prediction (N m).
        actuator_torque_source: 'live' (actuator joint effort) or 'configured'.
        recommended_actuator_torque: Recommended Ta (N m); NaN when none helps.
        low_margin_actuator_torque: For a losing grasp that no torque saves with the
            advisor's margin, the torque predicted to hold with the largest margin (N m),
            flagged low-margin; NaN otherwise.
        recommended_spring_stiffness: Recommended spring stiffness (N m/rad); NaN when none.
        recommendation: The advisor's advice in words ('' without grasp state).
        recommendation_time_s: Clock time (s) the recommendation was computed, NaN if none.
        near_frontier: Whether the frontier test fired.
        contact_shape: The object shape in words.
        plane: The plane in use, in words (', recomputing' while a new one is computed).
        input_problems: Rejected samples of this finger: count and latest, or 'none'.
        loss_probability: Probability in [0, 1] that the grasp ends in an outcome that loses
            the object, under the configured sensor noise (an estimated finger: under its
            estimate's own deviations); NaN without grasp state.
        theta1: Proximal joint angle (rad) of the joint sample used (measured or
            estimated), NaN without one.
        actuator_effort: The actuator's recorded effort as a torque on the input (N m,
            signed: negative opens), stamped within ``joint_timeout`` of the joined
            instant; NaN without one. Unlike :attr:`actuator_torque` it is not replaced by
            the configured Ta, so an opening hand shows as an effort that drops.
        theta1_sigma: Deviation of an estimated theta1 (rad); NaN for measured joints.
        theta2_sigma: Deviation of an estimated theta2 (rad); NaN for measured joints.
        k2_sigma: Deviation of an estimated distal contact location (m); NaN without one.
        observer_residual: Disagreement of the pad and the observer's trajectory, over their
            deviation (unitless); NaN without an estimated contact.
        estimate_mode: 'measured' (joints and contacts measured), or the observer's mode
            (:data:`~grasp_state_monitor.supervision.observer.MODES`).
        proximal_contact_source: 'measured', or for an estimated finger whether its
            proximal contact is 'inferred', 'not inferred' or 'assumed absent'.
    """

    finger: str
    level: Level
    outcome: str
    outcome_code: int
    message: str
    now_s: float
    stamp_s: float = _NAN
    k2_over_l2: float = _NAN
    theta2: float = _NAN
    f1: float = _NAN
    f2: float = _NAN
    time_to_event: float = _NAN
    final_k2_over_l2: float = _NAN
    final_theta2: float = _NAN
    travel: float = _NAN
    theta1_rate: float = _NAN
    proximal_contact: bool = False
    distal_contact: bool = False
    k1: float = _NAN
    proximal_contact_age: float = _NAN
    distal_contact_age: float = _NAN
    actuator_torque: float = _NAN
    actuator_torque_source: str = 'configured'
    recommended_actuator_torque: float = _NAN
    low_margin_actuator_torque: float = _NAN
    recommended_spring_stiffness: float = _NAN
    recommendation: str = ''
    recommendation_time_s: float = _NAN
    near_frontier: bool = False
    contact_shape: str = ''
    plane: str = ''
    input_problems: str = 'none'
    loss_probability: float = _NAN
    theta1: float = _NAN
    actuator_effort: float = _NAN
    theta1_sigma: float = _NAN
    theta2_sigma: float = _NAN
    k2_sigma: float = _NAN
    observer_residual: float = _NAN
    estimate_mode: str = 'measured'
    proximal_contact_source: str = 'measured'

    @property
    def contacts(self) -> str:
        """Present contacts: 'proximal+distal', 'distal', 'proximal' or 'none'."""
        names = [n for n, on in zip(CONTACTS, (self.proximal_contact, self.distal_contact),
                                    strict=True) if on]
        return '+'.join(names) or 'none'


_REPORT_DEFAULTS = {f.name: f.default for f in dataclasses.fields(FingerReport)
                    if f.default is not dataclasses.MISSING}


def make_report(**fields: Any) -> FingerReport:
    """Return ``FingerReport(**fields)``, built without the frozen per-field __setattr__.

    The supervisor's hot path makes one report per joined instant; this is the same frozen
    instance (equal, hashable, same repr) at a fraction of the cost.
    """
    report = object.__new__(FingerReport)
    attrs = report.__dict__
    attrs.update(_REPORT_DEFAULTS)
    attrs.update(fields)
    return report


@dataclass(frozen=True)
class Status:
    """A diagnostic status as plain data (diagnostic_msgs/DiagnosticStatus).

    Attributes:
        name: Status name, e.g. ``'grasp_state_monitor: finger'``.
        hardware_id: Hardware id (the finger name).
        level: Diagnostic level.
        message: Summary in words.
        values: Key-value pairs; units are in the keys.
    """

    name: str
    hardware_id: str
    level: Level
    message: str
    values: tuple[tuple[str, str], ...] = ()


def _or_nan(x: float | None) -> float:
    return _NAN if x is None else float(x)


def estimate_fields(joints: JointSample | None) -> dict[str, Any]:
    """Return the report fields of a joint sample's angle and estimate (none: measured)."""
    if joints is None:
        return {}
    est = joints.estimate
    if est is None:
        return {'theta1': joints.theta1}
    return {'theta1': joints.theta1, 'theta1_sigma': est.sigma_theta1,
            'theta2_sigma': est.sigma_theta2, 'k2_sigma': est.sigma_k2,
            'observer_residual': est.residual, 'estimate_mode': est.mode,
            'proximal_contact_source': est.proximal_source}


def stale_report(finger: str, now_s: float, message: str, joints: JointSample | None,
                 texts: Texts, mode: str = '') -> FingerReport:
    """Report of a finger whose inputs are missing or too old (level STALE).

    Args:
        finger: Finger name.
        now_s: Clock time (s).
        message: Why it is STALE.
        joints: Its newest joint sample, None if none (stamp and theta2 are reported).
        texts: Shape, plane and input problem texts.
        mode: The estimate's mode ('' : that of ``joints``).
    """
    shape, plane, problems = texts
    report = object.__new__(FingerReport)
    attrs = report.__dict__
    attrs.update(_REPORT_DEFAULTS)
    attrs.update(
        finger=finger, level=Level.STALE, outcome=STALE, outcome_code=STALE_CODE,
        message=message, now_s=now_s, stamp_s=joints.stamp_s if joints else _NAN,
        theta2=joints.theta2 if joints else _NAN, contact_shape=shape, plane=plane,
        input_problems=problems)
    attrs.update(estimate_fields(joints))
    if mode:
        attrs['estimate_mode'] = mode
    return report


def no_contact_report(finger: str, now_s: float, t: float, joints: JointSample,
                      proximal: ContactSample | None, torque: tuple[float, str],
                      message: str, texts: Texts, effort: float = _NAN) -> FingerReport:
    """Report of a finger with fresh inputs but no distal contact (OK, NO_CONTACT).

    Args:
        finger: Finger name.
        now_s: Clock time (s).
        t: Time of the joined instant (s).
        joints: The joint sample joined.
        proximal: The proximal contact joined, None without one.
        torque: ``(Ta (N m), source)``.
        message: The message.
        texts: Shape, plane and input problem texts.
        effort: The recorded actuator effort (N m), see :class:`FingerReport`.
    """
    shape, plane, problems = texts
    rate = joints.rate
    report = object.__new__(FingerReport)
    attrs = report.__dict__
    attrs.update(_REPORT_DEFAULTS)
    attrs.update(
        theta1=joints.theta1, actuator_effort=effort,
        finger=finger, level=Level.OK, outcome=NO_CONTACT, outcome_code=NO_CONTACT_CODE,
        message=message, now_s=now_s, stamp_s=t, theta2=joints.theta2,
        theta1_rate=rate if rate is not None else _NAN, proximal_contact=proximal is not None,
        distal_contact=False, k1=proximal.x if proximal is not None else _NAN,
        proximal_contact_age=t - proximal.stamp_s if proximal is not None else _NAN,
        actuator_torque=torque[0], actuator_torque_source=torque[1], contact_shape=shape,
        plane=plane, input_problems=problems)
    attrs.update(estimate_fields(joints))
    return report


def not_closing_report(finger: str, now_s: float, t: float, joints: JointSample,
                       proximal: ContactSample | None, distal: ContactSample,
                       torque: tuple[float, str], message: str, texts: Texts,
                       effort: float = _NAN) -> FingerReport:
    """Report of a grasp whose actuator does not close the finger (WARN, NOT_CLOSING).

    The contacts and the torque are reported; nothing is predicted or recommended (the
    arguments as :func:`no_contact_report`'s, with the distal contact ``distal``).
    """
    report = no_contact_report(finger, now_s, t, joints, proximal, torque, message, texts,
                               effort)
    report.__dict__.update(level=Level.WARN, outcome=NOT_CLOSING,
                           outcome_code=NOT_CLOSING_CODE, distal_contact=True,
                           distal_contact_age=t - distal.stamp_s)
    return report


def grasp_report(finger: str, now_s: float, t: float, joints: JointSample, a: Assessment,
                 level: Level, l2: float, torque: tuple[float, str],
                 advice: tuple[Recommendation, str, float], message: str,
                 texts: Texts, ages: tuple[float, float],
                 loss_probability: float = _NAN, effort: float = _NAN) -> FingerReport:
    """Report of a finger with a grasp state (a distal contact).

    Args:
        finger: Finger name.
        now_s: Clock time (s).
        t: Time of the joined instant (s).
        joints: The joint sample joined.
        a: The assessment of the grasp state.
        level: Its level.
        l2: Distal phalanx length (m), for k2/l2.
        torque: ``(Ta (N m), source)``.
        advice: ``(recommendation, its words, clock time (s) it was made)``.
        message: The message.
        texts: Shape, plane and input problem texts.
        ages: Ages (s) of the proximal and distal contacts used (see :class:`FingerReport`).
        loss_probability: Probability of losing the object (see :class:`FingerReport`).
        effort: The recorded actuator effort (N m), see :class:`FingerReport`.
    """
    shape, plane, problems = texts
    pred = a.prediction
    rec, words, rec_time = advice
    rate = joints.rate
    report = object.__new__(FingerReport)
    attrs = report.__dict__
    attrs.update(_REPORT_DEFAULTS)
    attrs.update(
        finger=finger, level=level, outcome=str(pred.outcome),
        outcome_code=_CODE[pred.outcome], message=message, now_s=now_s, stamp_s=t,
        theta2=joints.theta2, k2_over_l2=a.k2 / l2, f1=a.f1, f2=a.f2,
        time_to_event=a.time_to_event, final_k2_over_l2=pred.final_k2 / l2,
        final_theta2=pred.final_theta2, travel=pred.travel,
        theta1_rate=rate if rate is not None else _NAN, proximal_contact=a.k1 is not None,
        distal_contact=True, k1=a.k1 if a.k1 is not None else _NAN,
        proximal_contact_age=ages[0], distal_contact_age=ages[1],
        actuator_torque=torque[0], actuator_torque_source=torque[1],
        recommended_actuator_torque=_or_nan(rec.torque),
        low_margin_actuator_torque=_or_nan(rec.low_margin_torque),
        recommended_spring_stiffness=_or_nan(rec.stiffness), recommendation=words,
        recommendation_time_s=rec_time, near_frontier=a.near_frontier, contact_shape=shape,
        plane=plane, input_problems=problems, loss_probability=loss_probability,
        actuator_effort=effort)
    attrs.update(estimate_fields(joints))
    return report
