"""The estimator's compiled steps against their Python references, value for value.

:func:`~grasp_state_monitor.supervision.tactile.frame_contact` (the compiled pad) against
:func:`~grasp_state_monitor.supervision.tactile.pad_contact`, and :meth:`Curve.fit` (the
compiled fit) against :meth:`Curve.fit_reference`, on random frames and random fits of the
2F-85's contact trajectories; every signature of :data:`EXPORTS` is the one the callers use.
"""

import json
import math
import os
import subprocess
import sys

from grasp_state_monitor.bags.reader import JointSample, TactileSample
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.sim.gripper_runs import GripperStart, run_gripper
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.supervision import estimator_kernel
from grasp_state_monitor.supervision.curves import contact_curve, precontact_curve
from grasp_state_monitor.supervision.estimated_loss import EstimatedLoss, predict_points
from grasp_state_monitor.supervision.estimator import FingerEstimator
from grasp_state_monitor.supervision.observer import Estimate, JointObserver, ObserverSettings
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.records import ImuRecord, TactileRecord
from grasp_state_monitor.supervision.tactile import (
    decode_taxels,
    frame_contact,
    kernel_params,
    pad_contact,
    PadGeometry,
)
from grasp_state_monitor.validation.tsf85 import (
    catalogue,
    estimated_samples,
    near_closure_catalogue,
)
import numpy as np
import pytest
from test_observer import track

PAD = PadGeometry()


def same(a, b) -> bool:
    """Whether two tuples hold the same values (NaN equal to NaN; nested tuples too)."""
    if isinstance(a, tuple):
        return len(a) == len(b) and all(same(u, v) for u, v in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


def random_frame(rng: np.random.Generator, kind: int) -> np.ndarray:
    """Return a frame (7 x 4 counts): noise, a Gaussian blob, two blobs, or a saturated taxel."""
    if kind == 0:
        return rng.integers(0, 120, (7, 4)).astype(np.uint16)
    rows = np.array(PAD.rows)
    x, spread = rng.uniform(-0.005, 0.05), rng.uniform(5e-4, 4e-3)
    blob = rng.uniform(0.0, 3000.0) * np.exp(-0.5 * ((rows - x) / spread) ** 2)
    frame = blob[:, None] * rng.uniform(0.5, 1.5, 4) + rng.normal(0.0, 6.0, (7, 4))
    if kind == 2:
        frame[int(rng.integers(0, 7))] += rng.uniform(100.0, 900.0)
    if kind == 3:
        frame[int(rng.integers(0, 7)), int(rng.integers(0, 4))] = 65535
    return np.clip(frame, 0, 65535).astype(np.uint16)


def test_the_compiled_pad_gives_the_reference_contact_of_random_frames() -> None:
    rng = np.random.default_rng(16)
    params = kernel_params(PAD)
    kinds = {'contact': 0, 'none': 0, 'saturated': 0, 'two_contacts': 0, 'beyond_end_rows': 0}
    for n in range(4000):
        frame = random_frame(rng, n % 4)
        little, big = frame.astype('<u2').tobytes(), frame.astype('>u2').tobytes()
        for was in (False, True):
            want = pad_contact(decode_taxels(little), PAD, was)
            assert same(frame_contact(little, False, PAD, params, was), want), (frame, was)
            assert same(frame_contact(big, True, PAD, params, was), want)
            assert same(frame_contact(bytearray(little), False, PAD, params, was), want)
            found = 'contact' if not isinstance(want[0], str) and want.present else 'none'
            key = want[0] if isinstance(want[0], str) else found
            kinds[key] += 1
            # Beyond an end row's centre: a peak there with its neighbour, or alone.
            kinds['beyond_end_rows'] += found == 'contact' and not (
                PAD.rows[0] <= want.x <= PAD.rows[-1])
    assert min(kinds.values()) > 100, kinds      # every branch met, many times


@pytest.mark.parametrize('spread', [2e-3, 1e-5])
def test_the_compiled_pad_reads_another_geometry(spread) -> None:
    pad = PadGeometry(rows=(0.01, 0.02, 0.03), columns=2, force_scale=2e-3,
                      threshold_on=0.05, threshold_off=0.01, saturation=4000, spread=spread)
    params = kernel_params(pad)
    rng = np.random.default_rng(3)
    for _ in range(500):
        counts = rng.integers(0, 4100, 6).astype('<u2')
        data = counts.tobytes()
        for was in (False, True):
            assert same(frame_contact(data, False, pad, params, was),
                        pad_contact(decode_taxels(data), pad, was))


@pytest.fixture(scope='module')
def f2f85() -> PlanarFinger:
    return config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0].planar


def test_the_compiled_fit_gives_the_reference_fit_on_contact_trajectories(f2f85) -> None:
    rng = np.random.default_rng(7)
    rigid = precontact_curve(f2f85, 'coupler_stop')
    lo, hi = rigid.bounds
    checked = 0
    for _ in range(40):
        theta_a = rng.uniform(lo, hi)
        t1, t2, _ = rigid.read(theta_a)
        radius = float(rng.choice([0.0, 0.01]))
        try:
            curves = [contact_curve(f2f85, radius, t1, rng.uniform(0.01, 0.04), t2, n)
                      for n in (601, 151)]
        except ValueError:
            continue
        for curve in curves:
            clone = _clone(curve)
            a_lo, a_hi = curve.bounds
            for _ in range(40):
                args = (rng.uniform(a_lo - 0.02, a_hi + 0.02), rng.uniform(5e-4, 5e-3),
                        rng.uniform(-0.01, 0.05) if rng.random() < 0.8 else math.nan,
                        rng.uniform(1e-4, 2e-3))
                assert same(curve.fit(*args), clone.fit_reference(*args)), args
                assert curve.index == clone.index
                checked += 1
    assert checked > 2000


def test_the_compiled_fit_of_short_curves_and_the_pre_contact_curve(f2f85) -> None:
    rng = np.random.default_rng(11)
    rigid = precontact_curve(f2f85, 'coupler_stop')
    for curve in (rigid, precontact_curve(f2f85, 'coupler_stop', samples=2)):
        clone = _clone(curve)
        a_lo, a_hi = curve.bounds
        for _ in range(300):
            args = (rng.uniform(a_lo, a_hi), 2e-3, math.nan, 1.0)
            assert same(curve.fit(*args), clone.fit_reference(*args))


def _clone(curve):
    """Return a copy of a curve that walks on its own (the same tables, its own place)."""
    twin = object.__new__(type(curve))
    twin.__dict__.update(curve.__dict__)
    return twin


def _feed(estimator, samples):
    """Feed bag samples of one finger to an estimator; return what each one gave."""
    out = []
    for s in samples:
        if isinstance(s, JointSample):
            out.append(estimator.on_input(s.stamp, s.positions[0],
                                          estimator.torque(s.efforts[0], 1.0)))
        elif isinstance(s, TactileSample):
            out.append(estimator.on_frame(s.stamp, TactileRecord(
                s.stamp, s.height, s.width, s.encoding, s.is_bigendian, s.step, s.data)))
        else:
            out.append(estimator.on_imu(ImuRecord(s.stamp, s.angular_velocity,
                                                  s.linear_acceleration)))
    return out


@pytest.mark.parametrize('start, imu', [
    (SensedStart(0.02, 0.3, force=150, speed=100, radius=0.01, shape='cylinder'), True),
    (SensedStart(0.02, 0.3, force=150, speed=100, radius=0.01, shape='cylinder'), False),
    (SensedStart(0.02, 0.45, force=200, fast=True), True),
    (catalogue(80)[39], True),                # friction, fast: moving, a long rest
    (near_closure_catalogue(8)[4], True),     # fast near full closure: a loss (mode lost)
])
def test_the_compiled_estimator_gives_the_reference_estimates_of_a_sensed_grasp(
        start, imu) -> None:
    """Every estimate and contact of a MuJoCo grasp, compiled and in Python, value for value."""
    cfg = config_from_files(['config/robotiq_2f85_tsf85.yaml'],
                            {'right.contact.shape': 'circle', 'right.contact.radius': 0.01}
                            ).monitor.fingers[0]
    samples = list(estimated_samples(run_sensed_grasp(start), imu=imu))
    compiled = FingerEstimator(cfg.planar, cfg.tactile)
    reference = FingerEstimator(cfg.planar, cfg.tactile, compiled=False)
    got, want = _feed(compiled, samples), _feed(reference, samples)
    assert len(got) == len(samples)
    for a, b in zip(got, want, strict=True):
        assert same(a, b), (a, b)
    modes = {e.mode for e in got if hasattr(e, 'mode')}
    assert {'rigid', 'contact'} <= modes or {'rigid', 'moving'} <= modes, modes


def _track_both(finger, settings, start, t, ta, k2, torque):
    """Feed a compiled and a reference observer the same slide; return both estimates."""
    out = []
    for compiled in (True, False):
        obs = JointObserver(finger, settings, compiled)
        obs.on_input(float(t[0]), float(ta[0]), torque)
        obs.anchor_at(*start, 3e-4)
        out.append(track(obs, t, ta, k2, torque, np.random.default_rng(1)))
    return out


@pytest.mark.parametrize('start', [
    GripperStart(0.3, 0.03, -0.1, 2.0),
    GripperStart(0.25, 0.025, 0.1, 0.8, radius=0.01, shape='cylinder'),
    GripperStart(0.45, 0.015, 0.3, 1.5),
])
def test_the_compiled_observer_follows_torque_driven_slides_as_the_reference(
        f2f85, start) -> None:
    s = run_gripper(start, seconds=1.5).samples
    step = 0.8 / 255
    ta = f2f85.input_map.angle(np.round(s.actuator_position / step) * step)
    got, want = _track_both(f2f85, ObserverSettings(radius=start.radius),
                            (start.theta1, start.theta2, start.k2), s.t, ta, s.k2,
                            start.torque)
    for a, b in zip(got, want, strict=True):
        assert same(a, b), (a, b)


def test_the_marched_loss_probability_is_the_reference_one(f2f85) -> None:
    """Random states and deviations (some NaN, some off the pad or the joint ranges)."""
    rng = np.random.default_rng(5)
    shape = ContactShape.circle(0.01)
    compiled, reference = EstimatedLoss(), EstimatedLoss()
    centres = (Outcome.STABLE_EQUILIBRIUM, Outcome.EJECTION_CLOSING)
    seen = set()
    for n in range(300):
        state = (rng.uniform(f2f85.theta1_min - 0.02, f2f85.theta1_max),
                 rng.uniform(f2f85.theta2_min, f2f85.theta2_max + 0.02),
                 rng.uniform(0.002, f2f85.l2))
        sigma = [float(v) for v in rng.uniform(0.0, [0.03, 0.05, 0.004])]
        if n % 5 == 0:
            sigma[n % 3] = math.nan
        est = Estimate(*state, *sigma, 0.0, 'contact', '')
        k1 = None if n % 4 else 0.02
        torque, centre = float(rng.uniform(0.2, 2.5)), centres[n % 2]
        for memo in (False, True):      # a miss, then (often) the memo's answer
            if not memo:
                compiled, reference = EstimatedLoss(), EstimatedLoss()
            got = compiled.probability_marched(est, state, torque, centre, f2f85, shape, k1)
            want = reference.probability(est, state, torque, centre, predict_points, f2f85,
                                         shape, k1, torque)
            assert got == want, (state, sigma, k1, centre)
            seen.add(round(got, 3))
    assert len(seen) > 5, seen                  # losses of many values, not all 0 or 1


#: numba's dispatchers, given the warm-up's calls (each export with its callers' types),
#: compile exactly the signature that EXPORTS declares for the ahead-of-time extension.
SIGNATURES = r"""
import json
from grasp_state_monitor.core.march import aot
from grasp_state_monitor.supervision import estimator_kernel as ek
from numba import types
from numba.core import sigutils
ek.warm_up()
bad = []
for name, (result, kinds) in ek.EXPORTS.items():
    func = getattr(ek, name)
    args, ret = sigutils.normalize_signature(aot.numba_signature(result, kinds))
    readable = [a.copy(readonly=False) if isinstance(a, types.Array) else a for a in args]
    got = [tuple(s) for s in func.signatures]
    if got not in ([tuple(args)], [tuple(readable)]) or (
            func.nopython_signatures[0].return_type != ret):
        bad.append([name, str(got), str(args)])
print(json.dumps(bad))
"""


def test_every_export_has_the_one_signature_its_callers_use() -> None:
    """The file's calls went through the extension, which refuses a wrong array or integer.

    And numba's dispatcher, called as the warm-up calls each export, compiles the one
    signature declared (its arrays' writability apart: the extension declares the arrays
    it only reads read-only).
    """
    estimator_kernel.warm_up()
    assert estimator_kernel.njit.__self__.ahead_of_time
    out = subprocess.run([sys.executable, '-c', SIGNATURES], capture_output=True, text=True,
                         env={**os.environ, 'GSM_KERNEL': 'jit'}, timeout=600)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.splitlines()[-1]) == []
