"""The precomputed grasp-state plane of a finger (paper Figs. 5 and 9-12).

A :class:`GraspPlane` holds, on a grid over (k2/l2, theta2):

* the signs (and values, at a reference k1) of the contact forces f1 and f2 (paper Fig. 5);
* the final outcome of a distal-only contact of the chosen shape starting at each state
  (paper Figs. 9-11, 16; sect. 4.3.1 for lines);

and, over theta2, the equilibrium curve (eq. 6), the friction band (sect. 4.2.2), which parts
of the locus attract or repel the sliding state and the paradox points where trajectories
touch it. A live state is looked up in O(1);
:func:`~grasp_state_monitor.core.march.prediction.predict` gives the exact answer for one
state. Planes are cached on disk (npz) under a hash of the finger description, the shape and
the grid, so that a restart does not recompute.

The grid is cell-centred: ``k2/l2 = (i + 1/2) / N`` and
``theta2 = theta2_min + (j + 1/2) (theta2_max - theta2_min) / M``. Arrays are indexed
``[theta2 index, k2 index]`` (theta2 vertical, as in the paper's figures). Units: m, rad, N.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
from dataclasses import dataclass, field
import hashlib
import json
import logging
import os
from pathlib import Path
import zipfile
import zlib

from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import ANALYSIS_VERSION, Finger
from grasp_state_monitor.core.model.statics import (
    contact_forces,
    equilibrium_locus,
    proximal_force_numerator,
)
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.classify import classify
from grasp_state_monitor.errors import GraspStateError
import numpy as np
from numpy.typing import NDArray

__all__ = ['GraspPlane', 'PlaneError', 'default_cache_dir']

_log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]
CodeArray = NDArray[np.uint8]


class PlaneError(GraspStateError, ValueError):
    """A plane cannot be computed on the grid asked for, or a plane file is not usable.

    The message names the argument or the file, e.g. ``"<path>: unknown outcome code"``.
    """


def default_cache_dir() -> Path:
    """``$GRASP_STATE_CACHE``, else ``$XDG_CACHE_HOME/grasp_state_monitor``, else ~/.cache."""
    env = os.environ.get('GRASP_STATE_CACHE')
    if env:
        return Path(env)
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'grasp_state_monitor'


@dataclass
class GraspPlane:
    """A finger's grasp-state plane for one contact shape (see the module docstring).

    Attributes:
        finger: The finger (its joint limits set the theta2 range).
        shape: Local object shape at the distal contact.
        k1: Proximal contact location (m) at which the f1 values are given (its sign does
            not depend on k1).
        torque: Actuation torque Ta (N m) the plane was computed for.
        k2_over_l2: Grid of k2 / l2, shape (N,).
        theta2: Grid of theta2 (rad), shape (M,).
        f1: Proximal force (N) at k1 for a two-contact state, shape (M, N).
        f2: Distal force (N), shape (M, N).
        outcome: Outcome codes (:attr:`Outcome.code`) of a distal-only contact, (M, N).
        curve_theta2: theta2 samples of the curves (rad), shape (C,).
        equilibrium: Equilibrium locus e / l2 for mu = 0 (eq. 6), NaN where undefined, (C,).
        band_low: Lower edge e / l2 of the friction band (mu = +-mu_s), (C,).
        band_high: Upper edge e / l2 of the friction band, (C,).
        attractive: Whether the locus attracts the sliding state there, (C,).
        paradox: Paradox points (k2 / l2, theta2) where trajectories touch the locus, (P, 2).
    """

    finger: Finger
    shape: ContactShape
    k1: float
    torque: float
    k2_over_l2: FloatArray
    theta2: FloatArray
    f1: FloatArray
    f2: FloatArray
    outcome: CodeArray
    curve_theta2: FloatArray
    equilibrium: FloatArray
    band_low: FloatArray
    band_high: FloatArray
    attractive: NDArray[np.bool_]
    paradox: FloatArray
    _lookup: list[bytes] = field(default_factory=list, repr=False)

    # -- construction ----------------------------------------------------------------------

    @classmethod
    def compute(cls, finger: Finger, shape: ContactShape | None = None, k2_steps: int = 400,
                theta2_steps: int = 400, k1: float | None = None,
                torque: float | None = None) -> GraspPlane:
        """Compute the plane (see :func:`~grasp_state_monitor.core.plane.classify.classify`).

        Args:
            finger: The finger; its joint limits give the theta2 range.
            shape: Object shape at the distal contact; a point if None.
            k2_steps: Grid cells along k2 / l2 (>= 2).
            theta2_steps: Grid cells along theta2 (>= 2).
            k1: Proximal contact location (m) for the f1 values; l1 / 2 if None.
            torque: Actuation torque Ta (N m); the configured Ta if None.

        Raises:
            PlaneError: for grids smaller than 2 x 2 or a k1 outside (0, l1].
        """
        shape = shape or ContactShape.point()
        if k2_steps < 2 or theta2_steps < 2:
            raise PlaneError(f'grid must be at least 2 x 2 (got {k2_steps} x {theta2_steps})')
        k1 = 0.5 * finger.l1 if k1 is None else float(k1)
        if not 0.0 < k1 <= finger.l1:
            raise PlaneError(f'k1 = {k1:g} must lie on the proximal phalanx (0, {finger.l1:g}]')
        ta = finger.actuator.torque if torque is None else float(torque)
        u = (np.arange(k2_steps) + 0.5) / k2_steps
        th = np.asarray(finger.theta2_min + (np.arange(theta2_steps) + 0.5) * (
            (finger.theta2_max - finger.theta2_min) / theta2_steps), dtype=np.float64)
        k2g = u[None, :] * finger.l2 * np.ones((theta2_steps, 1))
        thg = th[:, None] * np.ones((1, k2_steps))
        f1, f2 = contact_forces(finger, k1, k2g, thg, torque=ta)
        outcome = classify(finger, shape, k2g, thg, ta, resolution=max(k2_steps, theta2_steps))
        curves = _curves(finger, ta)
        return cls(finger, shape, k1, ta, u, th, f1, f2, outcome, *curves)

    @staticmethod
    def cache_key(finger: Finger, shape: ContactShape, k2_steps: int, theta2_steps: int,
                  k1: float | None = None, torque: float | None = None) -> str:
        """Hex key of a plane: finger digest, shape, grid, k1, torque, analysis version."""
        text = json.dumps([ANALYSIS_VERSION, finger.digest(), shape.to_mapping(), k2_steps,
                           theta2_steps, k1, torque], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    @classmethod
    def load_or_compute(cls, finger: Finger, shape: ContactShape | None = None,
                        k2_steps: int = 400, theta2_steps: int = 400,
                        k1: float | None = None, torque: float | None = None,
                        cache_dir: str | os.PathLike[str] | None = None) -> GraspPlane:
        """Return the cached plane if one matches, else compute it and cache it.

        A cache file that cannot be read is recomputed and replaced (and logged); a cache
        directory that cannot be used at all (not writable, a name too long, not a
        directory...) is logged and skipped: the plane is computed as without a cache.
        """
        shape = shape or ContactShape.point()
        folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        key = cls.cache_key(finger, shape, k2_steps, theta2_steps, k1, torque)
        path = folder / f'plane-{key[:24]}.npz'
        plane = cls._cached(path, finger, shape)
        if plane is None:
            plane = cls.compute(finger, shape, k2_steps, theta2_steps, k1, torque)
            try:
                folder.mkdir(parents=True, exist_ok=True)
                plane.save(path)
            except OSError as exc:
                _log.warning('cannot write grasp plane cache %s: %s', _short(path), _short(exc))
        return plane

    @classmethod
    def _cached(cls, path: Path, finger: Finger, shape: ContactShape) -> GraspPlane | None:
        """Return the plane cached at ``path``; None if there is none or it is unusable."""
        try:
            if not path.is_file():
                return None
            return cls.load(path, finger, shape)
        except (OSError, ValueError, KeyError) as exc:
            _log.warning('grasp plane cache %s unusable (%s); recomputing', _short(path),
                         _short(exc))
            return None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the plane's arrays to an npz file (atomically: write, then rename)."""
        path = Path(path)
        tmp = path.with_name(path.name + f'.{os.getpid()}.tmp')
        try:
            self._write(tmp)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise

    def _write(self, tmp: Path) -> None:
        with open(tmp, 'wb') as fh:
            np.savez_compressed(
                fh, k1=self.k1, torque=self.torque, k2_over_l2=self.k2_over_l2,
                theta2=self.theta2, f1=self.f1, f2=self.f2, outcome=self.outcome,
                curve_theta2=self.curve_theta2, equilibrium=self.equilibrium,
                band_low=self.band_low, band_high=self.band_high, attractive=self.attractive,
                paradox=self.paradox, digest=np.array(self.finger.digest()),
            )

    @classmethod
    def load(cls, path: str | os.PathLike[str], finger: Finger,
             shape: ContactShape) -> GraspPlane:
        """Read a plane written by :meth:`save` for this finger and shape.

        Raises:
            PlaneError: if the file is not a plane of this finger or is inconsistent.
            OSError: if it cannot be read.
        """
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (EOFError, ValueError, NotImplementedError, zipfile.BadZipFile,
                zlib.error) as exc:  # truncated, damaged or not an npz file
            raise PlaneError(f'{path}: not a grasp plane file ({exc})') from exc
        if str(data.get('digest')) != finger.digest():
            raise PlaneError(f'{path}: computed for another finger description')
        n, m = data['k2_over_l2'].size, data['theta2'].size
        for name in ('f1', 'f2', 'outcome'):
            if data[name].shape != (m, n):
                raise PlaneError(f'{path}: array {name} has shape {data[name].shape}, '
                                 f'expected {(m, n)}')
        if data['outcome'].size and int(data['outcome'].max()) >= len(Outcome):
            raise PlaneError(f'{path}: unknown outcome code')
        return cls(finger, shape, float(data['k1']), float(data['torque']),
                   data['k2_over_l2'], data['theta2'], data['f1'], data['f2'],
                   data['outcome'].astype(np.uint8), data['curve_theta2'], data['equilibrium'],
                   data['band_low'], data['band_high'], data['attractive'].astype(bool),
                   data['paradox'].reshape(-1, 2))

    # -- queries ---------------------------------------------------------------------------

    def __post_init__(self) -> None:
        """Prepare the O(1) lookup."""
        self._lookup = [row.tobytes() for row in np.ascontiguousarray(self.outcome)]
        self._n = self.k2_over_l2.size
        self._m = self.theta2.size
        self._kscale = self._n / self.finger.l2
        self._t0 = self.finger.theta2_min
        self._tscale = self._m / (self.finger.theta2_max - self.finger.theta2_min)

    def lookup_code(self, k2: float, theta2: float) -> int:
        """Outcome code of the grid cell holding (k2 (m), theta2 (rad)); clamps to the grid."""
        i = int((theta2 - self._t0) * self._tscale)
        j = int(k2 * self._kscale)
        i = 0 if i < 0 else (self._m - 1 if i >= self._m else i)
        j = 0 if j < 0 else (self._n - 1 if j >= self._n else j)
        return self._lookup[i][j]

    def lookup(self, k2: float, theta2: float) -> Outcome:
        """Outcome of a distal-only contact at (k2 (m), theta2 (rad)), from the grid. O(1)."""
        return Outcome.from_code(self.lookup_code(k2, theta2))

    def fractions(self) -> dict[str, float]:
        """Fraction of the plane's cells in each outcome (all outcomes listed)."""
        counts = np.bincount(self.outcome.ravel(), minlength=len(Outcome))
        total = float(self.outcome.size)
        return {o.value: float(counts[o.code]) / total for o in Outcome}

    def positive_fraction(self) -> float:
        """Fraction of cells where both f1 and f2 are > 0 (two-contact stable, eq. 5)."""
        return float(np.mean((self.f1 > 0) & (self.f2 > 0)))

    def rows(self) -> Iterator[tuple[float, float, float, float, str]]:
        """Yield ``(k2_over_l2, theta2_rad, f1, f2, outcome)`` for every grid state."""
        names = [o.value for o in Outcome]
        for i, th in enumerate(self.theta2.tolist()):
            f1r, f2r, orow = self.f1[i].tolist(), self.f2[i].tolist(), self.outcome[i].tolist()
            for j, u in enumerate(self.k2_over_l2.tolist()):
                yield u, th, f1r[j], f2r[j], names[orow[j]]

    def trajectory_through(self, k2: float, theta2: float,
                           samples: int = 200) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Contact trajectory through a state, for figures (eq. 14 or 16-17).

        Returns ``(k2_over_l2, theta2, beta_rate_sign)`` along the part of the trajectory on
        the phalanx, where the sign says in which direction of the samples the state moves
        (+1: towards higher index).
        """
        radius = self.shape.radius if self.shape.kind == 'circle' else 0.0
        fam = ContactFamily(self.finger.l1, radius)
        dc, _ = fam.to_param(np.asarray(k2, dtype=float), np.asarray(theta2, dtype=float))
        bmax = float(fam.beta_max(dc, self.finger.l2))
        betas = np.linspace(-bmax, bmax, samples)
        tk2, tth = fam.to_state(np.full(samples, float(dc)), betas)
        g = proximal_force_numerator(self.finger, tk2, tth, torque=self.torque)
        return tk2 / self.finger.l2, tth, -np.sign(g)


def _short(item: object, limit: int = 200) -> str:
    """Return a path (or a message) for a log line, its middle cut out if it is very long."""
    text = str(item)
    if len(text) <= limit:
        return text
    return f'{text[:limit // 2]}...{text[-limit // 2:]} ({len(text)} characters)'


def _curves(finger: Finger, torque: float, samples: int = 721) -> tuple[
        FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.bool_], FloatArray]:
    """Equilibrium curve, friction band, attractive part and paradox points."""
    th = np.linspace(finger.theta2_min, finger.theta2_max, samples)
    l2 = finger.l2
    with np.errstate(invalid='ignore', divide='ignore'):
        e = equilibrium_locus(finger, th, torque=torque) / l2
        ep = equilibrium_locus(finger, th, mu=finger.friction, torque=torque) / l2
        em = equilibrium_locus(finger, th, mu=-finger.friction, torque=torque) / l2
    e = np.where(np.isfinite(e), e, np.nan)
    lo = np.where(np.isfinite(ep) & np.isfinite(em), np.minimum(ep, em), np.nan)
    hi = np.where(np.isfinite(ep) & np.isfinite(em), np.maximum(ep, em), np.nan)
    # Attractive where g = k1 k2 f1 grows with beta along the trajectory through the locus.
    fam = ContactFamily(finger.l1)
    on = np.isfinite(e) & (e > 0.0)
    k2 = np.where(on, e, 0.5) * l2
    dc, beta = fam.to_param(k2, th)
    eps = 1e-6
    ka, ta = fam.to_state(dc, beta - eps)
    kb, tb = fam.to_state(dc, beta + eps)
    slope = (proximal_force_numerator(finger, kb, tb, torque=torque)
             - proximal_force_numerator(finger, ka, ta, torque=torque))
    attractive = on & (slope > 0.0)
    # Paradox points: the slope changes sign along the part of the locus on the phalanx.
    valid = on & (e > 1e-3) & (e <= 1.0)
    s = np.sign(slope)
    idx = np.nonzero(valid[:-1] & valid[1:] & (s[:-1] * s[1:] < 0))[0]
    t = slope[idx] / (slope[idx] - slope[idx + 1])
    pth = th[idx] + t * (th[idx + 1] - th[idx])
    pe = e[idx] + t * (e[idx + 1] - e[idx])
    paradox = np.stack([pe, pth], axis=-1) if idx.size else np.zeros((0, 2))
    return th, e, lo, hi, attractive, paradox
