"""The supervisor of one finger: its input buffers, its lock and its memo.

An update runs small pure steps on the buffered samples:
:func:`~grasp_state_monitor.supervision.join.stale_reason` and
:func:`~grasp_state_monitor.supervision.join.join` (the join by stamp) ->
:mod:`~grasp_state_monitor.supervision.assess` (live torque, forces, prediction, time to
event, frontier test) -> :func:`~grasp_state_monitor.supervision.level.grasp_level` ->
:mod:`~grasp_state_monitor.supervision.wording` -> a
:class:`~grasp_state_monitor.supervision.report.FingerReport`. Samples are checked by
:mod:`~grasp_state_monitor.supervision.checks` on the way in.
"""

from __future__ import annotations

from collections import deque
import math
import threading
from typing import Any, TypeVar

from grasp_state_monitor.core.march.prediction import (
    forces_and_prediction,
    predict_many,
    Prediction,
    Predictions,
)
from grasp_state_monitor.core.model.mirror import pads_touch
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.supervision.advice import AdviceMemo
from grasp_state_monitor.supervision.assess import (
    actuator_torque,
    assess,
    Assessment,
    closes,
    configured_torque,
    contact_locations,
    estimate_rate,
    on_axis,
)
from grasp_state_monitor.supervision.checks import (
    actuator_problem,
    contact_problem,
    effort_problem,
    joint_problem,
    Problem,
    STAMP_LEAD_TOLERANCE_S,
    stamp_problem,
)
from grasp_state_monitor.supervision.estimated_loss import EstimatedLoss
from grasp_state_monitor.supervision.estimator import FingerEstimator
from grasp_state_monitor.supervision.join import (
    ContactSample,
    HISTORY,
    history_span,
    join,
    Joined,
    JointSample,
    stale_reason,
    trim,
)
from grasp_state_monitor.supervision.level import grasp_level
from grasp_state_monitor.supervision.model import FingerModel
from grasp_state_monitor.supervision.observer import Estimate
from grasp_state_monitor.supervision.outlook import Outlook, probability_level, probability_text
from grasp_state_monitor.supervision.records import ImuRecord, InputProblem, TactileRecord
from grasp_state_monitor.supervision.report import (
    FingerReport,
    grasp_report,
    no_contact_report,
    not_closing_report,
    stale_report,
    Texts,
)
from grasp_state_monitor.supervision.settings import CONTACTS, FingerSettings, MonitorSettings
from grasp_state_monitor.supervision.wording import (
    describe,
    no_contact_text,
    not_closing_text,
    ON_AXIS_TEXT,
    pads_touch_text,
)
import numpy as np

__all__ = ['FingerSupervisor']

#: Memo of the forces and prediction: (key of the joined samples, (f1, f2, prediction) or
#: None without a distal contact).
_Memo = tuple[tuple[Any, ...], tuple[float, float, Prediction] | None]
#: Message without a distal contact, by whether the proximal contact is present.
_NO_CONTACT_TEXT = {False: no_contact_text(False), True: no_contact_text(True)}
#: Why a finger is STALE while its streams hold no samples of one instant yet.
_NOT_JOINED = ('no joint state and contacts of one instant yet: each stream starts after '
               'the newest sample of another')


class FingerSupervisor:
    """Supervise one finger from timestamped samples.

    See :mod:`grasp_state_monitor.supervision.supervisor` for what a report says.

    Args:
        settings: The finger's settings.
        monitor: Timing and thresholds.
        model: Finger model with its plane (see
            :func:`~grasp_state_monitor.supervision.model.build_model`).
    """

    # The buffers and memos that reset() renews.
    _joints: deque[JointSample]
    _contacts: dict[str, deque[ContactSample]]
    _effort: tuple[float, float] | None
    _memo: _Memo | None
    _ahead: dict[tuple[float | None, float, float, float, float],
                 tuple[float, float, Prediction]]

    def __init__(self, settings: FingerSettings, monitor: MonitorSettings,
                 model: FingerModel) -> None:
        self._set_settings(settings)
        self.monitor = monitor
        self._model = model
        self._configured = configured_torque(model.finger)
        self.estimator: FingerEstimator | None = None
        self._renew_estimator()
        self._pending_model = False
        self._lock = threading.Lock()
        self._advice = AdviceMemo()
        self.reset()
        self._problem_count = 0
        self._last_problem = ''
        # (model, pending, problem count, latest problem) -> shape, plane, input problem texts.
        self._texts: tuple[tuple[object, ...], Texts] | None = None

    # -- configuration ----------------------------------------------------------------------

    @property
    def name(self) -> str:
        """Finger name."""
        return self.settings.name

    @property
    def model(self) -> FingerModel:
        """The model in use (finger, shape, plane)."""
        return self._model

    @property
    def theta1(self) -> float:
        """The proximal angle (rad) of the newest accepted joint sample, NaN before any."""
        joints = self._joints
        return joints[-1].theta1 if joints else math.nan

    @property
    def model_pending(self) -> bool:
        """Whether a new model is being computed (the old one serves meanwhile)."""
        return self._pending_model

    def begin_model_change(self) -> None:
        """Mark that a new model is being computed; reports say 'recomputing' until then."""
        self._pending_model = True

    def cancel_model_change(self) -> None:
        """Clear the 'recomputing' mark without a new model (its computation failed)."""
        self._pending_model = False

    def set_model(self, model: FingerModel, final: bool = True) -> None:
        """Swap in a new model (thread-safe); the next update uses it.

        Args:
            model: The new model.
            final: Whether no further model is pending after this one.
        """
        with self._lock:
            self._model = model
            self._configured = configured_torque(model.finger)
            if final:
                self._pending_model = False
            self._advice.drop()
            self._ahead = {}
            self._renew_estimator()

    def _renew_estimator(self) -> None:
        """Build the estimator of a finger read from its actuator and pad (None otherwise).

        Kept while the planar finger and the tactile settings stay the same.
        """
        tactile, planar = self.settings.tactile, self._model.planar
        est = self.estimator
        if tactile is None or planar is None:
            self.estimator = None
        elif est is None or est.finger != planar or est.settings != tactile:
            self.estimator = FingerEstimator(planar, tactile)

    def configure(self, settings: FingerSettings, monitor: MonitorSettings) -> None:
        """Apply new joint, frame and timing settings now (the model is swapped separately)."""
        with self._lock:
            self._set_settings(settings)
            self.monitor = monitor
            self._advice.drop()
            self._renew_estimator()

    def reset(self) -> None:
        """Forget every sample (e.g. after the clock jumped back); the finger becomes STALE."""
        self._joints = deque(maxlen=HISTORY)
        self._contacts = {w: deque(maxlen=HISTORY) for w in CONTACTS}
        self._effort = None
        self._imu_s: float | None = None
        self._memo = None
        self._ahead = {}
        self._advice.forget()
        if getattr(self, 'estimator', None) is not None:
            assert self.estimator is not None
            self.estimator.reset()

    def restart(self) -> None:
        """Start afresh, as a new supervisor: forget every sample and every problem counted."""
        with self._lock:
            self.reset()
            self._problem_count = 0
            self._last_problem = ''
            self._texts = None

    # -- inputs --------------------------------------------------------------------------------

    def _problem(self, source: str, problem: Problem) -> list[InputProblem]:
        kind, message = problem
        self._problem_count += 1
        self._last_problem = message
        return [InputProblem(kind, source, message, self.name)]

    def note_problem(self, problem: InputProblem) -> None:
        """Count a problem of this finger found outside it (e.g. a missing joint)."""
        self._problem_count += 1
        self._last_problem = problem.message

    def on_joints(self, stamp_s: float, theta1: float, theta2: float,
                  theta1_rate: float | None = None, effort: float | None = None,
                  now_s: float | None = None, estimate: Estimate | None = None
                  ) -> list[InputProblem]:
        """Accept a joint sample: theta1, theta2 (rad), d theta1/dt (rad/s), effort (N m).

        For a planar finger these are the robot's joint coordinates, position and velocity of
        the proximal and distal joints and the input joint's effort, turned into the paper's
        angles by the finger's joint map (``theta = sign q + offset``, Ta = sign x effort).

        ``theta1_rate`` None (or NaN) means "not measured": the rate is then estimated by a
        finite difference of theta1. ``effort`` is the actuator joint's effort, None if not
        given. The sample is dropped, and a problem returned, if an angle is not finite,
        theta2 lies outside the distal joint range (beyond
        :data:`~grasp_state_monitor.supervision.checks.JOINT_RANGE_TOLERANCE`), the stamp is
        more than :data:`~grasp_state_monitor.supervision.checks.STAMP_LEAD_TOLERANCE_S`
        ahead of the clock ``now_s`` (s; None skips that check) or older than the last
        accepted one. ``estimate``: the observer's estimate the angles come from
        (:meth:`on_driver`), carried to the reports.
        """
        planar = self._model.planar
        if planar is not None:
            theta1, theta2, theta1_rate, effort = _paper_joints(
                planar, theta1, theta2, theta1_rate, effort)
        return self._accept_joints(stamp_s, theta1, theta2, theta1_rate, effort, now_s, estimate)

    def _accept_joints(self, stamp_s: float, theta1: float, theta2: float,
                       theta1_rate: float | None, torque: float | None, now_s: float | None,
                       estimate: Estimate | None, stamp_checked: bool = False
                       ) -> list[InputProblem]:
        """:meth:`on_joints` of the paper's angles (rad, rad/s) and Ta (N m): checked, kept.

        ``stamp_checked``: the stamp was checked already (by :meth:`on_driver`, before the
        observer).
        """
        stream = self._joints
        last = _newest(stream, stamp_s, now_s)
        if last is None:
            stream.clear()
        model = self._model
        problem = joint_problem(self.name, theta1, theta2, model.theta2_range,
                                model.theta1_range) or effort_problem(self.name, torque) or (
            None if stamp_checked else stamp_problem(
                self._joint_source, stamp_s, last.stamp_s if last is not None else None, now_s))
        if problem is not None:
            return self._problem('joint_states', problem)
        rate = estimate_rate(last, stamp_s, theta1, theta1_rate, self.monitor.joint_timeout)
        self._joints.append(JointSample(stamp_s, theta1, theta2, rate, estimate))
        trim(self._joints, history_span(self.monitor))
        if torque is not None and math.isfinite(torque):
            self._effort = (stamp_s, torque)
        return []

    def on_driver(self, stamp_s: float, q: float, effort: float | None = None,
                  now_s: float | None = None) -> list[InputProblem]:
        """Accept the actuator joint's sample of a finger read from its actuator and pad.

        ``q`` is the actuator joint's position (rad), ``effort`` its effort (Ta through
        ``effort_to_torque``, 0 included: no current, no closing; None or NaN: the
        configured Ta). The observer
        (:class:`~grasp_state_monitor.supervision.estimator.FingerEstimator`) estimates
        theta1 and theta2, which are then accepted as :meth:`on_joints` accepts measured
        ones (the same checks), with the estimate. Not observable: no joint sample (the
        reports are STALE with the reason). A finger without an estimator raises.
        """
        est = self.estimator
        if est is None:
            raise ValueError(f'finger {self.name}: on_driver needs inputs driver_tactile')
        bad = actuator_problem(self.name, q, self._model.actuator_range)
        if bad is not None:
            return self._problem('joint_states', bad)
        last = _newest(self._joints, stamp_s, now_s)   # _accept_joints clears a restart
        late = stamp_problem(self._joint_source, stamp_s,
                             last.stamp_s if last is not None else None, now_s)
        if late is not None:          # before the observer: a late sample must not move it
            return self._problem('joint_states', late)
        torque = est.torque(effort, self._configured[0])
        estimate = est.on_input(stamp_s, q, torque)
        if estimate.mode == 'not_observable':
            return []
        live = None if effort is None or not math.isfinite(effort) else torque
        return self._accept_joints(stamp_s, estimate.theta1, estimate.theta2, None, live, now_s,
                                   estimate, stamp_checked=True)

    def on_tactile(self, record: TactileRecord, now_s: float | None = None
                   ) -> list[InputProblem]:
        """Accept a pad's pressure frame (:class:`TactileRecord`) of an estimated finger.

        The frame gives the distal contact (and the proximal one the observer infers) at its
        stamp, accepted as :meth:`on_contact` accepts measured ones; a bad frame (size,
        encoding, saturated taxel, two blobs) or a stamp older than the last frame's is
        dropped with a problem. A finger without an estimator raises.
        """
        est = self.estimator
        if est is None:
            raise ValueError(f'finger {self.name}: on_tactile needs inputs driver_tactile')
        source = est.settings.topic
        last = self._contacts['distal'][-1] if self._contacts['distal'] else None
        late = stamp_problem(source, record.stamp_s, last.stamp_s if last else None, now_s)
        if late is not None:
            return self._problem(source, late)
        found = est.on_frame(record.stamp_s, record)
        if isinstance(found[0], str):
            kind, message = found
            return self._problem(source, (str(kind), f'{source}: {message}'))
        proximal, distal = found
        return self._accept_pad_contacts(record.stamp_s, float(proximal), float(distal), now_s)

    def _accept_pad_contacts(self, stamp_s: float, proximal: float, distal: float,
                             now_s: float | None) -> list[InputProblem]:
        """Keep the contacts (m, NaN: none) that the estimator read from a frame at ``stamp_s``.

        What :meth:`on_contact` checks holds by construction here (locations on their
        phalanges, the frame's stamp checked against the distal stream in
        :meth:`on_tactile`), except a proximal stream ahead of the frame, which
        :meth:`on_contact` then judges.
        """
        span = history_span(self.monitor)
        prox_buf, dist_buf = self._contacts['proximal'], self._contacts['distal']
        problems: list[InputProblem] = []
        if prox_buf and stamp_s < prox_buf[-1].stamp_s:
            problems = self.on_contact('proximal', stamp_s, proximal, '', now_s)
        else:
            prox_buf.append(ContactSample(stamp_s, proximal))
            trim(prox_buf, span)
        dist_buf.append(ContactSample(stamp_s, distal))
        trim(dist_buf, span)
        return problems

    def on_imu(self, record: ImuRecord, now_s: float | None = None) -> list[InputProblem]:
        """Accept a sample of the pad's IMU (:class:`ImuRecord`) of an estimated finger.

        Its gyroscope feeds the observer (no report of its own: the next driver sample
        reports). A non-finite rate, or a stamp too far ahead of the clock or older than
        the last IMU sample, is dropped with a problem. A finger without an estimator raises.
        """
        est = self.estimator
        if est is None:
            raise ValueError(f'finger {self.name}: on_imu needs inputs driver_tactile')
        source = est.settings.imu_topic
        late = stamp_problem(source, record.stamp_s, self._imu_s, now_s)
        if late is not None:
            return self._problem(source, late)
        bad = est.on_imu(record)
        if bad is not None:
            return self._problem(source, (bad[0], f'{source}: {bad[1]}'))
        self._imu_s = record.stamp_s
        return []

    def on_effort(self, stamp_s: float, effort: float) -> None:
        """Accept an actuator effort sample (N m), e.g. from a message without finger joints.

        A planar finger's effort is that of its input joint: Ta = sign x effort
        (:meth:`~grasp_state_monitor.core.model.planar.JointMap.torque`).
        """
        planar = self._model.planar
        if planar is not None:
            effort = planar.input_map.sign * effort
        if math.isfinite(effort) and effort_problem(self.name, effort) is None:
            self._effort = (stamp_s, effort)

    def on_contact(self, which: str, stamp_s: float, x: float, frame_id: str = '',
                   now_s: float | None = None) -> list[InputProblem]:
        """Accept a contact sample on the ``which`` ('proximal' or 'distal') phalanx.

        ``x`` is the contact location along that phalanx from its own joint (m); NaN means no
        contact. The sample is dropped, and a problem returned, if its frame differs from the
        configured one (an empty frame id is accepted), ``x`` is infinite or outside
        [0, l], its stamp is too far ahead of the clock ``now_s`` (s; see :meth:`on_joints`)
        or older than the last accepted one of that stream.
        """
        ends = self._ends.get(which)
        if ends is None:
            raise ValueError(f"which must be 'proximal' or 'distal' (got {which!r})")
        source, expected = ends
        finger = self._model.finger
        length = finger.l1 if which == 'proximal' else finger.l2
        stream = self._contacts[which]
        last = _newest(stream, stamp_s, now_s)
        if last is None:
            stream.clear()
        problem = contact_problem(source, which, x, frame_id, expected, length) or (
            stamp_problem(source, stamp_s, last.stamp_s if last is not None else None, now_s))
        if problem is not None:
            return self._problem(source, problem)
        stream.append(ContactSample(stamp_s, x))
        trim(stream, history_span(self.monitor))
        return []

    def _set_settings(self, settings: FingerSettings) -> None:
        self.settings = settings
        self._outlook = Outlook(settings.damping, settings.noise, settings.contact_separation,
                                settings.inertia)
        self._estimated_loss = EstimatedLoss()
        self._joint_source = f'joint_states: finger {settings.name}'
        # (source named in problems, expected frame) of each contact stream.
        self._ends = {w: (settings.topic(w) or f'{settings.name}/contact/{w}',
                          settings.frame(w)) for w in CONTACTS}

    # -- texts ---------------------------------------------------------------------------------

    def _context(self, model: FingerModel) -> Texts:
        """Return the shape, plane and input problem texts of a report (kept until changed)."""
        key = (model, self._pending_model, self._problem_count, self._last_problem)
        texts = self._texts
        if texts is None or texts[0] != key:
            plane = model.describe() + (', recomputing' if self._pending_model else '')
            problems = (f'{self._problem_count} (latest: {self._last_problem})'
                        if self._problem_count else 'none')
            texts = self._texts = (key, (str(model.shape), plane, problems))
        return texts[1]

    # -- update --------------------------------------------------------------------------------

    def update(self, now_s: float) -> FingerReport:
        """Compute the finger's report at clock time ``now_s`` (s).

        See :mod:`grasp_state_monitor.supervision.supervisor` for what it says.
        """
        with self._lock:
            report = self._update(now_s, False)
        assert report is not None
        return report

    def update_if_new(self, now_s: float) -> FingerReport | None:
        """Like :meth:`update`, but None if the joined samples are those of the last report.

        A sample that does not advance the joined time (e.g. a contact message arriving
        before the joint state of the same instant) then costs no prediction and no output.
        """
        with self._lock:
            return self._update(now_s, True)

    def _update(self, now_s: float, only_if_new: bool) -> FingerReport | None:
        joints_buf = self._joints
        prox_buf, dist_buf = self._contacts['proximal'], self._contacts['distal']
        reason = stale_reason(self.settings, self.monitor, joints_buf, prox_buf, dist_buf,
                              now_s)
        est = self.estimator
        if est is not None:
            latest = est.observer.estimate
            if latest is not None and latest.mode == 'not_observable':
                return self._stale(now_s, latest.reason, None, latest.mode)
        if reason is not None:
            return self._stale(now_s, reason, joints_buf[-1] if joints_buf else None)
        joined = join(joints_buf, prox_buf, dist_buf, self.monitor.contact_timeout)
        if joined is None:
            if only_if_new:
                return None
            return self._stale(now_s, _NOT_JOINED, joints_buf[-1])
        return self._joined(now_s, joined, self._effort, only_if_new)

    def stale_instant(self, now_s: float, reason: str, newest: JointSample | None
                      ) -> FingerReport:
        """Report a STALE finger at clock time ``now_s`` (s), for ``reason``.

        The step of an update whose inputs are stale (see
        :func:`~grasp_state_monitor.supervision.join.stale_reason`); ``newest`` is the newest
        joint sample, None if none. The batch replay calls it for the instants it found stale.
        """
        with self._lock:
            return self._stale(now_s, reason, newest)

    def joined_instant(self, now_s: float, joined: Joined,
                       effort: tuple[float, float] | None) -> FingerReport | None:
        """Report a joined instant at clock time ``now_s`` (s), None if it is the last one's.

        The step of an update after the join (:func:`~grasp_state_monitor.supervision.join.join`):
        live torque, memo of the joined samples, no-contact or grasp report. ``effort`` is
        the latest actuator effort ``(stamp (s), effort (N m))``, None if none. The batch
        replay calls it for the instants it joined over whole arrays.
        """
        with self._lock:
            return self._joined(now_s, joined, effort, True)

    def _stale(self, now_s: float, reason: str, newest: JointSample | None,
               mode: str = '') -> FingerReport:
        self._advice.leave_grasp()
        return stale_report(self.name, now_s, reason, newest, self._context(self._model), mode)

    def _joined(self, now_s: float, joined: Joined, effort: tuple[float, float] | None,
                only_if_new: bool) -> FingerReport | None:
        model = self._model
        mon = self.monitor
        t, joints, prox, dist = joined
        torque = self._configured if effort is None else actuator_torque(
            model.finger, effort, self.settings.actuator_joint, t, mon.joint_timeout)
        recorded = _recorded_effort(effort, t, mon.joint_timeout)
        # The same joined samples (one message of each stream triggers an update) are not
        # predicted twice, and with only_if_new they are not reported twice either.
        key = (id(model), joints, prox, dist, torque[0],
               recorded if recorded == recorded else None)
        memo = self._memo
        known = None
        if memo is not None and memo[0] == key:
            if only_if_new:
                return None
            known = memo[1]
        text = self._no_object(joints, prox, dist)
        if text is not None:
            self._memo = (key, None)
            self._advice.leave_grasp()
            if dist is not None and joints.estimate is not None:
                prox = None    # inferred from the stall that the other pad causes
            return no_contact_report(self.name, now_s, t, joints, prox, torque, text,
                                     self._context(model), recorded)
        assert dist is not None
        if not closes(torque):
            self._memo = (key, None)
            self._advice.leave_grasp()
            return not_closing_report(self.name, now_s, t, joints, prox, dist, torque,
                                      not_closing_text(torque[0]), self._context(model),
                                      recorded)
        return self._grasp(now_s, t, joints, prox, dist, (torque, recorded), key, known)

    def _no_object(self, joints: JointSample, prox: ContactSample | None,
                   dist: ContactSample | None) -> str | None:
        """Return the message of an instant with no object on the distal pad, None with one.

        No distal contact, or one that is the opposing finger's pad
        (:func:`~grasp_state_monitor.core.model.mirror.pads_touch`).
        """
        if dist is None:
            return _NO_CONTACT_TEXT[prox is not None]
        touch, planar = self.settings.pads_touch, self._model.planar
        if touch is None or planar is None:
            return None
        gap = pads_touch(planar, touch.plane, joints.theta1, joints.theta2, dist.x, touch.gap,
                         touch.span)
        return None if math.isnan(gap) else pads_touch_text(dist.x, gap)

    def _grasp(self, now_s: float, t: float, joints: JointSample,
               prox: ContactSample | None, dist: ContactSample,
               torques: tuple[tuple[float, str], float], key: tuple[Any, ...],
               known: tuple[float, float, Prediction] | None) -> FingerReport:
        """Assess, level and word a joined grasp state (``known``: its memoized physics).

        ``torques`` is ``((Ta (N m), its source), the recorded effort (N m, NaN if none))``.
        """
        torque, recorded = torques
        model = self._model
        mon = self.monitor
        finger = model.finger
        k1, k2 = contact_locations(finger, prox, dist)
        if known is None:
            state = (k1, k2, joints.theta1, joints.theta2, torque[0])
            known = self._ahead.get(state)
            if known is None:
                known = forces_and_prediction(model.model, model.shape, *state)
            self._memo = (key, known)
        a = assess(model, mon, k1, k2, joints.theta2, known, joints.rate, joints.theta1,
                   torque[0])
        pred = a.prediction
        outlook = self._outlook
        a = a.timed(outlook.time_to_event(
            model, t, k2, joints.theta2, torque[0], pred, mon.rest_travel, a.time_to_event,
            joints.theta1, math.nan if joints.rate is None else joints.rate))
        loss = self._loss(joints, a, k2, torque[0])
        level = grasp_level(pred.outcome, a.held, pred.travel, a.near_frontier,
                            mon.rest_travel)
        raised = probability_level(level, pred.outcome, loss, mon.loss_warn_probability)
        memo = self._advice
        rec = memo.get(now_s, mon.recommendation_period, str(pred.outcome), model.model,
                       model.shape, k2, joints.theta2, torque[0], k1, joints.theta1)
        message = describe(a, finger.l2, mon.frontier_margin, memo.advice,
                           model.model.distal_surface.start)
        if raised is not level:
            message += probability_text(loss)
        axis = on_axis(finger, prox)
        if axis:
            message += ON_AXIS_TEXT
        ages = (t - prox.stamp_s if prox is not None else math.nan, t - dist.stamp_s)
        report = grasp_report(self.name, now_s, t, joints, a, raised, finger.l2, torque,
                              (rec, memo.advice, memo.time_s), message, self._context(model),
                              ages, loss, recorded)
        if axis:   # the contact is there, and its force passes through the joint
            assert prox is not None
            report.__dict__.update(proximal_contact=True, k1=prox.x, f1=0.0)
        return report

    def _loss(self, joints: JointSample, a: Assessment, k2: float, torque: float) -> float:
        """Return the loss probability of an assessed grasp state (k2 in m, Ta in N m).

        Under the estimate's own deviations for an estimated planar finger, else under the
        configured sensor noise (:meth:`Outlook.loss_probability
        <grasp_state_monitor.supervision.outlook.Outlook.loss_probability>`).
        """
        model = self._model
        planar = model.planar
        if joints.estimate is not None and planar is not None:
            return self._estimated_loss.probability_marched(
                joints.estimate, (joints.theta1, joints.theta2, k2), torque,
                a.prediction.outcome, planar, model.shape, a.k1)
        return self._outlook.loss_probability(model, a.prediction, a.held, k2, joints.theta2,
                                              torque, joints.theta1)

    def predict_states(self, states: list[tuple[float | None, float, float, float, float]]
                       ) -> Predictions | None:
        """Return the forces and predictions of states ``(k1, k2, theta1, theta2, Ta)``.

        The states of joined instants that :meth:`joined_instant` will get (m, rad, N m; k1
        None: no proximal contact), made in one compiled call
        (:func:`~grasp_state_monitor.core.march.prediction.predict_many`) on this finger's
        model: what each instant would compute itself, value for value. None for no states.
        """
        if not states:
            return None
        model = self._model
        by_column = list(zip(*states, strict=True))
        columns = [np.array([math.nan if v is None else v for v in by_column[0]], dtype=float),
                   *(np.array(col, dtype=float) for col in by_column[1:])]
        return predict_many(model.model, model.shape, *columns)

    def take_ahead(self, states: list[tuple[float | None, float, float, float, float]],
                   found: Predictions | None) -> int:
        """Keep ``found`` (:meth:`predict_states` of ``states``) for the coming instants.

        :meth:`joined_instant` takes an instant's forces and prediction from them (and
        makes its own for a state not among them), until the next call, model or reset.
        Returns the number of states kept.
        """
        with self._lock:
            self._ahead = {} if found is None else dict(zip(
                states, zip(found.f1.tolist(), found.f2.tolist(), found.predictions(),
                            strict=True), strict=True))
            return len(self._ahead)


def _paper_joints(planar: PlanarFinger, q1: float, q2: float, rate: float | None,
                  effort: float | None) -> tuple[float, float, float | None, float | None]:
    """Map robot joint coordinates (rad, rad/s, N m) to theta1, theta2, d theta1/dt, Ta.

    :meth:`~grasp_state_monitor.core.model.planar.JointMap.angle` and ``torque`` for scalars.
    """
    m1, m2 = planar.proximal_map, planar.distal_map
    return (m1.sign * q1 + m1.offset, m2.sign * q2 + m2.offset,
            None if rate is None else m1.sign * rate,
            None if effort is None else planar.input_map.sign * effort)


def _recorded_effort(effort: tuple[float, float] | None, t: float, timeout: float) -> float:
    """Return the recorded effort (N m) stamped within ``timeout`` (s) of ``t``, else NaN."""
    if effort is None or abs(t - effort[0]) > timeout:
        return math.nan
    return effort[1]


#: A sample of a joint or contact stream.
_Sample = TypeVar('_Sample', JointSample, ContactSample)


def _newest(stream: deque[_Sample], stamp_s: float, now_s: float | None) -> _Sample | None:
    """Return a stream's newest sample, None if it is empty or restarts at ``stamp_s`` (s).

    A sample older than a newest one stamped too far ahead of the clock (:func:`_far_ahead`)
    starts the stream afresh: the caller clears it.
    """
    last = stream[-1] if stream else None
    if last is not None and stamp_s < last.stamp_s and _far_ahead(last, now_s):
        return None
    return last


def _far_ahead(sample: JointSample | ContactSample, now_s: float | None) -> bool:
    """Whether a stream's newest sample is stamped too far ahead of the clock ``now_s`` (s).

    It can only be there because the clock went back since (the stamp was checked on the way
    in): the stream then starts afresh, so that no sample blocks it for good. A clock at or
    below 0 has not started.
    """
    return now_s is not None and now_s > 0.0 and (
        sample.stamp_s - now_s > STAMP_LEAD_TOLERANCE_S)
