"""What a finger can act on: the time to event of its motion model, its loss probability.

Two steps after :func:`~grasp_state_monitor.supervision.assess.assess`, each kept per
finger with its memo (:class:`Outlook`):

* the time to event from the damped quasi-static motion along the contact trajectory
  (:mod:`~grasp_state_monitor.core.advice.motion`), for every finger (a finger whose answers
  depend on theta1 has its slide timed at the live theta1):

  - with the finger's damping given (``<finger>.motion.*``, e.g. from
    ``grasp-state-calibrate``), the model's time of every state, from the first warning on;
  - without it, the model's shape (:data:`UNIT_DAMPING`, of unknown size) scaled
    online by the slide the finger makes: the scale is fitted to the stamps of the slide's
    states against the model's times of those states. Until the slide fixes it (theta1 has
    moved :data:`MIN_OBSERVED_TRAVEL` rad and the scale is known to :data:`SCALE_ERROR`),
    the time is unknown (NaN; the message says why): the travel over the observed rate at
    the first samples of a slide is off by orders of magnitude (315 s said for a slide
    that ended 0.9 s later);

* the probability of losing the object under the sensor noise (``<finger>.noise.*``,
  :mod:`~grasp_state_monitor.core.advice.probability`): 0 or 1 from the exact outcome without
  noise, else the plane's loss map at the state (for a finger whose answers depend on
  theta1, the map of the plane slice nearest it). A state that is estimated (a finger read
  from its actuator and a tactile pad) has the estimate's own deviations propagated
  instead (:mod:`~grasp_state_monitor.supervision.estimated_loss`).

:func:`probability_level` raises an OK level to WARN when the loss probability reaches
``loss_warn_probability`` while the predicted outcome is stable. Units: m, rad, N m, s.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.advice.motion import Damping, Inertia, NO_INERTIA, SlideClock
from grasp_state_monitor.core.advice.probability import LossMap, SensorNoise
from grasp_state_monitor.core.march.prediction import Prediction
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.model import FingerModel

__all__ = ['MIN_OBSERVED_TRAVEL', 'SCALE_ERROR', 'SLIDE_GAP_S', 'TIME_GAIN', 'TORQUE_TOLERANCE',
           'UNIT_DAMPING', 'UNIT_TOLERANCE', 'Outlook', 'probability_level',
           'probability_text']

#: Weight of the motion model's new time in the filtered time to event: each update
#: predicts the last estimate minus the time elapsed, and moves it this far towards the
#: model's time of the new state (1: no filtering). It damps the state noise (the remaining
#: travel of a noisy state) without lag while the model is right.
TIME_GAIN = 0.3
#: Longest interval (s) between two updates over which the time to event is filtered.
TIME_FILTER_SPAN = 0.1

#: Relative difference of the live torque from the plane's beyond which the loss map does
#: not apply (the exact outcome's 0 or 1 is reported instead).
TORQUE_TOLERANCE = 1e-6

#: Travel of theta1 (rad) along a slide before an uncalibrated finger's time is given: about
#: five times a joint encoder's noise of 0.002 rad, and a few per cent of a slide's travel.
MIN_OBSERVED_TRAVEL = 0.01
#: A slide of an uncalibrated finger is observed afresh after a pause of its grasp reports
#: longer than this (s), or a change of its predicted outcome, direction or torque.
SLIDE_GAP_S = 0.1
#: The shape of an uncalibrated finger's damping: the same at its joints and its input, of
#: unit size (the online scale gives its size).
UNIT_DAMPING = Damping(1.0, 1.0)
#: An uncalibrated slide is timed once the standard error of its fitted damping scale is
#: below this fraction of the scale.
SCALE_ERROR = 0.2
#: Relative tolerance on the trajectory of the uncalibrated clock's kept table
#: (:class:`~grasp_state_monitor.core.advice.motion.SlideClock`): the sensor noise of a slide's
#: states (about 1e-3) stays on one table, which moves the unit times by about 3 % where
#: the scale is known to :data:`SCALE_ERROR` at best.
UNIT_TOLERANCE = 3e-3


class _Slide:
    """The states of one observed slide, as weighted running sums of (unit time left, stamp).

    A state weighs its time since the slide's first state (s): the first states, where a
    slide that starts from rest is still slower than the damped motion, count least.
    """

    __slots__ = ('first_s', 'hi', 'key', 'last_s', 'lo', 'n', 'sums')

    def __init__(self, key: tuple[Outcome, int, float], t: float, theta1: float) -> None:
        self.key = key
        self.first_s = self.last_s = t
        self.lo = self.hi = theta1
        self.n = 0
        self.sums = [0.0] * 7      # w, ww, x, y, xx, xy, yy (weighted)

    def add(self, t: float, theta1: float, unit: float) -> None:
        """Take a state: its stamp (s), theta1 (rad) and unit-damping time left (s)."""
        y = t - self.first_s
        s = self.sums
        for i, v in enumerate((y, y * y, y * unit, y * y, y * unit * unit, y * unit * y,
                               y * y * y)):
            s[i] += v
        self.n += 1
        self.last_s = t
        self.lo, self.hi = min(self.lo, theta1), max(self.hi, theta1)

    def scale(self) -> float | None:
        """Return the fitted damping scale, None while the slide does not fix it."""
        w, ww, x, y, xx, xy, yy = self.sums
        if self.n < 4 or self.hi - self.lo < MIN_OBSERVED_TRAVEL or not w > 0.0:
            return None
        sxx, sxy, syy = xx - x * x / w, xy - x * y / w, yy - y * y / w
        effective = w * w / ww
        if not sxx > 0.0 or effective <= 2.0:
            return None
        slope = sxy / sxx
        error = math.sqrt(max(syy - slope * sxy, 0.0) / sxx / (effective - 2.0))
        return -slope if slope < 0.0 and error < -SCALE_ERROR * slope else None


class Outlook:
    """The time-to-event clock and the loss map of one finger, renewed with its model.

    Args:
        damping: The finger's damping (N m s/rad).
        noise: The finger's sensor noise (m, rad).
        separation: The contact's separation (m) of a loss on the input's travel limit
            (:class:`~grasp_state_monitor.core.advice.motion.SlideClock`).
        inertia: The finger's inertia (kg m^2): a calibrated finger's slide is timed from
            its observed rate with it. Not used without damping (the online size of an
            uncalibrated finger's damping is that of the quasi-static slide).
    """

    def __init__(self, damping: Damping, noise: SensorNoise, separation: float = 0.0,
                 inertia: Inertia = NO_INERTIA) -> None:
        self.damping = damping
        self.inertia = inertia
        self.noise = noise
        self.separation = separation
        self._clock: SlideClock | None = None
        # The model and the loss map of each of its plane slices used so far.
        self._maps: tuple[FingerModel, dict[int, LossMap]] | None = None
        # (stamp (s), filtered time to event (s), outcome) of the last update.
        self._last: tuple[float, float, Outcome] | None = None
        # The observed slide of an uncalibrated finger.
        self._slide: _Slide | None = None

    def time_to_event(self, model: FingerModel, t: float, k2: float, theta2: float,
                      torque: float, prediction: Prediction, rest_travel: float,
                      observed: float, theta1: float = math.nan,
                      rate: float = math.nan) -> float:
        """Time (s) to the predicted end from the motion model (module docstring).

        ``t`` is the joined instant's stamp (s), ``theta1`` the proximal angle (rad),
        ``rate`` its observed d theta1/dt (rad/s, NaN: unknown; read with inertia only);
        ``observed``, the assessment's time to event (travel over the observed rate), is
        not used (kept for the callers). NaN while an uncalibrated finger's slide is too
        short to be timed. The model's time of each state is
        filtered over the updates of one predicted outcome (see :data:`TIME_GAIN`).
        """
        clock = self._clock
        finger = model.model
        if clock is None or clock.finger is not finger or clock.shape is not model.shape:
            clock = self._clock = (SlideClock(finger, model.shape, self.damping,
                                              separation=self.separation,
                                              inertia=self.inertia)
                                   if self.damping.known else
                                   SlideClock(finger, model.shape, UNIT_DAMPING,
                                              UNIT_TOLERANCE, self.separation))
        raw = clock.time_to_event(k2, theta2, torque, prediction, rest_travel, theta1, rate)
        if not self.damping.known and raw != 0.0:   # 0: at rest, whatever the damping
            raw = self._scaled(t, theta1, torque, prediction, raw)
        return self._filtered(t, raw, prediction.outcome)

    def _scaled(self, t: float, theta1: float, torque: float, prediction: Prediction,
                unit: float) -> float:
        """Scale a unit-damping time by the slide observed so far; NaN until it is timed.

        The stamps of the slide's states lie on a line against their unit-damping times
        left, ``t = t_end - c unit``: ``c`` (the damping's size) is the slope of that line,
        fitted by least squares over the slide so far (running sums), and the slide is
        timed (``c unit``) once theta1 has moved :data:`MIN_OBSERVED_TRAVEL` and the
        slope's standard error is below :data:`SCALE_ERROR` of it.
        """
        slide = self._slide
        key = (prediction.outcome, prediction.theta1_direction, torque)
        if not math.isfinite(unit):
            return unit if slide is None else math.nan
        if slide is None or slide.key != key or not 0.0 <= t - slide.last_s <= SLIDE_GAP_S:
            slide = self._slide = _Slide(key, t, theta1)
        slide.add(t, theta1, unit)
        scale = slide.scale()
        return unit * scale if scale is not None else math.nan

    def _filtered(self, t: float, raw: float, outcome: Outcome) -> float:
        """Filter the model's time over the updates of one outcome (:data:`TIME_GAIN`)."""
        last = self._last
        estimate = raw
        if last is not None and last[2] is outcome and 0.0 < raw < math.inf:
            dt = t - last[0]
            if dt == 0.0:
                return last[1]
            if 0.0 < dt <= TIME_FILTER_SPAN and 0.0 < last[1] < math.inf:
                prior = max(last[1] - dt, 0.0)
                estimate = prior + TIME_GAIN * (raw - prior)
        self._last = (t, estimate, outcome)
        return estimate

    def loss_probability(self, model: FingerModel, prediction: Prediction, held: bool,
                         k2: float, theta2: float, torque: float,
                         theta1: float = math.nan) -> float:
        """Probability in [0, 1] that the grasp ends in an outcome that loses the object.

        Without noise, for a held two-contact grasp and when the live torque differs from
        the plane's (see :data:`TORQUE_TOLERANCE`): 0 for a stable outcome, 1 otherwise.
        Else the loss map of the model's plane at (k2 (m), theta2 (rad)), on the slice
        nearest ``theta1`` (rad) for a finger whose plane has theta1 slices.
        """
        exact = 0.0 if prediction.outcome.is_stable else 1.0
        if held or not self.noise.given:
            return exact
        index = model.slice_index(theta1)
        plane = model.plane_at(theta1)
        if abs(torque - plane.torque) > TORQUE_TOLERANCE * max(abs(plane.torque), 1e-300):
            return exact
        maps = self._maps
        if maps is None or maps[0] is not model:
            maps = self._maps = (model, {})
        found = maps[1].get(index)
        if found is None:
            found = maps[1][index] = LossMap(plane, self.noise)
        return found.probability(k2, theta2)


def probability_level(level: Level, outcome: Outcome, loss_probability: float,
                      threshold: float) -> Level:
    """Return WARN for an OK level whose stable outcome has ``loss_probability >= threshold``.

    >>> probability_level(Level.OK, Outcome.STABLE_EQUILIBRIUM, 0.3, 0.2).name
    'WARN'
    >>> probability_level(Level.OK, Outcome.STABLE_EQUILIBRIUM, 0.1, 0.2).name
    'OK'
    """
    if level is Level.OK and outcome.is_stable and loss_probability >= threshold:
        return Level.WARN
    return level


def probability_text(loss_probability: float) -> str:
    """Words appended to the message of a level raised by the loss probability.

    >>> probability_text(0.314)
    '; loss probability 0.31 under the sensor noise'
    """
    return f'; loss probability {loss_probability:.2f} under the sensor noise'
