"""The live planar predictor answers like predict_planar, reusing a slide's march."""

import dataclasses
import math

from core_fixtures import robotiq
from grasp_state_monitor.core.planar import PlanarFinger
from grasp_state_monitor.core.planar_prediction import PlanarLivePredictor, predict_planar
import numpy as np
import pytest

#: A reused end agrees with a fresh march from the same state to these (rad; m relative to
#: l2): both locate the same event crossing of one trajectory, on different sample grids, to
#: the march's accuracy. Measured on these slides: 3e-11 at most.
END_TOLERANCE = 1e-9


def slides(finger: PlanarFinger, radius: float = 0.0) -> list[list[tuple[float, ...]]]:
    """Return states sampled along the march paths of a grid of 2F-85 starts that slide.

    Each list is one slide: its start, then states at growing fractions of its travel
    (theta1 = phi - beta, (k2, theta2) on the trajectory dc; rad, m).
    """
    out = []
    for th1 in np.linspace(finger.theta1_min + 0.05, finger.theta1_max - 0.05, 5):
        for u in (0.3, 0.6, 0.9):
            for th2 in np.linspace(0.1, finger.theta2_max - 0.05, 4):
                start = (float(th1), float(u * finger.l2), float(th2))
                p = predict_planar(finger, *start, radius=radius)
                if p.travel < 1e-3:
                    continue
                dc, beta0 = (float(v) for v in finger.trajectory(start[1], start[2], radius))
                phi = start[0] + beta0
                beta_end = phi - (start[0] + p.theta1_direction * p.travel)
                states = [start]
                for s in (0.1, 0.3, 0.5, 0.7, 0.9, 0.99):
                    beta = beta0 + s * (beta_end - beta0)
                    k2, th2b = finger.trajectory_state(dc, beta, radius)
                    states.append((phi - beta, float(k2), float(th2b)))
                out.append(states)
    return out


def assert_same(live, fresh, finger: PlanarFinger) -> None:
    assert live.outcome is fresh.outcome
    assert live.theta1_direction == fresh.theta1_direction
    assert live.final_theta2 == pytest.approx(fresh.final_theta2, abs=END_TOLERANCE)
    assert live.final_k2 == pytest.approx(fresh.final_k2, abs=END_TOLERANCE * finger.l2)
    assert live.travel == pytest.approx(fresh.travel, abs=END_TOLERANCE)


@pytest.mark.parametrize(('friction', 'radius'), [(0.0, 0.0), (None, 0.0), (0.0, 0.01)])
def test_along_slides(friction, radius):
    finger = robotiq(friction)
    all_slides = slides(finger, radius)
    assert len(all_slides) >= 5
    live = PlanarLivePredictor(finger, radius)
    for states in all_slides:
        before = live.reused
        for state in states:
            assert_same(live.predict(*state), predict_planar(finger, *state, radius=radius),
                        finger)
        assert live.reused > before   # the later states of a slide reuse its march
    assert live.marched >= len(all_slides)


def test_torque_change_and_other_trajectory_march_afresh():
    finger = robotiq(0.0)
    states = slides(finger)[0]
    live = PlanarLivePredictor(finger)
    ta = finger.actuator.torque
    live.predict(*states[0], torque=ta)
    live.predict(*states[1], torque=ta)
    assert (live.marched, live.reused) == (1, 1)
    other = 0.8 * ta
    assert_same(live.predict(*states[2], torque=other),
                predict_planar(finger, *states[2], torque=other), finger)
    assert live.marched == 2
    # Another trajectory: phi moved by 1e-6 rad (theta1 alone), then dc (k2 alone).
    th1, k2, th2 = states[3]
    for jump in ((th1 + 1e-6, k2, th2), (th1, k2 * (1 + 1e-6), th2)):
        marched = live.marched
        assert_same(live.predict(*jump, torque=other),
                    predict_planar(finger, *jump, torque=other), finger)
        assert live.marched == marched + 1
    # Behind the kept start (back along the slide) marches too.
    marched = live.marched
    assert_same(live.predict(*states[1], torque=other),
                predict_planar(finger, *states[1], torque=other), finger)
    assert live.marched == marched + 1


def test_rest_and_reset():
    finger = robotiq(0.0)
    states = slides(finger)[0]
    live = PlanarLivePredictor(finger)
    end = live.predict(*states[0])
    rest = (states[0][0] + end.theta1_direction * end.travel, end.final_k2, end.final_theta2)
    assert live.predict(*rest) == predict_planar(finger, *rest)
    live.reset()
    live.predict(*states[1])
    assert live.reused == 0
    with pytest.raises(ValueError, match='outside the distal phalanx'):
        live.predict(0.1, -0.001, 0.1)
    with pytest.raises(ValueError, match='finite'):
        live.predict(math.nan, 0.01, 0.1)


def test_same_as_predict_planar_with_friction_limits():
    """States of a dense grid, each after its neighbour: every answer is predict_planar's."""
    finger = dataclasses.replace(robotiq(), friction=0.2)
    live = PlanarLivePredictor(finger)
    for th1 in np.linspace(finger.theta1_min, finger.theta1_max, 6):
        for k2 in np.linspace(0.2 * finger.l2, finger.l2, 5):
            for th2 in np.linspace(finger.theta2_min, finger.theta2_max, 6):
                state = (float(th1), float(k2), float(th2))
                assert_same(live.predict(*state), predict_planar(finger, *state), finger)
