"""Checks of input samples: each returns the problem found, or None for a good sample.

Pure functions; the finger supervisor drops a sample with a problem and counts it
(:class:`~grasp_state_monitor.supervision.records.InputProblem`, kinds
:data:`~grasp_state_monitor.supervision.records.PROBLEM_KINDS`). Units: rad, m (or the
finger's length unit), s.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    'EFFORT_MAX',
    'JOINT_RANGE_TOLERANCE',
    'LENGTH_TOLERANCE',
    'STAMP_LEAD_TOLERANCE_S',
    'THETA1_BOUND',
    'Problem',
    'actuator_problem',
    'contact_problem',
    'contacts_accepted',
    'effort_problem',
    'frame_accepted',
    'joint_problem',
    'joints_accepted',
    'stamp_problem',
    'stamps_accepted',
    'theta1_limits',
]

#: Relative tolerance on the phalanx length when checking a contact location.
LENGTH_TOLERANCE = 1e-9
#: A distal joint angle more than this (rad) outside [theta2_min, theta2_max] is refused. The
#: analysis covers states past the mechanical limits (hyperflexion and hyperextension, where
#: f2 < 0 and the distal contact is lost), so the margin is a quarter turn: beyond it no
#: distal phalanx can be, and the sample is a broken reading.
JOINT_RANGE_TOLERANCE = math.pi / 2
#: Where a proximal joint without limits (the paper's fingers) is bounded (rad): a half turn
#: each way; with the tolerance, beyond it no proximal phalanx can be (a reading in degrees).
THETA1_BOUND = math.pi
#: Largest actuator effort taken (N m on the input): far beyond any finger's, far below an
#: overflow of the forces (the parameters' largest torque).
EFFORT_MAX = 1e6
#: A stamp more than this (s) ahead of the caller's clock is refused: one sample stamped in
#: the future would otherwise hold back every later sample of its stream.
STAMP_LEAD_TOLERANCE_S = 0.5

#: A problem found: ``(kind, message)``.
Problem = tuple[str, str]


def joint_problem(finger: str, theta1: float, theta2: float,
                  theta2_range: tuple[float, float],
                  theta1_range: tuple[float, float] = (-THETA1_BOUND, THETA1_BOUND)
                  ) -> Problem | None:
    """Check the angles (rad) of a joint sample of ``finger``: finite, each in its range.

    ``theta2_range`` is the distal joint's ``(theta2_min, theta2_max)`` (rad), ``theta1_range``
    the proximal one's, finite (:func:`theta1_limits`); each is widened by
    :data:`JOINT_RANGE_TOLERANCE`.

    >>> joint_problem('f', 0.1, float('nan'), (0.0, 1.5))[0]
    'non_finite'
    >>> joint_problem('f', 0.1, 100.0, (0.0, 1.5))[0]
    'joint_out_of_range'
    >>> joint_problem('f', 57.3, 0.2, (0.0, 1.5))[1][:48]   # degrees, not radians
    'joint_states: finger f: theta1 = 57.3 rad lies o'
    >>> joint_problem('f', 0.1, -0.9, (0.0, 1.5)) is None
    True
    """
    if not (math.isfinite(theta1) and math.isfinite(theta2)):
        return ('non_finite', f'joint_states: finger {finger}: non-finite joint position '
                              f'(theta1 = {theta1}, theta2 = {theta2} rad)')
    low, high = theta2_range
    if not low - JOINT_RANGE_TOLERANCE <= theta2 <= high + JOINT_RANGE_TOLERANCE:
        return _out_of_range(finger, 'theta2', theta2, theta2_range, 'distal')
    low, high = theta1_range
    if not low - JOINT_RANGE_TOLERANCE <= theta1 <= high + JOINT_RANGE_TOLERANCE:
        return _out_of_range(finger, 'theta1', theta1, theta1_range, 'proximal')
    return None


def _out_of_range(finger: str, name: str, angle: float, limits: tuple[float, float],
                  what: str) -> Problem:
    low, high = limits
    return ('joint_out_of_range',
            f'joint_states: finger {finger}: {name} = {angle:.6g} rad lies outside the {what} '
            f'joint range [{low:.6g}, {high:.6g}] rad (tolerance {JOINT_RANGE_TOLERANCE:.4g} '
            'rad)')


def actuator_problem(finger: str, q: float, travel: tuple[float, float]) -> Problem | None:
    """Check an actuator joint's position ``q`` (rad): finite, within its travel (rad).

    The travel is widened by :data:`JOINT_RANGE_TOLERANCE`, as the joints' ranges are.

    >>> actuator_problem('f', 5.0, (0.0, 0.8))[1][:58]
    'joint_states: finger f: actuator position 5 rad lies outsi'
    >>> actuator_problem('f', 0.85, (0.0, 0.8)) is None
    True
    """
    if not math.isfinite(q):
        return ('non_finite', f'joint_states: finger {finger}: non-finite actuator position '
                              f'({q} rad)')
    low, high = travel
    if not low - JOINT_RANGE_TOLERANCE <= q <= high + JOINT_RANGE_TOLERANCE:
        return ('joint_out_of_range',
                f'joint_states: finger {finger}: actuator position {q:.6g} rad lies outside '
                f'its travel [{low:.6g}, {high:.6g}] rad (tolerance '
                f'{JOINT_RANGE_TOLERANCE:.4g} rad)')
    return None


def effort_problem(finger: str, torque: float | None) -> Problem | None:
    """Check an actuator effort, as a torque on the input (N m): NaN or None is none.

    An infinite effort, or one beyond :data:`EFFORT_MAX`, is a broken reading: the sample is
    refused.

    >>> effort_problem('f', 1e308)[0], effort_problem('f', 0.5), effort_problem('f', None)
    ('joint_out_of_range', None, None)
    """
    if torque is None or math.isnan(torque) or abs(torque) <= EFFORT_MAX:
        return None
    kind = 'non_finite' if math.isinf(torque) else 'joint_out_of_range'
    return (kind, f'joint_states: finger {finger}: actuator effort {torque:.6g} N m is beyond '
                  f'{EFFORT_MAX:g} N m (a broken reading)')


def theta1_limits(low: float, high: float) -> tuple[float, float]:
    """Return the proximal joint's range (rad) as checked; an infinite limit at a half turn.

    The paper's fingers have no theta1 limit: :data:`THETA1_BOUND` stands for it.

    >>> theta1_limits(-math.inf, 0.8)
    (-3.141592653589793, 0.8)
    """
    return (low if math.isfinite(low) else -THETA1_BOUND,
            high if math.isfinite(high) else THETA1_BOUND)


def contact_problem(source: str, which: str, x: float, frame_id: str, expected_frame: str,
                    length: float) -> Problem | None:
    """Check a contact sample on the ``which`` ('proximal' or 'distal') phalanx.

    Args:
        source: The contact topic, named in the message.
        which: 'proximal' or 'distal'.
        x: Contact location along the phalanx from its joint (m); NaN = no contact.
        frame_id: The sample's frame; '' is accepted for any phalanx.
        expected_frame: The phalanx frame; '' accepts any.
        length: The phalanx length (m): x must lie in [0, length].

    >>> contact_problem('c', 'distal', 0.5, 'a', 'b', 1.0)[0]
    'frame_mismatch'
    >>> contact_problem('c', 'distal', 1.5, '', 'b', 1.0)[0]
    'contact_out_of_range'
    """
    if frame_id and expected_frame and frame_id != expected_frame:
        return ('frame_mismatch', f"{source}: frame_id '{frame_id}' is not the {which} phalanx "
                                  f"frame '{expected_frame}'")
    if math.isinf(x):
        return 'non_finite', f'{source}: contact x = {x} is infinite'
    if not math.isnan(x) and not -LENGTH_TOLERANCE * length <= x <= length * (
            1.0 + LENGTH_TOLERANCE):
        return ('contact_out_of_range', f'{source}: contact x = {x:.6g} lies outside the '
                                        f'{which} phalanx [0, {length:.6g}]')
    return None


def stamp_problem(source: str, stamp_s: float, last_stamp_s: float | None,
                  now_s: float | None) -> Problem | None:
    """Check the stamp (s) of a sample against its stream and the caller's clock.

    Args:
        source: The stream, named in the message ('joint_states: finger f', a topic).
        stamp_s: The sample's stamp (s).
        last_stamp_s: The stamp of the stream's last accepted sample (s), None if none.
        now_s: The caller's clock (s), None to skip the check of the lead. A clock at or
            below 0 has not started (ROS time stays 0 under ``use_sim_time`` until the first
            /clock message): the lead is not checked either.

    Returns:
        ``future_stamp`` for a stamp more than :data:`STAMP_LEAD_TOLERANCE_S` ahead of
        ``now_s``, ``non_monotonic`` for one older than ``last_stamp_s``, else None.

    >>> stamp_problem('joint_states', 3610.0, None, 10.0)[0]
    'future_stamp'
    >>> stamp_problem('joint_states', 9.0, 9.5, 10.0)[0]
    'non_monotonic'
    >>> stamp_problem('joint_states', 10.2, 9.5, 10.0) is None
    True
    """
    if now_s is not None and now_s > 0.0 and stamp_s - now_s > STAMP_LEAD_TOLERANCE_S:
        return ('future_stamp', f'{source}: stamp {stamp_s:.6f} s is {stamp_s - now_s:.6g} s '
                                f'ahead of the clock ({now_s:.6f} s; at most '
                                f'{STAMP_LEAD_TOLERANCE_S:g} s)')
    if last_stamp_s is not None and stamp_s < last_stamp_s:
        return ('non_monotonic', f'{source}: stamp {stamp_s:.6f} s is older than the last '
                                 f'accepted one ({last_stamp_s:.6f} s)')
    return None


# -- the same checks over whole columns (the batch replay) -----------------------------------


def joints_accepted(theta1: np.ndarray, theta2: np.ndarray,
                    theta2_range: tuple[float, float],
                    theta1_range: tuple[float, float] = (-THETA1_BOUND, THETA1_BOUND)
                    ) -> np.ndarray:
    """Return where :func:`joint_problem` finds no problem, for arrays of angles (rad).

    >>> joints_accepted(np.array([0.1, 0.1, np.nan, 9.0]), np.array([0.2, 9.0, 0.2, 0.2]),
    ...                 (0.0, 1.5))
    array([ True, False, False, False])
    """
    accepted = np.isfinite(theta1) & np.isfinite(theta2)
    for angle, (low, high) in ((theta2, theta2_range), (theta1, theta1_range)):
        accepted &= (low - JOINT_RANGE_TOLERANCE <= angle) & (
            angle <= high + JOINT_RANGE_TOLERANCE)
    return accepted


def contacts_accepted(x: np.ndarray, frame_ok: np.ndarray, length: float) -> np.ndarray:
    """Return where :func:`contact_problem` finds no problem, for an array of locations (m).

    ``frame_ok`` says where the frame is accepted (the frame test of :func:`contact_problem`).

    >>> contacts_accepted(np.array([0.5, np.nan, 1.5, np.inf]), np.ones(4, bool), 1.0)
    array([ True,  True, False, False])
    """
    inside = (-LENGTH_TOLERANCE * length <= x) & (x <= length * (1.0 + LENGTH_TOLERANCE))
    return frame_ok & ~np.isinf(x) & (np.isnan(x) | inside)


def frame_accepted(frame_id: str, expected_frame: str) -> bool:
    """Whether :func:`contact_problem` accepts the frame ``frame_id`` ('' is any)."""
    return not (frame_id and expected_frame and frame_id != expected_frame)


def stamps_accepted(stamps: np.ndarray, now: np.ndarray) -> np.ndarray:
    """Return where :func:`stamp_problem` accepts a stream's stamps (s), at clock ``now`` (s).

    Each stamp is checked against the one before it, as the last accepted one: the answer
    is exact up to the first stamp refused.

    >>> stamps_accepted(np.array([1.0, 2.0, 1.5, 9.0]), np.array([1.0, 2.0, 2.0, 2.0]))
    array([ True,  True, False, False])
    """
    ahead = (now > 0.0) & (stamps - now > STAMP_LEAD_TOLERANCE_S)
    ordered = np.ones(len(stamps), dtype=bool)
    ordered[1:] = stamps[1:] >= stamps[:-1]
    return ~ahead & ordered
