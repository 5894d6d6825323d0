"""The bridge's parameter table and its validation (robotiq/settings.py)."""

from grasp_state_monitor.robotiq.settings import (
    config_from_overrides,
    parameter_table,
    table_rows,
)
from grasp_state_monitor.supervision.parameters import ParameterError
import pytest


def test_defaults() -> None:
    config = config_from_overrides({})
    assert config.command_topic == 'right/effort_controller/commands'  # the guard's default
    assert config.regrasp_topic == '/grasp_state_guard/right/regrasp'
    assert config.link_key == '127.0.0.1:54321#9'
    assert config.current is None  # no effort without a calibrated current map
    assert config.position.value(255) == 0.8
    assert config.force.count(2.5) == 255 and config.force.count(0.0) == 0
    assert len(table_rows()) == len(parameter_table())
    assert all(spec.description for spec in parameter_table())


def test_finger_and_topics() -> None:
    config = config_from_overrides({'finger': 'left', 'guard': '/hand/guard/',
                                    'port': '/dev/ttyUSB0', 'device_id': 3})
    assert config.command_topic == 'left/effort_controller/commands'
    assert config.regrasp_topic == '/hand/guard/left/regrasp'
    assert config.link_key == '/dev/ttyUSB0#3'


def test_a_current_map() -> None:
    config = config_from_overrides({'current_counts': [0, 255],
                                    'current_torques': [0.0, 3.0]})
    assert config.current is not None and config.current.value(85) == pytest.approx(1.0)


@pytest.mark.parametrize(('overrides', 'match'), [
    ({'tcp_prot': 1}, r'tcp_prot: unknown parameter \(did you mean tcp_port\?\)'),
    ({'device_id': 0}, 'device_id: must be >= 1'),
    ({'poll_rate': -1.0}, 'poll_rate: must be >= 0'),
    ({'max_write_rate': 0.0}, 'max_write_rate: must be > 0'),
    ({'speed': 256}, 'speed: must be <= 255'),
    ({'finger': '9x'}, 'finger: must start with a letter'),
    ({'joint': ''}, 'joint: must not be empty'),
    ({'reconnect_min': 3.0}, 'reconnect_max: must be >= reconnect_min'),
    ({'torque_values': [2.5, 0.2]}, 'torque_counts/torque_values: counts and values must'),
    ({'current_counts': [0, 255]}, 'current_counts/current_torques: 2 counts but 0 values'),
    ({'close_position': 1.0}, r'close_position: must lie in the position map, \[0, 0.8\]'),
])
def test_bad_values_are_named(overrides: dict[str, object], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        config_from_overrides(overrides)


def test_the_documentation_generates_the_parameter_table() -> None:
    """The bridge page shows the table generated from :func:`parameter_table` (docs/_ext).

    test/package/test_docs.py checks the generated rows and that every parameter is shown.
    """
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / 'docs' / 'robotiq_bridge.md').read_text()
    assert '```{parameter-table}\n:node: bridge\n```' in page
    assert '| port |' not in page     # not written by hand
