"""The grasp-state plane of a finger whose answers depend on theta1: its theta1 slices.

The paper's plane (Figs. 9-12, :class:`~grasp_state_monitor.core.plane.plane.GraspPlane`) is
one raster over (k2, theta2) because its finger's transmission does not depend on theta1. A
planar finger's may (the Robotiq 2F-85's input gradient changes with theta1, its theta1 has
limits and a preloaded spring), and its slides move theta1 and theta2 together, so its
plane is a family of slices:

* :func:`planar_plane` computes the slice at a given theta1 as the raw
  :class:`PlanarPlane`: the outcome of a distal-only contact starting at each (k2, theta2)
  with the proximal joint at that theta1, and which cells are reachable;
* :func:`slice_plane` gives the slice as a :class:`~grasp_state_monitor.core.plane.plane.
  GraspPlane` (forces, curves, unreachable cells holding a limit's outcome), the form the
  node, the frontier test and the figures use; :func:`cached_slice_plane` keeps it on disk;
* :func:`theta1_slices` spaces the slices over the proximal joint range.

API::

    plane = planar_plane(finger, theta1, radius=0.0, torque=None,
                         k2_steps=200, theta2_steps=200)
    plane.outcome      # (theta2_steps, k2_steps) Outcome codes, as GraspPlane.outcome
    plane.reachable    # same shape: inside the joint ranges, the input travel, the stop,
                       # and on the distal surface (k2 >= its start)
    plane.lookup(k2, theta2) -> Outcome

The grid is GraspPlane's: cell-centred, ``k2/l2 = (i + 1/2) / N``, ``theta2 = theta2_min +
(j + 1/2) (theta2_max - theta2_min) / M``, arrays indexed ``[theta2 index, k2 index]``.
Cells outside the reachable set hold :data:`UNREACHABLE` (not an outcome code). Outcomes are
those of :func:`~grasp_state_monitor.core.march.prediction.predict_planar` cell for cell
(:func:`~grasp_state_monitor.core.plane.classify.classify`). Units: m, rad, N m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import hashlib
import json
import logging
import math
import os
from pathlib import Path

from grasp_state_monitor.core.march.prediction import predict_planar
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger, Spring
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.model.transmission import TableTransmission
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.classify import classify
from grasp_state_monitor.core.plane.plane import default_cache_dir, GraspPlane
from grasp_state_monitor.errors import GraspStateError
import numpy as np
from numpy.typing import NDArray

__all__ = ['SLICE_SUBGRID', 'SLICE_VERSION', 'UNREACHABLE', 'PlanarPlane', 'PlanarPlaneError',
           'cached_slice_plane', 'planar_digest', 'planar_plane', 'reference_theta1',
           'slice_finger', 'slice_plane', 'theta1_slices']

_log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
#: Raster value of a cell outside the reachable set (no outcome).
UNREACHABLE = 255


class PlanarPlaneError(GraspStateError, ValueError):
    """A planar plane cannot be computed with the arguments given (the message names one)."""


@dataclass(frozen=True)
class PlanarPlane:
    """One theta1 slice of a planar finger's grasp-state plane (module docstring).

    Attributes:
        finger: The planar finger.
        theta1: The slice's proximal joint angle (rad).
        radius: Object radius (m); 0 for a point.
        torque: Actuation torque Ta on the input (N m).
        k2_over_l2: Grid of k2 / l2, shape (N,).
        theta2: Grid of theta2 (rad), shape (M,).
        outcome: Outcome codes (:attr:`Outcome.code`), :data:`UNREACHABLE` outside the
            reachable set, shape (M, N).
        reachable: Whether each cell is reachable (joint ranges, input travel, stop) and on
            the distal surface (k2 >= its start), shape (M, N).
        equilibrium: Equilibrium locus e / l2 at this theta1 over ``theta2`` (mu = 0), NaN
            where undefined, shape (M,).
    """

    finger: PlanarFinger
    theta1: float
    radius: float
    torque: float
    k2_over_l2: FloatArray
    theta2: FloatArray
    outcome: NDArray[np.uint8]
    reachable: NDArray[np.bool_]
    equilibrium: FloatArray

    def lookup(self, k2: float, theta2: float) -> Outcome | None:
        """Outcome of the cell holding (k2 (m), theta2 (rad)), clamped; None if unreachable."""
        n, m = self.k2_over_l2.size, self.theta2.size
        f = self.finger
        i = int((theta2 - f.theta2_min) / (f.theta2_max - f.theta2_min) * m)
        j = int(k2 / f.l2 * n)
        code = int(self.outcome[min(max(i, 0), m - 1), min(max(j, 0), n - 1)])
        return None if code == UNREACHABLE else Outcome.from_code(code)

    def fractions(self) -> dict[str, float]:
        """Fraction of the reachable cells in each outcome (every outcome listed)."""
        codes = self.outcome[self.reachable]
        counts = np.bincount(codes.astype(np.int64), minlength=len(Outcome))
        total = max(float(codes.size), 1.0)
        return {o.value: float(counts[o.code]) / total for o in Outcome}


def planar_plane(finger: PlanarFinger, theta1: float, radius: float = 0.0,
                 torque: float | None = None, k2_steps: int = 200,
                 theta2_steps: int = 200) -> PlanarPlane:
    """Compute the theta1 slice of a planar finger's plane (see the module docstring).

    Args:
        finger: The planar finger.
        theta1: Proximal joint angle of the slice (rad), within the finger's theta1 range.
        radius: Radius of a circular object (m), >= 0; 0 for a point.
        torque: Actuation torque Ta on the input (N m); the configured Ta if None.
        k2_steps: Grid cells along k2 / l2 (>= 2).
        theta2_steps: Grid cells along theta2 (>= 2).

    Raises:
        PlanarPlaneError: naming the argument that is out of range.
    """
    ta = finger.actuator.torque if torque is None else float(torque)
    for name, value in (('k2_steps', k2_steps), ('theta2_steps', theta2_steps)):
        if int(value) != value or value < 2:
            raise PlanarPlaneError(f'{name}: must be an integer >= 2 (got {value!r})')
    if not (math.isfinite(theta1) and finger.theta1_min <= theta1 <= finger.theta1_max):
        raise PlanarPlaneError(f'theta1: must lie in [{finger.theta1_min:.4g}, '
                               f'{finger.theta1_max:.4g}] rad (got {theta1!r})')
    if not (math.isfinite(radius) and radius >= 0.0):
        raise PlanarPlaneError(f'radius: must be >= 0 (got {radius!r})')
    if not (math.isfinite(ta) and ta > 0.0):
        raise PlanarPlaneError(f'torque: must be > 0 (got {ta!r})')
    u = (np.arange(k2_steps) + 0.5) / k2_steps
    span = finger.theta2_max - finger.theta2_min
    th2 = np.asarray(finger.theta2_min + (np.arange(theta2_steps) + 0.5) * (span / theta2_steps),
                     dtype=np.float64)
    kk, tt = np.meshgrid(u * finger.l2, th2)
    reachable = finger.reachable(np.full(tt.shape, float(theta1)), tt) & (
        kk >= finger.distal_surface.start)
    outcome = np.full(tt.shape, UNREACHABLE, dtype=np.uint8)
    shape = ContactShape.circle(radius) if radius > 0.0 else ContactShape.point()
    outcome[reachable] = classify(finger, shape, kk[reachable], tt[reachable], ta, float(theta1))
    with np.errstate(invalid='ignore', divide='ignore'):
        e = finger.equilibrium_locus(float(theta1), th2, torque=ta) / finger.l2
    return PlanarPlane(finger, float(theta1), float(radius), ta, u, th2, outcome, reachable,
                       np.asarray(np.where(np.isfinite(e), e, np.nan), dtype=np.float64))


#: Points of the equilibrium locus at which :func:`_attractive` judges a slice's locus.
SLICE_SUBGRID = 10
#: Bump when :func:`slice_plane` changes: cached slices of another version are not used.
SLICE_VERSION = 3


def planar_digest(finger: PlanarFinger) -> str:
    """Hex SHA-256 of a planar finger's description (:meth:`PlanarFinger.to_mapping`)."""
    text = json.dumps(finger.to_mapping(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def reference_theta1(finger: PlanarFinger) -> float:
    """Return the reference slice's theta1 (rad): the middle of the proximal joint range."""
    return 0.5 * (finger.theta1_min + finger.theta1_max)


def theta1_slices(finger: PlanarFinger, step: float) -> NDArray[np.float64]:
    """theta1 (rad) of the precomputed slices: the joint range every ``step`` rad or less.

    The first and last slices lie on the joint limits; there are at least two.

    >>> f = PlanarFinger(1.0, 1.0, None, theta1_min=0.0, theta1_max=1.0)  # type: ignore
    >>> theta1_slices(f, 0.3).round(3).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    span = finger.theta1_max - finger.theta1_min
    count = max(2, math.ceil(span / step - 1e-9) + 1)
    return np.linspace(finger.theta1_min, finger.theta1_max, count)


def slice_finger(finger: PlanarFinger, theta1: float, samples: int = 65) -> Finger:
    """Return the paper's finger equivalent to a planar finger at a fixed theta1 (rad).

    Same l1, l2, distal joint range, friction, actuator and distal spring; its transmission
    factor is ``R = -ga2 / ga1`` at theta1 (:meth:`PlanarFinger.transmission_factor`, the
    generalised paper eq. 9), held constant where the chain does not assemble. It describes
    a slice for drawing and for what needs a paper finger's lengths and limits; the forces
    and predictions of a planar finger come from the planar finger itself.
    """
    th2 = np.linspace(finger.theta2_min, finger.theta2_max, samples)
    r = np.asarray(finger.transmission_factor(theta1, th2), dtype=float)
    ok = np.isfinite(r)
    r = np.interp(th2, th2[ok], r[ok]) if ok.any() else np.zeros_like(th2)
    k, rest = finger.distal_spring.stiffness, finger.distal_spring.rest_angle
    return Finger(finger.l1, finger.l2, TableTransmission(tuple(th2.tolist()),
                                                          tuple(r.tolist())),
                  Spring(k, rest, k, k, False, rest, rest), finger.friction,
                  finger.theta2_min, finger.theta2_max, finger.actuator)


def _limit_codes(finger: PlanarFinger, theta1: float, theta2: NDArray[np.float64]
                 ) -> NDArray[np.int64]:
    """Outcome code of the limit holding each unreachable theta2 at theta1, -1 if reachable.

    A state beyond the stop rests on it, one beyond the input's travel (or where the chain
    does not assemble) on that limit: a neighbour there is no reason to warn.
    """
    t1 = np.full_like(theta2, theta1)
    with np.errstate(invalid='ignore'):
        stop = ~(finger.stop_margin(t1, theta2) >= -1e-8)
    codes = np.where(finger.reachable(t1, theta2), -1,
                     np.where(stop, Outcome.STABLE_TRANSMISSION_STOP.code,
                              Outcome.STABLE_INPUT_LIMIT.code))
    return codes.astype(np.int64)


def _held_codes(sliced: PlanarPlane, limits: NDArray[np.int64]) -> NDArray[np.uint8]:
    """Outcome codes of a slice with its unreachable cells filled.

    A theta2 row beyond the stop or the input's travel holds that limit's outcome
    (``limits``, :func:`_limit_codes`); on a reachable row, the cells below the start of the
    distal surface (no contact can be measured there) hold the row's first outcome on the
    surface, so that they make no frontier of their own.
    """
    outcome = sliced.outcome.copy()
    for row in range(outcome.shape[0]):
        on = np.nonzero(sliced.reachable[row])[0]
        if limits[row] >= 0 or on.size == 0:
            code = limits[row] if limits[row] >= 0 else Outcome.STABLE_INPUT_LIMIT.code
            outcome[row] = code
        else:
            outcome[row, :on[0]] = outcome[row, on[0]]
    return outcome


def slice_plane(finger: PlanarFinger, shape: ContactShape, theta1: float, k2_steps: int,
                theta2_steps: int) -> GraspPlane:
    """Compute the grasp-state plane of a planar finger at a fixed theta1 (rad): a slice.

    Forces f1 (at k1 = l1/2), f2 and the equilibrium locus and friction band (mu = 0,
    +-mu_s) are evaluated on the whole grid at theta1 (the generalised eq. 1-2, 6).
    Outcomes are those of :func:`predict_planar` cell for cell
    (:func:`~grasp_state_monitor.core.plane.slices.planar_plane`); unreachable states carry
    a limit's outcome (:func:`_held_codes`). Computed for the configured actuator torque.
    """
    ref = slice_finger(finger, theta1)
    l1, l2, ta = finger.l1, finger.l2, finger.actuator.torque
    radius = shape.radius if shape.kind == 'circle' else 0.0
    sliced = planar_plane(finger, theta1, radius, ta, k2_steps, theta2_steps)
    u, th = sliced.k2_over_l2, sliced.theta2
    k2g, thg = np.meshgrid(u * l2, th)
    f1, f2 = finger.contact_forces(0.5 * l1, k2g, theta1, thg)
    outcome = _held_codes(sliced, _limit_codes(finger, theta1, th))
    curve = np.linspace(finger.theta2_min, finger.theta2_max, 721)
    mu = finger.friction

    def locus(m: float) -> NDArray[np.float64]:
        e = np.asarray(finger.equilibrium_locus(theta1, curve, m), dtype=float) / l2
        return np.where(np.isfinite(e) & (e >= 0.0), e, np.nan)

    low, high = locus(-mu), locus(mu)
    e = locus(0.0)
    return GraspPlane(ref, shape, 0.5 * l1, ta, u, th, np.asarray(f1, float),
                      np.asarray(f2, float), outcome, curve, e,
                      np.fmin(low, high), np.fmax(low, high),
                      _attractive(finger, theta1, curve, e, radius), np.zeros((0, 2)))


def cached_slice_plane(finger: PlanarFinger, shape: ContactShape, theta1: float,
                       k2_steps: int, theta2_steps: int,
                       cache_dir: str | os.PathLike[str] | None = None) -> GraspPlane:
    """Return :func:`slice_plane` from the plane cache, computing and caching it if needed.

    The file is keyed by the planar finger's digest, theta1 (rad), the shape, the grid and
    :data:`SLICE_VERSION`; as for the paper's planes, an unreadable file is recomputed and a
    cache directory that cannot be used is logged and skipped.
    """
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    text = json.dumps([SLICE_VERSION, SLICE_SUBGRID, planar_digest(finger), float(theta1),
                       shape.to_mapping(), k2_steps, theta2_steps], sort_keys=True)
    path = folder / f'slice-{hashlib.sha256(text.encode()).hexdigest()[:24]}.npz'
    try:
        if path.is_file():
            return GraspPlane.load(path, slice_finger(finger, theta1), shape)
    except (OSError, ValueError, KeyError) as exc:
        _log.warning('grasp plane cache %s unusable (%s); recomputing', path, exc)
    plane = slice_plane(finger, shape, theta1, k2_steps, theta2_steps)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        plane.save(path)
    except OSError as exc:
        _log.warning('cannot write grasp plane cache %s: %s', path, exc)
    return plane


def _attractive(finger: PlanarFinger, theta1: float, curve: NDArray[np.float64],
                e: NDArray[np.float64], radius: float,
                samples: int = SLICE_SUBGRID) -> NDArray[np.bool_]:
    """Whether the locus e / l2 attracts the sliding state, at each curve sample.

    Judged at ``samples`` points of the locus inside the phalanx (nearest one held between
    them): attractive where the frictionless predictions from both sides, 2 % of l2 off the
    locus, end on it (STABLE_EQUILIBRIUM).
    """
    out = np.zeros(curve.size, dtype=bool)
    on = np.nonzero(np.isfinite(e) & (e > 0.04) & (e < 0.96))[0]
    if on.size == 0:
        return out
    smooth = dataclasses.replace(finger, friction=0.0)
    picks = on[np.linspace(0, on.size - 1, min(samples, on.size)).round().astype(int)]
    verdict = []
    for i in picks:
        ends = [predict_planar(smooth, theta1, float((e[i] + d) * finger.l2), float(curve[i]),
                               radius=radius).outcome for d in (-0.02, 0.02)]
        verdict.append(all(o is Outcome.STABLE_EQUILIBRIUM for o in ends))
    nearest = np.abs(on[:, None] - picks[None, :]).argmin(axis=1)
    out[on] = np.asarray(verdict)[nearest]
    return out
