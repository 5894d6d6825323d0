"""The outcome of every cell of a plane: many distal-only states classified at once.

:func:`classify` names the end of the slide of each state (k2, theta2) at one theta1, of a
contact of any shape, by the compiled march's margins
(:mod:`~grasp_state_monitor.core.march.kernel`):

* a finger whose answers do not depend on theta1 (the paper's; :attr:`PlanarFinger.
  theta1_free`) has one trajectory per value of dc, whatever theta1: the events are computed
  once on a table of trajectories x samples and each state reads its end from the table
  (:func:`table_events`, O(trajectories x samples + states)); a state whose table stop is
  within a few samples is walked those samples on its own trajectory. Near a frontier a
  cell may differ from the exact march of its centre by about one table step (0.02-0.04 %
  of the cells of a 400 x 400 plane of Table 1's fingers);
* any other finger's states each lie on a trajectory of their own (dc and phi = theta1 +
  beta): each is marched (:func:`marched_outcomes`, exact), :data:`CALL_MARCHES` states a
  compiled call.

The ahead-of-time extension holds Python's lock while a compiled call runs, so the table is
filled a few trajectories a call and the states are classified a few thousand a call
(:data:`CALL_SAMPLES`, :data:`CALL_STATES`, :data:`CALL_LINES`: about 2 ms a call; the
2F-85's marches :data:`CALL_MARCHES` a call, 1-4 ms). Off the main thread the lock is
handed over between calls every :data:`YIELD_PERIOD_S` by a short sleep: Python's own
switch does not happen there (:func:`_hand_over`), and a thread waiting for the lock while
the 2F-85's 400 x 400 plane was computed waited 30-93 ms, through 20-60 calls. While a
worker thread computes a plane, another thread that sleeps 1 ms at a time waits at most
7-18 ms: set 2 at 400 x 400 and at 1000 x 1000 cells, point or line contact, and the
2F-85 at 200 x 200 and 400 x 400 (``bench/bench_gil.py``, a shared 2-core host; up to
about 25 ms when other processes load both cores and preempt the worker within a call).
The plane in one compiled call a step held it 0.09-0.22 s at 400 x 400, 0.55-0.85 s at
1000 x 1000 and 1.3-2.2 s for a line contact there (the 2F-85, a theta1 slice a call:
28-33 ms at 200 x 200, 100-105 ms at 400 x 400); the plane takes about the same time. Each
row of the table and each state is computed on its own, so the answers are those of one
call over all of them, to the bit.

Units: m, rad, N m.
"""

from __future__ import annotations

from collections.abc import Iterator
import threading
import time

from grasp_state_monitor.core.march import kernel, prediction
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.march.prediction import AnyFinger, event_codes, predict_many
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['CALL_LINES', 'CALL_MARCHES', 'CALL_SAMPLES', 'CALL_STATES', 'TABLE_SAMPLES',
           'TABLE_TRAJECTORIES', 'YIELD_PERIOD_S', 'YIELD_SLEEP_S', 'classify',
           'line_table_events', 'marched_outcomes', 'table_events', 'warm_up']

#: Fewest trajectories and samples of a trajectory table (more for a finer grid: as many
#: as the grid's larger side).
TABLE_TRAJECTORIES = 200
TABLE_SAMPLES = 400
#: Table samples that one compiled call fills (whole trajectories: ``CALL_SAMPLES //
#: samples`` of them a call, at least one): about 2.3 ms a call on an idle 2-core x86-64
#: host (0.14 us a sample, paper fingers, 400 and 1000 samples), so that a call on a host 2
#: times slower still ends within 5 ms (``bench/bench_gil.py``).
CALL_SAMPLES = 16384
#: States that one compiled call classifies (:func:`~grasp_state_monitor.core.march.kernel.
#: table_states`: about 1.8 ms a call there, 0.22 us a state; their trajectories, 0.25 ms).
CALL_STATES = 8192
#: Line contacts that one compiled call decides from their vertices
#: (:func:`~grasp_state_monitor.core.march.kernel.line_states`: about 1.9 ms a call there,
#: 0.47 us a line).
CALL_LINES = 4096
#: States that one compiled call marches on their own trajectories (a finger whose answers
#: depend on theta1, :func:`marched_outcomes`): 2-20 us a state on the 2F-85 (the longer
#: marches near its limits), so 1-10 ms a call; its whole theta1 slice of 200 x 200 cells
#: in one call held the lock 10-25 ms, 40-100 ms at 400 x 400.
CALL_MARCHES = 512
#: Work (s) a plane computed off the main thread does between two hand-overs of Python's
#: lock (:func:`_hand_over`), and the sleep (s) that hands it over.
YIELD_PERIOD_S = 0.004
YIELD_SLEEP_S = 0.0001


def classify(finger: AnyFinger, shape: ContactShape, k2: ArrayLike, theta2: ArrayLike,
             torque: float | None = None, theta1: float = 0.0,
             resolution: int = TABLE_TRAJECTORIES) -> NDArray[np.uint8]:
    """Return the :attr:`Outcome.code` of the slide of each distal-only state.

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        k2: Distal contact locations (m), in (0, l2]; any shape.
        theta2: Distal joint angles (rad), the same shape.
        torque: Actuation torque Ta (N m); the configured Ta if None.
        theta1: Proximal joint angle (rad) of every state (no effect on a finger whose
            answers do not depend on it).
        resolution: The grid's larger side (cells): a table has twice as many trajectories
            (at least :data:`TABLE_TRAJECTORIES`) and as many samples (at least
            :data:`TABLE_SAMPLES`) (module docstring).
    """
    model = as_planar(finger)
    ta = model.actuator.torque if torque is None else float(torque)
    k2a, th2a = np.broadcast_arrays(np.asarray(k2, dtype=float), np.asarray(theta2, dtype=float))
    out_shape = k2a.shape
    k2f, th2f = np.ascontiguousarray(k2a.ravel()), np.ascontiguousarray(th2a.ravel())
    if not model.theta1_free:
        return marched_outcomes(model, shape, k2f, th2f, ta, theta1).reshape(out_shape)
    c = vector(model)
    # Twice the grid's trajectories: a cell takes the answer of the nearest one, and the
    # frontiers' cells are those it tips (400 x 400 plane of set 2: 28 cells of 160 000
    # wrong against the exact march, 133 with as many trajectories as cells).
    trajectories = max(2 * int(resolution), TABLE_TRAJECTORIES)
    samples = max(int(resolution), TABLE_SAMPLES)
    if shape.kind == 'line':
        event, direction, _ = line_table_events(c, k2f, th2f, ta, shape.length, trajectories,
                                                samples)
    else:
        rad = model.distal_surface.offset + (shape.radius if shape.kind == 'circle' else 0.0)
        event, direction = table_events(c, k2f, th2f, ta, rad, trajectories, samples)
    return event_codes(event, direction, model.distal_surface.start).reshape(out_shape)


def _ranges(count: int, size: int) -> Iterator[tuple[int, int]]:
    """Yield ``(start, stop)`` of consecutive ranges of at most ``size`` of ``count`` items.

    Off the main thread, Python's lock is handed over between ranges every
    :data:`YIELD_PERIOD_S` (:func:`_hand_over`).

    >>> list(_ranges(7, 3))
    [(0, 3), (3, 6), (6, 7)]
    """
    size = max(int(size), 1)
    worker = threading.current_thread() is not threading.main_thread()
    last = time.perf_counter()
    for start in range(0, count, size):
        if worker and start:
            last = _hand_over(last)
        yield start, min(start + size, count)


def _hand_over(last: float) -> float:
    """Sleep :data:`YIELD_SLEEP_S` if :data:`YIELD_PERIOD_S` passed since ``last`` (s).

    Returns the time of the last hand-over. Between compiled calls the worker runs numpy on
    a few hundred values, which releases and retakes the lock for microseconds: each release
    restarts the switch interval of a thread waiting for the lock, which then never asks
    for it. A sleep hands it over.
    """
    now = time.perf_counter()
    if now - last < YIELD_PERIOD_S:
        return last
    time.sleep(YIELD_SLEEP_S)
    return time.perf_counter()


def table_events(c: NDArray[np.float64], k2: NDArray[np.float64],
                 theta2: NDArray[np.float64], ta: float, rad: float, trajectories: int,
                 samples: int, rows: int | None = None, states: int | None = None
                 ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Return the kernel's event and theta2 direction of each state, from a table.

    The compiled steps (:mod:`~grasp_state_monitor.core.march.kernel`), each over a range:
    the states' trajectories (:func:`~grasp_state_monitor.core.march.kernel.
    family_coordinates`), the table of ``trajectories`` x ``samples``
    (:func:`~grasp_state_monitor.core.march.kernel.fill_table`), ``rows`` trajectories a
    call, then the states (:func:`~grasp_state_monitor.core.march.kernel.table_states`),
    ``states`` a call: every row and every state is computed on its own, so the answers do
    not depend on the ranges. The extension holds Python's lock for each call; the other
    threads take it between calls.

    Args:
        c: The finger's vector (:func:`~grasp_state_monitor.core.march.layout.vector`).
        k2: Distal contact locations (m), 1-d, C-ordered.
        theta2: Distal joint angles (rad), the same shape.
        ta: Actuation torque Ta (N m).
        rad: The object's radius plus the pad's offset (m): 0 for a point on a flat pad.
        trajectories: Trajectories of the table (>= 2).
        samples: Samples of a trajectory (>= 2).
        rows: Trajectories a call; :data:`CALL_SAMPLES` samples' worth if None.
        states: States a call; :data:`CALL_STATES` if None.

    Raises:
        ValueError: for no states (the table spans their trajectories).
    """
    n = k2.shape[0]
    rows = max(1, CALL_SAMPLES // samples) if rows is None else rows
    states = CALL_STATES if states is None else states
    dcs, betas = np.empty(n), np.empty(n)
    for s0, s1 in _ranges(n, states):
        kernel.family_coordinates(c, k2, theta2, rad, s0, s1, dcs, betas)
    lo, hi = float(dcs.min()), float(dcs.max())
    span = max(hi - lo, 1e-12 * max(hi, 1.0))
    code = np.empty((trajectories, samples, 2), dtype=np.int8)
    nxt = np.empty((trajectories, samples), dtype=np.int32)
    prv = np.empty((trajectories, samples), dtype=np.int32)
    ends = np.empty((trajectories, 2), dtype=np.int8)
    for j0, j1 in _ranges(trajectories, rows):
        kernel.fill_table(c, lo, span, rad, ta, j0, j1, code, nxt, prv, ends)
    event = np.empty(n, dtype=np.int64)
    direction = np.empty(n, dtype=np.int64)
    for s0, s1 in _ranges(n, states):
        kernel.table_states(c, k2, theta2, dcs, betas, ta, rad, lo, span, code, nxt, prv,
                            ends, s0, s1, event, direction)
    return event, direction


def line_table_events(c: NDArray[np.float64], k2: NDArray[np.float64],
                      theta2: NDArray[np.float64], ta: float, length: float,
                      trajectories: int, samples: int, rows: int | None = None,
                      states: int | None = None
                      ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Return the kernel's event, theta2 direction and rule of each line contact.

    Both vertices of each line of length ``length`` (m), at k2 and k2 + length (at most l2),
    are classified as points on one table (:func:`table_events`), then the rules of paper
    sect. 4.3.1 decide (:func:`~grasp_state_monitor.core.march.kernel.line_states`,
    ``states`` lines a call; :data:`CALL_LINES` if None). The other arguments are
    :func:`table_events`'.
    """
    n = k2.shape[0]
    lines = CALL_LINES if states is None else states
    # vertex 2 at most at the tip (numba's min(k2 + length, l2) to the bit: l2 is no NaN)
    vertex_k2 = np.concatenate([k2, np.minimum(k2 + length, c[kernel.L2])])
    vertex_th2 = np.concatenate([theta2, theta2])
    vertex_event, vertex_direction = table_events(c, vertex_k2, vertex_th2, ta,
                                                  float(c[kernel.OFF2]), trajectories,
                                                  samples, rows, states)
    event, direction, rule = (np.empty(n, dtype=np.int64) for _ in range(3))
    for s0, s1 in _ranges(n, lines):
        kernel.line_states(c, vertex_k2, theta2, ta, length, vertex_event, vertex_direction,
                           s0, s1, event, direction, rule)
    return event, direction, rule


def marched_outcomes(finger: AnyFinger, shape: ContactShape, k2: NDArray[np.float64],
                     theta2: NDArray[np.float64], ta: float, theta1: float,
                     states: int | None = None) -> NDArray[np.uint8]:
    """Return the :attr:`Outcome.code` of each distal-only state, each marched on its own.

    :func:`~grasp_state_monitor.core.march.prediction.predict_many` over ``states`` states a
    call (:data:`CALL_MARCHES` if None): the states are independent, so the answers do not
    depend on the ranges. ``k2`` (m) and ``theta2`` (rad) are 1-d; ``theta1`` (rad) and Ta
    (N m) those of every state.
    """
    out = np.empty(k2.shape[0], dtype=np.uint8)
    for s0, s1 in _ranges(k2.shape[0], CALL_MARCHES if states is None else states):
        out[s0:s1] = predict_many(finger, shape, np.nan, k2[s0:s1], theta1, theta2[s0:s1],
                                  ta).outcome
    return out


def warm_up() -> None:
    """Load (or compile) all the compiled code a plane and a live finger run.

    The march's (:func:`~grasp_state_monitor.core.march.prediction.warm_up`) and the
    tables' classification of a point (a circle's is the same code) and of a line contact,
    on a 4 x 4 plane. From numba's cache a few ms; the first process after an install
    compiles, 10-20 s (:mod:`~grasp_state_monitor.core.march.cache`).
    """
    prediction.warm_up()
    finger = Finger.from_mapping({'l1': 1.0, 'l2': 1.0,
                                  'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}})
    k2, theta2 = np.meshgrid(np.linspace(0.2, 1.0, 4), np.linspace(-0.5, 1.0, 4))
    for shape in (ContactShape.point(), ContactShape.line(0.1)):
        classify(finger, shape, k2, theta2, 1.0)
