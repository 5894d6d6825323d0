"""The bridge's register maps (robotiq/maps.py)."""

from grasp_state_monitor.robotiq.maps import MapError, TableMap
import pytest


def test_linear_map_and_its_inverse() -> None:
    m = TableMap.of([0, 255], [0.0, 0.8])
    assert m.value(255) == 0.8
    assert [m.count(m.value(c)) for c in range(256)] == list(range(256))
    assert (m.value(-5), m.value(300)) == (0.0, 0.8)  # clamped
    assert (m.count(-1.0), m.count(9.0)) == (0, 255)


def test_a_measured_table() -> None:
    m = TableMap.of([0, 100, 255], [0.2, 1.0, 2.0])
    assert m.value(50) == pytest.approx(0.6)
    assert m.count(1.5) == round(100 + 155 * 0.5)


@pytest.mark.parametrize(('counts', 'values', 'match'), [
    ([0, 255], [0.0], '2 counts but 1 values'),
    ([0], [0.0], 'at least two points'),
    ([0, 300], [0.0, 1.0], 'within|lie in 0-255'),
    ([0, 100, 50], [0.0, 1.0, 2.0], 'must both increase'),
    ([0, 255], [1.0, 1.0], 'must both increase'),
])
def test_bad_tables_are_refused(counts: list[float], values: list[float], match: str) -> None:
    with pytest.raises(MapError, match=match):
        TableMap.of(counts, values)
