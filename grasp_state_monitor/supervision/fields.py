"""One table of the fields of a finger report, and the three forms generated from it.

A :class:`~grasp_state_monitor.supervision.report.FingerReport` is written out as

* the diagnostic key-values of its status (:func:`report_key_values`, units in the key
  names: ``theta2 (rad)``), read back by key through :data:`DIAGNOSTIC_KEYS`;
* the ``grasp_state`` Float64MultiArray (:func:`grasp_state_vector`, field order
  :data:`GRASP_STATE_LABEL`);
* a row of the replay's ``timeline.csv`` (:func:`timeline_row`, columns
  :data:`TIMELINE_COLUMNS`, units as suffixes: ``theta2_rad``), read back by column name
  (:func:`timeline_value`, :func:`parse_timeline_cell`); many rows at once as columns
  (:func:`timeline_columns`, the pieces of a streamed replay).

All three come from :data:`REPORT_FIELDS`: adding a field to a form is one row (or one
argument of a row) there. The key-values follow the table's order; the ``grasp_state`` array
and the timeline are published interfaces whose orders are fixed, so each of their fields
states its position (checked when this module is imported).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from operator import attrgetter, itemgetter
from typing import Any

from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.report import FingerReport, Status
import numpy as np

__all__ = [
    'CODE',
    'DIAGNOSTIC_KEYS',
    'FLAG',
    'GRASP_STATE_FIELDS',
    'GRASP_STATE_LABEL',
    'GRASP_STATE_SIZE',
    'LEVEL',
    'NUMBER',
    'REPORT_FIELDS',
    'TEXT',
    'TIMELINE_COLUMNS',
    'ReportField',
    'finger_status',
    'grasp_state_vector',
    'parse_timeline_cell',
    'report_key_values',
    'row_columns',
    'timeline_columns',
    'timeline_kind',
    'timeline_row',
    'timeline_value',
]

#: Kinds of field: how each form writes the value.
NUMBER = 'number'   # a float: key '%.4g' (or the field's format); CSV full precision
TEXT = 'text'       # a str, written as is
FLAG = 'flag'       # a bool: key 'true'/'false'; CSV 1/0; grasp_state 1.0/0.0
LEVEL = 'level'     # a Level: CSV its name ('OK', 'WARN', 'ERROR', 'STALE')
CODE = 'code'       # an int: grasp_state as a float


@dataclass(frozen=True)
class ReportField:
    """One field of a finger report and where it goes.

    Attributes:
        attr: The :class:`FingerReport` attribute (or property).
        kind: :data:`NUMBER`, :data:`TEXT`, :data:`FLAG`, :data:`LEVEL` or :data:`CODE`.
        key: Diagnostic key, unit in the name ('' = not in the diagnostics).
        column: Timeline CSV column, unit as a suffix ('' = not in the timeline).
        column_index: Position of ``column`` in the timeline.
        state_index: Position in the ``grasp_state`` array (None = not in it); the array's
            label names it by ``attr``.
        fmt: Format spec of a :data:`NUMBER` in the key-values.
    """

    attr: str
    kind: str
    key: str = ''
    column: str = ''
    column_index: int | None = None
    state_index: int | None = None
    fmt: str = '.4g'


_F = ReportField

#: Every field written out, in the order of the diagnostic key-values.
REPORT_FIELDS: tuple[ReportField, ...] = (
    _F('now_s', NUMBER, column='stamp_s', column_index=0),
    _F('finger', TEXT, column='finger', column_index=1),
    _F('level', LEVEL, column='level', column_index=2),
    _F('outcome', TEXT, 'outcome', 'outcome', 3),
    _F('k2_over_l2', NUMBER, 'k2_over_l2', 'k2_over_l2', 4, 0),
    _F('theta2', NUMBER, 'theta2 (rad)', 'theta2_rad', 5, 1),
    _F('f1', NUMBER, 'f1 (N)', 'f1_N', 6, 2),
    _F('f2', NUMBER, 'f2 (N)', 'f2_N', 7, 3),
    _F('time_to_event', NUMBER, 'time_to_event (s)', 'time_to_event_s', 12, 4),
    _F('final_k2_over_l2', NUMBER, 'final_k2_over_l2', 'final_k2_over_l2', 10, 5),
    _F('final_theta2', NUMBER, 'final_theta2 (rad)', 'final_theta2_rad', 11, 6),
    _F('travel', NUMBER, 'travel (rad)'),
    _F('theta1_rate', NUMBER, 'theta1_rate (rad/s)'),
    _F('contacts', TEXT, 'contacts'),
    _F('proximal_contact_age', NUMBER, 'proximal_contact_age (s)', 'proximal_contact_age_s',
       16),
    _F('distal_contact_age', NUMBER, 'distal_contact_age (s)', 'distal_contact_age_s', 17),
    _F('proximal_contact', FLAG, column='proximal_contact', column_index=8, state_index=7),
    _F('distal_contact', FLAG, column='distal_contact', column_index=9, state_index=8),
    _F('outcome_code', CODE, state_index=9),
    _F('actuator_torque', NUMBER, 'actuator_torque (N m)'),
    _F('actuator_torque_source', TEXT, 'actuator_torque_source'),
    _F('recommended_actuator_torque', NUMBER, 'recommended_actuator_torque (N m)',
       'recommended_actuator_torque_Nm', 13),
    _F('recommended_spring_stiffness', NUMBER, 'recommended_spring_stiffness (N m/rad)',
       'recommended_spring_stiffness_Nm_per_rad', 14),
    _F('recommendation', TEXT, 'recommendation'),
    _F('near_frontier', FLAG, 'near_frontier'),
    _F('loss_probability', NUMBER, 'loss_probability', 'loss_probability', 18),
    _F('contact_shape', TEXT, 'contact_shape'),
    _F('plane', TEXT, 'plane'),
    _F('input_problems', TEXT, 'input_problems'),
    _F('stamp_s', NUMBER, 'stamp (s)', fmt='.3f'),
    _F('low_margin_actuator_torque', NUMBER, 'low_margin_actuator_torque (N m)'),
    _F('message', TEXT, column='message', column_index=15),
    _F('theta1', NUMBER, 'theta1 (rad)', 'theta1_rad', 19),
    _F('actuator_effort', NUMBER, column='actuator_effort_Nm', column_index=20),
    _F('theta1_sigma', NUMBER, 'theta1_sigma (rad)', 'theta1_sigma_rad', 21),
    _F('theta2_sigma', NUMBER, 'theta2_sigma (rad)', 'theta2_sigma_rad', 22),
    _F('k2_sigma', NUMBER, 'k2_sigma (m)', 'k2_sigma_m', 23),
    _F('observer_residual', NUMBER, 'observer_residual', 'observer_residual', 24),
    _F('estimate_mode', TEXT, 'estimate_mode', 'estimate_mode', 25),
    _F('proximal_contact_source', TEXT, 'proximal_contact_source'),
)


def _placed(index: str) -> tuple[ReportField, ...]:
    """Return the fields with a position ``index`` ('column_index' or 'state_index'), in order.

    Raises:
        ValueError: if the positions are not 0, 1, ... n - 1, each once.
    """
    placed = sorted((f for f in REPORT_FIELDS if getattr(f, index) is not None),
                    key=lambda f: getattr(f, index))
    if [getattr(f, index) for f in placed] != list(range(len(placed))):
        raise ValueError(f'report fields: {index} must be 0..{len(placed) - 1}, each once')
    return tuple(placed)


_KEYED = tuple(f for f in REPORT_FIELDS if f.key)
_COLUMNS = _placed('column_index')
if any(not f.column for f in _COLUMNS) or any(f.column and f.column_index is None
                                              for f in REPORT_FIELDS):
    raise ValueError('report fields: a timeline column needs a name and a position')

#: Field names of the ``grasp_state`` array, in its order.
GRASP_STATE_FIELDS: tuple[str, ...] = tuple(f.attr for f in _placed('state_index'))
#: Number of values in the ``grasp_state`` array.
GRASP_STATE_SIZE = len(GRASP_STATE_FIELDS)
#: Label of the single dimension of the grasp_state array (its field order).
GRASP_STATE_LABEL = ','.join(GRASP_STATE_FIELDS)
#: Columns of ``timeline.csv``, one row per finger report.
TIMELINE_COLUMNS: tuple[str, ...] = tuple(f.column for f in _COLUMNS)
#: Diagnostic key of each report attribute in the key-values (e.g. 'theta2' -> 'theta2 (rad)').
DIAGNOSTIC_KEYS: dict[str, str] = {f.attr: f.key for f in _KEYED}
#: Position of each timeline column in a row.
TIMELINE_INDEX: dict[str, int] = {c: i for i, c in enumerate(TIMELINE_COLUMNS)}


def _key_text(field: ReportField) -> Callable[[Any], str]:
    """Return how a value of ``field`` is written in the key-values."""
    if field.kind == FLAG:
        return lambda v: str(v).lower()
    if field.kind == NUMBER:
        spec = field.fmt
        return lambda v: format(v, spec)
    return str


#: How each form reads a field of each kind from a report ``r`` (other kinds: ``r.<attr>``).
_ROW_EXPR = {FLAG: 'int(r.{})', LEVEL: '_LEVEL_NAME[r.{}]'}
_STATE_EXPR = {FLAG: 'float(r.{})', CODE: 'float(r.{})'}


def _compile(name: str, doc: str, fields: Sequence[ReportField], exprs: Mapping[str, str],
             brackets: str) -> Callable[[FingerReport], Any]:
    """Compile ``def <name>(report): return (<one expression per field>)`` from the table.

    The hot paths (one grasp_state array per report in the node, one timeline row per report
    in the replay) then cost what a hand-written tuple or list does. Only attribute names
    from :data:`REPORT_FIELDS` enter the source (checked to be identifiers).
    """
    parts = []
    for f in fields:
        if not f.attr.isidentifier():
            raise ValueError(f'report fields: {f.attr!r} is not an attribute name')
        parts.append(exprs.get(f.kind, 'r.{}').format(f.attr))
    source = f'def {name}(r):\n    return {brackets[0]}{", ".join(parts)},{brackets[1]}\n'
    namespace: dict[str, Any] = {'_LEVEL_NAME': {level: level.name for level in Level}}
    exec(compile(source, f'<report fields: {name}>', 'exec'), namespace)
    function: Callable[[FingerReport], Any] = namespace[name]
    function.__doc__ = doc
    function.__module__ = __name__
    return function


_KEY_WRITERS = tuple((f.key, attrgetter(f.attr), _key_text(f)) for f in _KEYED)
_COLUMN_KIND = {f.column: f.kind for f in _COLUMNS}


def report_key_values(report: FingerReport) -> list[tuple[str, str]]:
    """Diagnostic key-values of a report; units are in the key names."""
    return [(key, text(get(report))) for key, get, text in _KEY_WRITERS]


def finger_status(report: FingerReport, node_name: str = 'grasp_state_monitor') -> Status:
    """Return the status of a finger: ``'<node_name>: <finger>'``, hardware id = finger."""
    return Status(f'{node_name}: {report.finger}', report.finger, report.level, report.message,
                  tuple(report_key_values(report)))


#: Return the ``grasp_state`` array of a report, ordered as :data:`GRASP_STATE_LABEL`.
grasp_state_vector: Callable[[FingerReport], list[float]] = _compile(
    'grasp_state_vector',
    'Return the ``grasp_state`` array of a report, ordered as :data:`GRASP_STATE_LABEL`.',
    _placed('state_index'), _STATE_EXPR, '[]')

#: Return the timeline row of a report, in :data:`TIMELINE_COLUMNS` order: numbers stay
#: floats (NaN and inf included), flags become 1 or 0 and the level its name.
timeline_row: Callable[[FingerReport], tuple[Any, ...]] = _compile(
    'timeline_row',
    'Return the timeline row of a report, in :data:`TIMELINE_COLUMNS` order.\n\n'
    'Numbers stay floats (NaN and inf included), flags become 1 or 0 and the level its name.',
    _COLUMNS, _ROW_EXPR, '()')


#: The numpy type of a column of each kind in :func:`timeline_columns`.
_COLUMN_DTYPE = {NUMBER: np.float64, FLAG: np.bool_, LEVEL: object, TEXT: object}
_LEVEL_NAMES = {level: level.name for level in Level}


def timeline_kind(column: str) -> str:
    """Return the kind of a timeline column (:data:`NUMBER`, :data:`TEXT`, :data:`FLAG`, ...).

    >>> timeline_kind('theta2_rad'), timeline_kind('level'), timeline_kind('distal_contact')
    ('number', 'level', 'flag')

    Raises:
        KeyError: if ``column`` is not a timeline column.
    """
    return _COLUMN_KIND[column]


def timeline_columns(reports: Sequence[FingerReport]) -> dict[str, np.ndarray]:
    """Return the timeline rows of ``reports`` as columns, by :data:`TIMELINE_COLUMNS` name.

    The columnar form of :func:`timeline_row`, one entry per report in order: a number
    column is float64 (NaN and inf included), a flag column bool, the level and the texts
    object arrays of ``str`` (the level by its name). The fields are read from each
    report's ``__dict__`` (a report is a dataclass without slots: every field is there),
    which costs about half of reading them as attributes.
    """
    out: dict[str, np.ndarray] = {}
    fields = [r.__dict__ for r in reports]
    count = len(fields)
    for f in _COLUMNS:
        values = map(itemgetter(f.attr), fields)
        column: np.ndarray
        if f.kind in (NUMBER, FLAG):
            column = np.fromiter(values, dtype=_COLUMN_DTYPE[f.kind], count=count)
        else:
            column = np.empty(count, dtype=object)
            column[:] = list(map(_LEVEL_NAMES.__getitem__, values) if f.kind == LEVEL
                             else values)
        out[f.column] = column
    return out


def row_columns(rows: Sequence[Sequence[Any] | Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Return timeline rows as columns, of the types :func:`timeline_columns` gives.

    Args:
        rows: Rows of :func:`timeline_row` (tuples in :data:`TIMELINE_COLUMNS` order) or
            mappings of column names to values (rows read back from ``timeline.csv``).
    """
    out: dict[str, np.ndarray] = {}
    for c in TIMELINE_COLUMNS:
        column: np.ndarray = np.empty(len(rows), dtype=_COLUMN_DTYPE[_COLUMN_KIND[c]])
        column[:] = [timeline_value(row, c) for row in rows]
        out[c] = column
    return out


def timeline_value(row: Sequence[Any] | Mapping[str, Any], column: str) -> Any:
    """Return the value of ``column`` in a timeline row.

    Args:
        row: A row of :func:`timeline_row` or a mapping of column names to values (a row
            read back from ``timeline.csv``).
        column: One of :data:`TIMELINE_COLUMNS`.

    Raises:
        KeyError: if ``column`` is not a timeline column.
    """
    if isinstance(row, Mapping):
        return row[column]
    return row[TIMELINE_INDEX[column]]


def parse_timeline_cell(column: str, text: str) -> Any:
    """Read a cell of ``timeline.csv`` back: numbers as floats, flags as bools, text as str.

    A column that is not in :data:`TIMELINE_COLUMNS` is read as a number.
    """
    kind = _COLUMN_KIND.get(column, NUMBER)
    if kind == FLAG:
        return text == '1'
    if kind in (TEXT, LEVEL):
        return text
    return float(text)
