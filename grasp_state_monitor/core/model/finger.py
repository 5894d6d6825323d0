"""Finger description: geometry, transmission, spring, friction, joint limits and actuator.

A :class:`Finger` is built and validated from a plain mapping, the same one the node gets from
ROS parameters and the command-line tools read from a YAML file (the ``model`` entry of a
finger in ``config/*.yaml``)::

    l1: 0.05                      # proximal phalanx length (m)
    l2: 0.035                     # distal phalanx length (m)
    transmission: {type: linkage, a: 0.05, b: 0.05, c: 0.0167, psi: 1.5708}
    spring: {stiffness: 0.01, rest_angle: 0.0}     # N m/rad, rad
    friction: 0.5                 # static friction coefficient mu_s
    theta2_min: 0.0               # rad
    theta2_max: 1.5708
    actuator: {torque: 0.2, torque_min: 0.05, torque_max: 0.5}   # N m

Any consistent length unit works (Table 1 of the paper is unitless with l1 = 1); forces are
then in (torque unit) / (length unit). Angles are always in radians.

Every rule broken raises :class:`~grasp_state_monitor.errors.FingerConfigError` with a
message naming the field, e.g. ``"spring.stiffness: must be >= 0 (got -1)"``.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
import hashlib
import itertools
import json
import math
from typing import Any

from grasp_state_monitor.core.model.transmission import (
    LinkageTransmission,
    TableTransmission,
    TendonTransmission,
    Transmission,
)
from grasp_state_monitor.errors import FingerConfigError
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['MIN_JOINT_RANGE', 'Actuator', 'Finger', 'Spring']

FloatArray = NDArray[np.float64]

#: Bump when a change of the analysis invalidates cached planes (2: the compiled march and
#: its plane classification).
ANALYSIS_VERSION = 2
#: Smallest distal joint range theta2_max - theta2_min (rad, 0.06 deg): below it a plane's
#: cells are thinner than any joint encoder resolves.
MIN_JOINT_RANGE = 1e-3


@dataclass(frozen=True)
class Spring:
    """Torsion spring at the distal joint: ``T2 = -K (theta2 - theta2_rest)``.

    T2 is positive when it flexes the finger (paper Fig. 3). The advisor may change the
    stiffness within ``[stiffness_min, stiffness_max]`` and, if ``rest_angle_adjustable``,
    the rest angle within ``[rest_angle_min, rest_angle_max]``.

    Attributes:
        stiffness: K (N m/rad), >= 0. Zero means no spring.
        rest_angle: theta2_rest (rad).
        stiffness_min: Smallest stiffness the advisor may recommend (N m/rad).
        stiffness_max: Largest stiffness the advisor may recommend (N m/rad).
        rest_angle_adjustable: Whether the advisor may recommend another rest angle.
        rest_angle_min: Smallest recommendable rest angle (rad).
        rest_angle_max: Largest recommendable rest angle (rad).
    """

    stiffness: float = 0.0
    rest_angle: float = 0.0
    stiffness_min: float = 0.0
    stiffness_max: float = 0.0
    rest_angle_adjustable: bool = False
    rest_angle_min: float = 0.0
    rest_angle_max: float = 0.0

    def torque(self, theta2: ArrayLike) -> FloatArray:
        """Spring torque T2 (N m) at ``theta2`` (rad), positive when flexing.

        >>> Spring(stiffness=2.0, rest_angle=0.5).torque(0.0).item()
        1.0
        """
        return -self.stiffness * (np.asarray(theta2, dtype=float) - self.rest_angle)


@dataclass(frozen=True)
class Actuator:
    """Actuation torque Ta and the range the advisor may recommend within.

    Attributes:
        torque: Ta (N m), > 0.
        torque_min: Smallest recommendable Ta (N m), > 0.
        torque_max: Largest recommendable Ta (N m).
    """

    torque: float = 1.0
    torque_min: float = 1.0
    torque_max: float = 1.0


@dataclass(frozen=True)
class Finger:
    """A two-phalanx underactuated finger (paper Figs. 3-4).

    Build it with :meth:`from_mapping`, which validates every field; the dataclass
    constructor performs no validation.

    Attributes:
        l1: Proximal phalanx length |O O1| (m).
        l2: Distal phalanx length (m).
        transmission: Provides the transmission factor R(theta2).
        spring: Spring at the distal joint.
        friction: Static friction coefficient mu_s at the distal contact, >= 0.
        theta2_min: Lower mechanical limit of the distal joint (rad).
        theta2_max: Upper mechanical limit of the distal joint (rad).
        actuator: Actuation torque and its limits.
    """

    l1: float
    l2: float
    transmission: Transmission
    spring: Spring
    friction: float
    theta2_min: float
    theta2_max: float
    actuator: Actuator

    # -- construction ----------------------------------------------------------------------

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Finger:
        """Build and validate a finger from a plain mapping (see the module docstring).

        Raises:
            FingerConfigError: naming the field and the rule broken.

        >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
        ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
        >>> f.R(0.3).item(), f.theta2_max
        (-0.5, 1.5707963267948966)
        """
        m = _Fields(mapping, '')
        l1 = m.number('l1', gt=0.0)
        l2 = m.number('l2', gt=0.0)
        theta2_min = m.number('theta2_min', default=0.0, ge=-math.pi, le=math.pi)
        theta2_max = m.number('theta2_max', default=math.pi / 2, ge=-math.pi, le=math.pi)
        if not theta2_min < theta2_max:
            raise FingerConfigError(
                f'theta2_min: must be < theta2_max (got {theta2_min:.4g} >= {theta2_max:.4g})'
            )
        if not theta2_max - theta2_min >= MIN_JOINT_RANGE:
            raise FingerConfigError(
                f'theta2_max: must exceed theta2_min by at least {MIN_JOINT_RANGE:g} rad '
                f'(got a range of {theta2_max - theta2_min:.4g} rad)'
            )
        friction = m.number('friction', default=0.0, ge=0.0)
        transmission = _transmission(m.sub('transmission', required=True), l1)
        spring = _spring(m.sub('spring'))
        actuator = _actuator(m.sub('actuator'))
        m.reject_unknown()
        transmission.check(theta2_min, theta2_max)
        finger = cls(l1, l2, transmission, spring, friction, theta2_min, theta2_max, actuator)
        finger._check_transmission_finite()
        return finger

    def to_mapping(self) -> dict[str, Any]:
        """Return the plain mapping that :meth:`from_mapping` rebuilds this finger from."""
        return {
            'l1': self.l1,
            'l2': self.l2,
            'transmission': self.transmission.to_mapping(),
            'spring': dataclasses.asdict(self.spring),
            'friction': self.friction,
            'theta2_min': self.theta2_min,
            'theta2_max': self.theta2_max,
            'actuator': dataclasses.asdict(self.actuator),
        }

    def digest(self) -> str:
        """Hex SHA-256 of the canonical description (and analysis version), for caches."""
        text = json.dumps([ANALYSIS_VERSION, self.to_mapping()], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def with_torque(self, torque: float) -> Finger:
        """Return a copy with another actuation torque Ta (N m), limits unchanged."""
        actuator = dataclasses.replace(self.actuator, torque=torque)
        return dataclasses.replace(self, actuator=actuator)

    def with_spring(self, *, stiffness: float | None = None,
                    rest_angle: float | None = None) -> Finger:
        """Return a copy with another spring stiffness (N m/rad) and/or rest angle (rad)."""
        spring = self.spring
        if stiffness is not None:
            spring = dataclasses.replace(spring, stiffness=stiffness)
        if rest_angle is not None:
            spring = dataclasses.replace(spring, rest_angle=rest_angle)
        return dataclasses.replace(self, spring=spring)

    def with_joint_limits(self, theta2_min: float, theta2_max: float) -> Finger:
        """Return a validated copy with other distal joint limits (rad)."""
        mapping = self.to_mapping()
        mapping['theta2_min'], mapping['theta2_max'] = theta2_min, theta2_max
        return Finger.from_mapping(mapping)

    # -- transmission -------------------------------------------------------------------------

    def R(self, theta2: ArrayLike) -> FloatArray:  # noqa: N802 (paper symbol)
        """Transmission factor R at ``theta2`` (rad) (paper eq. 3, 4 or a table)."""
        return self.transmission.R(theta2)

    def R_at(self, theta2: float) -> float:  # noqa: N802 (paper symbol)
        """Transmission factor at one angle ``theta2`` (rad), as a float (hot paths)."""
        return self.transmission.R_at(theta2)

    def h(self, theta2: ArrayLike) -> FloatArray:
        """Equivalent directed distance ``h = -R l1 / (1 + R)`` (m), inverse of eq. 3."""
        r = self.R(theta2)
        with np.errstate(divide='ignore', invalid='ignore'):
            return -r * self.l1 / (1.0 + r)

    def _check_transmission_finite(self) -> None:
        th = np.linspace(self.theta2_min, self.theta2_max, 2001)
        r = self.R(th)
        bad = ~np.isfinite(r)
        if bad.any():
            raise FingerConfigError(
                f'transmission: R is not finite at theta2 = {th[np.argmax(bad)]:.2f} rad'
            )


# -- validation helpers ----------------------------------------------------------------------

_MISSING = object()


class _Fields:
    """Reads fields of one mapping, remembering which were used, with path-named errors."""

    def __init__(self, mapping: Any, path: str) -> None:
        if not isinstance(mapping, Mapping):
            where = path.rstrip('.') or 'finger description'
            raise FingerConfigError(f'{where}: must be a mapping (got {type(mapping).__name__})')
        self.mapping = mapping
        self.path = path
        self.used: set[str] = set()

    def name(self, key: str) -> str:
        return f'{self.path}{key}'

    def get(self, key: str, default: Any = _MISSING) -> Any:
        self.used.add(key)
        if key in self.mapping:
            return self.mapping[key]
        if default is _MISSING:
            raise FingerConfigError(f'{self.name(key)}: required field is missing')
        return default

    def number(self, key: str, default: Any = _MISSING, *, gt: float | None = None,
               ge: float | None = None, le: float | None = None) -> float:
        value = self.get(key, default)
        return _check_number(self.name(key), value, gt=gt, ge=ge, le=le)

    def numbers(self, key: str) -> tuple[float, ...]:
        value = self.get(key)
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            raise FingerConfigError(f'{self.name(key)}: must be a list of numbers')
        return tuple(_check_number(f'{self.name(key)}[{i}]', v) for i, v in enumerate(value))

    def flag(self, key: str, default: bool) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            raise FingerConfigError(f'{self.name(key)}: must be true or false (got {value!r})')
        return value

    def text(self, key: str, default: Any = _MISSING) -> str:
        value = self.get(key, default)
        if not isinstance(value, str):
            raise FingerConfigError(f'{self.name(key)}: must be a string (got {value!r})')
        return value

    def sub(self, key: str, required: bool = False) -> _Fields:
        value = self.get(key, _MISSING if required else {})
        return _Fields(value, f'{self.name(key)}.')

    def reject_unknown(self, also_known: tuple[str, ...] = ()) -> None:
        unknown = sorted(set(map(str, self.mapping)) - self.used - set(also_known))
        if unknown:
            expected = ', '.join(sorted(self.used | set(also_known)))
            raise FingerConfigError(
                f'{self.name(unknown[0])}: unknown field (expected one of: {expected})'
            )


def _check_number(name: str, value: Any, *, gt: float | None = None, ge: float | None = None,
                  le: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise FingerConfigError(f'{name}: must be a number (got {value!r})')
    x = float(value)
    if not math.isfinite(x):
        raise FingerConfigError(f'{name}: must be finite (got {x})')
    if gt is not None and not x > gt:
        raise FingerConfigError(f'{name}: must be > {gt:g} (got {x:.6g})')
    if ge is not None and not x >= ge:
        raise FingerConfigError(f'{name}: must be >= {ge:.6g} (got {x:.6g})')
    if le is not None and not x <= le:
        raise FingerConfigError(f'{name}: must be <= {le:.6g} (got {x:.6g})')
    return x


_TRANSMISSION_KEYS = {
    'linkage': ('a', 'b', 'c', 'psi'),
    'tendon': ('r1', 'r2'),
    'table': ('theta2_samples', 'R_samples'),
}


def _transmission(m: _Fields, l1: float) -> Transmission:
    kind = m.text('type')
    if kind not in _TRANSMISSION_KEYS:
        raise FingerConfigError(
            f"{m.name('type')}: must be one of linkage, tendon, table (got {kind!r})"
        )
    # Fields of the other types may be present (ROS declares them all) and are ignored.
    others = tuple(k for t, keys in _TRANSMISSION_KEYS.items() if t != kind for k in keys)
    result: Transmission
    if kind == 'linkage':
        result = LinkageTransmission(
            l1, m.number('a', gt=0.0), m.number('b', gt=0.0), m.number('c', gt=0.0),
            m.number('psi', ge=-2 * math.pi, le=2 * math.pi),
        )
    elif kind == 'tendon':
        result = TendonTransmission(m.number('r1', gt=0.0), m.number('r2', gt=0.0))
    else:
        th = m.numbers('theta2_samples')
        r = m.numbers('R_samples')
        if len(th) < 2 or len(th) != len(r):
            raise FingerConfigError(
                f"{m.name('R_samples')}: needs one value per theta2 sample, at least 2 "
                f'(got {len(r)} values for {len(th)} samples)'
            )
        if any(b <= a for a, b in itertools.pairwise(th)):
            raise FingerConfigError(f"{m.name('theta2_samples')}: must be strictly increasing")
        result = TableTransmission(th, r)
    m.reject_unknown(others)
    return result


def _check_within(m: _Fields, key: str, value: float, low: float, high: float) -> None:
    """Raise unless ``low <= value <= high``: ``key`` outside ``[key_min, key_max]``."""
    if not low <= value <= high:
        raise FingerConfigError(
            f'{m.name(key)}: must lie within [{key}_min, {key}_max] '
            f'(got {value:.6g} outside [{low:.6g}, {high:.6g}])'
        )


def _spring(m: _Fields) -> Spring:
    k = m.number('stiffness', default=0.0, ge=0.0)
    rest = m.number('rest_angle', default=0.0)
    k_min = m.number('stiffness_min', default=k, ge=0.0)
    k_max = m.number('stiffness_max', default=k, ge=0.0)
    _check_within(m, 'stiffness', k, k_min, k_max)
    adjustable = m.flag('rest_angle_adjustable', False)
    r_min = m.number('rest_angle_min', default=rest)
    r_max = m.number('rest_angle_max', default=rest)
    _check_within(m, 'rest_angle', rest, r_min, r_max)
    m.reject_unknown()
    return Spring(k, rest, k_min, k_max, adjustable, r_min, r_max)


def _actuator(m: _Fields) -> Actuator:
    ta = m.number('torque', default=1.0, gt=0.0)
    ta_min = m.number('torque_min', default=ta, gt=0.0)
    ta_max = m.number('torque_max', default=ta, gt=0.0)
    _check_within(m, 'torque', ta, ta_min, ta_max)
    m.reject_unknown()
    return Actuator(ta, ta_min, ta_max)
