"""Reference oracle: the paper finger's predictions and plane in Python, as the package had them.

The composition the package's ``predict`` and ``GraspPlane.compute`` made of the Python march
(:mod:`oracle.paper_march`) before the compiled march replaced it: a point or a circle is one
march; a line is two point marches (its vertices, paper sect. 4.3.1) decided by the rules
below, written with numpy as they were; a plane's outcomes come from the table of
trajectories of :func:`oracle.paper_march.classify_states`. Units: m, rad, N m.
"""

from __future__ import annotations

from typing import NamedTuple

from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
import numpy as np
from oracle.paper_march import (
    classify_states,
    event_outcome,
    event_outcome_codes,
    march_state,
    theta2_direction,
)

HELD, VERTEX1, VERTEX2 = 0, 1, 2
#: The rules in the order of ``LineRule``: both unstable, opposite, same direction, beyond.
BOTH_UNSTABLE, OPPOSITE, SAME_DIRECTION, BEYOND_TIP = 0, 1, 2, 3
_STABLE_CODES = np.array([o.is_stable for o in Outcome])


class OraclePrediction(NamedTuple):
    """What the package's ``Prediction`` held (the rule as its index, -1 for none)."""

    outcome: Outcome
    final_k2: float
    final_theta2: float
    travel: float
    theta1_direction: int
    theta2_direction: int
    rule: int


def line_decision(v1_stable, v1_direction, v2_on_phalanx, v2_stable, v2_direction):
    """Return ``(decider, rule)`` of the line rules, on arrays (the former numpy version)."""
    s1 = np.asarray(v1_stable, dtype=bool)
    on = np.asarray(v2_on_phalanx, dtype=bool)
    s2 = np.asarray(v2_stable, dtype=bool) & on
    opposite = np.asarray(v1_direction) * np.asarray(v2_direction) <= 0
    beyond = ~on
    both_unstable = on & ~s1 & ~s2
    rule = np.select([beyond, both_unstable, opposite], [BEYOND_TIP, BOTH_UNSTABLE, OPPOSITE],
                     default=SAME_DIRECTION)
    decider = np.select([beyond & s1, beyond, both_unstable, opposite],
                        [HELD, VERTEX1, VERTEX2, HELD], default=VERTEX2)
    return decider.astype(np.int64), rule.astype(np.int64)


def _march(finger: Finger, radius: float, k2: float, theta2: float,
           torque: float | None) -> OraclePrediction:
    m = march_state(finger, ContactFamily(finger.l1, radius), k2, theta2, torque)
    return OraclePrediction(event_outcome(m.event, m.theta2_direction), m.final_k2,
                            m.final_theta2, m.travel, -m.beta_direction, m.theta2_direction, -1)


def predict(finger: Finger, shape: ContactShape, k2: float, theta2: float,
            torque: float | None = None) -> OraclePrediction:
    """Predict a distal-only state as the former ``predict`` did (point, circle or line)."""
    if shape.kind != 'line':
        return _march(finger, shape.radius, k2, theta2, torque)
    k2b = k2 + shape.length
    v1 = _march(finger, 0.0, k2, theta2, torque)
    v2 = _march(finger, 0.0, k2b, theta2, torque) if k2b <= finger.l2 else v1
    dirs = theta2_direction(finger, ContactFamily(finger.l1), np.array([k2, min(k2b, finger.l2)]),
                            np.array([theta2, theta2]), torque)
    decider, rule = line_decision(v1.outcome.is_stable, dirs[0], k2b <= finger.l2,
                                  v2.outcome.is_stable, dirs[1])
    if int(decider) == HELD:
        return OraclePrediction(Outcome.STABLE_EQUILIBRIUM, k2, theta2, 0.0, 0, 0, int(rule))
    chosen = v1 if int(decider) == VERTEX1 else v2
    return chosen._replace(rule=int(rule))


def classify(finger: Finger, shape: ContactShape, k2, theta2, torque: float,
             trajectories: int, samples: int):
    """Classify many distal-only states as the former plane did: their outcome codes."""
    if shape.kind != 'line':
        fam = ContactFamily(finger.l1, shape.radius)
        ev, dr = classify_states(finger, fam, k2, theta2, torque, trajectories, samples)
        return event_outcome_codes(ev, dr)
    fam = ContactFamily(finger.l1)
    k2b = k2 + shape.length
    on = k2b <= finger.l2
    k2b = np.minimum(k2b, finger.l2)
    both_k2 = np.concatenate([k2.ravel(), k2b.ravel()])
    both_th = np.concatenate([theta2.ravel(), theta2.ravel()])
    ev, dr = classify_states(finger, fam, both_k2, both_th, torque, trajectories, samples)
    codes = event_outcome_codes(ev, dr)
    start_dir = theta2_direction(finger, fam, both_k2, both_th, torque)
    n = k2.size
    c1, c2 = codes[:n], codes[n:]
    decider, _ = line_decision(_STABLE_CODES[c1], start_dir[:n], on.ravel(),
                               _STABLE_CODES[c2], start_dir[n:])
    out = np.where(decider == VERTEX1, c1, c2)
    out = np.where(decider == HELD, Outcome.STABLE_EQUILIBRIUM.code, out)
    return out.reshape(k2.shape).astype(np.uint8)
