"""A figure written to its file whole, or not at all.

A figure is first written beside its path (``NAME.part``) and then renamed over it: a process
stopped while it draws (Ctrl-C, a lost worker) leaves no truncated PNG under the final name,
where the other results would vouch for it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ['write_png']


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
