"""The closed-loop catalogue: predicted ejections in MuJoCo, open loop, with the guard, naive.

The fast subset runs one case of each kind (a spring and the torque, the spring stiffness at
runtime, no spring and a regrasp, a slow actuator) with the three policies; the whole
catalogue is marked slow. Times are simulated seconds (200 Hz samples: the first warning
comes with the first sample in contact, at 0 or 5 ms).
"""

from __future__ import annotations

import math

from grasp_state_monitor.demo import closed_loop
from grasp_state_monitor.demo.closed_loop import CASES, catalogue_table, Loop, run_case
import pytest

BY_NAME = {case.name: case for case in CASES}
FAST = ('spring_0.93_0.20', 'stiffness_0.96_0.35', 'no_spring_0.93_0.20', 'slow_0.96_0.35')


@pytest.fixture(scope='module')
def fast(cache_dir: str) -> dict[tuple[str, str], closed_loop.Result]:
    results = catalogue_table(tuple(BY_NAME[n] for n in FAST), cache_dir)
    return {(r.case, r.policy): r for r in results}


def test_catalogue_has_every_kind_and_enough_distal_spring_starts() -> None:
    kinds = [case.kind for case in CASES]
    assert kinds.count('spring') >= 8 + 3 + 4 and 'stiffness' in kinds and 'no_spring' in kinds
    assert {case.surface_offset for case in CASES} == {0.0, 0.0025}
    assert len({case.name for case in CASES}) == len(CASES)


@pytest.mark.parametrize('name', FAST)
def test_open_loop_loses_every_case(fast: dict, name: str) -> None:
    r = fast[(name, 'open')]
    assert r.outcome == 'EJECTION_CLOSING' and not r.kept and r.time_lost is not None
    assert r.first_warning is not None and r.first_warning <= 0.005
    assert r.first_action is None  # the commands never change


def test_guard_lowers_the_torque_of_a_spring_finger(fast: dict) -> None:
    r = fast[('spring_0.93_0.20', 'guard')]
    assert (r.outcome, r.kept, r.time_lost, r.regrasped) == (
        'STABLE_EQUILIBRIUM', True, None, False)
    assert r.reaction_s == 0.0  # acts on the first warning
    assert 0.006 < r.torque < 0.009 and math.isnan(r.stiffness)
    assert r.reach_s < fast[('spring_0.93_0.20', 'open')].time_lost


def test_guard_stiffens_the_spring_and_keeps_the_torque(fast: dict) -> None:
    r = fast[('stiffness_0.96_0.35', 'guard')]
    assert (r.outcome, r.kept, r.regrasped) == ('STABLE_EQUILIBRIUM', True, False)
    assert r.torque == 0.02  # the torque is not a lever of this finger
    assert 0.002 < r.stiffness < 0.005  # raised from 0.001 N m/rad, within [0.0005, 0.01]
    assert r.reaction_s == 0.0


def test_guard_regrasps_a_finger_without_spring(fast: dict) -> None:
    r = fast[('no_spring_0.93_0.20', 'guard')]
    assert r.regrasped and r.kept and r.outcome == 'STABLE_EQUILIBRIUM'
    assert r.reaction_s == 0.0 and math.isnan(r.reach_s)  # no setting helps, regrasp


@pytest.mark.parametrize('name', FAST)
def test_naive_maximum_torque_loses_sooner_than_open_loop(fast: dict, name: str) -> None:
    r, open_loop = fast[(name, 'naive')], fast[(name, 'open')]
    assert not r.kept and r.outcome == 'EJECTION_CLOSING'
    assert r.time_lost < open_loop.time_lost
    assert r.reaction_s is not None and r.reaction_s <= 0.005


def test_a_change_slower_than_the_slide_is_not_reached(fast: dict) -> None:
    """At 0.01 N m/s the advised change takes 1.3 s; the slide lasts 0.3 s: lost."""
    r = fast[('slow_0.96_0.35', 'guard')]
    lost_open = fast[('slow_0.96_0.35', 'open')].time_lost
    assert r.reach_s > 1.0 > lost_open
    assert not r.kept and r.time_lost >= lost_open  # lost, a little later


def test_the_monitor_learns_the_live_stiffness(cache_dir: str) -> None:
    loop = Loop(BY_NAME['stiffness_0.93_0.20'], 'guard', cache_dir)
    run_case(loop.case, 'guard', loop=loop)
    assert loop.sup.fingers['finger'].model.finger.spring.stiffness == loop.state.stiffness
    # At rest on the stiffer spring's locus, at k2/l2 = 0.99: within the advice's end margin
    # (0.005 l2) but near a frontier of the recomputed plane: WARN.
    assert loop.reports[-1][1:] == ('WARN', 'STABLE_EQUILIBRIUM')
    assert loop.sup.fingers['finger'].model.finger.spring.stiffness_max == 0.01
    t, action, reason = next(d for d in loop.decisions if d[1] != 'hold')
    assert (t, action) == (0.005, 'ramp')
    assert reason.startswith('EJECTION_CLOSING: raise the spring stiffness from 0.001 to ')


def test_table_has_one_row_per_case_and_the_totals(fast: dict) -> None:
    text = closed_loop.format_table(list(fast.values()))
    lines = text.splitlines()
    assert len(lines) == 2 + len(FAST) + 1
    row = next(line for line in lines if line.startswith('no_spring_0.93_0.20'))
    assert 'regrasped, held (+0 ms)' in row and 'lost 0.409' in row
    assert lines[-1] == 'kept of 4: open loop: 0; guard: 3; naive: 0'


def test_the_contact_surface_offset_matters_to_advice_applied_once(cache_dir: str) -> None:
    """Phalanges 5 mm thick: the first advice, never updated, holds only with the offset.

    Describing the rod as a point (ignoring its radius and the 2.5 mm from the surface to
    the joint axes) advises too small a change; the circle of rod + offset does not. The
    guard, which follows every new recommendation, holds with either.
    """
    case = BY_NAME['thick_0.90_0.05']
    assert case.circle_radius == pytest.approx(0.003)
    point = run_case(case, 'once', cache_dir, 'point')
    assert not point.kept and point.outcome == 'EJECTION_CLOSING'
    circle = run_case(case, 'once', cache_dir, 'circle')
    assert circle.kept and circle.final_k2 < 0.995
    assert circle.torque < point.torque  # a larger change, from the same first warning
    assert run_case(case, 'guard', cache_dir, 'point').kept


@pytest.mark.slow
def test_whole_catalogue_guard_keeps_every_reachable_case(cache_dir: str, fast: dict) -> None:
    rest = tuple(case for case in CASES if case.name not in FAST)
    by = {(r.case, r.policy): r for r in catalogue_table(rest, cache_dir)} | fast
    for case in CASES:
        assert not by[(case.name, 'open')].kept, case.name
        assert not by[(case.name, 'naive')].kept, case.name
        guard = by[(case.name, 'guard')]
        reachable = not guard.reach_s > by[(case.name, 'open')].time_lost  # NaN: regrasp
        if reachable:
            assert guard.kept, case.name
    kept = [c.name for c in CASES if by[(c.name, 'guard')].kept]
    assert kept == [c.name for c in CASES if c.name not in ('slow_0.93_0.20',
                                                            'slow_0.96_0.35')]
