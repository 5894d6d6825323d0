"""How fast a slide goes: the damped quasi-static motion along a contact trajectory.

The prediction (:mod:`~grasp_state_monitor.core.prediction`) says where a slide ends; this
module says when. With the distal contact only, the finger keeps one degree of freedom: the
configuration moves along its contact trajectory, parametrised by beta (theta1 = phi - beta,
theta2 = theta2(beta), paper eq. 14, 16-17). The model assumes:

* the motion is quasi-static and overdamped: the phalanges' inertia is negligible against
  viscous damping at the joints, so the generalised force along the trajectory is balanced
  by damping at every instant (a 5 g phalanx of 50 mm has a time constant I/c of about 2 ms
  against a slide of 0.1-1 s);
* the damping is viscous, ``joint`` (N m s/rad) at each of the two finger joints and
  ``actuator`` (N m s/rad) at the actuator input theta_a;
* the actuator applies the torque Ta, the distal spring T2 = -K (theta2 - rest_angle), the
  object is fixed and the contact normal does no work; with friction, the driving force is
  reduced by the friction band of paper sect. 4.2.2 in the proportion ``(|g| - band)/|g|``.

With q = (theta1, theta2) and q' = dq/dbeta = (-1, theta2'), the input angle's derivative is
``theta_a' = -1 - R theta2'`` (the coaxial transmission, paper eq. 9: d theta_a = d theta1 -
R d theta2), the generalised force ``Q = Ta theta_a' + T2 theta2'`` and the damping
``M = c (1 + theta2'^2) + c_a theta_a'^2``, so ``d beta/dt = Q / M`` and the time to the end
is ``integral of d beta / |d beta/dt|`` along the predicted path. Units: m, rad, N m,
N m s/rad, s.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.core.sliding import ContactFamily, DC_TOLERANCE
import numpy as np
from numpy.typing import NDArray

__all__ = ['Damping', 'SlideClock', 'beta_rate', 'slide_time']

FloatArray = NDArray[np.float64]

#: Samples of the path between the state and the end of its slide.
PATH_SAMPLES = 48
_EPS = 1e-6  # rad: step of the central difference of theta2(beta)


@dataclass(frozen=True)
class Damping:
    """Viscous damping of the finger (N m s/rad, in the finger's torque unit times s/rad).

    Attributes:
        joint: Damping at each of the two finger joints.
        actuator: Damping at the actuator input (the input link, or the tendon as seen by
            the actuator's angle).
    """

    joint: float = 0.0
    actuator: float = 0.0

    @property
    def known(self) -> bool:
        """Whether any damping is given (else the motion model is not used)."""
        return self.joint > 0.0 or self.actuator > 0.0


def beta_rate(finger: Finger, family: ContactFamily, dc: float, betas: FloatArray,
              torque: float, damping: Damping) -> FloatArray:
    """Return d beta/dt (rad/s) of the damped quasi-static slide at samples of a trajectory.

    d theta1/dt is its opposite. See the module docstring for the model (paper eq. 9 for
    the input angle, sect. 4.2.2 for the friction band).

    Args:
        finger: The finger.
        family: Its contact trajectory family.
        dc: The trajectory (m).
        betas: Trajectory parameters (rad).
        torque: Actuation torque Ta (N m).
        damping: The finger's damping.
    """
    k2s, ths = family.to_state(dc, betas)
    _, th_hi = family.to_state(dc, betas + _EPS)
    _, th_lo = family.to_state(dc, betas - _EPS)
    dth2 = ((th_hi - th_lo + math.pi) % (2 * math.pi) - math.pi) / (2 * _EPS)
    r = finger.R(ths)
    spring = finger.spring
    t2 = -spring.stiffness * (ths - spring.rest_angle)
    da = -1.0 - r * dth2
    q = torque * da + t2 * dth2
    if finger.friction > 0.0:
        n = t2 - r * torque
        g = k2s * (torque * (1.0 + r) - t2) - finger.l1 * np.cos(ths) * n
        band = finger.l1 * finger.friction * np.abs(np.sin(ths)) * np.maximum(n, 0.0)
        with np.errstate(divide='ignore', invalid='ignore'):
            q = q * np.where(g != 0.0, np.maximum(np.abs(g) - band, 0.0) / np.abs(g), 0.0)
    m = damping.joint * (1.0 + dth2 * dth2) + damping.actuator * da * da
    rate: FloatArray = q / m
    return rate


def _progress(travel: float, stop_before: float, samples: int) -> FloatArray:
    """Distances (rad of beta) from the state at which the path is sampled.

    Uniform for a slide to an event at speed; geometric towards the end when the slide
    creeps to rest there (``stop_before`` > 0), where 1/rate grows like 1/distance.
    """
    if stop_before <= 0.0:
        return np.linspace(0.0, travel, samples)
    return travel - np.geomspace(travel, stop_before, samples)


def slide_time(finger: Finger, family: ContactFamily, dc: float, beta0: float,
               direction: int, travel: float, stop_before: float, torque: float,
               damping: Damping, samples: int = PATH_SAMPLES) -> tuple[FloatArray, FloatArray]:
    """Time along a slide, sampled: ``(distances from beta0 (rad), time to reach them (s))``.

    The path runs from ``beta0`` for ``travel - stop_before`` rad in the direction
    ``direction`` (sign of d beta/dt); the time is the trapezoidal integral of
    ``1 / |d beta/dt|`` (:func:`beta_rate`). Where the model's rate vanishes or points the
    other way the time is infinite from there on.
    """
    dist = _progress(travel, stop_before, samples)
    rate = direction * beta_rate(finger, family, dc, beta0 + direction * dist, torque,
                                 damping)
    with np.errstate(divide='ignore'):
        inv = np.where(rate > 0.0, 1.0 / np.maximum(rate, 1e-300), np.inf)
    steps = 0.5 * (inv[1:] + inv[:-1]) * np.diff(dist)
    return dist, np.concatenate(([0.0], np.cumsum(steps)))


class SlideClock:
    """Time to the end of a predicted slide, for the successive states of one live finger.

    The sampled time along the slide (:func:`slide_time`) is kept while the states stay on
    its trajectory (as :class:`~grasp_state_monitor.core.sliding.TrajectoryMemo` keeps the
    march): a later state of the same slide costs one interpolation.

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        damping: The finger's damping (see :class:`Damping`).
    """

    def __init__(self, finger: Finger, shape: ContactShape, damping: Damping) -> None:
        self.finger = finger
        self.shape = shape
        self.damping = damping
        self._family = ContactFamily(finger.l1,
                                     shape.radius if shape.kind == 'circle' else 0.0)
        self._point = ContactFamily(finger.l1)
        # (torque, dc, direction, beta0, beta_end, distances, times) of the kept slide.
        self._kept: tuple[float, float, int, float, float, FloatArray, FloatArray] | None = None
        #: Number of slides sampled.
        self.sampled = 0

    def _start(self, k2: float, theta2: float, prediction: Prediction
               ) -> tuple[ContactFamily, float, float]:
        """Return the family, dc and beta of the contact whose slide was predicted."""
        if self.shape.kind != 'line':
            fam = self._family
            dc, beta = fam.to_param(np.array(k2), np.array(theta2))
            return fam, float(dc), float(beta)
        # A line slides on one of its vertices: the one on the end state's trajectory.
        fam = self._point
        ends = fam.to_param(np.array(prediction.final_k2), np.array(prediction.final_theta2))
        k2b = min(k2 + self.shape.length, self.finger.l2)
        dcs, betas = fam.to_param(np.array([k2, k2b]), np.array([theta2, theta2]))
        i = int(np.argmin(np.abs(dcs - float(ends[0]))))
        return fam, float(dcs[i]), float(betas[i])

    def time_to_event(self, k2: float, theta2: float, torque: float, prediction: Prediction,
                      rest_travel: float) -> float:
        """Time (s) until the predicted end of the slide of (k2 (m), theta2 (rad)) at Ta.

        A stable end counts as reached ``rest_travel`` rad of theta1 before it (where the
        level says "at rest"); an ejection, a contact loss or a degeneracy at the event. 0
        when there is no travel left by that rule, inf when the model has the finger stuck.
        """
        travel = prediction.travel
        stop = rest_travel if prediction.outcome.is_stable else 0.0
        if travel <= stop or prediction.theta1_direction == 0:
            return 0.0
        direction = -prediction.theta1_direction
        fam, dc, beta0 = self._start(k2, theta2, prediction)
        beta_end = beta0 + direction * travel
        kept = self._kept
        scale = self.finger.l1 + dc
        if (kept is not None and kept[0] == torque and kept[2] == direction
                and abs(kept[1] - dc) <= DC_TOLERANCE * scale
                and abs(kept[4] - beta_end) <= 1e-7
                and direction * (beta0 - kept[3]) >= 0.0):
            dist, times = kept[5], kept[6]
            done = direction * (beta0 - kept[3])
            if done <= dist[-1]:
                return float(times[-1] - np.interp(done, dist, times))
            return 0.0
        dist, times = slide_time(self.finger, fam, dc, beta0, direction, travel, stop, torque,
                                 self.damping)
        self.sampled += 1
        self._kept = (torque, dc, direction, beta0, beta_end, dist, times)
        return float(times[-1])
