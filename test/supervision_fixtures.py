"""Shared helpers of the supervisor tests: names of the single-finger files, quick supervisors."""

from core_fixtures import CONFIG_DIR
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import MonitorConfig, Supervisor

#: Joint names of the single-finger files (``config/set1.yaml``, ``set2.yaml``, ...).
J1, J2 = 'finger_joint_1', 'finger_joint_2'
#: Contact frames of the single-finger files.
PROX, DIST = 'finger_proximal_link', 'finger_distal_link'


def make_config(name: str, cache_dir: str, **extra: object) -> MonitorConfig:
    """Return the monitor of ``config/<name>.yaml``: an 80 x 80 plane, cached in ``cache_dir``.

    ``extra`` overrides further parameters (dotted names, as in the file).
    """
    values = parameters.read_parameters_file(CONFIG_DIR / f'{name}.yaml')
    values.update({'plane.k2_steps': 80, 'plane.theta2_steps': 80, 'plane.cache_dir': cache_dir})
    values.update(extra)
    return parameters.config_from_overrides(values).monitor


def make_supervisor(name: str, cache_dir: str, **extra: object) -> Supervisor:
    """Return a supervisor of :func:`make_config`."""
    return Supervisor(make_config(name, cache_dir, **extra))
