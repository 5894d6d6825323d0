"""Tests of the precomputed grasp-state plane: regions, lookup, curves, paradox point, cache."""

import math
import os
import shutil

from core_fixtures import closed_form, load_finger, locus, modified
from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.statics import equilibrium_locus
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane, PlaneError
from grasp_state_monitor.errors import GraspStateError
import numpy as np
import pytest

DEG = math.pi / 180


@pytest.fixture(scope='module')
def set2_plane():
    return GraspPlane.compute(load_finger('set2'))


def test_set2_closing_ejection_region(set2_plane):
    """Fig. 10 region 2: below the curve near the tip (k2/l2 >~ 0.85), theta2 <~ 40 deg."""
    plane = set2_plane
    finger = plane.finger
    closing = plane.outcome == Outcome.EJECTION_CLOSING.code
    assert 0.02 < closing.mean() < 0.1
    rows, cols = np.nonzero(closing)
    u, th = plane.k2_over_l2[cols], plane.theta2[rows]
    assert u.min() >= 0.84
    assert th.max() <= 42 * DEG
    assert np.all(u * finger.l2 < locus(finger, th))
    assert not np.any(plane.outcome == Outcome.EJECTION_OPENING.code)
    # The tip corner is all closing ejection; the exact prediction says so too.
    corner = (plane.k2_over_l2[None, :] > 0.97) & (plane.theta2[:, None] < 20 * DEG)
    assert np.all(plane.outcome[corner] == Outcome.EJECTION_CLOSING.code)
    p = predict(finger, ContactShape.point(), 0.97 * finger.l2, 10 * DEG)
    assert p.outcome is Outcome.EJECTION_CLOSING and p.theta2_direction == 1
    assert p.final_k2 == pytest.approx(finger.l2) and p.final_theta2 > 10 * DEG
    # Above the equilibrium curve nothing is ejected.
    above = plane.k2_over_l2[None, :] * finger.l2 > locus(finger, plane.theta2)[:, None]
    assert not np.any(closing & above)


def test_set1_has_no_ejection_region():
    """Set 1 with limits 0..pi/2: states reach the curve or the theta2 = 0 limit (Fig. 9)."""
    plane = GraspPlane.compute(load_finger('set1'))
    fr = plane.fractions()
    assert fr['EJECTION_CLOSING'] == 0 and fr['EJECTION_OPENING'] == 0
    assert fr['STABLE_EQUILIBRIUM'] + fr['STABLE_JOINT_LIMIT'] == pytest.approx(1.0)
    assert fr['STABLE_JOINT_LIMIT'] > 0.05


def test_soft_gripper_plane_has_positive_distal_force():
    """The tendon finger never loses the distal contact (f2 > 0 on the whole plane)."""
    plane = GraspPlane.compute(load_finger('soft_gripper'), k2_steps=80, theta2_steps=60)
    assert np.all(plane.f2 > 0)
    assert plane.fractions()['DISTAL_CONTACT_LOST'] == 0
    _, f2 = closed_form(plane.finger, plane.k1, plane.k2_over_l2[None, :] * plane.finger.l2,
                        plane.theta2[:, None])
    np.testing.assert_allclose(plane.f2, f2, rtol=1e-12)


@pytest.mark.parametrize('shape', [ContactShape.point(), ContactShape.circle(0.1),
                                   ContactShape.line(0.2)])
def test_grid_lookup_rows_and_fractions(shape):
    """lookup() at every cell centre returns the outcome array; rows() and fractions() agree."""
    finger = load_finger('set2')
    plane = GraspPlane.compute(finger, shape, k2_steps=37, theta2_steps=23)
    assert plane.outcome.shape == (23, 37)
    np.testing.assert_allclose(plane.k2_over_l2, (np.arange(37) + 0.5) / 37)
    np.testing.assert_allclose(np.diff(plane.theta2), (finger.theta2_max - finger.theta2_min) / 23)
    for i, th in enumerate(plane.theta2):
        for j, u in enumerate(plane.k2_over_l2):
            assert plane.lookup(u * finger.l2, th) is Outcome.from_code(plane.outcome[i, j])
    rows = list(plane.rows())
    assert len(rows) == 37 * 23
    for u, th, f1, f2, name in rows[::41]:
        i = int(np.argmin(np.abs(plane.theta2 - th)))
        j = int(np.argmin(np.abs(plane.k2_over_l2 - u)))
        assert (f1, f2, name) == (plane.f1[i, j], plane.f2[i, j],
                                  Outcome.from_code(plane.outcome[i, j]).value)
    fr = plane.fractions()
    assert set(fr) == {o.value for o in Outcome}
    assert sum(fr.values()) == pytest.approx(1.0, abs=1e-12)
    counts = {o.value: int(np.sum(plane.outcome == o.code)) for o in Outcome}
    for name, share in fr.items():
        assert share == pytest.approx(counts[name] / plane.outcome.size)
    f1, f2 = closed_form(finger, plane.k1, plane.k2_over_l2[None, :] * finger.l2,
                         plane.theta2[:, None])
    np.testing.assert_allclose(plane.f1, f1, rtol=1e-9)
    assert plane.positive_fraction() == pytest.approx(np.mean((f1 > 0) & (f2 > 0)))
    # Outside the grid lookup clamps to the border cells.
    assert plane.lookup(2 * finger.l2, -1.0) is Outcome.from_code(plane.outcome[0, -1])


def test_lookup_agrees_with_predict_away_from_frontiers(set2_plane):
    """Cells whose 3x3 neighbourhood is uniform hold the exact prediction of their centre."""
    plane = set2_plane
    finger = plane.finger
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(300):
        i, j = rng.integers(1, 399, size=2)
        block = plane.outcome[i - 1:i + 2, j - 1:j + 2]
        if np.any(block != block[1, 1]):
            continue
        checked += 1
        p = predict(finger, ContactShape.point(), plane.k2_over_l2[j] * finger.l2,
                    plane.theta2[i])
        assert p.outcome.code == plane.outcome[i, j]
    assert checked > 250


def _trajectory_slope(l1, k2, th):
    """dk2/dtheta2 along a point-contact trajectory, from eq. 14 differentiated."""
    return l1 * k2 * math.sin(th) / (k2 + l1 * math.cos(th))


def _locus_slope(finger, th, eps=1e-6):
    return float((locus(finger, th + eps) - locus(finger, th - eps)) / (2 * eps))


def test_paradox_point_of_set1_is_a_tangency():
    """Fig. 9: the trajectory through the paradox point is tangent to the equilibrium curve."""
    finger = load_finger('set1')
    plane = GraspPlane.compute(finger, k2_steps=20, theta2_steps=20)
    assert plane.paradox.shape == (1, 2)
    u_p, th_p = plane.paradox[0]
    assert u_p == pytest.approx(0.70, abs=0.01) and th_p == pytest.approx(0.27, abs=0.01)

    # Independent tangency: bisection on slope(locus) - slope(trajectory) over theta2.
    def gap(th):
        return _locus_slope(finger, th) - _trajectory_slope(finger.l1, float(locus(finger, th)),
                                                            th)
    a, b = 0.05, 0.6
    assert gap(a) * gap(b) < 0
    for _ in range(60):
        mid = 0.5 * (a + b)
        a, b = (a, mid) if gap(a) * gap(mid) <= 0 else (mid, b)
    th_t = 0.5 * (a + b)
    assert th_p == pytest.approx(th_t, abs=2e-3)
    assert u_p == pytest.approx(float(locus(finger, th_t)) / finger.l2, abs=2e-3)
    k2_p = u_p * finger.l2
    assert _trajectory_slope(finger.l1, k2_p, th_p) == pytest.approx(
        _locus_slope(finger, th_p), abs=0.01)
    # Away from it the slopes differ: it is a genuine touching point.
    assert abs(gap(0.1)) > 0.05 and abs(gap(0.6)) > 0.05


def test_attractive_and_repulsive_parts_of_the_locus():
    """The locus attracts on one side of the paradox point and repels on the other."""
    finger = load_finger('set1')
    plane = GraspPlane.compute(finger, k2_steps=20, theta2_steps=20)
    th_p = plane.paradox[0, 1]
    th = plane.curve_theta2
    e = locus(finger, th)
    on = (e > 0.01 * finger.l2) & (e <= finger.l2) & (np.abs(th - th_p) > 0.02)
    assert on.sum() > 500
    for i in np.flatnonzero(on)[::10]:
        # Move a little along the trajectory through (e, theta2) in theta2 (eq. 14) and see
        # whether the direction of motion (sign of -f1 m for theta2) points back to the locus.
        k2 = e[i]
        d2 = finger.l1 ** 2 + k2 ** 2 + 2 * finger.l1 * k2 * math.cos(th[i])
        attracts = True
        for step in (-1e-3, 1e-3):
            t = th[i] + step
            c = finger.l1 * math.cos(t)
            kk = -c + math.sqrt(c * c - finger.l1 ** 2 + d2)
            f1, _ = closed_form(finger, 1.0, kk, t)
            theta2_rate = -np.sign(f1) * np.sign(kk + c)
            attracts &= bool(theta2_rate * step < 0)
        assert bool(plane.attractive[i]) == attracts, th[i]
    assert plane.attractive[on & (th > th_p)].all()
    assert not plane.attractive[on & (th < th_p)].any()


def _arrays_equal(a: GraspPlane, b: GraspPlane) -> bool:
    names = ('k2_over_l2', 'theta2', 'f1', 'f2', 'outcome', 'curve_theta2', 'equilibrium',
             'band_low', 'band_high', 'attractive', 'paradox')
    return all(np.array_equal(getattr(a, n), getattr(b, n), equal_nan=n not in (
        'outcome', 'attractive')) for n in names) and (a.k1, a.torque) == (b.k1, b.torque)


def test_cache_written_then_loaded(tmp_path):
    """load_or_compute writes an npz, and a second call reads that file back unchanged."""
    finger = modified(load_finger('set1'), friction=0.2)
    first = GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=20, cache_dir=tmp_path)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == '.npz'
    before = os.stat(files[0])
    second = GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=20, cache_dir=tmp_path)
    after = os.stat(files[0])
    assert (after.st_ino, after.st_mtime_ns, after.st_size) == (
        before.st_ino, before.st_mtime_ns, before.st_size)
    assert list(tmp_path.iterdir()) == files
    assert _arrays_equal(first, second)
    assert _arrays_equal(second, GraspPlane.compute(finger, k2_steps=30, theta2_steps=20))
    assert second.lookup(0.3, 0.4) is first.lookup(0.3, 0.4)
    # Another grid, shape or torque is another file.
    GraspPlane.load_or_compute(finger, ContactShape.circle(0.1), k2_steps=30, theta2_steps=20,
                               cache_dir=tmp_path)
    GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=21, cache_dir=tmp_path)
    GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=20, torque=1.5,
                               cache_dir=tmp_path)
    assert len(list(tmp_path.iterdir())) == 4


@pytest.mark.parametrize('damage', ['truncated', 'half', 'garbage', 'empty', 'zeroed'])
def test_corrupted_cache_is_recomputed(tmp_path, damage):
    """A damaged cache file is recomputed and replaced, without raising."""
    finger = load_finger('set2')
    good = GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=20, cache_dir=tmp_path)
    (path,) = tmp_path.iterdir()
    data = path.read_bytes()
    bad = {'truncated': data[:40], 'half': data[:len(data) // 2], 'garbage': b'not a plane' * 9,
           'empty': b'', 'zeroed': data[:200] + bytes(400) + data[600:]}[damage]
    path.write_bytes(bad)
    again = GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=20, cache_dir=tmp_path)
    assert _arrays_equal(good, again)
    assert path.read_bytes() != bad
    assert _arrays_equal(good, GraspPlane.load(path, finger, ContactShape.point()))


def test_randomly_damaged_cache_never_raises(tmp_path):
    """Seeded byte flips, cuts and overwrites of a cache file: always recomputed, never raised."""
    finger = load_finger('set1')
    good = GraspPlane.load_or_compute(finger, k2_steps=12, theta2_steps=10, cache_dir=tmp_path)
    (path,) = tmp_path.iterdir()
    data = path.read_bytes()
    rng = np.random.default_rng(3)
    for trial in range(60):
        damaged = bytearray(data)
        where = int(rng.integers(0, len(data) - 40))
        if trial % 3 == 0:
            damaged[where] ^= int(rng.integers(1, 256))
        elif trial % 3 == 1:
            damaged = damaged[:where]
        else:
            damaged[where:where + 40] = rng.integers(0, 256, 40, dtype=np.uint8).tobytes()
        path.write_bytes(bytes(damaged))
        again = GraspPlane.load_or_compute(finger, k2_steps=12, theta2_steps=10,
                                           cache_dir=tmp_path)
        assert _arrays_equal(good, again)


@pytest.mark.parametrize('where', ['name too long', 'a file', 'inside a file'])
def test_unusable_cache_dir_is_skipped(tmp_path, caplog, where):
    """A cache directory that cannot be used at all: computed as without a cache, logged."""
    finger = load_finger('set2')
    (tmp_path / 'file').write_text('not a directory')
    folder = {'name too long': tmp_path / ('x' * 5000), 'a file': tmp_path / 'file',
              'inside a file': tmp_path / 'file' / 'cache'}[where]
    plane = GraspPlane.load_or_compute(finger, k2_steps=30, theta2_steps=20, cache_dir=folder)
    assert _arrays_equal(plane, GraspPlane.compute(finger, k2_steps=30, theta2_steps=20))
    assert 'cannot write grasp plane cache' in caplog.text
    assert all(len(r.getMessage()) < 1000 for r in caplog.records)  # long paths are cut
    assert sorted(p.name for p in tmp_path.iterdir()) == ['file']  # no stray temporary file


def test_cache_of_another_finger_is_not_used(tmp_path):
    """A file computed for another finger, under this finger's cache name, is not trusted."""
    set1, set2 = load_finger('set1'), load_finger('set2')
    a_dir, b_dir = tmp_path / 'a', tmp_path / 'b'
    GraspPlane.load_or_compute(set1, k2_steps=30, theta2_steps=20, cache_dir=a_dir)
    GraspPlane.load_or_compute(set2, k2_steps=30, theta2_steps=20, cache_dir=b_dir)
    (a_file,) = a_dir.iterdir()
    (b_file,) = b_dir.iterdir()
    assert a_file.name != b_file.name
    shutil.copyfile(a_file, b_file)       # set 1's plane under set 2's name
    with pytest.raises(ValueError, match='another finger'):
        GraspPlane.load(b_file, set2, ContactShape.point())
    plane = GraspPlane.load_or_compute(set2, k2_steps=30, theta2_steps=20, cache_dir=b_dir)
    assert _arrays_equal(plane, GraspPlane.compute(set2, k2_steps=30, theta2_steps=20))
    assert plane.fractions()['EJECTION_CLOSING'] > 0
    assert _arrays_equal(plane, GraspPlane.load(b_file, set2, ContactShape.point()))


def test_compute_rejects_bad_grids():
    """Grids smaller than 2 x 2 and k1 off the proximal phalanx raise ValueError."""
    finger = load_finger('set1')
    with pytest.raises(ValueError, match='at least 2 x 2'):
        GraspPlane.compute(finger, k2_steps=1)
    with pytest.raises(ValueError, match='proximal phalanx'):
        GraspPlane.compute(finger, k2_steps=4, theta2_steps=4, k1=2 * finger.l1)


def test_plane_errors_are_grasp_state_errors(tmp_path):
    """A bad grid or a file that is not a plane raises PlaneError, a GraspStateError."""
    finger = load_finger('set1')
    with pytest.raises(PlaneError, match=r'^grid must be at least 2 x 2 \(got 1 x 400\)$'):
        GraspPlane.compute(finger, k2_steps=1)
    junk = tmp_path / 'junk.npz'
    junk.write_bytes(b'not a zip file')
    with pytest.raises(GraspStateError, match=rf'^{junk}: not a grasp plane file \('):
        GraspPlane.load(junk, finger, ContactShape.point())
    assert issubclass(PlaneError, ValueError)


def test_curves_match_statics():
    """The stored equilibrium curve is e(theta2) / l2 of the statics module."""
    finger = load_finger('example_finger')
    plane = GraspPlane.compute(finger, k2_steps=10, theta2_steps=10)
    e = equilibrium_locus(finger, plane.curve_theta2) / finger.l2
    np.testing.assert_allclose(plane.equilibrium, e, rtol=1e-12, atol=1e-15)
    assert plane.curve_theta2[0] == finger.theta2_min
    assert plane.curve_theta2[-1] == finger.theta2_max
