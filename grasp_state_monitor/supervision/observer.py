"""An observer of the joints that are not measured: from the actuator angle and a tactile pad.

An underactuated finger is under-sensed by design: a Robotiq 2F-85 reports its driver's
position (gPO, 256 steps over 0.8 rad: no velocity, no effort), a tendon hand its motors.
:class:`JointObserver` estimates theta1 and theta2 from that angle theta_a alone, with the
distal contact of a tactile pad (:mod:`~grasp_state_monitor.supervision.tactile`), for any
planar finger of the package whose actuator angle is measured (:class:`PlanarFinger`; the
paper's fingers too, through :meth:`PlanarFinger.from_finger`). Its physics:

* **rigid**: before contact the finger closes in its pre-contact mode
  (:func:`~grasp_state_monitor.supervision.curves.precontact_curve`: the 2F-85's coupler on
  its stop, a tendon finger's distal joint on its limit), so theta1 and theta2 are
  functions of theta_a. That holds while the closing is slow (a position servo's speed);
  a fast closing flexes the finger in free space (the 2F-85's coupler leaves its stop by
  0.10-0.36 rad under a constant 0.5-2.5 N m from rest). The observer detects it from the
  driver's own motion: above ``rigid_rate_max`` (rad/s of theta_a) the mode is **flexed**
  and theta1's deviation grows by ``flex_per_rate`` per rad/s. With the pad's gyroscope
  (:meth:`JointObserver.on_gyro`: the distal phalanx's rate about the joint axes,
  d(theta1 + theta2)/dt) the flex is measured instead: the absolute angle
  phi = theta1 + theta2 of the distal phalanx starts as the pre-contact mode's once the
  driver has stood still for ``stall_time``, then the gyroscope's rate is integrated
  (through contacts too; extrapolated at its last rate to a newer driver sample); a
  gyroscope sample of the driver's instant that puts phi within three deviations of the
  pre-contact mode's confirms that mode and resets phi to it (its drift goes). Free, the
  state is where the level set of theta_a meets phi (Newton's method along it). Its
  deviations come from the gyroscope's noise and bias (``gyro_sigma``, ``gyro_bias``) and
  the quantisation of theta_a. A contact met so (or assumed flexed) is anchored again at
  its first rest, where theta_a is free of the impact's compliance;
* **contact**: at the first contact the rigid state and the pad's location fix the object
  (a point, or a circle of the configured radius) in the palm; the paper's sliding analysis
  keeps it fixed, so the finger moves along the contact trajectory through it
  (:func:`~grasp_state_monitor.supervision.curves.contact_curve`) and theta_a gives theta1,
  theta2 and k2. The pad's location is then a second, independent measurement of k2; their
  normalised difference is the **residual**; beyond ``residual_gate`` the object moves
  (mode **moving**) and the deviations grow by the difference;
* **lost**: for ``lost_hold`` s after the pad lost the contact, the rigid reading with the
  deviation of the last contact's state from it; a contact that comes back on the fixed
  object (its k2 where the last trajectory puts it) resumes that trajectory;
* **not_observable**: a stream that starts with the pad already in contact (no onset seen)
  has no anchor: nothing is estimated, and the reason is given.

The proximal phalanx has no sensor. With ``proximal_contact = 'infer'`` a proximal contact
is inferred where the physics shows it: the driver stands still for ``stall_time`` s while
the distal contact alone would close the proximal phalanx (f1 > ``proximal_force_ratio``
f2 at the estimate, paper eq. 1-2, for every friction ratio of the pad's cone) off every
limit by three of theta1's deviations; otherwise it is assumed absent, and each estimate
says which (``proximal_source``).

Deviations (one sigma) come from a first-order propagation: the quantisation of theta_a
(``input_step / sqrt(12)``), the model (``model_sigma``), the pad's location at the onset
and the flex, each a perturbed trajectory read at the same theta_a. Units: rad, rad/s, m,
N m, s.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import functools
import math
from typing import NamedTuple

from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.supervision import estimator_kernel as kernel
from grasp_state_monitor.supervision.curves import (
    contact_curves,
    Curve,
    Fit,
    FloatArray,
    level_theta2,
    precontact_curve,
    SAMPLES,
)
import numpy as np
from numpy.typing import NDArray

__all__ = ['MODES', 'PROXIMAL_CONTACT', 'Estimate', 'JointObserver', 'ObserverSettings']

#: The observer's modes (see the module docstring).
MODES = ('rigid', 'flexed', 'contact', 'moving', 'lost', 'not_observable')
#: What the observer does about the unsensed proximal phalanx.
PROXIMAL_CONTACT = ('infer', 'assume_absent')
#: Why a stream is not observable.
NOT_OBSERVABLE = ('not observable: the pad was in contact when the stream began (no contact '
                  'onset seen, no IMU), so the object is not located; the estimate resumes '
                  'once the pad is free')
_NAN = math.nan
#: A proximal contact is inferred only from an estimate whose theta1 is this sure (rad) ...
PROXIMAL_SIGMA_MAX = 0.02
#: ... at least this far (rad) off the transmission's stop and the input's travel limits.
LIMIT_MARGIN = 1e-3
#: Samples of a contact trajectory's table over the proximal joint range (1.8 mrad of the
#: 2F-85's theta1 apart; each fit's parabola refines it: the catalogue's RMS errors are those
#: of 1201 samples to 0.1 mrad and 0.01 mm, and its onset costs half).
NOMINAL_SAMPLES = SAMPLES // 2 + 1
#: Samples of a perturbed trajectory's table (it gives deviations only: a quarter of the
#: nominal's).
PERTURBED_SAMPLES = SAMPLES // 8 + 1
#: Stamps (s) of a gyroscope sample and a driver sample this close are of one instant.
SAME_INSTANT_S = 1e-3
#: Distance (rad of theta1) along a contact trajectory after which the deviations of the
#: perturbed trajectories are propagated anew (about two samples of its table).
REPROPAGATE = 2e-3


@dataclass(frozen=True)
class ObserverSettings:
    """How the observer reads a finger (units in the names' docs).

    Attributes:
        precontact: The pre-contact mode, one of
            :data:`~grasp_state_monitor.supervision.curves.PRECONTACT_MODES`.
        radius: Object radius at the distal contact (m), 0 for a point.
        input_step: Quantisation step of the measured actuator angle (rad).
        rigid_rate_max: |d theta_a/dt| (rad/s) above which a free closing flexes.
        flex_per_rate: Deviation of theta1 (rad) per rad/s of theta_a above it.
        rate_window: Span (s) of the finite difference of theta_a.
        model_sigma: Deviation (rad) of the model's angles (geometry, compliance).
        residual_gate: Normalised residual beyond which the object moves.
        proximal_contact: 'infer' or 'assume_absent'.
        stall_time: Time (s) the actuator must stand still to infer a proximal contact.
        proximal_force_ratio: f1 / f2 above which a stalled distal-only state needs one.
        lost_hold: Time (s) after a loss of the distal contact spent in mode 'lost'.
        gyro_sigma: White noise of the gyroscope's rate about the joint axes (rad/s).
        gyro_bias: Bias (rad/s) of that rate, integrated into phi's deviation.
    """

    precontact: str = 'coupler_stop'
    radius: float = 0.0
    input_step: float = 0.8 / 255.0
    rigid_rate_max: float = 3.0
    flex_per_rate: float = 0.012
    rate_window: float = 0.05
    model_sigma: float = 1e-3
    residual_gate: float = 3.0
    proximal_contact: str = 'infer'
    stall_time: float = 0.1
    proximal_force_ratio: float = 0.2
    lost_hold: float = 0.3
    gyro_sigma: float = 0.005
    gyro_bias: float = 0.002

    @property
    def input_sigma(self) -> float:
        """Deviation (rad) of a quantised actuator angle: ``input_step / sqrt(12)``."""
        return self.input_step / math.sqrt(12.0)


class Estimate(NamedTuple):
    """The observer's estimate at one actuator sample (a named tuple: made per sample).

    Attributes:
        theta1: Proximal joint angle (rad), NaN when not observable.
        theta2: Distal joint angle (rad), NaN when not observable.
        k2: Distal contact location (m), NaN without a contact.
        sigma_theta1: Deviation of theta1 (rad).
        sigma_theta2: Deviation of theta2 (rad).
        sigma_k2: Deviation of k2 (m), NaN without a contact.
        residual: Pad location minus trajectory location over their joint deviation
            (unitless), NaN without a contact.
        mode: One of :data:`MODES`.
        reason: Why the mode is what it is, in words.
        proximal: Whether a proximal contact is inferred.
        proximal_source: 'assumed absent', 'inferred' or 'not inferred'.
    """

    theta1: float
    theta2: float
    k2: float
    sigma_theta1: float
    sigma_theta2: float
    sigma_k2: float
    residual: float
    mode: str
    reason: str
    proximal: bool = False
    proximal_source: str = 'assumed absent'


class _Free(NamedTuple):
    """The state without a contact: ``(theta1, theta2)`` (rad), deviations, flex (rad).

    ``gyro``: measured through the gyroscope (else the pre-contact mode's reading);
    ``spread``: the part of theta1's deviation (rad) that the flex brings (assumed from the
    driver's speed, or measured: the gyroscope's); ``provisional``: phi extrapolated past
    the last gyroscope sample.
    """

    theta1: float
    theta2: float
    sigma1: float
    sigma2: float
    flex: float
    gyro: bool
    spread: float = 0.0
    provisional: bool = False


class _Anchor:
    """The fixed object of a contact: its trajectory and the perturbed ones (for sigmas).

    ``spread`` holds the variances (rad^2, rad^2, m^2) the perturbed trajectories add,
    propagated at ``spread_at`` (theta1, rad) and kept until the fit moves
    :data:`REPROPAGATE` along the trajectory (they vary with the place on it, slowly).
    """

    def __init__(self, nominal: Curve, perturbed: list[Curve], pad_sigma: float,
                 flexed: bool = False) -> None:
        self.nominal = nominal
        self.perturbed = perturbed
        self.pad_sigma = pad_sigma
        self.flexed = flexed
        self.spread = (0.0, 0.0, 0.0)
        self.spread_at = _NAN
        self.provisional = _NAN   # the onset's stamp (s) while its phi was extrapolated

    def variances(self, fit: Fit, theta_a: float, sigma_a: float, x: float,
                  sigma_x: float, reference: bool = False) -> tuple[float, float, float]:
        """Return the perturbed trajectories' variances at ``fit`` (see the class).

        ``reference``: fit them with :meth:`Curve.fit_reference` (Python).
        """
        if abs(fit.theta1 - self.spread_at) < REPROPAGATE:
            return self.spread
        var = [0.0, 0.0, 0.0]
        for curve in self.perturbed:
            fitted = curve.fit_reference if reference else curve.fit
            other = fitted(theta_a, sigma_a, x, sigma_x)
            for i, d in enumerate((other.theta1 - fit.theta1, other.theta2 - fit.theta2,
                                   other.k2 - fit.k2)):
                var[i] += d * d
        self.spread, self.spread_at = (var[0], var[1], var[2]), fit.theta1
        return self.spread


#: An :class:`Estimate` of all its fields, in order (``tuple.__new__``: no Python frame).
_new_estimate = functools.partial(tuple.__new__, Estimate)


def _fit_of(found: tuple[float, ...]) -> Fit:
    """Return the fit of ``curve_fit``'s values (the first nine of ``contact_step``'s)."""
    return Fit(found[0], found[1], found[2], found[3], (found[4], found[5], found[6]),
               found[7] > 0.0, found[8])


class JointObserver:
    """Estimate a finger's joints from its actuator angle and its pad (module docstring).

    Args:
        finger: The finger (its transmission, joint ranges, pad).
        settings: How it is read.
        compiled: Whether the step on a contact trajectory is the compiled one
            (:func:`~grasp_state_monitor.supervision.estimator_kernel.contact_step`) or its
            Python reference (the same floats; the tests compare the two).

    Attributes:
        estimate: The latest estimate, None before the first actuator sample (read it;
            the observer sets it).
    """

    def __init__(self, finger: PlanarFinger, settings: ObserverSettings,
                 compiled: bool = True) -> None:
        self.finger = finger
        self.settings = settings
        self.compiled = compiled
        self._rigid = precontact_curve(finger, settings.precontact)
        # The deviation (rad) of theta_a on a contact trajectory: quantisation and model.
        self._sigma_a = math.hypot(settings.input_sigma, settings.model_sigma)
        # What the steps read of the configuration, made once.
        self._model_var = settings.model_sigma ** 2
        self._input_sigma = settings.input_sigma
        self._infer = settings.proximal_contact == 'infer'
        self._stall_k2 = REPROPAGATE * finger.l2
        self._window, self._half_step = settings.rate_window, 0.5 * settings.input_step
        # contact_step's last arguments: the model's variance, the gate, l2, REPROPAGATE.
        self._step = (self._model_var, settings.residual_gate, finger.l2, REPROPAGATE)
        self._rigid_reason = f'free closing in the pre-contact mode ({settings.precontact})'
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next contact needs an onset again."""
        self._inputs: deque[tuple[float, float]] = deque()
        self._theta_a = _NAN
        self._moved_s = _NAN
        self._anchor: _Anchor | None = None
        self._last: _Anchor | None = None
        self._free_seen = False
        self._unobservable = False
        self._pad = (_NAN, _NAN)   # (location (m), deviation (m)) of the latest contact
        self._lost_s = _NAN
        self._lost_gap = 0.0
        self.estimate: Estimate | None = None
        self._input_s = _NAN
        self._stall = (_NAN, _NAN, _NAN, False)   # the last forces' (theta1, k2, Ta, verdict)
        self._gyro = False       # a gyroscope feeds phi = theta1 + theta2
        self._phi = _NAN         # phi (rad), its stamp (s), noise variance and bias (rad)
        self._phi_s = _NAN
        self._phi_var = 0.0
        self._phi_drift = 0.0
        self._phi_rate = 0.0     # the latest gyroscope rate (rad/s)

    # -- the actuator -----------------------------------------------------------------------

    def rate(self) -> float:
        """Return d theta_a/dt (rad/s) over the last ``rate_window`` s (0 with one sample)."""
        q = self._inputs
        if len(q) < 2 or q[-1][0] <= q[0][0]:
            return 0.0
        return (q[-1][1] - q[0][1]) / (q[-1][0] - q[0][0])

    def on_input(self, stamp_s: float, theta_a: float, torque: float) -> Estimate:
        """Take an actuator sample: theta_a (rad) at ``stamp_s`` (s), Ta (N m); estimate."""
        q = self._inputs
        q.append((stamp_s, theta_a))
        oldest = stamp_s - self._window
        while len(q) > 2 and q[0][0] < oldest:
            q.popleft()
        if not abs(theta_a - self._theta_a) < self._half_step:
            self._moved_s = stamp_s
        self._theta_a = theta_a
        self._input_s = stamp_s
        if self._unobservable:
            est = Estimate(_NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, 'not_observable',
                           NOT_OBSERVABLE)
        elif self._anchor is not None:
            est = self._in_contact(stamp_s, theta_a, torque)
        else:
            est = self._free(stamp_s, theta_a)
        self.estimate = est
        return est

    def _free(self, stamp_s: float, theta_a: float) -> Estimate:
        """Estimate without a contact: the pre-contact mode, flexed or lost (docstring)."""
        s = self.settings
        st = self._free_state(stamp_s, theta_a)
        t1, t2, sig1, sig2 = st.theta1, st.theta2, st.sigma1, st.sigma2
        if self._holding(stamp_s):
            gap = 0.0 if st.gyro else self._lost_gap
            return Estimate(t1, t2, _NAN, math.hypot(sig1, gap), math.hypot(sig2, gap), _NAN,
                            _NAN, 'lost', f'distal contact lost {stamp_s - self._lost_s:.3f} s '
                            'ago: the finger returns to its pre-contact mode')
        if st.gyro and st.flex > 3.0 * sig1:
            return Estimate(t1, t2, _NAN, sig1, sig2, _NAN, _NAN, 'flexed',
                            f'flexed in free space by {st.flex:.3f} rad of theta1, measured '
                            "by the pad's gyroscope")
        if not st.gyro and st.flex > 0.0:
            return Estimate(t1, t2, _NAN, sig1, sig2, _NAN, _NAN, 'flexed',
                            f'closing at {abs(self.rate()):.2f} rad/s (rigid up to '
                            f'{s.rigid_rate_max:g}): the finger may flex in free space')
        return Estimate(t1, t2, _NAN, sig1, sig2, _NAN, _NAN, 'rigid', self._rigid_reason)

    def _stalled(self, stamp_s: float) -> bool:
        """Whether the actuator has stood still for ``stall_time`` at ``stamp_s`` (s).

        Within :data:`SAME_INSTANT_S`: stamps of a 100 Hz stream read from nanoseconds and
        from floats differ in their last bits, and ``stall_time`` is often a whole number
        of sample periods.
        """
        return stamp_s - self._moved_s >= self.settings.stall_time - SAME_INSTANT_S

    def _holding(self, stamp_s: float) -> bool:
        """Whether ``stamp_s`` (s) lies within ``lost_hold`` of the last loss of contact."""
        return stamp_s - self._lost_s <= self.settings.lost_hold + SAME_INSTANT_S

    def _free_state(self, stamp_s: float, theta_a: float) -> _Free:
        """Return the state without a contact: the pre-contact mode's or the gyroscope's.

        While the driver is slow and no loss is being held, phi is set to the pre-contact
        mode's (the gyroscope's integral starts there).
        """
        s = self.settings
        t1, t2, _ = self._rigid.read(theta_a)
        u1, u2, _ = self._rigid.read(theta_a + self._input_sigma)
        if (self._phi != self._phi and self._stalled(stamp_s)
                and not self._holding(stamp_s)):
            self._set_phi(stamp_s, t1 + t2, 0.0)
        elif self._gyro and self._phi == self._phi and not self._phi_agrees(stamp_s, t1 + t2):
            level = self._level_state(stamp_s, theta_a, t1, t2)
            if level is not None:
                return level
        if self._gyro:
            return _Free(t1, t2, math.hypot(u1 - t1, s.model_sigma),
                         math.hypot(u2 - t2, s.model_sigma), 0.0, True)
        flex = s.flex_per_rate * max(abs(self.rate()) - s.rigid_rate_max, 0.0)
        return _Free(t1, t2, math.hypot(u1 - t1, s.model_sigma, flex),
                     math.hypot(u2 - t2, s.model_sigma, flex), flex, False, flex)

    def _level_state(self, stamp_s: float, theta_a: float, rigid1: float, rigid2: float
                     ) -> _Free | None:
        """Return the state where the level set of theta_a (rad) meets phi, or None.

        Newton's method on theta1 with theta2 = phi - theta1, from the last estimate; a
        state beyond the transmission's stop is the stop's (the pre-contact mode's).
        Deviations from ``[[ga1, ga2], [1, 1]] d(theta1, theta2) = d(theta_a, phi)``.
        """
        f, s = self.finger, self.settings
        ahead = max(stamp_s - self._phi_s, 0.0)
        phi = self._phi + self._phi_rate * ahead
        last = self.estimate
        x = last.theta1 if last is not None and last.theta1 == last.theta1 else rigid1
        ga1 = ga2 = _NAN
        for _ in range(6):
            ga1, ga2 = (float(g) for g in f.gradient(x, phi - x))
            step = (float(f.theta_a(x, phi - x)) - theta_a) / (ga1 - ga2)
            if not math.isfinite(step):
                return None
            x -= step
            if abs(step) < 1e-9:
                break
        if not float(f.stop_margin(x, phi - x)) >= 0.0:
            x, phi = rigid1, rigid1 + rigid2
        det = abs(ga1 - ga2)
        sigma_a = self._sigma_a
        sigma_phi = math.hypot(math.sqrt(self._phi_var), self._phi_drift, s.model_sigma)
        return _Free(x, phi - x, math.hypot(sigma_a, ga2 * sigma_phi) / det,
                     math.hypot(sigma_a, ga1 * sigma_phi) / det, abs(x - rigid1), True,
                     abs(ga2) * sigma_phi / det, ahead > SAME_INSTANT_S)

    # -- the gyroscope ----------------------------------------------------------------------

    def on_gyro(self, stamp_s: float, rate: float) -> None:
        """Take a gyroscope sample: d(theta1 + theta2)/dt (rad/s) about the joint axes.

        The distal phalanx's mean rate over the interval that ends at ``stamp_s`` (s).
        """
        s = self.settings
        self._gyro = True
        if self._phi == self._phi and stamp_s > self._phi_s and math.isfinite(rate):
            dt = stamp_s - self._phi_s
            self._phi += rate * dt
            self._phi_var += (s.gyro_sigma * dt) ** 2
            self._phi_drift += s.gyro_bias * dt
        if math.isfinite(rate):
            self._phi_rate = rate
        if stamp_s > self._phi_s or self._phi_s != self._phi_s:
            self._phi_s = stamp_s
        anchor = self._anchor
        if anchor is None:
            self._confirm_rigid(stamp_s)
        elif abs(stamp_s - anchor.provisional) <= SAME_INSTANT_S:
            self._confirm_onset(stamp_s)

    def _confirm_onset(self, stamp_s: float) -> None:
        """Anchor the contact again from phi integrated to its onset's instant.

        An onset anchored on phi extrapolated past the last gyroscope sample (the impact's
        deceleration is in the sample of its instant) is anchored again once that sample
        is in, if the driver sample is still the onset's.
        """
        anchor = self._anchor
        if (anchor is None or not abs(stamp_s - anchor.provisional) <= SAME_INSTANT_S
                or self._input_s != anchor.provisional):
            return
        anchor.provisional = _NAN
        t1, t2, _ = self._rigid.read(self._theta_a)
        st = self._level_state(stamp_s, self._theta_a, t1, t2)
        x, sigma = self._pad
        if st is not None and x == x:
            self.anchor_at(st.theta1, st.theta2, x, sigma, st.spread, flexed=st.flex > 1e-6)

    def _confirm_rigid(self, stamp_s: float) -> None:
        """Reset phi to the pre-contact mode's where a free finger's gyroscope agrees.

        Only for a gyroscope sample of the last driver sample's instant (within
        :data:`SAME_INSTANT_S`), without a contact or a loss being held.
        """
        if (self._anchor is not None or self._phi != self._phi or self._holding(stamp_s)
                or not abs(stamp_s - self._input_s) <= SAME_INSTANT_S):
            return
        t1, t2, _ = self._rigid.read(self._theta_a)
        if self._phi_agrees(stamp_s, t1 + t2):
            self._set_phi(stamp_s, t1 + t2, 0.0)

    def _phi_agrees(self, stamp_s: float, rigid: float) -> bool:
        """Whether phi, at ``stamp_s`` (s), lies within 3 deviations of ``rigid`` (rad).

        The deviation: phi's (noise and bias), the model's and the actuator's quantisation.
        """
        s = self.settings
        phi = self._phi + self._phi_rate * max(stamp_s - self._phi_s, 0.0)
        sigma = math.hypot(math.sqrt(self._phi_var), self._phi_drift, s.model_sigma,
                           self._input_sigma)
        return abs(phi - rigid) <= 3.0 * sigma

    def _set_phi(self, stamp_s: float, phi: float, variance: float) -> None:
        """Set phi (rad) at ``stamp_s`` (s) with its variance (rad^2); the bias starts anew."""
        self._phi, self._phi_s, self._phi_var, self._phi_drift = phi, stamp_s, variance, 0.0

    def _in_contact(self, stamp_s: float, theta_a: float, torque: float) -> Estimate:
        """Estimate on the anchored trajectory, with its deviations and the residual.

        :meth:`_in_contact_reference` with its arithmetic in one compiled call (twice when
        the perturbed trajectories' variances are propagated anew).
        """
        anchor = self._anchor
        assert anchor is not None
        pad_x, pad_sigma = self._pad
        if anchor.flexed and self._stalled(stamp_s) and pad_x == pad_x:
            anchor = self._at_rest(anchor, stamp_s, theta_a, torque)
        if not self.compiled:
            return self._in_contact_reference(stamp_s, theta_a, torque, anchor)
        nominal = anchor.nominal
        step = (nominal.table, nominal.index, theta_a, self._sigma_a, pad_x, pad_sigma)
        found = kernel.contact_step(*step, anchor.spread_at, *anchor.spread, *self._step)
        if not found[15]:
            spread = anchor.variances(_fit_of(found), theta_a, self._sigma_a, pad_x,
                                      pad_sigma)
            found = kernel.contact_step(*step, anchor.spread_at, *spread, *self._step)
        nominal.index = int(found[9])
        t1, t2, k2 = found[0], found[1], found[2]
        sigma1, sigma2, sigma_k2, residual = found[10], found[11], found[12], found[13]
        mode, reason = 'contact', 'object fixed at the first contact'
        if found[14]:
            mode = 'moving'
            reason = (f'object moves: the pad puts the contact {1e3 * (pad_x - k2):+.2f} '
                      'mm from the trajectory of the first contact')
        proximal, source = self._proximal(stamp_s, t1, t2, k2, found[7] > 0.0, found[8],
                                          torque, sigma1)
        # Every field given: the named tuple made without its Python-level constructor.
        return _new_estimate((t1, t2, k2, sigma1, sigma2, sigma_k2, residual, mode, reason,
                              proximal, source))

    def _in_contact_reference(self, stamp_s: float, theta_a: float, torque: float,
                              anchor: _Anchor) -> Estimate:
        """Estimate on the anchor's trajectory in Python: the compiled step's reference."""
        s = self.settings
        pad_x, pad_sigma = self._pad
        sigma_a = self._sigma_a
        fit = anchor.nominal.fit_reference(theta_a, sigma_a, pad_x, pad_sigma)
        spread = anchor.variances(fit, theta_a, sigma_a, pad_x, pad_sigma,
                                  reference=True)
        model = s.model_sigma ** 2
        d1, d2, dk = fit.sigma
        v1, v2, vk = d1 * d1 + model + spread[0], d2 * d2 + model + spread[1], dk * dk + spread[2]
        residual = math.sqrt(fit.misfit)
        mode, reason = 'contact', 'object fixed at the first contact'
        if residual > s.residual_gate:
            gap = abs(pad_x - fit.k2)
            turn = (gap / self.finger.l2) ** 2
            v1, v2, vk = v1 + turn, v2 + turn, vk + gap * gap
            mode = 'moving'
            reason = (f'object moves: the pad puts the contact {1e3 * (pad_x - fit.k2):+.2f} '
                      'mm from the trajectory of the first contact')
        sigma1 = math.sqrt(v1)
        proximal, source = self._proximal(stamp_s, fit.theta1, fit.theta2, fit.k2, fit.edge,
                                          fit.margin, torque, sigma1)
        return Estimate(fit.theta1, fit.theta2, fit.k2, sigma1, math.sqrt(v2), math.sqrt(vk),
                        residual, mode, reason, proximal, source)

    def _at_rest(self, anchor: _Anchor, stamp_s: float, theta_a: float, torque: float
                 ) -> _Anchor:
        """Anchor a contact whose onset was uncertain again, at the first rest on it.

        With a gyroscope, the level set of theta_a (rad) meets phi there (the driver's
        angle is then free of the impact's compliance); without one, the rest lies on the
        level set at the frictionless equilibrium locus or the stop (:meth:`_rest_state`).
        """
        anchor.flexed = False
        x, sigma = self._pad
        if self._gyro and self._phi == self._phi:
            t1, t2, _ = self._rigid.read(theta_a)
            st = self._level_state(stamp_s, theta_a, t1, t2)
            rest = None if st is None else (st.theta1, st.theta2)
            spread = 0.0 if st is None else st.spread
        else:
            rest, spread = self._rest_state(theta_a, x, torque), 0.0
        if rest is not None and self.anchor_at(rest[0], rest[1], x, sigma, spread,
                                               flexed=False):
            assert self._anchor is not None
            return self._anchor
        return anchor

    def _proximal(self, stamp_s: float, theta1: float, theta2: float, k2: float,
                  edge: bool, margin: float, torque: float,
                  sigma_theta1: float) -> tuple[bool, str]:
        """Whether a proximal contact is inferred, and the source's word (docstring).

        At the fit (theta1, theta2, k2) (rad, rad, m), its ``edge`` and ``margin`` (rad,
        :class:`~grasp_state_monitor.supervision.curves.Fit`). Only from a confident
        estimate (theta1's deviation within :data:`PROXIMAL_SIGMA_MAX`) off the
        trajectory's ends and the limits (by :data:`LIMIT_MARGIN` and three of theta1's
        deviations: a state that may lie on a stop rests there). The forces' verdict is
        kept while the fit stays within :data:`REPROPAGATE` (rad of theta1, and as much of
        l2 in k2) at the same Ta: a stalled finger is not re-solved per sample.
        """
        if not self._infer:
            return False, 'assumed absent'
        if edge or sigma_theta1 > PROXIMAL_SIGMA_MAX or not self._stalled(stamp_s):
            return False, 'not inferred'
        if not margin > max(LIMIT_MARGIN, 3.0 * sigma_theta1):
            return False, 'not inferred'
        kept = self._stall
        if (abs(theta1 - kept[0]) < REPROPAGATE and abs(k2 - kept[1]) < self._stall_k2
                and torque == kept[2]):
            return kept[3], ('inferred' if kept[3] else 'not inferred')
        inferred = self._needs_proximal(theta1, theta2, k2, torque)
        self._stall = (theta1, k2, torque, inferred)
        return inferred, ('inferred' if inferred else 'not inferred')

    def _needs_proximal(self, theta1: float, theta2: float, k2: float, torque: float) -> bool:
        """Whether the distal contact alone cannot hold the stalled state (paper eq. 1-2).

        At (theta1, theta2, k2) (rad, rad, m): f1 > ``proximal_force_ratio`` f2 with f2 > 0
        (the distal contact alone would close the proximal phalanx), for every friction
        ratio in the pad's cone (``|mu| <= friction``): a state the friction band holds
        needs no proximal contact.
        """
        f, ratio = self.finger, self.settings.proximal_force_ratio
        f1, f2 = f.contact_forces_at(0.5 * f.l1, k2, theta1, theta2, torque)
        if not (f2 > 0.0 and f1 > ratio * f2):
            return False
        if f.friction <= 0.0:
            return True
        mu = np.array([-f.friction, f.friction])
        g1, g2 = f.contact_forces(0.5 * f.l1, k2, theta1, theta2, mu, torque=torque)
        return bool(np.all((np.asarray(g2) > 0.0) & (np.asarray(g1) > ratio * np.asarray(g2))))

    def _rest_state(self, theta_a: float, x: float, torque: float
                    ) -> tuple[float, float] | None:
        """Return the rest state (theta1, theta2) (rad) that a flexed onset left unknown.

        At rest on the fixed object, with theta_a (rad) and the pad's x (m) measured, the
        finger lies on the level set of theta_a, where the distal contact alone holds it or
        on the transmission's stop. Frictionless, it is held on the equilibrium locus
        (f1 = 0, paper eq. 6 generalised); with the pad's friction anywhere in the friction
        band (f1 = 0 for some ratio |mu| <= friction, sect. 4.2.2): the flexed estimate
        itself where it lies in the band, else the band's or the stop's state nearest it.
        None if the level set holds none.
        """
        f = self.finger
        t1 = np.linspace(f.theta1_min, f.theta1_max, SAMPLES)
        t2 = level_theta2(f, t1, theta_a)
        with np.errstate(invalid='ignore'):
            ok = np.isfinite(t2) & np.asarray(f.reachable(t1, t2))
            stop = np.asarray(f.stop_margin(t1, t2), dtype=float)
            held = self._held(t1, t2, x, torque) & ok
        candidates = [int(i) for i in np.nonzero(held)[0]]
        finite = ok & np.isfinite(stop)
        if finite.any():
            index = np.nonzero(finite)[0]
            candidates.append(int(index[np.argmin(np.abs(stop[index]))]))
        if not candidates:
            return None
        last = self.estimate
        near = last.theta1 if last is not None and last.theta1 == last.theta1 else 0.0
        i = min(candidates, key=lambda j: abs(t1[j] - near))
        return float(t1[i]), float(t2[i])

    def _held(self, t1: FloatArray, t2: FloatArray, x: float, torque: float
              ) -> NDArray[np.bool_]:
        """Which samples (rad) the distal contact at x (m) alone holds at rest (see above).

        Frictionless: the samples next to a sign change of f1 (the locus between them);
        with friction: those where f1 at mu = -friction and at +friction differ in sign.
        """
        f = self.finger
        k1 = 0.5 * f.l1
        if f.friction <= 0.0:
            f1 = np.asarray(f.contact_forces(k1, x, t1, t2, torque=torque)[0], dtype=float)
            change = np.sign(f1[:-1]) * np.sign(f1[1:]) < 0
            return np.concatenate([change, [False]])
        lo = np.asarray(f.contact_forces(k1, x, t1, t2, -f.friction, torque=torque)[0],
                        dtype=float)
        hi = np.asarray(f.contact_forces(k1, x, t1, t2, f.friction, torque=torque)[0],
                        dtype=float)
        return np.sign(lo) * np.sign(hi) <= 0

    # -- the pad ----------------------------------------------------------------------------

    def on_pad(self, stamp_s: float, present: bool, x: float, sigma: float) -> None:
        """Take a pad frame: a contact at x (m, deviation ``sigma`` m) or none."""
        if not present:
            if self._anchor is not None:
                last = self.estimate
                if last is not None:
                    r1 = self._rigid.read(self._theta_a)[0]
                    self._lost_gap = abs(last.theta1 - r1)
                self._last, self._anchor, self._lost_s = self._anchor, None, stamp_s
            self._free_seen = True
            self._unobservable = False
            self._pad = (_NAN, _NAN)
            return
        self._pad = (x, sigma)
        if self._anchor is not None or self._unobservable:
            return
        if not self._free_seen or math.isnan(self._theta_a):
            self._unobservable = True
            self.estimate = Estimate(_NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN,
                                     'not_observable', NOT_OBSERVABLE)
            return
        self._anchor = self._resumed(x, sigma) or self._onset(x, sigma)

    def _resumed(self, x: float, sigma: float) -> _Anchor | None:
        """Return the last trajectory if the contact came back where it puts it, else None."""
        last = self._last
        if last is None:
            return None
        s = self.settings
        fit = last.nominal.fit(self._theta_a, self._sigma_a, x,
                               math.hypot(sigma, last.pad_sigma))
        if not fit.edge and math.sqrt(fit.misfit) <= s.residual_gate:
            self._anchor = last
            return last
        return None

    def _onset(self, x: float, sigma: float) -> _Anchor | None:
        """Anchor the object at the first contact: the free state and the pad's x (m).

        The free state's flex (without a gyroscope: assumed from the driver's speed, and
        re-examined at rest) or its measured deviation (with one) perturbs the trajectory.
        """
        st = self._free_state(self._input_s, self._theta_a)
        anchor = self.anchor_at(st.theta1, st.theta2, x, sigma, st.spread,
                                flexed=st.flex > 1e-6)
        if anchor is not None and st.provisional:
            anchor.provisional = self._input_s
        return anchor

    def anchor_at(self, theta1: float, theta2: float, x: float, sigma: float,
                  flex: float = 0.0, flexed: bool | None = None) -> _Anchor | None:
        """Fix the object where the state (theta1, x, theta2) (rad, m, rad) puts it.

        The contact trajectory through it and those perturbed by the pad's ``sigma`` (m),
        the quantisation of theta_a and a ``flex`` (rad of theta1) give the deviations.
        ``flexed``: whether the state is only assumed (its rest is re-examined; None: any
        flex). None (and no anchor) if no reachable state lies on its trajectory.
        """
        s, f = self.settings, self.finger
        ga1, ga2 = (float(g) for g in f.gradient(theta1, theta2))
        quantum = self._input_sigma / ga1 if ga1 else 0.0
        shifts = [(0.0, 0.0, 0.0), (0.0, 0.0, sigma), (quantum, 0.0, 0.0)]
        if flex > 1e-6:
            shifts.append((-flex, ga1 / ga2 * flex if ga2 != 0.0 else 0.0, 0.0))
        curves = contact_curves(f, s.radius, [
            (theta1 + d1, x + dx, theta2 + d2, PERTURBED_SAMPLES if i else NOMINAL_SAMPLES)
            for i, (d1, d2, dx) in enumerate(shifts)])
        nominal = curves[0]
        if nominal is None:
            return None
        perturbed = [c for c in curves[1:] if c is not None]
        anchor = _Anchor(nominal, perturbed, sigma, flex > 1e-6 if flexed is None else flexed)
        self._anchor = anchor
        self._pad = (x, sigma)
        return anchor
