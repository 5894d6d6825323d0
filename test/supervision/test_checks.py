"""Checks of input samples: the kind and words of each problem, None for a good sample."""

from __future__ import annotations

import math

from grasp_state_monitor.supervision.checks import (
    contact_problem,
    joint_problem,
    JOINT_RANGE_TOLERANCE,
    joints_accepted,
    STAMP_LEAD_TOLERANCE_S,
    stamp_problem,
    THETA1_BOUND,
    theta1_limits,
)
from grasp_state_monitor.supervision.records import PROBLEM_KINDS
import numpy as np
import pytest

RANGE = (0.0, 1.5)


def test_joint_problems() -> None:
    assert joint_problem('f', 0.1, 0.2, RANGE) is None
    assert joint_problem('f', 0.1, -0.9, RANGE) is None           # hyperextension: analysed
    assert joint_problem('f', math.inf, 0.2, RANGE) == (
        'non_finite', 'joint_states: finger f: non-finite joint position '
                      '(theta1 = inf, theta2 = 0.2 rad)')
    assert joint_problem('f', 0.1, 100.0, RANGE) == (
        'joint_out_of_range', 'joint_states: finger f: theta2 = 100 rad lies outside the '
                              'distal joint range [0, 1.5] rad (tolerance 1.571 rad)')
    assert joint_problem('f', 0.1, 1.5 + JOINT_RANGE_TOLERANCE + 1e-9, RANGE)[0] == (
        'joint_out_of_range')
    assert joint_problem('f', 0.1, -1e307, RANGE)[0] == 'joint_out_of_range'


def test_theta1_is_checked_against_its_range_or_a_half_turn() -> None:
    robotiq = (-0.2967, 0.8)             # the 2F-85's spring link
    assert joint_problem('f', 0.8 + JOINT_RANGE_TOLERANCE - 1e-9, 0.2, RANGE, robotiq) is None
    assert joint_problem('f', 2.5, 0.2, RANGE, robotiq) == (
        'joint_out_of_range', 'joint_states: finger f: theta1 = 2.5 rad lies outside the '
                              'proximal joint range [-0.2967, 0.8] rad (tolerance 1.571 rad)')
    # the paper's fingers have no theta1 limit: a half turn each way, and the tolerance
    assert joint_problem('f', THETA1_BOUND + JOINT_RANGE_TOLERANCE - 1e-9, 0.2, RANGE) is None
    for theta1 in (57.3, -50.0, 1e308):  # degrees, or a broken reading
        assert joint_problem('f', theta1, 0.2, RANGE)[0] == 'joint_out_of_range'


def test_the_column_checks_are_the_sample_checks() -> None:
    rng = np.random.default_rng(3)
    theta1, theta2 = rng.uniform(-8, 8, 2000), rng.uniform(-5, 6, 2000)
    theta1[::97], theta2[::89] = np.nan, np.inf
    for theta1_range in (theta1_limits(-math.inf, math.inf), (-0.2967, 0.8)):
        columns = joints_accepted(theta1, theta2, RANGE, theta1_range)
        one = [joint_problem('f', a, b, RANGE, theta1_range) is None
               for a, b in zip(theta1.tolist(), theta2.tolist(), strict=True)]
        assert columns.tolist() == one and 0 < columns.sum() < len(one)


def test_stamp_problems() -> None:
    assert stamp_problem('s', 1.0, 0.5, 1.0) is None
    assert stamp_problem('s', 1.0, 1.0, None) is None              # an equal stamp is fine
    assert stamp_problem('s', 1.0 + STAMP_LEAD_TOLERANCE_S, None, 1.0) is None
    assert stamp_problem('joint_states: finger f', 1.0, 1.5, 2.0) == (
        'non_monotonic', 'joint_states: finger f: stamp 1.000000 s is older than the last '
                         'accepted one (1.500000 s)')
    assert stamp_problem('s', 2.0 ** 31 - 1, None, 10.0) == (
        'future_stamp', 's: stamp 2147483647.000000 s is 2.14748e+09 s ahead of the clock '
                        '(10.000000 s; at most 0.5 s)')
    assert stamp_problem('s', 3610.0, 9.0, 10.0)[0] == 'future_stamp'   # lead first
    assert stamp_problem('s', 3610.0, None, 0.0) is None      # the clock has not started


def test_contact_problems() -> None:
    def check(x: float, frame: str = ''):
        return contact_problem('f/contact/distal', 'distal', x, frame, 'f_distal_link', 0.04)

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
    kinds = {check(0.02, 'other')[0], check(math.inf)[0], check(0.05)[0]}
    assert kinds <= set(PROBLEM_KINDS)


def test_an_actuator_far_off_its_travel_is_refused_before_the_observer() -> None:
    from grasp_state_monitor.supervision.parameters import config_from_files
    from grasp_state_monitor.supervision.supervisor import Supervisor

    sup = Supervisor(config_from_files(['config/robotiq_2f85_tsf85.yaml']).monitor)
    finger = sup.fingers['right']
    assert finger.model.actuator_range == pytest.approx((0.0, 0.8))   # the driver's 0..0.8
    for q in (5.0, -3.0, 1e308, math.nan):
        (problem,) = finger.on_driver(1.0, q, None, 1.0)
        assert problem.kind in ('joint_out_of_range', 'non_finite')
        assert 'actuator position' in problem.message
    assert finger.on_driver(1.0, 0.3, None, 1.0) == []


def test_a_broken_effort_refuses_its_sample() -> None:
    from grasp_state_monitor.supervision.parameters import config_from_files
    from grasp_state_monitor.supervision.supervisor import Supervisor

    finger = Supervisor(config_from_files(['config/robotiq_2f85.yaml']).monitor).fingers['right']
    (huge,) = finger.on_joints(1.0, 0.3, -0.2, None, 1e308, 1.0)
    (endless,) = finger.on_joints(1.01, 0.3, -0.2, None, math.inf, 1.01)
    assert (huge.kind, endless.kind) == ('joint_out_of_range', 'non_finite')
    assert 'actuator effort 1e+308 N m is beyond 1e+06 N m' in huge.message
    assert finger.on_joints(1.02, 0.3, -0.2, None, math.nan, 1.02) == []   # NaN: no effort
    assert finger.on_joints(1.03, 0.3, -0.2, None, 1.0, 1.03) == []
