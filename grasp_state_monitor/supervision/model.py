"""The finger model: a finger, its contact shape and its precomputed grasp-state plane.

:func:`build_model` loads the plane from the cache or computes it (the slow step of a
configuration change); :class:`FingerModel` answers the frontier test in O(1).

**Planar fingers** (:class:`~grasp_state_monitor.core.planar.PlanarFinger`): the plane
depends on theta1. :func:`build_model` precomputes one slice every ``plane.theta1_step`` rad
over the proximal joint range (:func:`theta1_slices`), each by :func:`slice_plane`; the hot
path picks the slice nearest the live theta1 in O(1) (:meth:`FingerModel.plane_at`), for the
frontier test and the node's image. :attr:`FingerModel.plane` is the reference slice, at the
middle of the theta1 range (:func:`reference_theta1`), shown before any joint state.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
from pathlib import Path
import threading
import time

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger, Spring
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.planar_plane import planar_plane, PlanarPlane
from grasp_state_monitor.core.planar_prediction import predict_planar
from grasp_state_monitor.core.plane import default_cache_dir, GraspPlane
from grasp_state_monitor.core.transmission import TableTransmission
from grasp_state_monitor.supervision.settings import FingerSettings, PlaneSettings
import numpy as np
from numpy.typing import NDArray

__all__ = ['SLICE_SUBGRID', 'SLICE_VERSION', 'FingerModel', 'build_model', 'cached_slice_plane',
           'model_key', 'planar_digest', 'reference_theta1', 'slice_finger', 'slice_plane',
           'theta1_slices']

_STABLE_BY_CODE = np.array([o.is_stable for o in Outcome])
#: Points of the equilibrium locus at which :func:`_attractive` judges a slice's locus.
SLICE_SUBGRID = 10
#: Bump when :func:`slice_plane` changes: cached slices of another version are not used.
SLICE_VERSION = 2

_log = logging.getLogger(__name__)


def model_key(settings: FingerSettings, plane: PlaneSettings) -> tuple[object, ...]:
    """Return what a :class:`FingerModel` depends on: finger, shape, grid, cache dir."""
    key: tuple[object, ...] = (settings.finger.digest(), settings.shape, plane.k2_steps,
                               plane.theta2_steps, plane.cache_dir)
    if settings.planar is not None:
        key += (planar_digest(settings.planar), plane.theta1_step)
    return key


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
    (:func:`~grasp_state_monitor.core.planar_plane.planar_plane`); unreachable states carry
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


class FingerModel:
    """A finger, its contact shape and its precomputed plane, swapped in as one.

    The plane decides the frontier test in O(1) (a dilated mask of the non-stable cells,
    cached per margin) and gives the image; the exact prediction uses the finger and shape.
    The plane is computed for the configured actuator torque. A planar finger's model holds
    one plane per theta1 slice (all on the same grid); :attr:`plane` is the reference one.

    Args:
        finger: The finger (for a planar finger, :func:`slice_finger` at the reference theta1).
        shape: Local object shape at the distal contact.
        plane: Its grasp-state plane (the reference slice of a planar finger).
        key: What the model was built from (see :func:`model_key`).
        compute_time_s: Wall time spent loading or computing the plane (s).
        planar: The planar finger, None for the paper's finger.
        slices: ``(theta1 (rad), plane)`` of each precomputed slice, at equal steps of theta1
            (a planar finger only).
    """

    def __init__(self, finger: Finger, shape: ContactShape, plane: GraspPlane,
                 key: tuple[object, ...] = (), compute_time_s: float = 0.0,
                 planar: PlanarFinger | None = None,
                 slices: tuple[tuple[float, GraspPlane], ...] = ()) -> None:
        self.finger = finger
        self.shape = shape
        self.plane = plane
        self.key = key
        self.compute_time_s = compute_time_s
        self.planar = planar
        self.slices = slices or ((math.nan, plane),)
        self._planes = [p for _, p in self.slices]
        self._ref = next((i for i, p in enumerate(self._planes) if p is plane), 0)
        first, last = self.slices[0][0], self.slices[-1][0]
        self._s0 = first
        self._sscale = (len(self.slices) - 1) / (last - first) if len(self.slices) > 1 else 0.0
        self._m = plane.theta2.size
        self._n = plane.k2_over_l2.size
        self._t0 = finger.theta2_min
        #: The distal joint range ``(theta2_min, theta2_max)`` (rad).
        self.theta2_range = (finger.theta2_min, finger.theta2_max)
        self._tscale = self._m / (finger.theta2_max - finger.theta2_min)
        self._kscale = self._n / finger.l2
        self._masks: dict[tuple[int, int], list[bytes]] = {}
        self._lock = threading.Lock()

    def describe(self) -> str:
        """Describe the plane in words, e.g. ``'200 x 200 cells, point'``."""
        text = f'{self._n} x {self._m} cells, {self.shape}'
        if len(self.slices) > 1:
            text += f', {len(self.slices)} theta1 slices'
        return text

    def slice_index(self, theta1: float) -> int:
        """Index of the slice nearest ``theta1`` (rad), clamped; NaN: the reference one. O(1)."""
        x = (theta1 - self._s0) * self._sscale + 0.5
        last = len(self._planes) - 1
        if 0.0 < x < last + 1:
            return int(x)
        return last if x >= last + 1 else (0 if x <= 0.0 else self._ref)

    def plane_at(self, theta1: float) -> GraspPlane:
        """Return the plane of the slice nearest ``theta1`` (rad) (a paper finger: its plane)."""
        return self._planes[self.slice_index(theta1)]

    def cell(self, k2: float, theta2: float) -> tuple[int, int]:
        """Grid cell ``(theta2 index, k2 index)`` holding (k2 (m), theta2 (rad)), clamped.

        Any float is clamped onto the grid, huge and infinite ones included (NaN: index 0).
        """
        x = (theta2 - self._t0) * self._tscale
        y = k2 * self._kscale
        m, n = self._m, self._n
        i = int(x) if 0.0 < x < m else (m - 1 if x >= m else 0)
        j = int(y) if 0.0 < y < n else (n - 1 if y >= n else 0)
        return i, j

    def near_unstable(self, k2: float, theta2: float, margin: int,
                      theta1: float = math.nan) -> bool:
        """Whether a cell within ``margin`` cells (Chebyshev) of the state is non-stable. O(1).

        On the slice nearest ``theta1`` (rad) for a planar finger.
        """
        index = self.slice_index(theta1)
        mask = self._masks.get((index, margin))
        if mask is None:
            mask = self._build_mask(index, margin)
        i, j = self.cell(k2, theta2)
        return bool(mask[i][j])

    def _build_mask(self, index: int, margin: int) -> list[bytes]:
        with self._lock:
            key = (index, margin)
            if key not in self._masks:
                unstable = ~_STABLE_BY_CODE[self._planes[index].outcome]
                self._masks[key] = [row.tobytes() for row in
                                    _dilate(unstable, max(int(margin), 0)).astype(np.uint8)]
            return self._masks[key]


def _dilate(mask: NDArray[np.bool_], margin: int) -> NDArray[np.bool_]:
    """Square (Chebyshev) dilation of a boolean raster by ``margin`` cells."""
    out = mask.copy()
    for axis in (0, 1):
        src = out.copy()
        n = src.shape[axis]
        for d in range(1, min(margin, n - 1) + 1):
            lo = [slice(None)] * 2
            hi = [slice(None)] * 2
            lo[axis], hi[axis] = slice(0, n - d), slice(d, n)
            out[tuple(lo)] |= src[tuple(hi)]
            out[tuple(hi)] |= src[tuple(lo)]
    return out


def build_model(settings: FingerSettings, plane: PlaneSettings) -> FingerModel:
    """Load the finger's plane from the cache or compute it (tens of ms at 200 x 200).

    For a planar finger, load or compute its theta1 slices (:func:`theta1_slices`,
    :func:`cached_slice_plane`). This is the slow step of a configuration change; the node runs it
    in a worker thread.
    """
    start = time.perf_counter()
    planar = settings.planar
    cache = plane.cache_dir or None
    folder = os.path.expanduser(cache) if cache else None
    if planar is not None:
        slices = tuple((float(t), cached_slice_plane(planar, settings.shape, float(t),
                                                     plane.k2_steps, plane.theta2_steps,
                                                     folder))
                       for t in theta1_slices(planar, plane.theta1_step))
        ref = slices[min(range(len(slices)),
                         key=lambda i: abs(slices[i][0] - reference_theta1(planar)))][1]
        return FingerModel(settings.finger, settings.shape, ref, model_key(settings, plane),
                           time.perf_counter() - start, planar, slices)
    grid = GraspPlane.load_or_compute(settings.finger, settings.shape, plane.k2_steps,
                                      plane.theta2_steps, cache_dir=folder)
    return FingerModel(settings.finger, settings.shape, grid, model_key(settings, plane),
                       time.perf_counter() - start)
