"""Live supervision of grasps: from timestamped samples to reports (ROS-free, numpy only).

One code path turns the inputs of a hand into what the monitor publishes; the rclpy node
(:mod:`grasp_state_monitor.ros.node`) and the offline replay of recorded bags both drive it:

* :class:`FingerSupervisor` follows one finger. It accepts timestamped joint samples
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
* Otherwise the grasp state (k2/l2, theta2, f1, f2) and the exact prediction of
  :func:`~grasp_state_monitor.core.prediction.predict_grasp`, made by one
  :class:`~grasp_state_monitor.core.prediction.LivePredictor` per finger (renewed with the model),
  which reuses the march of a slide while the states stay on its trajectory. f1 needs k1:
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
* The time to the event is ``Prediction.travel / |d theta1/dt|`` with the rate from the
  joint velocity when given, else a lightly smoothed finite difference of theta1.
* The recommendation (:func:`~grasp_state_monitor.core.advisor.recommend`) is recomputed at most
  every ``recommendation_period`` s, and whenever the outcome or the model changes.

Units: lengths in m (or the finger's unit), angles in rad, torques in N m, forces in N,
times in s.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import enum
import math
import os
import threading
import time
from typing import Any

from grasp_state_monitor.core.advisor import recommend, Recommendation
from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane import GraspPlane
from grasp_state_monitor.core.prediction import LivePredictor, Prediction
from grasp_state_monitor.core.sliding import ContactFamily
from grasp_state_monitor.core.statics import contact_forces_at
import numpy as np
from numpy.typing import NDArray

__all__ = [
    'GRASP_STATE_LABEL',
    'INPUT_PROBLEM_HOLD_S',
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

#: Outcome string of a finger with fresh inputs but no distal contact (no grasp state).
NO_CONTACT = 'NO_CONTACT'
#: Outcome string of a finger whose inputs are missing or too old.
STALE = 'STALE'
#: ``outcome_code`` of :data:`NO_CONTACT` in the grasp_state array (Outcome codes are >= 0).
NO_CONTACT_CODE = -1
#: ``outcome_code`` of :data:`STALE` in the grasp_state array.
STALE_CODE = -2
#: Label of the single dimension of the grasp_state array (its field order).
GRASP_STATE_LABEL = ('k2_over_l2,theta2,f1,f2,time_to_event,final_k2_over_l2,final_theta2,'
                     'proximal_contact,distal_contact,outcome_code')
#: Input problems keep the ``inputs`` status at WARN for this long after the latest (s).
INPUT_PROBLEM_HOLD_S = 5.0
#: Kinds of input problem, as counted in the ``inputs`` status.
PROBLEM_KINDS = ('non_finite', 'missing_joint', 'unequal_arrays', 'contact_out_of_range',
                 'frame_mismatch', 'non_monotonic')
#: Which contact: the proximal or the distal phalanx.
CONTACTS = ('proximal', 'distal')

_NAN = math.nan
_STABLE_BY_CODE = np.array([o.is_stable for o in Outcome])
#: Outcome properties by member, for the per-report hot path.
_STABLE = frozenset(o for o in Outcome if o.is_stable)
_VALUE = {o: o.value for o in Outcome}
_CODE = {o: o.code for o in Outcome}
#: Smoothing factor of the finite-difference rate (weight of the newest difference).
_RATE_SMOOTHING = 0.5
#: Samples kept per input stream for the join by stamp.
_HISTORY = 64
#: Relative tolerance on the phalanx length when checking a contact location.
_LENGTH_TOLERANCE = 1e-9


class Level(enum.IntEnum):
    """Diagnostic level, with the values of diagnostic_msgs/DiagnosticStatus."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


# -- configuration -----------------------------------------------------------------------------


@dataclass(frozen=True)
class FingerSettings:
    """Everything the supervisor needs to know about one finger.

    Attributes:
        name: Finger name (status name, topic and joint prefix).
        finger: The validated finger model (m, rad, N m).
        shape: Local object shape at the distal contact.
        proximal_joint: Name of the proximal joint (theta1) in the joint states.
        distal_joint: Name of the distal joint (theta2) in the joint states.
        actuator_joint: Joint whose effort is the live actuator torque Ta (N m); '' for none.
        proximal_frame: Expected header frame of proximal contacts; '' accepts any.
        distal_frame: Expected header frame of distal contacts; '' accepts any.
        proximal_topic: Topic of the proximal contacts (as configured).
        distal_topic: Topic of the distal contacts (as configured).
    """

    name: str
    finger: Finger
    shape: ContactShape = field(default_factory=ContactShape.point)
    proximal_joint: str = ''
    distal_joint: str = ''
    actuator_joint: str = ''
    proximal_frame: str = ''
    distal_frame: str = ''
    proximal_topic: str = ''
    distal_topic: str = ''

    @classmethod
    def default(cls, name: str, finger: Finger,
                shape: ContactShape | None = None) -> FingerSettings:
        """Return settings with the default joint, frame and topic names of ``name``."""
        return cls(name, finger, shape or ContactShape.point(), f'{name}_joint_1',
                   f'{name}_joint_2', '', f'{name}_proximal_link', f'{name}_distal_link',
                   f'{name}/contact/proximal', f'{name}/contact/distal')

    def frame(self, which: str) -> str:
        """Return the expected frame of the ``which`` ('proximal' or 'distal') contact."""
        return self.proximal_frame if which == 'proximal' else self.distal_frame

    def topic(self, which: str) -> str:
        """Return the topic of the ``which`` ('proximal' or 'distal') contact."""
        return self.proximal_topic if which == 'proximal' else self.distal_topic


@dataclass(frozen=True)
class MonitorSettings:
    """Timing and decision thresholds shared by all fingers.

    Attributes:
        contact_timeout: A contact older than this (s) than the finger's newest sample is lost.
        joint_timeout: Joint states older than this (s) by the clock make the finger STALE.
        rest_travel: A stable slide shorter than this (rad of theta1) counts as at rest.
        frontier_margin: Plane cells around a resting state checked for non-stable outcomes.
        recommendation_period: Shortest interval (s) between two recommendations, unless the
            outcome changes.
    """

    contact_timeout: float = 0.25
    joint_timeout: float = 0.5
    rest_travel: float = 0.02
    frontier_margin: int = 2
    recommendation_period: float = 0.2


@dataclass(frozen=True)
class PlaneSettings:
    """Grid and cache of the precomputed grasp-state planes.

    Attributes:
        k2_steps: Grid cells along k2/l2.
        theta2_steps: Grid cells along theta2.
        cache_dir: Plane cache directory; '' for the default one
            (:func:`~grasp_state_monitor.core.plane.default_cache_dir`).
    """

    k2_steps: int = 200
    theta2_steps: int = 200
    cache_dir: str = ''


@dataclass(frozen=True)
class MonitorConfig:
    """Configuration of a :class:`Supervisor`.

    Attributes:
        fingers: The fingers, in order.
        monitor: Timing and thresholds.
        plane: Plane grid and cache.
    """

    fingers: tuple[FingerSettings, ...]
    monitor: MonitorSettings = field(default_factory=MonitorSettings)
    plane: PlaneSettings = field(default_factory=PlaneSettings)

    def finger(self, name: str) -> FingerSettings:
        """Return the settings of the finger called ``name``.

        Raises:
            KeyError: if there is no such finger.
        """
        for settings in self.fingers:
            if settings.name == name:
                return settings
        raise KeyError(name)


# -- finger model: finger, shape and plane --------------------------------------------------


def model_key(settings: FingerSettings, plane: PlaneSettings) -> tuple[object, ...]:
    """Return what a :class:`FingerModel` depends on: finger, shape, grid, cache dir."""
    return (settings.finger.digest(), settings.shape, plane.k2_steps, plane.theta2_steps,
            plane.cache_dir)


class FingerModel:
    """A finger, its contact shape and its precomputed plane, swapped in as one.

    The plane decides the frontier test in O(1) (a dilated mask of the non-stable cells,
    cached per margin) and gives the image; the exact prediction uses the finger and shape.
    The plane is computed for the configured actuator torque.

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        plane: Its grasp-state plane.
        key: What the model was built from (see :func:`model_key`).
        compute_time_s: Wall time spent loading or computing the plane (s).
    """

    def __init__(self, finger: Finger, shape: ContactShape, plane: GraspPlane,
                 key: tuple[object, ...] = (), compute_time_s: float = 0.0) -> None:
        self.finger = finger
        self.shape = shape
        self.plane = plane
        self.key = key
        self.compute_time_s = compute_time_s
        self._m = plane.theta2.size
        self._n = plane.k2_over_l2.size
        self._t0 = finger.theta2_min
        self._tscale = self._m / (finger.theta2_max - finger.theta2_min)
        self._kscale = self._n / finger.l2
        self._masks: dict[int, list[bytes]] = {}
        self._lock = threading.Lock()

    def describe(self) -> str:
        """Describe the plane in words, e.g. ``'200 x 200 cells, point'``."""
        return f'{self._n} x {self._m} cells, {self.shape}'

    def cell(self, k2: float, theta2: float) -> tuple[int, int]:
        """Grid cell ``(theta2 index, k2 index)`` holding (k2 (m), theta2 (rad)), clamped."""
        i = int((theta2 - self._t0) * self._tscale)
        j = int(k2 * self._kscale)
        i = 0 if i < 0 else (self._m - 1 if i >= self._m else i)
        j = 0 if j < 0 else (self._n - 1 if j >= self._n else j)
        return i, j

    def near_unstable(self, k2: float, theta2: float, margin: int) -> bool:
        """Whether a cell within ``margin`` cells (Chebyshev) of the state is non-stable. O(1)."""
        mask = self._masks.get(margin)
        if mask is None:
            mask = self._build_mask(margin)
        i, j = self.cell(k2, theta2)
        return bool(mask[i][j])

    def _build_mask(self, margin: int) -> list[bytes]:
        with self._lock:
            if margin not in self._masks:
                unstable = ~_STABLE_BY_CODE[self.plane.outcome]
                self._masks[margin] = [row.tobytes() for row in
                                       _dilate(unstable, max(int(margin), 0)).astype(np.uint8)]
            return self._masks[margin]


def _dilate(mask: NDArray[np.bool_], margin: int) -> NDArray[np.bool_]:
    """Square (Chebyshev) dilation of a boolean raster by ``margin`` cells."""
    out = mask.copy()
    for axis in (0, 1):
        src = out.copy()
        n = src.shape[axis]
        for d in range(1, min(margin, n - 1) + 1):
            lo = [slice(None)] * 2
            hi = [slice(None)] * 2
            lo[axis], hi[axis] = slice(0, n - d), slice(d, n)
            out[tuple(lo)] |= src[tuple(hi)]
            out[tuple(hi)] |= src[tuple(lo)]
    return out


def build_model(settings: FingerSettings, plane: PlaneSettings) -> FingerModel:
    """Load the finger's plane from the cache or compute it (tens of ms at 200 x 200).

    This is the slow step of a configuration change; the node runs it in a worker thread.
    """
    start = time.perf_counter()
    cache = plane.cache_dir or None
    grid = GraspPlane.load_or_compute(settings.finger, settings.shape, plane.k2_steps,
                                      plane.theta2_steps,
                                      cache_dir=os.path.expanduser(cache) if cache else None)
    return FingerModel(settings.finger, settings.shape, grid, model_key(settings, plane),
                       time.perf_counter() - start)


# -- inputs ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointStateRecord:
    """A sensor_msgs/JointState as plain data.

    Attributes:
        names: Joint names.
        positions: Joint positions (rad), one per name.
        velocities: Joint velocities (rad/s), one per name or empty.
        efforts: Joint efforts (N m), one per name or empty.
        stamp_s: Header stamp (s).
    """

    names: Sequence[str]
    positions: Sequence[float]
    velocities: Sequence[float] = ()
    efforts: Sequence[float] = ()
    stamp_s: float = 0.0


@dataclass(frozen=True)
class ContactRecord:
    """A geometry_msgs/PointStamped contact sample as plain data.

    Attributes:
        stamp_s: Header stamp (s).
        x: Contact location along the phalanx from its own joint (m); NaN = no contact.
        frame_id: Header frame id; '' is accepted for any phalanx.
    """

    stamp_s: float
    x: float
    frame_id: str = ''


@dataclass(frozen=True)
class InputProblem:
    """A rejected input sample.

    Attributes:
        kind: One of :data:`PROBLEM_KINDS`.
        source: Where it came from: 'joint_states' or the contact topic.
        message: What is wrong, in words.
        finger: The finger concerned, '' if the whole message is bad.
    """

    kind: str
    source: str
    message: str
    finger: str = ''


# -- reports -----------------------------------------------------------------------------------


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
        f1: Proximal contact force (N), NaN without grasp state.
        f2: Distal contact force (N), NaN without grasp state.
        time_to_event: Time until the predicted end (s); 0 at rest (a stable end within
            ``rest_travel``), inf when the finger is not moving.
        final_k2_over_l2: Predicted final k2/l2, NaN without grasp state.
        final_theta2: Predicted final theta2 (rad), NaN without grasp state.
        travel: Predicted |change of theta1| until the end (rad).
        theta1_rate: Observed d theta1/dt (rad/s), NaN if unknown.
        proximal_contact: Whether the proximal contact is present.
        distal_contact: Whether the distal contact is present.
        k1: Proximal contact location (m), NaN without proximal contact.
        actuator_torque: Ta used for the prediction (N m).
        actuator_torque_source: 'live' (actuator joint effort) or 'configured'.
        recommended_actuator_torque: Recommended Ta (N m); NaN when none helps.
        recommended_spring_stiffness: Recommended spring stiffness (N m/rad); NaN when none.
        recommendation: The advisor's advice in words ('' without grasp state).
        recommendation_time_s: Clock time (s) the recommendation was computed, NaN if none.
        near_frontier: Whether the frontier test fired.
        contact_shape: The object shape in words.
        plane: The plane in use, in words (', recomputing' while a new one is computed).
        input_problems: Rejected samples of this finger: count and latest, or 'none'.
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
    actuator_torque: float = _NAN
    actuator_torque_source: str = 'configured'
    recommended_actuator_torque: float = _NAN
    recommended_spring_stiffness: float = _NAN
    recommendation: str = ''
    recommendation_time_s: float = _NAN
    near_frontier: bool = False
    contact_shape: str = ''
    plane: str = ''
    input_problems: str = 'none'

    @property
    def contacts(self) -> str:
        """Present contacts: 'proximal+distal', 'distal', 'proximal' or 'none'."""
        names = [n for n, on in zip(CONTACTS, (self.proximal_contact, self.distal_contact),
                                    strict=True) if on]
        return '+'.join(names) or 'none'


_REPORT_DEFAULTS = {f.name: f.default for f in dataclasses.fields(FingerReport)
                    if f.default is not dataclasses.MISSING}


def _report(**fields: Any) -> FingerReport:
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


@dataclass
class Update:
    """Result of feeding one input message to a :class:`Supervisor`.

    Attributes:
        reports: New report of every finger the message updated.
        problems: Problems found in the message (the bad parts were dropped).
    """

    reports: dict[str, FingerReport] = field(default_factory=dict)
    problems: list[InputProblem] = field(default_factory=list)


def _fmt(x: float) -> str:
    return f'{x:.4g}'


def report_key_values(report: FingerReport) -> list[tuple[str, str]]:
    """Diagnostic key-values of a report; units are in the key names."""
    return [
        ('outcome', report.outcome),
        ('k2_over_l2', _fmt(report.k2_over_l2)),
        ('theta2 (rad)', _fmt(report.theta2)),
        ('f1 (N)', _fmt(report.f1)),
        ('f2 (N)', _fmt(report.f2)),
        ('time_to_event (s)', _fmt(report.time_to_event)),
        ('final_k2_over_l2', _fmt(report.final_k2_over_l2)),
        ('final_theta2 (rad)', _fmt(report.final_theta2)),
        ('travel (rad)', _fmt(report.travel)),
        ('theta1_rate (rad/s)', _fmt(report.theta1_rate)),
        ('contacts', report.contacts),
        ('actuator_torque (N m)', _fmt(report.actuator_torque)),
        ('actuator_torque_source', report.actuator_torque_source),
        ('recommended_actuator_torque (N m)', _fmt(report.recommended_actuator_torque)),
        ('recommended_spring_stiffness (N m/rad)', _fmt(report.recommended_spring_stiffness)),
        ('recommendation', report.recommendation),
        ('near_frontier', str(report.near_frontier).lower()),
        ('contact_shape', report.contact_shape),
        ('plane', report.plane),
        ('input_problems', report.input_problems),
        ('stamp (s)', f'{report.stamp_s:.3f}'),
    ]


def finger_status(report: FingerReport, node_name: str = 'grasp_state_monitor') -> Status:
    """Return the status of a finger: ``'<node_name>: <finger>'``, hardware id = finger."""
    return Status(f'{node_name}: {report.finger}', report.finger, report.level, report.message,
                  tuple(report_key_values(report)))


def grasp_state_vector(report: FingerReport) -> list[float]:
    """Return the ``grasp_state`` array of a report, ordered as :data:`GRASP_STATE_LABEL`."""
    return [report.k2_over_l2, report.theta2, report.f1, report.f2, report.time_to_event,
            report.final_k2_over_l2, report.final_theta2, float(report.proximal_contact),
            float(report.distal_contact), float(report.outcome_code)]


def predicted_path(model: FingerModel, report: FingerReport,
                   samples: int = 64) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Contact trajectory from the report's state to its predicted end, for the plane image.

    Samples the trajectory of the state's contact family (paper eq. 14 for a point and a
    line's vertex, eq. 16-17 for a circle) between the parameters beta of the state and of the
    predicted end.

    Returns:
        ``(k2_over_l2, theta2)`` arrays (rad), or None without a slide to draw.
    """
    if not report.distal_contact or not report.travel > 0.0:
        return None
    if not (math.isfinite(report.final_k2_over_l2) and math.isfinite(report.final_theta2)):
        return None
    finger = model.finger
    radius = model.shape.radius if model.shape.kind == 'circle' else 0.0
    fam = ContactFamily(finger.l1, radius)
    k2 = np.array([report.k2_over_l2, report.final_k2_over_l2]) * finger.l2
    th = np.array([report.theta2, report.final_theta2])
    dc, beta = fam.to_param(k2, th)
    betas = np.linspace(beta[0], beta[1], samples)
    pk2, pth = fam.to_state(np.full(samples, dc[0]), betas)
    return np.clip(pk2 / finger.l2, 0.0, 1.0), pth


# -- one finger --------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Joints:
    stamp_s: float
    theta1: float
    theta2: float
    rate: float | None  # measured or estimated d theta1/dt at this sample (rad/s)


@dataclass(frozen=True)
class _Contact:
    stamp_s: float
    x: float


def _at(samples: deque[Any], t: float) -> Any:
    """Return the newest sample stamped at or before ``t``, else the oldest one kept."""
    newest = samples[-1]
    if newest.stamp_s <= t:
        return newest
    for sample in reversed(samples):
        if sample.stamp_s <= t:
            return sample
    return samples[0]


class FingerSupervisor:
    """Supervise one finger from timestamped samples (see the module docstring).

    Args:
        settings: The finger's settings.
        monitor: Timing and thresholds.
        model: Finger model with its plane (see :func:`build_model`).
    """

    #: Cleared by reset() and by a new model, made again on the next update.
    _predictor: LivePredictor | None
    _rec: Recommendation | None

    def __init__(self, settings: FingerSettings, monitor: MonitorSettings,
                 model: FingerModel) -> None:
        self.settings = settings
        self.monitor = monitor
        self._model = model
        self._pending_model = False
        self._lock = threading.Lock()
        self.reset()
        self._problem_count = 0
        self._last_problem = ''
        # (model, pending, problem count) -> shape, plane and input problem texts.
        self._texts: tuple[tuple[object, ...], tuple[str, str, str]] | None = None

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
    def predictor(self) -> LivePredictor | None:
        """The exact predictor of the current model's slides (None before the first one)."""
        return self._predictor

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
            if final:
                self._pending_model = False
            self._rec = None
            self._predictor = None

    def configure(self, settings: FingerSettings, monitor: MonitorSettings) -> None:
        """Apply new joint, frame and timing settings now (the model is swapped separately)."""
        with self._lock:
            self.settings = settings
            self.monitor = monitor
            self._rec = None

    def reset(self) -> None:
        """Forget every sample (e.g. after the clock jumped back); the finger becomes STALE."""
        self._joints: deque[_Joints] = deque(maxlen=_HISTORY)
        self._contacts: dict[str, deque[_Contact]] = {
            w: deque(maxlen=_HISTORY) for w in CONTACTS}
        self._prox_buf, self._dist_buf = self._contacts['proximal'], self._contacts['distal']
        self._memo: tuple[tuple[Any, ...], Any] | None = None
        self._predictor = None
        self._effort: tuple[float, float] | None = None
        self._rec = None
        self._rec_advice = ''
        self._rec_outcome: str | None = None
        self._rec_time = -math.inf

    # -- inputs --------------------------------------------------------------------------------

    def _problem(self, kind: str, source: str, message: str) -> list[InputProblem]:
        self._problem_count += 1
        self._last_problem = message
        return [InputProblem(kind, source, message, self.name)]

    def note_problem(self, problem: InputProblem) -> None:
        """Count a problem of this finger found outside it (e.g. a missing joint)."""
        self._problem_count += 1
        self._last_problem = problem.message

    def on_joints(self, stamp_s: float, theta1: float, theta2: float,
                  theta1_rate: float | None = None,
                  effort: float | None = None) -> list[InputProblem]:
        """Accept a joint sample: theta1, theta2 (rad), d theta1/dt (rad/s), effort (N m).

        ``theta1_rate`` None (or NaN) means "not measured": the rate is then estimated by a
        finite difference of theta1. ``effort`` is the actuator joint's effort, None if not
        given. The sample is dropped, and a problem returned, if an angle is not finite or the
        stamp is older than the last accepted one.
        """
        source = 'joint_states'
        if not (math.isfinite(theta1) and math.isfinite(theta2)):
            return self._problem(
                'non_finite', source,
                f'{source}: finger {self.name}: non-finite joint position '
                f'(theta1 = {theta1}, theta2 = {theta2} rad)')
        last = self._joints[-1] if self._joints else None
        if last is not None and stamp_s < last.stamp_s:
            return self._problem(
                'non_monotonic', source,
                f'{source}: finger {self.name}: stamp {stamp_s:.6f} s is older than the last '
                f'accepted one ({last.stamp_s:.6f} s)')
        rate = theta1_rate if theta1_rate is not None and math.isfinite(theta1_rate) else None
        if rate is None and last is not None:
            dt = stamp_s - last.stamp_s
            if 0.0 < dt <= self.monitor.joint_timeout:
                diff = (theta1 - last.theta1) / dt
                rate = diff if last.rate is None else (
                    last.rate + _RATE_SMOOTHING * (diff - last.rate))
            elif dt == 0.0:
                rate = last.rate
        self._joints.append(_Joints(stamp_s, theta1, theta2, rate))
        if effort is not None:
            self.on_effort(stamp_s, effort)
        return []

    def on_effort(self, stamp_s: float, effort: float) -> None:
        """Accept an actuator effort sample (N m), e.g. from a message without finger joints."""
        if math.isfinite(effort):
            self._effort = (stamp_s, effort)

    def on_contact(self, which: str, stamp_s: float, x: float,
                   frame_id: str = '') -> list[InputProblem]:
        """Accept a contact sample on the ``which`` ('proximal' or 'distal') phalanx.

        ``x`` is the contact location along that phalanx from its own joint (m); NaN means no
        contact. The sample is dropped, and a problem returned, if its frame differs from the
        configured one (an empty frame id is accepted), ``x`` is infinite or outside
        [0, l], or its stamp is older than the last accepted one of that stream.
        """
        if which == 'proximal':
            settings = self.settings
            expected, length = settings.proximal_frame, self._model.finger.l1
        elif which == 'distal':
            settings = self.settings
            expected, length = settings.distal_frame, self._model.finger.l2
        else:
            raise ValueError(f"which must be 'proximal' or 'distal' (got {which!r})")
        if frame_id and expected and frame_id != expected:
            source = self._source(which)
            return self._problem(
                'frame_mismatch', source,
                f"{source}: frame_id '{frame_id}' is not the {which} phalanx frame "
                f"'{expected}'")
        if math.isinf(x):
            source = self._source(which)
            return self._problem('non_finite', source, f'{source}: contact x = {x} is infinite')
        if not math.isnan(x) and not -_LENGTH_TOLERANCE * length <= x <= length * (
                1.0 + _LENGTH_TOLERANCE):
            source = self._source(which)
            return self._problem(
                'contact_out_of_range', source,
                f'{source}: contact x = {x:.6g} lies outside the {which} phalanx '
                f'[0, {length:.6g}]')
        stream = self._contacts[which]
        if stream and stamp_s < stream[-1].stamp_s:
            source = self._source(which)
            return self._problem(
                'non_monotonic', source,
                f'{source}: stamp {stamp_s:.6f} s is older than the last accepted one '
                f'({stream[-1].stamp_s:.6f} s)')
        stream.append(_Contact(stamp_s, x))
        return []

    def _source(self, which: str) -> str:
        return self.settings.topic(which) or f'{self.name}/contact/{which}'

    # -- update --------------------------------------------------------------------------------

    def _stale(self, now_s: float, message: str, model: FingerModel) -> FingerReport:
        self._rec = None
        self._rec_outcome = None
        joints = self._joints[-1] if self._joints else None
        shape_text, plane_text, problems_text = self._context(model)
        return _report(
            finger=self.name, level=Level.STALE, outcome=STALE, outcome_code=STALE_CODE,
            message=message, now_s=now_s,
            stamp_s=joints.stamp_s if joints else _NAN,
            theta2=joints.theta2 if joints else _NAN,
            contact_shape=shape_text, plane=plane_text, input_problems=problems_text)

    def _context(self, model: FingerModel) -> tuple[str, str, str]:
        """Return the shape, plane and input problem texts of a report (kept until changed)."""
        key = (model, self._pending_model, self._problem_count, self._last_problem)
        texts = self._texts
        if texts is None or texts[0] != key:
            texts = self._texts = (key, (str(model.shape), self._plane_text(model),
                                         self._problems_text()))
        return texts[1]

    def _plane_text(self, model: FingerModel) -> str:
        text = model.describe()
        return text + ', recomputing' if self._pending_model else text

    def _problems_text(self) -> str:
        if not self._problem_count:
            return 'none'
        return f'{self._problem_count} (latest: {self._last_problem})'

    def update(self, now_s: float) -> FingerReport:
        """Compute the finger's report at clock time ``now_s`` (s); see the module docstring."""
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
        model = self._model
        mon = self.monitor
        joints_buf = self._joints
        if not joints_buf:
            settings = self.settings
            return self._stale(
                now_s, f'no input yet: no joint state for {settings.proximal_joint}, '
                       f'{settings.distal_joint}', model)
        newest = joints_buf[-1]
        t_joint = newest.stamp_s
        age = now_s - t_joint
        if age > mon.joint_timeout:
            return self._stale(
                now_s, f'joint state is {age:.2f} s old (joint_timeout {mon.joint_timeout:g} s)',
                model)
        prox_buf, dist_buf = self._prox_buf, self._dist_buf
        if not prox_buf or not dist_buf:
            settings = self.settings
            missing = [settings.topic(w) or w for w in CONTACTS if not self._contacts[w]]
            return self._stale(now_s, f"no input yet: no contact message on {', '.join(missing)}",
                               model)
        # Join by header stamp: evaluate at the newest time every live stream has reached; a
        # contact stream more than contact_timeout behind the newest sample counts as lost.
        t_prox, t_dist = prox_buf[-1].stamp_s, dist_buf[-1].stamp_s
        t_newest = max(t_joint, t_prox, t_dist)
        prox_live = t_newest - t_prox <= mon.contact_timeout
        dist_live = t_newest - t_dist <= mon.contact_timeout
        t_data = t_joint
        if prox_live and t_prox < t_data:
            t_data = t_prox
        if dist_live and t_dist < t_data:
            t_data = t_dist
        joints = newest if t_joint <= t_data else _at(joints_buf, t_data)
        prox = (prox_buf[-1] if t_prox <= t_data else _at(prox_buf, t_data)) if prox_live else None
        dist = (dist_buf[-1] if t_dist <= t_data else _at(dist_buf, t_data)) if dist_live else None
        has_prox = prox is not None and not math.isnan(prox.x)
        has_dist = dist is not None and not math.isnan(dist.x)
        finger = model.finger
        ta, source = finger.actuator.torque, 'configured'
        effort = self._effort
        if effort is not None and self.settings.actuator_joint:
            e_stamp, e_value = effort
            if e_value > 0.0 and abs(t_data - e_stamp) <= mon.joint_timeout:
                ta, source = e_value, 'live'
        # The same joined samples (one message of each stream triggers an update) are not
        # predicted twice, and with only_if_new they are not reported twice either.
        key = (id(model), joints, prox if has_prox else None, dist if has_dist else None, ta)
        memo = self._memo
        if memo is not None and memo[0] == key:
            if only_if_new:
                return None
            known = memo[1]
        else:
            known = None
        rate = joints.rate
        shape_text, plane_text, problems_text = self._context(model)
        if not has_dist:
            self._memo = (key, None)
            self._rec = None
            self._rec_outcome = None
            text = 'no object in contact'
            if has_prox:
                text += ' at the distal phalanx (proximal contact only)'
            return _report(
                finger=self.name, level=Level.OK, outcome=NO_CONTACT,
                outcome_code=NO_CONTACT_CODE, message=text, now_s=now_s, stamp_s=t_data,
                theta2=joints.theta2, theta1_rate=rate if rate is not None else _NAN,
                proximal_contact=has_prox, distal_contact=False,
                k1=prox.x if prox is not None and has_prox else _NAN, actuator_torque=ta,
                actuator_torque_source=source, contact_shape=shape_text, plane=plane_text,
                input_problems=problems_text)

        assert dist is not None
        shape = model.shape
        l1, l2 = finger.l1, finger.l2
        k2 = min(max(dist.x, 1e-9 * l2), l2)
        k1 = min(max(prox.x, 1e-9 * l1), l1) if prox is not None and has_prox else None
        theta2 = joints.theta2
        if known is not None:
            f1, f2, pred = known
        else:
            f1, f2 = contact_forces_at(finger, k1 if k1 is not None else 0.5 * l1, k2, theta2,
                                       torque=ta)
            predictor = self._predictor
            if predictor is None or predictor.finger is not finger or predictor.shape is not shape:
                predictor = self._predictor = LivePredictor(finger, shape)
            pred = predictor.predict_grasp(k1, k2, theta2, ta)
            self._memo = (key, (f1, f2, pred))
        held = k1 is not None and f1 >= 0.0 and f2 >= 0.0
        outcome = pred.outcome
        travel = pred.travel
        stable = outcome in _STABLE
        rest_travel = mon.rest_travel
        at_rest = travel <= rest_travel
        if travel == 0.0 or (stable and at_rest):
            tte = 0.0  # at rest
        elif rate is None:
            tte = math.inf
        else:
            tte = pred.time_to_event(rate)
        near = (not held and stable and at_rest and outcome is not Outcome.STABLE_FRICTION
                and model.near_unstable(k2, theta2, mon.frontier_margin))
        level = _level(outcome, held, travel, near, rest_travel)
        value = _VALUE[outcome]
        rec = self._recommendation(now_s, value, finger, shape, k2, theta2, ta, k1)
        advice = self._rec_advice
        message = _describe(pred, held, f1, f2, tte, l2, near, mon.frontier_margin, at_rest,
                            advice)
        return _report(
            finger=self.name, level=level, outcome=value, outcome_code=_CODE[outcome],
            message=message, now_s=now_s, stamp_s=t_data, theta2=theta2,
            k2_over_l2=k2 / l2, f1=f1, f2=f2, time_to_event=tte,
            final_k2_over_l2=pred.final_k2 / l2, final_theta2=pred.final_theta2,
            travel=travel, theta1_rate=rate if rate is not None else _NAN,
            proximal_contact=has_prox, distal_contact=True,
            k1=k1 if k1 is not None else _NAN, actuator_torque=ta,
            actuator_torque_source=source,
            recommended_actuator_torque=_or_nan(rec.torque),
            recommended_spring_stiffness=_or_nan(rec.stiffness),
            recommendation=advice, recommendation_time_s=self._rec_time,
            near_frontier=near, contact_shape=shape_text, plane=plane_text,
            input_problems=problems_text)

    def _recommendation(self, now_s: float, outcome: str, finger: Finger, shape: ContactShape,
                        k2: float, theta2: float, ta: float, k1: float | None) -> Recommendation:
        rec = self._rec
        period = self.monitor.recommendation_period
        if (rec is None or outcome != self._rec_outcome or now_s - self._rec_time >= period
                or now_s < self._rec_time):
            rec = recommend(finger, shape, k2, theta2, ta, k1)
            self._rec = rec
            self._rec_advice = _advice(rec)
            self._rec_outcome = outcome
            self._rec_time = now_s
        return rec


def _or_nan(x: float | None) -> float:
    return _NAN if x is None else float(x)


def _advice(rec: Recommendation) -> str:
    """Return the advisor's message without its leading 'OUTCOME: '."""
    head = f'{rec.outcome.value}: '
    return rec.message[len(head):] if rec.message.startswith(head) else rec.message


def _level(outcome: Outcome, held: bool, travel: float, near: bool,
           rest_travel: float) -> Level:
    if not outcome.is_stable:
        return Level.ERROR
    if held:
        return Level.OK
    if outcome is Outcome.STABLE_FRICTION or travel > rest_travel or near:
        return Level.WARN
    return Level.OK


def _when(tte: float) -> str:
    if tte == 0.0:
        return 'now'
    if math.isinf(tte):
        return 'once the finger moves (no motion observed)'
    return f'in {tte:.2f} s'


_ENDS = {
    Outcome.STABLE_EQUILIBRIUM: 'comes to rest on the equilibrium locus',
    Outcome.STABLE_JOINT_LIMIT: 'is stopped by the distal joint limit',
    Outcome.STABLE_FRICTION: 'is then held by friction',
    Outcome.STABLE_TWO_CONTACT: 'reaches the distal joint and rests on both phalanges',
}
_RESTS = {
    Outcome.STABLE_EQUILIBRIUM: 'object at rest on the equilibrium locus',
    Outcome.STABLE_JOINT_LIMIT: 'object at rest against the distal joint limit',
    Outcome.STABLE_FRICTION: 'object held by friction',
    Outcome.STABLE_TWO_CONTACT: 'object at rest against both phalanges',
}


def _describe(pred: Prediction, held: bool, f1: float, f2: float, tte: float, l2: float,
              near: bool, margin: int, at_rest: bool, advice: str) -> str:
    """Say what happens next, in words (``advice``: the advisor's, see :func:`_advice`)."""
    if held:
        return f'stable two-contact grasp: f1 = {f1:.3g} N, f2 = {f2:.3g} N'
    outcome = pred.outcome
    if outcome in _STABLE:
        end = f'k2/l2 = {pred.final_k2 / l2:.2f}, theta2 = {pred.final_theta2:.2f} rad'
        if at_rest:
            text = f'{_RESTS[outcome]} at {end}'
            if outcome is Outcome.STABLE_FRICTION:
                text += ': it slides if friction drops'
        else:
            motion = 'closing' if pred.theta1_direction > 0 else 'opening'
            text = f'object slides ({motion}) and {_ENDS[outcome]} {_when(tte)} at {end}'
        if near:
            text += f'; near a frontier: a non-stable outcome lies within {margin} plane cells'
        return text
    if outcome.is_ejection:
        motion = 'closing' if outcome is Outcome.EJECTION_CLOSING else 'opening'
        text = (f'object will be ejected while {motion} {_when(tte)} at '
                f'k2/l2 = {pred.final_k2 / l2:.2f}')
    elif outcome is Outcome.DISTAL_CONTACT_LOST:
        if pred.travel == 0.0:
            text = (f'distal contact is being lost: f2 = {f2:.3g} N < 0 '
                    '(hyperflexion or hyperextension)')
        else:
            text = (f'distal contact will be lost (f2 < 0: hyperflexion or hyperextension) '
                    f'{_when(tte)} at theta2 = {pred.final_theta2:.2f} rad')
    else:
        text = (f'spring degeneracy {_when(tte)} at theta2 = {pred.final_theta2:.2f} rad: '
                'no equilibrium can be reached')
    return f'{text}; {advice}'


# -- several fingers ---------------------------------------------------------------------------


class Supervisor:
    """Supervise the fingers of a hand (see the module docstring).

    Args:
        config: Fingers, timing and plane settings.
        models: Prebuilt models by finger name; missing ones are built now
            (:func:`build_model`, synchronously).
    """

    def __init__(self, config: MonitorConfig,
                 models: Mapping[str, FingerModel] | None = None) -> None:
        models = dict(models or {})
        self.config = config
        self.fingers: dict[str, FingerSupervisor] = {}
        for settings in config.fingers:
            model = models.get(settings.name) or build_model(settings, config.plane)
            self.fingers[settings.name] = FingerSupervisor(settings, config.monitor, model)
        self._routes = self._build_routes(config)
        self._indices: tuple[tuple[str, ...], list[Any], list[Any]] | None = None
        self._counts = dict.fromkeys(PROBLEM_KINDS, 0)
        self._latest_problem: InputProblem | None = None
        self._latest_problem_s = -math.inf

    @staticmethod
    def _build_routes(config: MonitorConfig) -> dict[str, tuple[str, str]]:
        routes = {}
        for settings in config.fingers:
            for which in CONTACTS:
                routes[settings.topic(which).lstrip('/')] = (settings.name, which)
        return routes

    # -- configuration ----------------------------------------------------------------------

    def apply_config(self, config: MonitorConfig) -> list[str]:
        """Apply a new configuration with the same fingers.

        Joint names, frames, topics and timing apply now. The fingers whose model (finger,
        shape, plane grid or cache) changed are marked as recomputing and returned: build
        their models (:func:`build_model`) and :meth:`set_model` them; the old model serves
        until then.

        Raises:
            ValueError: if the finger names differ from the current ones.
        """
        names = [f.name for f in config.fingers]
        if names != list(self.fingers):
            raise ValueError(f'fingers cannot change at runtime (got {names}, '
                             f'running {list(self.fingers)})')
        changed = []
        for settings in config.fingers:
            sup = self.fingers[settings.name]
            sup.configure(settings, config.monitor)
            if sup.model.key != model_key(settings, config.plane):
                sup.begin_model_change()
                changed.append(settings.name)
        self.config = config
        self._routes = self._build_routes(config)
        self._indices = None
        return changed

    def set_model(self, name: str, model: FingerModel, final: bool = True) -> None:
        """Swap in a new model for finger ``name`` (thread-safe)."""
        self.fingers[name].set_model(model, final)

    def reset(self) -> None:
        """Forget every sample of every finger (e.g. after the clock jumped back)."""
        for sup in self.fingers.values():
            with sup._lock:
                sup.reset()

    # -- inputs ------------------------------------------------------------------------------

    def _record(self, problems: list[InputProblem], now_s: float) -> None:
        for problem in problems:
            self._counts[problem.kind] = self._counts.get(problem.kind, 0) + 1
            self._latest_problem = problem
            self._latest_problem_s = now_s

    def on_joint_state(self, record: JointStateRecord, now_s: float) -> Update:
        """Split a joint-state message between the fingers and update those it names.

        A message whose position, velocity or effort array (when not empty) differs in length
        from its names is dropped whole. A message naming one joint of a finger but not the
        other is dropped for that finger; one naming neither is not for that finger (its
        actuator effort, if named, is still used).
        """
        update = Update()
        names = record.names
        n = len(names)
        lengths = (len(record.positions), len(record.velocities), len(record.efforts))
        if lengths[0] != n or lengths[1] not in (0, n) or lengths[2] not in (0, n):
            update.problems.append(InputProblem(
                'unequal_arrays', 'joint_states',
                f'joint_states: {n} names but {lengths[0]} positions, {lengths[1]} velocities, '
                f'{lengths[2]} efforts (velocity and effort may be empty)'))
            self._record(update.problems, now_s)
            return update
        stamp = record.stamp_s
        vel, eff = record.velocities, record.efforts
        for name, sup, i1, i2, ia in self._joint_indices(names):
            settings = sup.settings
            effort = float(eff[ia]) if ia is not None and eff else None
            if i1 is None and i2 is None:
                if effort is not None:
                    sup.on_effort(stamp, effort)
                continue
            if i1 is None or i2 is None:
                absent = settings.proximal_joint if i1 is None else settings.distal_joint
                problem = InputProblem(
                    'missing_joint', 'joint_states',
                    f"joint_states: finger {name}: joint '{absent}' is missing "
                    f"(names: {', '.join(names)})", name)
                sup.note_problem(problem)
                update.problems.append(problem)
                continue
            rate = float(vel[i1]) if vel else None
            problems = sup.on_joints(stamp, float(record.positions[i1]),
                                     float(record.positions[i2]), rate, effort)
            if problems:
                update.problems.extend(problems)
            elif (report := sup.update_if_new(now_s)) is not None:
                update.reports[name] = report
        if update.problems:
            self._record(update.problems, now_s)
        return update

    def _joint_indices(self, names: Sequence[str]
                       ) -> list[tuple[str, FingerSupervisor, int | None, int | None, int | None]]:
        """Per finger: (name, supervisor, proximal, distal and actuator index in ``names``).

        Kept for the last list of names (a robot publishes the same names every time).
        """
        key = names if type(names) is tuple else tuple(names)
        cached = self._indices
        if cached is not None and cached[0] == key and all(
                sup.settings is settings for sup, settings in cached[2]):
            return cached[1]
        index = {name: i for i, name in enumerate(key)}
        out = []
        for name, sup in self.fingers.items():
            settings = sup.settings
            out.append((name, sup, index.get(settings.proximal_joint),
                        index.get(settings.distal_joint),
                        index.get(settings.actuator_joint) if settings.actuator_joint else None))
        self._indices = (key, out, [(sup, sup.settings) for sup in self.fingers.values()])
        return out

    def on_contact(self, finger: str, which: str, record: ContactRecord, now_s: float) -> Update:
        """Accept a contact sample of ``finger`` ('proximal' or 'distal' phalanx) and update."""
        sup = self.fingers[finger]
        update = Update()
        problems = sup.on_contact(which, record.stamp_s, record.x, record.frame_id)
        if problems:
            update.problems.extend(problems)
            self._record(problems, now_s)
        elif (report := sup.update_if_new(now_s)) is not None:
            update.reports[finger] = report
        return update

    def contact_route(self, topic: str) -> tuple[str, str] | None:
        """``(finger, which)`` of a contact topic (leading '/' ignored), None if unknown."""
        return self._routes.get(topic.lstrip('/'))

    def on_contact_topic(self, topic: str, record: ContactRecord, now_s: float) -> Update:
        """Like :meth:`on_contact`, routed by topic; an unknown topic yields an empty update."""
        route = self.contact_route(topic)
        if route is None:
            return Update()
        return self.on_contact(route[0], route[1], record, now_s)

    # -- outputs -----------------------------------------------------------------------------

    def update_all(self, now_s: float) -> dict[str, FingerReport]:
        """Return the reports of every finger at clock time ``now_s`` (s)."""
        return {name: sup.update(now_s) for name, sup in self.fingers.items()}

    @property
    def problem_counts(self) -> dict[str, int]:
        """Number of input problems of each kind since the start."""
        return dict(self._counts)

    def inputs_status(self, now_s: float, node_name: str = 'grasp_state_monitor') -> Status:
        """Return the ``'<node_name>: inputs'`` status.

        WARN while a problem arrived in the last :data:`INPUT_PROBLEM_HOLD_S` s (message: the
        latest problem), else OK. Key-values count the problems of each kind.
        """
        values = [(f'{kind} (count)', str(self._counts.get(kind, 0))) for kind in PROBLEM_KINDS]
        latest = self._latest_problem
        values.append(('latest_problem', latest.message if latest else 'none'))
        recent = latest is not None and 0.0 <= now_s - self._latest_problem_s <= (
            INPUT_PROBLEM_HOLD_S)
        if recent:
            assert latest is not None
            level, message = Level.WARN, latest.message
        elif latest is not None:
            level, message = Level.OK, f'no input problem in the last {INPUT_PROBLEM_HOLD_S:g} s'
        else:
            level, message = Level.OK, 'no input problem'
        return Status(f'{node_name}: inputs', node_name, level, message, tuple(values))
