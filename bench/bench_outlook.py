"""Cost of the motion model's time to event and of loss_probability per supervisor update.

A MuJoCo run of ``set2_closing_ejection`` (200 Hz, its slide to the ejection) is fed to a
supervisor, instant by instant (two contacts and a joint state, as the node and the replay
feed it), five ways: the defaults (travel / observed rate, no noise: the baseline), with
the finger's damping (``motion.*``), with its damping and an inertia (``motion.*_inertia``:
each state timed afresh from its rate, no kept table), with sensor noise (``noise.*``) and
with damping and noise. The
cost per joined instant is the best of several interleaved passes, on clean samples (the
slide's march and its time table are kept and reused) and on samples with 0.002 rad of
noise (each state lies on another trajectory: marched afresh, its time table sampled
afresh).
"""

from __future__ import annotations

from dataclasses import replace
import tempfile
import time
from typing import Any

from grasp_state_monitor.core.advice.motion import Damping, Inertia
from grasp_state_monitor.core.advice.probability import SensorNoise
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.demo.closed_loop import finger_settings, finger_supervisor, JOINTS
from grasp_state_monitor.sim.scenarios import get_scenario
from grasp_state_monitor.sim.simulate import Samples, simulate
from grasp_state_monitor.supervision.outlook import Outlook
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    JointStateRecord,
    PlaneSettings,
    Supervisor,
)

PASSES = 15


def _records(s: Samples, offset: float) -> list[tuple[Any, Any, Any]]:
    out = []
    for i in range(len(s)):
        t = offset + float(s.t[i])
        out.append((ContactRecord(t, float(s.k1[i])), ContactRecord(t, float(s.k2[i])),
                    JointStateRecord(JOINTS, [float(s.theta1[i]), float(s.theta2[i]), 0.0],
                                     [float(s.omega1[i]), float(s.omega2[i]), 0.0],
                                     [0.0, 0.0, float(s.effort[i])], t)))
    return out


def _pass(sup: Supervisor, records: list[tuple[Any, Any, Any]]) -> float:
    """Feed every instant; return the wall time per instant (s)."""
    start = time.perf_counter()
    for prox, dist, joints in records:
        t = joints.stamp_s
        sup.on_contact('finger', 'proximal', prox, t)
        sup.on_contact('finger', 'distal', dist, t)
        sup.on_joint_state(joints, t)
    return (time.perf_counter() - start) / len(records)


def _steps(sup: Supervisor, samples: Samples, damping: Damping, noise: SensorNoise
           ) -> tuple[float, float]:
    """Return the best time (s) per update of the two outlook steps alone on a run's states."""
    model = sup.fingers['finger'].model
    states = []
    for i in range(len(samples)):
        k2, theta2 = float(samples.k2[i]), float(samples.theta2[i])
        if 0.0 < k2 <= model.finger.l2:
            pred = predict(model.finger, model.shape, k2, theta2, 1.0)
            states.append((float(samples.t[i]), k2, theta2, pred))
    best_time = best_loss = float('inf')
    for _ in range(PASSES):
        outlook = Outlook(damping, noise)
        outlook.loss_probability(model, states[0][3], False, states[0][1], states[0][2], 1.0)
        start = time.perf_counter()
        for t, k2, theta2, pred in states:
            outlook.time_to_event(model, t, k2, theta2, 1.0, pred, 0.02, 0.0)
        mid = time.perf_counter()
        for _t, k2, theta2, pred in states:
            outlook.loss_probability(model, pred, False, k2, theta2, 1.0)
        end = time.perf_counter()
        best_time = min(best_time, (mid - start) / len(states))
        best_loss = min(best_loss, (end - mid) / len(states))
    return best_time, best_loss


def run() -> list[dict[str, Any]]:
    """Measure the four configurations on clean and on noisy samples."""
    scenario = get_scenario('set2_closing_ejection')
    finger = Finger.from_mapping(scenario.model)
    base = finger_settings(finger, ContactShape.point())
    damping = Damping(0.04, 0.002)          # the MuJoCo finger's, in the finger's units
    noise = SensorNoise(0.002, 0.002)
    inertia = Inertia(1e-4, 5e-6)           # tau = I / c = 2.5 ms
    configs = {'defaults': base, 'damping': replace(base, damping=damping),
               'damping + inertia': replace(base, damping=damping, inertia=inertia),
               'noise': replace(base, noise=noise),
               'damping + noise': replace(base, damping=damping, noise=noise)}
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as cache:
        for label, noise_std in (('clean', 0.0), ('noisy', 0.002)):
            samples = simulate(scenario, rate=200.0, noise_std=noise_std, seed=3).samples
            best = {name: float('inf') for name in configs}
            for p in range(PASSES):
                for name, settings in configs.items():
                    sup = finger_supervisor(settings, PlaneSettings(200, 200, cache))
                    _pass(sup, _records(samples, 0.0))   # warm: plane, loss map, memos
                    records = _records(samples, 100.0 * (p + 1))
                    best[name] = min(best[name], _pass(sup, records))
            for name in configs:
                rows.append({'name': f'supervisor instant, {label}, {name}',
                             'value': best[name] * 1e6, 'unit': 'us',
                             'baseline': f'{label}, defaults',
                             'baseline_value': best['defaults'] * 1e6,
                             'ratio': best[name] / best['defaults']})
            sup = finger_supervisor(base, PlaneSettings(200, 200, cache))
            tte, loss = _steps(sup, samples, damping, noise)
            for step, value in (('time to event (motion model)', tte),
                                ('loss_probability (loss map)', loss)):
                rows.append({'name': f'{step} per update, {label}', 'value': value * 1e6,
                             'unit': 'us', 'baseline': f'{label}, supervisor instant, '
                                                       'defaults',
                             'baseline_value': best['defaults'] * 1e6,
                             'ratio': value / best['defaults']})
    return rows


if __name__ == '__main__':
    for r in run():
        print(f"{r['name']:<48} {r['value']:>8.1f} {r['unit']:<3} ratio {r['ratio']:.2f}")
