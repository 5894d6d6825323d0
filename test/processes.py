"""Helper of the tests that start a command and stop it with a signal."""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
import subprocess
from typing import Any


@contextlib.contextmanager
def running(cmd: list[str], **kwargs: Any) -> Iterator[subprocess.Popen]:
    """Start ``cmd`` with text pipes for stdout and stderr; kill it if still running at exit."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
