"""The outcome of every cell of a plane: many distal-only states classified at once.

:func:`classify` names the end of the slide of each state (k2, theta2) at one theta1, of a
contact of any shape, by the compiled march's margins
(:mod:`~grasp_state_monitor.core.march.kernel`):

* a finger whose answers do not depend on theta1 (the paper's; :attr:`PlanarFinger.
  theta1_free`) has one trajectory per value of dc, whatever theta1: the events are computed
  once on a table of trajectories x samples and each state reads its end from the table
  (:func:`~grasp_state_monitor.core.march.kernel.classify_table`, O(trajectories x samples +
  states); a state whose table stop is within a few samples is walked those samples on its
  own trajectory. Near a frontier a cell may differ from the exact march of its centre by
  about one table step (0.02-0.04 % of the cells of a 400 x 400 plane of Table 1's
  fingers);
* any other finger's states each lie on a trajectory of their own (dc and phi = theta1 +
  beta): each is marched (:func:`~grasp_state_monitor.core.march.prediction.predict_many`,
  exact).

Units: m, rad, N m.
"""

from __future__ import annotations

from grasp_state_monitor.core.march import kernel, prediction
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.march.prediction import AnyFinger, event_codes, predict_many
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['TABLE_SAMPLES', 'TABLE_TRAJECTORIES', 'classify', 'warm_up']

#: Fewest trajectories and samples of a trajectory table (more for a finer grid: as many
#: as the grid's larger side).
TABLE_TRAJECTORIES = 200
TABLE_SAMPLES = 400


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
        return predict_many(model, shape, np.nan, k2f, theta1, th2f, ta).outcome.reshape(
            out_shape)
    c = vector(model)
    # Twice the grid's trajectories: a cell takes the answer of the nearest one, and the
    # frontiers' cells are those it tips (400 x 400 plane of set 2: 28 cells of 160 000
    # wrong against the exact march, 133 with as many trajectories as cells).
    trajectories = max(2 * int(resolution), TABLE_TRAJECTORIES)
    samples = max(int(resolution), TABLE_SAMPLES)
    event = np.empty(k2f.size, dtype=np.int64)
    direction = np.empty(k2f.size, dtype=np.int64)
    if shape.kind == 'line':
        rule = np.empty(k2f.size, dtype=np.int64)
        kernel.classify_line_table(c, k2f, th2f, ta, shape.length, trajectories, samples,
                                   event, direction, rule)
    else:
        rad = model.distal_surface.offset + (shape.radius if shape.kind == 'circle' else 0.0)
        kernel.classify_table(c, k2f, th2f, ta, rad, trajectories, samples, event, direction)
    return event_codes(event, direction, model.distal_surface.start).reshape(out_shape)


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
