"""The plane's table computed a range a call: the answers of one call, to the bit.

The ahead-of-time kernel holds Python's lock while a compiled call runs, so
:func:`~grasp_state_monitor.core.plane.classify.table_events` fills the table of
trajectories a few rows a call and classifies the states a few thousand a call. These tests
hold the chunked answers (event and theta2 direction of each state, the rule of each line)
to those of one call over the whole range of each step, on planes of Table 1's fingers for
a point, a circle and a line contact whose sizes the chunks do not divide, and check that a
plane of 1000 x 1000 cells is computed in many calls, none over more than its chunk. No
test times anything: ``bench/bench_gil.py`` measures the lock's gaps.
"""

import threading
import time

from core_fixtures import load_finger
from grasp_state_monitor.core.march import kernel
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.march.prediction import event_codes
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.planar import as_planar
from grasp_state_monitor.core.plane import classify
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
import pytest

#: A grid whose states (401 x 404) and table (802 trajectories of 401 samples) no chunk
#: divides.
K2_STEPS, THETA2_STEPS = 401, 404
#: Chunk sizes beyond any plane's: one call a step.
WHOLE = 1 << 40


def _grid(name: str, k2_steps: int, theta2_steps: int):
    """Return (finger, flat k2 (m), flat theta2 (rad)) of a plane's cell centres."""
    finger = load_finger(name)
    u = (np.arange(k2_steps) + 0.5) / k2_steps
    th = finger.theta2_min + (np.arange(theta2_steps) + 0.5) * (
        (finger.theta2_max - finger.theta2_min) / theta2_steps)
    k2 = np.ascontiguousarray(np.broadcast_to(u[None, :] * finger.l2,
                                              (theta2_steps, k2_steps)).ravel())
    theta2 = np.ascontiguousarray(np.broadcast_to(th[:, None],
                                                  (theta2_steps, k2_steps)).ravel())
    return finger, k2, theta2


def _events(finger, shape, k2, theta2, side, rows=None, states=None):
    """Return the kernel's answers of the states as classify computes them."""
    model = as_planar(finger)
    c, ta = vector(model), model.actuator.torque
    trajectories, samples = 2 * side, side
    if shape.kind == 'line':
        return classify.line_table_events(c, k2, theta2, ta, shape.length, trajectories,
                                          samples, rows, states)
    rad = model.distal_surface.offset + (shape.radius if shape.kind == 'circle' else 0.0)
    return classify.table_events(c, k2, theta2, ta, rad, trajectories, samples, rows, states)


SHAPES = {'point': ContactShape.point(), 'circle': ContactShape.circle(0.01),
          'line': ContactShape.line(0.02)}


@pytest.mark.parametrize('name', ['set1', 'set2'])
@pytest.mark.parametrize('kind', ['point', 'circle', 'line'])
def test_the_chunked_table_gives_the_answers_of_one_call_to_the_bit(name, kind):
    shape = SHAPES[kind]
    finger, k2, theta2 = _grid(name, K2_STEPS, THETA2_STEPS)
    side = max(K2_STEPS, THETA2_STEPS)
    whole = _events(finger, shape, k2, theta2, side, WHOLE, WHOLE)
    chunked = _events(finger, shape, k2, theta2, side)        # the package's chunks
    odd = _events(finger, shape, k2, theta2, side, rows=7, states=999)
    assert len(whole) == (3 if kind == 'line' else 2)
    for exact, got, small in zip(whole, chunked, odd, strict=True):
        assert got.shape == (K2_STEPS * THETA2_STEPS,)
        assert np.array_equal(got, exact)
        assert np.array_equal(small, exact)
    # answers of several kinds, not one repeated: ends on several events, both directions
    event, direction = whole[0], whole[1]
    assert len(np.unique(event)) >= 2
    assert {-1, 1} <= set(np.unique(direction).tolist())
    # classify() is these answers
    codes = classify.classify(finger, shape, k2.reshape(THETA2_STEPS, K2_STEPS),
                              theta2.reshape(THETA2_STEPS, K2_STEPS),
                              resolution=side)
    assert np.array_equal(codes.ravel(),
                          event_codes(event, direction, as_planar(finger).distal_surface.start))


def test_one_call_a_step_is_what_one_whole_range_call_of_each_kernel_step_gives():
    """The ranges only split loops: the kernel's steps over [0, n) by hand give the same."""
    finger, k2, theta2 = _grid('set2', 37, 41)
    model = as_planar(finger)
    c, ta, n = vector(model), model.actuator.torque, k2.size
    dcs, betas = np.empty(n), np.empty(n)
    kernel.family_coordinates(c, k2, theta2, 0.0, 0, n, dcs, betas)
    lo, hi = float(dcs.min()), float(dcs.max())
    code = np.empty((200, 400, 2), dtype=np.int8)
    nxt, prv = (np.empty((200, 400), dtype=np.int32) for _ in range(2))
    ends = np.empty((200, 2), dtype=np.int8)
    kernel.fill_table(c, lo, hi - lo, 0.0, ta, 0, 200, code, nxt, prv, ends)
    event, direction = np.empty(n, np.int64), np.empty(n, np.int64)
    kernel.table_states(c, k2, theta2, dcs, betas, ta, 0.0, lo, hi - lo, code, nxt, prv, ends,
                        0, n, event, direction)
    got = classify.table_events(c, k2, theta2, ta, 0.0, 200, 400, rows=3, states=100)
    assert np.array_equal(got[0], event) and np.array_equal(got[1], direction)


class _Calls:
    """Record the ranges of the compiled steps' calls (then call them)."""

    def __init__(self, monkeypatch):
        self.ranges = {}
        for name, at in (('family_coordinates', 4), ('fill_table', 5), ('table_states', 13),
                         ('line_states', 7)):
            monkeypatch.setattr(kernel, name, self._recorder(name, getattr(kernel, name), at))

    def _recorder(self, name, func, at):
        def call(*args):
            self.ranges.setdefault(name, []).append((args[at], args[at + 1]))
            return func(*args)
        return call

    def check(self, name, total, most):
        """Assert the calls of ``name`` cover [0, total) in order, at most ``most`` each."""
        ranges = self.ranges.pop(name)
        assert [r[0] for r in ranges] == [0] + [r[1] for r in ranges[:-1]]
        assert ranges[-1][1] == total
        assert all(0 < b - a <= most for a, b in ranges)
        return len(ranges)


def test_a_1000_cell_plane_is_computed_in_many_calls_none_beyond_its_chunk(monkeypatch):
    classify.warm_up()      # the kernel's names hold the compiled functions
    calls = _Calls(monkeypatch)
    side = 1000
    plane = GraspPlane.compute(load_finger('set2'), ContactShape.point(), side, side)
    rows = classify.CALL_SAMPLES // side
    assert 1 <= rows < 2 * side
    assert calls.check('fill_table', 2 * side, rows) == -(-2 * side // rows) > 1
    states = side * side
    assert calls.check('family_coordinates', states, classify.CALL_STATES) > 1
    assert calls.check('table_states', states, classify.CALL_STATES) == (
        -(-states // classify.CALL_STATES))
    assert not calls.ranges
    assert len(np.unique(plane.outcome)) >= 2


def test_a_line_plane_decides_its_lines_a_chunk_a_call(monkeypatch):
    classify.warm_up()
    calls = _Calls(monkeypatch)
    side = 150
    GraspPlane.compute(load_finger('set1'), ContactShape.line(0.02), side, side)
    lines = side * side
    assert calls.check('line_states', lines, classify.CALL_LINES) == -(
        -lines // classify.CALL_LINES) > 1
    # both vertices of each line on one table (300 trajectories of 400 samples)
    assert calls.check('family_coordinates', 2 * lines, classify.CALL_STATES) > 1
    assert calls.check('table_states', 2 * lines, classify.CALL_STATES) > 1
    assert calls.check('fill_table', 2 * side, classify.CALL_SAMPLES // 400) > 1
    assert not calls.ranges


def _robotiq_states():
    """Return (the 2F-85's planar finger, theta1, flat reachable k2 (m), theta2 (rad))."""
    from grasp_state_monitor.supervision.parameters import config_from_files

    planar = config_from_files(['config/robotiq_2f85.yaml']).monitor.fingers[0].planar
    theta1 = 0.3
    k2, theta2 = np.meshgrid(np.linspace(0.008, planar.l2, 61),
                             np.linspace(planar.theta2_min, planar.theta2_max, 67))
    keep = planar.reachable(np.full(theta2.shape, theta1), theta2) & (
        k2 >= planar.distal_surface.start)
    return planar, theta1, np.ascontiguousarray(k2[keep]), np.ascontiguousarray(theta2[keep])


@pytest.mark.parametrize('kind', ['point', 'circle'])
def test_marched_states_a_chunk_a_call_give_the_answers_of_one_call(kind):
    """A finger whose answers depend on theta1 (the 2F-85's crank): each state marched."""
    planar, theta1, k2, theta2 = _robotiq_states()
    shape, ta = SHAPES[kind], planar.actuator.torque
    whole = classify.marched_outcomes(planar, shape, k2, theta2, ta, theta1, states=WHOLE)
    assert whole.size > 1000 and len(np.unique(whole)) >= 2
    for states in (None, 97):
        got = classify.marched_outcomes(planar, shape, k2, theta2, ta, theta1, states)
        assert np.array_equal(got, whole)
    assert np.array_equal(classify.classify(planar, shape, k2, theta2, ta, theta1), whole)


def test_a_planar_slice_is_marched_in_calls_of_at_most_its_chunk(monkeypatch):
    planar, theta1, k2, theta2 = _robotiq_states()
    sizes = []
    original = classify.predict_many

    def recorded(finger, shape, k1, k2s, *rest):
        sizes.append(np.asarray(k2s).size)
        return original(finger, shape, k1, k2s, *rest)

    monkeypatch.setattr(classify, 'predict_many', recorded)
    classify.classify(planar, ContactShape.point(), k2, theta2, None, theta1)
    assert sum(sizes) == k2.size and len(sizes) == -(-k2.size // classify.CALL_MARCHES) > 1
    assert max(sizes) <= classify.CALL_MARCHES


def _in_worker(work):
    """Return what ``work()`` returns, run in a thread of its own (as the node's worker)."""
    out = []
    thread = threading.Thread(target=lambda: out.append(work()))
    thread.start()
    thread.join()
    return out[0]


def test_a_worker_thread_marches_the_states_of_the_main_thread_to_the_bit():
    """Off the main thread the calls hand Python's lock over; the answers do not change."""
    planar, theta1, k2, theta2 = _robotiq_states()
    shape, ta = SHAPES['point'], planar.actuator.torque
    main = classify.marched_outcomes(planar, shape, k2, theta2, ta, theta1, 53)
    assert np.array_equal(_in_worker(lambda: classify.marched_outcomes(
        planar, shape, k2, theta2, ta, theta1, 53)), main)


def test_a_worker_hands_the_lock_over_once_a_period_of_work_has_passed():
    """The hand-over sleeps only once :data:`YIELD_PERIOD_S` of work has passed."""
    now = time.perf_counter()
    assert classify._hand_over(now) == now
    past = now - 2.0 * classify.YIELD_PERIOD_S
    handed = classify._hand_over(past)
    assert handed >= now + classify.YIELD_SLEEP_S


def test_ranges_hand_over_only_off_the_main_thread(monkeypatch):
    """The main thread (offline tools) never sleeps; a worker does, between ranges only."""
    slept = []
    monkeypatch.setattr(classify, 'YIELD_PERIOD_S', 0.0)
    monkeypatch.setattr(classify.time, 'sleep', slept.append)
    assert list(classify._ranges(7, 3)) == [(0, 3), (3, 6), (6, 7)] and slept == []
    assert _in_worker(lambda: list(classify._ranges(7, 3))) == [(0, 3), (3, 6), (6, 7)]
    assert slept == [classify.YIELD_SLEEP_S] * 2
