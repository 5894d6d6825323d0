"""The core and the supervisor import and run without rclpy, rosbags, matplotlib or MuJoCo."""

import subprocess
import sys

SCRIPT = r"""
import importlib.abc
import sys

BLOCKED = ('rclpy', 'rosbags', 'matplotlib', 'mujoco', 'sensor_msgs', 'std_msgs')


class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            raise ImportError(f'{name} is not installed here')
        return None


sys.meta_path.insert(0, Block())
import grasp_state_monitor as g
from grasp_state_monitor.core.advice import advisor  # noqa: F401
from grasp_state_monitor.supervision import supervisor  # noqa: F401

f = g.Finger.from_mapping({'l1': 1, 'l2': 2 / 3, 'transmission': {
    'type': 'linkage', 'a': 2 / 3, 'b': 1, 'c': 1 / 3, 'psi': 1.5707963267948966}})
p = g.predict(f, g.ContactShape.point(), 0.9 * f.l2, 0.2)
print(p.outcome.value, sorted(m for m in BLOCKED if m in sys.modules))
"""


def test_core_runs_without_ros_and_plotting_libraries():
    out = subprocess.run([sys.executable, '-c', SCRIPT], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.split() == ['EJECTION_CLOSING', '[]']


LAZY_SCRIPT = r"""
import sys

import grasp_state_monitor as g

before = sorted(m for m in sys.modules if m.startswith('grasp_state_monitor'))
from grasp_state_monitor import Finger, predict  # noqa: E402
try:
    g.no_such_name
except AttributeError as exc:
    print(exc)
print(before, Finger.__module__, predict.__module__, 'ContactShape' in dir(g))
"""


def test_the_package_imports_the_core_names_on_first_use():
    out = subprocess.run([sys.executable, '-c', LAZY_SCRIPT], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.splitlines() == [
        "module 'grasp_state_monitor' has no attribute 'no_such_name'",
        "['grasp_state_monitor', 'grasp_state_monitor.errors'] "
        'grasp_state_monitor.core.model.finger grasp_state_monitor.core.march.prediction True',
    ]
