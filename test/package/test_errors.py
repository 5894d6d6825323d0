"""Every exception type of the package derives from GraspStateError and keeps its old base."""

import importlib
import inspect

from grasp_state_monitor.bags import BagError, BagWriteError
from grasp_state_monitor.cli.demo import DemoError
from grasp_state_monitor.core.plane.plane import PlaneError
from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.ros.node import ConfigurationError
from grasp_state_monitor.sim import SimConfigError
from package_modules import package_modules
import pytest


def defined_exceptions() -> dict[str, type[BaseException]]:
    """Return every exception class defined in a module of the package, by qualified name."""
    found = {}
    for name in package_modules():
        module = importlib.import_module(name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == name:
                found[f'{name}.{cls.__qualname__}'] = cls
    return found


def test_every_exception_type_derives_from_grasp_state_error():
    found = defined_exceptions()
    assert len(found) >= 10  # the walk found the package's exception types
    assert 'grasp_state_monitor.sim.mjcf.SimConfigError' in found
    outside = sorted(name for name, cls in found.items() if not issubclass(cls, GraspStateError))
    assert outside == []


@pytest.mark.parametrize(('error', 'bases'), [
    (BagWriteError, (BagError, ValueError)),
    (SimConfigError, (ValueError,)),
    (ConfigurationError, (RuntimeError,)),
    (DemoError, (Exception,)),
    (PlaneError, (ValueError,)),
])
def test_errors_keep_their_former_bases(error, bases):
    assert issubclass(error, GraspStateError)
    for base in bases:
        assert issubclass(error, base)
    with pytest.raises(GraspStateError, match=r'^the message$'):
        raise error('the message')
