"""The finger model: a finger, its contact shape and its precomputed grasp-state plane.

:func:`build_model` loads the plane from the cache or computes it (the slow step of a
configuration change) and loads the compiled march (:func:`~grasp_state_monitor.core.march.
prediction.warm_up`), so that the first live instant pays neither; :class:`FingerModel`
answers the frontier test in O(1).

**Fingers whose answers depend on theta1** (a planar finger with limits on theta1, a
proximal spring or a crank off the proximal axis): :func:`build_model` precomputes one plane
slice every ``plane.theta1_step`` rad over the proximal joint range
(:func:`~grasp_state_monitor.core.plane.slices.theta1_slices`), each by
:func:`~grasp_state_monitor.core.plane.slices.slice_plane`; the hot path picks the slice
nearest the live theta1 in O(1) (:meth:`FingerModel.plane_at`), for the frontier test, the
loss map and the node's image. :attr:`FingerModel.plane` is the reference slice, at the
middle of the theta1 range (:func:`~grasp_state_monitor.core.plane.slices.reference_theta1`),
shown before any joint state.
"""

from __future__ import annotations

import math
import os
import threading
import time

from grasp_state_monitor.core.march.prediction import warm_up
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar, PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.core.plane.slices import (
    cached_slice_plane,
    planar_digest,
    reference_theta1,
    theta1_slices,
)
from grasp_state_monitor.supervision import estimator_kernel
from grasp_state_monitor.supervision.checks import theta1_limits
from grasp_state_monitor.supervision.settings import FingerSettings, PlaneSettings
import numpy as np
from numpy.typing import NDArray

__all__ = ['FingerModel', 'build_model', 'model_key']

_STABLE_BY_CODE = np.array([o.is_stable for o in Outcome])


def model_key(settings: FingerSettings, plane: PlaneSettings) -> tuple[object, ...]:
    """Return what a :class:`FingerModel` depends on: finger, shape, grid, cache dir."""
    key: tuple[object, ...] = (settings.finger.digest(), settings.shape, plane.k2_steps,
                               plane.theta2_steps, plane.cache_dir)
    if settings.planar is not None:
        key += (planar_digest(settings.planar), plane.theta1_step)
    return key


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
        planar: The planar finger description, None for the paper's finger.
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
        #: The one model of the finger (:func:`~grasp_state_monitor.core.model.planar.
        #: as_planar`): what the forces, predictions, advice and time to event use.
        self.model: PlanarFinger = planar if planar is not None else as_planar(finger)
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
        #: The proximal joint range ``(theta1_min, theta1_max)`` (rad) as the input checks
        #: take it (:func:`~grasp_state_monitor.supervision.checks.theta1_limits`).
        self.theta1_range = theta1_limits(self.model.theta1_min, self.model.theta1_max)
        #: The actuator joint's travel in its own coordinate (rad; infinite: none).
        self.actuator_range = _actuator_range(self.model)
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

    For a planar finger, load or compute its theta1 slices
    (:func:`~grasp_state_monitor.core.plane.slices.theta1_slices`,
    :func:`~grasp_state_monitor.core.plane.slices.cached_slice_plane`). The compiled march is
    loaded first (:func:`~grasp_state_monitor.core.march.prediction.warm_up`). This is the
    slow step of a configuration change; the node runs it in a worker thread.
    """
    start = time.perf_counter()
    warm_up()
    if settings.tactile is not None:     # the estimator's compiled steps too
        estimator_kernel.warm_up()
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


def _actuator_range(model: PlanarFinger) -> tuple[float, float]:
    """Return the actuator joint's travel (rad), its input's limits mapped back to the joint."""
    tr, jmap = model.transmission, model.input_map
    ends = sorted(((tr.input_min - jmap.offset) / jmap.sign,
                   (tr.input_max - jmap.offset) / jmap.sign))
    return ends[0], ends[1]
