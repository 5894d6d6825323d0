"""How fast a slide goes: the damped quasi-static motion along a contact trajectory.

The prediction (:mod:`~grasp_state_monitor.core.march.prediction`) says where a slide ends; this
module says when. With the distal contact only, the finger keeps one degree of freedom: the
configuration moves along its contact trajectory, parametrised by beta (theta1 = phi - beta,
theta2 = theta2(beta), paper eq. 14, 16-17). The model assumes:

* the motion is quasi-static and overdamped: the phalanges' inertia is negligible against
  viscous damping at the joints, so the generalised force along the trajectory is balanced
  by damping at every instant (a 5 g phalanx of 50 mm has a time constant I/c of about 2 ms
  against a slide of 0.1-1 s). A finger given an :class:`Inertia` (a geared motor's
  armature: the Menagerie 2F-85's I/C is 33-39 ms against slides of 35-140 ms) moves by
  ``I beta'' + C beta' = Q`` instead, I projected as the damping is, from its observed rate
  (:func:`inertial_slide_time`, docs/motion_calibration.md);
* the damping is viscous, ``joint`` (N m s/rad) at each of the two finger joints and
  ``actuator`` (N m s/rad) at the actuator input theta_a;
* the actuator applies the torque Ta, the springs T1 = -K1 (theta1 - rest1) and T2 = -K2
  (theta2 - rest2), the object is fixed and the contact normal does no work; with friction,
  the driving force is reduced by the friction band of paper sect. 4.2.2 in the proportion
  ``(|g| - band)/|g|``.

With q = (theta1, theta2) and q' = dq/dbeta = (-1, theta2'), the input angle's derivative is
``theta_a' = -ga1 + ga2 theta2'`` (virtual work, the generalised paper eq. 9; for the paper's
coaxial transmission ``ga1 = 1``, ``ga2 = -R``: ``theta_a' = -1 - R theta2'``), the
generalised force ``Q = Ta theta_a' - T1 + T2 theta2'`` and the damping ``M = c (1 +
theta2'^2) + c_a theta_a'^2``, so ``d beta/dt = Q / M`` and the time to the end is ``integral
of d beta / |d beta/dt|`` along the predicted path. A contact lost on the input's travel
limit (``DISTAL_CONTACT_LOST`` of
:func:`~grasp_state_monitor.core.march.kernel.input_limit_end`) adds a second phase: the
springs then peel the pad off with the input locked, at the quasi-static rate ``ds/dt = T .
u / (joint |u|^2)`` along ``u = (ga2, -ga1)``, until the pad has left the object by the
contact's ``separation`` (m; :func:`~grasp_state_monitor.core.march.kernel.peel_time`, the
equation in docs/motion_calibration.md). Every finger of the model is served: the
paper's and the planar ones (their offset pads through the trajectory family of
:meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.contact_family`). Units: m, rad,
N m, N m s/rad, s.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Any

from grasp_state_monitor.core.march import kernel
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.march.prediction import AnyFinger, Prediction
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.planar import as_planar
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
import numpy as np
from numpy.typing import NDArray

__all__ = ['CLOCK_DC_TOLERANCE', 'NO_INERTIA', 'Damping', 'Inertia', 'SlideClock', 'beta_rate',
           'inertial_slide_time', 'path_times', 'peel_time', 'slide_time', 'unit_inverse_rates']

FloatArray = NDArray[np.float64]

#: Samples of the path between the state and the end of its slide.
PATH_SAMPLES = 48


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


@dataclass(frozen=True)
class Inertia:
    """Inertia of the finger (kg m^2, in the finger's torque unit times s^2/rad).

    Projected on the slide as the damping is (:func:`inertial_slide_time`).

    Attributes:
        joint: Inertia at each of the two finger joints (e.g. a joint's armature).
        actuator: Inertia at the actuator input (the input link, the motor's reflected
            inertia as seen by the actuator's angle).
    """

    joint: float = 0.0
    actuator: float = 0.0

    @property
    def known(self) -> bool:
        """Whether any inertia is given (else the slide is quasi-static)."""
        return self.joint > 0.0 or self.actuator > 0.0


#: No inertia: the quasi-static slide (the default of every configuration).
NO_INERTIA = Inertia()


def beta_rate(finger: AnyFinger, family: ContactFamily, dc: float, betas: FloatArray,
              torque: float, damping: Damping, phi: float = 0.0) -> FloatArray:
    """Return d beta/dt (rad/s) of the damped quasi-static slide at samples of a trajectory.

    d theta1/dt is its opposite. See the module docstring for the model (paper eq. 9 for
    the input angle, sect. 4.2.2 for the friction band); theta2(beta) and its derivative
    come from the trajectory of eq. 14 (point) or 16-17 (circle) in closed form.

    Args:
        finger: The finger.
        family: Its contact trajectory family (a planar finger's: :meth:`~grasp_state_monitor.
            core.model.planar.PlanarFinger.contact_family`).
        dc: The trajectory (m).
        betas: Trajectory parameters (rad).
        torque: Actuation torque Ta (N m).
        damping: The finger's damping.
        phi: theta1 + beta along the trajectory (rad); theta1 = phi - beta.
    """
    flat = np.ascontiguousarray(betas, dtype=float).reshape(-1)
    rate: FloatArray = np.empty_like(flat)
    kernel.slide_rates(vector(as_planar(finger)), float(dc), float(family.radius), float(phi),
                       float(torque), flat, float(damping.joint), float(damping.actuator), rate)
    return rate.reshape(np.shape(betas))


def _progress(travel: float, stop_before: float, samples: int) -> FloatArray:
    """Distances (rad of beta) from the state at which the path is sampled.

    Uniform for a slide to an event at speed; geometric towards the end when the slide
    creeps to rest there (``stop_before`` > 0), where 1/rate grows like 1/distance.
    """
    unit = _unit(samples)
    if stop_before <= 0.0:
        return travel * unit
    out: FloatArray = travel - travel * np.exp(unit * math.log(stop_before / travel))
    return out


@functools.lru_cache(maxsize=8)
def _unit(samples: int) -> FloatArray:
    return np.linspace(0.0, 1.0, samples)


def slide_time(finger: AnyFinger, family: ContactFamily, dc: float, beta0: float,
               direction: int, travel: float, stop_before: float, torque: float,
               damping: Damping, samples: int = PATH_SAMPLES,
               phi: float = 0.0) -> tuple[FloatArray, FloatArray]:
    """Time along a slide, sampled: ``(distances from beta0 (rad), time to reach them (s))``.

    The path runs from ``beta0`` for ``travel - stop_before`` rad in the direction
    ``direction`` (sign of d beta/dt); the time is the trapezoidal integral of
    ``1 / |d beta/dt|`` (:func:`beta_rate`, on the trajectory ``(dc, phi)``). Where the
    model's rate vanishes or points the other way the time is infinite from there on.
    """
    dist = _progress(travel, stop_before, samples)
    rate = direction * beta_rate(finger, family, dc, beta0 + direction * dist, torque,
                                 damping, phi)
    moving = rate > 0.0
    if moving.all():
        inv = 1.0 / rate
    else:   # stuck or driven back from there on: the end is not reached
        inv = np.where(moving, 1.0 / np.where(moving, rate, 1.0), np.inf)
    times = np.zeros(samples)
    np.cumsum(0.5 * (inv[1:] + inv[:-1]) * (dist[1:] - dist[:-1]), out=times[1:])
    return dist, times


def inertial_slide_time(finger: AnyFinger, family: ContactFamily, dc: float, beta0: float,
                        direction: int, travel: float, stop_before: float, torque: float,
                        damping: Damping, inertia: Inertia, rate0: float,
                        samples: int = PATH_SAMPLES,
                        phi: float = 0.0) -> tuple[FloatArray, FloatArray]:
    """:func:`slide_time` of a slide with inertia that starts at the rate ``rate0`` (rad/s).

    ``I beta'' + C beta' = Q`` along the trajectory, with ``I = inertia.joint (1 + theta2'^2)
    + inertia.actuator theta_a'^2`` and C the damping of the same projection (virtual work,
    the module docstring), from ``|d beta/dt| = rate0`` (the state's observed rate along the
    motion; NaN: the quasi-static rate there):
    :func:`~grasp_state_monitor.core.march.kernel.inertial_times`.
    """
    dist = _progress(travel, stop_before, samples)
    inv = unit_inverse_rates(finger, family, dc, beta0 + direction * dist, direction, torque,
                             phi)
    return dist, path_times(dist, inv, damping, inertia, rate0)


def unit_inverse_rates(finger: AnyFinger, family: ContactFamily, dc: float, betas: FloatArray,
                       direction: int, torque: float, phi: float = 0.0
                       ) -> tuple[FloatArray, FloatArray]:
    """Return ``(|q'|^2 / Q, theta_a'^2 / Q)`` (s/rad per N m s/rad) at ``betas`` (rad).

    The inverse rates along the motion (``direction``, the sign of d beta/dt) of
    :func:`beta_rate` at unit damping on the joints only and on the input only: the time
    per rad of a quasi-static slide is ``joint |q'|^2 / Q + actuator theta_a'^2 / Q``.
    """
    with np.errstate(divide='ignore'):
        joint, actuator = (np.ascontiguousarray(1.0 / (direction * beta_rate(
            finger, family, dc, betas, torque, unit, phi)))
            for unit in (Damping(1.0, 0.0), Damping(0.0, 1.0)))
    return joint, actuator


def path_times(dist: FloatArray, inverse: tuple[FloatArray, FloatArray], damping: Damping,
               inertia: Inertia, rate0: float) -> FloatArray:
    """Time (s) to each of ``dist`` (rad) of a slide with inertia from ``rate0`` (rad/s).

    ``inverse``: :func:`unit_inverse_rates` at ``dist``;
    :func:`~grasp_state_monitor.core.march.kernel.inertial_times`. ``rate0`` NaN (unknown):
    the quasi-static rate there; negative (moving back): from rest.
    """
    if not rate0 >= 0.0:
        quasi = 1.0 / (damping.joint * inverse[0][0] + damping.actuator * inverse[1][0])
        rate0 = quasi if math.isnan(rate0) and quasi > 0.0 else 0.0
    times: FloatArray = np.empty(len(dist))
    kernel.inertial_times(np.ascontiguousarray(dist, dtype=float), inverse[0], inverse[1],
                          float(damping.joint), float(damping.actuator), float(inertia.joint),
                          float(inertia.actuator), float(rate0), times)
    return times


def peel_time(finger: AnyFinger, family: ContactFamily, damping: Damping, separation: float,
              theta1: float, prediction: Prediction) -> float:
    """Time (s) of the peel that ends a slide on the input's travel limit; 0 for other ends.

    From the end of the slide (``theta1`` (rad), the prediction's final k2 and theta2) the
    finger moves with the input locked until the pad has left the object by ``separation``
    (m): :func:`~grasp_state_monitor.core.march.kernel.peel_time` (kernel docstring, the
    virtual work of the locked finger along ``grad theta_a . u = 0``). The joint damping
    alone holds that motion.
    """
    return float(kernel.peel_time(vector(as_planar(finger)), float(theta1),
                                  float(prediction.final_k2), float(prediction.final_theta2),
                                  float(family.radius), float(damping.joint),
                                  float(separation)))


#: Relative tolerance on the trajectory parameter dc (with l1 + dc as the scale) within
#: which :class:`SlideClock` reads the time of a state from the kept slide's table. The time
#: left is a smooth function of dc at a given travel left: a change of dc by this much moves
#: it by about 0.1 % (1 % at 1e-3), while measured states of one slide drift across
#: neighbouring trajectories (MuJoCo's soft contacts: about 1e-3 over a slide).
CLOCK_DC_TOLERANCE = 1e-4


class SlideClock:
    """Time to the end of a predicted slide, for the successive states of one live finger.

    The time left is sampled along the slide (:func:`slide_time`) as a function of the
    travel left, and the table is kept: a later state of the same slide, or of a slide on a
    neighbouring trajectory (within its ``tolerance``, in dc and in phi = theta1 +
    beta) in the same direction at the same torque with the same kind of end, is answered by
    one interpolation at its own travel left.

    Args:
        finger: The finger (the paper's or a planar one).
        shape: Local object shape at the distal contact.
        damping: The finger's damping (see :class:`Damping`).
        tolerance: The relative tolerance on dc (and the tolerance on phi, rad) of a kept
            table (default :data:`CLOCK_DC_TOLERANCE`).
        separation: How far (m) the pad must leave the object before the contact is gone:
            the contact's compression where a slide reaches the input's travel limit; the
            peel of a loss there is timed over it (:func:`peel_time`). 0: a rigid contact,
            gone at once.
        inertia: The finger's inertia (see :class:`Inertia`; default none: the quasi-static
            slide). With inertia a state's time depends on its observed rate too: the kept
            path holds the unit inverse rates (:func:`unit_inverse_rates`), and each state
            is integrated from its rate over the part still ahead of it (:func:`path_times`,
            the same motion as :func:`inertial_slide_time`).
    """

    def __init__(self, finger: AnyFinger, shape: ContactShape, damping: Damping,
                 tolerance: float = CLOCK_DC_TOLERANCE, separation: float = 0.0,
                 inertia: Inertia = NO_INERTIA) -> None:
        self.finger = finger
        self.shape = shape
        self.damping = damping
        self.inertia = inertia
        self.tolerance = tolerance
        self.separation = separation
        self._model = as_planar(finger)
        self._radius = shape.radius if shape.kind == 'circle' else 0.0
        # (torque, direction, stop, dc, travel left (ascending), time left, phi, whether
        # it ends in a peel) of the kept slide.
        self._kept: tuple[float, int, float, float, FloatArray, FloatArray, float,
                          bool] | None = None
        # With inertia, the same key with the travel left (ascending), the unit inverse
        # rates there and the peel's time, of the kept path.
        self._path: tuple[float, int, float, float, FloatArray,
                          tuple[FloatArray, FloatArray], float, bool, float] | None = None
        #: Number of slides sampled.
        self.sampled = 0

    def _start(self, k2: float, theta2: float, prediction: Prediction
               ) -> tuple[ContactFamily, float, float]:
        """Return the family, dc and beta of the contact whose slide was predicted."""
        model = self._model
        if self.shape.kind != 'line':
            dc, beta = model.point_trajectory(k2, theta2, self._radius)
            return model.contact_family(self._radius), dc, beta
        # A line slides on one of its vertices: the one on the end state's trajectory.
        ends = model.trajectory(prediction.final_k2, prediction.final_theta2)
        k2b = min(k2 + self.shape.length, model.l2)
        dcs, betas = model.trajectory(np.array([k2, k2b]), np.array([theta2, theta2]))
        i = int(np.argmin(np.abs(dcs - float(ends[0]))))
        return model.contact_family(), float(dcs[i]), float(betas[i])

    def time_to_event(self, k2: float, theta2: float, torque: float, prediction: Prediction,
                      rest_travel: float, theta1: float = math.nan,
                      rate: float = math.nan) -> float:
        """Time (s) until the predicted end of the slide of (k2 (m), theta2 (rad)) at Ta.

        A stable end counts as reached ``rest_travel`` rad of theta1 before it (where the
        level says "at rest"); an ejection, a contact loss or a degeneracy at the event. 0
        when there is no travel left by that rule, inf when the model has the finger stuck.
        ``theta1`` (rad) is the state's proximal angle, needed by a finger whose answers
        depend on it (not read for the paper's finger); ``rate`` its observed d theta1/dt
        (rad/s; NaN: unknown), the start of a slide with inertia (not read without).
        """
        travel = prediction.travel
        stop = rest_travel if prediction.outcome.is_stable else 0.0
        if travel <= stop or prediction.theta1_direction == 0:
            return 0.0
        direction = -prediction.theta1_direction
        fam, dc, beta0 = self._start(k2, theta2, prediction)
        phi = 0.0 if self._model.theta1_free else theta1 + beta0
        left = travel - stop
        peeled = prediction.outcome is Outcome.DISTAL_CONTACT_LOST and self.separation > 0.0
        if self.inertia.known:
            return self._inertial(fam, dc, beta0, direction, travel, stop, torque, phi,
                                  prediction, prediction.theta1_direction * rate, peeled)
        kept = self._kept
        if kept is not None and self._fits(kept, (torque, direction, stop, dc, left, phi,
                                                  peeled)):
            return float(np.interp(left, kept[4], kept[5]))
        dist, times = slide_time(self._model, fam, dc, beta0, direction, travel, stop, torque,
                                 self.damping, phi=phi)
        peel = (peel_time(self._model, fam, self.damping, self.separation,
                          phi - beta0 - direction * travel, prediction) if peeled else 0.0)
        self.sampled += 1
        self._kept = (torque, direction, stop, dc,
                      np.ascontiguousarray((dist[-1] - dist)[::-1]),
                      np.ascontiguousarray((times[-1] - times + peel)[::-1]), phi, peeled)
        return float(times[-1] + peel)

    def _fits(self, kept: tuple[Any, ...], key: tuple[float, int, float, float, float, float,
                                                      bool]) -> bool:
        """Whether a kept table (or path) serves a slide (the class docstring's tolerance).

        ``key``: ``(torque, direction, stop, dc, travel left, phi, whether it ends in a
        peel)``.
        """
        torque, direction, stop, dc, left, phi, peeled = key
        return bool(kept[0] == torque and kept[1] == direction and kept[2] == stop
                    and left <= kept[4][-1]
                    and abs(kept[3] - dc) <= self.tolerance * (self._model.l1 + dc)
                    and abs(kept[6] - phi) <= self.tolerance and kept[7] == peeled)

    def _inertial(self, fam: ContactFamily, dc: float, beta0: float, direction: int,
                  travel: float, stop: float, torque: float, phi: float,
                  prediction: Prediction, rate: float, peeled: bool) -> float:
        """Time (s) to the end of a slide with inertia from its rate along the motion (rad/s).

        The path's unit inverse rates are kept as the quasi-static table is; a later state
        is integrated (:func:`path_times`) over the part of the kept path still ahead of it.
        """
        left = travel - stop
        kept = self._path
        if kept is None or not self._fits(kept, (torque, direction, stop, dc, left, phi,
                                                 peeled)):
            dist = _progress(travel, stop, PATH_SAMPLES)
            inv = unit_inverse_rates(self._model, fam, dc, beta0 + direction * dist,
                                     direction, torque, phi)
            peel = (peel_time(self._model, fam, self.damping, self.separation,
                              phi - beta0 - direction * travel, prediction) if peeled else 0.0)
            self.sampled += 1
            kept = self._path = (torque, direction, stop, dc, (dist[-1] - dist)[::-1],
                                 (inv[0][::-1], inv[1][::-1]), phi, peeled, peel)
        remaining, inverse = kept[4], kept[5]
        ahead = int(np.searchsorted(remaining, left))     # the samples still ahead
        path = np.concatenate(([0.0], left - remaining[ahead - 1::-1] if ahead else []))
        joint, actuator = (np.ascontiguousarray(np.concatenate(
            ([np.interp(left, remaining, r)], r[ahead - 1::-1] if ahead else [])))
            for r in inverse)
        if len(path) < 2:
            return kept[8]
        times = path_times(path, (joint, actuator), self.damping, self.inertia, rate)
        return float(times[-1] + kept[8])
