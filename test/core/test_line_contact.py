"""Line contact (paper sect. 4.3.1): one constructed segment for each of the cases (a)-(f)."""

import functools
import math

from core_fixtures import load_finger, locus, start_theta2_direction
from grasp_state_monitor.core.march.line_contact import (
    HELD,
    line_decision,
    LineRule,
    VERTEX1,
    VERTEX2,
)
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
import pytest

POINT = ContactShape.point()
COARSE = 48       # search grid (cells along k2 / l2 and theta2)
FINE = 240        # grid of the line planes checked against predict()

#: Fingers searched, in order: the Table 1 linkages with their limits, then wider ranges so
#: that opening ejection and hyperflexion can happen.
CONFIGS = {
    'set1': ('set1', None),
    'set2': ('set2', None),
    'set1 [-pi/2, pi/2]': ('set1', (-math.pi / 2, math.pi / 2)),
    'set2 [-pi/2, pi/2]': ('set2', (-math.pi / 2, math.pi / 2)),
    'set1 [-pi/2, 3pi/4]': ('set1', (-math.pi / 2, 3 * math.pi / 4)),
    'set2 [-pi/2, 3pi/4]': ('set2', (-math.pi / 2, 3 * math.pi / 4)),
    'set1 [0, pi]': ('set1', (0.0, math.pi)),
    'set2 [0, pi]': ('set2', (0.0, math.pi)),
}


@functools.cache
def _finger(config):
    name, limits = CONFIGS[config]
    finger = load_finger(name)
    return finger.with_joint_limits(*limits) if limits else finger


@functools.cache
def _coarse(config):
    """Point-contact predictions at the centres of a COARSE x COARSE grid, and at the tip."""
    finger = _finger(config)
    u = (np.arange(COARSE) + 0.5) / COARSE
    th = finger.theta2_min + (np.arange(COARSE) + 0.5) * (
        finger.theta2_max - finger.theta2_min) / COARSE
    outcome = np.empty((COARSE, COARSE), dtype=object)
    direction = np.zeros((COARSE, COARSE), dtype=int)
    for j, t in enumerate(th):
        for i, x in enumerate(u):
            outcome[j, i] = predict(finger, POINT, x * finger.l2, t).outcome
            direction[j, i] = start_theta2_direction(finger, x * finger.l2, t)
    tip = np.array([predict(finger, POINT, finger.l2, t).outcome for t in th], dtype=object)
    return u, th, outcome, direction, tip


def _premise(case, o1, o2, on, same, below):
    """Tell whether the premises of a case hold, as the paper states them.

    ``o1`` and ``o2`` are the point-contact outcomes of vertex 1 and vertex 2 (for a vertex
    beyond the tip: of the fingertip, the last point of the phalanx touching the line);
    ``same`` says whether both vertices start moving theta2 the same way, which the
    implemented rules also need; ``below`` whether the whole segment lies below the
    equilibrium curve.
    """
    s1, s2 = o1.is_stable, o2.is_stable
    if case == 'd':
        return not on and s1 and not s2
    if not on:
        return False
    return {
        'a': s1 and s2 and same,
        'a_opposite': s1 and s2 and not same,
        'b': not s1 and not s2 and o2 is Outcome.EJECTION_OPENING,
        'c': s1 and not s2 and not same,
        'e': not s1 and s2 and same,
        'f': s1 and o2 is Outcome.EJECTION_CLOSING and below,
    }[case]


def _premise_at(case, finger, k2, length, th):
    """Evaluate the premises at one state with point-contact predict() calls."""
    on = k2 + length <= finger.l2
    k2b = k2 + length if on else finger.l2
    o1 = predict(finger, POINT, k2, th).outcome
    o2 = predict(finger, POINT, k2b, th).outcome
    same = start_theta2_direction(finger, k2, th) * start_theta2_direction(finger, k2b, th) > 0
    below = k2b < float(locus(finger, th))
    return _premise(case, o1, o2, on, same, below)


def _search(case, config):
    """Find (k2, L, theta2) whose premises hold there and a quarter coarse cell around it."""
    finger = _finger(config)
    u, th, outcome, direction, tip = _coarse(config)
    e = locus(finger, th)
    candidates = []
    for s in range(1, COARSE + 8):
        for j in range(1, COARSE - 1):
            for i in range(1, COARSE - 1):
                on = i + s < COARSE
                o2 = outcome[j, i + s] if on else tip[j]
                same = on and direction[j, i] * direction[j, i + s] > 0
                below = on and u[i + s] * finger.l2 < e[j]
                if _premise(case, outcome[j, i], o2, on, same, below):
                    candidates.append((s, j, i))
    hits = set(candidates)
    # Try first the candidates whose coarse neighbours satisfy the premises too.
    candidates.sort(key=lambda c: -sum((c[0], c[1] + a, c[2] + b) in hits
                                       for a in (-1, 0, 1) for b in (-1, 0, 1)))
    dk = 0.25 * finger.l2 / COARSE
    dth = 0.25 * (finger.theta2_max - finger.theta2_min) / COARSE
    for s, j, i in candidates[:60]:
        k2, length, t = u[i] * finger.l2, s * finger.l2 / COARSE, th[j]
        if all(_premise_at(case, finger, k2 + a * dk, length, t + b * dth)
               for a in (-1, 0, 1) for b in (-1, 0, 1)):
            return k2, length, t, len(candidates)
    return None


@functools.cache
def _construct(case):
    for config in CONFIGS:
        found = _search(case, config)
        if found:
            return config, found
    return None, None


def _line_plane_agrees(finger, length, k2, th, verdict):
    plane = GraspPlane.compute(finger, ContactShape.line(length), k2_steps=FINE,
                               theta2_steps=FINE)
    assert plane.lookup(k2, th) is verdict
    # The cell's own centre, within half a cell of the state, is predicted alike.
    j = int(k2 / finger.l2 * FINE)
    i = int((th - finger.theta2_min) / (finger.theta2_max - finger.theta2_min) * FINE)
    centre = predict(finger, ContactShape.line(length), plane.k2_over_l2[j] * finger.l2,
                     plane.theta2[i])
    assert centre.outcome is verdict


def _constructed(case):
    config, found = _construct(case)
    assert found, f'no segment of case ({case}) found with {list(CONFIGS)}'
    k2, length, th, _ = found
    finger = _finger(config)
    assert _premise_at(case, finger, k2, length, th)
    return finger, k2, length, th


def test_case_a_both_vertices_stable():
    """(a) Both vertices stable, moving alike: stable, contact stays on vertex 2."""
    finger, k2, length, th = _constructed('a')
    v2 = predict(finger, POINT, k2 + length, th)
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome.is_stable and line.outcome is v2.outcome
    assert line.rule is LineRule.SAME_DIRECTION
    assert line.final_k2 == v2.final_k2 and line.final_theta2 == v2.final_theta2
    assert line.travel == v2.travel
    assert line.final_k2 != k2
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_both_stable_vertices_moving_apart_hold_the_line():
    """Two stable vertices that would move theta2 oppositely hold the whole line (Fig. 17)."""
    finger, k2, length, th = _constructed('a_opposite')
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome is Outcome.STABLE_EQUILIBRIUM and line.rule is LineRule.OPPOSITE
    assert (line.final_k2, line.final_theta2, line.travel) == (k2, th, 0.0)
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_case_b_both_vertices_unstable():
    """(b) Both vertices unstable: the object is lost, here by opening ejection."""
    finger, k2, length, th = _constructed('b')
    assert finger.theta2_min < 0
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome is Outcome.EJECTION_OPENING and not line.outcome.is_stable
    assert line.rule is LineRule.BOTH_UNSTABLE
    assert line.final_k2 == pytest.approx(finger.l2)
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_case_c_stable_then_unstable_vertex_holds_the_line():
    """(c) Vertex 1 stable, vertex 2 unstable, moving apart: the whole line is held."""
    finger, k2, length, th = _constructed('c')
    e = float(locus(finger, th))
    assert (k2 - e) * (k2 + length - e) < 0          # the segment crosses the curve
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome is Outcome.STABLE_EQUILIBRIUM and line.rule is LineRule.OPPOSITE
    assert (line.final_k2, line.final_theta2, line.travel) == (k2, th, 0.0)
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_case_d_second_vertex_beyond_the_tip():
    """(d) Vertex 1 stable, vertex 2 off the phalanx (k2 + L > l2): the line is held."""
    finger, k2, length, th = _constructed('d')
    assert k2 + length > finger.l2
    with pytest.raises(ValueError, match='outside the distal phalanx'):
        predict(finger, POINT, k2 + length, th)
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome is Outcome.STABLE_EQUILIBRIUM and line.rule is LineRule.BEYOND_TIP
    assert (line.final_k2, line.final_theta2, line.travel) == (k2, th, 0.0)
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_case_e_unstable_then_stable_vertex():
    """(e) Vertex 1 unstable, vertex 2 stable, moving alike: stable on vertex 2."""
    finger, k2, length, th = _constructed('e')
    v2 = predict(finger, POINT, k2 + length, th)
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome.is_stable and line.outcome is v2.outcome
    assert line.rule is LineRule.SAME_DIRECTION
    assert (line.final_k2, line.final_theta2) == (v2.final_k2, v2.final_theta2)
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_case_f_second_vertex_in_closing_ejection_zone():
    """(f) Vertex 1 stable, vertex 2 in a closing-ejection zone: closing ejection."""
    finger, k2, length, th = _constructed('f')
    assert predict(finger, POINT, k2, th).outcome.is_stable
    line = predict(finger, ContactShape.line(length), k2, th)
    assert line.outcome is Outcome.EJECTION_CLOSING and line.rule is LineRule.SAME_DIRECTION
    assert line.final_k2 == pytest.approx(finger.l2) and line.final_theta2 > th
    _line_plane_agrees(finger, length, k2, th, line.outcome)


def test_line_decision_table():
    """The rule table of line_contact.py, every branch, broadcast over arrays."""
    s1 = np.array([1, 1, 1, 0, 0, 1, 0, 1], dtype=bool)
    d1 = np.array([1, 1, 1, 1, 1, 1, -1, -1])
    on = np.array([1, 1, 1, 1, 1, 0, 0, 1], dtype=bool)
    s2 = np.array([1, 1, 0, 0, 1, 0, 1, 0], dtype=bool)
    d2 = np.array([1, -1, -1, 1, 1, 1, 1, -1])
    decider, rule = line_decision(s1, d1, on, s2, d2)
    rules = [list(LineRule)[r] for r in rule]
    assert decider.tolist() == [VERTEX2, HELD, HELD, VERTEX2, VERTEX2, HELD, VERTEX1, VERTEX2]
    assert rules == [LineRule.SAME_DIRECTION, LineRule.OPPOSITE, LineRule.OPPOSITE,
                     LineRule.BOTH_UNSTABLE, LineRule.SAME_DIRECTION, LineRule.BEYOND_TIP,
                     LineRule.BEYOND_TIP, LineRule.SAME_DIRECTION]
