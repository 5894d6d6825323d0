"""Calibration of loss_probability against MuJoCo runs with noisy sensors.

Distal-only starts of Table 1 set 2 (a MuJoCo "point": a rod of radius 0.01 l1, described
to the monitor as that circle; no spring) are drawn uniformly in a box
across its closing-ejection frontier (k2/l2 in [0.80, 0.99], theta2 in [0.05, 0.60] rad).
Each is simulated in MuJoCo with seeded Gaussian noise on the contact locations and the
joint angles; the first sample in contact is fed to a supervisor configured with the same
noise (``noise.contact``, ``noise.joint``), whose report gives ``loss_probability``; MuJoCo
says whether the object was lost. The script prints the reliability table (bins of the
predicted probability against the observed loss frequency), the Brier score, and the same
for the probability computed by sampling (exact predictions of draws about the measured
state) with their agreement.

    .venv/bin/python scripts/loss_calibration.py [--starts 400] [--draws 400]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import itertools
import math
import sys
import tempfile

from grasp_state_monitor.core.advice.probability import sampled_loss_probability, SensorNoise
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.demo.closed_loop import finger_settings, finger_supervisor, JOINTS
from grasp_state_monitor.sim.scenarios import finger_model
from grasp_state_monitor.sim.simulate import DistalStart, Scenario, simulate
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    JointStateRecord,
    PlaneSettings,
    Supervisor,
)
import numpy as np

MODEL = finger_model('set2')
FINGER = Finger.from_mapping(MODEL)
#: The box of starts: k2/l2 and theta2 (rad).
BOX = ((0.80, 0.99), (0.05, 0.60))
#: Noise of the runs and of the supervisor: contact location (finger units), angles (rad).
NOISE = SensorNoise(contact=0.01 * FINGER.l2, joint=0.01)
#: The object as the monitor describes it: MuJoCo's "point" is a rod of radius 0.01 l1.
SHAPE = ContactShape.circle(0.01 * FINGER.l1)
#: Bins of the predicted probability.
BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0 + 1e-9)
LOST = ('EJECTION_CLOSING', 'EJECTION_OPENING', 'DISTAL_CONTACT_LOST')


@dataclass
class Run:
    """One start: the measured state, both probabilities and MuJoCo's verdict."""

    k2: float
    theta2: float
    predicted: float         # loss_probability of the supervisor (loss map)
    sampled: float           # by exact prediction of draws
    lost: bool               # MuJoCo lost the object


def starts(count: int, seed: int) -> list[tuple[float, float]]:
    """Return ``count`` start states: k2/l2 and theta2 (rad), uniform in :data:`BOX`."""
    rng = np.random.default_rng(seed)
    (k_lo, k_hi), (t_lo, t_hi) = BOX
    return list(zip(rng.uniform(k_lo, k_hi, count).tolist(),
                    rng.uniform(t_lo, t_hi, count).tolist(), strict=True))


def supervisor(cache_dir: str) -> Supervisor:
    """Return a supervisor of the finger with the runs' noise."""
    settings = replace(finger_settings(FINGER, SHAPE), noise=NOISE)
    return finger_supervisor(settings, PlaneSettings(200, 200, cache_dir))


def run(sup: Supervisor, index: int, start: tuple[float, float], draws: int,
        seed: int) -> Run:
    """Simulate one start with noise; feed its first sample in contact at stamp 10 index."""
    scenario = Scenario(name='calibration', model=MODEL, contact={'shape': 'point'},
                        start=DistalStart(k2=start[0] * FINGER.l2, theta2=start[1]))
    result = simulate(scenario, noise_std=NOISE.joint, contact_noise_std=NOISE.contact,
                      seed=seed + index)
    s = result.samples
    i = next(j for j in range(len(s)) if not math.isnan(s.k2[j]))
    t = 10.0 * index
    k2 = min(max(float(s.k2[i]), 1e-6 * FINGER.l2), FINGER.l2)
    sup.on_contact('finger', 'proximal', ContactRecord(t, float(s.k1[i])), t)
    sup.on_contact('finger', 'distal', ContactRecord(t, k2), t)
    update = sup.on_joint_state(JointStateRecord(
        JOINTS, [float(s.theta1[i]), float(s.theta2[i]), 0.0], [],
        [0.0, 0.0, FINGER.actuator.torque], t), t)
    report = update.reports['finger']
    sampled = sampled_loss_probability(FINGER, SHAPE, k2, float(s.theta2[i]),
                                       NOISE, draws, seed=index)
    return Run(k2, float(s.theta2[i]), report.loss_probability, sampled,
               result.truth.outcome in LOST)


def reliability(runs: list[Run], attr: str) -> list[tuple[float, float, int, float, float]]:
    """Return per bin: (low, high, count, mean predicted, observed loss frequency)."""
    rows = []
    for lo, hi in itertools.pairwise(BINS):
        inside = [r for r in runs if lo <= getattr(r, attr) < hi]
        if inside:
            rows.append((lo, min(hi, 1.0), len(inside),
                         sum(getattr(r, attr) for r in inside) / len(inside),
                         sum(r.lost for r in inside) / len(inside)))
    return rows


def brier(runs: list[Run], attr: str) -> float:
    """Return the Brier score of a probability against MuJoCo's losses."""
    return sum((getattr(r, attr) - r.lost) ** 2 for r in runs) / len(runs)


def thresholded_brier(runs: list[Run]) -> float:
    """Return the Brier score of the loss map thresholded at 1/2 (a bare outcome)."""
    return sum((float(r.predicted >= 0.5) - r.lost) ** 2 for r in runs) / len(runs)


def report(runs: list[Run]) -> str:
    """Return the tables in words."""
    out = []
    for attr, title in (('predicted', 'loss map (loss_probability)'),
                        ('sampled', 'sampling (exact predictions of draws)')):
        out.append(f'{title}: Brier score {brier(runs, attr):.4f} over {len(runs)} runs')
        out.append(f'{"bin":>12s} {"runs":>5s} {"predicted":>10s} {"observed":>9s} '
                   f'{"+-1 sd":>7s} {"gap":>7s}')
        for lo, hi, n, p, f in reliability(runs, attr):
            sd = math.sqrt(max(f * (1 - f), 1e-12) / n)
            out.append(f'[{lo:.1f}, {hi:.1f}) {n:5d} {p:10.3f} {f:9.3f} {sd:7.3f} '
                       f'{f - p:+7.3f}')
        out.append('')
    gaps = [abs(r.predicted - r.sampled) for r in runs]
    out.append(f'loss map vs sampling: mean |difference| {np.mean(gaps):.4f}, '
               f'max {max(gaps):.4f}, 95th percentile {np.percentile(gaps, 95):.4f}')
    out.append(f'thresholded at 0.5 (an outcome without a probability): Brier score '
               f'{thresholded_brier(runs):.4f}')
    return '\n'.join(out)


def calibrate(count: int, draws: int, seed: int = 7) -> list[Run]:
    """Run ``count`` starts; return their runs."""
    with tempfile.TemporaryDirectory() as cache:
        sup = supervisor(cache)
        return [run(sup, i, s, draws, seed) for i, s in enumerate(starts(count, seed))]


def main(argv: list[str] | None = None) -> int:
    """Print the reliability tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--starts', type=int, default=400, help='MuJoCo runs')
    parser.add_argument('--draws', type=int, default=400, help='draws of the sampling')
    parser.add_argument('--seed', type=int, default=7, help='seed of the starts and noise')
    args = parser.parse_args(argv)
    print(f'noise: contact {NOISE.contact:.5g} (= {NOISE.contact / FINGER.l2:.3g} l2), '
          f'joints {NOISE.joint:g} rad')
    print(report(calibrate(args.starts, args.draws, args.seed)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
