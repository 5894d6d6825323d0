"""Closed loop in MuJoCo: the simulator's samples feed the supervisor, a policy sets the torque.

Scenario of issue 11: Table 1 set 2 scaled to l1 = 0.05 m, a distal spring K = 0.001 N m/rad
with rest angle 0, Ta = 0.02 N m within [0.002, 0.04] N m, point contact, distal-only starts
predicted EJECTION_CLOSING. The supervisor reads the live actuator torque from the samples'
effort (``joints.actuator``), as a monitor wired to the hand does. Three policies, each
moving the command at most ``RATE_LIMIT`` N m/s, deciding at every sample (200 Hz):

* open loop: Ta stays 0.02 N m;
* the guard: :func:`~grasp_state_monitor.supervision.guard_policy.step` on the supervisor's
  outcome and recommended torque;
* naive: ramp to torque_max on any warning (level WARN or ERROR).

Measured on 2026-12-15 (mujoco 4.0.1), rate limit 0.05 N m/s (time lost in s; the first
warning comes with the first sample in contact, 5 ms, and both policies act on that sample):

=============  ===============  ==================  ===============
start          open loop        guard               naive (max Ta)
=============  ===============  ==================  ===============
(0.90, 0.05)   lost at 0.889    held (Ta 0.0103)    lost at 0.477
(0.93, 0.20)   lost at 0.537    held (Ta 0.0073)    lost at 0.340
(0.96, 0.35)   lost at 0.310    held (Ta 0.0067)    lost at 0.223
=============  ===============  ==================  ===============

With 0.1 or 0.03 N m/s the guard still holds all three (naive: lost at 0.19-0.55 s); with
0.01 N m/s it holds only (0.90, 0.05): the ramp to the advice (1.2-1.3 s) is then longer than
the slide (0.31-0.54 s), and the object is lost later (0.744 and 0.357 s instead of 0.537 and
0.310 s).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace

from core_fixtures import SPRING_SET2_L1, SPRING_SET2_MODEL
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.demo.closed_loop import feed_sample, JOINTS
from grasp_state_monitor.sim import DistalStart, Scenario, simulate
from grasp_state_monitor.supervision import guard_policy
from grasp_state_monitor.supervision.guard_policy import GuardLimits, GuardState, MonitorView
from grasp_state_monitor.supervision.supervisor import (
    FingerReport,
    FingerSettings,
    Level,
    MonitorConfig,
    MonitorSettings,
    PlaneSettings,
    Supervisor,
)
import pytest

L1, MODEL = SPRING_SET2_L1, SPRING_SET2_MODEL
FINGER = Finger.from_mapping(MODEL)
TA = 0.02
RATE_LIMIT = 0.05
LIMITS = GuardLimits(torque_min=0.002, torque_max=0.04, rate_limit=RATE_LIMIT, open_torque=0.0)

#: policy(report, current command, dt) -> next command (N m); its state lives in the loop.
Policy = Callable[['Loop', FingerReport, float], float]


class Loop:
    """A simulator controller: supervisor + policy, with the times of warning and action."""

    def __init__(self, cache_dir: str, policy: Policy) -> None:
        settings = FingerSettings('finger', FINGER, ContactShape.point(), JOINTS[0],
                                  JOINTS[1], JOINTS[2])
        self.sup = Supervisor(MonitorConfig((settings,), MonitorSettings(),
                                            PlaneSettings(80, 80, cache_dir)))
        self.policy = policy
        self.state = GuardState(TA)
        self.first_warning: float | None = None
        self.first_action: float | None = None
        self._t = 0.0

    def __call__(self, t: float, sample: Mapping[str, float]) -> float | None:
        """Feed one sample (s, config units) to the supervisor; return the command (N m)."""
        report = feed_sample(self.sup, t, sample)
        if report is None:
            return None
        dt, self._t = t - self._t, t
        if self.first_warning is None and report.level in (Level.WARN, Level.ERROR):
            self.first_warning = t
        command = self.policy(self, report, dt)
        if self.first_action is None and command != TA:
            self.first_action = t
        return command


def guard(loop: Loop, report: FingerReport, dt: float) -> float:
    view = MonitorView(report.outcome, report.recommended_actuator_torque, 0.0)
    loop.state, _ = guard_policy.step(view, loop.state, LIMITS, dt)
    return loop.state.command


def naive(loop: Loop, report: FingerReport, dt: float) -> float:
    if report.level in (Level.WARN, Level.ERROR) or loop.state.command != TA:
        loop.state = GuardState(guard_policy.ramp(loop.state.command, LIMITS.torque_max,
                                                  RATE_LIMIT, dt))
    return loop.state.command


def run(start: tuple[float, float], controller: Loop | None = None,
        torque: float = TA) -> tuple[str | None, float | None]:
    """Run a start (k2/l2, theta2 in rad); return MuJoCo's outcome and time lost (s)."""
    scenario = Scenario(name='closed_loop', model={**MODEL, 'actuator': {'torque': torque}},
                        contact={'shape': 'point'},
                        start=DistalStart(k2=start[0] * FINGER.l2, theta2=start[1]),
                        duration=6.0)
    truth = simulate(scenario, controller=controller).truth
    return truth.outcome, truth.time_lost


def test_controller_torque_replaces_the_scenario_torque() -> None:
    start = (0.93, 0.20)
    assert run(start)[0] == 'EJECTION_CLOSING'
    seen: list[float] = []

    def hold_low(t: float, sample: Mapping[str, float]) -> float:
        seen.append(sample['effort'])
        return 0.0076

    scenario = Scenario(name='low', model=MODEL, contact={'shape': 'point'},
                        start=DistalStart(k2=0.93 * FINGER.l2, theta2=0.20), duration=6.0)
    result = simulate(scenario, controller=hold_low)
    assert result.truth.outcome == 'STABLE_EQUILIBRIUM'
    assert seen[0] == pytest.approx(TA)  # the first sample is taken before the first answer
    assert seen[1:] == pytest.approx([0.0076] * (len(seen) - 1))
    assert result.samples.effort[1:] == pytest.approx([0.0076] * (len(result.samples) - 1))
    # Keeping the command (None) is the open loop.
    assert simulate(scenario, controller=lambda t, s: None).truth == simulate(scenario).truth


@pytest.mark.parametrize('start, open_lost, naive_lost', [
    ((0.90, 0.05), 0.889, 0.477), ((0.93, 0.20), 0.537, 0.340), ((0.96, 0.35), 0.310, 0.223)])
def test_guard_holds_what_open_loop_and_naive_policy_lose(
        cache_dir: str, start: tuple[float, float], open_lost: float,
        naive_lost: float) -> None:
    outcome, lost = run(start)
    assert outcome == 'EJECTION_CLOSING' and lost == pytest.approx(open_lost, abs=0.01)
    loop = Loop(cache_dir, guard)
    assert run(start, loop) == ('STABLE_EQUILIBRIUM', None)
    assert loop.first_warning == pytest.approx(0.005)  # the first sample in contact
    assert loop.first_action == loop.first_warning  # the guard acts on the first warning
    assert 0.006 < loop.state.command < 0.011  # lowered, within the limits
    rash = Loop(cache_dir, naive)
    outcome, lost = run(start, rash)
    assert outcome == 'EJECTION_CLOSING' and lost == pytest.approx(naive_lost, abs=0.01)
    assert rash.first_action == rash.first_warning == pytest.approx(0.005)


def test_controller_stiffness_replaces_the_spring_at_runtime() -> None:
    """The spring is the lever: a stiffer spring from the first sample holds the grasp."""
    from grasp_state_monitor.sim.simulate import Command

    scenario = Scenario(name='stiff', model=MODEL, contact={'shape': 'point'},
                        start=DistalStart(k2=0.93 * FINGER.l2, theta2=0.20), duration=6.0)
    held = simulate(scenario, controller=lambda t, s: Command(stiffness=0.003)).truth
    assert held.outcome == 'STABLE_EQUILIBRIUM' and held.time_lost is None
    assert held.final_k2 is not None and held.final_k2 < 0.99 * FINGER.l2
    # The same stiffness as the model's changes nothing.
    same = simulate(scenario, controller=lambda t, s: Command(stiffness=0.001)).truth
    assert same.outcome == 'EJECTION_CLOSING'
    assert same.time_lost == pytest.approx(run((0.93, 0.20))[1])


def test_regrasp_opens_releases_and_grasps_again_from_the_regrasp_start() -> None:
    """A finger without a spring: open loop loses the object, a regrasp keeps it."""
    from grasp_state_monitor.sim.simulate import Command

    model = {**MODEL, 'spring': {'stiffness': 0.0, 'rest_angle': 0.0}}
    start = DistalStart(k2=0.93 * FINGER.l2, theta2=0.20)
    again = DistalStart(k2=0.3 * FINGER.l2, theta2=0.5236)
    scenario = Scenario(name='regrasp', model=model, contact={'shape': 'point'}, start=start,
                        duration=6.0, regrasp_start=again)
    lost = simulate(scenario).truth
    assert lost.outcome == 'EJECTION_CLOSING' and lost.regrasp_time is None
    asked: list[float] = []

    def regrasp_once(t: float, sample: Mapping[str, float]) -> Command | None:
        asked.append(t)
        return Command(regrasp=True) if t >= 0.05 else None

    result = simulate(scenario, controller=regrasp_once)
    truth = result.truth
    assert asked[-1] == pytest.approx(0.05)  # not called after the regrasp
    assert truth.regrasp_time == pytest.approx(0.05)
    assert truth.released_time is not None and 0.05 <= truth.released_time < 0.1
    assert truth.outcome == 'STABLE_EQUILIBRIUM' and truth.time_lost is None
    assert truth.time_event > truth.released_time
    assert truth.scenario['regrasp_start']['k2'] == pytest.approx(again.k2)
    # The samples go on after the release: the opening (Ta = -0.02 N m), then the regrasp.
    t = result.samples.t
    assert (t[1:] > t[:-1]).all()
    assert result.samples.effort[11] == pytest.approx(-0.02)
    assert result.samples.k2[-1] == pytest.approx(truth.final_k2, abs=1e-4)
    # Without a regrasp start the run ends with the object released, neither kept nor lost.
    released = simulate(replace(scenario, regrasp_start=None), controller=regrasp_once).truth
    assert (released.outcome, released.termination, released.time_lost) == (
        None, 'released', None)
