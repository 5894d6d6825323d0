"""The replay figure ``report.png``: the grasp state's path on the plane, and its time series.

One row of panels per finger:

* left: the finger's grasp-state plane (:func:`~grasp_state_monitor.viz.plotting.plot_plane`)
  with the observed grasp state (k2/l2, theta2) drawn over it as a path coloured by bag
  time, its start and end marked, and the last predicted end (final k2/l2, theta2);
* right, on one time axis in seconds since the bag's first message: theta2 (rad) and k2/l2;
  the contact forces f1 and f2 (N); the predicted outcome and the level as coloured bands,
  with the first loss warning and the observed contact loss marked.

matplotlib is imported only here (Agg canvas, no pyplot state). Input: the timeline, and
the summary mapping of
:meth:`~grasp_state_monitor.replay.bag_replay.ReplayResult.summary`. The timeline is read
by column name, as rows of :data:`~grasp_state_monitor.supervision.fields.TIMELINE_COLUMNS`
or, in bounded memory, piece by piece as a replay makes it (:class:`ReportTimeline`, a
consumer of the replay's timeline columns): the figure keeps, per finger, at most
:data:`MAX_POINTS` rows of the path and time series (every ``stride``-th row, the stride a
power of two, and the last row: a long timeline is drawn from a decimated path) and every
change of outcome and level for the bands (at most :data:`MAX_CHANGES`; beyond, every
second change is dropped and the figure says the bands are thinned). The figure does not
depend on where the timeline was cut into pieces.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import math
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane import GraspPlane
from grasp_state_monitor.supervision.fields import row_columns
from grasp_state_monitor.viz.plotting import OUTCOME_COLOURS, OUTCOME_LABELS, plot_plane
import numpy as np

__all__ = ['MAX_CHANGES', 'MAX_POINTS', 'ReportTimeline', 'write_report']

#: Largest number of timeline points drawn per finger (longer timelines are decimated).
MAX_POINTS = 4000
#: Largest number of changes of outcome (and of level) kept per finger for the bands.
MAX_CHANGES = 20000
#: The columns of the path and time series.
_SERIES = ('stamp_s', 'k2_over_l2', 'theta2_rad', 'f1_N', 'f2_N', 'final_k2_over_l2',
           'final_theta2_rad')

_LEVEL_COLOURS = {'OK': '#31a354', 'WARN': '#fdae6b', 'ERROR': '#de2d26', 'STALE': '#bdbdbd'}
_EXTRA_COLOURS = {'NO_CONTACT': '#f0f0f0', 'STALE': '#d9d9d9'}
_EXTRA_LABELS = {'NO_CONTACT': 'no distal contact', 'STALE': 'stale inputs'}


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


def write_report(rows: Sequence[Sequence[Any] | Mapping[str, Any]] | ReportTimeline,
                 summary: Mapping[str, Any], planes: Mapping[str, GraspPlane],
                 path: str | os.PathLike[str], *, dpi: int = 80,
                 trajectories: int = 5) -> Path:
    """Draw ``report.png`` for a replayed bag.

    Args:
        rows: The timeline, all fingers mixed: rows (tuples in ``TIMELINE_COLUMNS`` order
            or mappings of column names, as read back from ``timeline.csv``), or what a
            :class:`ReportTimeline` kept of it.
        summary: The summary mapping (bag, start_s, error, fingers with their events).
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
    fig = Figure(figsize=(16.0, 6.8 * max(len(fingers), 1) + 0.4), dpi=dpi,
                 layout='constrained')
    FigureCanvasAgg(fig)
    t0 = summary.get('start_s')
    t0 = float(t0) if t0 is not None else (
        timeline.first_s if timeline.first_s is not None else 0.0)
    t_end = summary.get('end_s')
    t_end = float(t_end) if t_end is not None else t0
    title = f"grasp-state replay of {summary.get('bag', '')}  (t = 0 at bag time {t0:.3f} s)"
    if summary.get('error'):
        title += f"\nERROR (results cover the part read): {str(summary['error'])[:160]}"
    fig.suptitle(title, fontsize=11, color='#a50f15' if summary.get('error') else 'k')
    outer = fig.add_gridspec(len(fingers) or 1, 1)
    finger_info = summary.get('fingers', {})
    for fi, name in enumerate(fingers):
        mine = timeline.fingers.get(name) or _FingerTimeline()
        _draw_finger(fig, outer[fi], name, mine, planes[name], finger_info.get(name, {}),
                     (t0, t_end), trajectories)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(os.fspath(path), format='png')
    return path


def _draw_finger(fig: Any, cell: Any, name: str, mine: _FingerTimeline, plane: GraspPlane,
                 info: Mapping[str, Any], span: tuple[float, float], trajectories: int) -> None:
    """Draw the panel row of one finger: its plane and path, and its time series."""
    t0, t_end = span
    grid = cell.subgridspec(3, 2, width_ratios=[1.3, 1.0], height_ratios=[1, 1, 0.5])
    ax_plane = fig.add_subplot(grid[:, 0])
    ax_ang = fig.add_subplot(grid[0, 1])
    ax_f = fig.add_subplot(grid[1, 1], sharex=ax_ang)
    ax_o = fig.add_subplot(grid[2, 1], sharex=ax_ang)
    col = mine.series()
    t = col['stamp_s'] - t0
    plot_plane(plane, ax_plane, trajectories=trajectories)
    _draw_path(fig, ax_plane, col, t)
    ax_plane.set_title(f'finger {name}: ' + ax_plane.get_title(), fontsize=9)
    _draw_series(ax_ang, ax_f, col, t)
    end = max(t_end - t0, float(t[-1]) if len(t) else 0.0)
    _draw_bands(ax_o, (ax_ang, ax_f, ax_o), mine, end, info, t0)
    if not math.isfinite(end) or end <= 0.0:
        end = 1.0
    ax_ang.set_xlim(0.0, end)


def _draw_path(fig: Any, ax: Any, col: Mapping[str, np.ndarray], t: np.ndarray) -> None:
    """Draw the observed grasp state's path on the plane, its ends and the last prediction."""
    from matplotlib.lines import Line2D

    k2, th2 = col['k2_over_l2'], col['theta2_rad']
    on = np.isfinite(k2) & np.isfinite(th2)
    if not on.any():
        return
    ax.plot(k2[on], th2[on], color='k', lw=0.8, alpha=0.6, zorder=9)
    pts = ax.scatter(k2[on], th2[on], c=t[on], cmap='viridis', s=10, zorder=10,
                     edgecolors='none')
    cbar = fig.colorbar(pts, ax=ax, location='bottom', shrink=0.6, pad=0.01, aspect=40)
    cbar.set_label('time since bag start (s)', fontsize=8)
    first, last = np.nonzero(on)[0][[0, -1]]
    ax.plot(k2[first], th2[first], 'o', ms=9, mfc='white', mec='k', mew=1.5, zorder=11)
    ax.plot(k2[last], th2[last], 's', ms=9, mfc='yellow', mec='k', mew=1.5, zorder=11)
    extra = [Line2D([], [], marker='o', ls='none', mfc='white', mec='k',
                    label='first grasp state'),
             Line2D([], [], marker='s', ls='none', mfc='yellow', mec='k',
                    label='last grasp state')]
    fk2, fth2 = col['final_k2_over_l2'], col['final_theta2_rad']
    fin = np.isfinite(fk2) & np.isfinite(fth2)
    if fin.any():
        j = np.nonzero(fin)[0][-1]
        ax.plot(fk2[j], fth2[j], 'X', ms=11, mfc='magenta', mec='k', zorder=11)
        extra.append(Line2D([], [], marker='X', ls='none', mfc='magenta', mec='k',
                            label='last predicted end'))
    legend = ax.get_legend()
    if legend is not None:
        handles = [*legend.legend_handles, *extra]
        labels = [h.get_label() for h in handles]
        legend.remove()
        ax.legend(handles=handles, labels=labels, loc='upper left',
                  bbox_to_anchor=(1.09, 1.0), fontsize=7, framealpha=0.95)


def _draw_series(ax_ang: Any, ax_f: Any, col: Mapping[str, np.ndarray], t: np.ndarray) -> None:
    """Draw theta2 (rad) and k2/l2, and the contact forces f1, f2 (N), against time (s)."""
    ax_ang.plot(t, col['theta2_rad'], color='#08519c', lw=1.2, label='theta2 (rad)')
    ax_ang.plot(t, col['k2_over_l2'], color='#e6550d', lw=1.2, label='k2 / l2')
    ax_ang.set_ylabel('theta2 (rad), k2/l2')
    ax_ang.legend(loc='best', fontsize=8)
    ax_ang.grid(alpha=0.3)
    ax_f.plot(t, col['f1_N'], color='#756bb1', lw=1.2, label='f1 (N)')
    ax_f.plot(t, col['f2_N'], color='#31a354', lw=1.2, label='f2 (N)')
    ax_f.axhline(0.0, color='k', lw=0.6)
    ax_f.set_ylabel('contact force (N)')
    ax_f.legend(loc='best', fontsize=8)
    ax_f.grid(alpha=0.3)


def _draw_bands(ax_o: Any, axes: Sequence[Any], mine: _FingerTimeline, end: float,
                info: Mapping[str, Any], t0: float) -> None:
    """Draw the outcome and level bands, and mark the first warning and the contact loss."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    seen: dict[str, Any] = {}
    for label, start, width in _runs([(o, t - t0) for o, t in mine.outcomes.changes], end):
        c = _outcome_colour(label)
        ax_o.broken_barh([(start, width)], (1.1, 0.8), facecolors=c, edgecolors='none')
        seen.setdefault(label, c)
    for label, start, width in _runs([(lv, t - t0) for lv, t in mine.levels.changes], end):
        ax_o.broken_barh([(start, width)], (0.1, 0.8),
                         facecolors=_LEVEL_COLOURS.get(label, '#ffffff'), edgecolors='none')
    marks = []
    for value, colour, text in ((info.get('first_warning_s'), '#de2d26', 'first loss warning'),
                                (info.get('contact_loss_s'), 'k', 'contact lost (observed)')):
        if value is not None:
            for ax in axes:
                ax.axvline(float(value) - t0, color=colour, lw=1.3, ls='--')
            marks.append(Line2D([], [], color=colour, ls='--', label=text))
    ax_o.set_yticks([0.5, 1.5], ['level', 'outcome'])
    ax_o.set_ylim(0.0, 2.0)
    thinned = mine.outcomes.thinned or mine.levels.thinned
    ax_o.set_xlabel('time since bag start (s)' + ('  (bands thinned: too many changes to '
                                                  'draw each)' if thinned else ''))
    lead = info.get('lead_time_s')
    ax_o.set_title(f"predicted outcome: {info.get('predicted_outcome')}"
                   + (f';  lead time {lead:.3f} s' if lead is not None else ''), fontsize=9)
    handles = [Patch(color=c, label=_outcome_label(o)) for o, c in seen.items()]
    handles += [Patch(color=_LEVEL_COLOURS[lv], label=f'level {lv}')
                for lv in _LEVEL_COLOURS if lv in mine.level_names]
    ax_o.legend(handles=handles + marks, loc='upper center', bbox_to_anchor=(0.5, -0.55),
                ncol=4, fontsize=7, framealpha=0.95)
