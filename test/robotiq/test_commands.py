"""What the bridge writes and when (robotiq/commands.py), at a clock the test gives."""

from dataclasses import replace

from grasp_state_monitor.robotiq.commands import Commander, Phase
from grasp_state_monitor.robotiq.link import GripperStatus, Request
from grasp_state_monitor.robotiq.maps import TableMap

FORCE = TableMap.of([0, 255], [0.2128, 2.5])
POSITION = TableMap.of([0, 255], [0.0, 0.8])


def commander() -> Commander:
    return Commander(POSITION, FORCE, 0.8, 0.1, 200, 50.0)


def status(echo: int, position: int = 80, obj: int = 2, t: float = 0.0) -> GripperStatus:
    return GripperStatus(t, True, True, 3, obj, 0, 0, echo, position, 40)


def write(c: Commander, now: float) -> Request | None:
    request = c.due(now)
    if request is not None:
        c.written(request, now)
    return request


def test_nothing_is_written_before_the_first_command() -> None:
    c = commander()
    assert c.due(10.0) is None
    assert c.on_status(status(0)) == ''


def test_effort_becomes_rfr_with_the_close_position() -> None:
    c = commander()
    assert c.on_effort(1.0) == ''
    assert write(c, 0.0) == Request(255, 200, FORCE.count(1.0))
    assert c.due(1.0) is None  # the gripper holds it; nothing to repeat


def test_out_of_range_is_clamped_and_logged_once() -> None:
    c = commander()
    note = c.on_effort(9.0)
    assert 'outside the force map' in note and 'clamped to 2.5 N m (rFR 255)' in note
    assert c.on_effort(8.0) == ''  # counted, not logged again
    assert c.clamps['high'] == 2
    assert write(c, 0.0) == Request(255, 200, 255)
    assert 'clamped to 0.2128' in c.on_effort(0.1)
    assert write(c, 1.0) == Request(255, 200, 0)


def test_a_torque_at_or_below_zero_keeps_the_force() -> None:
    c = commander()
    c.on_effort(1.0)
    write(c, 0.0)
    assert 'opens by position' in c.on_effort(-1.25)
    assert c.on_effort(0.0) == ''
    assert c.due(1.0) is None and c.torque == 1.0
    assert 'not a finite torque' in c.on_effort(float('nan'))


def test_writes_wait_for_their_slot_and_send_the_latest() -> None:
    c = commander()
    c.on_effort(1.0)
    assert write(c, 0.0) is not None
    c.on_effort(1.1)
    c.on_effort(1.2)
    assert c.due(0.01) is None  # 50 Hz: the next slot at 0.02 s
    assert c.next_slot(0.01) == 0.02
    assert write(c, 0.02) == Request(255, 200, FORCE.count(1.2))


def test_a_failed_write_stays_due() -> None:
    c = commander()
    c.on_effort(1.0)
    request = c.due(0.0)
    c.failed(0.0)
    assert c.due(0.01) is None
    assert c.due(0.02) == request


def test_a_reconnection_writes_the_request_again() -> None:
    c = commander()
    c.on_effort(1.0)
    first = write(c, 0.0)
    c.reconnected()
    assert c.due(5.0) == first


def test_the_regrasp_opens_waits_and_closes_with_the_force() -> None:
    c = commander()
    c.on_effort(1.5)
    write(c, 0.0)
    assert 'regrasp: open to 0.1 rad' in c.on_regrasp('EJECTION_CLOSING')
    opening = write(c, 0.02)
    assert opening == Request(POSITION.count(0.1), 200, FORCE.count(1.5))
    c.on_effort(0.9)  # the guard ramping towards its opening torque: the force stays
    c.on_effort(-1.25)
    assert c.due(1.0) is None
    assert 'during a regrasp' in c.on_regrasp('again')  # never started twice
    assert c.on_status(status(opening.position, 60, 0)) == ''  # still moving
    assert c.phase is Phase.OPENING
    assert 'closing again' in c.on_status(status(opening.position, 32, 3))
    closing = write(c, 0.04)
    assert closing == Request(255, 200, FORCE.count(1.5))
    assert 'done' in c.on_status(status(255, 40, 0))
    assert c.phase is Phase.IDLE


def test_a_regrasp_before_any_effort_command_starts_with_the_first_one() -> None:
    """The guard's regrasp and its first command come on two topics, in either order."""
    c = commander()
    assert 'starts with the first one' in c.on_regrasp('x')
    assert c.phase is Phase.IDLE and c.due(0.0) is None  # no force to open with yet
    assert 'waits for a force: ignored' in c.on_regrasp('y')  # never started twice
    assert 'regrasp: open to' in c.on_effort(0.9)
    assert c.phase is Phase.OPENING and c.pending == ''
    assert write(c, 0.0) == Request(c.position.count(c.regrasp_position), 200,
                                    FORCE.count(0.9))
    assert 'during a regrasp' in c.on_regrasp('z')


def test_another_master_is_detected() -> None:
    c = commander()
    c.on_effort(1.0)
    write(c, 0.0)
    assert c.on_status(status(255)) == ''
    note = c.on_status(status(17))
    assert "gPR 17 is not this bridge's rPR 255: another master" in note
    assert c.on_status(status(17)) == ''  # reported once
    assert c.foreign
    assert c.due(1.0) is None  # the bridge does not fight it
    c.on_effort(1.2)
    write(c, 1.0)
    assert c.foreign == ''


def test_a_glitched_echo_is_not_another_master_for_good() -> None:
    """An echo back at the bridge's rPR clears the trace; a reset gripper (gSTA 0) is none."""
    c = commander()
    c.on_effort(1.0)
    write(c, 0.0)
    assert 'another master' in c.on_status(status(17))
    assert c.on_status(status(255)) == "gPR 255 is this bridge's rPR again"
    assert c.foreign == ''
    reset = replace(status(0), activation=0)
    assert c.on_status(reset) == '' and c.foreign == ''
    assert c.due(2.0, activated=False) is None
