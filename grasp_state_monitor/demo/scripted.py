"""The scripted finger of ``grasp-state-demo --scripted`` and of the node benchmark.

ROS-free: states are chosen with the core (a stable two-contact grasp, a state of the
closing-ejection region, a regrasp that slides to the equilibrium locus) and the finger moves
along the contact trajectories of the paper (eq. 14, with
:class:`~grasp_state_monitor.core.model.trajectory.ContactFamily`).
Angles in rad, rates in rad/s, contact locations in the finger's length unit (m), times in s.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.statics import contact_forces
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.supervisor import FingerModel
import numpy as np

__all__ = ['FingerScript', 'Sample']


@dataclass(frozen=True)
class Sample:
    """One scripted sample: joint angles (rad), rate (rad/s), contacts (m, NaN = none)."""

    theta1: float
    theta2: float
    theta1_rate: float
    x1: float
    x2: float


class FingerScript:
    """The scripted finger: states chosen with the core, motion along contact trajectories.

    Args:
        model: The finger model (finger, shape, plane) the node uses.
        duration_s: Length of the script (s).
    """

    def __init__(self, model: FingerModel, duration_s: float) -> None:
        self.model = model
        self.duration = float(duration_s)
        finger = model.finger
        radius = model.shape.radius if model.shape.kind == 'circle' else 0.0
        self.family = ContactFamily(finger.l1, radius)
        self.grasp = self._two_contact_state()
        self.eject = self._ejection_state()
        self.regrasp = self._regrasp_state()
        self.ejects = predict(finger, model.shape, *self.eject).outcome is (
            Outcome.EJECTION_CLOSING)
        slide = ('the contact slides toward the tip' if self.ejects else
                 'this finger has no closing-ejection region: the contact slides to its end')
        d = self.duration
        self.phases = [(0.0, 'stable two-contact grasp'),
                       (0.25 * d, f'proximal contact lost; {slide}'),
                       (0.6 * d, 'the finger opens: no contact'),
                       (0.65 * d, 'regrasp with the distal contact only'),
                       (0.9 * d, 'the finger holds still')]

    # state selection with the core
    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        f = self.model.finger
        lo, hi = f.theta2_min, f.theta2_max
        u, th = np.meshgrid(np.linspace(0.2, 0.95, 16), np.linspace(lo + 0.05 * (hi - lo),
                                                                    hi - 0.05 * (hi - lo), 16))
        return u.ravel() * f.l2, th.ravel()

    def _two_contact_state(self) -> tuple[float, float, float]:
        f = self.model.finger
        k2, th = self._grid()
        f1, f2 = contact_forces(f, 0.5 * f.l1, k2, th)
        i = int(np.argmax(np.minimum(f1, f2)))
        return 0.5 * f.l1, float(k2[i]), float(th[i])

    def _ejection_state(self) -> tuple[float, float]:
        f, shape = self.model.finger, self.model.shape
        best, best_travel = (0.9 * f.l2, f.theta2_min + 0.13 * (f.theta2_max - f.theta2_min)), 0.0
        for k2, th in zip(*self._grid(), strict=True):
            p = predict(f, shape, float(k2), float(th))
            if p.outcome is Outcome.EJECTION_CLOSING and p.travel > best_travel:
                best, best_travel = (float(k2), float(th)), p.travel
        return best

    def _regrasp_state(self) -> tuple[float, float]:
        f, shape = self.model.finger, self.model.shape
        best, best_travel = (0.3 * f.l2, 0.5 * (f.theta2_min + f.theta2_max)), -1.0
        for k2, th in zip(*self._grid(), strict=True):
            p = predict(f, shape, float(k2), float(th))
            if (p.outcome is Outcome.STABLE_EQUILIBRIUM and 0.05 < p.travel < 0.4
                    and not self.model.near_unstable(p.final_k2, p.final_theta2, 6)
                    and p.travel > best_travel):
                best, best_travel = (float(k2), float(th)), p.travel
        return best

    def _slide(self, k2: float, theta2: float, theta1: float, u: float,
               to_tip: bool) -> tuple[float, float, float, float]:
        """Return (theta1, theta2, k2, d theta1/du) at fraction ``u`` of a slide from a state.

        The slide follows the contact trajectory through (k2, theta2) to the predicted end
        (or to the fingertip with ``to_tip``); theta1 = phi - beta (the object is fixed).
        """
        f = self.model.finger
        pred = predict(f, self.model.shape, k2, theta2)
        dc, beta0 = (float(v) for v in self.family.to_param(np.array(k2), np.array(theta2)))
        if to_tip:
            sign = -pred.theta1_direction or 1
            beta1 = sign * float(self.family.beta_max(np.array(dc), f.l2))
        else:
            beta1 = float(self.family.to_param(np.array(pred.final_k2),
                                               np.array(pred.final_theta2))[1])
        beta = beta0 + (beta1 - beta0) * u
        sk2, sth = (float(v) for v in self.family.to_state(np.array(dc), np.array(beta)))
        return theta1 + beta0 - beta, sth, sk2, -(beta1 - beta0)

    def sample(self, t: float) -> Sample:
        """Return the scripted sample at time ``t`` (s) since the start."""
        d = self.duration
        k1, k2g, thg = self.grasp
        if t < 0.25 * d:
            return Sample(0.8, thg, 0.0, k1, k2g)
        k2e, the = self.eject
        if t < 0.6 * d:
            u = min((t - 0.25 * d) / (0.3 * d), 1.0)
            th1, th2, k2, per_u = self._slide(k2e, the, 0.8, u, to_tip=self.ejects)
            # Past the fingertip the object is gone.
            x2 = k2 if u < 1.0 or not self.ejects else math.nan
            return Sample(th1, th2, per_u / (0.3 * d) if u < 1.0 else 0.0, math.nan, x2)
        if t < 0.65 * d:
            return Sample(0.3, the, 0.0, math.nan, math.nan)
        k2r, thr = self.regrasp
        u = min((t - 0.65 * d) / (0.25 * d), 1.0)
        th1, th2, k2, per_u = self._slide(k2r, thr, 0.6, u, to_tip=False)
        return Sample(th1, th2, per_u / (0.25 * d) if u < 1.0 else 0.0, math.nan, k2)
