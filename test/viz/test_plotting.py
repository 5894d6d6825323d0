"""Tests of the plane pictures: the matplotlib figure and the numpy raster of the live node."""

import struct

from core_fixtures import load_finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.viz.plotting import (
    OUTCOME_COLOURS,
    overlay_state,
    plot_plane,
    plot_plane_png,
    render_plane_rgb,
)
import numpy as np
import pytest

YELLOW = (255, 255, 0)         # the live state's marker in the figure
LIVE_RGB = (255, 235, 0)       # the live state's disk in the raster
WIDTH, HEIGHT = 210, 110


@pytest.fixture(scope='module')
def plane() -> GraspPlane:
    return GraspPlane.compute(load_finger('set2'), k2_steps=60, theta2_steps=60)


def png_size(data: bytes) -> tuple[int, int]:
    """Return (width, height) in pixels from a PNG's IHDR chunk."""
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', data[16:24])


def state_at(plane: GraspPlane, px: int, py: int, width: int = WIDTH,
             height: int = HEIGHT) -> tuple[float, float]:
    """Return (k2/l2, theta2 (rad)) at the centre of raster pixel (px, py).

    x spans k2/l2 in [0, 1.05]; y spans theta2 from theta2_max down to theta2_min, with 5 %
    of the range above and below.
    """
    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    pad = 0.05 * (hi - lo)
    u = (px + 0.5) * 1.05 / width
    theta2 = hi + pad - (py + 0.5) * (hi - lo + 2 * pad) / height
    return u, theta2


# -- numpy raster ----------------------------------------------------------------------------

def test_raster_shape_type_and_cache(plane):
    image = render_plane_rgb(plane, WIDTH, HEIGHT)
    assert image.shape == (HEIGHT, WIDTH, 3) and image.dtype == np.uint8
    assert not image.flags.writeable
    assert render_plane_rgb(plane, WIDTH, HEIGHT) is image
    assert render_plane_rgb(plane, WIDTH + 1, HEIGHT).shape == (HEIGHT, WIDTH + 1, 3)


def test_raster_regions_have_their_outcome_colours(plane):
    image = render_plane_rgb(plane, WIDTH, HEIGHT)
    palette = np.array([OUTCOME_COLOURS[o] for o in Outcome], dtype=np.uint8)
    n, m = plane.k2_over_l2.size, plane.theta2.size
    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    matches = total = 0
    for py in range(0, HEIGHT, 3):
        for px in range(0, WIDTH, 3):
            u, theta2 = state_at(plane, px, py)
            if not (0.0 < u < 1.0 and lo < theta2 < hi):
                continue
            i = min(int((theta2 - lo) / (hi - lo) * m), m - 1)
            j = min(int(u * n), n - 1)
            total += 1
            matches += tuple(image[py, px]) == tuple(palette[plane.outcome[i, j]])
    # the rest: equilibrium curve, joint limit lines, hatching of f2 < 0, paradox points
    assert total > 1500 and matches / total > 0.85


def test_raster_limits_and_outside(plane):
    image = render_plane_rgb(plane, WIDTH, HEIGHT)
    assert tuple(image[HEIGHT // 2, WIDTH - 2]) == (240, 240, 240)   # beyond k2/l2 = 1.05
    assert tuple(image[HEIGHT // 2, 200]) == (140, 0, 0)              # ejection limit k2 = l2
    assert tuple(image[5, 50]) == (0, 0, 0)                           # theta2_max, y = 5
    assert tuple(image[105, 50]) == (0, 0, 0)                         # theta2_min, y = 105


def test_raster_rejects_small_images(plane):
    with pytest.raises(ValueError,
                       match=r'^image must be at least 16 x 16 pixels \(got 15 x 40\)$'):
        render_plane_rgb(plane, 15, 40)


def test_overlay_marks_the_live_state_on_a_copy(plane):
    base = render_plane_rgb(plane, WIDTH, HEIGHT)
    before = base.copy()
    u, theta2 = state_at(plane, 100, 60)
    image = overlay_state(base, plane, u, theta2)
    assert image is not base and image.flags.writeable
    assert np.array_equal(base, before)
    assert tuple(image[60, 100]) == LIVE_RGB
    assert tuple(image[60, 104]) == LIVE_RGB          # inside the disk (radius 4.2)
    assert tuple(image[60, 105]) == (0, 0, 0)         # its black rim (radius 6)
    assert tuple(image[60, 108]) == tuple(base[60, 108])
    changed = np.any(image != base, axis=2)
    assert 80 < changed.sum() < 130                   # a disk of radius 6: about 113 pixels


def test_overlay_draws_the_path_and_the_end(plane):
    base = render_plane_rgb(plane, WIDTH, HEIGHT)
    a, b = state_at(plane, 40, 30), state_at(plane, 80, 30)
    end = state_at(plane, 150, 80)
    live = state_at(plane, 20, 90)
    image = overlay_state(base, plane, *live, path=np.array([a, b]), end=end)
    assert tuple(image[30, 60]) == (255, 255, 255)    # the path: white, radius 1
    assert tuple(image[28, 60]) == (0, 0, 0)          # with a black edge, radius 2
    assert tuple(image[80, 150]) == tuple(base[80, 150])   # the ring's centre is open
    assert tuple(image[80, 153]) == (255, 255, 255)   # white ring, radius 2.5 to 4
    assert tuple(image[80, 155]) == (0, 0, 0)         # black ring, radius 4 to 6.5
    assert tuple(image[90, 20]) == LIVE_RGB


def test_overlay_without_a_live_state_leaves_the_image(plane):
    base = render_plane_rgb(plane, WIDTH, HEIGHT)
    assert np.array_equal(overlay_state(base, plane, float('nan'), 0.3), base)
    assert np.array_equal(overlay_state(base, plane, float('nan'), 0.3, path=np.zeros((0, 2))),
                          base)


def test_overlay_rejects_bad_images_and_paths(plane):
    base = render_plane_rgb(plane, WIDTH, HEIGHT)
    with pytest.raises(ValueError, match=r'base image must be \(H, W, 3\) uint8 \(got '
                                         r'\(110, 210\) uint8\)'):
        overlay_state(base[:, :, 0], plane, 0.5, 0.3)
    with pytest.raises(ValueError, match='base image must be'):
        overlay_state(base.astype(float), plane, 0.5, 0.3)
    with pytest.raises(ValueError, match=r'path must be an array of \(k2/l2, theta2\) points '
                                         r'\(got shape \(3,\)\)'):
        overlay_state(base, plane, 0.5, 0.3, path=np.array([0.1, 0.2, 0.3]))


# -- matplotlib figure -----------------------------------------------------------------------

def yellow_pixels(rgb: np.ndarray) -> np.ndarray:
    return np.all(rgb[..., :3] == YELLOW, axis=-1)


def test_figure_on_axes_marks_the_live_state(plane):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 5.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    live = (0.4, 0.5 * (lo + hi))
    assert plot_plane(plane, ax, trajectories=3, live=live) is ax
    assert ax.get_xlim() == pytest.approx((0.0, 1.05))
    assert ax.get_ylim() == pytest.approx((lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)))
    assert ax.get_xlabel() == 'k2 / l2 (distal contact location)'
    assert ax.get_ylabel() == 'theta2 (rad)'
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert 'live state' in labels
    assert any(label.startswith('ejection, closing (') for label in labels)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    x, y = ax.transData.transform(live)
    row, col = int(rgba.shape[0] - y), int(x)
    assert tuple(rgba[row, col, :3]) == YELLOW
    # the marker (10 pt = 14 px across) and the legend's: nowhere else
    assert 100 < yellow_pixels(rgba).sum() < 400


def test_png_file_size_and_live_marker(plane, tmp_path):
    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    with_live = plot_plane_png(plane, tmp_path / 'live.png', trajectories=2,
                               live=(0.3, 0.5 * (lo + hi)))
    without = plot_plane_png(plane, tmp_path / 'plain.png', trajectories=2)
    assert with_live == tmp_path / 'live.png'
    for path in (with_live, without):
        assert png_size(path.read_bytes()) == (1100, 650)     # 11 x 6.5 in at 100 dpi
    from matplotlib.image import imread

    assert yellow_pixels(np.round(imread(with_live) * 255)).sum() > 100
    assert yellow_pixels(np.round(imread(without) * 255)).sum() == 0


def test_figure_format_follows_the_suffix(plane, tmp_path):
    ax = plot_plane(plane, tmp_path / 'plane.svg', trajectories=0)
    text = (tmp_path / 'plane.svg').read_text()
    assert '<svg' in text
    assert ax.get_title().startswith('Grasp-state plane: final outcome of a distal-only contact')
