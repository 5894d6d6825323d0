"""Outcome probabilities of a grasp state under sensor noise.

A measured state (k2, theta2) is the true one plus noise: Gaussian, of standard deviation
``contact`` (m) on the contact location and ``joint`` (rad) on the joint angles. The true
state is then distributed about the measurement, restricted to the phalanx (0, l2] and the
distal joint range, and each outcome has the probability of the states that end in it.

Two ways to compute the probability of losing the object (an outcome that is not
``is_stable``):

* :func:`sampled_loss_probability` draws true states and predicts each exactly (the
  reference; costs one exact prediction per draw);
* :class:`LossMap` blurs the precomputed plane's loss cells with the noise's Gaussian once
  (a normalised convolution, so the states off the phalanx or outside the joint range
  carry no weight) and answers a live state by bilinear interpolation, O(1). Its answer is
  the Gaussian weight of the states across the plane's frontiers: the Gaussian of the
  signed distance to a frontier where only one is near, their sum where several are. A
  finger whose answers depend on theta1 has a loss map per plane slice (the node picks the
  slice nearest the live theta1).

Units: m (or the finger's length unit), rad, N m.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from grasp_state_monitor.core.march.prediction import AnyFinger, predict_many
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.planar import as_planar
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
from numpy.typing import NDArray

__all__ = ['LossMap', 'SensorNoise', 'blur', 'sampled_loss_probability']

FloatArray = NDArray[np.float64]
_STABLE_BY_CODE = np.array([o.is_stable for o in Outcome])


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the sensor noise (0: exact measurements).

    Attributes:
        contact: Of the contact location along the phalanx (m).
        joint: Of the joint angles (rad).
    """

    contact: float = 0.0
    joint: float = 0.0

    @property
    def given(self) -> bool:
        """Whether any noise is given."""
        return self.contact > 0.0 or self.joint > 0.0


def blur(values: FloatArray, sigma_cells: float, axis: int) -> FloatArray:
    """Convolve ``values`` along ``axis`` with a Gaussian of ``sigma_cells`` cells, zero-padded.

    The kernel spans 4 sigma each side (at least one cell; at most the array's length).

    >>> blur(np.array([0.0, 1.0, 0.0]), 0.0, 0).tolist()
    [0.0, 1.0, 0.0]
    """
    if sigma_cells <= 0.0:
        return values.astype(float)
    n = values.shape[axis]
    half = int(min(max(math.ceil(4.0 * sigma_cells), 1), n))
    offsets = np.arange(-half, half + 1)
    weights = np.exp(-0.5 * (offsets / sigma_cells) ** 2)
    moved = np.moveaxis(values.astype(float), axis, 0)
    padded = np.concatenate([np.zeros((half, *moved.shape[1:])), moved,
                             np.zeros((half, *moved.shape[1:]))])
    out = np.zeros_like(moved)
    for w, d in zip(weights.tolist(), offsets.tolist(), strict=True):
        out += w * padded[half + d:half + d + n]
    result: FloatArray = np.moveaxis(out, 0, axis)
    return result


class LossMap:
    """Probability of losing the object at each state of a plane, under sensor noise.

    Args:
        plane: The precomputed plane (its outcome grid, at its actuator torque).
        noise: The sensor noise.
    """

    def __init__(self, plane: GraspPlane, noise: SensorNoise) -> None:
        self.noise = noise
        self.torque = plane.torque
        finger = plane.finger
        m, n = plane.outcome.shape
        self._tscale = m / (finger.theta2_max - finger.theta2_min)
        self._kscale = n / finger.l2
        self._t0 = finger.theta2_min
        loss = (~_STABLE_BY_CODE[plane.outcome]).astype(float)
        st, sk = noise.joint * self._tscale, noise.contact * self._kscale
        weight = blur(blur(np.ones_like(loss), st, 0), sk, 1)
        prob = blur(blur(loss, st, 0), sk, 1) / weight
        self._m, self._n = m, n
        self._rows = np.clip(prob, 0.0, 1.0).tolist()

    def probability(self, k2: float, theta2: float) -> float:
        """Loss probability at (k2 (m), theta2 (rad)): bilinear between cell centres, O(1)."""
        x = (theta2 - self._t0) * self._tscale - 0.5
        y = k2 * self._kscale - 0.5
        x = min(max(x, 0.0), self._m - 1.0) if x == x else 0.0
        y = min(max(y, 0.0), self._n - 1.0) if y == y else 0.0
        i, j = min(int(x), self._m - 2), min(int(y), self._n - 2)
        if i < 0 or j < 0:   # a grid of one cell along an axis
            return float(self._rows[max(i, 0)][max(j, 0)])
        u, v = x - i, y - j
        r0, r1 = self._rows[i], self._rows[i + 1]
        return ((1.0 - u) * ((1.0 - v) * r0[j] + v * r0[j + 1])
                + u * ((1.0 - v) * r1[j] + v * r1[j + 1]))


def _truncated(rng: np.random.Generator, mean: float, sigma: float, lo: float, hi: float,
               size: int) -> FloatArray:
    """Draw ``size`` normal values restricted to [lo, hi] (by redrawing those outside)."""
    out = rng.normal(mean, sigma, size) if sigma > 0.0 else np.full(size, mean)
    for _ in range(100):
        bad = (out < lo) | (out > hi)
        if not bad.any():
            break
        out[bad] = rng.normal(mean, sigma, int(bad.sum()))
    result: FloatArray = np.clip(out, lo, hi)
    return result


def sampled_loss_probability(finger: AnyFinger, shape: ContactShape, k2: float, theta2: float,
                             noise: SensorNoise, draws: int, seed: int = 0,
                             torque: float | None = None, theta1: float = 0.0) -> float:
    """Loss probability of a measured distal-only state, by exact prediction of random draws.

    The true states are drawn about (k2 (m), theta2 (rad)) with the noise's deviations,
    restricted to (0, l2] and the joint range (theta1 (rad) with the joint noise too, for a
    finger whose answers depend on it); each is predicted at Ta = ``torque`` (N m; the
    configured one if None), all in one compiled call
    (:func:`~grasp_state_monitor.core.march.prediction.predict_many`).
    """
    model = as_planar(finger)
    rng = np.random.default_rng(seed)
    k2s = _truncated(rng, k2, noise.contact, 1e-9 * model.l2, model.l2, draws)
    ths = _truncated(rng, theta2, noise.joint, model.theta2_min, model.theta2_max, draws)
    th1s = (np.full(draws, float(theta1)) if model.theta1_free else _truncated(
        rng, theta1, noise.joint, model.theta1_min, model.theta1_max, draws))
    ta = model.actuator.torque if torque is None else float(torque)
    codes = predict_many(model, shape, np.nan, k2s, th1s, ths, ta).outcome
    return float(np.count_nonzero(~_STABLE_BY_CODE[codes])) / draws
