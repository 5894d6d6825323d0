"""The finger model: a finger, its contact shape and its precomputed grasp-state plane.

:func:`build_model` loads the plane from the cache or computes it (the slow step of a
configuration change); :class:`FingerModel` answers the frontier test in O(1).
"""

from __future__ import annotations

import os
import threading
import time

from grasp_state_monitor.core.contact import ContactShape
from grasp_state_monitor.core.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane import GraspPlane
from grasp_state_monitor.supervision.settings import FingerSettings, PlaneSettings
import numpy as np
from numpy.typing import NDArray

__all__ = ['FingerModel', 'build_model', 'model_key']

_STABLE_BY_CODE = np.array([o.is_stable for o in Outcome])


def model_key(settings: FingerSettings, plane: PlaneSettings) -> tuple[object, ...]:
    """Return what a :class:`FingerModel` depends on: finger, shape, grid, cache dir."""
    return (settings.finger.digest(), settings.shape, plane.k2_steps, plane.theta2_steps,
            plane.cache_dir)


class FingerModel:
    """A finger, its contact shape and its precomputed plane, swapped in as one.

    The plane decides the frontier test in O(1) (a dilated mask of the non-stable cells,
    cached per margin) and gives the image; the exact prediction uses the finger and shape.
    The plane is computed for the configured actuator torque.

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        plane: Its grasp-state plane.
        key: What the model was built from (see :func:`model_key`).
        compute_time_s: Wall time spent loading or computing the plane (s).
    """

    def __init__(self, finger: Finger, shape: ContactShape, plane: GraspPlane,
                 key: tuple[object, ...] = (), compute_time_s: float = 0.0) -> None:
        self.finger = finger
        self.shape = shape
        self.plane = plane
        self.key = key
        self.compute_time_s = compute_time_s
        self._m = plane.theta2.size
        self._n = plane.k2_over_l2.size
        self._t0 = finger.theta2_min
        #: The distal joint range ``(theta2_min, theta2_max)`` (rad).
        self.theta2_range = (finger.theta2_min, finger.theta2_max)
        self._tscale = self._m / (finger.theta2_max - finger.theta2_min)
        self._kscale = self._n / finger.l2
        self._masks: dict[int, list[bytes]] = {}
        self._lock = threading.Lock()

    def describe(self) -> str:
        """Describe the plane in words, e.g. ``'200 x 200 cells, point'``."""
        return f'{self._n} x {self._m} cells, {self.shape}'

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

    def near_unstable(self, k2: float, theta2: float, margin: int) -> bool:
        """Whether a cell within ``margin`` cells (Chebyshev) of the state is non-stable. O(1)."""
        mask = self._masks.get(margin)
        if mask is None:
            mask = self._build_mask(margin)
        i, j = self.cell(k2, theta2)
        return bool(mask[i][j])

    def _build_mask(self, margin: int) -> list[bytes]:
        with self._lock:
            if margin not in self._masks:
                unstable = ~_STABLE_BY_CODE[self.plane.outcome]
                self._masks[margin] = [row.tobytes() for row in
                                       _dilate(unstable, max(int(margin), 0)).astype(np.uint8)]
            return self._masks[margin]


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

    This is the slow step of a configuration change; the node runs it in a worker thread.
    """
    start = time.perf_counter()
    cache = plane.cache_dir or None
    grid = GraspPlane.load_or_compute(settings.finger, settings.shape, plane.k2_steps,
                                      plane.theta2_steps,
                                      cache_dir=os.path.expanduser(cache) if cache else None)
    return FingerModel(settings.finger, settings.shape, grid, model_key(settings, plane),
                       time.perf_counter() - start)
