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
is ``integral of d beta / |d beta/dt|`` along the predicted path.

A planar finger (:class:`~grasp_state_monitor.core.planar.PlanarFinger`) moves the same way
with the generalised eq. 9: ``theta_a' = ga1 theta1' + ga2 theta2'`` (the loop closure's
gradient), springs at both joints and ``theta1 = phi - beta`` along the trajectory of its
offset pad (:func:`planar_beta_rate`; frictionless). Units: m, rad, N m, N m s/rad, s.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.prediction import Prediction
from grasp_state_monitor.core.sliding import _r_table, ContactFamily
import numpy as np
from numpy.typing import NDArray

__all__ = ['CLOCK_DC_TOLERANCE', 'Damping', 'SlideClock', 'beta_rate', 'planar_beta_rate',
           'slide_time']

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


def beta_rate(finger: Finger, family: ContactFamily, dc: float, betas: FloatArray,
              torque: float, damping: Damping) -> FloatArray:
    """Return d beta/dt (rad/s) of the damped quasi-static slide at samples of a trajectory.

    d theta1/dt is its opposite. See the module docstring for the model (paper eq. 9 for
    the input angle, sect. 4.2.2 for the friction band); theta2(beta) and its derivative
    come from the trajectory of eq. 14 (point) or 16-17 (circle) in closed form.

    Args:
        finger: The finger.
        family: Its contact trajectory family.
        dc: The trajectory (m).
        betas: Trajectory parameters (rad).
        torque: Actuation torque Ta (N m).
        damping: The finger's damping.
    """
    k2s, ths, dth2 = _path(family, dc, betas)
    th_tab, r_tab = _r_table(finger)
    r = np.interp(ths, th_tab, r_tab)
    spring = finger.spring
    t2 = -spring.stiffness * (ths - spring.rest_angle)
    da = -1.0 - r * dth2
    q = torque * da + t2 * dth2
    if finger.friction > 0.0:
        n = t2 - r * torque
        g = k2s * (torque * (1.0 + r) - t2) - finger.l1 * np.cos(ths) * n
        band = finger.l1 * finger.friction * np.abs(np.sin(ths)) * np.maximum(n, 0.0)
        ga = np.abs(g)
        q = q * (np.maximum(ga - band, 0.0) / np.maximum(ga, 1e-300))
    m = damping.joint * (1.0 + dth2 * dth2) + damping.actuator * da * da
    rate: FloatArray = q / m
    return rate


def planar_beta_rate(finger: PlanarFinger, family: ContactFamily, dc: float, phi: float,
                     betas: FloatArray, torque: float, damping: Damping) -> FloatArray:
    """Return d beta/dt (rad/s) of a planar finger's damped slide at samples of a trajectory.

    The model of :func:`beta_rate` with the generalised eq. 9: per unit beta, theta1' = -1,
    theta2' from the trajectory (``family`` is the finger's
    :meth:`~grasp_state_monitor.core.planar.PlanarFinger.contact_family`, whose angle is
    theta2 + the pad's angle), ``theta_a' = -ga1 + ga2 theta2'``, the generalised force
    ``Q = tau . q'`` with the joint torques of
    :meth:`~grasp_state_monitor.core.planar.PlanarFinger.joint_torques` (Ta and both
    springs) and the damping ``c (1 + theta2'^2) + c_a theta_a'^2``. Frictionless.

    Args:
        finger: The planar finger.
        family: Its contact trajectory family (of the object's radius).
        dc: The trajectory (m).
        phi: ``theta1 + beta`` along it (rad).
        betas: Trajectory parameters (rad).
        torque: Actuation torque Ta (N m).
        damping: The finger's damping.
    """
    _, angles, dth2 = _path(family, dc, betas)
    th1 = phi - betas
    ths = angles - finger.distal_surface.angle
    ga1, ga2 = finger.gradient(th1, ths)
    tau1, tau2 = finger.joint_torques(th1, ths, torque)
    da = -ga1 + ga2 * dth2
    m = damping.joint * (1.0 + dth2 * dth2) + damping.actuator * da * da
    with np.errstate(divide='ignore', invalid='ignore'):
        rate: FloatArray = (-tau1 + tau2 * dth2) / m
    return rate


def _path(family: ContactFamily, dc: float, betas: FloatArray
          ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return k2 (m), theta2 (rad) and d theta2/d beta along trajectory ``dc`` (eq. 14-17).

    The contact centre seen from the distal joint is ``w = dc (cos beta, sin beta) - (l1,
    0)``; for a point theta2 is its polar angle, for a circle of radius Rc the polar angle
    less ``atan2(Rc, k2)`` with ``k2 = sqrt(|w|^2 - Rc^2)`` (as
    :meth:`~grasp_state_monitor.core.sliding.ContactFamily.to_state`).
    """
    c, s = np.cos(betas), np.sin(betas)
    wx, wy = dc * c - family.l1, dc * s
    w2 = wx * wx + wy * wy
    # dw/dbeta = dc (-sin beta, cos beta) = (-wy, wx + l1)
    dphi = (wx * (wx + family.l1) + wy * wy) / w2
    polar = np.arctan2(wy, wx)
    rc = family.radius
    if rc == 0.0:
        return np.sqrt(w2), polar, dphi
    kk = w2 - rc * rc
    k2s = np.sign(kk) * np.sqrt(np.abs(kk))
    dk = (-wx * wy + wy * (wx + family.l1)) / np.where(k2s != 0.0, k2s, np.inf)
    ths = polar - np.arctan2(rc, np.maximum(k2s, 0.0))
    return k2s, (ths + math.pi) % (2 * math.pi) - math.pi, dphi + rc * dk / (rc * rc + k2s * k2s)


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


def slide_time(finger: Finger | PlanarFinger, family: ContactFamily, dc: float, beta0: float,
               direction: int, travel: float, stop_before: float, torque: float,
               damping: Damping, samples: int = PATH_SAMPLES, phi: float = math.nan
               ) -> tuple[FloatArray, FloatArray]:
    """Time along a slide, sampled: ``(distances from beta0 (rad), time to reach them (s))``.

    The path runs from ``beta0`` for ``travel - stop_before`` rad in the direction
    ``direction`` (sign of d beta/dt); the time is the trapezoidal integral of
    ``1 / |d beta/dt|`` (:func:`beta_rate`, or :func:`planar_beta_rate` for a planar finger,
    whose ``phi = theta1 + beta`` (rad) it needs). Where the model's rate vanishes or points
    the other way the time is infinite from there on.
    """
    dist = _progress(travel, stop_before, samples)
    betas = beta0 + direction * dist
    if isinstance(finger, PlanarFinger):
        rate = direction * planar_beta_rate(finger, family, dc, phi, betas, torque, damping)
    else:
        rate = direction * beta_rate(finger, family, dc, betas, torque, damping)
    moving = rate > 0.0
    if moving.all():
        inv = 1.0 / rate
    else:   # stuck or driven back from there on: the end is not reached
        inv = np.where(moving, 1.0 / np.where(moving, rate, 1.0), np.inf)
    times = np.zeros(samples)
    np.cumsum(0.5 * (inv[1:] + inv[:-1]) * (dist[1:] - dist[:-1]), out=times[1:])
    return dist, times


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
    neighbouring trajectory (within :data:`CLOCK_DC_TOLERANCE`) in the same direction at the
    same torque with the same kind of end, is answered by one interpolation at its own
    travel left.

    A planar finger's slides (:func:`planar_beta_rate`) take a point or a circle (a line is
    timed as a point); their state needs theta1 too.

    Args:
        finger: The finger, the paper's or a planar one.
        shape: Local object shape at the distal contact.
        damping: The finger's damping (see :class:`Damping`).
        tolerance: The relative tolerance on dc of a kept table (default
            :data:`CLOCK_DC_TOLERANCE`).
    """

    def __init__(self, finger: Finger | PlanarFinger, shape: ContactShape,
                 damping: Damping, tolerance: float = CLOCK_DC_TOLERANCE) -> None:
        self.finger = finger
        self.shape = shape
        self.damping = damping
        self.tolerance = tolerance
        radius = shape.radius if shape.kind == 'circle' else 0.0
        self._family = ContactFamily(finger.l1, radius)
        #: The pad's angle that the family's angles include (planar fingers), else None.
        self._angle: float | None = None
        if isinstance(finger, PlanarFinger):
            self._family = finger.contact_family(radius)
            self._angle = finger.distal_surface.angle
        self._point = ContactFamily(finger.l1)
        # (torque, direction, stop, dc, phi, travel left (ascending), time left) of the kept
        # slide (phi: theta1 + beta of a planar finger's slide, NaN otherwise).
        self._kept: tuple[float, int, float, float, float, list[float], list[float]] | None = (
            None)
        #: Number of slides sampled.
        self.sampled = 0

    def _start(self, k2: float, theta2: float, prediction: Prediction
               ) -> tuple[ContactFamily, float, float]:
        """Return the family, dc and beta of the contact whose slide was predicted."""
        if self._angle is not None or self.shape.kind != 'line':
            fam = self._family
            dc, beta = fam.to_param(np.array(k2), np.array(theta2 + (self._angle or 0.0)))
            return fam, float(dc), float(beta)
        # A line slides on one of its vertices: the one on the end state's trajectory.
        fam = self._point
        ends = fam.to_param(np.array(prediction.final_k2), np.array(prediction.final_theta2))
        k2b = min(k2 + self.shape.length, self.finger.l2)
        dcs, betas = fam.to_param(np.array([k2, k2b]), np.array([theta2, theta2]))
        i = int(np.argmin(np.abs(dcs - float(ends[0]))))
        return fam, float(dcs[i]), float(betas[i])

    def time_to_event(self, k2: float, theta2: float, torque: float, prediction: Prediction,
                      rest_travel: float, theta1: float = math.nan) -> float:
        """Time (s) until the predicted end of the slide of (k2 (m), theta2 (rad)) at Ta.

        A stable end counts as reached ``rest_travel`` rad of theta1 before it (where the
        level says "at rest"); an ejection, a contact loss or a degeneracy at the event. 0
        when there is no travel left by that rule, inf when the model has the finger stuck.
        A planar finger's state needs ``theta1`` (rad).
        """
        travel = prediction.travel
        stop = rest_travel if prediction.outcome.is_stable else 0.0
        if travel <= stop or prediction.theta1_direction == 0:
            return 0.0
        direction = -prediction.theta1_direction
        fam, dc, beta0 = self._start(k2, theta2, prediction)
        phi = theta1 + beta0 if self._angle is not None else math.nan
        left = travel - stop
        kept = self._kept
        if (kept is not None and kept[0] == torque and kept[1] == direction
                and kept[2] == stop and left <= kept[5][-1]
                and abs(kept[3] - dc) <= self.tolerance * (self.finger.l1 + dc)
                and not abs(kept[4] - phi) > self.tolerance):
            return float(np.interp(left, kept[5], kept[6]))
        dist, times = slide_time(self.finger, fam, dc, beta0, direction, travel, stop, torque,
                                 self.damping, phi=phi)
        self.sampled += 1
        self._kept = (torque, direction, stop, dc, phi, (dist[-1] - dist)[::-1].tolist(),
                      (times[-1] - times)[::-1].tolist())
        return float(times[-1])
