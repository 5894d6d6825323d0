"""The grasps of a recording: each one's span, end and warnings, from the timeline's columns.

A bag of real work holds many grasps per finger. :class:`GraspSegmenter` cuts a finger's
reports (the rows of ``timeline.csv``, all fingers mixed, fed piece by piece in time order
as the replay's timeline columns:
:func:`~grasp_state_monitor.supervision.fields.timeline_columns`,
:meth:`GraspSegmenter.feed` then :meth:`GraspSegmenter.finish`) into grasps, and classifies
how each one ended **from the recorded signals** (the contacts, theta1 and the actuator's
effort), never from the prediction. The state is carried from one piece to the next, so
that any cutting of the rows gives the same grasps, value for value (the running sums are
added row by row, in order, whatever the cuts); it holds the open grasps' running sums and
the last :data:`RELEASE_WINDOW_S` of rows, not the rows of the recording.

The rules (times are the reports' ``stamp_s``, s; contact locations as ``k2_over_l2``):

* **Contact** at a report: a proximal or a distal contact (a STALE report has neither).
* A **grasp** starts at a report with a contact when no grasp is open: the finger's first
  contact, or a contact more than ``contact_timeout`` after the last one.
* It **ends** when no report has had a contact for ``contact_timeout`` (a report then
  arrives, with or without a contact, at least that long after the last contact), or where
  the recording ends. It is then classified, in this order:

  1. ``lost_tip``: the grasp's last distal contact lies at the fingertip,
     ``k2 >= (1 - tip_tolerance) l2`` (:data:`TIP_TOLERANCE`, 1 % of l2 by default: the
     last sample on the pad before the contact leaves at the tip; a contact reported
     beyond the pad is refused by the input checks and never reaches the timeline). The
     end is that report.
  2. ``released``: the finger opened while the contact left inside the phalanx: over the
     :data:`RELEASE_WINDOW_S` after the first report without contact, theta1's mean lies
     more than :data:`OPENING_THETA1` rad below its mean over the window before it, or the
     recorded actuator effort's mean lies below :data:`EFFORT_DROP` of its mean over the
     grasp's contacts. The end is the first report without contact.
  3. ``lost_separated``: the contact disappeared while the finger kept closing (or held
     still): any other end after a report without contact. The end is that report.
  4. ``bag_end``: the recording of the grasp ends before the grasp does: at the end of
     the recording (its last message) the contact was seen less than
     :data:`~grasp_state_monitor.conventions.LOSS_HOLD_S` before (the hold after which the
     object counts as lost), or the finger's reports paused for longer than
     ``contact_timeout`` with no report without contact before the pause (and the last
     distal contact not at the tip). The end is the last report with a contact, or the
     recording's end.

Per grasp (:class:`Grasp`, :data:`GRASP_COLUMNS`): ``predicted_outcome`` is the outcome of
its first distal-only report (STABLE_TWO_CONTACT for a grasp with a distal contact that
never was alone, '' for one without any distal contact); ``first_warning_s`` its first
report that warned of a loss
(:func:`~grasp_state_monitor.supervision.analysis.is_loss_warning`); ``warned`` whether
there was one before the end; ``lead_time_s = end_s - first_warning_s`` for a warned loss;
``max_level`` the highest level of its reports with a contact; ``distal_only_s`` the time
from each distal-only report to the next report, summed over the reports before the end.

:func:`grasp_tally` counts a finger's grasps for the fleet (:data:`TALLY_FIELDS`) and
:func:`tally_text` says it in one line.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import astuple, dataclass, field, fields
import math
from typing import Any

from grasp_state_monitor.conventions import (
    BAG_END,
    LOSS_ENDS,
    LOSS_HOLD_S,
    LOST_SEPARATED,
    LOST_TIP,
    RELEASED,
)
from grasp_state_monitor.supervision.analysis import GRASP_OUTCOMES, is_loss_warning
from grasp_state_monitor.supervision.level import Level
import numpy as np
from numpy.typing import NDArray

__all__ = ['EFFORT_DROP', 'GRASP_COLUMNS', 'INPUT_COLUMNS', 'OPENING_THETA1',
           'RELEASE_WINDOW_S', 'TALLY_FIELDS', 'TIP_TOLERANCE', 'Grasp', 'GraspSegmenter',
           'grasp_tally', 'tally_text']

#: A grasp whose last distal contact lies within this fraction of l2 of the fingertip
#: ended at the tip.
TIP_TOLERANCE = 0.01
#: Window (s) before and after the first report without contact over which the opening of
#: the finger is judged (the hold after which a contact counts as lost).
RELEASE_WINDOW_S = LOSS_HOLD_S
#: Fall of theta1's mean (rad) over the release window that means the finger opened.
OPENING_THETA1 = 0.005
#: An effort below this fraction of the grasp's mean effort means the hand let go.
EFFORT_DROP = 0.5

#: The timeline columns the segmentation reads.
INPUT_COLUMNS = ('stamp_s', 'finger', 'level', 'outcome', 'k2_over_l2', 'proximal_contact',
                 'distal_contact', 'theta1_rad', 'actuator_effort_Nm')

_LEVELS = {level.name: int(level) for level in Level}
_LEVEL_NAMES = {int(level): level.name for level in Level}
_OUTCOMES = sorted(GRASP_OUTCOMES)
_OUTCOME_CODE = {o: i for i, o in enumerate(_OUTCOMES)}
_TWO_CONTACT = 'STABLE_TWO_CONTACT'
FloatArray = NDArray[np.float64]
#: A column of the timeline as the segmenter takes it: a numpy array or a sequence.
Column = Sequence[Any] | np.ndarray


@dataclass(frozen=True)
class Grasp:
    """One grasp of one finger (bag seconds; see the module docstring for each rule).

    Attributes:
        finger: Finger name.
        grasp: Its number among the finger's grasps, from 1.
        start_s: Time of its first report with a contact (s).
        end_s: Time of its end (s).
        end: 'released', 'lost_tip', 'lost_separated' or 'bag_end'.
        predicted_outcome: The outcome predicted at its first distal-only state.
        first_warning_s: Its first loss warning (s), None if none.
        first_warning_outcome: The outcome that warning predicted ('' if none).
        lead_time_s: ``end_s - first_warning_s`` (s) for a warned loss, else None.
        warned: Whether a loss warning came before the end.
        max_level: The highest level of its reports with a contact.
        distal_only_s: Time it spent with the distal contact alone (s).
    """

    finger: str
    grasp: int
    start_s: float
    end_s: float
    end: str
    predicted_outcome: str
    first_warning_s: float | None
    first_warning_outcome: str
    lead_time_s: float | None
    warned: bool
    max_level: str
    distal_only_s: float

    @property
    def lost(self) -> bool:
        """Whether the grasp lost the object (at the tip or by separation)."""
        return self.end in LOSS_ENDS

    def row(self) -> tuple[Any, ...]:
        """Return its values in :data:`GRASP_COLUMNS` order."""
        return astuple(self)


#: Columns of ``grasps.csv`` and keys of the summary's ``grasps`` list.
GRASP_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(Grasp))


@dataclass
class _Open:
    """What is known of an open grasp (running values over the pieces fed so far)."""

    start_s: float
    outcome: str | None = None
    has_distal: bool = False
    warning: tuple[float, str] | None = None
    level: int = 0
    distal_only_s: float = 0.0
    last_distal: tuple[float, float] = (math.nan, math.nan)   # (t, k2/l2)
    last_distal_share: float = 0.0     # its distal-only time, counted in distal_only_s
    effort: list[float] = field(default_factory=lambda: [0.0, 0])   # sum, count
    absent_s: float | None = None      # first report without contact after the last one
    before: float = math.nan           # theta1's mean over the window before absent_s
    after: list[float] = field(default_factory=lambda: [0.0, 0, 0.0, 0])  # th1, effort sums


@dataclass
class _Finger:
    """The segmentation's state of one finger between pieces."""

    name: str
    grasps: int = 0
    current: _Open | None = None
    last_contact_s: float = -math.inf
    last_s: float = -math.inf
    pending: tuple[float, bool] | None = None     # (t, distal-only) of the last row fed
    predicted: tuple[str, float] | None = None    # last grasp outcome before the first loss
    lost: bool = False                            # whether a loss has ended
    recent: tuple[FloatArray, FloatArray] = (np.zeros(0), np.zeros(0))   # (t, theta1)


@dataclass
class _Piece:
    """One finger's rows of a piece, as arrays (module docstring for the columns)."""

    t: FloatArray
    contact: NDArray[np.bool_]
    distal: NDArray[np.bool_]
    alone: NDArray[np.bool_]          # distal-only
    known: NDArray[np.bool_]          # a grasp outcome
    state: NDArray[np.bool_]          # distal-only with a grasp outcome
    warn: NDArray[np.bool_]
    level: NDArray[np.int64]
    k2: FloatArray
    theta1: FloatArray
    effort: FloatArray
    outcome: list[str]
    duration: FloatArray              # to the next row of the finger (NaN for the last)


class GraspSegmenter:
    """Cut the reports of a hand's fingers into grasps, piece by piece (module docstring).

    Args:
        fingers: The finger names, in order.
        contact_timeout: Time without contact (s) that ends a grasp (the monitor's
            ``contact_timeout``).
        tip_tolerance: Fraction of l2 within which a last distal contact is at the tip.

    >>> seg = GraspSegmenter(['f'], 0.25)
    >>> rows = {'stamp_s': [0.0, 0.1, 0.2, 0.5], 'finger': ['f'] * 4,
    ...         'level': ['OK', 'ERROR', 'OK', 'OK'],
    ...         'outcome': ['EJECTION_CLOSING'] * 2 + ['NO_CONTACT'] * 2,
    ...         'k2_over_l2': [0.9, 0.995, math.nan, math.nan], 'proximal_contact': [0] * 4,
    ...         'distal_contact': [1, 1, 0, 0], 'theta1_rad': [0.1, 0.2, 0.3, 0.4],
    ...         'actuator_effort_Nm': [1.0] * 4}
    >>> [(g.end, g.end_s, g.lead_time_s) for g in seg.feed(rows) + seg.finish()]
    [('lost_tip', 0.1, 0.0)]
    """

    def __init__(self, fingers: Sequence[str], contact_timeout: float,
                 tip_tolerance: float = TIP_TOLERANCE) -> None:
        if not contact_timeout > 0.0 or not 0.0 <= tip_tolerance < 1.0:
            raise ValueError('contact_timeout must be > 0 and tip_tolerance in [0, 1) (got '
                             f'{contact_timeout!r}, {tip_tolerance!r})')
        self.timeout = float(contact_timeout)
        self.tip = 1.0 - tip_tolerance
        self._fingers = {name: _Finger(name) for name in fingers}
        #: Every grasp ended so far: piece by piece, finger by finger in a piece.
        self.grasps: list[Grasp] = []

    def feed(self, columns: Mapping[str, Column]) -> list[Grasp]:
        """Take the next rows (the :data:`INPUT_COLUMNS` of the timeline, all fingers mixed).

        Args:
            columns: One array (or sequence) per column name, one entry per row, as
                :func:`~grasp_state_monitor.supervision.fields.timeline_columns` gives
                them (other columns are ignored; flags may be bools or 0/1).

        Returns:
            The grasps that ended in these rows.
        """
        done: list[Grasp] = []
        finger = np.asarray(columns['finger'], dtype=object)
        for name, state in self._fingers.items():
            index = np.flatnonzero(finger == name)
            if len(index):
                done += self._feed_finger(state, _piece(columns, index))
        self.grasps += done
        return done

    def predicted(self, finger: str) -> tuple[str, float] | None:
        """Return the finger's last outcome predicted for a grasp state before its first loss.

        ``(outcome, time (s))``: the last report with a grasp outcome at or before the end of
        the finger's first lost grasp, or before the end of the rows fed if none was lost
        (the first one after the loss if none came before it); None if there was none.
        """
        return self._fingers[finger].predicted

    def finish(self, end_s: float | None = None) -> list[Grasp]:
        """End the recording: classify every grasp still open; return them.

        Args:
            end_s: Time the recording ends (s), e.g. its last message; None: each
                finger's last report. A grasp whose contact has not been seen for
                :data:`~grasp_state_monitor.conventions.LOSS_HOLD_S` by then is classified;
                any other is ``bag_end``.
        """
        done = []
        for state in self._fingers.values():
            if state.current is None:
                continue
            last = max(state.last_s, end_s) if end_s is not None else state.last_s
            if last - state.last_contact_s >= LOSS_HOLD_S:
                done.append(self._close(state))
            else:
                done.append(self._close(state, BAG_END, last))
        self.grasps += done
        return done

    # -- one finger --------------------------------------------------------------------------

    def _feed_finger(self, state: _Finger, p: _Piece) -> list[Grasp]:
        done: list[Grasp] = []
        self._settle_pending(state, p)
        since = p.t - _last_contact_before(p, state.last_contact_s)
        expired = since >= self.timeout
        for a, b in _segments(p, expired):
            if p.contact[a]:
                if state.current is not None and expired[a]:
                    done.append(self._close(state))
                if state.current is None:
                    state.current = _Open(float(p.t[a]))
                    state.grasps += 1
                self._contacts(state, p, a, b)
            elif state.current is not None:
                if expired[a]:
                    done.append(self._close(state))
                else:
                    self._absence(state, p, a, b)
        self._keep_recent(state, p)
        return done

    def _settle_pending(self, state: _Finger, p: _Piece) -> None:
        """Give the last row of the previous piece its duration, to this piece's first row."""
        if state.pending is not None and state.current is not None:
            t, alone = state.pending
            if alone:
                share = float(p.t[0]) - t
                state.current.distal_only_s += share
                if state.current.last_distal[0] == t:
                    state.current.last_distal_share = share
        last = len(p.t) - 1
        state.pending = (float(p.t[last]), bool(p.alone[last]))
        state.last_s = float(p.t[last])

    def _contacts(self, state: _Finger, p: _Piece, a: int, b: int) -> None:
        """Take the rows [a, b) with a contact into the open grasp."""
        g = state.current
        assert g is not None
        g.absent_s, g.after = None, [0.0, 0, 0.0, 0]
        if not state.lost or state.predicted is None:
            known = np.flatnonzero(p.known[a:b])
            if len(known):
                i = a + int(known[0] if state.lost else known[-1])
                state.predicted = (p.outcome[i], float(p.t[i]))
        if g.outcome is None and p.state[a:b].any():
            g.outcome = p.outcome[a + int(np.argmax(p.state[a:b]))]
        if g.warning is None and p.warn[a:b].any():
            i = a + int(np.argmax(p.warn[a:b]))
            g.warning = (float(p.t[i]), p.outcome[i])
        g.level = max(g.level, int(p.level[a:b].max()))
        shares = np.where(p.alone[a:b], p.duration[a:b], 0.0)
        g.distal_only_s = _added(g.distal_only_s, shares[np.isfinite(shares)])
        distal = np.flatnonzero(p.distal[a:b])
        if len(distal):
            i = a + int(distal[-1])
            g.has_distal = True
            g.last_distal = (float(p.t[i]), float(p.k2[i]))
            g.last_distal_share = float(np.nan_to_num(shares[i - a]))
        effort = p.effort[a:b]
        effort = effort[np.isfinite(effort)]
        g.effort = [_added(g.effort[0], effort), g.effort[1] + len(effort)]
        state.last_contact_s = float(p.t[b - 1])

    def _absence(self, state: _Finger, p: _Piece, a: int, b: int) -> None:
        """Take the rows [a, b) without contact (the grasp still open) into the grasp."""
        g = state.current
        assert g is not None
        if g.absent_s is None:
            g.absent_s = float(p.t[a])
            g.before = _mean_before(state, p, a, g.absent_s - RELEASE_WINDOW_S)
        window = p.t[a:b] <= g.absent_s + RELEASE_WINDOW_S
        th1 = p.theta1[a:b][window]
        effort = p.effort[a:b][window]
        th1, effort = th1[np.isfinite(th1)], effort[np.isfinite(effort)]
        s = g.after
        g.after = [_added(s[0], th1), s[1] + len(th1), _added(s[2], effort), s[3] + len(effort)]

    def _close(self, state: _Finger, end: str | None = None,
               end_s: float = math.nan) -> Grasp:
        """End the open grasp: classify it (unless ``end`` is given) and return it."""
        g = state.current
        assert g is not None
        state.current = None
        only = g.distal_only_s
        if end is None:
            end, end_s = self._classify(g, state.last_contact_s)
            if end == LOST_TIP:
                only -= g.last_distal_share
        if end in LOSS_ENDS:
            state.lost = True
        warned = g.warning is not None and g.warning[0] <= end_s
        w_s, w_outcome = g.warning if warned and g.warning else (None, '')
        lead = end_s - w_s if w_s is not None and end in LOSS_ENDS else None
        outcome = g.outcome or (_TWO_CONTACT if g.has_distal else '')
        return Grasp(state.name, state.grasps, g.start_s, end_s, end, outcome, w_s, w_outcome,
                     lead, warned, _LEVEL_NAMES[g.level], max(only, 0.0))

    def _classify(self, g: _Open, last_contact_s: float) -> tuple[str, float]:
        """Return the end of a grasp whose contact is gone, and its time (s)."""
        t_tip, k2 = g.last_distal
        if k2 >= self.tip:
            return LOST_TIP, t_tip
        if g.absent_s is None:   # the reports paused: the end was not recorded
            return BAG_END, last_contact_s
        return (RELEASED if _opened(g) else LOST_SEPARATED), g.absent_s

    def _keep_recent(self, state: _Finger, p: _Piece) -> None:
        """Keep the finger's rows of the last release window (for the next absence)."""
        t = np.concatenate([state.recent[0], p.t])
        th1 = np.concatenate([state.recent[1], p.theta1])
        keep = t >= t[-1] - RELEASE_WINDOW_S
        state.recent = (t[keep], th1[keep])


def _added(total: float, values: FloatArray) -> float:
    """Return ``total`` plus each value in turn, in order (not pairwise, as ``sum`` adds).

    A running sum carried over pieces then does not depend on where the pieces are cut.

    >>> _added(1.0, np.array([1e-16] * 10)) == 1.0
    True
    """
    if not len(values):
        return total
    return float(np.add.accumulate(np.concatenate(([total], values)))[-1])


def _opened(g: _Open) -> bool:
    """Whether the finger opened at the end of the contact (module docstring, rule 2)."""
    th1_sum, th1_n, eff_sum, eff_n = g.after
    if th1_n and g.before == g.before and th1_sum / th1_n < g.before - OPENING_THETA1:
        return True
    held = g.effort[0] / g.effort[1] if g.effort[1] else math.nan
    return bool(eff_n and held > 0.0 and eff_sum / eff_n < EFFORT_DROP * held)


def _mean_before(state: _Finger, p: _Piece, a: int, since: float) -> float:
    """theta1's mean (rad) over the rows from ``since`` (s) to row ``a`` (excluded)."""
    t = np.concatenate([state.recent[0], p.t[:a]])
    th1 = np.concatenate([state.recent[1], p.theta1[:a]])
    sel = (t >= since) & np.isfinite(th1)
    return float(th1[sel].mean()) if sel.any() else math.nan


def _last_contact_before(p: _Piece, carried: float) -> FloatArray:
    """Time (s) of the last row with a contact strictly before each row (-inf if none)."""
    seen = np.maximum.accumulate(np.where(p.contact, p.t, -math.inf))
    out = np.empty(len(p.t))
    out[0] = carried
    out[1:] = np.maximum(seen[:-1], carried)
    return out


def _segments(p: _Piece, expired: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Return the runs [a, b) of rows that one step handles (cut at contact changes, timeouts)."""
    n = len(p.t)
    c = p.contact
    cut = np.zeros(n, dtype=bool)
    cut[0] = True
    cut[1:] = (c[1:] != c[:-1]) | (expired[1:] & ~expired[:-1]) | (c[1:] & expired[1:])
    starts = np.flatnonzero(cut).tolist()
    return list(zip(starts, [*starts[1:], n], strict=True))


def _column(columns: Mapping[str, Column], name: str, index: NDArray[np.intp]) -> list[Any]:
    """Return the entries ``index`` of a column, as a list."""
    values: list[Any] = np.asarray(columns[name], dtype=object)[index].tolist()
    return values


def _piece(columns: Mapping[str, Column], index: NDArray[np.intp]) -> _Piece:
    """Return one finger's rows (``index`` into the columns) as arrays."""
    def numbers(name: str) -> FloatArray:
        return np.asarray(columns[name], dtype=np.float64)[index]

    t = numbers('stamp_s')
    prox = numbers('proximal_contact') > 0.5
    dist = numbers('distal_contact') > 0.5
    levels = _column(columns, 'level', index)
    outcomes = [str(o) for o in _column(columns, 'outcome', index)]
    known = np.array([o in _OUTCOME_CODE for o in outcomes], dtype=bool)
    warn = np.array([is_loss_warning(lv, o) for lv, o in zip(levels, outcomes, strict=True)],
                    dtype=bool)
    duration = np.full(len(t), math.nan)
    duration[:-1] = np.diff(t)
    alone = dist & ~prox
    return _Piece(t, prox | dist, dist, alone, known, alone & known, warn,
                  np.array([_LEVELS.get(lv, 0) for lv in levels], dtype=np.int64)
                  * (prox | dist), numbers('k2_over_l2'), numbers('theta1_rad'),
                  numbers('actuator_effort_Nm'), outcomes, duration)


# -- tallies -------------------------------------------------------------------------------

#: The counts of a finger's grasps (the fleet table's columns of the same names).
TALLY_FIELDS = ('grasps', 'losses_tip', 'losses_separated', 'warned_losses', 'missed_losses',
                'false_alarms', 'median_lead_s', 'min_lead_s', 'max_lead_s')


def grasp_tally(grasps: Iterable[Grasp]) -> dict[str, Any]:
    """Count grasps (:data:`TALLY_FIELDS`): losses by kind, warned and missed, false alarms.

    A false alarm is a grasp warned of a loss that ended released or held to the bag's
    end. The lead times (s) are those of the warned losses (None without any): their
    median, least and greatest.

    >>> g = Grasp('f', 1, 0.0, 1.0, 'lost_tip', 'EJECTION_CLOSING', 0.2, 'EJECTION_CLOSING',
    ...           0.8, True, 'ERROR', 0.9)
    >>> grasp_tally([g])['warned_losses'], grasp_tally([g])['median_lead_s']
    (1, 0.8)
    """
    grasps = list(grasps)
    lost = [g for g in grasps if g.lost]
    leads = [g.lead_time_s for g in lost if g.lead_time_s is not None]
    return {
        'grasps': len(grasps),
        'losses_tip': sum(g.end == LOST_TIP for g in lost),
        'losses_separated': sum(g.end == LOST_SEPARATED for g in lost),
        'warned_losses': sum(g.warned for g in lost),
        'missed_losses': sum(not g.warned for g in lost),
        'false_alarms': sum(g.warned and not g.lost for g in grasps),
        'median_lead_s': float(np.median(leads)) if leads else None,
        'min_lead_s': min(leads) if leads else None,
        'max_lead_s': max(leads) if leads else None,
    }


def tally_text(tally: Mapping[str, Any]) -> str:
    """Say a tally in one line, e.g. '9 grasps: 3 lost at the tip, 3 warned, ...'.

    >>> tally_text({'grasps': 9, 'losses_tip': 3, 'losses_separated': 0, 'warned_losses': 3,
    ...             'missed_losses': 0, 'false_alarms': 0, 'median_lead_s': 0.8,
    ...             'min_lead_s': 0.77, 'max_lead_s': 0.9})
    '9 grasps: 3 lost at the tip, 3 warned, leads 0.77-0.90 s; 0 false alarms'
    """
    n = tally['grasps']
    parts = []
    if tally['losses_tip']:
        parts.append(f"{tally['losses_tip']} lost at the tip")
    if tally['losses_separated']:
        parts.append(f"{tally['losses_separated']} lost by separation")
    if not parts:
        parts.append('none lost')
    else:
        parts.append(f"{tally['warned_losses']} warned")
        if tally['missed_losses']:
            parts.append(f"{tally['missed_losses']} missed")
    if tally.get('min_lead_s') is not None:
        low = f"{tally['min_lead_s']:.2f}"
        high = f"{tally.get('max_lead_s', tally['min_lead_s']):.2f}"
        parts.append(f'leads {low}-{high} s' if high != low else f'leads {low} s')
    alarms = tally['false_alarms']
    return (f"{n} grasp{'s' if n != 1 else ''}: {', '.join(parts)}; {alarms} false "
            f"alarm{'s' if alarms != 1 else ''}")
