"""The replay figure ``report.png``: each grasp's path on the plane, and the time series.

One row of panels per finger:

* left: the finger's grasp-state plane (:func:`~grasp_state_monitor.viz.plotting.plot_plane`)
  with the path of each grasp (k2/l2, theta2) drawn over it separately (no segment from one
  grasp to the next), coloured by how the grasp ended (:data:`END_COLOURS`: a loss is black
  or brown), its first state a white circle, its last a square of its end's colour and its
  last predicted end a magenta cross;
* right, on one time axis in seconds since the bag's first message: theta2 (rad) and k2/l2;
  the contact forces f1 and f2 (N); the grasps as bars coloured by their end, the predicted
  outcome and the level as coloured bands; each grasp's first loss warning (red dashed) and
  each loss (black) marked on every time panel.

Input: the timeline, and the summary mapping of
:meth:`~grasp_state_monitor.replay.bag_replay.ReplayResult.summary` (its ``grasps``). The
timeline is read by column name, as rows of
:data:`~grasp_state_monitor.supervision.fields.TIMELINE_COLUMNS` or, in bounded memory,
piece by piece as a replay makes it (:class:`ReportTimeline`, a consumer of the replay's
timeline columns): the figure keeps, per finger, at most :data:`MAX_POINTS` rows of the
path and time series (every ``stride``-th row, the stride a power of two, and the last
row: a long timeline is drawn from a decimated path, which is split at the grasps'
boundaries by time, so that no segment joins two grasps) and every change of outcome and
level for the bands (at most :data:`MAX_CHANGES`; beyond, every second change is dropped
and the figure says the bands are thinned). The figure does not depend on where the
timeline was cut into pieces.

A fleet draws one figure per bag, so the figure is made cheap: the axes sit at fixed places
(no layout engine, which took a third of the time), and the plane with its labels and
legend, the same for every bag of a configuration, is drawn once per process and model and
placed as pixels (:func:`plane_image`); only the grasps are drawn over it. matplotlib is
imported only here (Agg canvas, no pyplot state).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import math
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.conventions import GRASP_ENDS, LOSS_ENDS
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.supervision.fields import row_columns
from grasp_state_monitor.viz.figure_file import drawn_whole, write_png
from grasp_state_monitor.viz.plotting import OUTCOME_COLOURS, OUTCOME_LABELS, plot_plane
import numpy as np

__all__ = ['END_COLOURS', 'MAX_CHANGES', 'MAX_POINTS', 'ReportTimeline', 'plane_image',
           'write_report']

#: Largest number of timeline points drawn per finger (longer timelines are decimated).
MAX_POINTS = 4000
#: Largest number of changes of outcome (and of level) kept per finger for the bands.
MAX_CHANGES = 20000
#: The columns of the path and time series.
_SERIES = ('stamp_s', 'k2_over_l2', 'theta2_rad', 'f1_N', 'f2_N', 'final_k2_over_l2',
           'final_theta2_rad')
#: Colour of a grasp's path and bar by its end.
END_COLOURS = {'released': '#1f4e9c', 'lost_tip': '#111111', 'lost_separated': '#8c510a',
               'bag_end': '#7f7f7f'}
_END_LABELS = {'released': 'released', 'lost_tip': 'lost at the tip',
               'lost_separated': 'lost by separation', 'bag_end': "held to the bag's end"}

_LEVEL_COLOURS = {'OK': '#31a354', 'WARN': '#fdae6b', 'ERROR': '#de2d26', 'STALE': '#bdbdbd'}
_EXTRA_COLOURS = {'NO_CONTACT': '#f0f0f0', 'STALE': '#d9d9d9'}
_EXTRA_LABELS = {'NO_CONTACT': 'no distal contact', 'STALE': 'stale inputs'}
#: Height (inches) of one finger's panels and of the title band; the figure's width.
_ROW_IN, _TITLE_IN, _WIDTH_IN = 6.8, 0.4, 16.0
#: The plane's axes in a finger's band (figure-width and band-height fractions), and the
#: width fraction of the band that holds the plane, its labels and its legend.
_PLANE_RECT, _PLANE_PART = (0.04, 0.2, 0.30, 0.66), 0.52
#: Plane images kept (:func:`plane_image`).
_KEPT_IMAGES = 8
_IMAGES: dict[tuple[int, str, int, int], tuple[GraspPlane, np.ndarray, Any]] = {}


def _outcome_colour(outcome: str) -> Any:
    if outcome in _EXTRA_COLOURS:
        return _EXTRA_COLOURS[outcome]
    try:
        return np.array(OUTCOME_COLOURS[Outcome(outcome)]) / 255.0
    except ValueError:
        return '#ffffff'


def _outcome_label(outcome: str) -> str:
    if outcome in _EXTRA_LABELS:
        return _EXTRA_LABELS[outcome]
    try:
        return OUTCOME_LABELS[Outcome(outcome)]
    except ValueError:
        return outcome


def _runs(changes: Sequence[tuple[str, float]], t_end: float
          ) -> list[tuple[str, float, float]]:
    """``(label, start, width)`` of the runs that begin at ``changes`` (each to the next)."""
    out = [(label, start, changes[i + 1][1] - start)
           for i, (label, start) in enumerate(changes[:-1])]
    if changes:
        label, start = changes[-1]
        out.append((label, start, max(t_end - start, 0.0)))
    return out


class _Changes:
    """The changes ``(label, time (s))`` of a label along a finger's timeline, bounded."""

    def __init__(self) -> None:
        self.changes: list[tuple[str, float]] = []
        self.last: str | None = None
        self.thinned = False

    def feed(self, labels: list[str], t: np.ndarray) -> None:
        """Take the labels of the next rows and their times (s)."""
        if not labels:
            return
        first = np.array([labels[0] != self.last] if self.last is not None else [True])
        marks = np.concatenate([first, np.array(labels[1:], dtype=object)
                                != np.array(labels[:-1], dtype=object)])
        for i in np.flatnonzero(marks).tolist():
            self.changes.append((labels[i], float(t[i])))
            if len(self.changes) > MAX_CHANGES:
                self.changes = self.changes[::2]
                self.thinned = True
        self.last = labels[-1]


class _FingerTimeline:
    """What ``report.png`` draws of one finger's timeline (see :class:`ReportTimeline`)."""

    def __init__(self) -> None:
        self.rows = 0
        self.stride = 1
        self.kept: dict[str, list[np.ndarray]] = {c: [] for c in _SERIES}
        self.last: dict[str, np.ndarray] = {}
        self.outcomes, self.levels = _Changes(), _Changes()
        self.level_names: set[str] = set()

    def feed(self, columns: Mapping[str, np.ndarray]) -> None:
        """Take the finger's rows of a piece (all of the same finger)."""
        n = len(columns['stamp_s'])
        if not n:
            return
        j = self.rows + np.arange(n)
        keep = j % self.stride == 0
        for c in _SERIES:
            self.kept[c].append(np.asarray(columns[c], dtype=np.float64)[keep])
            self.last[c] = np.asarray(columns[c][-1:], dtype=np.float64)
        self.rows += n
        while sum(len(a) for a in self.kept['stamp_s']) > MAX_POINTS:
            self.stride *= 2
            for c in _SERIES:
                whole = np.concatenate(self.kept[c])
                self.kept[c] = [whole[::2]]
        t = np.asarray(columns['stamp_s'], dtype=np.float64)
        levels = list(columns['level'])
        self.outcomes.feed(list(columns['outcome']), t)
        self.levels.feed(levels, t)
        self.level_names.update(levels)

    def series(self) -> dict[str, np.ndarray]:
        """Return the rows kept, with the last row (always drawn), by column."""
        out = {c: np.concatenate(self.kept[c]) if self.kept[c] else np.zeros(0)
               for c in _SERIES}
        if self.rows and (self.rows - 1) % self.stride:
            out = {c: np.concatenate([out[c], self.last[c]]) for c in _SERIES}
        return out


class ReportTimeline:
    """The part of a replay's timeline that ``report.png`` draws, in bounded memory.

    A consumer of the replay's timeline columns
    (:class:`~grasp_state_monitor.replay.timeline.TimelineConsumer`): per finger, at most
    :data:`MAX_POINTS` rows of the path and time series and :data:`MAX_CHANGES` changes of
    outcome and level (see the module docstring).

    Args:
        fingers: The fingers drawn (rows of other fingers are not kept).
    """

    def __init__(self, fingers: Sequence[str]) -> None:
        self.fingers = {name: _FingerTimeline() for name in fingers}
        self.first_s: float | None = None

    def feed(self, columns: Mapping[str, np.ndarray]) -> None:
        """Take the next piece of the timeline (all fingers mixed)."""
        finger = np.asarray(columns['finger'], dtype=object)
        if self.first_s is None and len(finger):
            self.first_s = float(columns['stamp_s'][0])
        for name, kept in self.fingers.items():
            mine = np.flatnonzero(finger == name)
            if len(mine):
                kept.feed({c: columns[c][mine] for c in (*_SERIES, 'outcome', 'level')})

    def finish(self) -> None:
        """Nothing to complete: the figure is drawn by :func:`write_report`."""


@drawn_whole
def write_report(rows: Sequence[Sequence[Any] | Mapping[str, Any]] | ReportTimeline,
                 summary: Mapping[str, Any], planes: Mapping[str, GraspPlane],
                 path: str | os.PathLike[str], *, dpi: int = 80,
                 trajectories: int = 5) -> Path:
    """Draw ``report.png`` for a replayed bag.

    Args:
        rows: The timeline, all fingers mixed: rows (tuples in ``TIMELINE_COLUMNS`` order
            or mappings of column names, as read back from ``timeline.csv``), or what a
            :class:`ReportTimeline` kept of it.
        summary: The summary mapping (bag, start_s, end_s, error, fingers, grasps).
        planes: Grasp-state plane of each finger to draw.
        path: PNG file to write.
        dpi: Resolution (dots per inch) of the 16 x 6.8 inch panel row of each finger.
        trajectories: Contact trajectories drawn on each plane.

    Returns:
        The path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fingers = list(planes)
    timeline = rows
    if not isinstance(timeline, ReportTimeline):
        timeline = ReportTimeline(fingers)
        timeline.feed(row_columns(rows))   # type: ignore[arg-type]
    height = _ROW_IN * max(len(fingers), 1) + _TITLE_IN
    fig = Figure(figsize=(_WIDTH_IN, height), dpi=dpi)
    FigureCanvasAgg(fig)
    t0 = summary.get('start_s')
    t0 = float(t0) if t0 is not None else (
        timeline.first_s if timeline.first_s is not None else 0.0)
    t_end = summary.get('end_s')
    t_end = float(t_end) if t_end is not None else t0
    title = f"grasp-state replay of {summary.get('bag', '')}  (t = 0 at bag time {t0:.3f} s)"
    if summary.get('error'):
        title += f"\nERROR (results cover the part read): {str(summary['error'])[:160]}"
    fig.suptitle(title, fontsize=11, color='#a50f15' if summary.get('error') else 'k',
                 y=1.0 - 0.1 / height, va='top')
    finger_info = summary.get('fingers', {})
    grasps = summary.get('grasps') or []
    for fi, name in enumerate(fingers):
        top = 1.0 - (_TITLE_IN + fi * _ROW_IN) / height
        box = (top - _ROW_IN / height, _ROW_IN / height)
        _draw_finger(fig, box, name, timeline.fingers.get(name) or _FingerTimeline(),
                     planes[name], finger_info.get(name, {}),
                     [g for g in grasps if g.get('finger') == name], (t0, t_end),
                     trajectories)
    return write_png(fig, path)


def _axes(fig: Any, box: tuple[float, float]) -> tuple[Any, Any, Any, Any]:
    """Place the plane and the three time panels of one finger in its band ``box``.

    ``box`` is ``(bottom, height)`` in figure fractions; the plane's legend goes between
    the plane and the time panels.
    """
    bottom, h = box

    def at(y0: float, y1: float) -> tuple[float, float]:
        return bottom + y0 * h, (y1 - y0) * h

    left, y0, width, height = _PLANE_RECT
    b, hh = at(y0, y0 + height)
    ax_plane = fig.add_axes((left, b, width, hh))
    b, hh = at(0.66, 0.92)
    ax_ang = fig.add_axes((0.565, b, 0.415, hh))
    b, hh = at(0.38, 0.62)
    ax_f = fig.add_axes((0.565, b, 0.415, hh), sharex=ax_ang)
    b, hh = at(0.17, 0.34)
    ax_o = fig.add_axes((0.565, b, 0.415, hh), sharex=ax_ang)
    return ax_plane, ax_ang, ax_f, ax_o


def _draw_finger(fig: Any, box: tuple[float, float], name: str, mine: _FingerTimeline,
                 plane: GraspPlane, info: Mapping[str, Any],
                 grasps: Sequence[Mapping[str, Any]], span: tuple[float, float],
                 trajectories: int) -> None:
    """Draw the panels of one finger: its plane and grasp paths, and its time series."""
    t0, t_end = span
    ax_plane, ax_ang, ax_f, ax_o = _axes(fig, box)
    col = mine.series()
    t = col['stamp_s'] - t0
    image, limits = plane_image(plane, name, trajectories, int(fig.dpi))
    fig.figimage(image, 0, round(box[0] * fig.bbox.height), origin='upper', zorder=-1)
    ax_plane.set_axis_off()
    ax_plane.set_xlim(*limits[0])
    ax_plane.set_ylim(*limits[1])
    _draw_paths(ax_plane, col, grasps)
    _draw_series(ax_ang, ax_f, col, t)
    end = max(t_end - t0, float(t[-1]) if len(t) else 0.0)   # the last row is always kept
    _draw_bands(ax_o, mine, end, grasps, t0)
    _mark_grasps((ax_ang, ax_f, ax_o), grasps, t0)
    predicted = info.get('predicted_outcome')
    ax_ang.set_title(info.get('grasps_text') or f'predicted outcome: {predicted}', fontsize=9)
    if not math.isfinite(end) or end <= 0.0:
        end = 1.0
    ax_ang.set_xlim(0.0, end)


def plane_image(plane: GraspPlane, name: str, trajectories: int, dpi: int
                ) -> tuple[np.ndarray, Any]:
    """Return the pixels of a finger's plane panel, with its axes' limits; kept per process.

    The panel (:func:`~grasp_state_monitor.viz.plotting.plot_plane` with its labels, the
    finger's name and the legend of the grasps' marks) is drawn once per plane, name,
    number of trajectories and resolution, in a band of one finger's height, and its left
    part (:data:`_PLANE_PART` of the width) is returned as RGBA rows from the top, with
    ``((xmin, xmax), (ymin, ymax))`` of its axes.
    """
    key = (id(plane), name, trajectories, dpi)
    kept = _IMAGES.get(key)
    if kept is None or kept[0] is not plane:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(_WIDTH_IN, _ROW_IN), dpi=dpi)
        fig.patch.set_alpha(0.0)   # transparent around the panel: nothing of the rest hidden
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes(_PLANE_RECT)
        plot_plane(plane, ax, trajectories=trajectories)
        ax.set_title(f'finger {name}: ' + ax.get_title(), fontsize=9)
        _plane_legend(ax)
        canvas.draw()
        pixels = np.asarray(canvas.buffer_rgba())
        image = pixels[:, :round(_PLANE_PART * pixels.shape[1])].copy()
        if len(_IMAGES) >= _KEPT_IMAGES:
            _IMAGES.clear()
        kept = _IMAGES[key] = (plane, image, (ax.get_xlim(), ax.get_ylim()))
    return kept[1], kept[2]


def _grasp_of(t: np.ndarray, grasps: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """Index of the grasp each time (s) falls in (start to end, inclusive), -1 if none."""
    starts = np.array([float(g['start_s']) for g in grasps])
    ends = np.array([float(g['end_s']) for g in grasps])
    k = np.searchsorted(starts, t, side='right') - 1
    inside = (k >= 0) & (t <= ends[np.maximum(k, 0)] + 1e-12) if len(starts) else k >= 0
    return np.where(inside, k, -1)


def _draw_paths(ax: Any, col: Mapping[str, np.ndarray],
                grasps: Sequence[Mapping[str, Any]]) -> None:
    """Draw each grasp's path on the plane, its first and last states, its predicted end."""
    k2, th2 = col['k2_over_l2'], col['theta2_rad']
    which = _grasp_of(col['stamp_s'], grasps)
    on = np.isfinite(k2) & np.isfinite(th2) & (which >= 0)
    fk2, fth2 = col['final_k2_over_l2'], col['final_theta2_rad']
    for k, g in enumerate(grasps):
        idx = np.flatnonzero(on & (which == k))
        if not len(idx):
            continue
        colour = END_COLOURS.get(str(g['end']), 'k')
        ax.plot(k2[idx], th2[idx], color=colour, lw=1.2, alpha=0.85, zorder=9)
        ax.plot(k2[idx[0]], th2[idx[0]], 'o', ms=7, mfc='white', mec=colour, mew=1.5,
                zorder=11)
        ax.plot(k2[idx[-1]], th2[idx[-1]], 's', ms=7, mfc=colour, mec='k', mew=1.0,
                zorder=11)
        ends = idx[np.isfinite(fk2[idx]) & np.isfinite(fth2[idx])]
        if len(ends):
            ax.plot(fk2[ends[-1]], fth2[ends[-1]], 'X', ms=10, mfc='magenta', mec='k',
                    zorder=11)


def _plane_legend(ax: Any) -> None:
    """Extend the plane's legend with the grasps' colours and marks."""
    from matplotlib.lines import Line2D

    extra = [Line2D([], [], color=END_COLOURS[e], lw=2, label=f'grasp {_END_LABELS[e]}')
             for e in GRASP_ENDS]
    extra += [Line2D([], [], marker='o', ls='none', mfc='white', mec='k',
                     label="a grasp's first state"),
              Line2D([], [], marker='s', ls='none', mfc='0.5', mec='k',
                     label="a grasp's last state"),
              Line2D([], [], marker='X', ls='none', mfc='magenta', mec='k',
                     label="a grasp's last predicted end")]
    legend = ax.get_legend()
    handles = [*(legend.legend_handles if legend is not None else []), *extra]
    if legend is not None:
        legend.remove()
    ax.legend(handles=handles, labels=[h.get_label() for h in handles], loc='upper left',
              bbox_to_anchor=(1.09, 1.0), fontsize=7, framealpha=0.95)


def _draw_series(ax_ang: Any, ax_f: Any, col: Mapping[str, np.ndarray], t: np.ndarray) -> None:
    """Draw theta2 (rad) and k2/l2, and the contact forces f1, f2 (N), against time (s)."""
    ax_ang.plot(t, col['theta2_rad'], color='#08519c', lw=1.2, label='theta2 (rad)')
    ax_ang.plot(t, col['k2_over_l2'], color='#e6550d', lw=1.2, label='k2 / l2')
    ax_ang.set_ylabel('theta2 (rad), k2/l2')
    ax_ang.legend(loc='upper left', fontsize=8)
    ax_ang.grid(alpha=0.3)
    ax_f.plot(t, col['f1_N'], color='#756bb1', lw=1.2, label='f1 (N)')
    ax_f.plot(t, col['f2_N'], color='#31a354', lw=1.2, label='f2 (N)')
    ax_f.axhline(0.0, color='k', lw=0.6)
    ax_f.set_ylabel('contact force (N)')
    ax_f.legend(loc='upper left', fontsize=8)
    ax_f.grid(alpha=0.3)


def _draw_bands(ax_o: Any, mine: _FingerTimeline, end: float,
                grasps: Sequence[Mapping[str, Any]], t0: float) -> None:
    """Draw the grasp, outcome and level bands, with their legend."""
    from matplotlib.patches import Patch

    seen: dict[str, Any] = {}
    runs = _runs([(o, t - t0) for o, t in mine.outcomes.changes], end)
    for label, _, _ in runs:
        seen.setdefault(label, _outcome_colour(label))
    # One collection per band: a call per run costs a collection and an autoscale each.
    ax_o.broken_barh([(a, w) for _, a, w in runs], (1.1, 0.8),
                     facecolors=[seen[label] for label, _, _ in runs], edgecolors='none')
    runs = _runs([(lv, t - t0) for lv, t in mine.levels.changes], end)
    ax_o.broken_barh([(a, w) for _, a, w in runs], (0.1, 0.8),
                     facecolors=[_LEVEL_COLOURS.get(label, '#ffffff') for label, _, _ in runs],
                     edgecolors='none')
    bars = [(float(g['start_s']) - t0, float(g['end_s']) - float(g['start_s'])) for g in grasps]
    ax_o.broken_barh(bars, (2.1, 0.8), facecolors=[END_COLOURS.get(str(g['end']), 'k')
                                                   for g in grasps], edgecolors='k',
                     linewidth=0.4)
    ax_o.set_yticks([0.5, 1.5, 2.5], ['level', 'outcome', 'grasps'])
    ax_o.set_ylim(0.0, 3.0)
    thinned = mine.outcomes.thinned or mine.levels.thinned
    ax_o.set_xlabel('time since bag start (s)' + ('  (bands thinned: too many changes to '
                                                  'draw each)' if thinned else ''))
    handles = [Patch(color=c, label=_outcome_label(o)) for o, c in seen.items()]
    handles += [Patch(color=_LEVEL_COLOURS[lv], label=f'level {lv}')
                for lv in _LEVEL_COLOURS if lv in mine.level_names]
    ax_o.legend(handles=handles, loc='upper center', bbox_to_anchor=(0.5, -0.45),
                ncol=5, fontsize=7, framealpha=0.95)


def _mark_grasps(axes: Sequence[Any], grasps: Sequence[Mapping[str, Any]], t0: float) -> None:
    """Mark each grasp's first loss warning (red dashed) and each loss (black) on ``axes``."""
    warned = [float(g['first_warning_s']) - t0 for g in grasps
              if g.get('first_warning_s') is not None]
    lost = [float(g['end_s']) - t0 for g in grasps if g.get('end') in LOSS_ENDS]
    for ax in axes:
        if warned:
            ax.vlines(warned, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors='#de2d26',
                      linestyles='--', lw=1.1)
        if lost:
            ax.vlines(lost, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors='k',
                      lw=1.3)
