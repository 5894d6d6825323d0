"""Build and install script of the grasp_state_monitor ament_python package."""

from glob import glob
import sys

from setuptools import find_packages, setup

package_name = 'grasp_state_monitor'


def compiled_kernels():
    """Return the ahead-of-time extension of the compiled march (numba's pycc and a C compiler).

    Without numba or a C compiler at build time (pycc refuses to start), or if the extension
    fails to build (it is optional), the package is built without it and compiles the march
    on demand at run time instead (grasp_state_monitor/core/march/aot.py); the reason is
    printed here, and the node's ready line says which kernel it uses.
    """
    sys.path.insert(0, '.')
    try:
        from grasp_state_monitor.core.march import aot
        return [aot.extension()]
    except (ImportError, RuntimeError) as exc:
        print(f'grasp_state_monitor: no ahead-of-time kernel ({exc})', file=sys.stderr)
        return []
    finally:
        sys.path.pop(0)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
    ],
    package_data={package_name: ['ros/resources/*.xml']},
    ext_modules=compiled_kernels(),
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='grasp_state_monitor maintainers',
    maintainer_email='maintainers@example.com',
    description='Live grasp-state monitor for two-phalanx underactuated fingers.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'grasp_state_monitor = grasp_state_monitor.ros.node:main',
            'grasp_state_guard = grasp_state_monitor.ros.guard:main',
            'grasp_state_robotiq = grasp_state_monitor.ros.robotiq:main',
            'grasp_state_tsf85 = grasp_state_monitor.ros.tsf85:main',
            'grasp-state-plane = grasp_state_monitor.cli.plane:main',
            'grasp-state-demo = grasp_state_monitor.cli.demo:main',
            'grasp-state-replay = grasp_state_monitor.cli.replay:main',
            'grasp-state-calibrate = grasp_state_monitor.cli.calibrate:main',
            'grasp-state-sim = grasp_state_monitor.cli.sim:main',
            'grasp-state-play = grasp_state_monitor.cli.play:main',
            'grasp-state-finger = grasp_state_monitor.cli.finger:main',
            'grasp-state-design = grasp_state_monitor.cli.design:main',
        ],
    },
)
