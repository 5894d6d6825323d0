"""The joint observer on MuJoCo runs: the 2F-85 (servo and torque) and a tendon finger."""

import math

from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.sim.gripper_runs import GripperStart, run_gripper
from grasp_state_monitor.sim.scenarios import finger_model
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.sim.simulate import DistalStart, Scenario, simulate
from grasp_state_monitor.sim.tsf85 import GYRO_COUNTS_PER_RAD_S
from grasp_state_monitor.supervision.curves import precontact_curve
from grasp_state_monitor.supervision.observer import JointObserver, ObserverSettings
from grasp_state_monitor.supervision.parameters import config_from_files
import numpy as np
import pytest

STEP = 0.8 / 255


@pytest.fixture(scope='module')
def f2f85() -> PlanarFinger:
    return config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0].planar


def track(obs, t, ta, k2, torque, rng, pad_sigma=3e-4):
    """Feed an observer; return its estimate at each sample."""
    out = []
    for i in range(len(t)):
        if not math.isnan(k2[i]):
            obs.on_pad(float(t[i]), True, float(k2[i] + rng.normal(0, pad_sigma)), pad_sigma)
        out.append(obs.on_input(float(t[i]), float(ta[i]), torque))
    return out


@pytest.mark.parametrize('start', [
    GripperStart(0.3, 0.03, -0.1, 0.5),
    GripperStart(0.2, 0.02, 0.2, 1.25, radius=0.01, shape='cylinder'),
    GripperStart(0.5, 0.012, -0.3, 0.2),
])
def test_a_torque_driven_slide_is_followed_from_the_quantised_driver_and_the_pad(
        f2f85, start) -> None:
    run = run_gripper(start, seconds=1.5)
    s = run.samples
    ta = f2f85.input_map.angle(np.round(s.actuator_position / STEP) * STEP)
    obs = JointObserver(f2f85, ObserverSettings(radius=start.radius))
    obs.on_input(float(s.t[0]), float(ta[0]), start.torque)
    obs.anchor_at(start.theta1, start.theta2, start.k2, 3e-4)
    est = track(obs, s.t, ta, s.k2, start.torque, np.random.default_rng(1))
    e1 = np.array([e.theta1 for e in est]) - s.theta1
    e2 = np.array([e.theta2 for e in est]) - s.theta2
    ek = np.array([e.k2 for e in est]) - s.k2
    # theta_a alone barely moves in these slides (5 mrad over 0.1 rad of theta1 in the
    # first): the pad's location carries the trajectory's place.
    assert np.sqrt(np.mean(e1 ** 2)) < 0.01
    assert np.sqrt(np.mean(e2 ** 2)) < 0.03
    assert np.sqrt(np.nanmean(ek ** 2)) < 5e-4
    # The deviations cover the errors (3 sigma on 95 % of the samples).
    sig1 = np.array([e.sigma_theta1 for e in est])
    assert np.mean(np.abs(e1) <= 3 * sig1) > 0.95
    assert {e.mode for e in est} <= {'contact', 'moving'}


def test_a_servo_closing_from_open_is_rigid_then_anchored_at_the_first_contact(f2f85) -> None:
    run = run_sensed_grasp(SensedStart(0.016, 0.26, force=100, speed=60, radius=0.01,
                                       shape='cylinder'))
    ta = f2f85.input_map.angle(run.gpo)
    obs = JointObserver(f2f85, ObserverSettings(radius=0.01))
    k2 = np.where(run.force > 0.2, run.k2, np.nan)
    rng = np.random.default_rng(2)
    modes, errors = [], []
    for i in range(len(run.t)):
        obs.on_pad(float(run.t[i]), not math.isnan(k2[i]), float(k2[i]), 3e-4)
        e = obs.on_input(float(run.t[i]), float(ta[i]), run.start.torque)
        modes.append(e.mode)
        errors.append(e.theta1 - run.joints[i, 0])
    first = modes.index('contact')
    assert set(modes[:first]) == {'rigid'}
    # Rigid before contact (the servo closes slowly): gPO's 3.1 mrad steps, the stop.
    assert np.max(np.abs(errors[:first])) < 0.004
    assert np.max(np.abs(errors[first:])) < 0.02
    _ = rng


def test_a_fast_closing_is_detected_from_the_driver_not_assumed_rigid(f2f85) -> None:
    run = run_sensed_grasp(SensedStart(0.02, 0.45, force=200, fast=True))
    ta = f2f85.input_map.angle(run.gpo)
    obs = JointObserver(f2f85, ObserverSettings(radius=0.001))
    free = [obs.on_input(float(t), float(a), 2.0) for t, a, f in
            zip(run.t, ta, run.force, strict=True) if f == 0.0]
    assert 'flexed' in {e.mode for e in free}
    flexed = [e for e in free if e.mode == 'flexed']
    assert max(e.sigma_theta1 for e in flexed) > 0.03     # rigid: 1.3 mrad


def test_a_stream_that_starts_in_contact_is_not_observable(f2f85) -> None:
    obs = JointObserver(f2f85, ObserverSettings())
    obs.on_input(0.0, float(f2f85.input_map.angle(0.4)), 1.0)
    obs.on_pad(0.0, True, 0.02, 3e-4)
    est = obs.on_input(0.01, float(f2f85.input_map.angle(0.4)), 1.0)
    assert est.mode == 'not_observable' and 'no contact onset seen' in est.reason
    assert math.isnan(est.theta1)
    obs.on_pad(0.02, False, math.nan, math.nan)      # the pad is free: observable again
    assert obs.on_input(0.03, float(f2f85.input_map.angle(0.4)), 1.0).mode == 'rigid'


def tendon_finger() -> tuple[dict, PlanarFinger]:
    model = finger_model('set2', transmission={'type': 'tendon', 'r1': 0.01, 'r2': 0.005},
                         spring={'stiffness': 0.01, 'rest_angle': -0.3},
                         theta2_min=0.0, theta2_max=math.pi / 2,
                         actuator={'torque': 0.05, 'torque_min': 0.01, 'torque_max': 0.1})
    return model, PlanarFinger.from_finger(Finger.from_mapping(model), -math.pi / 2,
                                           math.pi / 2)


def test_the_tendon_finger_with_a_distal_spring_has_its_precontact_on_the_limit() -> None:
    _, finger = tendon_finger()
    curve = precontact_curve(finger, 'theta2_min')
    t1, t2, excess = curve.read(0.3)
    assert t2 == pytest.approx(0.0) and excess == 0.0
    assert t1 == pytest.approx(0.3, abs=1e-6)        # theta_a = theta1 - R theta2


def test_a_tendon_finger_slide_in_the_package_mujoco_is_followed() -> None:
    model, finger = tendon_finger()
    start = DistalStart(k2=0.024, theta2=0.5, theta1=0.2)
    scenario = Scenario('tendon_slide', model, {'shape': 'point'}, start, duration=1.0)
    s = simulate(scenario, rate=200.0).samples
    offset = s.actuator_position[0] - float(finger.theta_a(s.theta1[0], s.theta2[0]))
    ta = s.actuator_position - offset
    obs = JointObserver(finger, ObserverSettings(precontact='theta2_min', input_step=1e-3))
    obs.on_input(float(s.t[0]), float(ta[0]), 0.05)
    obs.anchor_at(float(s.theta1[0]), float(s.theta2[0]), float(s.k2[0]), 3e-4)
    est = track(obs, s.t, ta, s.k2, 0.05, np.random.default_rng(3))
    e1 = np.array([e.theta1 for e in est]) - s.theta1
    assert np.ptp(s.theta1) > 0.01                    # the finger slides
    assert np.sqrt(np.mean(e1 ** 2)) < 0.01


def gyro_track(f2f85, run, gyro: bool):
    """Feed an observer a servo grasp as the pad reports it; return (estimates, truth)."""
    ta = f2f85.input_map.angle(run.gpo)
    rate = run.gyro[:, 0] / GYRO_COUNTS_PER_RAD_S
    obs = JointObserver(f2f85, ObserverSettings(radius=run.start.radius))
    out = []
    for i, t in enumerate(run.t.tolist()):
        out.append(obs.on_input(t, float(ta[i]), run.start.torque))
        present = run.force[i] > 0.2
        obs.on_pad(t, bool(present), float(run.k2[i]) if present else math.nan, 3e-4)
        if gyro:
            obs.on_gyro(t, float(rate[i]))
    return out


def test_a_fast_closing_is_measured_by_the_pad_gyroscope(f2f85) -> None:
    """The free flex (0.1-0.2 rad of theta1 off the rigid reading) comes from the gyroscope."""
    run = run_sensed_grasp(SensedStart(0.02, 0.45, force=200, fast=True))
    first = int(np.argmax(run.force > 0.2))
    free = slice(0, first)
    errors = {}
    for gyro in (False, True):
        est = gyro_track(f2f85, run, gyro)
        errors[gyro] = np.array([e.theta1 for e in est]) - run.joints[:, 0]
        if gyro:
            assert 'flexed' in {e.mode for e in est[free]}
            rest = est[-1]
            assert rest.mode == 'contact' and abs(errors[gyro][-1]) < 0.01
            assert abs(rest.k2 - run.k2[-1]) < 5e-4
    assert np.max(np.abs(errors[False][free])) > 0.1       # the rigid reading
    assert np.max(np.abs(errors[True][free])) < 0.02       # the gyroscope's
    assert abs(errors[False][-1]) > 5 * abs(errors[True][-1])


def test_a_frame_keeps_its_contacts_and_a_proximal_stream_ahead_of_it_is_judged() -> None:
    from grasp_state_monitor.supervision.hand import Supervisor
    from grasp_state_monitor.supervision.records import TactileRecord

    sup = Supervisor(config_from_files(['config/robotiq_2f85_tsf85.yaml']).monitor)
    finger = sup.fingers['right']
    frame = np.zeros((7, 4), '<u2')
    frame[2:5] = [[300], [900], [400]]              # one blob around row 3 (mN)

    def record(stamp: float) -> TactileRecord:
        return TactileRecord(stamp, 7, 4, 'mono16', False, 8, frame.tobytes(), '')

    # From open: the driver at rest, then a frame with a contact at each instant.
    for i in range(30):
        t = 0.01 * i
        assert finger.on_driver(t, 0.3, None, t) == []
        assert finger.on_tactile(record(t), t) == []
    distal = finger._contacts['distal'][-1]
    proximal = finger._contacts['proximal'][-1]
    assert distal.stamp_s == proximal.stamp_s == pytest.approx(0.29)
    assert 0.0 < distal.x < finger.model.finger.l2      # fused with the trajectory, on the pad
    # A proximal sample from elsewhere, stamped ahead of the next frame: that frame's
    # proximal contact is refused as older, as on_contact refuses it; its distal one is kept.
    assert finger.on_contact('proximal', 0.305, math.nan, '', 0.305) == []
    problems = finger.on_tactile(record(0.30), 0.31)
    assert [p.kind for p in problems] == ['non_monotonic']
    assert finger._contacts['distal'][-1].stamp_s == pytest.approx(0.30)
    assert finger._contacts['proximal'][-1].stamp_s == pytest.approx(0.305)


def test_a_driver_sample_from_the_future_or_the_past_does_not_move_the_observer() -> None:
    from grasp_state_monitor.supervision.hand import Supervisor

    sup = Supervisor(config_from_files(['config/robotiq_2f85_tsf85.yaml']).monitor)
    finger = sup.fingers['right']
    observer = finger.estimator.observer
    # The first sample of the stream, an hour ahead of the clock: refused, before the
    # observer takes it (no stream yet, so only the clock can tell).
    problems = finger.on_driver(3600.0, 0.5, None, 1.0)
    assert [p.kind for p in problems] == ['future_stamp']
    assert observer.estimate is None and math.isnan(observer._input_s)
    assert finger.on_driver(1.0, 0.3, None, 1.0) == []
    before = observer.estimate
    # Older than the last accepted one: refused, the observer keeps its estimate.
    assert [p.kind for p in finger.on_driver(0.5, 0.6, None, 1.0)] == ['non_monotonic']
    assert observer.estimate is before and observer._input_s == 1.0
    assert len(finger._joints) == 1


def test_a_pad_whose_frames_are_all_refused_is_stale_not_empty() -> None:
    from grasp_state_monitor.supervision.hand import Supervisor
    from grasp_state_monitor.supervision.records import TactileRecord

    sup = Supervisor(config_from_files(['config/robotiq_2f85_tsf85.yaml']).monitor)
    finger = sup.fingers['right']
    frame = np.zeros((7, 4), '<u2')
    frame[2:5] = [[300], [900], [400]]              # one blob around row 3 (mN)
    empty = np.zeros((7, 4), '<u2')
    for i in range(30):                             # free closing, then the contact
        t = 0.01 * i
        finger.on_driver(t, min(0.2 + 0.01 * i, 0.3), None, t)
        pad = empty if i < 10 else frame
        finger.on_tactile(TactileRecord(t, 7, 4, 'mono16', False, 8, pad.tobytes(), ''), t)
    assert finger.update(0.29).distal_contact
    squeezed = frame.copy()
    squeezed[3, 0] = 65535                          # a saturated taxel: the frame refused
    for i in range(30, 60):
        t = 0.01 * i
        finger.on_driver(t, 0.3, None, t)
        problems = finger.on_tactile(TactileRecord(t, 7, 4, 'mono16', False, 8,
                                                   squeezed.tobytes(), ''), t)
        assert [p.kind for p in problems] == ['saturated']
    report = finger.update(0.59)
    assert (report.outcome, report.message) == (
        'STALE', 'no usable pressure frame on right/tactile/pressure for 0.30 s '
                 '(contact_timeout 0.25 s)')
