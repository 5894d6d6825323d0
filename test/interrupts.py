"""Helper of the tests that press Ctrl-C while a command draws a figure.

:func:`interrupted_while_drawing` runs a command's module in a new process in which a real
SIGINT (``os.kill``) is sent to the process at a chosen point: the first time matplotlib
converts a bounding box (``BboxBase.__array__``) inside the named drawing function. Called
from matplotlib's compiled code, a KeyboardInterrupt raised there comes out as
``ValueError: Invalid bounding box``.
"""

from __future__ import annotations

from collections.abc import Sequence
import os
from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]

_SCRIPT = """
import os, runpy, signal, sys, traceback
import matplotlib.transforms as transforms

drawing, module = sys.argv[1:3]
original = transforms.BboxBase.__array__
signal.signal(signal.SIGINT, signal.default_int_handler)   # as in a terminal, not inherited


def interrupting(self, *args, **kwargs):
    if any(frame.name == drawing for frame in traceback.extract_stack()):
        transforms.BboxBase.__array__ = original
        os.kill(os.getpid(), signal.SIGINT)
    return original(self, *args, **kwargs)


transforms.BboxBase.__array__ = interrupting
sys.argv = [module, *sys.argv[3:]]
runpy.run_module(module, run_name='__main__', alter_sys=True)
"""


def interrupted_while_drawing(drawing: str, module: str, args: Sequence[str],
                              timeout_s: float = 300.0) -> subprocess.CompletedProcess[str]:
    """Run ``python -m module args`` with Ctrl-C pressed in ``drawing``; return the run."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    return subprocess.run([sys.executable, '-c', _SCRIPT, drawing, module, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout_s, env=env)
