"""The simulated 2F-85 driven as its controller drives it (sim/robotiq_servo.py)."""

import math

from grasp_state_monitor.sim.gripper_runs import GripperStart, run_gripper
from grasp_state_monitor.sim.robotiq_servo import (
    current_count,
    driver_angle,
    driver_speed,
    force_limit,
    GripperObject,
    object_on_pad,
    position_count,
    RobotiqServo,
    ServoCommand,
)
import pytest

FAR = GripperObject((1.0, 1.0, 1.0))
#: The catalogue's slide off the pad's inner end (demo/closed_loop_2f85.py), Ta = 1 N m.
INNER_END = GripperStart(-0.159, 0.012, 0.823, 1.0)


def active_servo(obj: GripperObject = FAR, theta1: float = 0.0, theta2: float = 0.0,
                 **kwargs: float) -> RobotiqServo:
    servo = RobotiqServo(obj, **kwargs)
    servo.place(theta1, theta2)
    servo.activate(instantly=True)
    return servo


def rfr_for(torque: float) -> int:
    """Return the rFR whose force limit is nearest ``torque`` (N m)."""
    return min(range(256), key=lambda c: abs(force_limit(c) - torque))


def test_maps_span_the_registers() -> None:
    assert [position_count(driver_angle(c)) for c in range(256)] == list(range(256))
    assert driver_speed(255) / driver_speed(0) == pytest.approx(150 / 20)
    assert force_limit(255) == 2.5
    assert force_limit(0) == pytest.approx(2.5 * 20 / 235)
    assert current_count(force_limit(255)) == 200
    assert current_count(100.0) == 255


def test_free_closing_follows_the_speed_ramp() -> None:
    servo = active_servo()
    servo.set_command(ServoCommand(True, True, 255, 0, 255))
    servo.advance(0.5)
    expected = position_count(driver_speed(0) * servo.time)
    status = servo.status()
    assert status.object_status == 0  # moving
    assert abs(status.position - expected) <= 3
    theta1, theta2, _, coupler = servo.joints()
    assert coupler == pytest.approx(0.0, abs=2e-3)  # on the pre-shaping stop
    assert theta2 == pytest.approx(-0.96 * theta1, abs=0.01)  # parallel pinch


def test_open_request_reaches_its_position() -> None:
    servo = active_servo(theta1=0.3, theta2=-0.29)
    start = servo.status().position
    servo.set_command(ServoCommand(True, True, 40, 255, 100))
    servo.advance(0.8)
    status = servo.status()
    assert start > 80
    assert status.object_status == 3
    assert abs(status.position - 40) <= 2
    assert status.request_echo == 40


@pytest.mark.parametrize('torque', [0.5, 1.5])
def test_closing_on_a_rod_saturates_at_the_force_limit(torque: float) -> None:
    rod = object_on_pad(0.25, 0.03, -0.24, 0.01, 'cylinder')
    servo = active_servo(rod, 0.1, -0.1, damping=0.05)
    force = rfr_for(torque)
    servo.set_command(ServoCommand(True, True, 255, 128, force))
    servo.advance(1.0)
    status = servo.status()
    assert status.object_status == 2  # stopped on an object while closing
    assert servo.driver_torque() == pytest.approx(force_limit(force), rel=1e-6)
    assert status.current == current_count(force_limit(force))
    contacts = servo.pad_contacts('right')
    assert contacts and all(0.007 <= c.k <= 0.0446 and c.normal_force > 0 for c in contacts)
    assert servo.pad_contacts('left') == []


def test_a_new_force_keeps_a_stalled_grasp_at_the_limit() -> None:
    rod = object_on_pad(0.25, 0.03, -0.24, 0.01, 'cylinder')
    servo = active_servo(rod, 0.1, -0.1, damping=0.05)
    servo.set_command(ServoCommand(True, True, 255, 128, rfr_for(0.5)))
    servo.advance(1.0)
    servo.set_command(ServoCommand(True, True, 255, 128, rfr_for(2.0)))
    servo.advance(0.01)
    assert servo.driver_torque() == pytest.approx(force_limit(rfr_for(2.0)), rel=1e-6)


def test_contact_location_matches_the_pad_convention() -> None:
    obj = object_on_pad(INNER_END.theta1, INNER_END.k2, INNER_END.theta2)
    servo = active_servo(obj, INNER_END.theta1, INNER_END.theta2, damping=0.1)
    servo.set_command(ServoCommand(True, True, 255, 255, rfr_for(1.0)), ramped=True)
    contacts = []
    while not contacts and servo.time < 0.01:
        servo.step()
        contacts = servo.pad_contacts('right')
    (contact,) = contacts
    assert contact.k == pytest.approx(INNER_END.k2, abs=3e-4)


#: The catalogue's peel-off: the driver at its travel limit, Ta = 0.5 N m, a 10 mm rod.
PEEL_OFF = GripperStart(0.2255, 0.0330, 0.6349, 0.5, 0.01, 'cylinder')


@pytest.mark.parametrize('start', [INNER_END, PEEL_OFF], ids=['inner_end', 'peel_off'])
def test_a_saturated_servo_is_the_torque_driven_run(start: GripperStart) -> None:
    """Saturated from the start, the servo's finger is the torque-driven one (gripper_runs).

    At the driver's stop too (the peel-off): rPR 255 aims past the stop, so the servo
    pushes on it at the force limit as the constant torque does.
    """
    direct = run_gripper(start, seconds=1.0)
    obj = object_on_pad(start.theta1, start.k2, start.theta2, start.radius, start.shape)
    servo = active_servo(obj, start.theta1, start.theta2, damping=max(0.02, 0.1 * start.torque))
    force = rfr_for(start.torque)
    servo.set_command(ServoCommand(True, True, 255, 255, force), ramped=True)
    last = 0.0
    while servo.time < 0.3:
        servo.step()
        if servo.pad_contacts('right'):
            last = servo.time
    assert direct.outcome == 'DISTAL_CONTACT_LOST'
    assert direct.time_lost == pytest.approx(last, abs=3e-3)
    assert force_limit(force) == pytest.approx(start.torque, abs=0.005)


def test_activation_takes_its_time() -> None:
    servo = RobotiqServo(FAR, activation_s=0.2)
    servo.place(0.0, 0.0)
    servo.set_command(ServoCommand(False, True, 255, 255, 255))
    assert servo.status().fault == 7  # an action without activation
    servo.set_command(ServoCommand(True, True, 255, 255, 255))
    status = servo.status()
    assert (status.activation, status.fault) == (1, 5)  # action delayed
    servo.advance(0.1)
    assert servo.status().activation == 1 and servo.status().position <= 2  # held
    servo.advance(0.15)
    status = servo.status()
    assert (status.activation, status.fault) == (3, 0)
    servo.advance(0.2)
    assert servo.status().position > 20  # the delayed action runs


def test_a_major_fault_stops_the_motor_until_reactivation() -> None:
    rod = object_on_pad(0.25, 0.03, -0.24, 0.01, 'cylinder')
    servo = active_servo(rod, 0.1, -0.1, damping=0.05)
    servo.set_command(ServoCommand(True, True, 255, 128, 200))
    servo.advance(1.0)
    servo.set_fault(14)
    servo.step()
    assert (servo.torque_limit, servo.status().current, servo.status().fault) == (0.0, 0, 14)
    with pytest.raises(ValueError, match='0-15'):
        servo.set_fault(16)
    servo.set_command(ServoCommand(False, False, 255, 128, 200))
    servo.set_command(ServoCommand(True, True, 255, 128, 200))
    assert servo.status().fault == 5  # cleared; the action waits for the activation
    assert math.isclose(servo.torque_limit, force_limit(200))
    servo.advance(1.1)
    assert servo.status().fault == 0 and servo.status().object_status == 2


def test_shape_is_checked() -> None:
    with pytest.raises(ValueError, match="'sphere' or 'cylinder'"):
        RobotiqServo(GripperObject((1.0, 1.0, 1.0), 0.01, 'cube'))


@pytest.mark.parametrize('theta1, theta2', [(0.0, 0.0), (0.4, -0.3)])
def test_the_pads_lines_are_the_configured_pad_and_its_mirror_image(theta1, theta2) -> None:
    """Check both pads' lines as MuJoCo has them, seen from the right finger.

    Its own is the planar model's surface; placed alike, the other pad is its image in the
    configured mirror plane.
    """
    from grasp_state_monitor.supervision.parameters import config_from_files
    import numpy as np

    settings = config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0]
    planar, touch = settings.planar, settings.pads_touch
    assert planar is not None and touch is not None
    servo = RobotiqServo(FAR)
    servo.place(theta1, theta2)
    q1, q2, _, _ = servo.joints('right')
    t1 = planar.proximal_map.sign * q1 + planar.proximal_map.offset
    t2 = planar.distal_map.sign * q2 + planar.distal_map.offset
    point, direction = servo.pad_line('right', 'right')
    for k in (planar.distal_surface.start, planar.l2):
        expected = np.array([float(v) for v in planar.contact_point(2, k, t1, t2)])
        assert point + k * direction == pytest.approx(expected, abs=2e-4)
    other, other_dir = servo.pad_line('left', 'right')
    n = np.array([touch.plane.normal_x, touch.plane.normal_y])

    def mirrored(p):
        return p - 2.0 * (n @ p + touch.plane.distance) * n

    assert other == pytest.approx(mirrored(point), abs=3e-4)
    assert other_dir == pytest.approx(direction - 2.0 * (n @ direction) * n, abs=5e-3)
