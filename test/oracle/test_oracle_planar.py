"""The compiled march holds to the planar finger's former reference march (the oracle).

On random reachable states of the Robotiq 2F-85 (``config/robotiq_2f85.yaml``; with and
without friction, its pad starting where the file's does), of a crank off the proximal axis,
of random cranks and of the paper's fingers with theta1 limits, the compiled march ends
where the oracle does, event for event; and the 2F-85's input at its travel limit rests or
lets go as the locked finger's balance says.
"""

import dataclasses
import functools
import math

from core_fixtures import load_finger, offset_crank, robotiq
from grasp_state_monitor.core.march.kernel import EVENT_INPUT_LIMIT, EVENT_LOST
from grasp_state_monitor.core.march.prediction import march_state, predict_planar
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.errors import FingerConfigError
import numpy as np
from oracle.planar_march import input_limit_end, planar_march
import pytest

#: The compiled march ends where the oracle does, to these (rad; m relative to l1): the
#: oracle bisects to rounding, the compiled march stops its Illinois iteration at steps of
#: 1e-11 rad of beta. Measured: 5e-11 at most.
END_TOLERANCE = 1e-9


def planar_march_fast(finger, theta1, k2, theta2, torque=None, radius=0.0):
    """March a state with the compiled march, in the oracle's argument order."""
    return march_state(finger, k2, theta2, torque, theta1, radius)


def random_crank(seed: int) -> PlanarFinger:
    """Return a random crank finger that assembles over its joint box (offset pads, springs)."""
    rng = np.random.default_rng(seed)
    while True:
        l1 = rng.uniform(0.03, 0.08)
        mapping = {
            'l1': l1, 'l2': l1 * rng.uniform(0.5, 1.0),
            'transmission': {'type': 'crank', 'pivot_x': l1 * rng.uniform(-0.3, 0.3),
                             'pivot_y': l1 * rng.uniform(-0.3, 0.1),
                             'a': l1 * rng.uniform(0.3, 1.0), 'b': l1 * rng.uniform(0.8, 1.5),
                             'c': l1 * rng.uniform(0.2, 0.5), 'psi': rng.uniform(0.8, 2.0),
                             'branch': -1},
            'springs': {'proximal': {'stiffness': rng.uniform(0.0, 0.05), 'rest_angle': 1.0},
                        'distal': {'stiffness': rng.uniform(0.0, 0.02), 'rest_angle': 0.0}},
            'surfaces': {'distal': {'offset': l1 * rng.uniform(0.0, 0.15),
                                    'angle': rng.uniform(-0.3, 0.3)}},
            'friction': float(rng.choice([0.0, 0.4])),
            'theta1_min': 0.0, 'theta1_max': rng.uniform(0.4, 1.2),
            'theta2_min': rng.uniform(-0.5, 0.0), 'theta2_max': rng.uniform(0.6, 1.5),
        }
        try:
            return PlanarFinger.from_mapping(mapping)
        except FingerConfigError:
            continue


FINGERS = {
    'robotiq_frictionless': lambda: robotiq(0.0),
    'robotiq_friction': lambda: robotiq(),
    'robotiq_pad_start': lambda: dataclasses.replace(
        robotiq(0.0), distal_surface=dataclasses.replace(robotiq(0.0).distal_surface,
                                                         start=0.00702)),
    'offset_crank': lambda: dataclasses.replace(offset_crank(), friction=0.0),
    'set2_coaxial': lambda: PlanarFinger.from_finger(load_finger('set2'), -math.pi, math.pi),
    'soft_gripper_coaxial': lambda: PlanarFinger.from_finger(load_finger('soft_gripper'),
                                                             -1.0, 1.0),
    'random_crank_1': lambda: random_crank(1),
    'random_crank_2': lambda: random_crank(2),
    'random_crank_3': lambda: random_crank(3),
}
STATES = {'robotiq_frictionless': 200, 'robotiq_friction': 120}


def random_states(finger: PlanarFinger, count: int, seed: int):
    """Reachable (theta1, k2, theta2, Ta, radius) over the whole reachable range."""
    rng = np.random.default_rng(seed)
    ta = finger.actuator.torque
    out = []
    while len(out) < count:
        th1 = rng.uniform(finger.theta1_min, finger.theta1_max)
        th2 = rng.uniform(finger.theta2_min, finger.theta2_max)
        if not finger.reachable(th1, th2):
            continue
        radius = float(rng.choice([0.0, 0.05, 0.25])) * finger.l2
        out.append((th1, float(rng.uniform(1e-3, 1.0)) * finger.l2, th2,
                    float(rng.uniform(0.02, 2.0)) * ta, radius))
    return out


@pytest.mark.parametrize('name', list(FINGERS))
def test_compiled_march_is_the_oracles(name):
    finger = FINGERS[name]()
    events = {}
    for th1, k2, th2, ta, radius in random_states(finger, STATES.get(name, 60), seed=7):
        want = planar_march(finger, th1, k2, th2, torque=ta, radius=radius)
        got = planar_march_fast(finger, th1, k2, th2, torque=ta, radius=radius)
        assert got.event == want.event, (th1, k2, th2, ta, radius)
        assert got.theta1_direction == want.theta1_direction
        assert got.final_theta1 == pytest.approx(want.final_theta1, abs=END_TOLERANCE)
        assert got.final_theta2 == pytest.approx(want.final_theta2, abs=END_TOLERANCE)
        assert got.final_k2 == pytest.approx(want.final_k2, abs=END_TOLERANCE * finger.l1)
        assert got.travel == pytest.approx(want.travel, abs=END_TOLERANCE)
        if want.travel > 0.0:
            assert got.theta2_direction == want.theta2_direction
        events[want.event] = events.get(want.event, 0) + 1
    # The sets are not trivial: several kinds of ends on every finger.
    assert len(events) >= 2, events


def test_robotiq_sets_reach_every_end_of_its_transmission():
    """The frictionless 2F-85 set ends on the locus, the stop, the input limit and off it."""
    finger = robotiq(0.0)
    outcomes = {predict_planar(finger, *s[:3], torque=s[3], radius=s[4]).outcome
                for s in random_states(finger, 300, seed=7)}
    assert {Outcome.STABLE_EQUILIBRIUM, Outcome.STABLE_TRANSMISSION_STOP,
            Outcome.STABLE_INPUT_LIMIT, Outcome.DISTAL_CONTACT_LOST} <= outcomes


def test_the_finger_vector_is_kept_on_the_finger():
    from grasp_state_monitor.core.march.layout import vector

    finger = robotiq()
    assert vector(finger) is vector(finger)
    assert vector(dataclasses.replace(finger, friction=0.0)) is not vector(finger)


# -- the input at the end of its travel ------------------------------------------------------


@functools.cache
def _input_limit_ends(friction: float) -> tuple:
    """Slides of the 2F-85 that the reference ends on the input's travel limit (any end).

    The fast march screens 600 random states; the reference march of each is kept.
    """
    finger = robotiq(friction)
    found = []
    for th1, k2, th2, ta, radius in random_states(finger, 600, seed=11):
        if planar_march_fast(finger, th1, k2, th2, torque=ta, radius=radius).event not in (
                EVENT_INPUT_LIMIT, EVENT_LOST):
            continue
        m = planar_march(finger, th1, k2, th2, torque=ta, radius=radius)
        if abs(float(finger.input_margin(m.final_theta1, m.final_theta2))) < 1e-9:
            found.append((m, ta))
        if len(found) >= 40:
            break
    return tuple(found)


def ends_on_the_input_limit(finger: PlanarFinger, count: int):
    """Return the first ``count`` of :func:`_input_limit_ends` for this friction."""
    return _input_limit_ends(finger.friction)[:count]


def balance(finger: PlanarFinger, m, ta):
    """Solve the locked finger's balance t grad theta_a + T = f2 (J21, J22) (mu = 0)."""
    th1, k2, th2 = m.final_theta1, m.final_k2, m.final_theta2
    ga = np.array([float(v) for v in finger.gradient(th1, th2)])
    springs = np.array([float(finger.proximal_spring.torque(th1)),
                        float(finger.distal_spring.torque(th2))])
    _, j21, j22 = (float(v) for v in finger.jacobian(0.0, k2, th2))
    t, f2 = np.linalg.solve(np.array([[ga[0], -j21], [ga[1], -j22]]), -springs)
    return t, f2, ga, springs, np.array([j21, j22])


def test_locked_input_rests_where_the_balance_pushes_and_lets_go_where_it_pulls():
    finger = robotiq(0.0)
    found = ends_on_the_input_limit(finger, 40)
    kinds = {EVENT_INPUT_LIMIT: 0, EVENT_LOST: 0}
    for m, ta in found:
        t, f2, ga, springs, jac = balance(finger, m, ta)
        # The balance holds: the input torque t and f2 give the joint torques.
        assert t * ga + springs == pytest.approx(f2 * jac, abs=1e-12)
        theta_a = float(finger.theta_a(m.final_theta1, m.final_theta2))
        upper = abs(theta_a - finger.transmission.input_max) < 1e-9
        reaction = t - ta
        # The stop pushes back only: lambda <= 0 at the upper end of the travel.
        assert (reaction <= 0.0) if upper else (reaction >= 0.0)
        assert m.event == (EVENT_INPUT_LIMIT if f2 >= 0.0 else EVENT_LOST)
        kinds[m.event] += 1
        if f2 < 0.0:
            # The springs' power along the locked motion that leaves the object is > 0.
            u = np.array([-ga[1], ga[0]])
            u = u if float(jac @ u) < 0.0 else -u
            assert float(springs @ u) > 0.0
    assert kinds[EVENT_INPUT_LIMIT] >= 5 and kinds[EVENT_LOST] >= 5, kinds


def test_a_state_on_the_limit_slides_off_it_or_is_resolved_there():
    finger = robotiq(0.0)
    left = resolved = 0
    for m, ta in ends_on_the_input_limit(finger, 30):
        state = (m.final_theta1, m.final_k2, m.final_theta2)
        # The end state itself: it pushes into the limit, so it stays (travel 0) and is
        # resolved as the slide was.
        again = planar_march(finger, *state, torque=ta)
        fast = planar_march_fast(finger, *state, torque=ta)
        assert (again.event, again.travel) == (m.event, 0.0)
        assert (fast.event, fast.travel) == (m.event, 0.0)
        resolved += 1
        # With a far smaller torque the springs move the finger the other way, off it.
        weak = planar_march(finger, *state, torque=ta * 1e-3)
        if weak.theta1_direction == -m.theta1_direction and weak.travel > 0.0:
            assert planar_march_fast(finger, *state, torque=ta * 1e-3).event == weak.event
            left += 1
    assert resolved >= 10 and left >= 1


def test_input_limit_end_with_friction_rests_more_often():
    """Friction can only add rests: a tangential force widens the balance."""
    frictionless = robotiq(0.0)
    friction = robotiq(0.6)
    more = 0
    for m, ta in ends_on_the_input_limit(frictionless, 40):
        state = (m.final_theta1, m.final_k2, m.final_theta2)
        a = input_limit_end(frictionless, ta, *state)
        b = input_limit_end(friction, ta, *state)
        assert not (a == EVENT_INPUT_LIMIT and b == EVENT_LOST)
        more += a != b
    assert more >= 1
