"""Cost of one supervisor instant: the planar 2F-85 against the paper's finger, same run.

Each finger's stream of ``bench/bench_node.py`` (Table 1 set 2: a two-contact hold, then a
distal-only slide to the equilibrium locus; the Robotiq 2F-85, ``config/robotiq_2f85.yaml``:
a distal-only rest and a slide to the locus, see :class:`bench_node.PlanarStream`) is fed to
a supervisor at 200 Hz, instant by instant (two contacts, then the joint state, as the node
feeds it), for one 2 s cycle. The cost per instant is the best of several interleaved
passes, over the whole cycle and over the slide alone (HOLD_S..HOLD_S + SLIDE_S, every
instant a distal-only state whose prediction marches). The 2F-85 runs frictionless (every
slide state marches to the locus) and with its pads' friction (0.6: the state is held).
The baseline is set 2 in the same run. Every angle and contact location carries sensor
noise (:data:`NOISE` rad, :data:`NOISE` l1, seeded): no two instants are the same state
and none lies on another's contact trajectory, as in a recorded grasp (a noise-free slide
along one trajectory would let the prediction reuse its march).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
import sys
import tempfile
import time
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_node import (  # noqa: E402, RUF100 (bench/ on the path first)
    CONFIG,
    CYCLE_S,
    GraspStream,
    HOLD_S,
    PlanarStream,
    SLIDE_S,
)
from grasp_state_monitor.supervision import parameters  # noqa: E402, RUF100
from grasp_state_monitor.supervision.supervisor import (  # noqa: E402, RUF100
    ContactRecord,
    JointStateRecord,
    Supervisor,
)

ROOT = Path(__file__).resolve().parents[1]
CONFIG_2F85 = ROOT / 'config' / 'robotiq_2f85.yaml'
RATE_HZ = 200.0
PASSES = 5
PLANE = {'plane.k2_steps': 40, 'plane.theta2_steps': 40, 'plane.theta1_step': 0.3}
NOISE = 1e-5
SEED = 5


def _case(path: Path, cache: str, overrides: dict[str, Any]) -> tuple[Any, list[tuple]]:
    """Return (monitor config, messages of one cycle) of a parameter file."""
    config = parameters.config_from_files([path], {**PLANE, 'plane.cache_dir': cache,
                                                   **overrides})
    s = config.monitor.fingers[0]
    planar = s.planar
    if planar is None:
        stream: GraspStream | PlanarStream = GraspStream(s.finger, s.shape)
    else:
        stream = PlanarStream(planar, s.shape.radius if s.shape.kind == 'circle' else 0.0)
    import numpy as np

    messages = []
    rng = np.random.default_rng(SEED)
    finger = s.finger
    for i in range(round(CYCLE_S * RATE_HZ)):
        t = 1.0 + i / RATE_HZ
        x = _noisy(stream.sample(t - 1.0), rng, finger.l1, finger.l2)
        if isinstance(stream, PlanarStream):
            names = [s.actuator_joint, s.proximal_joint, s.distal_joint]
            joints = JointStateRecord(names, [stream.input_angle(x.theta1, x.theta2),
                                              stream.proximal_joint(x.theta1), x.theta2],
                                      [0.0, x.theta1_rate, 0.0],
                                      [planar.actuator.torque, math.nan, math.nan], t)
        else:
            joints = JointStateRecord([s.proximal_joint, s.distal_joint],
                                      [x.theta1, x.theta2], [x.theta1_rate, 0.0], (), t)
        messages.append((t, s.name, ContactRecord(t, x.x1, s.frame('proximal')),
                         ContactRecord(t, x.x2, s.frame('distal')), joints))
    return config.monitor, messages


def _noisy(x: Any, rng: Any, l1: float, l2: float) -> Any:
    """Return a sample of the stream with :data:`NOISE` on its angles and contacts."""
    def moved(value: float, scale: float) -> float:
        return value + float(rng.normal(0.0, scale))

    return dataclasses.replace(x, theta1=moved(x.theta1, NOISE), theta2=moved(x.theta2, NOISE),
                               x1=moved(x.x1, NOISE * l1),
                               x2=min(max(moved(x.x2, NOISE * l1), 0.0), l2))


def _pass(monitor: Any, messages: list[tuple]) -> list[float]:
    """Feed one cycle to a fresh supervisor; return the cost of each instant (s)."""
    sup = Supervisor(monitor)
    out = []
    for t, name, prox, dist, joints in messages:
        t0 = time.perf_counter()
        sup.on_contact(name, 'proximal', prox, t)
        sup.on_contact(name, 'distal', dist, t)
        sup.on_joint_state(joints, t)
        out.append(time.perf_counter() - t0)
    return out


def run() -> list[dict[str, Any]]:
    """Return the benchmark rows (module docstring)."""
    with tempfile.TemporaryDirectory(prefix='bench_update_') as cache:
        cases = {
            'set2': _case(CONFIG, cache, {}),
            'robotiq_2f85, frictionless': _case(CONFIG_2F85, cache,
                                                {'right.model.friction': 0.0}),
            'robotiq_2f85, mu 0.6': _case(CONFIG_2F85, cache, {}),
        }
        best: dict[str, list[float]] = {}
        for _ in range(PASSES):
            for name, (monitor, messages) in cases.items():
                costs = _pass(monitor, messages)
                old = best.get(name)
                best[name] = costs if old is None else [min(a, b) for a, b in
                                                        zip(old, costs, strict=True)]
    lo, hi = round(HOLD_S * RATE_HZ), round((HOLD_S + SLIDE_S) * RATE_HZ)
    base = {'cycle': sum(best['set2']) / len(best['set2']),
            'slide': sum(best['set2'][lo:hi]) / (hi - lo)}
    rows = []
    for name, costs in best.items():
        for part, values in (('cycle', costs), ('slide', costs[lo:hi])):
            value = sum(values) / len(values)
            rows.append({'name': f'supervisor_instant[{name}, {part}]', 'value': value * 1e6,
                         'unit': 'us', 'baseline': base[part] * 1e6,
                         'ratio': value / base[part]})
    return rows


def main() -> int:
    """Print the rows."""
    for r in run():
        print(f"{r['name']:<48} {r['value']:8.1f} {r['unit']}  set2 {r['baseline']:8.1f} us  "
              f"ratio {r['ratio']:.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
