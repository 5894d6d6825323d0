"""The supervisor of a hand: its fingers, the routing of inputs, and the ``inputs`` status.

:class:`Supervisor` splits a JointState-like
:class:`~grasp_state_monitor.supervision.records.JointStateRecord` between its fingers
(:class:`~grasp_state_monitor.supervision.finger.FingerSupervisor`), routes
:class:`~grasp_state_monitor.supervision.records.ContactRecord` samples by finger or by
topic, and keeps the counts of input problems for the ``inputs`` status. Times in s (the
caller's clock ``now_s``: bag time during a replay).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import math
from typing import Any

from grasp_state_monitor.supervision.finger import FingerSupervisor
from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.model import build_model, FingerModel, model_key
from grasp_state_monitor.supervision.records import (
    ContactRecord,
    ImuRecord,
    InputProblem,
    JointStateRecord,
    PROBLEM_KINDS,
    TactileRecord,
)
from grasp_state_monitor.supervision.report import FingerReport, Status
from grasp_state_monitor.supervision.settings import CONTACTS, MonitorConfig

__all__ = ['INPUT_PROBLEM_HOLD_S', 'Supervisor', 'Update']

#: Input problems keep the ``inputs`` status at WARN for this long after the latest (s).
INPUT_PROBLEM_HOLD_S = 5.0


@dataclass
class Update:
    """Result of feeding one input message to a :class:`Supervisor`.

    Attributes:
        reports: New report of every finger the message updated.
        problems: Problems found in the message (the bad parts were dropped).
    """

    reports: dict[str, FingerReport] = field(default_factory=dict)
    problems: list[InputProblem] = field(default_factory=list)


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
        self._tactile = self._tactile_routes(config)
        self._indices: tuple[tuple[str, ...], list[Any], list[Any]] | None = None
        self._counts = dict.fromkeys(PROBLEM_KINDS, 0)
        self._latest_problem: InputProblem | None = None
        self._latest_problem_s = -math.inf

    @staticmethod
    def _build_routes(config: MonitorConfig) -> dict[str, tuple[str, str]]:
        routes = {}
        for settings in config.fingers:
            if settings.tactile is not None:   # its contacts come from its pad
                continue
            for which in CONTACTS:
                routes[settings.topic(which).lstrip('/')] = (settings.name, which)
        return routes

    @staticmethod
    def _tactile_routes(config: MonitorConfig) -> dict[str, str]:
        """Pad frame and pad IMU topics (leading '/' stripped) -> finger."""
        routes = {}
        for s in config.fingers:
            if s.tactile is not None:
                routes[s.tactile.topic.lstrip('/')] = s.name
                if s.tactile.imu_topic:
                    routes[s.tactile.imu_topic.lstrip('/')] = s.name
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
        self._tactile = self._tactile_routes(config)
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

    def restart(self) -> None:
        """Start afresh, as a new supervisor: forget every sample and every problem counted.

        What a replay does before each bag (or before it replays a bag again another way),
        so that nothing of one run reaches the next.
        """
        for sup in self.fingers.values():
            sup.restart()
        self._counts = dict.fromkeys(PROBLEM_KINDS, 0)
        self._latest_problem = None
        self._latest_problem_s = -math.inf

    # -- inputs ------------------------------------------------------------------------------

    def _record(self, problems: list[InputProblem], now_s: float) -> None:
        for problem in problems:
            self._counts[problem.kind] = self._counts.get(problem.kind, 0) + 1
            if now_s >= self._latest_problem_s:
                self._latest_problem = problem
                self._latest_problem_s = now_s

    def record_problems(self, problems: list[InputProblem], now_s: float) -> None:
        """Count problems that a finger's checks found at clock time ``now_s`` (s).

        For a caller that feeds a finger's supervisor itself (the batch replay); the latest
        problem is the one of the latest ``now_s``, whatever the order of the calls.
        """
        self._record(problems, now_s)

    def on_joint_state(self, record: JointStateRecord, now_s: float) -> Update:
        """Split a joint-state message between the fingers and update those it names.

        A message whose position, velocity or effort array (when not empty) differs in length
        from its names, or that names a joint twice, is dropped whole. A message naming one
        joint of a finger but not the other is dropped for that finger; one naming neither is
        not for that finger (its actuator effort, if named, is still used).
        """
        update = Update()
        n = len(record.names)
        if len(record.positions) != n or len(record.velocities) not in (0, n) or len(
                record.efforts) not in (0, n):
            update.problems.append(_unequal_arrays(record))
        elif len(set(record.names)) != n:
            update.problems.append(_duplicate_joint(record))
        else:
            for name, sup, i1, i2, ia in self._joint_indices(record.names):
                self._feed_joints(update, record, now_s, name, sup, i1, i2, ia)
        if update.problems:
            self._record(update.problems, now_s)
        return update

    @staticmethod
    def _feed_joints(update: Update, record: JointStateRecord, now_s: float, name: str,
                     sup: FingerSupervisor, i1: int | None, i2: int | None, ia: int | None
                     ) -> None:
        """Feed one finger its part of a joint-state message; add its report or problems.

        ``i1``, ``i2``, ``ia``: indices of its proximal, distal and actuator joint in the
        message (None: not named).
        """
        eff = record.efforts
        effort = float(eff[ia]) if ia is not None and eff else None
        if sup.estimator is not None:
            if ia is not None:
                Supervisor._report(update, name, sup, now_s, sup.on_driver(
                    record.stamp_s, float(record.positions[ia]), effort, now_s))
            return
        if i1 is None and i2 is None:
            if effort is not None:
                sup.on_effort(record.stamp_s, effort)
            return
        if i1 is None or i2 is None:
            problem = _missing_joint(record, sup, i1 is None)
            sup.note_problem(problem)
            update.problems.append(problem)
            return
        vel = record.velocities
        Supervisor._report(update, name, sup, now_s, sup.on_joints(
            record.stamp_s, float(record.positions[i1]), float(record.positions[i2]),
            float(vel[i1]) if vel else None, effort, now_s))

    @staticmethod
    def _report(update: Update, name: str, sup: FingerSupervisor, now_s: float,
                problems: list[InputProblem]) -> None:
        """Add a finger's problems to ``update``, or its new report if it has none."""
        if problems:
            update.problems.extend(problems)
        elif (report := sup.update_if_new(now_s)) is not None:
            update.reports[name] = report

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
        problems = sup.on_contact(which, record.stamp_s, record.x, record.frame_id, now_s)
        if problems:
            update.problems.extend(problems)
            self._record(problems, now_s)
        elif (report := sup.update_if_new(now_s)) is not None:
            update.reports[finger] = report
        return update

    def on_tactile(self, finger: str, record: TactileRecord, now_s: float) -> Update:
        """Accept a pressure frame of ``finger``'s pad and update (inputs driver_tactile)."""
        update = Update()
        self._report(update, finger, self.fingers[finger], now_s,
                     self.fingers[finger].on_tactile(record, now_s))
        if update.problems:
            self._record(update.problems, now_s)
        return update

    def on_imu(self, finger: str, record: ImuRecord, now_s: float) -> Update:
        """Accept a sample of ``finger``'s pad IMU (inputs driver_tactile): problems only."""
        problems = self.fingers[finger].on_imu(record, now_s)
        if problems:
            self._record(problems, now_s)
        return Update(problems=problems)

    def tactile_route(self, topic: str) -> str | None:
        """Return the finger whose pad (frames or IMU) publishes on ``topic``, or None.

        A leading '/' is ignored.
        """
        return self._tactile.get(topic.lstrip('/'))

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
        """Number of input problems of each kind that occurred since the start."""
        return {kind: n for kind, n in self._counts.items() if n}

    @property
    def latest_problem(self) -> InputProblem | None:
        """The latest input problem since the start, None if none."""
        return self._latest_problem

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


def _unequal_arrays(record: JointStateRecord) -> InputProblem:
    """Return the problem of a joint-state message whose arrays and names differ in length."""
    n = len(record.names)
    lengths = (len(record.positions), len(record.velocities), len(record.efforts))
    return InputProblem(
        'unequal_arrays', 'joint_states',
        f'joint_states: {n} names but {lengths[0]} positions, {lengths[1]} velocities, '
        f'{lengths[2]} efforts (velocity and effort may be empty)')


def _duplicate_joint(record: JointStateRecord) -> InputProblem:
    """Return the problem of a joint-state message that names a joint twice."""
    names = list(record.names)
    twice = next(name for i, name in enumerate(names) if name in names[:i])
    return InputProblem('duplicate_joint', 'joint_states',
                        f'joint_states: joint {twice!r} is named twice (which position is '
                        'it?): the message is dropped')


def _missing_joint(record: JointStateRecord, sup: FingerSupervisor,
                   proximal: bool) -> InputProblem:
    """Return the problem of a message naming one joint of a finger but not the other."""
    settings = sup.settings
    absent = settings.proximal_joint if proximal else settings.distal_joint
    return InputProblem(
        'missing_joint', 'joint_states',
        f"joint_states: finger {sup.name}: joint '{absent}' is missing "
        f"(names: {', '.join(record.names)})", sup.name)
