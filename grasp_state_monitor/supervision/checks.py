"""Checks of input samples: each returns the problem found, or None for a good sample.

Pure functions; the finger supervisor drops a sample with a problem and counts it
(:class:`~grasp_state_monitor.supervision.records.InputProblem`, kinds
:data:`~grasp_state_monitor.supervision.records.PROBLEM_KINDS`). Units: rad, m (or the
finger's length unit), s.
"""

from __future__ import annotations

import math

__all__ = ['LENGTH_TOLERANCE', 'Problem', 'contact_problem', 'joint_problem']

#: Relative tolerance on the phalanx length when checking a contact location.
LENGTH_TOLERANCE = 1e-9

#: A problem found: ``(kind, message)``.
Problem = tuple[str, str]


def joint_problem(finger: str, stamp_s: float, theta1: float, theta2: float,
                  last_stamp_s: float | None) -> Problem | None:
    """Check a joint sample of ``finger``: finite angles (rad), a stamp (s) not going back.

    >>> joint_problem('f', 1.0, 0.1, float('nan'), None)[0]
    'non_finite'
    >>> joint_problem('f', 1.0, 0.1, 0.2, 2.0)[0]
    'non_monotonic'
    >>> joint_problem('f', 2.0, 0.1, 0.2, 2.0) is None
    True
    """
    source = 'joint_states'
    if not (math.isfinite(theta1) and math.isfinite(theta2)):
        return ('non_finite', f'{source}: finger {finger}: non-finite joint position '
                              f'(theta1 = {theta1}, theta2 = {theta2} rad)')
    if last_stamp_s is not None and stamp_s < last_stamp_s:
        return ('non_monotonic', f'{source}: finger {finger}: stamp {stamp_s:.6f} s is older '
                                 f'than the last accepted one ({last_stamp_s:.6f} s)')
    return None


def contact_problem(source: str, which: str, x: float, frame_id: str, expected_frame: str,
                    length: float, stamp_s: float, last_stamp_s: float | None
                    ) -> Problem | None:
    """Check a contact sample on the ``which`` ('proximal' or 'distal') phalanx.

    Args:
        source: The contact topic, named in the message.
        which: 'proximal' or 'distal'.
        x: Contact location along the phalanx from its joint (m); NaN = no contact.
        frame_id: The sample's frame; '' is accepted for any phalanx.
        expected_frame: The phalanx frame; '' accepts any.
        length: The phalanx length (m): x must lie in [0, length].
        stamp_s: The sample's stamp (s).
        last_stamp_s: The stamp of the stream's last accepted sample, None if none.

    >>> contact_problem('c', 'distal', 0.5, 'a', 'b', 1.0, 0.0, None)[0]
    'frame_mismatch'
    >>> contact_problem('c', 'distal', 1.5, '', 'b', 1.0, 0.0, None)[0]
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
    if last_stamp_s is not None and stamp_s < last_stamp_s:
        return ('non_monotonic', f'{source}: stamp {stamp_s:.6f} s is older than the last '
                                 f'accepted one ({last_stamp_s:.6f} s)')
    return None
