"""Live supervision of grasps: from timestamped samples to reports (ROS-free, numpy only).

One code path turns the inputs of a hand into what the monitor publishes; the rclpy node
(:mod:`grasp_state_monitor.ros.node`) and the offline replay of recorded bags both drive it:

* :class:`FingerSupervisor` (:mod:`~grasp_state_monitor.supervision.finger`) follows one
  finger. It accepts timestamped joint samples
  (theta1, theta2 in rad, d theta1/dt in rad/s, actuator effort in N m) and contact samples
  (location along the phalanx from its own joint, in the finger's length unit; NaN = no
  contact), rejects bad samples with an :class:`InputProblem`, and computes a
  :class:`FingerReport` on :meth:`FingerSupervisor.update`.
* :class:`Supervisor` holds several fingers. It splits a JointState-like
  :class:`JointStateRecord` between them, routes :class:`ContactRecord` samples by finger or
  by topic, and keeps the counts of input problems for the ``inputs`` status.
* :func:`report_key_values`, :func:`finger_status` and :func:`grasp_state_vector` turn a
  report into diagnostic key-values, a diagnostic :class:`Status` and the
  ``grasp_state`` array.

What a report says (all decided here, nowhere else):

* **STALE** while inputs are missing: no joint state for the finger yet, the latest one older
  than ``joint_timeout`` (judged with the caller's clock, ``now_s``: bag time during a
  replay), or no message yet on one of the two contact streams. A finger starts STALE.
* Fresh inputs without a distal contact: no grasp state; **OK**, outcome ``NO_CONTACT``,
  message "no object in contact".
* A distal contact with a live actuator effort <= 0 (the hand opening the finger or letting
  it go): the plane holds for a closing actuator, so nothing is predicted or recommended;
  **WARN**, outcome ``NOT_CLOSING``, message "the actuator does not close the finger".
* Otherwise the grasp state (k2/l2, theta2, f1, f2) and the exact prediction of
  :func:`~grasp_state_monitor.core.march.prediction.predict_grasp` (one compiled call, a
  pure function of the state and the torque; the same for every finger). f1 needs k1:
  the proximal contact location when that contact is present, else l1/2 (only its sign
  matters then, paper sect. 3.1). The level is **OK** for a two-contact grasp held with
  f1, f2 >= 0 and for a distal-only grasp at rest on a stable end (travel <= ``rest_travel``
  rad); **WARN** for a grasp that ends stable after sliding (travel > ``rest_travel``), one
  held by friction (STABLE_FRICTION), or a resting distal-only grasp near a frontier (a plane
  cell within ``frontier_margin`` cells has a non-stable outcome); **ERROR** for a predicted
  ejection, DISTAL_CONTACT_LOST or DEGENERATE.
* Samples are joined by header stamp: the state is evaluated at the newest stamp that the
  joint stream and every live contact stream have reached, with each stream's sample at or
  before that time (so a contact message arriving before the joint message of the same
  instant does not pair with the previous joint angles). A contact stream whose newest sample
  is more than ``contact_timeout`` older than the finger's newest sample counts as lost.
* A planar finger (:class:`~grasp_state_monitor.core.model.planar.PlanarFinger`, crank or
  gradient table transmission) is predicted at the live (theta1, k2, theta2), its joint map
  turning the robot's joint coordinates and the input's effort into theta1, theta2 and Ta;
  its frontier test and loss map use the plane's theta1 slice nearest the live theta1, and
  its advice is the torque only (its springs are fixed).
* The time to the event is ``Prediction.travel / |d theta1/dt|`` with the rate from the
  joint velocity when given, else a lightly smoothed finite difference of theta1; with the
  finger's damping given, the damped slide's own time
  (:mod:`~grasp_state_monitor.core.advice.motion`).
* The recommendation (:func:`~grasp_state_monitor.core.advice.advisor.recommend`) is
  recomputed at most every ``recommendation_period`` s, and whenever the outcome or the
  model changes.

Units: lengths in m (or the finger's unit), angles in rad, torques in N m, forces in N,
times in s.

This module gathers the public names of the supervision steps, each in its own module:

* :mod:`~grasp_state_monitor.supervision.settings`: FingerSettings, MonitorSettings,
  PlaneSettings, MonitorConfig;
* :mod:`~grasp_state_monitor.supervision.model`: FingerModel, build_model, model_key;
* :mod:`~grasp_state_monitor.supervision.records`: JointStateRecord, ContactRecord,
  InputProblem, PROBLEM_KINDS;
* :mod:`~grasp_state_monitor.supervision.checks`: the checks of input samples;
* :mod:`~grasp_state_monitor.supervision.join`: the join by stamp and staleness;
* :mod:`~grasp_state_monitor.supervision.assess`: live torque, forces, prediction, time to
  event, frontier test;
* :mod:`~grasp_state_monitor.supervision.level`: Level and the level of a grasp;
* :mod:`~grasp_state_monitor.supervision.advice`: the throttled recommendation;
* :mod:`~grasp_state_monitor.supervision.wording`: the message text;
* :mod:`~grasp_state_monitor.supervision.report`: FingerReport, Status, NO_CONTACT, STALE;
* :mod:`~grasp_state_monitor.supervision.fields`: the field table of a report and the
  key-values, ``grasp_state`` array and timeline row made from it;
* :mod:`~grasp_state_monitor.supervision.path`: predicted_path;
* :mod:`~grasp_state_monitor.supervision.finger`: FingerSupervisor;
* :mod:`~grasp_state_monitor.supervision.hand`: Supervisor, Update, INPUT_PROBLEM_HOLD_S.
"""

from __future__ import annotations

from grasp_state_monitor.supervision.fields import (
    finger_status,
    GRASP_STATE_LABEL,
    grasp_state_vector,
    report_key_values,
)
from grasp_state_monitor.supervision.finger import FingerSupervisor
from grasp_state_monitor.supervision.hand import INPUT_PROBLEM_HOLD_S, Supervisor, Update
from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.model import build_model, FingerModel, model_key
from grasp_state_monitor.supervision.path import predicted_path
from grasp_state_monitor.supervision.records import (
    ContactRecord,
    InputProblem,
    JointStateRecord,
    PROBLEM_KINDS,
)
from grasp_state_monitor.supervision.report import (
    FingerReport,
    NO_CONTACT,
    NO_CONTACT_CODE,
    NOT_CLOSING,
    NOT_CLOSING_CODE,
    STALE,
    STALE_CODE,
    Status,
)
from grasp_state_monitor.supervision.settings import (
    FingerSettings,
    MonitorConfig,
    MonitorSettings,
    PlaneSettings,
)

__all__ = [
    'GRASP_STATE_LABEL',
    'INPUT_PROBLEM_HOLD_S',
    'NOT_CLOSING',
    'NOT_CLOSING_CODE',
    'NO_CONTACT',
    'NO_CONTACT_CODE',
    'PROBLEM_KINDS',
    'STALE',
    'STALE_CODE',
    'ContactRecord',
    'FingerModel',
    'FingerReport',
    'FingerSettings',
    'FingerSupervisor',
    'InputProblem',
    'JointStateRecord',
    'Level',
    'MonitorConfig',
    'MonitorSettings',
    'PlaneSettings',
    'Status',
    'Supervisor',
    'Update',
    'build_model',
    'finger_status',
    'grasp_state_vector',
    'model_key',
    'predicted_path',
    'report_key_values',
]
