"""The timeline of a replay in pieces: what consumes it, and ``timeline.csv`` written as it grows.

A replay hands its finger reports on in pieces, each as columns
(:func:`~grasp_state_monitor.supervision.fields.timeline_columns`: one array per
:data:`~grasp_state_monitor.supervision.fields.TIMELINE_COLUMNS` name, one entry per report,
all fingers mixed in timeline order), to a list of :class:`TimelineConsumer` objects:
``feed(columns)`` for every piece, then ``finish()`` once at the end. A consumer keeps what
it needs across pieces, so that the memory of a replay is set by the piece, not by the bag;
its results must not depend on where the pieces are cut (the replay cuts them where it
likes: every few thousand reports, and elsewhere after a fallback). The consumers here:

* :class:`TimelineWriter`: ``timeline.csv``, appended piece by piece, byte for byte the file
  that :func:`write_timeline` writes of the same rows;
* :class:`~grasp_state_monitor.viz.report.ReportTimeline`: the bounded sample of the
  timeline that ``report.png`` is drawn from.

Every replay also cuts the same pieces into grasps
(:class:`~grasp_state_monitor.supervision.grasps.GraspSegmenter`, fed by
:class:`~grasp_state_monitor.replay.bag_replay.BagReplay` itself, since the summary's loss
fields come from the grasps).

Cells: numbers in full precision (``repr``: ``nan``, ``inf``), flags ``1``/``0``, the level
by name, texts quoted as :mod:`csv` quotes them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import csv
import io
import os
from pathlib import Path
from typing import Any, Protocol

from grasp_state_monitor.supervision.fields import (
    FLAG,
    NUMBER,
    parse_timeline_cell,
    row_columns,
    TIMELINE_COLUMNS,
    timeline_kind,
)
import numpy as np

__all__ = ['TimelineConsumer', 'TimelineWriter', 'csv_text', 'read_timeline', 'write_timeline']

#: Timeline columns as the replay hands them on: one array per column name.
Columns = Mapping[str, np.ndarray]


class TimelineConsumer(Protocol):
    """What takes a replay's timeline piece by piece (see the module docstring)."""

    def feed(self, columns: Columns) -> None:
        """Take the next piece of the timeline, as columns (possibly of no rows)."""

    def finish(self) -> None:
        """Complete the consumer's results: the timeline has ended."""


def _quoted(text: str) -> str:
    """Return a text cell as :mod:`csv` writes it in a row of several cells."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator='\n').writerow([text, ''])
    return buf.getvalue()[:-2]


def _number_cells(values: np.ndarray) -> list[str]:
    """Return ``repr`` of each float; a column of few distinct values formats each once.

    Values are told apart by their bits, so that ``-0.0`` stays ``-0.0``.
    """
    if len(values) > 64:
        bits = np.ascontiguousarray(values, dtype=np.float64).view(np.int64)
        order = np.argsort(bits, kind='stable')
        ranked = bits[order]
        first = np.ones(len(ranked), dtype=bool)
        first[1:] = ranked[1:] != ranked[:-1]
        distinct = ranked[first]
        if 2 * len(distinct) < len(values):   # each position's value, by its rank
            inverse = np.empty(len(values), dtype=np.int64)
            inverse[order] = np.cumsum(first) - 1
            cells = np.array(list(map(repr, distinct.view(np.float64).tolist())), dtype=object)
            out: list[str] = cells[inverse].tolist()
            return out
    return list(map(repr, np.asarray(values, dtype=np.float64).tolist()))


def _column_cells(column: str, values: np.ndarray, quoted: dict[str, str]) -> list[str]:
    """Return the CSV cells of one column (``quoted``: the texts quoted so far)."""
    kind = timeline_kind(column)
    if kind == NUMBER:
        return _number_cells(values)
    if kind == FLAG:
        out: list[str] = np.where(np.asarray(values, dtype=bool), '1', '0').tolist()
        return out
    cells = []
    for text in np.asarray(values, dtype=object).tolist():
        cell = quoted.get(text)
        if cell is None:
            cell = quoted[text] = _quoted(str(text))
        cells.append(cell)
    return cells


def csv_text(columns: Columns, quoted: dict[str, str] | None = None) -> str:
    """Return the CSV lines (no header, each ending in a newline) of a piece of the timeline.

    Args:
        columns: The piece, by :data:`TIMELINE_COLUMNS` name (as
            :func:`~grasp_state_monitor.supervision.fields.timeline_columns` gives it).
        quoted: The texts already quoted (kept from piece to piece by a writer).
    """
    quoted = {} if quoted is None else quoted
    cells = [_column_cells(c, columns[c], quoted) for c in TIMELINE_COLUMNS]
    if not cells[0]:
        return ''
    return '\n'.join(map(','.join, zip(*cells, strict=True))) + '\n'


def _header() -> str:
    """Return the header line of ``timeline.csv``."""
    return ','.join(map(_quoted, TIMELINE_COLUMNS)) + '\n'


class TimelineWriter:
    """Write ``timeline.csv`` piece by piece (a :class:`TimelineConsumer`).

    The file is created with its header at once (and its directory if needed); each piece
    is appended as it comes, so nothing of the timeline is held beyond a piece. A file that
    cannot be written does not stop the replay: :attr:`error` says why, and nothing more is
    written.

    Args:
        path: The CSV file (replaced if it exists).

    Attributes:
        path: The file.
        rows: Rows written.
        error: The :class:`OSError` that stopped the writing, None if none did.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.rows = 0
        self.error: OSError | None = None
        self._quoted: dict[str, str] = {}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(_header(), encoding='utf-8')
        except OSError as exc:
            self.error = exc

    def feed(self, columns: Columns) -> None:
        """Append a piece of the timeline to the file."""
        if self.error is not None:
            return
        text = csv_text(columns, self._quoted)
        if len(self._quoted) > 4096:     # a bound on memory: messages with numbers in them
            self._quoted.clear()
        try:
            with self.path.open('a', encoding='utf-8') as fh:
                fh.write(text)
        except OSError as exc:
            self.error = exc
            return
        self.rows += len(columns[TIMELINE_COLUMNS[0]])

    def finish(self) -> None:
        """Nothing left to write (each piece was written when fed)."""


def write_timeline(rows: Sequence[Sequence[Any]], path: str | os.PathLike[str]) -> Path:
    """Write timeline rows as CSV with the :data:`TIMELINE_COLUMNS` header.

    Floats are written in full precision (``nan``, ``inf`` for missing and unbounded).
    The same file as a :class:`TimelineWriter` fed the same rows, in any pieces.

    Raises:
        OSError: if the file cannot be written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(_header() + csv_text(row_columns(rows)), encoding='utf-8')
    return path


def read_timeline(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a ``timeline.csv`` back by column name: numbers as floats, flags as bools, text.

    See :func:`~grasp_state_monitor.supervision.fields.parse_timeline_cell`.
    """
    with open(path, encoding='utf-8', newline='') as fh:
        return [{key: parse_timeline_cell(key, value) for key, value in row.items()}
                for row in csv.DictReader(fh)]
