"""numba on demand: a process imports numba only when it first calls numba's compiled code.

The package's modules, its command-line tools and the supervision import without numba.
Without the ahead-of-time extension (``GSM_KERNEL=jit`` here; test_march_aot.py tests the
extension), the first prediction imports it and turns every kernel function into numba's
dispatcher, whose compiled callers find their compiled callees.
"""

import json
import os
import subprocess
import sys

#: Imports what a ``--help`` or an argument error of the tools imports, then predicts once.
SCRIPT = r"""
import json
import sys

import grasp_state_monitor.cli.replay, grasp_state_monitor.cli.plane
import grasp_state_monitor.supervision.supervisor
from grasp_state_monitor.core.march import kernel, prediction
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger

before = 'numba' in sys.modules
finger = Finger.from_mapping({'l1': 1.0, 'l2': 1.0,
                              'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}})
p = prediction.predict(finger, ContactShape.point(), 0.5, 0.3, 1.0)
print(json.dumps({'before': before, 'after': 'numba' in sys.modules,
                  'grasp': type(kernel.grasp).__name__, 'march': type(kernel.march).__name__,
                  'outcome': p.outcome.value}))
"""


def test_the_tools_import_without_numba_and_the_first_prediction_loads_it():
    out = subprocess.run([sys.executable, '-c', SCRIPT], capture_output=True, text=True,
                         timeout=600, check=True, env={**os.environ, 'GSM_KERNEL': 'jit'})
    got = json.loads(out.stdout.splitlines()[-1])
    assert got['before'] is False
    assert got['after'] is True
    assert got['grasp'] == got['march'] == 'CPUDispatcher'
    assert got['outcome'].startswith(('STABLE', 'EJECTION', 'DISTAL', 'DEGENERATE'))


#: A module of two functions declared for numba, one calling the other.
TOY = """
from grasp_state_monitor.core.march.loading import Kernel

kernel = Kernel(globals())


@kernel.njit(cache=False)
def double(x):
    return 2.0 * x


@kernel.njit(cache=False)
def twice_plus_one(x):
    return double(x) + 1.0
"""


def test_the_first_call_makes_every_dispatcher_and_callers_find_their_callees():
    namespace: dict = {}
    exec(TOY, namespace)
    kernel, stand_in = namespace['kernel'], namespace['double']
    assert not kernel.loaded
    assert type(stand_in).__name__ == '_StandIn'
    assert namespace['twice_plus_one'](3.0) == 7.0    # compiled: double is numba's inside
    assert kernel.loaded
    assert type(namespace['double']).__name__ == 'CPUDispatcher'
    assert namespace['double'](4.0) == 8.0
    assert stand_in(5.0) == 10.0                       # a name bound before: forwards
    assert stand_in.signatures == namespace['double'].signatures    # numba's attributes
    assert namespace['twice_plus_one'].signatures
