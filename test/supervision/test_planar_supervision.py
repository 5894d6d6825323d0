"""Supervision of a planar finger (the 2F-85): joint map, forces, prediction, advice, slices."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from grasp_state_monitor.core.advice.advisor import Margin, recommend
from grasp_state_monitor.core.march.prediction import forces_and_prediction, predict_planar
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.slices import (
    cached_slice_plane,
    reference_theta1,
    theta1_slices,
)
from grasp_state_monitor.supervision.model import build_model
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.path import predicted_path
from grasp_state_monitor.supervision.settings import PlaneSettings
from grasp_state_monitor.supervision.supervisor import (
    ContactRecord,
    JointStateRecord,
    Supervisor,
)
import numpy as np
import pytest

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85.yaml'
NAMES = ['right_driver_joint', 'right_spring_link_joint', 'right_follower_joint']
#: Small planes of two slices (the outcomes are the exact predictions, not the plane's).
COARSE = {'plane.k2_steps': 20, 'plane.theta2_steps': 20, 'plane.theta1_step': 1.2}
# A distal-only start in encompassing mode that slides to the equilibrium locus, frictionless.
START = (0.097, 0.0200, 0.525, 0.5)


@pytest.fixture(scope='module')
def frictionless(tmp_path_factory: pytest.TempPathFactory) -> Supervisor:
    cache = str(tmp_path_factory.mktemp('cache'))
    config = config_from_files([CONFIG], {**COARSE, 'right.model.friction': 0.0,
                                          'plane.cache_dir': cache})
    return Supervisor(config.monitor)


def feed(sup: Supervisor, t: float, q: tuple[float, float], effort: float, x1: float,
         x2: float, rate: float | None = None):
    sup.on_contact('right', 'proximal', ContactRecord(t, x1), t)
    sup.on_contact('right', 'distal', ContactRecord(t, x2), t)
    velocities = [] if rate is None else [0.0, rate, 0.0]
    update = sup.on_joint_state(JointStateRecord(NAMES, [0.3, *q], velocities,
                                                 [effort, 0.0, 0.0], t), t)
    return update.reports['right']


def test_slices_cover_the_theta1_range_and_the_live_theta1_picks_one(tmp_path: Path) -> None:
    config = config_from_files([CONFIG], {**COARSE, 'plane.theta1_step': 0.4,
                                          'plane.cache_dir': str(tmp_path)})
    model = Supervisor(config.monitor).fingers['right'].model
    planar = model.planar
    thetas = [t for t, _ in model.slices]
    assert thetas == pytest.approx(theta1_slices(planar, 0.4).tolist())
    assert thetas[0] == planar.theta1_min and thetas[-1] == planar.theta1_max
    assert np.diff(thetas).max() <= 0.4
    step = np.diff(thetas)[0]
    for i, t in enumerate(thetas):
        assert model.plane_at(t) is model.slices[i][1]
        assert model.plane_at(t + 0.4 * step) is model.slices[i][1]
        assert model.plane_at(t - 0.6 * step) is model.slices[max(i - 1, 0)][1]
    assert model.plane_at(-10.0) is model.slices[0][1]
    assert model.plane_at(10.0) is model.slices[-1][1]
    ref = min(thetas, key=lambda t: abs(t - reference_theta1(planar)))
    assert model.plane_at(math.nan) is model.plane is model.slices[thetas.index(ref)][1]
    # The slices differ: what lies beyond the stop and the travel moves with theta1.
    assert not np.array_equal(model.slices[0][1].outcome, model.slices[-1][1].outcome)
    assert model.describe() == f'20 x 20 cells, point, {len(thetas)} theta1 slices'


def test_distal_only_state_is_the_planar_prediction_at_the_live_torque(frictionless) -> None:
    sup = frictionless
    sup.reset()
    planar = sup.fingers['right'].model.planar
    th1, k2, th2, ta = START
    report = feed(sup, 1.0, (th1, th2), ta, math.nan, k2, rate=0.5)
    expected = predict_planar(planar, th1, k2, th2, ta)
    assert report.outcome == expected.outcome.value == 'STABLE_EQUILIBRIUM'
    assert (report.actuator_torque, report.actuator_torque_source) == (ta, 'live')
    f1, f2 = planar.contact_forces(0.5 * planar.l1, k2, th1, th2, torque=ta)
    assert (report.f1, report.f2) == pytest.approx((float(f1), float(f2)))
    assert report.final_theta2 == pytest.approx(expected.final_theta2)
    assert report.travel == pytest.approx(expected.travel)
    assert math.isnan(report.time_to_event)        # uncalibrated: not timed at once
    assert report.level.name == 'WARN'                # a slide before it rests
    path = predicted_path(sup.fingers['right'].model, report)
    assert path is not None
    assert path[0][0] == pytest.approx(k2 / planar.l2)
    assert path[1][0] == pytest.approx(th2) and path[1][-1] == pytest.approx(
        expected.final_theta2)
    # A non-positive live effort is an actuator that does not close: no prediction.
    report = feed(sup, 1.1, (th1, th2), -1.0, math.nan, k2)
    assert (report.actuator_torque, report.actuator_torque_source) == (-1.0, 'live')
    assert report.outcome == 'NOT_CLOSING' and report.level.name == 'WARN'


def test_two_contacts_hold_or_lose_the_distal_contact() -> None:
    config = config_from_files([CONFIG], COARSE)
    planar = config.monitor.fingers[0].planar
    th1, k2, th2, ta = START
    point = ContactShape.point()
    f1, f2, held = forces_and_prediction(planar, point, 0.03, k2, th1, th2, ta)
    assert f1 >= 0.0 and f2 >= 0.0 and held.outcome is Outcome.STABLE_TWO_CONTACT
    assert held.travel == 0.0
    # Against a large opening spring preload the distal force turns negative.
    pulled = dataclasses.replace(planar, distal_spring=dataclasses.replace(
        planar.distal_spring, stiffness=5.0, rest_angle=-1.0))
    f1, f2, lost = forces_and_prediction(pulled, point, 0.03, k2, th1, th2, ta)
    assert f2 < 0.0 and lost.outcome is Outcome.DISTAL_CONTACT_LOST
    # Distal only: the prediction marches the slide.
    _, _, slide = forces_and_prediction(planar, point, None, k2, th1, th2, ta)
    assert slide == predict_planar(planar, th1, k2, th2, ta)


def test_joint_map_turns_robot_coordinates_into_the_papers_angles(tmp_path: Path) -> None:
    overrides = {**COARSE, 'plane.cache_dir': str(tmp_path),
                 'right.model.joint_map.distal.sign': -1,
                 'right.model.joint_map.distal.offset': 0.1,
                 'right.model.joint_map.input.sign': -1}
    sup = Supervisor(config_from_files([CONFIG], overrides).monitor)
    planar = sup.fingers['right'].model.planar
    th1, k2, th2, ta = START
    q2 = -(th2 - 0.1)                                   # theta2 = -q2 + 0.1
    report = feed(sup, 1.0, (th1, q2), -ta, math.nan, k2)
    assert report.theta2 == pytest.approx(th2)
    assert (report.actuator_torque, report.actuator_torque_source) == (ta, 'live')
    assert report.outcome == predict_planar(planar, th1, k2, th2, ta).outcome.value


def test_planar_advice_is_the_torque_only() -> None:
    config = config_from_files([CONFIG], COARSE)
    settings = config.monitor.fingers[0]
    planar = settings.planar
    th1, k2, th2, ta = START
    rec = recommend(planar, settings.shape, k2, th2, ta, None, theta1=th1)
    assert rec.outcome.is_stable and rec.torque == ta and rec.stiffness is None
    assert rec.message == f'{rec.outcome.value}: no change needed (Ta = 0.5 N m)'
    # An end margin of 0.9 l2: the state itself (k2 = 0.45 l2) lies within it of the tip,
    # on the frontier as that margin draws it: no advice at all, not even the current Ta.
    rec = recommend(planar, settings.shape, k2, th2, ta, None, steps=3,
                    margin=Margin(end=0.9, torque=0.2), theta1=th1)
    assert rec.outcome.is_stable and rec.torque is None and rec.torque_outcome is None
    assert rec.message == (f'{rec.outcome.value}: at the fingertip (k2/l2 = 0.4492), on the '
                           'frontier: no setting meets the margin there')


def test_a_planar_model_is_rebuilt_when_its_slices_change(tmp_path: Path) -> None:
    config = config_from_files([CONFIG], COARSE)
    settings = config.monitor.fingers[0]
    a = build_model(settings, PlaneSettings(8, 8, str(tmp_path), 0.6))
    b = build_model(settings, PlaneSettings(8, 8, str(tmp_path), 1.2))
    assert a.key != b.key and len(b.slices) < len(a.slices)


def test_slices_are_cached_per_planar_finger(tmp_path: Path) -> None:
    config = config_from_files([CONFIG], COARSE)
    planar, shape = config.monitor.fingers[0].planar, config.monitor.fingers[0].shape
    first = cached_slice_plane(planar, shape, 0.2, 8, 8, tmp_path)
    files = sorted(tmp_path.glob('slice-*.npz'))
    assert len(files) == 1
    again = cached_slice_plane(planar, shape, 0.2, 8, 8, tmp_path)
    assert again is not first and np.array_equal(again.outcome, first.outcome)
    assert np.array_equal(again.f1, first.f1) and again.finger == first.finger
    # Another finger (friction), another slice: other files.
    cached_slice_plane(dataclasses.replace(planar, friction=0.0), shape, 0.2, 8, 8, tmp_path)
    cached_slice_plane(planar, shape, 0.3, 8, 8, tmp_path)
    assert len(list(tmp_path.glob('slice-*.npz'))) == 3
    # A damaged file is recomputed.
    files[0].write_bytes(b'not a plane')
    assert np.array_equal(cached_slice_plane(planar, shape, 0.2, 8, 8, tmp_path).outcome,
                          first.outcome)
