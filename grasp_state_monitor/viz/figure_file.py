"""A figure written to its file whole, or not at all, and a Ctrl-C while it is drawn.

A figure is first written beside its path (``NAME.part``) and then renamed over it: a process
stopped while it draws (Ctrl-C, a lost worker) leaves no truncated PNG under the final name,
where the other results would vouch for it.

Ctrl-C while matplotlib draws may not arrive as a KeyboardInterrupt: Python runs the signal's
handler in whatever Python code runs at that moment, which may be called from matplotlib's
compiled code (a bounding box's ``__array__`` converted by it), and that code turns the
KeyboardInterrupt into an error of its own (``ValueError: Invalid bounding box``). A caller
that goes on after a figure that failed would then take Ctrl-C for a figure problem and not
stop. :func:`drawn_whole` holds SIGINT while a figure is drawn and raises it as
KeyboardInterrupt when the drawing ends.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import functools
import os
from pathlib import Path
import signal
import threading
from typing import Any, ParamSpec, TypeVar

__all__ = ['drawn_whole', 'interrupt_held', 'write_png']

_P = ParamSpec('_P')
_R = TypeVar('_R')


@contextlib.contextmanager
def interrupt_held() -> Iterator[None]:
    """Hold SIGINT (Ctrl-C) in the block; raise it as KeyboardInterrupt when the block ends.

    Also when the block failed: its error may be the interrupt turned into another one. In
    the main thread with Python's own SIGINT handler only (elsewhere, as in a Dask worker's
    thread, the block runs as it is).

    Raises:
        KeyboardInterrupt: if SIGINT came while the block ran.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            raise KeyboardInterrupt


def drawn_whole(draw: Callable[_P, _R]) -> Callable[_P, _R]:
    """Make a function that draws a figure run with SIGINT held (:func:`interrupt_held`)."""
    @functools.wraps(draw)
    def held(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with interrupt_held():
            return draw(*args, **kwargs)

    return held


def write_png(fig: Any, path: str | os.PathLike[str], dpi: float | None = None) -> Path:
    """Write matplotlib figure ``fig`` to ``path`` as PNG (its folder created); return it."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    part = out.with_name(out.name + '.part')
    try:
        fig.savefig(os.fspath(part), format='png', **({} if dpi is None else {'dpi': dpi}))
        os.replace(part, out)
    finally:
        part.unlink(missing_ok=True)
    return out
