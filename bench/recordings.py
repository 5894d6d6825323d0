"""Long recordings for the benchmarks: MuJoCo runs whose states never repeat.

A recorded bag never repeats a state to the last bit: sensor noise alone prevents it. The
bags here are made as a user's bag is: many MuJoCo runs of one finger, each from its own
random distal-only start (not one run tiled), sampled at :data:`RATE_HZ`, written back to
back :data:`GAP_S` apart, with Gaussian noise of :data:`NOISE` rad on every joint angle and
:data:`NOISE` l1 on every contact location (clipped to the phalanx), as a sensor gives.

* :func:`set2_samples`: the paper's set-2 finger (``config/set2.yaml``), point contact,
  starts k2/l2 in [0.2, 0.95], theta2 in [2, 85] deg: equilibria, joint limits and closing
  ejections;
* :func:`robotiq_samples`: the Menagerie Robotiq 2F-85 (``config/robotiq_2f85.yaml``), the
  catalogue's six starts each moved a little at random (angles, contact, torque).

Not a benchmark module itself (``run_all.py`` runs ``bench_*.py``); the benchmarks load it
with :func:`load`.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path
import sys
from typing import Any

import numpy as np

RATE_HZ = 1000.0
NOISE = 1e-5
GAP_S = 0.1
#: Messages per sample of a finger's bag: /clock, /joint_states and the two contacts.
TOPICS = 4


def load() -> Any:
    """Return this module, imported from its file (for the benchmark scripts)."""
    name = 'bench_recordings'
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__))
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def _noisy(samples: Any, rng: np.random.Generator, l1: float, l2: float) -> Any:
    """Return a run's samples with :data:`NOISE` on every angle and contact location."""
    def moved(values: np.ndarray, scale: float) -> np.ndarray:
        return values + rng.normal(0.0, scale, values.shape)

    return dataclasses.replace(
        samples, theta1=moved(samples.theta1, NOISE), theta2=moved(samples.theta2, NOISE),
        k1=np.clip(moved(samples.k1, NOISE * l1), 0.0, l1),
        k2=np.clip(moved(samples.k2, NOISE * l1), 0.0, l2))


def concatenate(runs: list[Any]) -> Any:
    """Return runs back to back, :data:`GAP_S` apart, as one run's samples."""
    first = runs[0]
    offsets, t0 = [], 0.0
    for run in runs:
        offsets.append(t0)
        t0 += float(run.t[-1]) + GAP_S
    fields = {}
    for f in dataclasses.fields(first):
        value = getattr(first, f.name)
        if isinstance(value, np.ndarray):
            parts = [r.t + off for r, off in zip(runs, offsets, strict=True)] if f.name == 't' \
                else [getattr(r, f.name) for r in runs]
            fields[f.name] = np.concatenate(parts)
        else:
            fields[f.name] = value
    return type(first)(**fields)


def set2_samples(messages: int, seed: int = 0) -> Any:
    """Return set-2 runs from random starts, about ``messages`` bag messages in all."""
    from grasp_state_monitor.sim import CATALOGUE, simulate
    from grasp_state_monitor.sim.simulate import DistalStart

    base = CATALOGUE['set2_closing_ejection']
    l1, l2 = base.model['l1'], base.model['l2']
    rng = np.random.default_rng(seed)
    runs, n = [], 0
    while n * TOPICS < messages:
        start = DistalStart(k2=rng.uniform(0.2, 0.95) * l2,
                            theta2=math.radians(rng.uniform(2.0, 85.0)))
        scenario = dataclasses.replace(base, name=f'start{len(runs)}', start=start,
                                       expected=None)
        run = _noisy(simulate(scenario, rate=RATE_HZ).samples, rng, l1, l2)
        runs.append(run)
        n += len(run)
    return concatenate(runs)


def robotiq_samples(messages: int, seed: int = 0) -> Any:
    """Return 2F-85 runs from the catalogue's starts moved at random, about ``messages``."""
    from grasp_state_monitor.sim.gripper_runs import run_gripper
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE

    l1, l2 = 0.05748912941, 0.04452      # config/robotiq_2f85.yaml
    rng = np.random.default_rng(seed)
    starts = [g.start for g in GRIPPER_CATALOGUE.values()]
    runs, n = [], 0
    while n * TOPICS < messages:
        s = starts[len(runs) % len(starts)]
        start = dataclasses.replace(
            s, theta1=s.theta1 + rng.uniform(-0.005, 0.005),
            k2=s.k2 + rng.uniform(-3e-4, 3e-4), theta2=s.theta2 + rng.uniform(-0.01, 0.01),
            torque=s.torque * rng.uniform(0.9, 1.1))
        run = _noisy(run_gripper(start, rate=RATE_HZ).samples, rng, l1, l2)
        runs.append(run)
        n += len(run)
    return concatenate(runs)


def write(samples: Any, path: Path, storage: str) -> int:
    """Write the samples as a rosbag2 bag; return its number of messages."""
    from grasp_state_monitor.bags.writer import write_bag

    finger = samples.finger or 'finger'
    return sum(write_bag(samples, path, storage=storage, finger=finger).values())
