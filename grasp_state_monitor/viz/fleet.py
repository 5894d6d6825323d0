"""The fleet figure: outcomes, lead times and late or missing warnings over many bags.

Drawn from the rows of ``fleet.csv`` (plain text cells, see
:data:`grasp_state_monitor.replay.fleet.FLEET_COLUMNS`), so that the figure says exactly what
the table says. Lead times in s.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
import os
from pathlib import Path
from typing import Any

__all__ = ['MAX_LISTED', 'write_fleet_figure']

#: Bags with a late or missing warning listed by name on the figure (the rest are counted).
MAX_LISTED = 12


def _outcomes(ax: Any, rows: Sequence[Mapping[str, str]]) -> None:
    counts = Counter(row['predicted_outcome'] or '(no grasp state)' for row in rows
                     if row['finger'])
    names = sorted(counts, key=lambda name: (-counts[name], name))
    ax.barh(range(len(names)), [counts[n] for n in names], color='tab:blue')
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel('fingers (bag x finger)')
    ax.set_title('predicted outcome')


def _lead_times(ax: Any, rows: Sequence[Mapping[str, str]]) -> None:
    leads = [float(row['lead_time_s']) for row in rows if row['lead_time_s']]
    if leads:
        ax.hist(leads, bins=min(30, max(5, len(leads) // 2)), color='tab:green')
        ax.axvline(0.0, color='tab:red', lw=1)
    else:
        ax.text(0.5, 0.5, 'no warned contact loss', ha='center', va='center',
                transform=ax.transAxes)
    ax.set_xlabel('lead time: contact loss - first warning (s)')
    ax.set_ylabel('fingers')
    ax.set_title(f'lead times ({len(leads)} warned losses)')


def _late_list(ax: Any, rows: Sequence[Mapping[str, str]],
               late_or_missing: Callable[[Mapping[str, str]], str | None]) -> None:
    late = [(row, why) for row in rows if (why := late_or_missing(row))]
    lines = [f"{why:8s} {row['bag']} ({row['finger']})" for row, why in late[:MAX_LISTED]]
    if len(late) > MAX_LISTED:
        lines.append(f'... and {len(late) - MAX_LISTED} more (see fleet.csv)')
    errors = sum(1 for row in rows if row['error'])
    head = f'late or missing warnings: {len(late)}; bags with errors: {errors}'
    ax.text(0.0, 1.0, '\n'.join([head, *lines]) if lines else head + '\n(none late)',
            va='top', ha='left', family='monospace', fontsize=8, transform=ax.transAxes)
    ax.set_axis_off()


def write_fleet_figure(rows: Sequence[Mapping[str, str]], path: str | os.PathLike[str],
                       late_or_missing: Callable[[Mapping[str, str]], str | None]) -> Path:
    """Draw ``fleet.png``: outcome counts, the lead-time histogram, the late bags listed.

    Args:
        rows: Rows of ``fleet.csv`` (text cells).
        path: PNG file to write.
        late_or_missing: The rule that says why a row's warning was late or missing
            (:func:`grasp_state_monitor.replay.fleet.late_or_missing`).

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.5), layout='constrained')
    axes = fig.subplots(1, 3, width_ratios=(1.0, 1.0, 1.2))
    _outcomes(axes[0], rows)
    _lead_times(axes[1], rows)
    _late_list(axes[2], rows, late_or_missing)
    bags = len({row['bag'] for row in rows})
    fig.suptitle(f'{bags} bags, {sum(1 for r in rows if r["finger"])} fingers')
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    return out
