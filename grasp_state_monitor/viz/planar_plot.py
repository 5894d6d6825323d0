"""Figure of a planar finger's grasp-state plane at a few theta1 slices.

:func:`plot_planar_slices` draws each :class:`~grasp_state_monitor.core.plane.slices.
PlanarPlane` side by side: the outcome regions in the colours of
:data:`~grasp_state_monitor.viz.plotting.OUTCOME_COLOURS`, the states that the slice cannot
reach (beyond the input's travel or the coupler's stop) in light grey, the equilibrium locus
e(theta2) at that theta1, and the fingertip k2/l2 = 1. Axes: x = k2/l2 (unitless), y =
theta2 (rad).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.slices import PlanarPlane, UNREACHABLE
from grasp_state_monitor.viz.plotting import OUTCOME_COLOURS, OUTCOME_LABELS
import numpy as np

__all__ = ['plot_planar_slices']

_UNREACHABLE_RGB = (235, 235, 235)


def _palette() -> np.ndarray:
    table = np.tile(np.array(_UNREACHABLE_RGB, dtype=np.uint8), (256, 1))
    for o in Outcome:
        table[o.code] = OUTCOME_COLOURS[o]
    return table


def plot_planar_slices(planes: list[PlanarPlane], path: str | os.PathLike[str],
                       title: str = '') -> Path:
    """Write a PNG of the slices (left to right in the order given); return its path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(4.2 * len(planes) + 2.6, 4.6), dpi=100, layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(planes), sharey=True, squeeze=False)[0]
    palette = _palette()
    seen: set[int] = set()
    for ax, plane in zip(axes, planes, strict=True):
        _draw(ax, plane, palette)
        seen |= set(np.unique(plane.outcome).tolist()) - {UNREACHABLE}
    axes[0].set_ylabel('theta2 (rad)')
    handles: list[Any] = [Patch(color=_rgb(OUTCOME_COLOURS[o]), label=OUTCOME_LABELS[o])
                          for o in Outcome if o.code in seen]
    handles.append(Patch(color=_rgb(_UNREACHABLE_RGB), label='not reachable at this theta1'))
    fig.legend(handles=handles, loc='outside right center', fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.savefig(os.fspath(path), format='png')
    return Path(path)


def _rgb(colour: tuple[int, int, int]) -> tuple[float, float, float]:
    return colour[0] / 255.0, colour[1] / 255.0, colour[2] / 255.0


def _draw(ax: Any, plane: PlanarPlane, palette: np.ndarray) -> None:
    f = plane.finger
    ax.imshow(palette[plane.outcome], origin='lower',
              extent=(0.0, 1.0, f.theta2_min, f.theta2_max), aspect='auto',
              interpolation='nearest')
    rows = plane.reachable.any(axis=1)
    e = np.where(rows, plane.equilibrium, np.nan)
    ax.plot(e, plane.theta2, color='#08306b', lw=1.4, label='equilibrium locus')
    ax.axvline(1.0, color='#8c0000', lw=1.0, ls='--')
    start = f.distal_surface.start / f.l2
    if start > 0.0:
        ax.axvline(start, color='0.3', lw=0.8, ls=':')
    ax.set_xlim(0.0, 1.02)
    ax.set_xlabel('k2 / l2')
    ax.set_title(f'theta1 = {plane.theta1:.2f} rad, Ta = {plane.torque:g} N m', fontsize=9)
