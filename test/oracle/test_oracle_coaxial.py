"""The compiled march of a coaxial finger is the paper's; the 2F-85's stop and input limit.

The paper's oracle march (:mod:`oracle.paper_march`, 2048 samples here) and the compiled
march of the same finger as a planar finger with theta1 limits end alike, theta1 moving with
the sign of f1; the compiled march of the 2F-85 ends on its stop, its input's travel or its
locus as the statics say.
"""

import dataclasses
import math

from core_fixtures import load_finger, modified, robotiq
from grasp_state_monitor.core.march.kernel import (
    EVENT_EQUILIBRIUM,
    EVENT_EXIT,
    EVENT_INPUT_LIMIT,
    EVENT_LIMIT,
    EVENT_STOP,
)
from grasp_state_monitor.core.march.prediction import march_state as compiled_march
from grasp_state_monitor.core.model.planar import PlanarFinger
from grasp_state_monitor.core.model.trajectory import ContactFamily
import numpy as np
from oracle.paper_march import march_state
import pytest

#: The two marches locate an event to these (rad, and relative to l1); the paper's march
#: runs with 2048 samples here (at its default 256 it can be 1e-4 off near theta2 = 0, where
#: the friction band |sin theta2| has a kink).
END_TOLERANCE = 1e-6


def planar_march(finger, theta1, k2, theta2, torque=None, radius=0.0, samples=None):
    """March with the compiled march, in the planar oracle's argument order."""
    return compiled_march(finger, k2, theta2, torque, theta1, radius)


PAPER = {
    'set1': lambda: load_finger('set1'),
    'set2': lambda: load_finger('set2'),
    'set1_spring_friction': lambda: modified(
        load_finger('set1'), spring={'stiffness': 0.3, 'rest_angle': -0.2}, friction=0.5),
}


@pytest.mark.parametrize('radius', [0.0, 0.1])
@pytest.mark.parametrize('name', list(PAPER))
def test_coaxial_march_is_the_papers(name, radius):
    finger = PAPER[name]()
    planar = PlanarFinger.from_finger(finger, -math.pi, math.pi)
    family = ContactFamily(finger.l1, radius * finger.l1)
    events = set()
    for k2 in np.linspace(0.05, 0.95, 6) * finger.l2:
        for th2 in np.linspace(finger.theta2_min + 0.01, finger.theta2_max - 0.01, 6):
            want = march_state(finger, family, k2, th2, samples=2048)
            got = planar_march(planar, 0.3, k2, th2, radius=radius * finger.l1)
            assert got.event == want.event, (k2, th2)
            assert got.final_k2 == pytest.approx(want.final_k2, abs=END_TOLERANCE * finger.l1)
            assert got.final_theta2 == pytest.approx(want.final_theta2, abs=END_TOLERANCE)
            assert got.travel == pytest.approx(want.travel, abs=END_TOLERANCE)
            # theta1 = phi - beta
            assert got.final_theta1 == pytest.approx(
                0.3 - want.beta_direction * want.travel, abs=END_TOLERANCE)
            assert got.theta1_direction == -want.beta_direction
            if want.event == EVENT_EXIT:
                assert got.theta2_direction == want.theta2_direction
            events.add(want.event)
    assert len(events) >= 2


def test_robotiq_slides_end_on_the_stop_the_input_travel_or_the_locus():
    finger = robotiq()
    rng = np.random.default_rng(2)
    seen = {}
    for _ in range(400):
        th1, th2 = rng.uniform(-0.25, 0.75), rng.uniform(-0.8, 0.8)
        if not finger.reachable(th1, th2):
            continue
        k2 = rng.uniform(0.008, 0.044)
        end = planar_march(finger, th1, k2, th2, torque=0.5, samples=256)
        seen.setdefault(end.event, end)
        if end.travel > 0.0:
            # The finger moved with theta1 of the sign of f1 at the start.
            f1, _ = finger.contact_forces(0.01, k2, th1, th2, torque=0.5)
            assert end.theta1_direction == int(np.sign(f1))
            assert np.sign(end.final_theta1 - th1) == end.theta1_direction
        if end.event == EVENT_STOP:
            assert float(finger.stop_margin(end.final_theta1, end.final_theta2)) == (
                pytest.approx(0.0, abs=1e-9))
        if end.event == EVENT_INPUT_LIMIT:
            assert float(finger.input_margin(end.final_theta1, end.final_theta2)) == (
                pytest.approx(0.0, abs=1e-9))
        if end.event == EVENT_EQUILIBRIUM and end.travel > 0.0:
            f1, _ = finger.contact_forces(0.01, end.final_k2, end.final_theta1,
                                          end.final_theta2, torque=0.5)
            assert abs(float(f1)) < 1e-6
        if end.event == EVENT_EXIT:
            assert end.final_k2 == pytest.approx(finger.l2, abs=1e-9)
    assert EVENT_STOP in seen
    assert {EVENT_EQUILIBRIUM, EVENT_EXIT, EVENT_INPUT_LIMIT, EVENT_LIMIT} & set(seen)


def on_the_stop(finger: PlanarFinger, theta1: float) -> float:
    """Return theta2 (rad) where the coupler rests on its stop at theta1, by bisection."""
    tr = finger.transmission
    lo, hi = -0.8, 0.0     # beyond the stop at lo, off it at hi (2F-85, theta1 in 0..0.8)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if tr.coupler_angle(theta1, mid) > tr.stop_max else (lo, mid)
    return hi


def test_robotiq_on_the_stop_closing_rests_and_opening_leaves():
    """In parallel pinch a closing state (f1 > 0) presses on the stop; an opening one slides."""
    finger = dataclasses.replace(robotiq(), friction=0.0)
    rested = left = 0
    for th1 in (0.2, 0.4, 0.6):
        th2 = on_the_stop(finger, th1)
        assert float(finger.stop_margin(th1, th2)) == pytest.approx(0.0, abs=1e-12)
        for k2 in np.linspace(0.008, 0.044, 7):
            for ta in (0.05, 0.5, 2.0):
                f1, _ = finger.contact_forces(0.01, k2, th1, th2, torque=ta)
                end = planar_march(finger, th1, k2, th2, torque=ta)
                if f1 > 0.0:
                    assert (end.event, end.travel, end.theta1_direction) == (EVENT_STOP, 0.0, 0)
                    rested += 1
                else:
                    assert end.travel > 0.0 and end.theta1_direction == -1
                    assert float(finger.stop_margin(end.final_theta1, end.final_theta2)) > 0.0
                    left += 1
    assert rested >= 10 and left >= 10
