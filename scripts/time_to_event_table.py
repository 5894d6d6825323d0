"""Time to event against MuJoCo: the error at the first warning and at mid-slide, per scenario.

Each scenario of the MuJoCo catalogue whose slide ends (an ejection, a contact loss, or a
slide to a stable end) is simulated; its samples (joint angles with velocities, the
actuator's effort, the contact locations, optionally with seeded noise) feed the supervisor,
whose finger is given the simulator's damping (``motion.joint_damping``: the MuJoCo joints'
damping, ``motion.actuator_damping``: the input link's, in the finger's torque unit). The
observed remaining time at a report is the time until MuJoCo loses the object, or, for a
stable end, until theta1 comes within ``rest_travel`` of its final value (when the monitor
says "at rest"). The error is ``estimate / observed - 1``.

    .venv/bin/python scripts/time_to_event_table.py [--noise 0.002] [--rate 200]

prints the table with the motion model and without damping: the uncalibrated monitor, whose
time is unknown ('unknown') until the slide it observes fixes the model's scale
(:mod:`grasp_state_monitor.supervision.outlook`).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import math
import sys

from grasp_state_monitor.core.advice.motion import Damping
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.demo.closed_loop import finger_settings, finger_supervisor, JOINTS
from grasp_state_monitor.sim import mjcf
from grasp_state_monitor.sim.scenarios import CATALOGUE
from grasp_state_monitor.sim.simulate import Scenario, SimResult, simulate
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    FingerSettings,
    JointStateRecord,
    Level,
    MonitorSettings,
    PlaneSettings,
)

#: Outcomes whose slide ends at an event that MuJoCo times.
LOSSES = ('EJECTION_CLOSING', 'EJECTION_OPENING', 'DISTAL_CONTACT_LOST')
#: The worst error is taken over the reports at least this long (s) before the event.
WORST_FROM_S = 0.02


def sim_damping(scenario: Scenario, result: SimResult) -> Damping:
    """Return the MuJoCo finger's damping in the scenario's units (torque unit s/rad)."""
    s = result.samples
    l1_m = float(scenario.model['l1']) * s.length_scale
    joint = mjcf.JOINT_DAMPING * (l1_m / mjcf.SIM_L1) ** 2 / s.torque_scale
    linkage = scenario.model['transmission']['type'] == 'linkage'
    return Damping(joint, 0.05 * joint if linkage else 0.0)


def shape_of(scenario: Scenario) -> ContactShape:
    """Return the contact shape of a scenario."""
    c = scenario.contact
    if c['shape'] == 'circle':
        return ContactShape.circle(float(c['radius']))
    if c['shape'] == 'line':
        return ContactShape.line(float(c['length']))
    return ContactShape.point()


@dataclass
class Row:
    """The time to event of one scenario's reports against MuJoCo's."""

    name: str
    outcome: str
    duration: float          # s, from the first warning to the event
    first: float             # relative error at the first warning
    mid: float               # relative error at mid-slide
    worst: float             # largest |relative error| from the first warning on


def feed(scenario: Scenario, result: SimResult, settings: FingerSettings,
         cache_dir: str) -> list[tuple[float, Level, float]]:
    """Feed a run's samples to a supervisor; return (t, level, time to event) per report."""
    sup = finger_supervisor(settings, PlaneSettings(120, 120, cache_dir))
    s = result.samples
    out = []
    for i in range(len(s)):
        t = float(s.t[i])
        if s.proximal_valid[i]:
            sup.on_contact('finger', 'proximal', ContactRecord(t, float(s.k1[i])), t)
        if s.distal_valid[i]:
            sup.on_contact('finger', 'distal', ContactRecord(t, float(s.k2[i])), t)
        if not s.joint_valid[i]:
            continue
        update = sup.on_joint_state(JointStateRecord(
            JOINTS, [float(s.theta1[i]), float(s.theta2[i]), 0.0],
            [float(s.omega1[i]), float(s.omega2[i]), 0.0], [0.0, 0.0, float(s.effort[i])], t),
            t)
        report = update.reports.get('finger')
        if report is not None and report.distal_contact:
            out.append((t, report.level, report.time_to_event))
    return out


def event_time(result: SimResult, clean: SimResult, rest_travel: float) -> float | None:
    """Return MuJoCo's time of the end: the loss, or theta1 within rest_travel of its end."""
    truth = result.truth
    if truth.outcome in LOSSES:
        return truth.time_lost
    if truth.outcome is None:
        return None
    s = clean.samples
    gap = [abs(float(x) - truth.final_theta1) for x in s.theta1]
    far = [i for i, g in enumerate(gap) if g > rest_travel]
    if not far or far[-1] + 1 >= len(s):
        return None
    i = far[-1]   # the crossing, interpolated between the samples i and i + 1
    u = (gap[i] - rest_travel) / (gap[i] - gap[i + 1])
    return float(s.t[i] + u * (s.t[i + 1] - s.t[i]))


def evaluate(name: str, damping: bool, cache_dir: str, noise: float = 0.0,
             rate: float = 200.0, seed: int = 1) -> Row | None:
    """Evaluate one catalogue scenario; None if its slide does not end in MuJoCo."""
    scenario = CATALOGUE[name]
    clean = simulate(scenario, rate=rate)
    result = simulate(scenario, rate=rate, noise_std=noise, seed=seed) if noise else clean
    mon = MonitorSettings()
    t_end = event_time(result, clean, mon.rest_travel)
    if t_end is None:
        return None
    finger = Finger.from_mapping(scenario.model)
    settings = finger_settings(finger, shape_of(scenario))
    if damping:
        settings = replace(settings, damping=sim_damping(scenario, clean))
    reports = feed(scenario, result, settings, cache_dir)
    warned = [(t, tte) for t, level, tte in reports
              if level in (Level.WARN, Level.ERROR) and t < t_end]
    if not warned:
        return None
    t0 = warned[0][0]
    if t_end - t0 < WORST_FROM_S:
        return None   # ends within a few samples of the warning: nothing to time
    errors = [(t, tte / (t_end - t) - 1.0) for t, tte in warned]
    mid_t = 0.5 * (t0 + t_end)
    mid = min(errors, key=lambda e: abs(e[0] - mid_t))[1]
    timed = [abs(e) for t, e in errors if t_end - t >= WORST_FROM_S and e == e]
    return Row(name, str(result.truth.outcome), t_end - t0, errors[0][1], mid,
               max(timed, default=math.nan))


def table(rows: list[Row], title: str) -> str:
    """Return the rows as a text table."""
    out = [title, f'{"scenario":36s} {"outcome":20s} {"slide s":>8s} {"first":>8s} '
                  f'{"mid":>8s} {"worst":>8s}']
    for r in rows:
        out.append(f'{r.name:36s} {r.outcome:20s} {r.duration:8.3f} {_pct(r.first)} '
                   f'{_pct(r.mid)} {_pct(r.worst)}')
    return '\n'.join(out)


def _pct(x: float) -> str:
    if math.isnan(x):
        return ' unknown'
    return f'{100 * x:+7.1f}%' if math.isfinite(x) else '     inf'


def main(argv: list[str] | None = None) -> int:
    """Print the time-to-event tables of the catalogue."""
    import tempfile
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--noise', type=float, default=0.0,
                        help='joint angle noise (rad; contacts: noise * l1)')
    parser.add_argument('--rate', type=float, default=200.0, help='sample rate (Hz)')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as cache:
        for damping, title in ((True, 'motion model (damping of the MuJoCo finger)'),
                               (False, 'uncalibrated (the slide observed scales the model)')):
            rows = [r for n in CATALOGUE
                    if (r := evaluate(n, damping, cache, args.noise, args.rate)) is not None]
            print(table(rows, f'{title}, noise {args.noise:g}, {args.rate:g} Hz'))
            print()
    return 0


if __name__ == '__main__':
    sys.exit(main())
