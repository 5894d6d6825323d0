"""The fleet figure: how the grasps ended, warned against lost, lead times, late or missing.

Drawn from the rows of ``fleet.csv`` (plain text cells, see
:data:`grasp_state_monitor.replay.fleet.FLEET_COLUMNS`) and the grasps of every bag
(``(end, warned, lead_time_s)``, :func:`grasp_state_monitor.replay.fleet.fleet_grasps`), so
that the figure says what the tables say. Four panels:

* the grasps by their end (released, lost at the tip, lost by separation, held to the
  bag's end);
* the confusion of warned against lost: warned losses, missed losses, false alarms (warned,
  not lost) and quiet grasps that were not lost;
* the histogram of the warned losses' lead times (s);
* the bags whose first lost grasp was not warned in time, listed by name.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.conventions import GRASP_ENDS, LOSS_ENDS
from grasp_state_monitor.viz.figure_file import drawn_whole, write_png

__all__ = ['MAX_LISTED', 'write_fleet_figure']

#: Bags with a late or missing warning listed by name on the figure (the rest are counted).
MAX_LISTED = 12
#: One grasp of the fleet: ``(end, warned, lead_time_s)``.
FleetGrasp = tuple[str, bool, 'float | None']

_END_LABELS = {'released': 'released', 'lost_tip': 'lost at the tip',
               'lost_separated': 'lost by separation', 'bag_end': "held to the bag's end"}
_END_COLOURS = {'released': 'tab:green', 'lost_tip': 'tab:red', 'lost_separated': 'tab:purple',
                'bag_end': 'tab:gray'}


def _ends(ax: Any, grasps: Sequence[FleetGrasp]) -> None:
    counts = Counter(end for end, _, _ in grasps)
    ax.barh(range(len(GRASP_ENDS)), [counts.get(e, 0) for e in GRASP_ENDS],
            color=[_END_COLOURS[e] for e in GRASP_ENDS])
    ax.set_yticks(range(len(GRASP_ENDS)), [_END_LABELS[e] for e in GRASP_ENDS], fontsize=8)
    ax.invert_yaxis()
    for i, e in enumerate(GRASP_ENDS):
        ax.text(counts.get(e, 0), i, f' {counts.get(e, 0)}', va='center', fontsize=8)
    ax.set_xlabel('grasps')
    ax.set_title(f'{len(grasps)} grasps by their end')


def _confusion(ax: Any, grasps: Sequence[FleetGrasp]) -> None:
    """Draw the 2 x 2 table of warned (columns) against lost (rows)."""
    cells = [[0, 0], [0, 0]]
    for end, warned, _ in grasps:
        cells[0 if end in LOSS_ENDS else 1][0 if warned else 1] += 1
    names = [['warned losses', 'missed losses'], ['false alarms', 'quiet, not lost']]
    good = [[True, False], [False, True]]
    ax.imshow([[0.25 if good[r][c] else 0.75 for c in range(2)] for r in range(2)],
              cmap='RdYlGn_r', vmin=0.0, vmax=1.0)
    for r in range(2):
        for c in range(2):
            ax.text(c, r, f'{cells[r][c]}\n{names[r][c]}', ha='center', va='center',
                    fontsize=9)
    ax.set_xticks([0, 1], ['warned', 'not warned'], fontsize=8)
    ax.set_yticks([0, 1], ['lost', 'not lost'], fontsize=8)
    ax.set_title('loss warnings against losses (grasps)')


def _lead_times(ax: Any, grasps: Sequence[FleetGrasp]) -> None:
    leads = [lead for end, warned, lead in grasps if end in LOSS_ENDS and lead is not None]
    if leads:
        ax.hist(leads, bins=min(30, max(5, len(leads) // 2)), color='tab:green')
        ax.axvline(0.0, color='tab:red', lw=1)
    else:
        ax.text(0.5, 0.5, 'no warned loss', ha='center', va='center', transform=ax.transAxes)
    ax.set_xlabel('lead time: end of the lost grasp - its first warning (s)')
    ax.set_ylabel('grasps')
    ax.set_title(f'lead times ({len(leads)} warned losses)')


def _late_list(ax: Any, rows: Sequence[Mapping[str, str]],
               late_or_missing: Callable[[Mapping[str, str]], str | None]) -> None:
    late = [(row, why) for row in rows if (why := late_or_missing(row))]
    lines = [f"{why:8s} {row['bag']} ({row['finger']})" for row, why in late[:MAX_LISTED]]
    if len(late) > MAX_LISTED:
        lines.append(f'... and {len(late) - MAX_LISTED} more (see fleet.csv)')
    errors = sum(1 for row in rows if row['error'])
    head = f'first losses late or missed: {len(late)}; bags with errors: {errors}'
    ax.text(0.0, 1.0, '\n'.join([head, *lines]) if lines else head + '\n(none late)',
            va='top', ha='left', family='monospace', fontsize=8, transform=ax.transAxes)
    ax.set_axis_off()


@drawn_whole
def write_fleet_figure(rows: Sequence[Mapping[str, str]], path: str | os.PathLike[str],
                       late_or_missing: Callable[[Mapping[str, str]], str | None],
                       grasps: Sequence[FleetGrasp] = ()) -> Path:
    """Draw ``fleet.png`` (module docstring).

    Args:
        rows: Rows of ``fleet.csv`` (text cells).
        path: PNG file to write.
        late_or_missing: The rule that says why a row's warning was late or missing
            (:func:`grasp_state_monitor.replay.fleet.late_or_missing`).
        grasps: Every grasp of the fleet, ``(end, warned, lead_time_s)``.

    Returns:
        The path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(16, 4.5), layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 4, width_ratios=(1.0, 0.8, 1.0, 1.2))
    _ends(axes[0], grasps)
    _confusion(axes[1], grasps)
    _lead_times(axes[2], grasps)
    _late_list(axes[3], rows, late_or_missing)
    bags = len({row['bag'] for row in rows})
    fig.suptitle(f'{bags} bags, {sum(1 for r in rows if r["finger"])} fingers, '
                 f'{len(grasps)} grasps')
    return write_png(fig, path, dpi=90)
