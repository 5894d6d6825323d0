"""The ahead-of-time kernel: built by the setup, used without numba, numba's to the bit.

The extension (:mod:`grasp_state_monitor.core.march.aot`) is what a process of the package
calls; these tests hold it to numba's compiled code (the same functions with
``GSM_KERNEL=jit``, in another process) bit for bit on random states of seven fingers and
every exported function, check that a process that predicts, draws a plane and replays a
bag never imports numba, that a stale or missing extension falls back to numba (or is an
error when ``GSM_KERNEL=aot`` requires it), and that a wrong array is refused by name.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

from grasp_state_monitor.core.march import aot, kernel
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar
import numpy as np
import pytest

TEST_DIR = Path(__file__).resolve().parents[1]


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(TEST_DIR), env.get('PYTHONPATH', '')])
    env.update(extra)
    return env


def _answers(tmp_path: Path, mode: str) -> dict[str, np.ndarray]:
    out = tmp_path / f'{mode}.npz'
    subprocess.run([sys.executable, str(TEST_DIR / 'aot_cases.py'), str(out)], check=True,
                   env=_env(GSM_KERNEL=mode), timeout=900)
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


def test_the_setup_built_the_extension_and_this_process_uses_it():
    assert aot.status().startswith('ahead-of-time kernel'), (
        f'{aot.status()}: scripts/setup.sh (pip install -e .) builds it')
    kernel.grasp(vector(as_planar(_tendon())), np.nan, 0.5, 0.0, 0.3, 1.0, 0, 0.0)
    assert kernel.njit.__self__.ahead_of_time


def test_every_export_gives_numbas_answers_to_the_bit(tmp_path):
    ahead, jit = _answers(tmp_path, 'aot'), _answers(tmp_path, 'jit')
    assert ahead.keys() == jit.keys()
    # 7 fingers x 14 answers, 4 paper fingers x 5 tables, the line rules, the estimator's 4
    assert len(ahead) == 124
    for key in ahead:
        assert np.array_equal(ahead[key], jit[key], equal_nan=True), key
    # the cases reach every kind of end, not one answer repeated
    events = np.concatenate([v[:, 0] for k, v in ahead.items() if k.endswith('_i')])
    assert len(set(events.tolist())) >= 7
    # rests on the 2F-85's limits, and states that none holds (NaN)
    rest = ahead['robotiq/rest']
    assert np.isfinite(rest).any() and np.isnan(rest).any()


#: A process that predicts, draws a plane and reads the cache reports numba's absence.
NO_NUMBA = r"""
import json, sys
from grasp_state_monitor.core.march import aot, prediction
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.plane.classify import warm_up
warm_up()
finger = Finger.from_mapping({'l1': 1.0, 'l2': 1.0,
                              'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}})
p = prediction.predict(finger, ContactShape.point(), 0.5, 0.3, 1.0)
print(json.dumps({'numba': 'numba' in sys.modules, 'outcome': p.outcome.value,
                  'status': aot.status()}))
"""


def _run(script: str, **env: str) -> dict:
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         env=_env(**env), timeout=900)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_a_process_that_predicts_never_imports_numba():
    got = _run(NO_NUMBA)
    assert got['numba'] is False
    assert got['status'].startswith('ahead-of-time kernel')
    jit = _run(NO_NUMBA, GSM_KERNEL='jit')
    assert jit['numba'] is True
    assert jit['outcome'] == got['outcome']
    assert 'GSM_KERNEL=jit' in jit['status']


STALE = r"""
import json, sys
from grasp_state_monitor.core.march import aot, kernel
aot.fingerprint = lambda: 12345     # sources that the extension was not built from
status = aot.status()
try:
    kernel.two_sided(0.3, 0.0, 1.0)
    print(json.dumps({'status': status, 'kind': type(kernel.grasp).__name__}))
except aot.KernelBuildError as exc:
    print(json.dumps({'status': status, 'error': str(exc)}))
"""


def test_a_stale_extension_falls_back_to_numba_or_is_an_error_when_required():
    got = _run(STALE)
    assert 'built from other kernel sources' in got['status']
    assert got['kind'] == 'CPUDispatcher'
    required = _run(STALE.replace('kernel.two_sided(0.3, 0.0, 1.0)',
                                  'kernel.grasp_many'), GSM_KERNEL='aot')
    assert 'kind' in required   # a name alone calls nothing
    required = _run(STALE.replace('kernel.two_sided(0.3, 0.0, 1.0)',
                                  'kernel.line_rules()'), GSM_KERNEL='aot')
    assert 'GSM_KERNEL=aot' in required['error']
    assert 'rebuild it' in required['error']


def test_an_unknown_mode_is_named():
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('GSM_KERNEL', 'fast')
        with pytest.raises(aot.KernelBuildError, match=r"GSM_KERNEL='fast'.*auto, jit, aot"):
            aot.mode()


def _tendon() -> Finger:
    return Finger.from_mapping({'l1': 1.0, 'l2': 1.0,
                                'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}})


@pytest.mark.parametrize('bad, why', [
    (np.linspace(0.1, 0.9, 8)[::2], 'C-ordered: False'),
    (np.arange(4), '1-d int64'),
    (np.ones((4, 1)), '2-d float64'),
    ([0.1, 0.2, 0.3, 0.4], 'list'),
])
def test_a_wrong_array_is_refused_by_name_not_read_wrongly(bad, why):
    bind = aot.bindings('grasp_state_monitor.core.march.kernel')
    assert bind is not None
    c, n = vector(as_planar(_tendon())), 4
    ints, floats = np.empty((n, 4), np.int64), np.empty((n, 6))
    good = np.full(n, 0.3)
    with pytest.raises(TypeError, match=f'grasp_many: argument 2 must be a C-ordered 1-d '
                                        f'float64 array, got .*{why}'):
        bind['grasp_many'](c, np.full(n, np.nan), bad, good, good, good, 0, 0.0, ints, floats)
    frozen = np.empty((n, 6))
    frozen.setflags(write=False)
    with pytest.raises(TypeError, match=r'argument 9 must be .*\(writable\)'):
        bind['grasp_many'](c, np.full(n, np.nan), good, good, good, good, 0, 0.0, ints, frozen)


def test_a_float_for_an_integer_is_refused_not_truncated():
    bind = aot.bindings('grasp_state_monitor.core.march.kernel')
    assert bind is not None
    c = vector(as_planar(_tendon()))
    with pytest.raises(TypeError, match='grasp: argument 6 must be an integer, got float'):
        bind['grasp'](c, np.nan, 0.5, 0.0, 0.3, 1.0, 0.0, 0.0)
    assert bind['grasp'](c, np.nan, 0.5, 0.0, 0.3, 1.0, np.int64(0), 0.0)[0] >= 0


def test_a_table_of_the_wrong_integers_is_refused_by_name():
    bind = aot.bindings('grasp_state_monitor.core.march.kernel')
    assert bind is not None
    c = vector(as_planar(_tendon()))
    code = np.zeros((4, 5, 2), np.int8)
    nxt, prv = np.zeros((4, 5), np.int32), np.zeros((4, 5), np.int32)
    ends = np.zeros((4, 2), np.int8)
    with pytest.raises(TypeError, match=r'fill_table: argument 7 must be a C-ordered 3-d int8 '
                                        r'array \(writable\), got 3-d int64'):
        bind['fill_table'](c, 0.5, 0.5, 0.0, 1.0, 0, 4, code.astype(np.int64), nxt, prv, ends)
    with pytest.raises(TypeError, match='fill_table: argument 8 must be a C-ordered 2-d int32 '
                                        'array'):
        bind['fill_table'](c, 0.5, 0.5, 0.0, 1.0, 0, 4, code, nxt.astype(np.int64), prv, ends)
    bind['fill_table'](c, 0.5, 0.5, 0.0, 1.0, 0, 4, code, nxt, prv, ends)
    assert set(np.unique(ends).tolist()) <= {-1, 0, 1}
