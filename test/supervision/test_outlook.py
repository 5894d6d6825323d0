"""The supervisor's time to event from the motion model and its loss probability.

The last two tests run the fast subsets of ``scripts/time_to_event_table.py`` and
``scripts/loss_calibration.py`` (MuJoCo runs replayed through the supervisor).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
import sys
from types import ModuleType

from grasp_state_monitor.core.advice.motion import Damping, Inertia
from grasp_state_monitor.core.advice.probability import (
    LossMap,
    sampled_loss_probability,
    SensorNoise,
)
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.statics import equilibrium_locus
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.fields import timeline_row, timeline_value
from grasp_state_monitor.supervision.outlook import Outlook, TIME_GAIN
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    JointStateRecord,
    Level,
    report_key_values,
    Supervisor,
)
import pytest
from supervision_fixtures import J1, J2

ROOT = Path(__file__).resolve().parents[2]


def script(name: str) -> ModuleType:
    """Import ``scripts/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / 'scripts' / f'{name}.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def supervisor(cache_dir: str, **extra: object) -> Supervisor:
    values = parameters.read_parameters_file(ROOT / 'config' / 'set2.yaml')
    values.update({'plane.k2_steps': 200, 'plane.theta2_steps': 200,
                   'plane.cache_dir': cache_dir, 'finger.frames.proximal': '',
                   'finger.frames.distal': ''})
    values.update(extra)
    return Supervisor(parameters.config_from_overrides(values).monitor)


def feed(sup: Supervisor, t: float, theta2: float, k2: float, rate: float | None = None):
    sup.on_contact('finger', 'proximal', ContactRecord(t, math.nan), t)
    sup.on_contact('finger', 'distal', ContactRecord(t, k2), t)
    velocities = [] if rate is None else [rate, 0.0]
    return sup.on_joint_state(JointStateRecord([J1, J2], [0.0, theta2], velocities, [], t),
                              t).reports['finger']


def test_parameters_reach_the_settings_and_are_checked(cache_dir: str) -> None:
    sup = supervisor(cache_dir, **{'finger.motion.joint_damping': 0.04,
                                   'finger.motion.actuator_damping': 0.002,
                                   'finger.motion.contact_separation': 2e-5,
                                   'finger.motion.joint_inertia': 1e-3,
                                   'finger.motion.actuator_inertia': 5e-3,
                                   'finger.noise.contact': 0.005, 'finger.noise.joint': 0.01,
                                   'loss_warn_probability': 0.3})
    settings = sup.fingers['finger'].settings
    assert settings.damping == Damping(0.04, 0.002)
    assert settings.contact_separation == 2e-5
    assert settings.inertia == Inertia(1e-3, 5e-3)
    assert settings.noise == SensorNoise(0.005, 0.01)
    assert sup.fingers['finger'].monitor.loss_warn_probability == 0.3
    for name, value in (('finger.motion.joint_damping', -1.0), ('finger.noise.joint', -0.1),
                        ('finger.motion.contact_separation', -1e-6),
                        ('finger.motion.joint_inertia', -1e-6),
                        ('finger.motion.actuator_inertia', -1e-6),
                        ('loss_warn_probability', 1.5), ('loss_warn_probability', 0.0)):
        with pytest.raises(parameters.ParameterError, match=name.replace('.', r'\.')):
            supervisor(cache_dir, **{name: value})


def test_motion_model_times_the_slide_from_its_first_sample(cache_dir: str) -> None:
    """From the very first sample (no motion observed yet), the time of the slide."""
    plain = supervisor(cache_dir)
    timed = supervisor(cache_dir, **{'finger.motion.joint_damping': 0.04,
                                     'finger.motion.actuator_damping': 0.002})
    l2 = plain.fingers['finger'].model.finger.l2
    first = feed(plain, 1.0, 0.349, 0.9 * l2)
    assert first.outcome == 'EJECTION_CLOSING' and math.isnan(first.time_to_event)
    report = feed(timed, 1.0, 0.349, 0.9 * l2)
    # MuJoCo loses the object 0.258 s after this start (scripts/time_to_event_table.py).
    assert report.time_to_event == pytest.approx(0.258, rel=0.08)
    assert dict(report_key_values(report))['time_to_event (s)'] == f'{report.time_to_event:.4g}'
    assert 'in 0.2' in report.message
    # Without damping a measured rate is no time either until the slide has been seen.
    assert math.isnan(feed(plain, 1.005, 0.349, 0.9 * l2, rate=-0.5).time_to_event)


def test_time_filter_predicts_the_elapsed_time(cache_dir: str) -> None:
    model = supervisor(cache_dir).fingers['finger'].model
    finger = model.finger
    k2, theta2 = 0.9 * finger.l2, 0.349
    pred = predict(finger, model.shape, k2, theta2)
    outlook = Outlook(Damping(0.04, 0.002), SensorNoise())
    raw = outlook.time_to_event(model, 1.0, k2, theta2, 1.0, pred, 0.02, math.inf)
    # The same state 10 ms later: the prior is raw - 0.01, moved 30 % back towards raw.
    later = outlook.time_to_event(model, 1.01, k2, theta2, 1.0, pred, 0.02, math.inf)
    assert later == pytest.approx(raw - (1 - TIME_GAIN) * 0.01, rel=1e-12)
    assert outlook.time_to_event(model, 1.01, k2, theta2, 1.0, pred, 0.02, 0.0) == later
    # Over a gap longer than the filter's span the model's time is taken as it is.
    assert outlook.time_to_event(model, 2.0, k2, theta2, 1.0, pred, 0.02, 0.0) == raw
    # Without damping: not known at a slide's first state.
    assert math.isnan(Outlook(Damping(), SensorNoise()).time_to_event(
        model, 1.0, k2, theta2, 1.0, pred, 0.02, 0.7))


def test_loss_probability_and_the_level_it_raises(cache_dir: str) -> None:
    exact = supervisor(cache_dir, frontier_margin=0)
    noisy = supervisor(cache_dir, frontier_margin=0, loss_warn_probability=0.1,
                       **{'finger.noise.contact': 0.02 * 2 / 3, 'finger.noise.joint': 0.02})
    model = noisy.fingers['finger'].model
    finger = model.finger
    theta2 = 0.72                     # at rest on the locus at 0.998 l2, next to ejections
    k2 = float(equilibrium_locus(finger, theta2))
    calm = feed(exact, 1.0, theta2, k2)
    assert calm.outcome == 'STABLE_EQUILIBRIUM' and calm.level == Level.OK
    assert calm.loss_probability == 0.0
    report = feed(noisy, 1.0, theta2, k2)
    expected = LossMap(model.plane, SensorNoise(0.02 * 2 / 3, 0.02)).probability(k2, theta2)
    assert report.loss_probability == pytest.approx(expected, abs=1e-12)
    # The map blurs a 200 x 200 raster; the exact predictions of 20 000 true states drawn
    # about the measurement give 0.115 (0.122 measured from the map).
    reference = sampled_loss_probability(finger, model.shape, k2, theta2,
                                         SensorNoise(0.02 * 2 / 3, 0.02), 20000, seed=1)
    assert report.loss_probability == pytest.approx(reference, abs=0.01)
    assert report.level == Level.WARN
    assert report.message.endswith(
        f'; loss probability {report.loss_probability:.2f} under the sensor noise')
    assert dict(report_key_values(report))['loss_probability'] == \
        f'{report.loss_probability:.4g}'
    assert timeline_value(timeline_row(report), 'loss_probability') == report.loss_probability
    lenient = supervisor(cache_dir, frontier_margin=0, loss_warn_probability=0.95,
                         **{'finger.noise.contact': 0.02 * 2 / 3, 'finger.noise.joint': 0.02})
    assert feed(lenient, 1.0, theta2, k2).level == Level.OK
    # An ejection is 1 without noise; no distal contact: NaN.
    assert feed(exact, 2.0, 0.05, 0.97 * finger.l2).loss_probability == 1.0
    assert math.isnan(feed(exact, 3.0, 0.3, math.nan).loss_probability)


def test_time_to_event_against_mujoco_subset(cache_dir: str) -> None:
    """Three catalogue slides: within 25 % of MuJoCo's remaining time, first and mid.

    Without damping the time is unknown at the first warning, and the slide observed
    since then times it at mid-slide within 25 %.
    """
    table = script('time_to_event_table')
    for name in ('set2_closing_ejection', 'soft_gripper_opening_ejection',
                 'set1_joint_limit'):
        row = table.evaluate(name, True, cache_dir)
        assert abs(row.first) < 0.1 and abs(row.mid) < 0.1 and row.worst < 0.25, row
        plain = table.evaluate(name, False, cache_dir)
        assert math.isnan(plain.first) and abs(plain.mid) < 0.25, plain


def test_loss_calibration_subset() -> None:
    """60 MuJoCo runs: the loss map beats the exact outcome and agrees with sampling."""
    calibration = script('loss_calibration')
    runs = calibration.calibrate(60, 200)
    assert len(runs) == 60
    brier = calibration.brier(runs, 'predicted')
    exact = calibration.thresholded_brier(runs)
    assert brier < 0.06 and brier <= exact
    gaps = [abs(r.predicted - r.sampled) for r in runs]
    assert sum(gaps) / len(gaps) < 0.02 and max(gaps) < 0.15
    for lo, hi, count, predicted, observed in calibration.reliability(runs, 'predicted'):
        if count >= 20:
            assert abs(observed - predicted) < 0.1, (lo, hi, count, predicted, observed)


def test_noise_and_damping_change_at_runtime_without_a_new_plane(cache_dir: str) -> None:
    values = parameters.read_parameters_file(ROOT / 'config' / 'set2.yaml')
    values.update({'plane.k2_steps': 200, 'plane.theta2_steps': 200,
                   'plane.cache_dir': cache_dir, 'frontier_margin': 0})
    sup = Supervisor(parameters.config_from_overrides(values).monitor)
    l2 = sup.fingers['finger'].model.finger.l2
    assert feed(sup, 1.0, 0.05, 0.85 * l2).loss_probability in (0.0, 1.0)
    values.update({'finger.noise.contact': 0.01 * l2, 'finger.noise.joint': 0.01,
                   'finger.motion.joint_damping': 0.04})
    assert sup.apply_config(parameters.config_from_overrides(values).monitor) == []
    report = feed(sup, 2.0, 0.05, 0.85 * l2)
    assert 0.0 < report.loss_probability < 1.0
    assert math.isfinite(report.time_to_event) and report.time_to_event > 0.0
