"""The bridge node's parameters (ROS-free): one table, validated into :class:`BridgeConfig`.

The table (:func:`parameter_table`) gives every parameter's type, default, bounds and the
reason for it; :func:`config_from_overrides` checks a flat mapping of values against it
(:func:`~grasp_state_monitor.supervision.parameters.check_value`: types, bounds, unknown
names with the closest known one) and against the rules between parameters (the tables of
the maps, the positions within the position map), raising
:class:`~grasp_state_monitor.supervision.parameters.ParameterError` naming the parameter.

Defaults, and why:

* the connection: the 2F-85's Modbus device id 9; ``port`` '' means RTU framing over TCP
  to ``tcp_host:tcp_port`` (54321, what a UR controller's RS-485 tunnel serves);
* ``poll_rate`` 200 Hz: what a 2F-85 at 115200 baud answers (a status read is about 5 ms
  there); 0 polls as fast as the link answers (about 10 000 reads/s on loopback);
* ``max_write_rate`` 200 Hz: the bridge writes a new request at most this often, what the
  gripper accepts (its controller runs one cycle per request and updates its registers at
  200 Hz; Robotiq's manual asks for at least 5 ms between two commands). A command that
  changes faster is sent at the next slot, the latest one only. (At 50 Hz, a regrasp's
  opening that came right after a torque command waited up to 20 ms for its slot, a third
  of the time a slide off the 2F-85's pad takes.)
* the position map: linear, gPO 0-255 over the driver's 0-0.8 rad (the 2F-85's travel);
* the force map: rFR 0-255 over 0.213-2.5 N m of stall torque: the datasheet's grip force,
  20-235 N, linear in rFR, with 235 N taken as the Menagerie model's largest driver torque
  (2.5 N m). A real gripper's map is measured (``docs/robotiq_bridge.md``);
* the current map: none. gCU's scale is not in the datasheet and an uncalibrated torque fed
  to the monitor as the live Ta is worse than none, so ``/joint_states`` carries no effort
  until ``current_counts`` / ``current_torques`` are given (the monitor then uses its
  configured torque);
* the guard's topics: the guard's defaults for ``finger`` (its ``<finger>.command_topic``
  and ``<guard>/<finger>/regrasp``).

Units: angles rad, torques N m, times s, rates Hz; counts are register values (0-255).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import re
from typing import Any

from grasp_state_monitor.robotiq.maps import MapError, TableMap
from grasp_state_monitor.supervision import guard_policy
from grasp_state_monitor.supervision.parameters import (
    check_value,
    ParameterError,
    ParamSpec,
    spec_rows,
    unknown_parameter,
)

__all__ = ['IGNORED', 'MAY_BE_EMPTY', 'NODE_NAME', 'BridgeConfig', 'config_from_overrides',
           'parameter_table', 'resolve_values', 'table_rows']

#: Default name of the bridge node.
NODE_NAME = 'grasp_state_robotiq'
#: Parameters rclpy declares itself.
IGNORED = ('use_sim_time', 'start_type_description_service')
_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
#: The arrays that may be empty (no current map).
MAY_BE_EMPTY = ('current_counts', 'current_torques')


def _d(name: str, default: float, description: str, lo: float, hi: float | None, *,
       gt: bool = False, read_only: bool = True) -> ParamSpec:
    return ParamSpec(name, 'double', default, description, lo, hi, gt, read_only=read_only)


def parameter_table() -> list[ParamSpec]:
    """Every parameter of the bridge, in declaration order (module docstring)."""
    return [
        ParamSpec('port', 'string', '', 'Serial device of the gripper (e.g. /dev/ttyUSB0), '
                  "or '' for RTU framing over TCP to tcp_host:tcp_port", read_only=True),
        ParamSpec('tcp_host', 'string', '127.0.0.1', 'Host of the RTU-over-TCP link',
                  read_only=True),
        ParamSpec('tcp_port', 'integer', 54321, 'TCP port of the RTU-over-TCP link (54321: '
                  "a UR controller's RS-485 tunnel)", 1, 65535, read_only=True),
        ParamSpec('device_id', 'integer', 9, "The gripper's Modbus device id", 1, 247,
                  read_only=True),
        ParamSpec('baudrate', 'integer', 115200, 'Serial baud rate (the 2F-85: 115200)',
                  1200, 1000000, read_only=True),
        _d('reply_timeout', 0.1, 'Longest wait for one Modbus reply (s); a status read '
           'takes about 5 ms at 115200 baud', 0.0, 10.0, gt=True),
        ParamSpec('finger', 'string', 'right', "The finger's name, as the monitor and the "
                  'guard call it', read_only=True),
        ParamSpec('joint', 'string', 'right_driver_joint', 'Name of the driver joint in '
                  '/joint_states (the 2F-85 config: right_driver_joint)', read_only=True),
        ParamSpec('joint_states_topic', 'string', 'joint_states', 'Topic of the '
                  'sensor_msgs/JointState with the driver joint alone', read_only=True),
        ParamSpec('guard', 'string', '/' + guard_policy.NODE_NAME, 'Full name of the guard '
                  "node; its regrasp topic is '<guard>/<finger>/regrasp'", read_only=True),
        ParamSpec('command_topic', 'string', '', "Topic of the guard's effort command "
                  "(std_msgs/Float64MultiArray, N m); '' = the guard's default "
                  '<finger>/effort_controller/commands', read_only=True),
        _d('poll_rate', 200.0, 'Status reads per second (Hz); 0 = as fast as the link '
           'answers', 0.0, 10000.0),
        _d('max_write_rate', 200.0, 'Most request writes per second (Hz); a faster command '
           'waits for the next slot, the latest one only', 0.0, 1000.0, gt=True),
        _d('reconnect_min', 0.1, 'First wait before reconnecting to a lost gripper (s); it '
           'doubles at each failure', 0.0, 60.0, gt=True),
        _d('reconnect_max', 2.0, 'Longest wait between two reconnections (s)', 0.0, 600.0,
           gt=True),
        ParamSpec('activate', 'bool', True, 'Activate the gripper on connecting if it is not '
                  'active (an activation opens and closes the fingers fully)',
                  read_only=True),
        ParamSpec('speed', 'integer', 255, 'rSP of every request (0-255: 20-150 mm/s)',
                  0, 255, read_only=True),
        _d('close_position', 0.8, 'Driver angle (rad) a torque command closes towards '
           '(through the position map; 0.8 = closed)', 0.0, 3.2),
        _d('regrasp_position', 0.0, 'Driver angle (rad) a regrasp opens to before it closes '
           'again', 0.0, 3.2),
        _d('velocity_window', 0.05, 'The velocity is the change of position over this long '
           '(s), against the 3 mrad steps of gPO', 0.0, 1.0, gt=True),
        _d('diagnostics_rate', 2.0, 'Rate of /diagnostics (Hz); also sent on each change',
           0.0, 100.0, gt=True),
        _array('position_counts', [0.0, 255.0], 'gPO / rPR counts of the position map'),
        _array('position_angles', [0.0, 0.8], 'Driver angles (rad) at position_counts'),
        _array('torque_counts', [0.0, 255.0], 'rFR counts of the force map'),
        _array('torque_values', [0.2128, 2.5], 'Stall torques (N m) of the driver at '
               'torque_counts (default: the datasheet, see the documentation)'),
        _array('current_counts', [], 'gCU counts of the current map; [] = no effort in '
               '/joint_states'),
        _array('current_torques', [], 'Driver torques (N m) at current_counts'),
        ParamSpec('lock_dir', 'string', '', 'Directory of the lock file that refuses a '
                  "second bridge on the same gripper, '' for $XDG_RUNTIME_DIR or /tmp",
                  read_only=True),
    ]


def _array(name: str, default: list[float], description: str) -> ParamSpec:
    return ParamSpec(name, 'double_array', default, description, read_only=True)


def table_rows() -> list[tuple[str, str, str, str, str]]:
    """Rows ``(name, type, default, range/rule, description)`` of the table, for docs."""
    return spec_rows(parameter_table(), '')


@dataclass(frozen=True)
class BridgeConfig:
    """The bridge's validated settings.

    Attributes:
        values: Every parameter value, by name.
        position: The position map (counts <-> rad).
        force: The force map (rFR <-> stall torque, N m).
        current: The current map (gCU <-> N m), None without one.
        command_topic: The guard's effort command topic.
        regrasp_topic: The guard's regrasp topic of the finger.
    """

    values: Mapping[str, Any]
    position: TableMap
    force: TableMap
    current: TableMap | None
    command_topic: str
    regrasp_topic: str

    def __getitem__(self, name: str) -> Any:
        """Return a parameter's value."""
        return self.values[name]

    @property
    def link_key(self) -> str:
        """The gripper's identity on its link: serial device or host:port, and device id."""
        where = self['port'] or f"{self['tcp_host']}:{self['tcp_port']}"
        return f"{where}#{self['device_id']}"


def resolve_values(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Complete and check a flat mapping of the bridge's parameter values.

    Raises:
        ParameterError: for an unknown name (with the closest known one), a wrong type or a
            value out of bounds.
    """
    table = parameter_table()
    known = {s.name for s in table}
    for name in overrides:
        if name not in known and name not in IGNORED and not name.startswith('qos_overrides.'):
            raise unknown_parameter(name, known)
    values = {}
    for spec in table:
        raw = overrides.get(spec.name, spec.default)
        empty = spec.name in MAY_BE_EMPTY and isinstance(raw, (list, tuple)) and not raw
        values[spec.name] = [] if empty else check_value(spec, raw)
    return values


def _map(values: Mapping[str, Any], counts: str, of: str) -> TableMap:
    try:
        return TableMap.of(values[counts], values[of])
    except MapError as exc:
        raise ParameterError(f'{counts}/{of}', str(exc)) from None


def config_from_overrides(overrides: Mapping[str, Any]) -> BridgeConfig:
    """Validate a flat mapping of parameter values and build the settings.

    Raises:
        ParameterError: naming the parameter and the rule.
    """
    values = resolve_values(overrides)
    finger = values['finger']
    if not _NAME.match(finger):
        raise ParameterError('finger', f'must start with a letter and hold only letters, '
                                       f'digits and underscores (got {finger!r})')
    for name in ('joint', 'joint_states_topic', 'guard'):
        if not values[name].strip('/'):
            raise ParameterError(name, f'must not be empty (got {values[name]!r})')
    if values['reconnect_max'] < values['reconnect_min']:
        low, high = values['reconnect_min'], values['reconnect_max']
        raise ParameterError('reconnect_max', f'must be >= reconnect_min ({high:g} < {low:g})')
    position = _map(values, 'position_counts', 'position_angles')
    force = _map(values, 'torque_counts', 'torque_values')
    current = None
    if values['current_counts'] or values['current_torques']:
        current = _map(values, 'current_counts', 'current_torques')
    for name in ('close_position', 'regrasp_position'):
        if not position.lowest <= values[name] <= position.highest:
            raise ParameterError(name, f'must lie in the position map, [{position.lowest:g}, '
                                       f'{position.highest:g}] rad (got {values[name]:g})')
    topic = values['command_topic'] or next(
        s.default for s in guard_policy.finger_specs(finger) if s.name.endswith('.command_topic'))
    regrasp = f"{values['guard'].rstrip('/')}/{finger}/regrasp"
    return BridgeConfig(values, position, force, current, topic, regrasp)
