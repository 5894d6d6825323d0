"""The compiled march holds to the paper finger's former Python march (the oracle).

On random states of the Table 1 fingers (with springs, friction, wide joint ranges, an R
table), of the scenario catalogue's fingers and shapes, and on the planes of the paper's
figures, the package's predictions and planes equal the oracle's outcome for outcome. Where
the two differ the oracle is the one that is wrong: a fine reference march (the planar
oracle with 4096 samples and 48 bisections, :mod:`oracle.planar_march`) arbitrates, and the
compiled march agrees with it to :data:`ARBITER_TOLERANCE`.
"""

import math

from core_fixtures import load_finger, modified, SPRING_SET2_MODEL
from grasp_state_monitor.core.march.prediction import march_state, predict, predict_many
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.sim import CATALOGUE
from grasp_state_monitor.sim.simulate import DistalStart
import numpy as np
from oracle import paper_prediction
from oracle.planar_march import planar_march
import pytest

#: Ends (rad; m relative to l1) of the compiled march and the oracle agree to this: the
#: oracle interpolates each margin linearly between samples and polishes by two regula
#: falsi steps (6.5e-4 at worst measured, against the fine reference's 2e-10 for the
#: compiled march).
END_TOLERANCE = 2e-3
#: The compiled march against the fine reference where the oracle is overruled.
ARBITER_TOLERANCE = 1e-8
#: At most this fraction of states may be overruled (measured: 1 in 2000).
OVERRULED = 0.01

FINGERS = {
    'set1': lambda: load_finger('set1'),
    'set2': lambda: load_finger('set2'),
    'soft_gripper': lambda: load_finger('soft_gripper'),
    'example_finger': lambda: load_finger('example_finger'),
    'set1_spring_friction': lambda: modified(
        load_finger('set1'), spring={'stiffness': 0.3, 'rest_angle': -0.2}, friction=0.3),
    'set2_spring_l1_0.05': lambda: Finger.from_mapping(SPRING_SET2_MODEL),
    'set2_wide': lambda: modified(load_finger('set2'), theta2_min=-math.pi / 2),
    'r_table': lambda: modified(load_finger('set1'), transmission={
        'type': 'table', 'theta2_samples': [0.0, 0.4, 0.9, 1.6],
        'R_samples': [-0.35, -0.3, -0.2, -0.1]}, theta2_max=1.6),
}
SHAPES = {'point': lambda f: ContactShape.point(),
          'circle': lambda f: ContactShape.circle(0.1 * f.l1),
          'line': lambda f: ContactShape.line(0.2 * f.l2)}


def random_states(finger: Finger, count: int, seed: int):
    """Distal-only states (k2, theta2, Ta) over the phalanx, the joint range and 0.3-2 Ta."""
    rng = np.random.default_rng(seed)
    return [(float(finger.l2 * (1.0 - rng.random())),
             float(rng.uniform(finger.theta2_min, finger.theta2_max)),
             float(finger.actuator.torque * rng.uniform(0.3, 2.0))) for _ in range(count)]


def fine(finger: Finger, k2: float, theta2: float, ta: float, radius: float):
    """March one point or circle state with the fine reference."""
    return planar_march(as_planar(finger), 0.0, k2, theta2, torque=ta, radius=radius,
                        samples=4096)


def arbitrate(finger: Finger, shape: ContactShape, k2: float, theta2: float,
              ta: float) -> None:
    """Where the oracle is overruled, the compiled march agrees with the fine reference."""
    vertices = [k2] if shape.kind != 'line' else [k2, k2 + shape.length]
    radius = shape.radius if shape.kind == 'circle' else 0.0
    for k in vertices:
        if k > finger.l2:
            continue
        got = march_state(finger, k, theta2, ta, radius=radius)
        want = fine(finger, k, theta2, ta, radius)
        assert got.event == want.event, (k, theta2, ta)
        assert got.final_theta2 == pytest.approx(want.final_theta2, abs=ARBITER_TOLERANCE)


def compare(finger: Finger, shape: ContactShape, states) -> tuple[int, set[Outcome]]:
    """Hold :func:`predict` to the oracle on the states; return (overruled, outcomes)."""
    overruled, outcomes = 0, set()
    for k2, theta2, ta in states:
        got = predict(finger, shape, k2, theta2, ta)
        want = paper_prediction.predict(finger, shape, k2, theta2, ta)
        outcomes.add(want.outcome)
        if got.outcome is not want.outcome:
            arbitrate(finger, shape, k2, theta2, ta)
            overruled += 1
            continue
        assert got.final_k2 == pytest.approx(want.final_k2, abs=END_TOLERANCE * finger.l1)
        assert got.final_theta2 == pytest.approx(want.final_theta2, abs=END_TOLERANCE)
        assert got.travel == pytest.approx(want.travel, abs=END_TOLERANCE)
        assert got.theta1_direction == want.theta1_direction
        assert (-1 if got.rule is None else list(type(got.rule)).index(got.rule)) == want.rule
        if want.outcome.is_ejection:
            assert got.theta2_direction == want.theta2_direction
    return overruled, outcomes


@pytest.mark.parametrize('shape', list(SHAPES))
@pytest.mark.parametrize('name', list(FINGERS))
def test_predictions_are_the_oracles(name, shape):
    finger = FINGERS[name]()
    states = random_states(finger, 150, seed=len(name))
    overruled, outcomes = compare(finger, SHAPES[shape](finger), states)
    assert overruled <= OVERRULED * len(states)
    assert len(outcomes) >= 2, outcomes   # the states are not trivial


def test_overruled_states_are_where_the_oracle_is_coarse():
    """Overrule the oracle at the one state of 2000 where it differs from the compiled march.

    Set 1 with a spring, 55 um from the distal joint: the fine reference ends on the locus,
    as the compiled march does; the oracle's sub-sampled interval sees the distal force
    vanish.
    """
    finger = modified(load_finger('set1'), spring={'stiffness': 0.3, 'rest_angle': -0.2})
    state = (5.536296826928281e-05, 0.19390255055708713, 1.0823539331594367)
    want = paper_prediction.predict(finger, ContactShape.point(), *state)
    assert want.outcome is Outcome.DISTAL_CONTACT_LOST
    assert predict(finger, ContactShape.point(), *state).outcome is Outcome.STABLE_EQUILIBRIUM
    arbitrate(finger, ContactShape.point(), *state)


@pytest.mark.parametrize('name', list(FINGERS)[:4])
def test_answers_do_not_depend_on_theta1(name):
    """The paper's finger has no theta1: the answers at any theta1 are the same floats."""
    finger = FINGERS[name]()
    for k2, theta2, ta in random_states(finger, 40, seed=3):
        at_zero = predict(finger, ContactShape.point(), k2, theta2, ta)
        for theta1 in (-2.0, 0.37, 11.0):
            assert predict(finger, ContactShape.point(), k2, theta2, ta, theta1) == at_zero


def _scenario_states(scenario, finger: Finger):
    """Return the scenario's distal start and a grid of its finger's states."""
    ta = finger.actuator.torque
    # Up to 0.98 l2: exactly at the fingertip the span of a slide is nil, and the oracle
    # tells a move off a joint limit by a step of 1/255 of that span (rounding decides).
    grid = [(float(u * finger.l2), float(th), ta) for u in np.linspace(0.05, 0.98, 8)
            for th in np.linspace(finger.theta2_min, finger.theta2_max, 8)]
    start = scenario.start
    if isinstance(start, DistalStart):
        grid.insert(0, (start.k2, start.theta2, ta))
    return grid


@pytest.mark.parametrize('name', list(CATALOGUE))
def test_scenario_catalogue_is_the_oracles(name):
    scenario = CATALOGUE[name]
    finger = Finger.from_mapping(scenario.model)
    shape = ContactShape.from_mapping(scenario.contact)
    states = _scenario_states(scenario, finger)
    overruled, _ = compare(finger, shape, states)
    assert overruled <= 1


#: Planes of the paper's figures: (finger, shape).
FIGURES = {
    'fig9_set1': ('set1', 'point'),
    'fig10_set2': ('set2', 'point'),
    'fig11_soft_gripper': ('soft_gripper', 'point'),
    'fig16_set2_circle': ('set2', 'circle'),
    'sect431_set2_line': ('set2', 'line'),
    'example_friction': ('example_finger', 'point'),
}


def _frontier(codes: np.ndarray) -> np.ndarray:
    """Cells whose 3x3 neighbourhood holds more than one outcome."""
    pad = np.pad(codes, 1, mode='edge')
    out = np.zeros(codes.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            out |= pad[1 + di:1 + di + codes.shape[0], 1 + dj:1 + dj + codes.shape[1]] != codes
    return out


@pytest.mark.parametrize('figure', list(FIGURES))
def test_figure_planes_are_the_oracles(figure):
    """The compiled plane's cells equal the oracle's on 98 % of the cells, and it is as exact.

    Both planes read their outcomes from tables of trajectories (a cell takes its nearest
    trajectory's answer), so both are wrong at some cells by about a table step; against the
    exact march of every cell's centre, the compiled plane is wrong away from its own
    frontiers at no more cells than the oracle's plane, or 0.2 % of them.
    """
    name, shape_name = FIGURES[figure]
    finger = FINGERS[name]()
    shape = SHAPES[shape_name](finger)
    n = 120
    plane = GraspPlane.compute(finger, shape, n, n)
    k2 = plane.k2_over_l2[None, :] * finger.l2 * np.ones((n, 1))
    th = plane.theta2[:, None] * np.ones((1, n))
    want = paper_prediction.classify(finger, shape, k2, th, plane.torque, 2 * n, 1024)
    assert (plane.outcome != want).mean() <= 0.02
    exact = predict_many(finger, shape, np.nan, k2, 0.0, th, plane.torque).outcome
    ours = (plane.outcome != exact) & ~_frontier(plane.outcome)
    theirs = (want != exact) & ~_frontier(want)
    assert ours.sum() <= max(theirs.sum(), 0.002 * ours.size), (ours.sum(), theirs.sum())
