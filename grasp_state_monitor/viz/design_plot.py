"""``design.png``: the baseline's plane and the best design's, side by side, and the front.

Both planes are drawn by :func:`~grasp_state_monitor.viz.plotting.plot_plane` on the same
axes (x = k2/l2, y = theta2 in rad), with the cells that lose the object (ejection, distal
contact lost, degeneracy) outlined in black and the working region, if any, as a dashed
rectangle; each title gives the design's stable share. For two or more objectives a third
panel shows every feasible design in the plane of the first two objectives, the Pareto
front joined, the baseline and the best design marked. matplotlib is imported only here
(Agg canvas, no pyplot state).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.core.design import loss_mask, Region
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.viz.figure_file import drawn_whole
from grasp_state_monitor.viz.plotting import plot_plane
import numpy as np

__all__ = ['write_design_figure', 'write_proof_figure']


def _outline_losses(ax: Any, plane: GraspPlane) -> None:
    """Outline the cells that lose the object (a contour of the loss mask)."""
    lost = loss_mask(plane.outcome).astype(float)
    if lost.any() and not lost.all():
        ax.contour(plane.k2_over_l2, plane.theta2, lost, levels=[0.5], colors='black',
                   linewidths=1.6)


def _region(ax: Any, region: Region | None) -> None:
    if region is None:
        return
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((region.k2_lo, region.theta2_lo), region.k2_hi - region.k2_lo,
                           region.theta2_hi - region.theta2_lo, fill=False, linestyle='--',
                           edgecolor='black', linewidth=1.2))


def _front_panel(ax: Any, points: Mapping[str, Any], labels: Sequence[str]) -> None:
    """Feasible designs over the first two objectives, the front joined, base and best."""
    every = np.asarray(points['feasible'], dtype=float).reshape(-1, 2)
    front = np.asarray(points['front'], dtype=float).reshape(-1, 2)
    ax.scatter(every[:, 0], every[:, 1], s=10, color='0.6', label='feasible designs')
    order = np.argsort(front[:, 0])
    ax.plot(front[order, 0], front[order, 1], 'o-', color='tab:blue', label='Pareto front')
    for key, marker, colour in (('baseline', 's', 'tab:red'), ('best', '*', 'tab:green')):
        if points.get(key) is not None:
            x, y = points[key]
            ax.plot([x], [y], marker, color=colour, markersize=12, label=key)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title('designs over the first two objectives')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


@drawn_whole
def write_design_figure(baseline: GraspPlane, best: GraspPlane | None,
                        path: str | os.PathLike[str], titles: Sequence[str],
                        region: Region | None = None,
                        front: Mapping[str, Any] | None = None,
                        labels: Sequence[str] = ()) -> Path:
    """Write ``design.png``: the two planes (module docstring) and, if given, the front.

    Args:
        baseline: The base file's plane.
        best: The best design's plane (None: the baseline is drawn alone).
        path: The PNG file.
        titles: The panels' titles (baseline, best).
        region: The working region to mark, if any.
        front: ``{'feasible': [[x, y], ...], 'front': [...], 'baseline': [x, y] | None,
            'best': [x, y] | None}`` over the first two objectives; None: no third panel.
        labels: The two objectives' names, for the third panel's axes.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    planes = [p for p in (baseline, best) if p is not None]
    panels = len(planes) + (front is not None)
    fig = Figure(figsize=(9.5 * panels, 7.0), dpi=90, layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, panels, squeeze=False)[0]
    for ax, plane, title in zip(axes, planes, titles, strict=False):
        plot_plane(plane, ax, trajectories=7)
        _outline_losses(ax, plane)
        _region(ax, region)
        ax.set_title(title)
    if len(planes) == 2:
        axes[1].sharex(axes[0])
        axes[1].sharey(axes[0])
    if front is not None:
        _front_panel(axes[-1], front, labels)
    fig.savefig(os.fspath(path), format='png')
    return Path(path)


def write_proof_figure(panels: Sequence[tuple[str, Sequence[tuple[float, float, str, Any]]]],
                       path: str | os.PathLike[str]) -> Path:
    """Write the MuJoCo proof's figure: each design's starts, marked by both outcomes.

    Args:
        panels: ``(title, [(k2/l2, theta2 rad, predicted outcome, MuJoCo outcome or None),
            ...])`` per design; a start is a circle where the plane predicts a stable end,
            a cross where it predicts a loss, green where MuJoCo kept the object, red
            where it lost it, grey where it did not decide.
        path: The PNG file.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    columns = 2
    rows = (len(panels) + 1) // columns
    fig = Figure(figsize=(6.0 * columns, 4.6 * rows), dpi=90, layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, (title, starts) in zip(axes, panels, strict=False):
        for u, th, predicted, simulated in starts:
            colour = ('0.6' if simulated is None else
                      'tab:green' if str(simulated).startswith('STABLE') else 'tab:red')
            marker = 'o' if str(predicted).startswith('STABLE') else 'x'
            ax.scatter([u], [th], marker=marker, color=colour, s=22,
                       facecolors='none' if marker == 'o' else colour)
        ax.set_title(title)
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel('k2 / l2')
        ax.set_ylabel('theta2 (rad)')
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    fig.suptitle('random distal-only starts: o plane stable, x plane loss; '
                 'green MuJoCo kept, red MuJoCo lost')
    fig.savefig(os.fspath(path), format='png')
    return Path(path)
