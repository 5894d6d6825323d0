"""Checks of input samples: the kind and words of each problem, None for a good sample."""

from __future__ import annotations

import math

from grasp_state_monitor.supervision.checks import contact_problem, joint_problem
from grasp_state_monitor.supervision.records import PROBLEM_KINDS


def test_joint_problems() -> None:
    assert joint_problem('f', 1.0, 0.1, 0.2, 0.5) is None
    assert joint_problem('f', 1.0, 0.1, 0.2, 1.0) is None           # an equal stamp is fine
    assert joint_problem('f', 1.0, math.inf, 0.2, None) == (
        'non_finite', 'joint_states: finger f: non-finite joint position '
                      '(theta1 = inf, theta2 = 0.2 rad)')
    assert joint_problem('f', 1.0, 0.1, 0.2, 1.5) == (
        'non_monotonic', 'joint_states: finger f: stamp 1.000000 s is older than the last '
                         'accepted one (1.500000 s)')


def test_contact_problems() -> None:
    def check(x: float, frame: str = '', stamp: float = 1.0, last: float | None = None):
        return contact_problem('f/contact/distal', 'distal', x, frame, 'f_distal_link', 0.04,
                               stamp, last)

    assert check(0.02) is None
    assert check(math.nan) is None                          # no contact
    assert check(0.04 * (1 + 1e-12)) is None                # within the length tolerance
    assert check(0.02, 'f_distal_link') is None
    assert check(0.02, 'other') == (
        'frame_mismatch', "f/contact/distal: frame_id 'other' is not the distal phalanx "
                          "frame 'f_distal_link'")
    assert check(-math.inf) == ('non_finite', 'f/contact/distal: contact x = -inf is infinite')
    assert check(0.05) == ('contact_out_of_range', 'f/contact/distal: contact x = 0.05 lies '
                                                   'outside the distal phalanx [0, 0.04]')
    assert check(0.02, stamp=1.0, last=2.0)[0] == 'non_monotonic'
    kinds = {check(0.02, 'other')[0], check(math.inf)[0], check(0.05)[0]}
    assert kinds <= set(PROBLEM_KINDS)
