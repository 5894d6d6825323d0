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
  and theta1's deviation grows by ``flex_per_rate`` per rad/s;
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
f2 at the estimate, paper eq. 1-2) off every limit; otherwise it is assumed absent, and
each estimate says which (``proximal_source``).

Deviations (one sigma) come from a first-order propagation: the quantisation of theta_a
(``input_step / sqrt(12)``), the model (``model_sigma``), the pad's location at the onset
and the flex, each a perturbed trajectory read at the same theta_a. Units: rad, rad/s, m,
N m, s.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.supervision.curves import (
    contact_curve,
    Curve,
    Fit,
    level_theta2,
    precontact_curve,
    SAMPLES,
)
import numpy as np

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

    @property
    def input_sigma(self) -> float:
        """Deviation (rad) of a quantised actuator angle: ``input_step / sqrt(12)``."""
        return self.input_step / math.sqrt(12.0)


@dataclass(frozen=True)
class Estimate:
    """The observer's estimate at one actuator sample.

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


class _Anchor:
    """The fixed object of a contact: its trajectory and the perturbed ones (for sigmas)."""

    def __init__(self, nominal: Curve, perturbed: list[Curve], pad_sigma: float,
                 flexed: bool = False) -> None:
        self.nominal = nominal
        self.perturbed = perturbed
        self.pad_sigma = pad_sigma
        self.flexed = flexed


class JointObserver:
    """Estimate a finger's joints from its actuator angle and its pad (module docstring).

    Args:
        finger: The finger (its transmission, joint ranges, pad).
        settings: How it is read.
    """

    def __init__(self, finger: PlanarFinger, settings: ObserverSettings) -> None:
        self.finger = finger
        self.settings = settings
        self._rigid = precontact_curve(finger, settings.precontact)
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
        self._estimate: Estimate | None = None

    @property
    def estimate(self) -> Estimate | None:
        """Return the observer's latest estimate, or None before the first actuator sample."""
        return self._estimate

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
        while len(q) > 2 and q[0][0] < stamp_s - self.settings.rate_window:
            q.popleft()
        if not abs(theta_a - self._theta_a) < 0.5 * self.settings.input_step:
            self._moved_s = stamp_s
        self._theta_a = theta_a
        if self._unobservable:
            est = Estimate(_NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, 'not_observable',
                           NOT_OBSERVABLE)
        elif self._anchor is not None:
            est = self._in_contact(stamp_s, theta_a, torque)
        else:
            est = self._free(stamp_s, theta_a)
        self._estimate = est
        return est

    def _free(self, stamp_s: float, theta_a: float) -> Estimate:
        """Estimate without a contact: the pre-contact mode, flexed or lost (docstring)."""
        s = self.settings
        t1, t2, _ = self._rigid.read(theta_a)
        u1, u2, _ = self._rigid.read(theta_a + s.input_sigma)
        rate = abs(self.rate())
        flex = s.flex_per_rate * max(rate - s.rigid_rate_max, 0.0)
        sig1 = math.hypot(u1 - t1, s.model_sigma, flex)
        sig2 = math.hypot(u2 - t2, s.model_sigma, flex)
        if stamp_s - self._lost_s <= s.lost_hold:
            gap = self._lost_gap
            return Estimate(t1, t2, _NAN, math.hypot(sig1, gap), math.hypot(sig2, gap), _NAN,
                            _NAN, 'lost', f'distal contact lost {stamp_s - self._lost_s:.3f} s '
                            'ago: the finger returns to its pre-contact mode')
        if flex > 0.0:
            return Estimate(t1, t2, _NAN, sig1, sig2, _NAN, _NAN, 'flexed',
                            f'closing at {rate:.2f} rad/s (rigid up to '
                            f'{s.rigid_rate_max:g}): the finger may flex in free space')
        return Estimate(t1, t2, _NAN, sig1, sig2, _NAN, _NAN, 'rigid',
                        f'free closing in the pre-contact mode ({s.precontact})')

    def _in_contact(self, stamp_s: float, theta_a: float, torque: float) -> Estimate:
        """Estimate on the anchored trajectory, with its deviations and the residual."""
        s = self.settings
        anchor = self._anchor
        assert anchor is not None
        pad_x, pad_sigma = self._pad
        if anchor.flexed and stamp_s - self._moved_s >= s.stall_time and pad_x == pad_x:
            rest = self._rest_state(theta_a, pad_x, torque)
            anchor.flexed = False
            if rest is not None and self.anchor_at(rest[0], rest[1], pad_x, pad_sigma):
                anchor = self._anchor
                assert anchor is not None
        sigma_a = math.hypot(s.input_sigma, s.model_sigma)
        fit = anchor.nominal.fit(theta_a, sigma_a, pad_x, pad_sigma)
        var = [d * d for d in fit.sigma]
        var[0] += s.model_sigma ** 2
        var[1] += s.model_sigma ** 2
        for curve in anchor.perturbed:
            other = curve.fit(theta_a, sigma_a, pad_x, pad_sigma)
            for i, d in enumerate((other.theta1 - fit.theta1, other.theta2 - fit.theta2,
                                   other.k2 - fit.k2)):
                var[i] += d * d
        residual = math.sqrt(fit.misfit)
        mode, reason = 'contact', 'object fixed at the first contact'
        if residual > s.residual_gate:
            gap = abs(pad_x - fit.k2)
            var = [var[0] + (gap / self.finger.l2) ** 2, var[1] + (gap / self.finger.l2) ** 2,
                   var[2] + gap * gap]
            mode = 'moving'
            reason = (f'object moves: the pad puts the contact {1e3 * (pad_x - fit.k2):+.2f} '
                      'mm from the trajectory of the first contact')
        proximal, source = self._proximal(stamp_s, fit, torque, math.sqrt(var[0]))
        return Estimate(fit.theta1, fit.theta2, fit.k2, math.sqrt(var[0]), math.sqrt(var[1]),
                        math.sqrt(var[2]), residual, mode, reason, proximal, source)

    def _proximal(self, stamp_s: float, fit: Fit, torque: float,
                  sigma_theta1: float) -> tuple[bool, str]:
        """Whether a proximal contact is inferred, and the source's word (docstring).

        Only from a confident estimate (theta1's deviation within
        :data:`PROXIMAL_SIGMA_MAX`) off the trajectory's ends and the limits.
        """
        s = self.settings
        if s.proximal_contact != 'infer':
            return False, 'assumed absent'
        if (fit.edge or sigma_theta1 > PROXIMAL_SIGMA_MAX
                or not stamp_s - self._moved_s >= s.stall_time):
            return False, 'not inferred'
        f = self.finger
        if not (float(f.stop_margin(fit.theta1, fit.theta2)) > LIMIT_MARGIN
                and float(f.input_margin(fit.theta1, fit.theta2)) > LIMIT_MARGIN):
            return False, 'not inferred'
        f1, f2 = f.contact_forces_at(0.5 * f.l1, fit.k2, fit.theta1, fit.theta2, torque)
        if f2 > 0.0 and f1 > s.proximal_force_ratio * f2:
            return True, 'inferred'
        return False, 'not inferred'

    def _rest_state(self, theta_a: float, x: float, torque: float
                    ) -> tuple[float, float] | None:
        """Return the rest state (theta1, theta2) (rad) that a flexed onset left unknown.

        At rest on the fixed object, with theta_a (rad) and the pad's x (m) measured, the
        finger lies on the level set of theta_a, on the frictionless equilibrium locus
        (f1 = 0, paper eq. 6 generalised) or on the transmission's stop: the one nearest
        the flexed estimate. None if the level set holds neither.
        """
        f = self.finger
        t1 = np.linspace(f.theta1_min, f.theta1_max, SAMPLES)
        t2 = level_theta2(f, t1, theta_a)
        with np.errstate(invalid='ignore'):
            f1, _ = f.contact_forces(0.5 * f.l1, x, t1, t2, torque=torque)
            ok = np.isfinite(t2) & np.asarray(f.reachable(t1, t2))
            stop = np.asarray(f.stop_margin(t1, t2), dtype=float)
        sign = np.sign(np.asarray(f1, dtype=float))
        roots = [int(i) for i in np.nonzero(ok[:-1] & ok[1:] & (sign[:-1] * sign[1:] < 0))[0]]
        finite = ok & np.isfinite(stop)
        if finite.any():
            index = np.nonzero(finite)[0]
            roots.append(int(index[np.argmin(np.abs(stop[index]))]))
        if not roots:
            return None
        last = self._estimate
        near = last.theta1 if last is not None and last.theta1 == last.theta1 else 0.0
        i = min(roots, key=lambda j: abs(t1[j] - near))
        return float(t1[i]), float(t2[i])

    # -- the pad ----------------------------------------------------------------------------

    def on_pad(self, stamp_s: float, present: bool, x: float, sigma: float) -> None:
        """Take a pad frame: a contact at x (m, deviation ``sigma`` m) or none."""
        if not present:
            if self._anchor is not None:
                last = self._estimate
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
            self._estimate = Estimate(_NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN,
                                      'not_observable', NOT_OBSERVABLE)
            return
        self._anchor = self._resumed(x, sigma) or self._onset(x, sigma)

    def _resumed(self, x: float, sigma: float) -> _Anchor | None:
        """Return the last trajectory if the contact came back where it puts it, else None."""
        last = self._last
        if last is None:
            return None
        s = self.settings
        fit = last.nominal.fit(self._theta_a, math.hypot(s.input_sigma, s.model_sigma), x,
                               math.hypot(sigma, last.pad_sigma))
        if not fit.edge and math.sqrt(fit.misfit) <= s.residual_gate:
            self._anchor = last
            return last
        return None

    def _onset(self, x: float, sigma: float) -> _Anchor | None:
        """Anchor the object at the first contact: the rigid state and the pad's x (m)."""
        s = self.settings
        ta = self._theta_a
        base = self._free(-math.inf, ta)
        v1 = self._rigid.read(ta + s.input_sigma)[0]
        flex = math.sqrt(max(base.sigma_theta1 ** 2 - (v1 - base.theta1) ** 2
                             - s.model_sigma ** 2, 0.0))
        return self.anchor_at(base.theta1, base.theta2, x, sigma, flex)

    def anchor_at(self, theta1: float, theta2: float, x: float, sigma: float,
                  flex: float = 0.0) -> _Anchor | None:
        """Fix the object where the state (theta1, x, theta2) (rad, m, rad) puts it.

        The contact trajectory through it and those perturbed by the pad's ``sigma`` (m),
        the quantisation of theta_a and a ``flex`` (rad of theta1) give the deviations.
        None (and no anchor) if no reachable state lies on its trajectory.
        """
        s, f = self.settings, self.finger
        try:
            nominal = contact_curve(f, s.radius, theta1, x, theta2)
        except ValueError:
            return None
        ga1 = float(f.gradient(theta1, theta2)[0])
        shifts = [(0.0, 0.0, sigma), (s.input_sigma / ga1 if ga1 else 0.0, 0.0, 0.0)]
        if flex > 1e-6:
            shifts.append(self._flex_shift(theta1, theta2, flex))
        perturbed = []
        for d1, d2, dx in shifts:
            try:
                perturbed.append(contact_curve(f, s.radius, theta1 + d1, x + dx, theta2 + d2))
            except ValueError:
                continue
        anchor = _Anchor(nominal, perturbed, sigma, flex > 1e-6)
        self._anchor = anchor
        self._pad = (x, sigma)
        return anchor

    def _flex_shift(self, theta1: float, theta2: float, flex: float
                    ) -> tuple[float, float, float]:
        """Return the shift (d1, d2, 0) of a state flexed by ``flex`` rad at the same theta_a.

        The flexed state keeps theta_a: it moves along ``ga1 d theta1 + ga2 d theta2 = 0``.
        """
        ga1, ga2 = (float(g) for g in self.finger.gradient(theta1, theta2))
        return -flex, (ga1 / ga2 * flex if ga2 != 0.0 else 0.0), 0.0
