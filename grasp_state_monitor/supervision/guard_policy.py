"""The grasp guard's decisions and parameters (ROS-free): from the monitor's advice to torque.

The guard (:mod:`grasp_state_monitor.ros.guard`) closes the loop on a hand controller: it
follows what the monitor publishes for each finger (the outcome, the recommended actuator
torque and spring stiffness) and commands the actuator torque, and the spring stiffness of a
finger whose spring can change at runtime (:class:`StiffnessLimits`). Every decision is made
here, by pure functions:
:func:`decide` gives the next command of one finger from what the guard knows of the monitor
(:class:`MonitorView`), the current command, the finger's limits (:class:`GuardLimits`) and
the time step. First, a command outside the limits (``torque_max`` or ``torque_min`` changed
at runtime below or above it; below ``torque_min`` is allowed in a regrasp, which opens to
``open_torque``) is **ramped** into them at ``rate_limit``. Then the rules, in this order:

1. No output of the monitor yet: **wait** (no command).
2. No outcome message for longer than ``monitor_timeout``, or outcome ``STALE``: **hold** the
   current command. The monitor repeats its outcome at its ``outcome_rate``: one that
   sends it less often than ``monitor_timeout`` (at 0, on change only) is held during
   every steady grasp, which :func:`heartbeat_problem` says.
3. The torque does not help (no recommended torque, NaN, or one outside ``[torque_min,
   torque_max]``, or one the command already has) and the finger's spring is a lever (its
   limits are given) with a recommended stiffness (N m/rad; for a losing outcome, within
   ``[stiffness_min, stiffness_max]``): **ramp the stiffness** to it, clamped to the limits,
   at most its ``rate_limit`` N m/rad/s, then hold (the torque holds throughout). The torque
   comes first: each recommendation is for its lever changed alone.
4. A losing outcome with no recommended torque but a low-margin one (the torque predicted
   to hold with the largest margin when none meets the advisor's margin, on
   ``~/<finger>/low_margin_actuator_torque``) within ``[torque_min, torque_max]``, and no
   regrasp under way: **ramp** to it as to a recommendation if the finger's ``low_margin``
   is ``follow`` (the reason says "low-margin advice"); with ``regrasp``, rule 5 applies.
5. A losing outcome (an ejection, ``DISTAL_CONTACT_LOST``, ``DEGENERATE``) with no
   recommended torque (NaN: no torque within the monitor's limits saves the grasp), or with
   one outside ``[torque_min, torque_max]``, and no stiffness to follow: **regrasp**. The
   guard announces it once (``Decision.regrasp_started``) and ramps the command to
   ``open_torque``; the regrasp lasts until the monitor recommends a torque for a grasp
   that is not losing, or a torque that the guard follows (a losing grasp's recommendation
   that came after the regrasp began: rules 4 and 6); a regrasp after that is a new one,
   announced again. Where the outcome and its recommendation come on two topics, a
   losing outcome younger than :data:`ADVICE_GRACE_S` with no recommendation yet is held,
   not a regrasp, so that a recommendation that arrives a moment after its outcome is
   followed; where they come in one message (``MonitorView.atomic``, the monitor's
   advice array) there is nothing to wait for.
6. A recommended torque: **ramp** to it, clamped to ``[torque_min, torque_max]``, at most
   ``rate_limit`` N m/s; **hold** once there. A recommendation within
   :data:`RELATIVE_DEADBAND` of the current command counts as reached: successive
   recommendations of one grasp differ by the advisor's search resolution, and the guard
   does not chase them.
7. Anything else (``NO_CONTACT``, ``NOT_CLOSING``, a stable grasp without a recommended
   torque): **hold** (or go on with a regrasp under way).

The parameters of the guard node are one table (:func:`parameter_table`) of
:class:`~grasp_state_monitor.supervision.parameters.ParamSpec`, validated by
:func:`config_from_overrides` with a reason naming the parameter and the rule.

Units: torques in N m, rates in N m/s, stiffnesses in N m/rad and their rates in N m/rad/s,
times in s, control rate in Hz.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
import difflib
import enum
import math
import re
from typing import Any

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.parameters import (
    check_value,
    ParameterError,
    ParamSpec,
    spec_rows,
    STIFFNESS_MAX,
    TORQUE_MAX,
)
from grasp_state_monitor.supervision.supervisor import STALE

__all__ = [
    'ADVICE_GRACE_S',
    'LOSING_OUTCOMES',
    'NODE_NAME',
    'RELATIVE_DEADBAND',
    'Action',
    'Decision',
    'FingerGuard',
    'GuardConfig',
    'GuardLimits',
    'GuardState',
    'MonitorView',
    'StiffnessLimits',
    'config_from_overrides',
    'decide',
    'finger_specs',
    'heartbeat_problem',
    'node_specs',
    'outcome_period',
    'parameter_table',
    'ramp',
    'resolve_values',
    'step',
    'table_rows',
]

#: Default name of the guard node.
NODE_NAME = 'grasp_state_guard'
#: Outcomes that lose the object.
LOSING_OUTCOMES = frozenset(o.value for o in Outcome if not o.is_stable)
#: A recommendation closer than this fraction of itself to the command counts as reached.
RELATIVE_DEADBAND = 1e-3
#: A losing outcome younger than this (s) without a recommendation waits for it (rule 5;
#: not one that came with its advice, in the monitor's advice array).
ADVICE_GRACE_S = 0.03
_FINGER_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_RESERVED = ('enabled', 'monitor', 'control_rate', 'monitor_timeout', 'use_sim_time')
_IGNORED = ('use_sim_time', 'start_type_description_service')


class Action(enum.StrEnum):
    """What the guard does for one finger."""

    WAIT = 'wait'
    """Nothing to act on yet: no command is sent."""
    HOLD = 'hold'
    """Keep the current command."""
    RAMP = 'ramp'
    """Move a command (torque, or stiffness) toward its recommendation at the rate limit."""
    REGRASP = 'regrasp'
    """No torque within the limits saves the grasp: move to the open torque and regrasp."""


@dataclass(frozen=True)
class StiffnessLimits:
    """Limits of the spring stiffness command of a finger whose spring changes at runtime.

    Attributes:
        stiffness_min: Smallest stiffness command (N m/rad), >= 0.
        stiffness_max: Largest stiffness command (N m/rad).
        rate_limit: Largest change of the command (N m/rad/s), > 0.
    """

    stiffness_min: float
    stiffness_max: float
    rate_limit: float


@dataclass(frozen=True)
class GuardLimits:
    """Limits of one finger's actuator command.

    Attributes:
        torque_min: Smallest torque command (N m).
        torque_max: Largest torque command (N m).
        rate_limit: Largest change of the command (N m/s), > 0.
        open_torque: Command that opens the finger for a regrasp (N m), at most torque_max;
            the only command allowed below torque_min.
        stiffness: The spring's command limits, None if the guard does not command it.
        follow_low_margin: Whether a losing grasp's low-margin torque is followed (rule 4)
            rather than regrasped.
    """

    torque_min: float
    torque_max: float
    rate_limit: float
    open_torque: float
    stiffness: StiffnessLimits | None = None
    follow_low_margin: bool = True


@dataclass(frozen=True)
class MonitorView:
    """What the guard knows of the monitor's outputs for one finger.

    Attributes:
        outcome: Latest ``~/<finger>/outcome`` ('' before the first).
        recommended_torque: Latest ``~/<finger>/recommended_actuator_torque`` (N m), NaN
            when none helps or before the first.
        age_s: Time since the latest outcome message (s), inf before the first.
        recommended_stiffness: Latest ``~/<finger>/recommended_spring_stiffness``
            (N m/rad), NaN when none helps or before the first.
        low_margin_torque: Latest ``~/<finger>/low_margin_actuator_torque`` (N m), NaN
            when there is none or before the first.
        atomic: Whether the outcome and its advice came in one message (the monitor's
            ``~/<finger>/advice`` array): then no advice can still be on its way.
    """

    outcome: str = ''
    recommended_torque: float = math.nan
    age_s: float = math.inf
    recommended_stiffness: float = math.nan
    low_margin_torque: float = math.nan
    atomic: bool = False


@dataclass(frozen=True)
class GuardState:
    """The guard's memory of one finger between two decisions.

    Attributes:
        command: Current torque command (N m).
        regrasping: Whether a regrasp is in progress.
        stiffness: Current spring stiffness command (N m/rad), NaN without the lever.
    """

    command: float
    regrasping: bool = False
    stiffness: float = math.nan


@dataclass(frozen=True)
class Decision:
    """One decision for one finger.

    Attributes:
        action: What the guard does.
        command: The next torque command (N m).
        target: Where the command is heading (N m).
        reason: Why, in words, with the numbers.
        regrasp_started: Whether a regrasp starts with this decision (announce it).
        stiffness: The next spring stiffness command (N m/rad), NaN without the lever.
        stiffness_target: Where the stiffness command is heading (N m/rad).
        follows: Whether it follows a recommended torque (rules 4 and 6): a regrasp in
            progress ends with it.
    """

    action: Action
    command: float
    target: float
    reason: str
    regrasp_started: bool = False
    stiffness: float = math.nan
    stiffness_target: float = math.nan
    follows: bool = False


def ramp(current: float, target: float, rate_limit: float, dt: float) -> float:
    """Move ``current`` toward ``target`` by at most ``rate_limit * dt`` (N m, N m/s, s).

    A step that would stop within :data:`RELATIVE_DEADBAND` of the target (where the next
    decision counts it as reached and holds) goes to the target itself: the ramp ends on it,
    not short of it, and its last step exceeds the rate limit by at most that deadband.

    >>> ramp(0.02, 0.01, 0.05, 0.02)
    0.019
    >>> ramp(0.02, 0.0199, 0.05, 0.02)
    0.0199
    >>> ramp(0.039, 0.04, 0.05, 0.0199)  # 0.000995 of step would stop 5e-6 short
    0.04
    """
    step_max = rate_limit * max(dt, 0.0)
    return target if abs(target - current) <= step_max + RELATIVE_DEADBAND * abs(target) else (
        current + math.copysign(step_max, target - current))


def _fmt(x: float) -> str:
    return f'{x:.4g}'


def _toward(action: Action, current: float, target: float, limits: GuardLimits, dt: float,
            reason: str, started: bool = False) -> Decision:
    """Return the decision moving ``current`` to ``target`` at the rate limit."""
    return Decision(action, ramp(current, target, limits.rate_limit, dt), target, reason,
                    started)


def _reached(target: float, current: float) -> bool:
    """Whether a command counts as at its target (:data:`RELATIVE_DEADBAND`)."""
    return abs(target - current) <= RELATIVE_DEADBAND * abs(target)


def _stiffness_lever(view: MonitorView, state: GuardState, limits: GuardLimits) -> bool:
    """Whether the spring stiffness is the lever to move (rule 3 of the module docstring)."""
    rec, spring = view.recommended_torque, limits.stiffness
    if spring is None or not math.isfinite(view.recommended_stiffness) or not math.isfinite(
            state.stiffness):
        return False
    torque_helps = math.isfinite(rec) and limits.torque_min <= rec <= limits.torque_max and (
        not _reached(rec, state.command))
    inside = spring.stiffness_min <= view.recommended_stiffness <= spring.stiffness_max
    return not torque_helps and (inside or view.outcome not in LOSING_OUTCOMES)


def _follow_stiffness(view: MonitorView, state: GuardState, limits: GuardLimits,
                      dt: float) -> Decision:
    """Ramp the stiffness to the recommended one, clamped; hold the torque (rule 3)."""
    spring = limits.stiffness
    assert spring is not None
    rec, current = view.recommended_stiffness, state.stiffness
    target = min(max(rec, spring.stiffness_min), spring.stiffness_max)
    clamp = '' if target == rec else (
        f' (recommended {_fmt(rec)} N m/rad, clamped to [{_fmt(spring.stiffness_min)}, '
        f'{_fmt(spring.stiffness_max)}] N m/rad)')
    if _reached(target, current):
        return Decision(Action.HOLD, state.command, state.command,
                        f'{view.outcome}: at the recommended spring stiffness '
                        f'{_fmt(target)} N m/rad{clamp}', False, current, target)
    seconds = abs(target - current) / spring.rate_limit
    verb = 'raise' if target > current else 'lower'
    reason = (f'{view.outcome}: {verb} the spring stiffness from {_fmt(current)} to '
              f'{_fmt(target)} N m/rad at {_fmt(spring.rate_limit)} N m/rad/s ({seconds:.3g} s)'
              f'{clamp}; hold Ta {_fmt(state.command)} N m')
    return Decision(Action.RAMP, state.command, state.command, reason, False,
                    ramp(current, target, spring.rate_limit, dt), target)


def _regrasp(view: MonitorView, state: GuardState, limits: GuardLimits, dt: float,
             why: str) -> Decision:
    reason = (f'{view.outcome}: {why}: open (Ta -> {_fmt(limits.open_torque)} N m) and '
              'regrasp')
    return _toward(Action.REGRASP, state.command, limits.open_torque, limits, dt, reason,
                   not state.regrasping)


def _follow(view: MonitorView, state: GuardState, limits: GuardLimits, dt: float) -> Decision:
    """Ramp to the recommended torque, clamped to the limits (rule 4)."""
    rec = view.recommended_torque
    target = min(max(rec, limits.torque_min), limits.torque_max)
    clamp = '' if target == rec else (
        f' (recommended {_fmt(rec)} N m, clamped to [{_fmt(limits.torque_min)}, '
        f'{_fmt(limits.torque_max)}] N m)')
    current = state.command
    if _reached(target, current):
        return Decision(Action.HOLD, current, target,
                        f'{view.outcome}: at the recommended torque {_fmt(target)} N m{clamp}',
                        follows=True)
    seconds = abs(target - current) / limits.rate_limit
    verb = 'raise' if target > current else 'lower'
    reason = (f'{view.outcome}: {verb} Ta from {_fmt(current)} to {_fmt(target)} N m at '
              f'{_fmt(limits.rate_limit)} N m/s ({seconds:.3g} s){clamp}')
    return replace(_toward(Action.RAMP, current, target, limits, dt, reason), follows=True)


def _into_limits(command: float, regrasping: bool, limits: GuardLimits) -> float:
    """Return the nearest command within the limits (N m; a regrasp may open below them).

    >>> lim = GuardLimits(0.0, 0.025, 0.5, -0.01)
    >>> _into_limits(0.03, False, lim), _into_limits(-0.01, True, lim)
    (0.025, -0.01)
    """
    low = min(limits.torque_min, limits.open_torque) if regrasping else limits.torque_min
    return min(max(command, low), limits.torque_max)


def decide(view: MonitorView, state: GuardState, limits: GuardLimits, dt: float,
           monitor_timeout: float = 0.0) -> Decision:
    """Decide the next command of one finger (the rules of the module docstring).

    Args:
        view: The monitor's latest outputs for the finger.
        state: The current command (N m) and whether a regrasp is in progress.
        limits: The finger's command limits.
        dt: Time since the previous decision (s): the ramp moves at most
            ``limits.rate_limit * dt``.
        monitor_timeout: Hold when the latest outcome is older than this (s); 0 = never.

    Returns:
        The decision; its ``command`` is the next command.
    """
    current = state.command
    inside = _into_limits(current, state.regrasping, limits)
    if inside != current:
        return _toward(Action.RAMP, current, inside, limits, dt,
                       f'Ta {_fmt(current)} N m lies outside [{_fmt(limits.torque_min)}, '
                       f'{_fmt(limits.torque_max)}] N m: ramp to {_fmt(inside)} N m')
    if not view.outcome:
        return Decision(Action.WAIT, current, current, 'no output of the monitor yet')
    if monitor_timeout > 0.0 and view.age_s > monitor_timeout:
        return Decision(Action.HOLD, current, current,
                        f'no outcome from the monitor for {view.age_s:.3g} s '
                        f'(monitor_timeout {monitor_timeout:g} s): hold {_fmt(current)} N m')
    if view.outcome == STALE:
        return Decision(Action.HOLD, current, current,
                        f'STALE: the monitor lacks inputs: hold {_fmt(current)} N m')
    rec = view.recommended_torque
    losing = view.outcome in LOSING_OUTCOMES
    if _stiffness_lever(view, state, limits):
        return _follow_stiffness(view, state, limits, dt)
    low = view.low_margin_torque
    if losing and not math.isfinite(rec) and not state.regrasping and (
            limits.follow_low_margin and limits.torque_min <= low <= limits.torque_max):
        decision = _follow(replace(view, recommended_torque=low), state, limits, dt)
        return replace(decision, reason=f'low-margin advice: {decision.reason}')
    if losing and not math.isfinite(rec) and not state.regrasping and (
            view.age_s < ADVICE_GRACE_S and not view.atomic):
        return Decision(Action.HOLD, current, current,
                        f'{view.outcome}: waiting for the recommendation: hold '
                        f'{_fmt(current)} N m')
    if losing and not math.isfinite(rec):
        return _regrasp(view, state, limits, dt,
                        "no torque within the monitor's limits saves the grasp")
    if losing and not limits.torque_min <= rec <= limits.torque_max:
        return _regrasp(view, state, limits, dt,
                        f'the recommended {_fmt(rec)} N m lies outside '
                        f'[{_fmt(limits.torque_min)}, {_fmt(limits.torque_max)}] N m')
    if math.isfinite(rec):
        return _follow(view, state, limits, dt)
    if state.regrasping:
        return _toward(Action.REGRASP, current, limits.open_torque, limits, dt,
                       f'{view.outcome}: regrasp in progress (Ta -> '
                       f'{_fmt(limits.open_torque)} N m)')
    return Decision(Action.HOLD, current, current,
                    f'{view.outcome}: no torque to follow: hold {_fmt(current)} N m')


def outcome_period(outcome_rate: float) -> str:
    """Say how often a monitor with ``outcome_rate`` (Hz, its parameter) sends its outcome.

    >>> outcome_period(0.0), outcome_period(0.25)
    ('on change only (outcome_rate 0)', 'every 4 s (outcome_rate 0.25 Hz)')
    """
    if outcome_rate <= 0.0:
        return 'on change only (outcome_rate 0)'
    return f'every {1.0 / outcome_rate:.3g} s (outcome_rate {outcome_rate:g} Hz)'


def heartbeat_problem(outcome_rate: float, monitor_timeout: float) -> str | None:
    """Return why a monitor's outcome cannot keep the guard's ``monitor_timeout``; None if it can.

    Rule 2 holds a finger whose outcome is older than ``monitor_timeout``: a monitor that
    sends its steady outcome less often than that (its ``outcome_rate``, Hz; 0 = on change
    only) is taken for a silent one during every steady grasp.

    >>> heartbeat_problem(0.0, 3.0)  # doctest: +NORMALIZE_WHITESPACE
    "sends its outcome on change only (outcome_rate 0): a steady grasp looks like a silent
    monitor, and the guard holds after monitor_timeout 3 s; set the monitor's outcome_rate
    above 0.333 Hz, or monitor_timeout to 0"
    >>> heartbeat_problem(1.0, 3.0) is None, heartbeat_problem(0.0, 0.0) is None
    (True, True)
    """
    if monitor_timeout <= 0.0 or outcome_rate * monitor_timeout > 1.0:
        return None
    return (f'sends its outcome {outcome_period(outcome_rate)}: a steady grasp looks like a '
            f'silent monitor, and the guard holds after monitor_timeout {monitor_timeout:g} '
            f"s; set the monitor's outcome_rate above {1.0 / monitor_timeout:.3g} Hz, or "
            'monitor_timeout to 0')


def step(view: MonitorView, state: GuardState, limits: GuardLimits, dt: float,
         monitor_timeout: float = 0.0) -> tuple[GuardState, Decision]:
    """Decide (:func:`decide`) and return the finger's next state with the decision.

    A decision that does not move the stiffness keeps it (its ``stiffness`` is then the
    state's).
    """
    decision = decide(view, state, limits, dt, monitor_timeout)
    if math.isnan(decision.stiffness):
        decision = replace(decision, stiffness=state.stiffness,
                           stiffness_target=state.stiffness)
    if decision.action is Action.REGRASP:
        regrasping = True
    elif decision.follows or (decision.action in (Action.RAMP, Action.HOLD) and math.isfinite(
            view.recommended_torque) and view.outcome not in LOSING_OUTCOMES):
        # A recommended torque followed (even a losing grasp's, come after the regrasp
        # began), or a grasp that is not losing with advice: the regrasp is over, and a
        # later one is announced again.
        regrasping = False
    else:
        regrasping = state.regrasping
    return GuardState(decision.command, regrasping, decision.stiffness), decision


# -- parameters --------------------------------------------------------------------------------


def node_specs() -> list[ParamSpec]:
    """Specs of the guard's node-level parameters, in declaration order."""
    return [
        ParamSpec('fingers', 'string_array', ['finger'],
                  'Fingers the guard follows; each has its own <finger>.* parameters',
                  read_only=True),
        ParamSpec('enabled', 'bool', False,
                  'Whether the guard sends commands; false: it only logs what it would do'),
        ParamSpec('monitor', 'string', '/grasp_state_monitor',
                  "Full name of the monitor node; its topics are '<monitor>/<finger>/...'",
                  read_only=True),
        ParamSpec('control_rate', 'double', 50.0,
                  'Rate of the decisions (Hz); each may move a command by rate_limit / rate',
                  1e-6, 1000.0, read_only=True),
        ParamSpec('monitor_timeout', 'double', 3.0,
                  'Hold the commands when the monitor has sent no outcome for this long (s); '
                  "0 = never. The monitor's outcome_rate must send it more often (above 1 / "
                  'monitor_timeout Hz; 1 Hz by default): the guard reads it and warns '
                  'otherwise (at 0, on change only, a steady grasp would be held)',
                  0.0, 3600.0),
    ]


def finger_specs(finger: str) -> list[ParamSpec]:
    """Specs of the guard's parameters of the finger called ``finger``."""
    p = f'{finger}.'
    return [
        ParamSpec(f'{p}command_topic', 'string', f'{finger}/effort_controller/commands',
                  'Topic of the std_msgs/Float64MultiArray effort command (N m); fingers '
                  'sharing a topic share one array, in the order of fingers', read_only=True),
        ParamSpec(f'{p}torque_min', 'double', 0.0, 'Smallest torque command (N m)',
                  -TORQUE_MAX, TORQUE_MAX),
        ParamSpec(f'{p}torque_max', 'double', 1.0, 'Largest torque command (N m)',
                  -TORQUE_MAX, TORQUE_MAX),
        ParamSpec(f'{p}rate_limit', 'double', 0.5,
                  'Largest change of the torque command (N m/s)', 0.0, None,
                  exclusive_min=True),
        ParamSpec(f'{p}initial_torque', 'double', 0.0,
                  'Torque the hand applies before the guard acts (N m); ramps start there',
                  -TORQUE_MAX, TORQUE_MAX, default_from=f'{p}torque_min'),
        ParamSpec(f'{p}open_torque', 'double', 0.0,
                  'Torque command that opens the finger for a regrasp (N m); may be below '
                  'torque_min', -TORQUE_MAX, TORQUE_MAX),
        ParamSpec(f'{p}low_margin', 'string', 'follow',
                  "A losing grasp that no torque saves with the monitor's margin, but one "
                  'holds with a low margin: follow that torque, or regrasp',
                  choices=('follow', 'regrasp')),
        ParamSpec(f'{p}stiffness_command_topic', 'string', '',
                  'Topic of the std_msgs/Float64MultiArray spring stiffness command '
                  "(N m/rad) of a spring that changes at runtime; '' = the guard does not "
                  'command the spring', read_only=True),
        ParamSpec(f'{p}stiffness_min', 'double', 0.0,
                  'Smallest spring stiffness command (N m/rad)', 0.0, STIFFNESS_MAX),
        ParamSpec(f'{p}stiffness_max', 'double', 1.0,
                  'Largest spring stiffness command (N m/rad)', 0.0, STIFFNESS_MAX),
        ParamSpec(f'{p}stiffness_rate_limit', 'double', 0.01,
                  'Largest change of the spring stiffness command (N m/rad/s)', 0.0, None,
                  exclusive_min=True),
        ParamSpec(f'{p}initial_stiffness', 'double', 0.0,
                  'Spring stiffness before the guard acts (N m/rad); ramps start there',
                  0.0, STIFFNESS_MAX, default_from=f'{p}stiffness_min'),
    ]


def parameter_table(fingers: Sequence[str] = ('finger',)) -> list[ParamSpec]:
    """Every parameter of a guard following ``fingers``, in declaration order."""
    table = node_specs()
    for finger in fingers:
        table.extend(finger_specs(finger))
    return table


def table_rows(finger: str = '<finger>') -> list[tuple[str, str, str, str, str]]:
    """Rows ``(name, type, default, range/rule, description)`` of the table, for docs."""
    return spec_rows(parameter_table([finger]), finger)


@dataclass(frozen=True)
class FingerGuard:
    """The guard's settings of one finger.

    Attributes:
        name: Finger name (as the monitor names it).
        command_topic: Topic of the effort command.
        limits: Command limits.
        initial_torque: Command in force before the guard acts (N m).
        stiffness_topic: Topic of the stiffness command, '' if the guard does not command
            the spring.
        initial_stiffness: Stiffness in force before the guard acts (N m/rad), NaN without
            a stiffness topic.
    """

    name: str
    command_topic: str
    limits: GuardLimits
    initial_torque: float
    stiffness_topic: str = ''
    initial_stiffness: float = math.nan

    def initial_state(self) -> GuardState:
        """Return the state before the guard acts: the initial torque and stiffness."""
        return GuardState(self.initial_torque, False, self.initial_stiffness)


@dataclass(frozen=True)
class GuardConfig:
    """Validated configuration of the guard node.

    Attributes:
        fingers: Per-finger settings, in the order of the ``fingers`` parameter.
        enabled: Whether commands are sent.
        monitor: Full name of the monitor node.
        control_rate: Rate of the decisions (Hz).
        monitor_timeout: Hold after this long without an outcome (s); 0 = never.
        values: Every parameter value, by name.
    """

    fingers: tuple[FingerGuard, ...]
    enabled: bool
    monitor: str
    control_rate: float
    monitor_timeout: float
    values: Mapping[str, Any]

    def topic(self, finger: str, output: str) -> str:
        """Return the monitor's topic ``output`` of ``finger`` (e.g. 'outcome')."""
        return f"{self.monitor.rstrip('/')}/{finger}/{output}"

    def command_groups(self) -> dict[str, list[str]]:
        """Return the fingers of each command topic, in the order of ``fingers``."""
        groups: dict[str, list[str]] = {}
        for fg in self.fingers:
            groups.setdefault(fg.command_topic, []).append(fg.name)
        return groups

    def stiffness_groups(self) -> dict[str, list[str]]:
        """Return the fingers of each stiffness command topic, in the order of ``fingers``."""
        groups: dict[str, list[str]] = {}
        for fg in self.fingers:
            if fg.stiffness_topic:
                groups.setdefault(fg.stiffness_topic, []).append(fg.name)
        return groups


def _check_fingers(value: Any) -> list[str]:
    if value is None:   # `-p fingers:=[]`: rclpy cannot type an empty list, it reads none
        raise ParameterError('fingers', 'must name at least one finger (got no value: an '
                                        'empty list?)')
    fingers = check_value(node_specs()[0], value)
    if not fingers:
        raise ParameterError('fingers', 'must name at least one finger (got [])')
    for name in fingers:
        if not _FINGER_NAME.match(name):
            raise ParameterError('fingers', f'finger name {name!r} must start with a letter '
                                            'and contain only letters, digits and underscores')
        if name in _RESERVED:
            raise ParameterError('fingers', f'finger name {name!r} is reserved')
    if len(set(fingers)) != len(fingers):
        raise ParameterError('fingers', f'a finger name appears twice ({fingers!r})')
    return fingers


def resolve_values(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Complete and check a flat mapping of the guard's parameter values.

    Raises:
        ParameterError: for an unknown parameter (with the closest known name), a wrong type
            or a value out of range.
    """
    table = parameter_table(_check_fingers(overrides.get('fingers', ['finger'])))
    known = {spec.name for spec in table}
    for name in overrides:
        if name not in known and name not in _IGNORED and not name.startswith('qos_overrides.'):
            close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.75)
            hint = f' (did you mean {close[0]}?)' if close else ''
            raise ParameterError(name, f'unknown parameter{hint}')
    values: dict[str, Any] = {}
    for spec in table:
        raw = overrides.get(spec.name, values[spec.default_from] if spec.default_from
                            else spec.default)
        values[spec.name] = check_value(spec, raw)
    return values


def _finger_guard(values: Mapping[str, Any], name: str) -> FingerGuard:
    p = f'{name}.'
    lo, hi = values[f'{p}torque_min'], values[f'{p}torque_max']
    if not lo < hi:
        raise ParameterError(f'{p}torque_max', f'must be > torque_min ({hi:g} <= {lo:g})')
    initial = values[f'{p}initial_torque']
    if not lo <= initial <= hi:
        raise ParameterError(f'{p}initial_torque',
                             f'must lie in [torque_min, torque_max] = [{lo:g}, {hi:g}] '
                             f'(got {initial:g})')
    opened = values[f'{p}open_torque']
    if opened > hi:
        raise ParameterError(f'{p}open_torque', f'must be <= torque_max = {hi:g} '
                                                f'(got {opened:g})')
    topic = values[f'{p}command_topic']
    if not topic:
        raise ParameterError(f'{p}command_topic', 'must name a topic (got empty string)')
    spring, stiffness_topic = _stiffness_limits(values, p)
    initial_stiffness = values[f'{p}initial_stiffness'] if spring else math.nan
    limits = GuardLimits(lo, hi, values[f'{p}rate_limit'], opened, spring,
                         values[f'{p}low_margin'] == 'follow')
    return FingerGuard(name, topic, limits, initial, stiffness_topic, initial_stiffness)


def _stiffness_limits(values: Mapping[str, Any], p: str) -> tuple[StiffnessLimits | None, str]:
    """Return the stiffness limits and topic of a finger (None, '' without the topic)."""
    topic = values[f'{p}stiffness_command_topic']
    if not topic:
        return None, ''
    lo, hi = values[f'{p}stiffness_min'], values[f'{p}stiffness_max']
    if not lo < hi:
        raise ParameterError(f'{p}stiffness_max',
                             f'must be > stiffness_min ({hi:g} <= {lo:g})')
    initial = values[f'{p}initial_stiffness']
    if not lo <= initial <= hi:
        raise ParameterError(f'{p}initial_stiffness',
                             f'must lie in [stiffness_min, stiffness_max] = [{lo:g}, {hi:g}] '
                             f'(got {initial:g})')
    return StiffnessLimits(lo, hi, values[f'{p}stiffness_rate_limit']), topic


def _check_command_topics(fingers: Sequence[FingerGuard]) -> None:
    """Refuse a stiffness command topic that is also an effort command topic.

    The effort controller would take the spring stiffnesses (N m/rad) for torques (N m).
    """
    efforts = {f.command_topic for f in fingers}
    for f in fingers:
        if f.stiffness_topic in efforts:
            raise ParameterError(f'{f.name}.stiffness_command_topic',
                                 f'must differ from every command_topic (got '
                                 f'{f.stiffness_topic!r}: the effort controller would take '
                                 'spring stiffnesses for torques)')


def build_config(values: Mapping[str, Any]) -> GuardConfig:
    """Build the guard's configuration from complete, checked values (:func:`resolve_values`).

    Raises:
        ParameterError: naming the parameter and the rule (torque_max <= torque_min, an
            initial torque outside the limits, an open torque above torque_max, an empty
            topic or monitor name, a stiffness command topic that is an effort one).
    """
    fingers = tuple(_finger_guard(values, n) for n in _check_fingers(values['fingers']))
    _check_command_topics(fingers)
    monitor = values['monitor']
    if not monitor.strip('/'):
        raise ParameterError('monitor', f'must name the monitor node (got {monitor!r})')
    return GuardConfig(fingers, values['enabled'], monitor, values['control_rate'],
                       values['monitor_timeout'], dict(values))


def config_from_overrides(overrides: Mapping[str, Any]) -> GuardConfig:
    """Validate a flat mapping of parameter values and build the guard's configuration.

    Raises:
        ParameterError: naming the parameter and the rule.
    """
    return build_config(resolve_values(overrides))
