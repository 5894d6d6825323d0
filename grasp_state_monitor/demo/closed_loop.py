"""Closed-loop catalogue: predicted ejections in MuJoCo, run open loop, with the guard, naive.

Each :class:`Case` is a MuJoCo scenario whose start the monitor predicts as an ejection, and
the actuator limits of its hand. :func:`run_case` closes the loop in the process, without
DDS: at every simulated sample (200 Hz) the sample feeds the monitor's
:class:`~grasp_state_monitor.supervision.supervisor.Supervisor` (the live torque comes from
the actuator's effort, as with ``joints.actuator``), and a policy answers with the commands:

* ``open``: open loop, the commands stay;
* ``guard``: :func:`~grasp_state_monitor.supervision.guard_policy.step` on the monitor's
  outcome and recommendations, as the guard node decides: torque and stiffness ramped at
  their rate limits, "open and regrasp" passed to the simulator
  (:class:`~grasp_state_monitor.sim.simulate.Command`);
* ``naive``: ramp the torque to ``torque_max`` on any warning (level WARN or ERROR);
* ``once`` (not in the table): the guard, but on the first warning's recommendation alone,
  never updated (the advice applied open loop, as one would from a single prediction).

The monitor learns the live spring stiffness as it learns the live torque: at each change
of the command, its finger's stiffness is set to the commanded one, as a change of the
parameter ``<finger>.model.spring.stiffness`` does on the node (here the plane is
recomputed before the next sample; the node serves the old one meanwhile). A regrasp
counts as handled when the object is released intact and the second grasp, from the
scenario's regrasp start, holds (see :mod:`grasp_state_monitor.sim.simulate`).

Three kinds of finger (Table 1 set 2 at l1 = 0.05 m, point object, Ta = 0.02 N m):

* ``spring``: distal spring K = 0.001 N m/rad, Ta in [0.002, 0.04] N m at 0.05 N m/s:
  the torque moves the equilibrium (``slow_*``: the same at 0.01 N m/s, where the change
  takes longer than the slide; ``thick_*``: phalanges 5 mm thick, their contact surfaces
  2.5 mm from the joint axes);
* ``stiffness``: the same spring, changed at runtime in [0.0005, 0.01] N m/rad at
  0.02 N m/rad/s, the torque fixed (the monitor's torque limits are Ta itself);
* ``no_spring``: no spring: the outcome does not depend on Ta, only a regrasp helps.

The contact-surface offset (phalanx thickness) enters the trajectories: a rod of radius r on
a surface at distance d from the joint axes moves, relative to the axis line, as a circle
of radius r + d. The monitor describes the object so (:attr:`Case.circle_radius`: the
simulator's rod, :data:`ROD_RADIUS`, plus the case's ``surface_offset``), or as a point
(``shape='point'``, offset and rod ignored); :func:`catalogue_table` runs either.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
import math
from typing import Any

from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.sim import DistalStart, Scenario, simulate
from grasp_state_monitor.sim.simulate import Command
from grasp_state_monitor.supervision import guard_policy
from grasp_state_monitor.supervision.guard_policy import (
    Action,
    GuardLimits,
    GuardState,
    MonitorView,
    StiffnessLimits,
)
from grasp_state_monitor.supervision.supervisor import (
    build_model,
    ContactRecord,
    FingerReport,
    FingerSettings,
    JointStateRecord,
    Level,
    MonitorConfig,
    MonitorSettings,
    PlaneSettings,
    Supervisor,
)

__all__ = ['CASES', 'JOINTS', 'POLICIES', 'ROD_RADIUS', 'Case', 'Loop', 'Result',
           'catalogue_table', 'feed_sample', 'finger_model', 'finger_settings',
           'finger_supervisor', 'format_table', 'run_case']

L1 = 0.05
TA = 0.02
#: Radius (m) of the rod that the simulator uses for a point object (0.01 l1).
ROD_RADIUS = 0.01 * L1
JOINTS = ('finger_joint_1', 'finger_joint_2', 'finger_actuator')
#: The policies, in the order of the table.
POLICIES = ('open', 'guard', 'naive')
#: Plane grid of the monitor in the loop (the plane serves the frontier test only here).
PLANE_STEPS = 60


def finger_model(kind: str) -> dict[str, Any]:
    """Return the 'model' mapping of a catalogue finger: 'spring', 'stiffness', 'no_spring'."""
    model: dict[str, Any] = {
        'l1': L1, 'l2': L1 * 2.0 / 3.0,
        'transmission': {'type': 'linkage', 'a': L1 * 2.0 / 3.0, 'b': L1, 'c': L1 / 3.0,
                         'psi': math.pi / 2},
        'spring': {'stiffness': 0.001, 'rest_angle': 0.0}, 'friction': 0.0,
        'theta2_min': 0.0, 'theta2_max': math.pi / 2,
        'actuator': {'torque': TA, 'torque_min': 0.002, 'torque_max': 0.04},
    }
    if kind == 'stiffness':
        model['spring'].update(stiffness_min=0.0005, stiffness_max=0.01)
        model['actuator'].update(torque_min=TA, torque_max=TA)
    elif kind == 'no_spring':
        model['spring']['stiffness'] = 0.0
    elif kind != 'spring':
        raise ValueError(f'kind: one of spring, stiffness, no_spring (got {kind!r})')
    return model


@dataclass(frozen=True)
class Case:
    """One scenario of the catalogue.

    Attributes:
        name: Identifier.
        kind: 'spring', 'stiffness' or 'no_spring' (module docstring).
        start: Distal-only start (k2/l2, theta2 in rad).
        limits: The guard's limits (N m, N m/s; the spring's N m/rad, N m/rad/s).
        regrasp_start: Where a regrasp places the object (k2/l2, theta2 in rad).
        surface_offset: Distance of the phalanges' contact surfaces from the joint axes (m):
            half the thickness of a phalanx centred on its axis.
    """

    name: str
    kind: str
    start: tuple[float, float]
    limits: GuardLimits
    regrasp_start: tuple[float, float] = (0.3, math.radians(30.0))
    surface_offset: float = 0.0

    @property
    def circle_radius(self) -> float:
        """Radius (m) of the circle that the rod is to the monitor: rod + surface offset."""
        return ROD_RADIUS + self.surface_offset

    def scenario(self) -> Scenario:
        """Return the MuJoCo scenario of the case (6 s at most)."""
        l2 = L1 * 2.0 / 3.0
        return Scenario(name=self.name, model=finger_model(self.kind),
                        contact={'shape': 'point'},
                        start=DistalStart(k2=self.start[0] * l2, theta2=self.start[1]),
                        duration=6.0, regrasp_start=DistalStart(
                            k2=self.regrasp_start[0] * l2, theta2=self.regrasp_start[1]),
                        surface_offset=self.surface_offset)

    def initial_state(self) -> GuardState:
        """Return the commands before any action: Ta, and K with the stiffness lever."""
        k0 = finger_model(self.kind)['spring']['stiffness']
        return GuardState(TA, False, k0 if self.limits.stiffness else math.nan)


_TORQUE = GuardLimits(torque_min=0.002, torque_max=0.04, rate_limit=0.05, open_torque=0.0)
_STIFF = replace(_TORQUE, stiffness=StiffnessLimits(0.0005, 0.01, 0.02))
_SLOW = replace(_TORQUE, rate_limit=0.01)


def _cases() -> tuple[Case, ...]:
    deg = math.radians
    spring = [(0.88, 0.0), (0.90, 0.05), (0.91, 0.15), (0.93, 0.20), (0.94, 0.30),
              (0.96, 0.35), (0.97, 0.45), (0.98, 0.55)]
    out = [Case(f'spring_{k:.2f}_{t:.2f}', 'spring', (k, t), _TORQUE) for k, t in spring]
    out += [Case(f'slow_{k:.2f}_{t:.2f}', 'spring', (k, t), _SLOW)
            for k, t in ((0.90, 0.05), (0.93, 0.20), (0.96, 0.35))]
    out += [Case(f'thick_{k:.2f}_{t:.2f}', 'spring', (k, t), _TORQUE, surface_offset=0.0025)
            for k, t in ((0.88, 0.0), (0.90, 0.05), (0.93, 0.20), (0.96, 0.35))]
    out += [Case(f'stiffness_{k:.2f}_{t:.2f}', 'stiffness', (k, t), _STIFF)
            for k, t in ((0.90, 0.05), (0.93, 0.20), (0.96, 0.35))]
    out += [Case(f'no_spring_{k:.2f}_{t:.2f}', 'no_spring', (k, t), _TORQUE)
            for k, t in ((0.90, deg(20.0)), (0.93, 0.20), (0.96, 0.35))]
    return tuple(out)


#: The catalogue, in the order of the table.
CASES: tuple[Case, ...] = _cases()


@dataclass
class Result:
    """What one policy did on one case (times in s of simulated time).

    Attributes:
        case: Case name.
        policy: 'open', 'guard' or 'naive'.
        outcome: MuJoCo's outcome (after a regrasp: of the second grasp).
        kept: Whether the object is held at the end (a stable outcome).
        time_lost: When the object was lost, or None.
        first_warning: The monitor's first WARN or ERROR, or None.
        first_action: The policy's first change of a command (or regrasp), or None.
        regrasped: Whether the policy opened and regrasped (the object released intact).
        torque: The last torque command (N m).
        stiffness: The last stiffness command (N m/rad), NaN without the lever.
        reach_s: Time the first recommendation takes at the rate limit (s), NaN if none.
        event_s: The monitor's time to event at the first warning (s), NaN if none.
        final_k2: Where the distal contact ends, k2/l2 (at rest or at the loss), NaN if
            unknown.
    """

    case: str
    policy: str
    outcome: str | None
    kept: bool
    time_lost: float | None
    first_warning: float | None
    first_action: float | None
    regrasped: bool
    torque: float
    stiffness: float
    reach_s: float = math.nan
    event_s: float = math.nan
    final_k2: float = math.nan

    @property
    def reaction_s(self) -> float | None:
        """Time from the first warning to the first action (s), None without both."""
        if self.first_warning is None or self.first_action is None:
            return None
        return self.first_action - self.first_warning


#: policy(loop, report, dt) -> the commands; the state lives in the loop.
Policy = Callable[['Loop', FingerReport, float], Command]


def finger_settings(finger: Finger, shape: ContactShape) -> FingerSettings:
    """Return the settings of the one finger ``'finger'`` on the joints :data:`JOINTS`.

    No frames or topics: the samples come from the simulator, not from ROS.
    """
    return FingerSettings('finger', finger, shape, *JOINTS)


def finger_supervisor(settings: FingerSettings, plane: PlaneSettings) -> Supervisor:
    """Return a supervisor of the one finger ``settings`` with the default monitor settings."""
    return Supervisor(MonitorConfig((settings,), MonitorSettings(), plane))


def feed_sample(sup: Supervisor, t: float, sample: Mapping[str, float]) -> FingerReport | None:
    """Feed one simulator sample at ``t`` (s) to a supervisor of the finger ``'finger'``.

    ``sample`` holds the simulator's k1, k2 (m), theta1, theta2 (rad), omega1, omega2
    (rad/s) and effort (N m), joined as one instant on the joints :data:`JOINTS`. Returns
    the finger's report, None when the instant gives none.
    """
    sup.on_contact('finger', 'proximal', ContactRecord(t, sample['k1']), t)
    sup.on_contact('finger', 'distal', ContactRecord(t, sample['k2']), t)
    update = sup.on_joint_state(JointStateRecord(
        JOINTS, [sample['theta1'], sample['theta2'], 0.0],
        [sample['omega1'], sample['omega2'], 0.0], [0.0, 0.0, sample['effort']], t), t)
    return update.reports.get('finger')


@dataclass
class Loop:
    """A simulator controller: the monitor's supervisor and a policy, with what happened.

    Args:
        case: The case.
        policy: 'open', 'guard' or 'naive'.
        cache_dir: Plane cache directory ('' = none).
        shape: The monitor's object: 'circle' (of :data:`ROD_RADIUS`) or 'point'.
    """

    case: Case
    policy: str
    cache_dir: str = ''
    shape: str = 'circle'
    first_warning: float | None = None
    first_action: float | None = None
    first_report: FingerReport | None = None
    regrasped: bool = False
    decisions: list[tuple[float, str, str]] = field(default_factory=list)
    reports: list[tuple[float, str, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Build the supervisor of the case's finger."""
        finger = Finger.from_mapping(finger_model(self.case.kind))
        shape = (ContactShape.circle(self.case.circle_radius) if self.shape == 'circle'
                 else ContactShape.point())
        self._settings = finger_settings(finger, shape)
        self._plane = PlaneSettings(PLANE_STEPS, PLANE_STEPS, self.cache_dir)
        self.sup = finger_supervisor(self._settings, self._plane)
        self.state = self.case.initial_state()
        self._t = 0.0

    def __call__(self, t: float, sample: Mapping[str, float]) -> Command | None:
        """Feed one sample (s, m, rad) to the supervisor; return the commands."""
        report = feed_sample(self.sup, t, sample)
        if report is None:
            return None
        dt, self._t = t - self._t, t
        if not self.reports or self.reports[-1][1:] != (report.level.name,
                                                        report.outcome):
            self.reports.append((t, report.level.name, report.outcome))
        if self.first_warning is None and report.level in (Level.WARN, Level.ERROR):
            self.first_warning, self.first_report = t, report
        before = self.state
        command = _POLICIES[self.policy](self, report, dt)
        if self.first_action is None and (command.regrasp or _moved(before, self.state)):
            self.first_action = t
        self._follow_stiffness(before.stiffness)
        return command

    def _follow_stiffness(self, before: float) -> None:
        """Give the monitor the live stiffness (module docstring) when it changed."""
        k = self.state.stiffness
        if math.isfinite(k) and k != before:
            settings = self._settings
            settings = replace(settings, finger=settings.finger.with_spring(stiffness=k))
            self.sup.set_model('finger', build_model(settings, self._plane))


def _moved(before: GuardState, after: GuardState) -> bool:
    """Whether a command changed (a NaN stiffness, without the lever, never does)."""
    return after.command != before.command or (
        math.isfinite(after.stiffness) and after.stiffness != before.stiffness)


def _commands(state: GuardState, regrasp: bool = False) -> Command:
    k = state.stiffness
    return Command(torque=state.command, stiffness=k if math.isfinite(k) else None,
                   regrasp=regrasp)


def _open(loop: Loop, report: FingerReport, dt: float) -> Command:
    return _commands(loop.state)


def _guard(loop: Loop, report: FingerReport, dt: float) -> Command:
    # The outcome and its recommendation come together here: no grace to wait for one.
    view = MonitorView(report.outcome, report.recommended_actuator_torque, math.inf,
                       report.recommended_spring_stiffness)
    loop.state, decision = guard_policy.step(view, loop.state, loop.case.limits, dt)
    if not loop.decisions or loop.decisions[-1][2] != decision.reason:
        loop.decisions.append((loop._t, decision.action.value, decision.reason))
    if decision.action is Action.REGRASP:
        loop.regrasped = True
        return _commands(loop.state, regrasp=True)
    return _commands(loop.state)


def _once(loop: Loop, report: FingerReport, dt: float) -> Command:
    """Follow the first recommended torque alone, as the guard would, never updated."""
    if loop.first_report is not None and math.isfinite(
            loop.first_report.recommended_actuator_torque):
        first = replace(loop.first_report, outcome=report.outcome)
        return _guard(loop, first, dt)
    return _guard(loop, report, dt)


def _naive(loop: Loop, report: FingerReport, dt: float) -> Command:
    limits = loop.case.limits
    if report.level in (Level.WARN, Level.ERROR) or loop.state.command != TA:
        loop.state = replace(loop.state, command=guard_policy.ramp(
            loop.state.command, limits.torque_max, limits.rate_limit, dt))
    return _commands(loop.state)


_POLICIES: dict[str, Policy] = {'open': _open, 'guard': _guard, 'naive': _naive,
                                'once': _once}


def _reach(case: Case, report: FingerReport | None) -> float:
    """Time (s) the first warning's recommendation takes at the rate limit, NaN if none."""
    if report is None:
        return math.nan
    state, limits = case.initial_state(), case.limits
    torque = report.recommended_actuator_torque
    if math.isfinite(torque) and limits.torque_min <= torque <= limits.torque_max:
        return abs(torque - state.command) / limits.rate_limit
    k = report.recommended_spring_stiffness
    if limits.stiffness is not None and math.isfinite(k):
        return abs(k - state.stiffness) / limits.stiffness.rate_limit
    return math.nan


def run_case(case: Case, policy: str, cache_dir: str = '', shape: str = 'circle',
             loop: Loop | None = None) -> Result:
    """Run one case with one policy in MuJoCo; return what happened.

    Args:
        case: The case.
        policy: 'open', 'guard' or 'naive'.
        cache_dir: Plane cache directory ('' = none).
        shape: The monitor's object, 'circle' or 'point' (module docstring).
        loop: The controller to use (made from the others if None), to inspect afterwards.
    """
    loop = loop or Loop(case, policy, cache_dir, shape)
    truth = simulate(case.scenario(), controller=loop).truth
    kept = truth.outcome is not None and truth.outcome.startswith('STABLE')
    first = loop.first_report
    event = math.nan if first is None else first.time_to_event
    return Result(case.name, policy, truth.outcome, kept, truth.time_lost,
                  loop.first_warning, loop.first_action,
                  loop.regrasped and truth.released_time is not None,
                  loop.state.command, loop.state.stiffness, _reach(case, first), event,
                  math.nan if truth.final_k2 is None else truth.final_k2 / (L1 * 2.0 / 3.0))


def catalogue_table(cases: tuple[Case, ...] = CASES, cache_dir: str = '',
                    shape: str = 'circle',
                    policies: tuple[str, ...] = POLICIES) -> list[Result]:
    """Run every case with every policy (:data:`POLICIES`); return the results in order."""
    return [run_case(case, policy, cache_dir, shape) for case in cases for policy in policies]


def _cell(result: Result) -> str:
    if result.kept:
        what = 'regrasped, held' if result.regrasped else 'held'
    elif result.regrasped and result.outcome == 'RELEASED':
        what = 'released intact'      # a regrasp whose second grasp is not simulated
    else:
        lost = '-' if result.time_lost is None else f'{result.time_lost:.3f}'
        what = f'lost {lost}'
    react = result.reaction_s
    if result.policy != 'open' and react is not None:
        what += f' (+{react * 1e3:.0f} ms)'
    return what


_TITLES = {'open': 'open loop', 'guard': 'guard', 'naive': 'naive (max Ta)',
           'once': 'first advice only'}


def format_table(results: list[Result]) -> str:
    """Return the saved/lost table: one row per case, one column per policy.

    Each cell: 'held', 'regrasped, held', 'released intact' (a regrasp whose second grasp
    is not simulated: the 2F-85's) or 'lost <t>' (s); after it, for a policy that
    acts, the time from the first warning to its first action in ms. The last columns: the
    time the first recommendation takes at the rate limit and the monitor's time to event
    at the first warning (s; inf: no motion observed yet).
    """
    rows: dict[str, dict[str, Result]] = {}
    for r in results:
        rows.setdefault(r.case, {})[r.policy] = r
    policies = list(dict.fromkeys(r.policy for r in results))
    width = {p: max(20, len(_TITLES[p])) + (4 if p == 'guard' else 0) for p in policies}
    head = f"{'case':<22} " + ' '.join(f'{_TITLES[p]:<{width[p]}}' for p in policies)
    head += f" {'reach (s)':>9} {'event (s)':>9}"
    lines = [head, '-' * len(head)]
    for name, by in rows.items():
        g = by.get('guard') or next(iter(by.values()))
        cells = ' '.join(f"{_cell(by[p]) if p in by else '-':<{width[p]}}" for p in policies)
        lines.append(f'{name:<22} {cells} {g.reach_s:>9.3f} {g.event_s:>9.3f}')
    names = {p: 'open loop' if p == 'open' else p for p in policies}
    kept = [f'{names[p]}: {sum(by[p].kept for by in rows.values() if p in by)}'
            for p in policies]
    lines.append(f'kept of {len(rows)}: ' + '; '.join(kept))
    return '\n'.join(lines)
