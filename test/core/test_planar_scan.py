"""The samples of the fast planar march one at a time agree with its array evaluation."""

import math

from grasp_state_monitor.core.planar_kernel import _ROW, _UNIT, EVENTS, prepared
from grasp_state_monitor.core.planar_scan import scan
import numpy as np
import pytest
from test_planar_kernel import FINGERS, random_states

CRANKS = [name for name in FINGERS if name != 'soft_gripper_table']
#: A sample's margins against the array's: numpy fuses some products of its complex
#: arithmetic (FMA), the floats do not, so they differ by the rounding of the terms (the
#: equilibrium's g cancels terms of about 1e-2 N m m).
RELATIVE, ABSOLUTE = 1e-12, 1e-14


def _moving(name, count, seed):
    """Yield (prepared finger, path, beta0, sb, span, srow) of moving states of a finger."""
    p = prepared(FINGERS[name]())
    for th1, k2, th2, ta, radius in random_states(p.finger, count, seed):
        begin = p.begin(th1, k2, th2, ta, radius)
        if len(begin) == 7:
            continue
        path, beta0, sb, start, _ = begin
        end, _ = p._span_end(path, beta0, sb)
        yield p, path, beta0, sb, end - beta0, _ROW.get(start, -1)


@pytest.mark.parametrize('name', CRANKS)
def test_samples_are_the_array_margins_to_rounding(name):
    compared = 0
    for p, path, beta0, sb, span, _ in _moving(name, 80, seed=3):
        betas = beta0 + span * _UNIT
        with np.errstate(invalid='ignore', divide='ignore'):
            want = p.margins(betas, path, sb)
        for beta, row in zip(betas.tolist(), want, strict=True):
            out = p.sample(beta, path, sb)
            if out is None:
                continue
            reached, got = out
            assert np.allclose(got, row, rtol=RELATIVE, atol=ABSOLUTE, equal_nan=True)
            if np.all(np.isnan(row) | (np.abs(row) > 1e-12)):
                assert reached == (not np.all(row > 0.0))
            compared += 1
    assert compared > 1000


@pytest.mark.parametrize('name', CRANKS)
def test_scan_stops_in_the_interval_of_the_arrays(name):
    stops = 0
    for p, path, beta0, sb, span, srow in _moving(name, 150, seed=4):
        got = scan(p, path, sb, beta0, span, _UNIT, srow)
        want = p._array_hit(path, sb, beta0, span, srow)
        if got is None:
            continue
        assert (got is False) == (want is False)
        if got is False:
            continue
        assert got[0] == want[0] and got[1] == want[1]   # the same samples
        assert np.allclose(got[2], want[2], rtol=RELATIVE, atol=ABSOLUTE, equal_nan=True)
        event, beta = p._first_event(path, sb, *got)
        assert (event, pytest.approx(beta, abs=1e-10)) == p._first_event(path, sb, *want)
        stops += 1
    assert stops >= 20


@pytest.mark.parametrize('name', list(FINGERS))
def test_one_margin_is_its_row_of_the_margins(name):
    for p, path, beta0, sb, span, _ in _moving(name, 40, seed=5):
        for beta in (beta0, beta0 + 0.5 * span):
            margins = p.margins_at(beta, path, sb)
            assert len(margins) == len(EVENTS)
            rows = [p.margin_at(beta, path, sb, row) for row in range(len(EVENTS))]
            assert rows == margins
            assert not any(math.isnan(m) for m in margins)    # NaN counts as 0


@pytest.mark.parametrize('name', CRANKS)
def test_the_walk_keeps_the_margins_of_its_last_three_samples(name):
    """The compiled walk's window holds samples k-2..k, as one sample at a time gives them."""
    walked = 0
    for p, path, beta0, sb, span, _ in _moving(name, 60, seed=6):
        window = np.full((3, 8), np.nan)
        k = p.walker(path, sb, beta0, span, _UNIT, len(_UNIT), window)
        if k <= 0:
            continue
        for j in range(max(k - 2, 1), k + 1):
            reached, margins = p.sample(float(beta0 + span * _UNIT[j]), path, sb)
            assert window[j % 3].tolist() == margins
            assert reached == (j == k)
        walked += 1
    assert walked >= 20


def test_a_sample_that_divides_by_zero_is_left_to_the_arrays():
    """The contact on the distal joint axis (w = 0) has no direction: no sample, no walk."""
    p = prepared(FINGERS['robotiq_frictionless']())
    path = (p.l1, 0.0, 0.3, 1.0)     # a point whose trajectory passes through the joint
    assert p.sample(0.0, path, 1.0) is None
    unit = np.array([0.0, 1.0])      # the first sample after the state: beta = 0
    assert p.walker(path, 1.0, -0.5, 0.5, unit, 2, np.empty((3, 8))) == -1
    assert scan(p, path, 1.0, -0.5, 0.5, unit, -1) is None
