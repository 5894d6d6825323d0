"""What a finger can act on: the time to event of its motion model, its loss probability.

Two steps after :func:`~grasp_state_monitor.supervision.assess.assess`, each kept per
finger with its memo (:class:`Outlook`):

* the time to event from the damped quasi-static motion along the contact trajectory
  (:mod:`~grasp_state_monitor.core.motion`), when the finger's damping is given
  (``<finger>.motion.*``); without it, the assessment's ``travel / |d theta1/dt|`` stays;
* the probability of losing the object under the sensor noise (``<finger>.noise.*``,
  :mod:`~grasp_state_monitor.core.probability`): 0 or 1 from the exact outcome without
  noise, else the plane's loss map at the state.

Both are built for the paper's fingers; a planar finger keeps the observed
``travel / |d theta1/dt|`` and the exact 0 or 1, unless its state is estimated (a finger read
from its actuator and a tactile pad): then the probability propagates the estimate's own
deviations (:mod:`~grasp_state_monitor.supervision.estimated_loss`).

:func:`probability_level` raises an OK level to WARN when the loss probability reaches
``loss_warn_probability`` while the predicted outcome is stable. Units: m, rad, N m, s.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.motion import Damping, SlideClock
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.core.probability import LossMap, SensorNoise
from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.model import FingerModel

__all__ = ['TIME_GAIN', 'TORQUE_TOLERANCE', 'Outlook', 'probability_level',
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


class Outlook:
    """The time-to-event clock and the loss map of one finger, renewed with its model.

    Args:
        damping: The finger's damping (N m s/rad).
        noise: The finger's sensor noise (m, rad).
    """

    def __init__(self, damping: Damping, noise: SensorNoise) -> None:
        self.damping = damping
        self.noise = noise
        self._clock: SlideClock | None = None
        self._map: tuple[FingerModel, LossMap] | None = None
        # (stamp (s), filtered time to event (s), outcome) of the last update.
        self._last: tuple[float, float, Outcome] | None = None

    def time_to_event(self, model: FingerModel, t: float, k2: float, theta2: float,
                      torque: float, prediction: Prediction, rest_travel: float,
                      observed: float) -> float:
        """Time (s) to the predicted end from the motion model; ``observed`` without damping.

        ``t`` is the joined instant's stamp (s), ``observed`` the assessment's time to event
        (travel over the observed rate). The model's time of each state is filtered over
        the updates of one predicted outcome (see :data:`TIME_GAIN`).
        """
        if not self.damping.known or model.planar is not None:
            return observed
        clock = self._clock
        if clock is None or clock.finger is not model.finger or clock.shape is not model.shape:
            clock = self._clock = SlideClock(model.finger, model.shape, self.damping)
        raw = clock.time_to_event(k2, theta2, torque, prediction, rest_travel)
        last = self._last
        outcome = prediction.outcome
        estimate = raw
        if last is not None and last[2] is outcome and raw > 0.0 and raw < math.inf:
            dt = t - last[0]
            if dt == 0.0:
                return last[1]
            if 0.0 < dt <= TIME_FILTER_SPAN and 0.0 < last[1] < math.inf:
                prior = max(last[1] - dt, 0.0)
                estimate = prior + TIME_GAIN * (raw - prior)
        self._last = (t, estimate, outcome)
        return estimate

    def loss_probability(self, model: FingerModel, prediction: Prediction, held: bool,
                         k2: float, theta2: float, torque: float) -> float:
        """Probability in [0, 1] that the grasp ends in an outcome that loses the object.

        Without noise, for a held two-contact grasp and when the live torque differs from
        the plane's (see :data:`TORQUE_TOLERANCE`): 0 for a stable outcome, 1 otherwise.
        Else the loss map of the model's plane at (k2 (m), theta2 (rad)).
        """
        exact = 0.0 if prediction.outcome.is_stable else 1.0
        if held or not self.noise.given or model.planar is not None:
            return exact
        plane = model.plane
        if abs(torque - plane.torque) > TORQUE_TOLERANCE * max(abs(plane.torque), 1e-300):
            return exact
        kept = self._map
        if kept is None or kept[0] is not model:
            kept = self._map = (model, LossMap(plane, self.noise))
        return kept[1].probability(k2, theta2)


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
