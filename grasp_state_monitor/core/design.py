"""Design objectives of a finger, computed from its grasp-state plane (paper sect. 3.2, 4).

The paper is a design paper: sect. 3.2 proves that no two-phalanx underactuated finger keeps
both contact forces positive everywhere (only R = 0 would, and it gives f2 = 0), so a
designer shapes the single-contact behaviour instead, as the plane of Figs. 9-12 shows it.
These functions turn a computed plane into numbers a search can maximise. They take the
plane's arrays (indexed ``[theta2 index, k2 index]`` as
:class:`~grasp_state_monitor.core.plane.plane.GraspPlane` holds them), so that they do not depend
on how the plane was computed:

* :func:`stable_share`: the share of distal-only states whose outcome keeps the object,
  optionally weighted by a contact distribution (:func:`region_weights`,
  :func:`table_weights`);
* :func:`positive_share`: the share of two-contact states with f1 > 0 and f2 > 0 (eq. 5,
  sect. 3.2: below 1 for every finger);
* :func:`ejection_margin`: the distance, in the plane, from a working region to the nearest
  cell that loses the object;
* :func:`force_quality`: the smallest and the mean distal force f2 over the workspace;
* :func:`transmission_angles`: the transmission angle of a linkage (coupler to follower).

Every function is vectorised (numpy only) and states its formula. Units: k2 / l2 unitless,
angles in rad, forces in N (the finger's torque unit over its length unit).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.errors import GraspStateError
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'NO_LOSS_MARGIN',
    'DesignObjectiveError',
    'Region',
    'ejection_margin',
    'force_quality',
    'loss_mask',
    'positive_share',
    'region_weights',
    'stable_share',
    'table_weights',
    'transmission_angles',
    'worst_transmission_angle',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_STABLE_BY_CODE = np.array([o.is_stable for o in Outcome])
#: Ejection margin of a plane without any cell that loses the object: sqrt(2), the diagonal
#: of the plane in its normalised coordinates (no two states are farther apart).
NO_LOSS_MARGIN = math.sqrt(2.0)


class DesignObjectiveError(GraspStateError, ValueError):
    """An objective cannot be computed from the arguments given (the message says which)."""


@dataclass(frozen=True)
class Region:
    """A rectangle of the plane: ``k2/l2`` in [k2_lo, k2_hi], theta2 in [theta2_lo, theta2_hi].

    Attributes:
        k2_lo: Lower bound of k2 / l2 (unitless).
        k2_hi: Upper bound of k2 / l2.
        theta2_lo: Lower bound of theta2 (rad).
        theta2_hi: Upper bound of theta2 (rad).
    """

    k2_lo: float
    k2_hi: float
    theta2_lo: float
    theta2_hi: float

    def __post_init__(self) -> None:
        """Check that the bounds are finite and ordered."""
        values = (self.k2_lo, self.k2_hi, self.theta2_lo, self.theta2_hi)
        if not all(math.isfinite(v) for v in values):
            raise DesignObjectiveError(f'region: bounds must be finite (got {values})')
        if not (self.k2_lo <= self.k2_hi and self.theta2_lo <= self.theta2_hi):
            raise DesignObjectiveError(f'region: each lower bound must not exceed its upper '
                                       f'bound (got k2/l2 {self.k2_lo:g}:{self.k2_hi:g}, '
                                       f'theta2 {self.theta2_lo:g}:{self.theta2_hi:g} rad)')

    def contains(self, k2_over_l2: ArrayLike, theta2: ArrayLike) -> BoolArray:
        """Whether the states (k2/l2, theta2 (rad)) lie in the region (edges included).

        >>> Region(0.2, 0.5, 0.0, 1.0).contains([0.1, 0.3], [0.5, 0.5]).tolist()
        [False, True]
        """
        u = np.asarray(k2_over_l2, dtype=float)
        th = np.asarray(theta2, dtype=float)
        inside: BoolArray = ((u >= self.k2_lo) & (u <= self.k2_hi)
                             & (th >= self.theta2_lo) & (th <= self.theta2_hi))
        return inside


def loss_mask(outcome: ArrayLike) -> BoolArray:
    """Cells whose outcome loses the object (not :attr:`Outcome.is_stable`).

    Ejection at the tip, distal contact lost (f2 < 0) and spring degeneracy all lose it.

    >>> codes = [Outcome.STABLE_EQUILIBRIUM.code, Outcome.EJECTION_CLOSING.code]
    >>> loss_mask(codes).tolist()
    [False, True]
    """
    lost: BoolArray = ~_STABLE_BY_CODE[np.asarray(outcome, dtype=np.intp)]
    return lost


def stable_share(outcome: ArrayLike, weights: ArrayLike | None = None) -> float:
    """Share of distal-only states whose outcome keeps the object (paper sect. 4.1).

    ``S = sum_ij w_ij s_ij / sum_ij w_ij``, s_ij = 1 where the cell's outcome is stable
    (:attr:`Outcome.is_stable`), 0 otherwise; w_ij = 1 without ``weights`` (then S is the
    fraction of the plane's cells that are stable).

    Args:
        outcome: Outcome codes of the plane, shape (M, N).
        weights: Contact distribution over the cells, same shape, >= 0, not all 0.

    Raises:
        DesignObjectiveError: for weights of another shape, negative, NaN or summing to 0.

    >>> s, e = Outcome.STABLE_JOINT_LIMIT.code, Outcome.EJECTION_OPENING.code
    >>> stable_share([[s, e], [s, s]]), stable_share([[s, e], [s, s]], [[0, 3], [1, 0]])
    (0.75, 0.25)
    """
    stable = ~loss_mask(outcome)
    if weights is None:
        return float(stable.mean())
    w = _checked_weights(weights, stable.shape)
    return float((w * stable).sum() / w.sum())


def _checked_weights(weights: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    w = np.asarray(weights, dtype=float)
    if w.shape != shape:
        raise DesignObjectiveError(f'weights: shape {w.shape} differs from the plane {shape}')
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise DesignObjectiveError('weights: must be finite and >= 0')
    if not w.sum() > 0.0:
        raise DesignObjectiveError('weights: the contact distribution puts no weight on the '
                                   'plane (all cells 0)')
    return w


def region_weights(k2_over_l2: ArrayLike, theta2: ArrayLike, region: Region) -> FloatArray:
    """Uniform contact distribution over a region: 1 on the cells whose centre is inside.

    Args:
        k2_over_l2: The plane's k2/l2 grid, shape (N,).
        theta2: The plane's theta2 grid (rad), shape (M,).
        region: The region.

    Returns:
        Weights of shape (M, N).

    >>> region_weights([0.25, 0.75], [0.5, 1.5], Region(0.0, 0.5, 0.0, 1.0)).tolist()
    [[1.0, 0.0], [0.0, 0.0]]
    """
    u, th = np.meshgrid(np.asarray(k2_over_l2, float), np.asarray(theta2, float))
    return region.contains(u, th).astype(float)


def table_weights(k2_over_l2: ArrayLike, theta2: ArrayLike, theta2_range: tuple[float, float],
                  samples: ArrayLike) -> FloatArray:
    """Contact distribution of a table of contact states: a histogram on the plane's cells.

    Each row ``(k2/l2, theta2 (rad), weight)`` of ``samples`` (e.g. contacts seen in
    recorded grasps) adds its weight to the cell that holds it; rows outside the plane are
    left out. The cells are the plane's (cell-centred grid, see
    :mod:`~grasp_state_monitor.core.plane.plane`).

    Args:
        k2_over_l2: The plane's k2/l2 grid, shape (N,).
        theta2: The plane's theta2 grid (rad), shape (M,).
        theta2_range: The joint range (theta2_min, theta2_max) the grid spans (rad).
        samples: Rows (k2/l2, theta2, weight), shape (S, 3).

    Returns:
        Weights of shape (M, N).

    >>> table_weights([0.25, 0.75], [0.25, 0.75], (0.0, 1.0),
    ...               [[0.1, 0.1, 2.0], [0.9, 0.6, 1.0], [1.5, 0.5, 9.0]]).tolist()
    [[2.0, 0.0], [0.0, 1.0]]
    """
    n, m = np.size(k2_over_l2), np.size(theta2)
    rows = np.asarray(samples, dtype=float).reshape(-1, 3)
    lo, hi = theta2_range
    j = np.floor(rows[:, 0] * n).astype(np.int64)
    i = np.floor((rows[:, 1] - lo) / (hi - lo) * m).astype(np.int64)
    j = np.where(rows[:, 0] == 1.0, n - 1, j)
    i = np.where(rows[:, 1] == hi, m - 1, i)
    keep = (i >= 0) & (i < m) & (j >= 0) & (j < n)
    out = np.zeros((m, n))
    np.add.at(out, (i[keep], j[keep]), rows[keep, 2])
    return out


def positive_share(f1: ArrayLike, f2: ArrayLike) -> float:
    """Share of two-contact states with both contact forces positive (paper eq. 5, sect. 3.2).

    ``P = (1 / |S|) sum_{s in S} [f1(s) > 0 and f2(s) > 0]`` over the states S given, e.g.
    (k1, k2, theta2) over a grid. Sect. 3.2 proves P < 1 for every finger: f2 > 0 needs
    R < 0 (eq. 11), f1 > 0 at k2 -> 0 needs R > 0 (eq. 13); R = 0 gives f2 = 0 and P = 0.

    >>> positive_share([[1.0, -1.0], [2.0, 3.0]], [[1.0, 1.0], [0.0, 4.0]])
    0.5
    """
    a, b = np.broadcast_arrays(np.asarray(f1, dtype=float), np.asarray(f2, dtype=float))
    if a.size == 0:
        raise DesignObjectiveError('positive_share: no state given')
    return float(np.mean((a > 0.0) & (b > 0.0)))


def ejection_margin(outcome: ArrayLike, k2_over_l2: ArrayLike, theta2: ArrayLike,
                    theta2_range: tuple[float, float], region: Region) -> float:
    """Distance, in the plane, from a working region to the nearest cell losing the object.

    In the plane's normalised coordinates ``u = k2/l2`` and ``v = (theta2 - theta2_min) /
    (theta2_max - theta2_min)`` (both span [0, 1]), the margin is
    ``min_c dist((u_c, v_c), region)`` over the centres of the cells c whose outcome loses
    the object (:func:`loss_mask`), with ``dist`` the Euclidean distance to the rectangle:
    ``hypot(max(0, u_lo - u, u - u_hi), max(0, v_lo - v, v - v_hi))``. It is 0 when such a
    cell lies in the region, and :data:`NO_LOSS_MARGIN` (sqrt 2) when there is none.

    Args:
        outcome: Outcome codes of the plane, shape (M, N).
        k2_over_l2: The plane's k2/l2 grid, shape (N,).
        theta2: The plane's theta2 grid (rad), shape (M,).
        theta2_range: The joint range (theta2_min, theta2_max) (rad).
        region: The working region.

    >>> s, e = Outcome.STABLE_EQUILIBRIUM.code, Outcome.EJECTION_CLOSING.code
    >>> ejection_margin([[s, s, e, e]], [0.125, 0.375, 0.625, 0.875], [0.5], (0.0, 1.0),
    ...                 Region(0.0, 0.25, 0.0, 1.0))
    0.375
    """
    lost = loss_mask(outcome)
    if not lost.any():
        return NO_LOSS_MARGIN
    lo, hi = theta2_range
    span = hi - lo
    u, th = np.meshgrid(np.asarray(k2_over_l2, float), np.asarray(theta2, float))
    v = (th[lost] - lo) / span
    du = np.maximum(0.0, np.maximum(region.k2_lo - u[lost], u[lost] - region.k2_hi))
    v_lo, v_hi = (region.theta2_lo - lo) / span, (region.theta2_hi - lo) / span
    dv = np.maximum(0.0, np.maximum(v_lo - v, v - v_hi))
    return float(np.hypot(du, dv).min())


def force_quality(f2: ArrayLike, mask: ArrayLike | None = None) -> tuple[float, float]:
    """Smallest and mean distal contact force over the workspace: ``(min f2, mean f2)`` (N).

    f2 = (T2 - R Ta) / k2 (paper eq. 1-2, eq. 10 without spring): it is what holds the object
    with the fingertip. ``mask`` selects the workspace's cells (all if None).

    Raises:
        DesignObjectiveError: if the workspace holds no cell.

    >>> force_quality([[1.0, 3.0], [0.0, 8.0]], [[True, True], [False, False]])
    (1.0, 2.0)
    """
    f = np.asarray(f2, dtype=float)
    values = f if mask is None else f[np.asarray(mask, dtype=bool)]
    values = values[np.isfinite(values)]
    if values.size == 0:
        raise DesignObjectiveError('force_quality: the workspace holds no state')
    return float(values.min()), float(values.mean())


def transmission_angles(o1: ArrayLike, p2: ArrayLike, p1: ArrayLike) -> FloatArray:
    """Transmission angle of a four-bar at each sample: coupler P2P1 to follower P2O1 (rad).

    ``mu = acos((P1 - P2) . (O1 - P2) / (|P1 - P2| |O1 - P2|))`` in [0, pi]: the angle at the
    joint P2 between the coupler b and the distal link c (paper Fig. 4). Force transmits
    best at pi/2 and not at all at 0 or pi (toggle).

    Args:
        o1: The distal joint O1, shape (..., 2) (m).
        p2: The coupler's joint on the distal link, shape (..., 2) (m).
        p1: The coupler's joint on the input link, shape (..., 2) (m).

    >>> round(float(transmission_angles([1.0, 0.0], [1.0, 1.0], [0.0, 1.0])), 4)
    1.5708
    """
    b = np.asarray(p1, dtype=float) - np.asarray(p2, dtype=float)
    c = np.asarray(o1, dtype=float) - np.asarray(p2, dtype=float)
    cos = (b * c).sum(axis=-1) / (np.linalg.norm(b, axis=-1) * np.linalg.norm(c, axis=-1))
    angles: FloatArray = np.arccos(np.clip(cos, -1.0, 1.0))
    return angles


def worst_transmission_angle(angles: ArrayLike) -> float:
    """Return the worst transmission angle over the samples: ``min min(mu, pi - mu)`` (rad).

    A designer asks for at least 30 to 40 degrees (0.52-0.70 rad) over the joint range.

    >>> round(worst_transmission_angle([1.2, 2.9, 1.6]), 4)
    0.2416
    """
    mu = np.asarray(angles, dtype=float)
    return float(np.minimum(mu, math.pi - mu).min())
