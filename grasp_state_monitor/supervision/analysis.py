"""What a run of one finger's reports says: its predicted outcome, first warning, lead time.

The ROS-free analysis shared by the offline replay (reports of the supervisor fed with a bag)
and the live demo (the changes the node publishes on /diagnostics, against MuJoCo's ground
truth). No rclpy, no rosbags.

* :class:`LossWatch` observes the loss of the object in the distal contact stream of the
  data, with the rule of :mod:`grasp_state_monitor.conventions` (the MuJoCo judge of
  :mod:`grasp_state_monitor.sim` applies the same rule to the simulated contacts);
* :class:`OutcomeWatch` follows the reports, in time order, and gives the :class:`Verdict`:
  the outcome predicted before the loss, the first warning of a loss and the lead time.

Times are seconds on the caller's clock (bag time in the replay); contact locations are in
the finger's length unit (m).

Example:
    >>> watch = OutcomeWatch()
    >>> watch.report(1.0, 'OK', 'STABLE_TWO_CONTACT', 'holding')
    >>> watch.report(2.0, 'WARN', 'EJECTION_CLOSING', 'the object will be ejected')
    >>> v = watch.verdict(loss_s=2.5)
    >>> v.predicted_outcome, v.first_warning_s, v.lead_time_s
    ('EJECTION_CLOSING', 2.0, 0.5)
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
import math

from grasp_state_monitor.conventions import LOSS_HOLD_S
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.supervisor import Level
import numpy as np
from numpy.typing import NDArray

__all__ = [
    'GRASP_OUTCOMES',
    'LOSS_HOLD_S',
    'LOSS_OUTCOMES',
    'PLAUSIBLE_FRACTION',
    'PLAUSIBLE_MIN_CONTACTS',
    'WARNING_LEVELS',
    'ContactScaleWatch',
    'LossWatch',
    'OutcomeWatch',
    'Verdict',
    'is_loss_warning',
    'judge',
    'lead_time',
]

#: Outcomes predicted for a grasp state (not NO_CONTACT, STALE or an input problem).
GRASP_OUTCOMES = frozenset(o.value for o in Outcome)
#: Predicted outcomes in which the finger loses the object.
LOSS_OUTCOMES = frozenset(o.value for o in Outcome if not o.is_stable)
#: Level names of a warning: 'WARN' and 'ERROR'.
WARNING_LEVELS = frozenset({Level.WARN.name, Level.ERROR.name})


def is_loss_warning(level: str, outcome: str) -> bool:
    """Return whether a report warns of a loss: a WARN or ERROR level predicting a loss.

    >>> is_loss_warning('WARN', 'EJECTION_CLOSING'), is_loss_warning('WARN', 'NO_CONTACT')
    (True, False)
    """
    return level in WARNING_LEVELS and outcome in LOSS_OUTCOMES


def lead_time(loss_s: float | None, warning_s: float | None) -> float | None:
    """Return ``loss_s - warning_s`` (s), None unless both exist; negative if the warning was late.

    >>> lead_time(2.5, 2.0), lead_time(None, 2.0)
    (0.5, None)
    """
    if loss_s is None or warning_s is None:
        return None
    return loss_s - warning_s


class LossWatch:
    """Watch one finger's distal contact stream for the loss of the object.

    The contact is lost when it reaches the fingertip (location >= ``l2``, time of that
    sample, kind 'tip') or when it is absent (NaN) for at least
    :data:`~grasp_state_monitor.conventions.LOSS_HOLD_S` after it was present (time of the
    first absent sample, kind 'separated'). Only the first loss is kept.

    Args:
        l2: Length of the distal phalanx (the finger's unit, m).

    Attributes:
        loss_s: Time of the loss (s), None while there is none.
        kind: 'tip' or 'separated', None while there is no loss.

    >>> watch = LossWatch(0.04)
    >>> for t, x in ((0.0, 0.02), (0.1, float('nan')), (0.2, float('nan'))):
    ...     watch.feed(t, x)
    >>> watch.loss_s, watch.kind
    (0.1, 'separated')
    """

    __slots__ = ('absent_since', 'kind', 'l2', 'loss_s', 'seen')

    def __init__(self, l2: float) -> None:
        self.l2 = l2
        self.seen = False
        self.absent_since: float | None = None
        self.loss_s: float | None = None
        self.kind: str | None = None

    def feed(self, t: float, x: float) -> None:
        """Feed one distal contact sample: time ``t`` (s), location ``x`` (m, NaN = none)."""
        if self.loss_s is not None:
            return
        if x == x and x < self.l2:        # present, on the phalanx (x == x: not NaN)
            self.seen = True
            self.absent_since = None
        elif self.seen:
            if x == x:                    # at or beyond the fingertip
                self.loss_s, self.kind = t, 'tip'
            elif self.absent_since is None:
                self.absent_since = t
            elif t - self.absent_since >= LOSS_HOLD_S:
                self.loss_s, self.kind = self.absent_since, 'separated'


#: A contact stream whose every location lies below this fraction of its phalanx length is
#: implausible for the finger's size (e.g. a bag in metres and a unitless parameter file).
PLAUSIBLE_FRACTION = 0.05
#: Contacts needed before their scale is judged.
PLAUSIBLE_MIN_CONTACTS = 10


class ContactScaleWatch:
    """Watch whether one finger's contact locations fit the size of its phalanges.

    Every contact location (m) of a phalanx of length ``l`` normally lies in [0, l]. When all
    of them lie below :data:`PLAUSIBLE_FRACTION` of ``l``, or all beyond ``l``, the inputs
    and the finger are very likely in different units: the analysis would be confidently
    wrong. NaN (no contact) is not counted.

    Args:
        l1: Proximal phalanx length (m).
        l2: Distal phalanx length (m).

    >>> watch = ContactScaleWatch(0.05, 0.04)
    >>> for _ in range(20):
    ...     watch.feed('distal', 0.0004)
    >>> watch.problems()
    ['every distal contact lies below 5 % of l2 (largest x = 0.0004 for l2 = 0.04)']
    """

    __slots__ = ('_length', '_max', '_min', '_n')

    def __init__(self, l1: float, l2: float) -> None:
        self._length = {'proximal': l1, 'distal': l2}
        self._n = {'proximal': 0, 'distal': 0}
        self._max = {'proximal': -math.inf, 'distal': -math.inf}
        self._min = {'proximal': math.inf, 'distal': math.inf}

    def feed(self, which: str, x: float) -> None:
        """Feed one contact location ``x`` (m, NaN = none) of the ``which`` phalanx."""
        if x == x and which in self._n:
            self._n[which] += 1
            if x > self._max[which]:
                self._max[which] = x
            if x < self._min[which]:
                self._min[which] = x

    def feed_many(self, which: str, xs: NDArray[np.float64]) -> None:
        """Feed contact locations ``xs`` (m, NaN = none) in turn: :meth:`feed` of each.

        >>> watch = ContactScaleWatch(0.05, 0.04)
        >>> watch.feed_many('distal', np.array([0.01, math.nan, -0.0, 0.03]))
        >>> watch._n['distal'], watch._min['distal'], watch._max['distal']
        (3, -0.0, 0.03)
        """
        if which not in self._n:
            return
        values = xs[~np.isnan(xs)]
        if not len(values):
            return
        self._n[which] += len(values)
        # The first of equal extremes, as one by one (-0.0 and 0.0 are equal).
        top, bottom = float(values[np.argmax(values)]), float(values[np.argmin(values)])
        if top > self._max[which]:
            self._max[which] = top
        if bottom < self._min[which]:
            self._min[which] = bottom

    def problems(self) -> list[str]:
        """Return what is implausible about the contacts fed so far (empty if nothing)."""
        out = []
        for which, length in self._length.items():
            name = 'l1' if which == 'proximal' else 'l2'
            if self._n[which] < PLAUSIBLE_MIN_CONTACTS:
                continue
            if self._max[which] < PLAUSIBLE_FRACTION * length:
                out.append(f'every {which} contact lies below {PLAUSIBLE_FRACTION * 100:g} % '
                           f'of {name} (largest x = {self._max[which]:.4g} for {name} = '
                           f'{length:.4g})')
            elif self._min[which] > length:
                out.append(f'every {which} contact lies beyond the end of the phalanx '
                           f'(smallest x = {self._min[which]:.4g} for {name} = {length:.4g})')
        return out


@dataclass(frozen=True)
class Verdict:
    """What one finger's reports predicted, against the loss of the object.

    Attributes:
        predicted_outcome: The last outcome predicted for a grasp state (a
            :data:`GRASP_OUTCOMES` value) before the loss, or before the end if there was
            no loss; the first one after the loss if none came before; None if no report
            predicted a grasp outcome. (After a loss, what is left of the contact says
            nothing about the grasp.)
        predicted_outcome_s: Time of the report of that prediction (s).
        initial_predicted_outcome: The first outcome predicted for a grasp state.
        first_warning_s: Time of the first report that warned of a loss
            (:func:`is_loss_warning`), None if none did.
        first_warning_level: Its level ('WARN' or 'ERROR').
        first_warning_outcome: The outcome it predicted.
        first_warning_message: Its message.
        loss_s: Time of the loss of the object (s), None if there was none.
        lead_time_s: ``loss_s - first_warning_s`` (s), see :func:`lead_time`.
    """

    predicted_outcome: str | None = None
    predicted_outcome_s: float | None = None
    initial_predicted_outcome: str | None = None
    first_warning_s: float | None = None
    first_warning_level: str | None = None
    first_warning_outcome: str | None = None
    first_warning_message: str | None = None
    loss_s: float | None = None
    lead_time_s: float | None = None

    def agrees_with(self, outcome: str | None) -> bool:
        """Return whether a grasp outcome was predicted and it is ``outcome``."""
        return self.predicted_outcome is not None and self.predicted_outcome == outcome


class OutcomeWatch:
    """Follow one finger's reports, in time order, for its :class:`Verdict`.

    The loss time may be given with each report (what a :class:`LossWatch` knows so far,
    in a replay) or only to :meth:`verdict` (a loss known from elsewhere, such as MuJoCo's
    ground truth): a report counts as before the loss if no loss is known when it arrives
    or it is earlier than the loss.
    """

    __slots__ = ('_predicted', '_warning', 'initial')

    def __init__(self) -> None:
        self.initial: str | None = None
        self._predicted: tuple[str, float] | None = None
        self._warning: tuple[float, str, str, str] | None = None

    def report(self, t: float, level: str, outcome: str, message: str,
               loss_s: float | None = None) -> None:
        """Take one report: time ``t`` (s), level name, outcome string and message.

        Args:
            t: Time of the report (s).
            level: 'OK', 'WARN', 'ERROR' or 'STALE'.
            outcome: An :class:`~grasp_state_monitor.core.outcome.Outcome` value,
                NO_CONTACT, STALE or an input problem.
            message: The report's message.
            loss_s: Time of the loss known when the report arrives, None if none yet.
        """
        if outcome not in GRASP_OUTCOMES:
            return
        if self.initial is None:
            self.initial = outcome
        if loss_s is None or t < loss_s or self._predicted is None:
            self._predicted = (outcome, t)
        if self._warning is None and is_loss_warning(level, outcome):
            self._warning = (t, level, outcome, message)

    def verdict(self, loss_s: float | None = None) -> Verdict:
        """Return the verdict of the reports so far, against a loss at ``loss_s`` (s)."""
        outcome, at = self._predicted or (None, None)
        w_s, w_level, w_outcome, w_message = self._warning or (None, None, None, None)
        return Verdict(outcome, at, self.initial, w_s, w_level, w_outcome, w_message, loss_s,
                       lead_time(loss_s, w_s))


def judge(reports: Iterable[tuple[float, str, str, str]], loss_s: float | None) -> Verdict:
    """Return the verdict of reports ``(t, level, outcome, message)`` against a known loss.

    Args:
        reports: The reports (or only their changes of level or outcome) in time order.
        loss_s: Time of the loss of the object (s), None if it was held.

    >>> judge([(0.1, 'OK', 'STABLE_TWO_CONTACT', ''), (0.4, 'ERROR', 'EJECTION_CLOSING', ''),
    ...        (0.6, 'OK', 'STABLE_EQUILIBRIUM', '')], loss_s=0.5).predicted_outcome
    'EJECTION_CLOSING'
    """
    watch = OutcomeWatch()
    for t, level, outcome, message in reports:
        watch.report(t, level, outcome, message, loss_s)
    return watch.verdict(loss_s)
