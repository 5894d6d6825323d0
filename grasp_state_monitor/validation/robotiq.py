"""The Robotiq 2F-85's agreement catalogue: ``predict_planar`` against MuJoCo.

Distal-only starts in encompassing mode (the coupler at least :data:`STOP_MARGIN` off its
stop, the driver :data:`INPUT_MARGIN` inside its travel), drawn with a seeded generator over
the whole reachable joint range and the whole pad (k2 from :data:`PAD_START` to
:data:`PAD_END` of l2); a point-like sphere (:data:`SPHERE_RADIUS`) and a cylinder
(:data:`CYLINDER_RADIUS`, axis along the joint axes); torques :data:`TORQUES` up to the
actuator's full 2.5 N m. Each start is run in MuJoCo on the unmodified Menagerie model
(:mod:`~grasp_state_monitor.sim.gripper_runs`) frictionless and with the pads' friction
(0.7 and 0.6; mu_s = 0.6, the smaller, in the prediction), and predicted by
:func:`~grasp_state_monitor.core.march.prediction.predict_planar` on the finger that the
importer reads from the same model. ``bench/robotiq_agreement.py`` prints the table;
test/validation/test_robotiq_agreement.py runs a subset. Units: m, rad, N m.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, replace
import functools

from grasp_state_monitor.core.march.prediction import predict_planar, Prediction
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.sim.gripper_runs import (
    FRICTION_DRIFT,
    gripper_geometry,
    GripperRun,
    GripperStart,
    pad_start,
    run_gripper,
)
import numpy as np

__all__ = ['CYLINDER_RADIUS', 'SPHERE_RADIUS', 'TORQUES', 'Comparison', 'agreement',
           'catalogue', 'compare', 'finger']

#: Torques on the driver (N m), up to the actuator's full 2.5 N m.
TORQUES = (0.05, 0.2, 0.5, 1.25, 2.5)
#: Radius (m) of the point-like sphere and of the cylinder.
SPHERE_RADIUS = 0.001
CYLINDER_RADIUS = 0.01
#: Encompassing mode: the coupler this far (rad) off its stop, the driver inside its travel.
STOP_MARGIN = 0.05
INPUT_MARGIN = 0.02
#: Share of l2 where the starts' contacts lie (the pad begins at 0.158 l2).
PAD_START = 0.18
PAD_END = 0.98
#: The pads' friction (the smaller of 0.7 and 0.6).
FRICTION = 0.6


@functools.cache
def finger(friction: float = 0.0) -> PlanarFinger:
    """Return the right finger read from the Menagerie model, at ``friction``.

    The importer's description, with the pad's start (7.02 mm, where the pad boxes begin)
    on the distal surface: a contact that slides below it leaves the pad.
    """
    _, mapping = gripper_geometry()
    f = PlanarFinger.from_mapping(mapping)
    return replace(f, friction=friction,
                   distal_surface=replace(f.distal_surface, start=pad_start()))


def catalogue(count: int, friction: float, seed: int = 0) -> list[GripperStart]:
    """``count`` starts (module docstring), alternately sphere and cylinder, seeded."""
    f = finger()
    rng = np.random.default_rng(seed)
    out: list[GripperStart] = []
    while len(out) < count:
        th1 = float(rng.uniform(f.theta1_min, f.theta1_max))
        th2 = float(rng.uniform(f.theta2_min, f.theta2_max))
        if not (f.reachable(th1, th2) and float(f.stop_margin(th1, th2)) > STOP_MARGIN
                and float(f.input_margin(th1, th2)) > INPUT_MARGIN):
            continue
        cylinder = len(out) % 2 == 1
        out.append(GripperStart(
            th1, float(rng.uniform(PAD_START, PAD_END)) * f.l2, th2,
            float(TORQUES[int(rng.integers(len(TORQUES)))]),
            CYLINDER_RADIUS if cylinder else SPHERE_RADIUS,
            'cylinder' if cylinder else 'sphere', friction))
    return out


@dataclass(frozen=True)
class Comparison:
    """One start: the prediction and MuJoCo's run.

    Attributes:
        start: The start.
        predicted: :func:`predict_planar`'s answer.
        frictionless: The prediction without friction (for a start with friction).
        run: MuJoCo's judged run.
    """

    start: GripperStart
    predicted: Prediction
    frictionless: Prediction
    run: GripperRun

    @property
    def judged(self) -> str:
        """The predicted outcome in the words of MuJoCo's judge.

        The judge calls a rest with friction ``STABLE_FRICTION`` only if the frictionless
        model, restarted there, moves more than
        :data:`~grasp_state_monitor.sim.gripper_runs.FRICTION_DRIFT`; a state held by
        friction whose frictionless slide ends on the locus within that drift (both joints)
        is ``STABLE_EQUILIBRIUM`` in its words.
        """
        p, q = self.predicted, self.frictionless
        if (p.outcome is Outcome.STABLE_FRICTION and q.outcome is Outcome.STABLE_EQUILIBRIUM
                and q.travel < FRICTION_DRIFT
                and abs(q.final_theta2 - self.start.theta2) < FRICTION_DRIFT):
            return Outcome.STABLE_EQUILIBRIUM.value
        return p.outcome.value

    @property
    def agrees(self) -> bool:
        """Whether MuJoCo's outcome is the predicted one (exactly, not as judged)."""
        return self.run.outcome == self.predicted.outcome.value

    @property
    def agrees_as_judged(self) -> bool:
        """Whether MuJoCo's outcome is :attr:`judged`."""
        return self.run.outcome == self.judged


def compare(start: GripperStart) -> Comparison:
    """Predict a start and run it in MuJoCo."""
    mu = FRICTION if start.friction > 0.0 else 0.0
    state = (start.theta1, start.k2, start.theta2)
    predicted = predict_planar(finger(mu), *state, torque=start.torque, radius=start.radius)
    frictionless = predict_planar(finger(0.0), *state, torque=start.torque,
                                  radius=start.radius)
    return Comparison(start, predicted, frictionless, run_gripper(start))


def agreement(results: Iterable[Comparison], judged: bool = False
              ) -> tuple[int, int, Counter[tuple[str, str]]]:
    """Return (agreeing, total, counts of (predicted, MuJoCo) outcome pairs).

    With ``judged``, the prediction is taken in the judge's words (:attr:`Comparison.judged`).
    """
    items = list(results)
    pairs = Counter(((c.judged if judged else c.predicted.outcome.value), str(c.run.outcome))
                    for c in items)
    ok = sum((c.agrees_as_judged if judged else c.agrees) for c in items)
    return ok, len(items), pairs


def outcomes() -> tuple[str, ...]:
    """Names of the outcomes, in the vocabulary's order."""
    return tuple(o.value for o in Outcome)
