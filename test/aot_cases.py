"""The cases on which the ahead-of-time kernel is held to numba's: inputs and their answers.

:func:`inputs` makes the same random inputs in every process; :func:`answers` runs every
exported kernel function on them with the kernel the process has (the extension, or numba's
with ``GSM_KERNEL=jit``). ``python test/aot_cases.py OUT.npz`` writes the answers of a
process, so that a test compares two processes' answers bit for bit.
"""

from __future__ import annotations

import math
import sys

from core_fixtures import load_finger, offset_crank, robotiq
from grasp_state_monitor.core.march import kernel
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar
from grasp_state_monitor.core.plane.classify import line_table_events, table_events
import numpy as np

#: States per finger and shape.
STATES = 300


def fingers() -> dict[str, object]:
    """Return the fingers of the cases: Table 1's, the 2F-85 (with friction), a crank."""
    tendon = Finger.from_mapping({'l1': 1.0, 'l2': 1.0, 'friction': 0.2,
                                  'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}})
    return {'set1': load_finger('set1'), 'set2': load_finger('set2'), 'tendon': tendon,
            'soft': load_finger('soft_gripper'), 'robotiq': robotiq(),
            'robotiq_mu': robotiq(0.6), 'crank': offset_crank()}


def inputs(name: str, finger: object) -> dict[str, np.ndarray]:
    """Return a finger's random states (the same in every process: seeded by the name)."""
    model = as_planar(finger)
    rng = np.random.default_rng(sum(map(ord, name)))
    n = STATES
    return {'k1': np.where(rng.random(n) < 0.3, rng.uniform(0.0, model.l1, n), np.nan),
            'k2': rng.uniform(-0.1, 1.1, n) * model.l2, 'theta1': rng.uniform(-0.1, 1.0, n),
            'theta2': rng.uniform(-0.6, 1.6, n), 'ta': rng.uniform(0.2, 1.5, n)
            * model.actuator.torque, 'betas': np.sort(rng.uniform(0.0, 1.0, 16)),
            'bools': rng.random((3, n)) < 0.5, 'signs': rng.integers(-1, 2, (2, n))}


def _one_finger(c: np.ndarray, x: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every exported function on one finger's states."""
    n, out = STATES, {}
    for shape, size in ((kernel.SHAPE_POINT, 0.0), (kernel.SHAPE_CIRCLE, 0.01),
                        (kernel.SHAPE_LINE, 0.01)):
        ints, floats = np.empty((n, 4), np.int64), np.empty((n, 6))
        kernel.grasp_many(c, x['k1'], x['k2'], x['theta1'], x['theta2'], x['ta'], shape, size,
                          ints, floats)
        out[f'many{shape}_i'], out[f'many{shape}_f'] = ints, floats
        out[f'one{shape}'] = np.array([kernel.grasp(c, x['k1'][i], x['k2'][i], x['theta1'][i],
                                                    x['theta2'][i], x['ta'][i], shape, size)
                                       for i in range(0, n, 10)], dtype=float)
    out['march'] = np.array([kernel.march(c, x['theta1'][i], x['k2'][i], x['theta2'][i],
                                          x['ta'][i], 0.002) for i in range(0, n, 10)])
    rates = np.empty(x['betas'].size)
    kernel.slide_rates(c, 0.03, 0.0, 0.5, float(x['ta'][0]), x['betas'], 0.002, 0.001, rates)
    out['rates'] = rates
    times = np.empty(x['betas'].size)
    inv = 1.0 / np.abs(rates)
    kernel.inertial_times(x['betas'] - x['betas'][0], inv, 0.3 * inv, 0.002, 0.001, 1e-4, 3e-4,
                          0.5, times)
    out['inertial'] = times
    out['peel'] = np.array([[kernel.peel_time(c, x['theta1'][i], x['k2'][i], x['theta2'][i],
                                              0.002, 0.05, 2e-5),
                             kernel.locked_peel(c, x['theta1'][i], x['k2'][i], x['theta2'][i],
                                                0.002, 0.05, 2e-5)] for i in range(0, n, 10)])
    out['rest'] = np.array([[kernel.rest_forces(c, x['ta'][i], x['theta1'][i], x['k2'][i],
                                                x['theta2'][i], event, float(x['signs'][0, i]))
                             for event in (kernel.EVENT_STOP, kernel.EVENT_INPUT_LIMIT,
                                           kernel.EVENT_LIMIT, kernel.EVENT_FRICTION)]
                            for i in range(0, n, 10)])
    return out


def _tables(c: np.ndarray, x: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Classify states by the plane tables (the paper's fingers: ``theta1_free``).

    A few trajectories and states a compiled call (ranges that do not divide the table nor
    the states), as a large plane is computed.
    """
    k2, th2 = np.ascontiguousarray(x['k2'][:64]), np.ascontiguousarray(x['theta2'][:64])
    ta = float(x['ta'][0])
    event, direction = table_events(c, k2, th2, ta, 0.0, 40, 40, rows=7, states=10)
    out = {'table_e': event, 'table_d': direction}
    event, direction, rule = line_table_events(c, k2, th2, ta, 0.05, 40, 40, rows=7,
                                               states=10)
    out.update(line_e=event, line_d=direction, line_r=rule)
    return out


def answers() -> dict[str, np.ndarray]:
    """Return every case's answers, by ``finger/field``."""
    got: dict[str, np.ndarray] = {}
    for name, finger in fingers().items():
        model, x = as_planar(finger), inputs(name, finger)
        c = vector(model)
        parts = _one_finger(c, x)
        if model.theta1_free:     # the plane's tables: the paper's fingers
            parts.update(_tables(c, x))
        got.update({f'{name}/{k}': v for k, v in parts.items()})
    x = inputs('rules', load_finger('set2'))
    rule, decider = np.empty(STATES, np.int64), np.empty(STATES, np.int64)
    b, s = x['bools'], x['signs']
    kernel.line_rules(b[0].copy(), s[0].copy(), b[1].copy(), b[2].copy(), s[1].copy(), rule,
                      decider)
    got.update({'rules/rule': rule, 'rules/decider': decider})
    got.update(_estimator())
    return got


def _estimator() -> dict[str, np.ndarray]:
    """Run the TSF-85 estimator's kernel on random frames, fits, steps and sigma points."""
    from grasp_state_monitor.supervision import estimator_kernel as ek

    rng = np.random.default_rng(16)
    params = ek.pad_params((0.01, 0.02), 1, 1e-3, 0.2, 0.1, 65535, 0.05, 3e-4, 0.01, 0.002)
    table = ek.curve_table([sorted(rng.uniform(0.0, 2.0, 3)) for _ in range(5)])
    frames, fits, steps, sigmas = [], [], [], []
    for _ in range(200):
        words = np.frombuffer(rng.integers(0, 256, 8, dtype=np.uint8).tobytes(), dtype='<i8')
        frames.append(ek.pad_frame(words, 2, bool(rng.random() < 0.5), params, False))
        x = float(rng.uniform(0.0, 2.0))
        fits.append(ek.curve_fit(table, 1, x, 1e-3, float(rng.uniform(0.0, 1.0)), 1.0))
        steps.append(ek.contact_step(table, 1, x, 1e-3, 1.0, 1e-3, math.nan, 0.0, 0.0, 0.0,
                                     1e-6, 3.0, 0.05, 2e-3))
        fields, points, march = (rng.uniform(0.0, 1.0, len(ek.S_FIELDS)), np.zeros((2, 6)),
                                 np.zeros((5, 6)))
        counts = ek.sigma_states(*rng.uniform(0.0, 0.8, 3), *rng.uniform(0.0, 1e-2, 3), fields,
                                 points, march)
        sigmas.append(np.concatenate([np.asarray(counts, float), points.ravel(),
                                      march.ravel()]))
    return {'estimator/pad_frame': np.array(frames), 'estimator/curve_fit': np.array(fits),
            'estimator/contact_step': np.array(steps), 'estimator/sigma_states': np.array(sigmas)}


if __name__ == '__main__':
    np.savez(sys.argv[1], **answers())
