"""The files of a demo run: a MuJoCo scenario's bag, its ground truth and the node's parameters.

ROS-free (MuJoCo through :mod:`grasp_state_monitor.sim`, rosbags through
:mod:`grasp_state_monitor.bags`, both imported when used).
"""

from __future__ import annotations

from pathlib import Path
import shutil
from typing import Any

from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.supervision import parameters

__all__ = ['PROG', 'SIM_RATE_HZ', 'DemoError', 'default_config', 'load_catalogue',
           'scenario_parameters', 'write_scenario_files']

#: Name of the demo in its messages and files.
PROG = 'grasp-state-demo'
#: Sample rate of the simulated sensors (Hz), as ``grasp-state-sim`` records by default.
SIM_RATE_HZ = 200.0


class DemoError(GraspStateError):
    """The demo cannot run (a file cannot be written, MuJoCo is missing); exit status 1."""


def default_config(name: str = 'set2.yaml') -> Path:
    """Bundled config file: from the package share directory if installed, else the repo."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory('grasp_state_monitor')) / 'config' / name
        if path.is_file():
            return path
    except (ImportError, KeyError, ValueError, OSError):
        pass
    return Path(__file__).resolve().parents[2] / 'config' / name


def scenario_parameters(scenario: Any) -> dict[str, Any]:
    """Return the node's parameter-file mapping for a catalogue scenario's finger.

    The finger is named ``finger``; its model and contact are the scenario's, and the
    actuator joint ``finger_actuator`` of the bag gives the live Ta.

    Args:
        scenario: A :class:`~grasp_state_monitor.sim.simulate.Scenario`.

    Returns:
        ``{'grasp_state_monitor': {'ros__parameters': {...}}}``.
    """
    ros = {
        'fingers': ['finger'],
        'finger': {'model': _plain(scenario.model), 'contact': _plain(scenario.contact),
                   'joints': {'actuator': 'finger_actuator'}},
    }
    return {parameters.NODE_NAME: {'ros__parameters': ros}}


def _plain(value: Any) -> Any:
    """Return nested mappings and sequences as dicts and lists (for YAML)."""
    if isinstance(value, dict) or hasattr(value, 'items'):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def write_scenario_files(scenario: Any, target: Path) -> tuple[Any, Path, bool]:
    """Simulate the scenario and write its bag, ground truth and the node's parameter file.

    Returns:
        (SimResult, parameter file, whether it is the bundled set2.yaml).

    Raises:
        DemoError: A file cannot be written, or the output is in the way.
    """
    from grasp_state_monitor.bags.writer import BagWriteError, write_bag, write_ground_truth
    from grasp_state_monitor.sim import SimConfigError, simulate
    import yaml

    bag = target / 'bag'
    if bag.exists():
        if not (bag / 'metadata.yaml').is_file():
            raise DemoError(f'{bag}: exists and is not a rosbag2 bag; choose another --out')
        shutil.rmtree(bag)  # the bag of an earlier demo run
    try:
        run = simulate(scenario, rate=SIM_RATE_HZ)
        write_bag(run.samples, bag)
        write_ground_truth(run.truth, target / 'ground_truth.json')
    except (SimConfigError, BagWriteError) as exc:
        raise DemoError(str(exc)) from exc
    params = scenario_parameters(scenario)
    values = parameters.flatten_parameters(params[parameters.NODE_NAME]['ros__parameters'])
    ours = parameters.config_from_overrides(values).monitor.fingers[0]
    bundled = default_config()
    if bundled.is_file():
        theirs = parameters.config_from_files([bundled]).monitor.fingers[0]
        if (theirs.finger, theirs.shape) == (ours.finger, ours.shape):
            return run, bundled, True
    config = target / 'config.yaml'
    try:
        config.write_text(f'# Node parameters of the MuJoCo scenario {scenario.name} '
                          f'(written by {PROG}).\n' + yaml.safe_dump(params, sort_keys=False),
                          encoding='utf-8')
    except OSError as exc:
        raise DemoError(f'{config}: {exc}') from exc
    return run, config, False


def load_catalogue() -> Any:
    """Return the scenario catalogue module (imports MuJoCo).

    Raises:
        DemoError: MuJoCo cannot be imported.
    """
    try:
        from grasp_state_monitor.sim import scenarios
    except (ImportError, OSError) as exc:
        raise DemoError(f'MuJoCo is not available ({type(exc).__name__}: {exc}); install it '
                        f'(pip install mujoco) or run `{PROG} --scripted`, which needs no '
                        'MuJoCo') from None
    return scenarios
