"""The grasp guard's decisions and parameters, without ROS."""

from __future__ import annotations

import dataclasses
import math

from grasp_state_monitor.supervision import guard_policy
from grasp_state_monitor.supervision.guard_policy import (
    Action,
    config_from_overrides,
    decide,
    GuardLimits,
    GuardState,
    LOSING_OUTCOMES,
    MonitorView,
    ramp,
    step,
)
from grasp_state_monitor.supervision.parameters import ParameterError
import pytest

#: The actuator of issue 11's finger: [0.002, 0.04] N m, 0.05 N m/s, opens at 0 N m.
LIMITS = GuardLimits(torque_min=0.002, torque_max=0.04, rate_limit=0.05, open_torque=0.0)
DT = 0.02  # 50 Hz: at most 0.001 N m a step


def view(outcome: str, torque: float = math.nan, age_s: float = 0.1) -> MonitorView:
    return MonitorView(outcome, torque, age_s)


# -- ramp ----------------------------------------------------------------------------------


def test_ramp_moves_at_most_rate_times_dt_and_stops_on_the_target() -> None:
    assert ramp(0.02, 0.0113, 0.05, 0.02) == pytest.approx(0.019)
    assert ramp(0.02, 0.03, 0.05, 0.02) == pytest.approx(0.021)
    assert ramp(0.02, 0.0195, 0.05, 0.02) == 0.0195
    assert ramp(0.02, 0.01, 0.05, -1.0) == 0.02  # time never runs backwards


def test_ramp_to_the_recommendation_reaches_it_in_distance_over_rate() -> None:
    state = GuardState(0.02)
    commands = []
    for _ in range(20):
        state, decision = step(view('EJECTION_CLOSING', 0.0113), state, LIMITS, DT)
        commands.append(state.command)
    # 0.0087 N m at 0.05 N m/s: 0.174 s, i.e. 8.7 steps of 0.02 s.
    assert commands[:8] == pytest.approx([0.02 - 0.001 * (i + 1) for i in range(8)])
    assert commands[8:] == pytest.approx([0.0113] * 12)
    assert decision.action is Action.HOLD
    assert decision.reason == 'EJECTION_CLOSING: at the recommended torque 0.0113 N m'


def test_ramp_decision_gives_its_reason_with_numbers() -> None:
    decision = decide(view('EJECTION_CLOSING', 0.0113), GuardState(0.02), LIMITS, DT)
    assert decision.action is Action.RAMP
    assert decision.command == pytest.approx(0.019)
    assert decision.target == 0.0113
    assert decision.reason == ('EJECTION_CLOSING: lower Ta from 0.02 to 0.0113 N m at '
                               '0.05 N m/s (0.174 s)')
    assert not decision.regrasp_started


def test_recommendation_within_the_deadband_is_not_chased() -> None:
    # Recomputed recommendations of one grasp differ by the advisor's search resolution.
    state = GuardState(0.0076020)
    decision = decide(view('STABLE_EQUILIBRIUM', 0.0076025), state, LIMITS, DT)
    assert (decision.action, decision.command) == (Action.HOLD, 0.0076020)
    assert decision.target == 0.0076025
    assert decision.reason == 'STABLE_EQUILIBRIUM: at the recommended torque 0.007602 N m'
    moved = decide(view('STABLE_EQUILIBRIUM', 0.0077), state, LIMITS, DT)  # 1.3 % away
    assert (moved.action, moved.command) == (Action.RAMP, 0.0077)


# -- limits and regrasp ----------------------------------------------------------------------


def test_stable_recommendation_outside_the_limits_is_clamped() -> None:
    decision = decide(view('STABLE_EQUILIBRIUM', 0.05), GuardState(0.0395), LIMITS, DT)
    assert decision.action is Action.RAMP
    assert decision.target == 0.04
    assert decision.command == 0.04
    assert 'clamped to [0.002, 0.04] N m' in decision.reason
    low = decide(view('STABLE_EQUILIBRIUM', 0.001), GuardState(0.0025), LIMITS, DT)
    assert (low.target, low.command) == (0.002, 0.002)


@pytest.mark.parametrize('outcome', sorted(LOSING_OUTCOMES))
def test_losing_outcome_without_torque_is_a_regrasp(outcome: str) -> None:
    state, decision = step(view(outcome), GuardState(0.02), LIMITS, DT)
    assert decision.action is Action.REGRASP
    assert decision.regrasp_started
    assert decision.target == 0.0
    assert decision.command == pytest.approx(0.019)  # rate-limited toward the open torque
    assert decision.reason == (f"{outcome}: no torque within the monitor's limits saves the "
                               'grasp: open (Ta -> 0 N m) and regrasp')
    assert state.regrasping
    # Announced once: the next decisions continue the regrasp without a new announcement.
    state, again = step(view(outcome), state, LIMITS, DT)
    assert again.action is Action.REGRASP and not again.regrasp_started
    assert state.command == pytest.approx(0.018)


def test_losing_outcome_with_a_torque_outside_the_limits_is_a_regrasp() -> None:
    decision = decide(view('EJECTION_CLOSING', 0.001), GuardState(0.02), LIMITS, DT)
    assert decision.action is Action.REGRASP and decision.regrasp_started
    assert 'the recommended 0.001 N m lies outside [0.002, 0.04] N m' in decision.reason


def test_regrasp_lasts_until_a_grasp_is_advised_again() -> None:
    state, _ = step(view('EJECTION_CLOSING'), GuardState(0.02), LIMITS, DT)
    state, lost = step(view('NO_CONTACT'), state, LIMITS, DT)
    assert lost.action is Action.REGRASP and not lost.regrasp_started
    assert lost.reason == 'NO_CONTACT: regrasp in progress (Ta -> 0 N m)'
    state, regrasped = step(view('STABLE_TWO_CONTACT', 0.02), state, LIMITS, DT)
    assert regrasped.action is Action.RAMP and regrasped.target == 0.02
    assert not state.regrasping


# -- holding and waiting --------------------------------------------------------------------


def test_no_monitor_output_waits() -> None:
    decision = decide(MonitorView(), GuardState(0.02), LIMITS, DT)
    assert (decision.action, decision.command) == (Action.WAIT, 0.02)
    assert decision.reason == 'no output of the monitor yet'


def test_silent_monitor_or_stale_inputs_hold_the_command() -> None:
    silent = decide(view('EJECTION_CLOSING', 0.0113, age_s=4.0), GuardState(0.02), LIMITS,
                    DT, monitor_timeout=3.0)
    assert (silent.action, silent.command) == (Action.HOLD, 0.02)
    assert silent.reason.startswith('no outcome from the monitor for 4 s')
    # With monitor_timeout = 0 the age is not judged.
    assert decide(view('EJECTION_CLOSING', 0.0113, age_s=4.0), GuardState(0.02), LIMITS,
                  DT).action is Action.RAMP
    stale = decide(view('STALE', 0.0113), GuardState(0.02), LIMITS, DT)
    assert (stale.action, stale.command) == (Action.HOLD, 0.02)
    assert 'STALE' in stale.reason


def test_no_contact_and_stable_without_torque_hold() -> None:
    for outcome in ('NO_CONTACT', 'STABLE_TWO_CONTACT'):
        decision = decide(view(outcome), GuardState(0.02), LIMITS, DT)
        assert (decision.action, decision.command) == (Action.HOLD, 0.02)
        assert decision.reason == f'{outcome}: no torque to follow: hold 0.02 N m'


# -- parameters ---------------------------------------------------------------------------


def test_defaults_build_a_disabled_guard_of_one_finger() -> None:
    config = config_from_overrides({})
    assert not config.enabled
    assert config.monitor == '/grasp_state_monitor'
    assert config.control_rate == 50.0 and config.monitor_timeout == 3.0
    (finger,) = config.fingers
    assert finger.name == 'finger'
    assert finger.command_topic == 'finger/effort_controller/commands'
    assert finger.limits == GuardLimits(0.0, 1.0, 0.5, 0.0)
    assert finger.initial_torque == 0.0  # = torque_min
    assert config.topic('finger', 'outcome') == '/grasp_state_monitor/finger/outcome'


def test_fingers_sharing_a_command_topic_share_one_array() -> None:
    config = config_from_overrides({
        'fingers': ['left', 'right', 'thumb'], 'monitor': '/hand/monitor/',
        'left.command_topic': 'hand/commands', 'right.command_topic': 'hand/commands'})
    assert config.command_groups() == {'hand/commands': ['left', 'right'],
                                       'thumb/effort_controller/commands': ['thumb']}
    assert config.topic('left', 'recommended_actuator_torque') == (
        '/hand/monitor/left/recommended_actuator_torque')


def test_initial_torque_defaults_to_torque_min() -> None:
    config = config_from_overrides({'finger.torque_min': 0.002, 'finger.torque_max': 0.04})
    assert config.fingers[0].initial_torque == 0.002


@pytest.mark.parametrize('overrides, message', [
    ({'finger.torque_min': 0.04, 'finger.torque_max': 0.002},
     r'finger.torque_max: must be > torque_min \(0.002 <= 0.04\)'),
    ({'finger.torque_max': 0.04, 'finger.initial_torque': 0.05},
     r'finger.initial_torque: must lie in \[torque_min, torque_max\] = \[0, 0.04\] '
     r'\(got 0.05\)'),
    ({'finger.torque_max': 0.04, 'finger.open_torque': 0.05},
     r'finger.open_torque: must be <= torque_max = 0.04 \(got 0.05\)'),
    ({'finger.rate_limit': 0.0}, 'finger.rate_limit: must be > 0'),
    ({'control_rate': 0.0}, 'control_rate: must be >= 1e-06 \\(got 0\\)'),
    ({'monitor_timeout': -1.0}, 'monitor_timeout: must be >= 0'),
    ({'enabled': 'yes'}, 'enabled: must be true or false'),
    ({'monitor': '/'}, r"monitor: must name the monitor node \(got '/'\)"),
    ({'finger.command_topic': ''}, 'finger.command_topic: must name a topic'),
    ({'fingers': []}, r'fingers: must name at least one finger \(got \[\]\)'),
    ({'fingers': ['a', 'a']}, 'fingers: a finger name appears twice'),
    ({'fingers': ['enabled']}, "fingers: finger name 'enabled' is reserved"),
    ({'finger.rate_limt': 1.0}, r'finger.rate_limt: unknown parameter \(did you mean '
                                r'finger.rate_limit\?\)'),
])
def test_bad_parameters_are_refused_with_their_reason(overrides: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        config_from_overrides(overrides)


def test_every_parameter_has_a_description_and_the_table_documents_it() -> None:
    table = guard_policy.parameter_table(['finger'])
    assert all(spec.description for spec in table)
    rows = {row[0]: row for row in guard_policy.table_rows()}
    assert rows['<finger>.initial_torque'][2] == '= torque_min'
    assert rows['<finger>.rate_limit'][3] == '> 0'
    assert rows['enabled'][2] == 'False'
    assert rows['control_rate'][3] == '>= 1e-06 and <= 1000; read-only (set at start-up)'


# -- the spring stiffness lever ---------------------------------------------------------------

#: The stiffness finger of the closed-loop catalogue: K in [0.0005, 0.01] N m/rad at
#: 0.02 N m/rad/s, the torque fixed (the monitor recommends no torque change).
SPRING = guard_policy.StiffnessLimits(stiffness_min=0.0005, stiffness_max=0.01, rate_limit=0.02)
STIFF = GuardLimits(0.002, 0.04, 0.05, 0.0, SPRING)


def spring_view(outcome: str, torque: float, stiffness: float) -> MonitorView:
    return MonitorView(outcome, torque, 0.1, stiffness)


def test_losing_outcome_with_a_stiffness_ramps_the_spring_and_holds_the_torque() -> None:
    state = GuardState(0.02, False, 0.001)
    ks = []
    for _ in range(12):
        state, decision = step(spring_view('EJECTION_CLOSING', math.nan, 0.0028), state,
                               STIFF, DT)
        ks.append(state.stiffness)
        assert state.command == 0.02 and not state.regrasping
    # 0.0018 N m/rad at 0.02 N m/rad/s: 0.09 s, 4.5 steps of 0.02 s (0.0004 each).
    assert ks[:4] == pytest.approx([0.001 + 0.0004 * (i + 1) for i in range(4)])
    assert ks[4:] == pytest.approx([0.0028] * 8)
    assert decision.action is Action.HOLD
    assert decision.reason == ('EJECTION_CLOSING: at the recommended spring stiffness '
                               '0.0028 N m/rad')
    first = decide(spring_view('EJECTION_CLOSING', math.nan, 0.0028),
                   GuardState(0.02, False, 0.001), STIFF, DT)
    assert (first.action, first.command, first.target) == (Action.RAMP, 0.02, 0.02)
    assert (first.stiffness, first.stiffness_target) == (pytest.approx(0.0014), 0.0028)
    assert first.reason == ('EJECTION_CLOSING: raise the spring stiffness from 0.001 to '
                            '0.0028 N m/rad at 0.02 N m/rad/s (0.09 s); hold Ta 0.02 N m')


def test_the_torque_comes_first_and_the_stiffness_holds_meanwhile() -> None:
    state, decision = step(spring_view('EJECTION_CLOSING', 0.0113, 0.0028),
                           GuardState(0.02, False, 0.001), STIFF, DT)
    assert decision.action is Action.RAMP and decision.target == 0.0113
    assert (state.command, state.stiffness) == (pytest.approx(0.019), 0.001)
    # A recommended torque equal to the command does not help: the spring moves.
    _, spring = step(spring_view('EJECTION_CLOSING', 0.02, 0.0028),
                     GuardState(0.02, False, 0.001), STIFF, DT)
    assert spring.stiffness_target == 0.0028


def test_stiffness_outside_the_limits_of_a_losing_grasp_is_a_regrasp_stable_is_clamped(
) -> None:
    lost = decide(spring_view('EJECTION_CLOSING', math.nan, 0.02),
                  GuardState(0.02, False, 0.001), STIFF, DT)
    assert lost.action is Action.REGRASP and lost.regrasp_started
    stable = decide(spring_view('STABLE_EQUILIBRIUM', 0.02, 0.02),
                    GuardState(0.02, False, 0.0099), STIFF, DT)
    assert (stable.action, stable.stiffness_target, stable.stiffness) == (
        Action.RAMP, 0.01, 0.01)
    assert 'clamped to [0.0005, 0.01] N m/rad' in stable.reason


def test_without_the_spring_lever_a_stiffness_is_ignored() -> None:
    state, decision = step(spring_view('EJECTION_CLOSING', math.nan, 0.0028),
                           GuardState(0.02), LIMITS, DT)
    assert decision.action is Action.REGRASP
    assert math.isnan(state.stiffness)


def test_stiffness_parameters_build_the_lever_only_with_a_topic() -> None:
    plain = config_from_overrides({}).fingers[0]
    assert plain.limits.stiffness is None and plain.stiffness_topic == ''
    assert math.isnan(plain.initial_state().stiffness)
    config = config_from_overrides({
        'fingers': ['left', 'right'], 'left.stiffness_command_topic': 'hand/stiffness',
        'right.stiffness_command_topic': 'hand/stiffness', 'left.stiffness_min': 0.0005,
        'left.stiffness_max': 0.01, 'left.stiffness_rate_limit': 0.02,
        'left.initial_stiffness': 0.001})
    left = config.fingers[0]
    assert left.limits.stiffness == SPRING
    assert left.initial_state() == GuardState(0.0, False, 0.001)
    assert config.stiffness_groups() == {'hand/stiffness': ['left', 'right']}
    assert config.fingers[1].initial_stiffness == 0.0  # = stiffness_min


@pytest.mark.parametrize('overrides, message', [
    ({'finger.stiffness_min': 0.01, 'finger.stiffness_max': 0.001},
     r'finger.stiffness_max: must be > stiffness_min \(0.001 <= 0.01\)'),
    ({'finger.initial_stiffness': 2.0},
     r'finger.initial_stiffness: must lie in \[stiffness_min, stiffness_max\] = \[0, 1\] '
     r'\(got 2\)'),
    ({'finger.stiffness_rate_limit': 0.0}, 'finger.stiffness_rate_limit: must be > 0'),
    ({'finger.stiffness_min': -1.0}, 'finger.stiffness_min: must be >= 0'),
])
def test_bad_stiffness_parameters_are_refused(overrides: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        config_from_overrides({'finger.stiffness_command_topic': 'k', **overrides})


def test_a_fresh_losing_outcome_waits_for_its_recommendation_before_a_regrasp() -> None:
    """The monitor sends the outcome and its recommendation on two topics."""
    young = view('EJECTION_CLOSING', age_s=guard_policy.ADVICE_GRACE_S / 2)
    state, decision = step(young, GuardState(0.02), LIMITS, DT)
    assert (decision.action, decision.command, state.regrasping) == (Action.HOLD, 0.02, False)
    assert decision.reason == 'EJECTION_CLOSING: waiting for the recommendation: hold 0.02 N m'
    # The recommendation arrives: followed, no regrasp.
    _, follow = step(view('EJECTION_CLOSING', 0.0113, age_s=0.01), state, LIMITS, DT)
    assert follow.action is Action.RAMP and not follow.regrasp_started
    # None arrives: a regrasp once the grace is over; a regrasp in progress never waits.
    state, late = step(view('EJECTION_CLOSING', age_s=guard_policy.ADVICE_GRACE_S), state,
                       LIMITS, DT)
    assert late.action is Action.REGRASP and late.regrasp_started
    _, going = step(young, state, LIMITS, DT)
    assert going.action is Action.REGRASP


def test_a_losing_outcome_that_came_with_its_advice_regrasps_at_once() -> None:
    """The monitor's advice array: no recommendation can still be on its way."""
    young = dataclasses.replace(view('EJECTION_CLOSING', age_s=0.0), atomic=True)
    state, decision = step(young, GuardState(0.02), LIMITS, DT)
    assert decision.action is Action.REGRASP and decision.regrasp_started
    assert state.regrasping


# -- low-margin advice (issue 17) ----------------------------------------------------------


def low_margin_view(low: float) -> MonitorView:
    """Return a losing grasp that only ``low`` (N m) holds, with a low margin."""
    return MonitorView('EJECTION_CLOSING', math.nan, 0.1, math.nan, low)


def test_low_margin_advice_is_followed_by_default() -> None:
    state = GuardState(0.02)
    new, decision = guard_policy.step(low_margin_view(0.03), state, LIMITS, 0.02)
    assert decision.action is Action.RAMP and decision.target == 0.03
    assert decision.reason.startswith('low-margin advice: EJECTION_CLOSING: raise Ta')
    assert not decision.regrasp_started and not new.regrasping
    assert guard_policy.config_from_overrides({}).fingers[0].limits.follow_low_margin


def test_low_margin_advice_regrasps_when_the_guard_says_so() -> None:
    limits = dataclasses.replace(LIMITS, follow_low_margin=False)
    _, decision = guard_policy.step(low_margin_view(0.03), GuardState(0.02), limits, 0.02)
    assert decision.action is Action.REGRASP and decision.regrasp_started
    config = guard_policy.config_from_overrides({'finger.low_margin': 'regrasp'})
    assert not config.fingers[0].limits.follow_low_margin
    with pytest.raises(ParameterError, match=r'finger\.low_margin: must be one of follow, '
                                             r'regrasp'):
        guard_policy.config_from_overrides({'finger.low_margin': 'hope'})


def test_low_margin_advice_outside_the_limits_or_during_a_regrasp_is_not_followed() -> None:
    _, decision = guard_policy.step(low_margin_view(0.05), GuardState(0.02), LIMITS, 0.02)
    assert decision.action is Action.REGRASP  # 0.05 N m is above torque_max
    _, decision = guard_policy.step(low_margin_view(0.03), GuardState(0.01, True), LIMITS,
                                    0.02)
    assert decision.action is Action.REGRASP and not decision.regrasp_started
