"""Proof of a design in physics that no one tuned: MuJoCo on random distal-only starts.

The plane says which distal-only starts lose the object. :func:`loss_check` puts that to the
independent MuJoCo finger of :mod:`grasp_state_monitor.sim` (which never imports the core):
the same random starts (k2/l2, theta2) are run from rest for two designs, the baseline and
the best one, and each design's MuJoCo loss rate (ejection, distal contact lost) is
compared with the rate its plane predicts at those starts, with Wilson 95 % intervals
(:func:`wilson_interval`). The starts are drawn uniformly over k2/l2 in
[:data:`K2_LOW`, :data:`K2_HIGH`] and the joint range: the simulated point is a rod on
capsule phalanges, which is no point on a line within about 0.05 l1 of the distal joint
(docs/mujoco_agreement.md, "k2 -> 0 corner").

A run that neither rests nor loses the object within :data:`DURATION` counts as undecided;
it is reported and left out of the rates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import math
import multiprocessing
from typing import Any

from grasp_state_monitor.design.planes import predicted_outcomes
from grasp_state_monitor.supervision.supervisor import FingerSettings
import numpy as np

__all__ = ['DURATION', 'K2_HIGH', 'K2_LOW', 'LossRate', 'loss_check', 'random_starts',
           'simulate_starts', 'wilson_interval']

#: Range of k2/l2 of the random starts (see the module docstring).
K2_LOW = 0.05
K2_HIGH = 0.98
#: Simulated time limit of one start (s), as docs/mujoco_agreement.md's sweep.
DURATION = 10.0
#: MuJoCo outcomes that keep the object.
_KEPT = ('STABLE_TWO_CONTACT', 'STABLE_EQUILIBRIUM', 'STABLE_JOINT_LIMIT', 'STABLE_FRICTION')


@dataclass(frozen=True)
class LossRate:
    """Losses among decided starts, with the Wilson 95 % interval of the rate.

    Attributes:
        lost: Starts that lost the object.
        decided: Starts with an outcome (lost or kept).
        undecided: Starts without one (MuJoCo only: neither rest nor loss in time).
        low: Lower end of the interval of the rate.
        high: Upper end.
    """

    lost: int
    decided: int
    undecided: int
    low: float
    high: float

    @property
    def rate(self) -> float:
        """Loss rate lost / decided (NaN without a decided start)."""
        return self.lost / self.decided if self.decided else math.nan


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a proportion k / n (95 % for the default z).

    ``(p + z^2/2n -+ z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)``, p = k / n.

    >>> [round(x, 4) for x in wilson_interval(10, 100)]
    [0.0552, 0.1744]
    >>> wilson_interval(0, 0)
    (0.0, 1.0)
    """
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = p + z * z / (2 * n)
    spread = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    scale = 1 + z * z / n
    return max(0.0, (centre - spread) / scale), min(1.0, (centre + spread) / scale)


def rate_of(kept: Sequence[bool | None]) -> LossRate:
    """Return the loss rate of outcomes: True kept, False lost, None undecided.

    >>> rate_of([True, False, None, True]).lost, rate_of([True, False, None]).decided
    (1, 2)
    """
    decided = [k for k in kept if k is not None]
    lost = sum(1 for k in decided if not k)
    return LossRate(lost, len(decided), len(kept) - len(decided),
                    *wilson_interval(lost, len(decided)))


def random_starts(count: int, seed: int, theta2_range: tuple[float, float]
                  ) -> list[tuple[float, float]]:
    """``count`` starts (k2/l2, theta2 rad), uniform over the module's k2 range and joints."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(K2_LOW, K2_HIGH, count)
    th = rng.uniform(theta2_range[0], theta2_range[1], count)
    return [(float(a), float(b)) for a, b in zip(u, th, strict=True)]


def _simulate_one(model: Mapping[str, Any], contact: Mapping[str, Any], k2: float,
                  theta2: float) -> str | None:
    from grasp_state_monitor.sim import DistalStart, Scenario, simulate

    scenario = Scenario('design-proof', dict(model), dict(contact), DistalStart(k2, theta2),
                        duration=DURATION)
    return simulate(scenario).truth.outcome


def simulate_starts(model: Mapping[str, Any], contact: Mapping[str, Any],
                    starts: Sequence[tuple[float, float]], jobs: int = 1) -> list[str | None]:
    """Return the MuJoCo outcome of each start (k2/l2, theta2 rad) of a finger mapping."""
    l2 = float(model['l2'])
    args = [(model, contact, u * l2, th) for u, th in starts]
    if jobs <= 1:
        return [_simulate_one(*a) for a in args]
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        return list(pool.map(_simulate_one, *zip(*args, strict=True)))


def loss_check(settings: FingerSettings, starts: Sequence[tuple[float, float]],
               steps: int = 200, jobs: int = 1) -> dict[str, Any]:
    """Predicted and MuJoCo loss rates of one design at the same starts.

    Returns:
        ``{'predicted': LossRate, 'mujoco': LossRate, 'outcomes': [(u, theta2, predicted,
        mujoco), ...]}``: the plane's outcome (``steps`` x ``steps``) and MuJoCo's at each
        start.
    """
    model = settings.finger.to_mapping()
    contact = settings.shape.to_mapping()
    predicted = predicted_outcomes(settings, starts, steps)
    simulated = simulate_starts(model, contact, starts, jobs)
    kept_sim = [None if o is None else o in _KEPT for o in simulated]
    return {'predicted': rate_of([o.is_stable for o in predicted]),
            'mujoco': rate_of(kept_sim),
            'outcomes': [(u, th, p.value, s) for (u, th), p, s in
                         zip(starts, predicted, simulated, strict=True)]}
