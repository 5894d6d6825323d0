"""The bridge's /diagnostics status (robotiq/health.py)."""

from grasp_state_monitor.robotiq.health import assess, LinkHealth
from grasp_state_monitor.robotiq.link import GripperStatus


def status(**kw: int) -> GripperStatus:
    values = {'activation': 3, 'object_status': 2, 'fault': 0, 'controller_fault': 0}
    values.update(kw)
    return GripperStatus(0.0, True, True, values['activation'], values['object_status'],
                         values['fault'], values['controller_fault'], 255, 80, 40)


def test_levels_in_order() -> None:
    h = LinkHealth('127.0.0.1:15020#9', lost_reason='connection refused', retry_in=0.4)
    level, message = assess(h, 0.0)
    assert level == 3 and 'no link to the gripper at 127.0.0.1:15020#9: connection refused' in (
        message) and 'next attempt in 0.4 s' in message
    h.connected, h.status = True, status()
    assert assess(h, 0.0) == (0, 'activated; stopped on an object while closing; gPO 80')
    h.failed('refused', 'write refused: busy', 10.0)
    level, message = assess(h, 10.5)
    assert level == 1 and message == 'write refused: busy'   # the counts are in the values
    assert assess(h, 11.5)[0] == 0
    h.status = status(activation=1)
    assert assess(h, 20.0) == (1, 'activating (gSTA 1)')
    h.activating = False
    assert assess(h, 20.0)[0] == 2
    h.status = status(fault=14)
    level, message = assess(h, 20.0)
    assert level == 2 and message.startswith('gFLT 14: Major faults') and 'Overcurrent' in message
    h.status, h.foreign = status(), 'another master writes to the gripper'
    assert assess(h, 20.0) == (2, 'another master writes to the gripper')
    h.status, h.activating = status(activation=0), False   # reset: it echoes no request
    assert assess(h, 20.0)[1].startswith('not activated (gSTA 0) and activate is false')


def test_a_controller_fault_is_a_warning_said_in_every_message() -> None:
    """kFLT, the fault byte's upper nibble: the optional controller's, its codes its own."""
    h = LinkHealth('127.0.0.1:15020#9', connected=True, status=status(controller_fault=9))
    kflt = "kFLT 9: the gripper's controller reports a fault"
    level, message = assess(h, 0.0)
    assert level == 1 and message.startswith(kflt) and message.endswith('gPO 80')
    h.failed('refused', 'write refused: busy', 10.0)
    level, message = assess(h, 10.5)
    assert level == 1 and message.startswith('write refused: busy; ' + kflt)
    h.status = status(fault=14, controller_fault=9)
    level, message = assess(h, 20.0)
    assert level == 2 and message.startswith('gFLT 14: Major faults') and kflt in message
    h.connected = False
    assert kflt not in assess(h, 20.0)[1]   # STALE: no status to speak of
