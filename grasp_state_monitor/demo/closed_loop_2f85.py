"""Closed loop on the Robotiq 2F-85 in MuJoCo: open loop, the guard, naive max torque.

The 2F-85 counterpart of :mod:`grasp_state_monitor.demo.closed_loop`. Each
:class:`GripperCase` is a distal-only start of the Menagerie 2F-85's right finger
(:func:`~grasp_state_monitor.sim.gripper_runs.run_gripper`: a torque on the driver, a fixed
object) that the monitor predicts as lost (``DISTAL_CONTACT_LOST``: the 2F-85 cannot eject).
At every 200 Hz sample the monitor's supervisor, on ``config/robotiq_2f85.yaml`` with the
case's friction and object, reads the sample in the Menagerie's joint names (the driver's
effort is the live Ta), and a policy answers:

* ``open``: the torque stays;
* ``guard``: :func:`~grasp_state_monitor.supervision.guard_policy.step` on the monitor's
  outcome and its torque-only planar advice (ramped at :data:`LIMITS`' rate; "open and
  regrasp" when no torque in the actuator's limits helps): the run then ends ``RELEASED``
  (the finger opens with the object still on the pad, released intact);
* ``naive``: ramp the torque to the actuator's largest (2.5 N m) on any warning.

Why no torque saves these losses (the physics): the driver's torque enters the joint
torques as ``tau = Ta grad theta_a + [T1, 0]`` (the 2F-85's only spring, at the proximal
joint, a near-constant preload T1 of about 0.1 N m). The equilibrium of a distal-only
contact lies at ``e = l1 cos(phi) tau2 / (tau1 - tau2) = l1 cos(phi) ga2 / (ga1 - ga2 +
T1 / Ta)``: Ta moves it only through the small term T1 / Ta, so a slide that ends beyond
the pad's inner end at one torque does so at every torque in the actuator's range. In the
peel-off the driver is at its travel limit: the stop takes any further closing torque, and
the spring alone drives the finger off the object, whatever Ta.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
import math
from typing import Any

from grasp_state_monitor.demo.closed_loop import Result
from grasp_state_monitor.demo.scenario import default_config
from grasp_state_monitor.sim.gripper_runs import GripperStart, JOINTS, run_gripper
from grasp_state_monitor.sim.simulate import Command
from grasp_state_monitor.supervision import guard_policy
from grasp_state_monitor.supervision.guard_policy import (
    Action,
    GuardLimits,
    GuardState,
    MonitorView,
)
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    FingerReport,
    JointStateRecord,
    Level,
    Supervisor,
)

__all__ = ['GRIPPER_CASES', 'LIMITS', 'GripperCase', 'GripperLoop', 'gripper_table',
           'run_gripper_case']

FINGER = 'right'
#: The 2F-85 actuator's command limits in the loop (N m, N m/s): the file's torque range,
#: a rate that crosses it in 0.5 s, and the opening command of a regrasp.
LIMITS = GuardLimits(torque_min=0.025, torque_max=2.5, rate_limit=5.0, open_torque=-1.25)
#: Coarse slices: the loop uses the exact prediction and the advice, not the plane.
PLANE = {'plane.k2_steps': 30, 'plane.theta2_steps': 30, 'plane.theta1_step': 0.3}


@dataclass(frozen=True)
class GripperCase:
    """One 2F-85 start of the closed-loop catalogue.

    Attributes:
        name: Identifier.
        start: The start, its torque (the command before any action) and its object.
        description: What happens open loop.
    """

    name: str
    start: GripperStart
    description: str


#: The catalogue: the peel-off at the driver's limit and slides off the pad's inner end.
GRIPPER_CASES: tuple[GripperCase, ...] = (
    GripperCase('2f85_peel_off', GripperStart(0.2255, 0.0330, 0.6349, 0.5, 0.01, 'cylinder'),
                'driver at its travel limit, the proximal spring peels the pad off'),
    GripperCase('2f85_inner_end', GripperStart(-0.159, 0.012, 0.823, 1.0),
                "slides toward the palm and off the pad's inner end"),
    GripperCase('2f85_inner_end_open', GripperStart(-0.277, 0.012, 0.823, 1.0),
                "the same from the spring link's open limit"),
    GripperCase('2f85_inner_end_mu', GripperStart(-0.159, 0.012, 0.823, 1.0, friction=0.6),
                "the first with the pads' friction"),
)


@dataclass
class GripperLoop:
    """A run_gripper controller: the monitor's supervisor and a policy (module docstring).

    Args:
        case: The case.
        policy: 'open', 'guard' or 'naive'.
        cache_dir: Plane cache directory.
    """

    case: GripperCase
    policy: str
    cache_dir: str = ''
    first_warning: float | None = None
    first_action: float | None = None
    first_report: FingerReport | None = None
    regrasped: bool = False
    decisions: list[tuple[float, str, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Build the supervisor on config/robotiq_2f85.yaml with the case's contact."""
        s = self.case.start
        overrides: dict[str, Any] = {
            **PLANE, 'plane.cache_dir': self.cache_dir,
            f'{FINGER}.model.friction': s.friction,
            f'{FINGER}.contact.shape': 'circle', f'{FINGER}.contact.radius': s.radius}
        config = config_from_files([default_config('robotiq_2f85.yaml')], overrides)
        self.sup = Supervisor(config.monitor)
        self.state = GuardState(s.torque, False, math.nan)
        self._t = 0.0

    def __call__(self, t: float, sample: Mapping[str, float]) -> Command | None:
        """Feed one sample (s, m, rad, N m) to the supervisor; return the commands."""
        sup = self.sup
        sup.on_contact(FINGER, 'proximal', ContactRecord(t, sample['k1']), t)
        sup.on_contact(FINGER, 'distal', ContactRecord(t, sample['k2']), t)
        update = sup.on_joint_state(JointStateRecord(
            JOINTS, [sample['theta1'], sample['theta2'], sample['actuator_position']],
            [sample['omega1'], sample['omega2'], sample['actuator_velocity']],
            [math.nan, math.nan, sample['effort']], t), t)
        report = update.reports.get(FINGER)
        if report is None:
            return None
        dt, self._t = t - self._t, t
        if self.first_warning is None and report.level in (Level.WARN, Level.ERROR):
            self.first_warning, self.first_report = t, report
        before = self.state.command
        command = self._decide(report, dt)
        if self.first_action is None and (command.regrasp or self.state.command != before):
            self.first_action = t
        return command

    def _decide(self, report: FingerReport, dt: float) -> Command:
        if self.policy == 'guard':
            view = MonitorView(report.outcome, report.recommended_actuator_torque, math.inf,
                               math.nan)
            self.state, decision = guard_policy.step(view, self.state, LIMITS, dt)
            if not self.decisions or self.decisions[-1][2] != decision.reason:
                self.decisions.append((t_round(self._t), decision.action.value,
                                       decision.reason))
            if decision.action is Action.REGRASP:
                self.regrasped = True
                return Command(regrasp=True)
        elif self.policy == 'naive':
            if report.level in (Level.WARN, Level.ERROR) or self.state.command != (
                    self.case.start.torque):
                self.state = replace(self.state, command=guard_policy.ramp(
                    self.state.command, LIMITS.torque_max, LIMITS.rate_limit, dt))
        elif self.policy != 'open':
            raise ValueError(f'policy: one of open, guard, naive (got {self.policy!r})')
        return Command(torque=self.state.command)


def t_round(t: float) -> float:
    """Return a time rounded to the microsecond (s), for the decision log."""
    return round(t, 6)


def run_gripper_case(case: GripperCase, policy: str, cache_dir: str = '',
                     loop: GripperLoop | None = None) -> Result:
    """Run one case with one policy in MuJoCo (2 s at most); return what happened.

    ``kept`` is a stable end; a regrasp (``RELEASED``) counts as ``regrasped`` (released
    intact, not kept: the second grasp is not simulated here).
    """
    loop = loop or GripperLoop(case, policy, cache_dir)
    run = run_gripper(case.start, seconds=2.0, controller=loop)
    kept = run.outcome is not None and run.outcome.startswith('STABLE')
    first = loop.first_report
    return Result(case.name, policy, run.outcome, kept, run.time_lost, loop.first_warning,
                  loop.first_action, loop.regrasped and run.outcome == 'RELEASED',
                  loop.state.command, math.nan, math.nan,
                  math.nan if first is None else first.time_to_event,
                  run.k2 / 0.04452 if math.isfinite(run.k2) else math.nan)


def gripper_table(cases: tuple[GripperCase, ...] = GRIPPER_CASES, cache_dir: str = '',
                  policies: tuple[str, ...] = ('open', 'guard', 'naive')) -> list[Result]:
    """Run every case with every policy; return the results in order."""
    return [run_gripper_case(c, p, cache_dir) for c in cases for p in policies]
