"""Where does a grasp end up? The exact prediction of one live grasp state, of any finger.

:func:`predict` answers for a distal-only contact of any local shape (point, circle, line);
:func:`predict_grasp` adds the two-contact case (paper eq. 5) for what a tactile monitor
observes. Both take the paper's :class:`~grasp_state_monitor.core.model.finger.Finger` or a
:class:`~grasp_state_monitor.core.model.planar.PlanarFinger` (the one model: the paper's finger
is a planar finger with a coaxial transmission, whose answers do not depend on theta1) and
return a :class:`Prediction`, in the vocabulary of
:class:`~grasp_state_monitor.core.outcome.Outcome`. :func:`predict_many` answers many
states in one compiled call, value for value as one by one.

Every answer is the compiled march's (:mod:`~grasp_state_monitor.core.march.kernel`): a
pure function of the state and the torque, in microseconds.

Units: contact locations in metres (or the finger's unit), angles in radians, torques in
N m.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, NamedTuple

from grasp_state_monitor.core.march import kernel
from grasp_state_monitor.core.march.layout import vector
from grasp_state_monitor.core.march.line_contact import LineRule
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar, PlanarFinger
from grasp_state_monitor.core.outcome import Outcome
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['HELD_AT_REST', 'AnyFinger', 'March', 'Prediction', 'Predictions', 'event_codes',
           'event_outcome', 'forces_and_prediction', 'march_outcomes', 'march_state',
           'outcomes', 'predict', 'predict_grasp', 'predict_many', 'predict_planar',
           'rest_force', 'warm_up']

#: A finger of either description: the paper's or a planar one.
AnyFinger = Finger | PlanarFinger


@dataclass(frozen=True)
class Prediction:
    """Predicted end of a grasp state.

    Attributes:
        outcome: Final outcome.
        final_k2: Contact location where the motion ends (m).
        final_theta2: Distal joint angle where the motion ends (rad).
        travel: Rotation of the proximal phalanx until then, |delta theta1| (rad); divide by
            the observed |d theta1/dt| (rad/s) for a time-to-event (s).
        theta1_direction: +1 if the proximal phalanx closes (f1 > 0), -1 if it opens, 0 at
            rest.
        theta2_direction: Sign of d theta2/dt when the motion ends (+1 flexing), 0 at rest.
        rule: For a line contact, the paper sect. 4.3.1 rule that decided; else None.
    """

    outcome: Outcome
    final_k2: float
    final_theta2: float
    travel: float
    theta1_direction: int
    theta2_direction: int = 0
    rule: LineRule | None = None

    def time_to_event(self, theta1_rate: float) -> float:
        """Time (s) until the end, at the observed proximal joint rate (rad/s).

        Returns 0 at rest and ``inf`` when the finger is not moving.
        """
        if self.travel == 0.0:
            return 0.0
        rate = abs(theta1_rate)
        return self.travel / rate if rate > 0.0 and math.isfinite(rate) else math.inf


#: Outcome of each event code of the kernel (an exit: opening; see :func:`event_outcome`).
_EVENT_OUTCOME = {
    kernel.EVENT_NONE: Outcome.STABLE_TWO_CONTACT,
    kernel.EVENT_FRICTION: Outcome.STABLE_FRICTION,
    kernel.EVENT_DEGENERATE: Outcome.DEGENERATE,
    kernel.EVENT_LOST: Outcome.DISTAL_CONTACT_LOST,
    # The object reaches the distal joint and then rests against both phalanges.
    kernel.EVENT_BASE: Outcome.STABLE_TWO_CONTACT,
    kernel.EVENT_LIMIT: Outcome.STABLE_JOINT_LIMIT,
    kernel.EVENT_EQUILIBRIUM: Outcome.STABLE_EQUILIBRIUM,
    kernel.EVENT_EXIT: Outcome.EJECTION_OPENING,
    kernel.EVENT_STOP: Outcome.STABLE_TRANSMISSION_STOP,
    kernel.EVENT_INPUT_LIMIT: Outcome.STABLE_INPUT_LIMIT,
}
_OUTCOMES = tuple(_EVENT_OUTCOME[e] for e in range(len(_EVENT_OUTCOME)))
_OUTCOME_CODES = np.array([o.code for o in _OUTCOMES], dtype=np.uint8)
_RULES = tuple(LineRule)
#: The fields of a :class:`Prediction`, in order.
_PREDICTION_FIELDS = ('outcome', 'final_k2', 'final_theta2', 'travel', 'theta1_direction',
                      'theta2_direction', 'rule')


def event_outcome(event: int, theta2_direction: int, pad_start: float = 0.0) -> Outcome:
    """Name the end of a slide: the outcome of an event code of the march.

    ``theta2_direction`` (+1 flexing) labels an exit at the fingertip (closing or opening
    ejection). A contact that reaches the distal joint (k2 = 0) rests on both phalanges;
    one that slides below the start of a distal surface that begins further out
    (``pad_start`` > 0 m, the 2F-85's pad) leaves it: ``DISTAL_CONTACT_LOST``.

    >>> event_outcome(kernel.EVENT_EXIT, 1).value
    'EJECTION_CLOSING'
    """
    if event == kernel.EVENT_EXIT and theta2_direction > 0:
        return Outcome.EJECTION_CLOSING
    if event == kernel.EVENT_BASE and pad_start > 0.0:
        return Outcome.DISTAL_CONTACT_LOST
    return _OUTCOMES[event]


def event_codes(event: NDArray[np.int64], theta2_direction: NDArray[np.int64],
                pad_start: float = 0.0) -> NDArray[np.uint8]:
    """Vectorised :func:`event_outcome`, as :attr:`Outcome.code` values."""
    codes = _OUTCOME_CODES[event]
    codes[(event == kernel.EVENT_EXIT) & (theta2_direction > 0)] = (
        Outcome.EJECTION_CLOSING.code)
    if pad_start > 0.0:
        codes[event == kernel.EVENT_BASE] = Outcome.DISTAL_CONTACT_LOST.code
    return codes


def _shape(shape: ContactShape) -> tuple[int, float]:
    """Return the kernel's code and size (m) of a contact shape."""
    if shape.kind == 'circle':
        return kernel.SHAPE_CIRCLE, shape.radius
    if shape.kind == 'line':
        return kernel.SHAPE_LINE, shape.length
    return kernel.SHAPE_POINT, 0.0


def _checked_state(model: PlanarFinger, k2: float, theta2: float,
                   theta1: float) -> tuple[float, float, float]:
    k2, theta2, theta1 = float(k2), float(theta2), float(theta1)
    if not (math.isfinite(k2) and math.isfinite(theta2) and math.isfinite(theta1)):
        raise ValueError(f'grasp state must be finite (got theta1 = {theta1}, k2 = {k2}, '
                         f'theta2 = {theta2})')
    if not 0.0 < k2 <= model.l2 * (1 + 1e-9):
        raise ValueError(f'k2 = {k2:.6g} lies outside the distal phalanx (0, {model.l2:g}]')
    return k2, theta2, theta1


def _torque(model: PlanarFinger, torque: float | None) -> float:
    return model.actuator.torque if torque is None else float(torque)


#: What the kernel's ``grasp`` returns (see there).
_Result = tuple[int, int, float, float, float, float, float, float, int, int]


def _answer(model: PlanarFinger, result: _Result) -> Prediction:
    """Return the :class:`Prediction` of a result of the kernel's ``grasp`` (forces aside)."""
    event, rule = result[0], result[1]
    return Prediction(event_outcome(event, result[9], model.distal_surface.start),
                      result[5], result[6], result[7], result[8], result[9],
                      None if rule < 0 else _RULES[rule])


def forces_and_prediction(finger: AnyFinger, shape: ContactShape, k1: float | None,
                          k2: float, theta1: float, theta2: float,
                          torque: float | None = None) -> tuple[float, float, Prediction]:
    """Return the contact forces f1, f2 (N, paper eq. 1-2) and the exact prediction.

    f1 needs k1: without a proximal contact l1/2 stands in (only the sign of f1 matters
    then, paper sect. 3.1). With both contacts, f2 < 0 loses the distal contact and f1, f2
    >= 0 holds the grasp (paper eq. 5); otherwise the distal contact slides. A planar
    finger's state where the chain does not assemble has NaN forces and loses the distal
    contact. Arguments as :func:`predict_grasp` (m, rad, N m).

    Raises:
        ValueError: if a value is not finite or k2 is outside (0, l2].
    """
    model = as_planar(finger)
    k2, theta2, theta1 = _checked_state(model, k2, theta2, theta1)
    code, size = _shape(shape)
    result = kernel.grasp(vector(model), math.nan if k1 is None else float(k1), k2, theta1,
                          theta2, _torque(model, torque), code, size)
    return result[2], result[3], _answer(model, result)


#: The ends of a slide whose rest carries a force the free finger's balance does not: a
#: limit's reaction or the friction that holds it (:func:`rest_force`), with the kernel's event
#: of each.
HELD_AT_REST = {Outcome.STABLE_JOINT_LIMIT: kernel.EVENT_LIMIT,
                Outcome.STABLE_TRANSMISSION_STOP: kernel.EVENT_STOP,
                Outcome.STABLE_INPUT_LIMIT: kernel.EVENT_INPUT_LIMIT,
                Outcome.STABLE_FRICTION: kernel.EVENT_FRICTION}


def rest_force(finger: AnyFinger, prediction: Prediction, theta1: float, torque: float,
               f1: float) -> float:
    """Return f2 (N) of a distal-only slide at rest on a limit or by friction, else NaN.

    A slide that ends on a joint limit, the transmission's stop or the input's travel limit
    (``STABLE_JOINT_LIMIT``, ``STABLE_TRANSMISSION_STOP``, ``STABLE_INPUT_LIMIT``) rests there
    with the limit's reaction in its balance (virtual work with the reaction as a Lagrange
    multiplier); one held in the friction band (``STABLE_FRICTION``) with the friction ratio
    that holds it (:func:`~grasp_state_monitor.core.march.kernel.rest_forces`): f1 = 0 and
    this f2, at the end state (theta1 (rad) moved by the travel, the final k2 (m) and theta2
    (rad)) at Ta = ``torque`` (N m). ``f1`` is the free finger's (N; its sign is the slide's
    direction, which sets the friction's share). NaN also where no balance with f2 >= 0
    holds.
    """
    event = HELD_AT_REST.get(prediction.outcome)
    if event is None:
        return math.nan
    end = theta1 + prediction.theta1_direction * prediction.travel
    return float(kernel.rest_forces(vector(as_planar(finger)), float(torque), end,
                                    prediction.final_k2, prediction.final_theta2, event,
                                    float(f1)))


def predict_grasp(finger: AnyFinger, shape: ContactShape, k1: float | None,
                  k2: float | None, theta2: float, torque: float | None = None,
                  theta1: float = 0.0) -> Prediction:
    """Predict the end of an observed grasp state with zero, one or two contacts.

    With both contacts and f1, f2 >= 0 the grasp is ``STABLE_TWO_CONTACT`` (paper eq. 5).
    With f2 < 0 the distal contact is lost. With f1 < 0 (or the proximal contact missing) the
    proximal contact is or will be lost and the distal contact slides: :func:`predict`.

    Args:
        finger: The finger (the paper's or a planar one).
        shape: Local object shape at the distal contact.
        k1: Proximal contact location from O (m), or None without proximal contact.
        k2: Distal contact location from O1 (m), or None without distal contact.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the configured Ta if None.
        theta1: Proximal joint angle (rad); the paper's finger does not depend on it.

    Raises:
        ValueError: if there is no distal contact, or a value is out of range.
    """
    if k2 is None:
        raise ValueError('no distal contact: there is no grasp state to predict')
    return forces_and_prediction(finger, shape, k1, k2, theta1, theta2, torque)[2]


def predict(finger: AnyFinger, shape: ContactShape, k2: float, theta2: float,
            torque: float | None = None, theta1: float = 0.0) -> Prediction:
    """Predict the end of a distal-only grasp state (paper sect. 4).

    Args:
        finger: The finger (the paper's or a planar one).
        shape: Local object shape at the distal contact.
        k2: Contact location on the distal phalanx from O1 (m), in (0, l2]; for a line, the
            vertex nearer the distal joint.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the configured Ta if None.
        theta1: Proximal joint angle (rad); the paper's finger does not depend on it.

    Raises:
        ValueError: if k2, theta2 or theta1 is not finite or k2 is outside (0, l2].
    """
    return forces_and_prediction(finger, shape, None, k2, theta1, theta2, torque)[2]


def predict_planar(finger: AnyFinger, theta1: float, k2: float, theta2: float,
                   torque: float | None = None, radius: float = 0.0) -> Prediction:
    """:func:`predict` with theta1 first and a circle's radius (m; 0: a point contact).

    Raises:
        ValueError: if a value is not finite or k2 is outside (0, l2].
    """
    shape = ContactShape.circle(radius) if radius > 0.0 else ContactShape.point()
    return predict(finger, shape, k2, theta2, torque, theta1)


class Predictions(NamedTuple):
    """The predictions of many states, as arrays (see :func:`predict_many`).

    Attributes:
        outcome: :attr:`Outcome.code` of each state.
        f1: Proximal contact force (N; at l1/2 without a proximal contact).
        f2: Distal contact force (N).
        final_theta1: Proximal joint angle where the motion ends (rad).
        final_k2: Contact location where the motion ends (m).
        final_theta2: Distal joint angle where the motion ends (rad).
        travel: |delta theta1| until the end (rad).
        theta1_direction: Sign of d theta1/dt, 0 at rest.
        theta2_direction: Sign of d theta2/dt at the end, 0 at rest.
        rule: Index in :class:`LineRule` of a line contact's rule, -1 for the other shapes.
    """

    outcome: NDArray[np.uint8]
    f1: NDArray[np.float64]
    f2: NDArray[np.float64]
    final_theta1: NDArray[np.float64]
    final_k2: NDArray[np.float64]
    final_theta2: NDArray[np.float64]
    travel: NDArray[np.float64]
    theta1_direction: NDArray[np.int64]
    theta2_direction: NDArray[np.int64]
    rule: NDArray[np.int64]

    def at(self, i: int) -> Prediction:
        """Return the :class:`Prediction` of state ``i`` (of one-dimensional columns)."""
        return self._built(slice(i, i + 1))[0]

    def predictions(self) -> list[Prediction]:
        """Return the :class:`Prediction` of every state, in order (:meth:`at` of each)."""
        return self._built(slice(None))

    def _built(self, which: slice) -> list[Prediction]:
        """Return the predictions of the states ``which`` of the flattened columns.

        Built from the columns as lists, without the frozen dataclass's ``__init__`` (the
        batch replay makes one per joined instant): the same instances, equal and hashable.
        """
        outcome = [Outcome.from_code(c) for c in self.outcome.ravel()[which].tolist()]
        rules = [None if r < 0 else _RULES[r] for r in self.rule.ravel()[which].tolist()]
        columns = (outcome, *(getattr(self, name).ravel()[which].tolist()
                              for name in _PREDICTION_FIELDS[1:-1]), rules)
        out = []
        for values in zip(*columns, strict=True):
            made = object.__new__(Prediction)
            made.__dict__.update(zip(_PREDICTION_FIELDS, values, strict=True))
            out.append(made)
        return out


def predict_many(finger: AnyFinger, shape: ContactShape, k1: ArrayLike, k2: ArrayLike,
                 theta1: ArrayLike, theta2: ArrayLike, torque: ArrayLike) -> Predictions:
    """:func:`forces_and_prediction` of many states in one compiled call (arrays in and out).

    The states are independent; each answer is the one :func:`forces_and_prediction` gives
    for the same state, value for value (the same compiled function).

    Args:
        finger: The finger.
        shape: Local object shape at the distal contact.
        k1: Proximal contact locations (m), NaN where there is no proximal contact.
        k2: Distal contact locations (m), in (0, l2].
        theta1: Proximal joint angles (rad).
        theta2: Distal joint angles (rad).
        torque: Actuation torques Ta (N m).

    All arrays broadcast to one shape; the results have that shape.

    Raises:
        ValueError: if a value is not finite (k1 aside) or a k2 is outside (0, l2].
    """
    model = as_planar(finger)
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64)
                                   for v in (k1, k2, theta1, theta2, torque)))
    shape_out = arrays[0].shape
    a1, a2, t1, t2, ta = (np.ascontiguousarray(v.ravel()) for v in arrays)
    finite = np.isfinite(a2) & np.isfinite(t1) & np.isfinite(t2)
    if not finite.all():
        i = int(np.argmin(finite))
        raise ValueError(f'grasp state must be finite (got theta1 = {t1[i]}, k2 = {a2[i]}, '
                         f'theta2 = {t2[i]})')
    inside = (a2 > 0.0) & (a2 <= model.l2 * (1 + 1e-9))
    if not inside.all():
        i = int(np.argmin(inside))
        raise ValueError(f'k2 = {a2[i]:.6g} lies outside the distal phalanx '
                         f'(0, {model.l2:g}]')
    code, size = _shape(shape)
    ints = np.empty((a2.size, 4), dtype=np.int64)
    floats = np.empty((a2.size, 6))
    kernel.grasp_many(vector(model), a1, a2, t1, t2, ta, code, size, ints, floats)

    def column(values: NDArray[Any]) -> NDArray[Any]:
        return np.ascontiguousarray(values).reshape(shape_out)

    return Predictions(column(event_codes(ints[:, 0], ints[:, 3], model.distal_surface.start)),
                       column(floats[:, 0]), column(floats[:, 1]), column(floats[:, 2]),
                       column(floats[:, 3]), column(floats[:, 4]), column(floats[:, 5]),
                       column(ints[:, 2]), column(ints[:, 3]), column(ints[:, 1]))


def outcomes(finger: AnyFinger, shape: ContactShape, k1: float | None,
             states: list[tuple[float, float, float]], torque: float) -> list[Outcome]:
    """Return the outcomes of many states ``(theta1, theta2, k2)`` (rad, rad, m) at once.

    One compiled call, at one proximal contact ``k1`` (m, None: none) and one Ta (N m):
    the outcome that :func:`forces_and_prediction` gives for each, value for value (the
    same compiled function), without its checks or its :class:`Prediction` (a few small
    states, such as the sigma points of a live state, cost one call). The states must be
    finite with k2 in (0, l2].
    """
    n = len(states)
    columns = np.array(states, dtype=np.float64).reshape(n, 3).T.copy()
    return march_outcomes(finger, shape, np.full(n, math.nan if k1 is None else float(k1)),
                          columns[2], columns[0], columns[1], np.full(n, float(torque)),
                          np.empty((n, 4), dtype=np.int64), np.empty((n, 6)))


def march_outcomes(finger: AnyFinger, shape: ContactShape, k1: NDArray[np.float64],
                   k2: NDArray[np.float64], theta1: NDArray[np.float64],
                   theta2: NDArray[np.float64], torque: NDArray[np.float64],
                   ints: NDArray[np.int64], floats: NDArray[np.float64]) -> list[Outcome]:
    """Return :func:`outcomes` of states given as the march's columns (m, rad, N m).

    Each a C-contiguous float64 array of the states' count (k1 NaN: no proximal contact);
    ``ints`` (n x 4, int64) and ``floats`` (n x 6) receive the march's answers: a caller
    that predicts a few states often keeps them (no array made per call).
    """
    model = as_planar(finger)
    code, size = _shape(shape)
    kernel.grasp_many(vector(model), k1, k2, theta1, theta2, torque, code, size, ints, floats)
    start = model.distal_surface.start
    return [event_outcome(int(e), int(d), start) for e, d in zip(ints[:, 0].tolist(),
                                                                 ints[:, 3].tolist(),
                                                                 strict=True)]


def warm_up() -> None:
    """Load (or compile) the march before the first live instant.

    Predicts a state of a paper finger and of a planar crank, of every shape, one state and
    many, and times a slide (:func:`~grasp_state_monitor.core.march.kernel.slide_rates`):
    about 5 ms from numba's cache; the first process after an install compiles (see
    :mod:`~grasp_state_monitor.core.march.cache`).
    """
    from grasp_state_monitor.core.model.planar import CrankTransmission

    paper = Finger.from_mapping({'l1': 1.0, 'l2': 1.0, 'friction': 0.1,
                                 'transmission': {'type': 'tendon', 'r1': 1.0, 'r2': 0.5}})
    crank = PlanarFinger(0.05, 0.04, CrankTransmission(0.05, 0.0, 0.0, 0.03, 0.05, 0.018, 1.2))
    for finger in (paper, crank):
        for shape in (ContactShape.point(), ContactShape.circle(0.01), ContactShape.line(0.01)):
            forces_and_prediction(finger, shape, None, 0.02, 0.1, 0.2, 1.0)
            predict_many(finger, shape, math.nan, 0.02, 0.1, 0.2, 1.0)
    kernel.slide_rates(vector(crank), 0.06, 0.0, 0.5, 1.0, np.zeros(1), 0.01, 0.001,
                       np.zeros(1))


@dataclass(frozen=True)
class March:
    """End of one slide, as the compiled march gives it (:func:`march_state`).

    Attributes:
        event: EVENT_* code of :mod:`~grasp_state_monitor.core.march.kernel` that ends it
            (an end on the input's travel limit resolved: rest or contact lost).
        final_theta1: Proximal joint angle at the end (rad).
        final_k2: Contact location at the end (m).
        final_theta2: Distal joint angle at the end (rad).
        travel: |change of theta1| until the end (rad).
        theta1_direction: Sign of d theta1/dt (the sign of f1); 0 at rest.
        theta2_direction: Sign of d theta2/dt at the end (+1 closing); 0 at rest.
    """

    event: int
    final_theta1: float
    final_k2: float
    final_theta2: float
    travel: float
    theta1_direction: int
    theta2_direction: int


def march_state(finger: AnyFinger, k2: float, theta2: float, torque: float | None = None,
                theta1: float = 0.0, radius: float = 0.0) -> March:
    """March one distal-only state to the end of its slide (the compiled march itself).

    Args:
        finger: The finger.
        k2: Distal contact location (m), along the distal surface.
        theta2: Distal joint angle (rad).
        torque: Actuation torque Ta (N m); the configured Ta if None.
        theta1: Proximal joint angle (rad).
        radius: Radius of a circular object (m); 0 for a point.
    """
    model = as_planar(finger)
    result = kernel.march(vector(model), float(theta1), float(k2), float(theta2),
                          _torque(model, torque), model.distal_surface.offset + float(radius))
    return March(*result)
