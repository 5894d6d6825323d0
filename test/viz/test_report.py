"""Tests of the replay figure report.png: its size, its panels and its markers."""

import math
import struct

from core_fixtures import load_finger
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.replay.bag_replay import TIMELINE_COLUMNS
from grasp_state_monitor.viz.report import write_report
from matplotlib.image import imread
import numpy as np
import pytest

DPI = 60
MAGENTA = (255, 0, 255)   # a grasp's last predicted end
TIP = (17, 17, 17)        # a grasp lost at the tip (#111111)
RELEASED = (31, 78, 156)  # a released grasp (#1f4e9c)


@pytest.fixture(scope='module')
def plane() -> GraspPlane:
    return GraspPlane.compute(load_finger('set2'), k2_steps=40, theta2_steps=40)


def row(**values) -> list:
    """Return a timeline row in TIMELINE_COLUMNS order; columns not given are NaN or ''."""
    text = {'finger', 'level', 'outcome', 'message'}
    return [values.get(c, '' if c in text else math.nan) for c in TIMELINE_COLUMNS]


def slide(finger: str = 'finger', n: int = 40, end: bool = True) -> list[list]:
    """Rows of a distal contact sliding out from k2/l2 = 0.5 to 0.95 at theta2 = 0.3 rad."""
    rows = []
    for i in range(n):
        u = 0.5 + 0.45 * i / (n - 1)
        rows.append(row(stamp_s=100.0 + 0.01 * i, finger=finger, level='WARN' if i else 'OK',
                        outcome='EJECTION_CLOSING', k2_over_l2=u, theta2_rad=0.3,
                        f1_N=-0.5, f2_N=1.0, proximal_contact=0.0, distal_contact=1.0,
                        final_k2_over_l2=1.0 if end else math.nan,
                        final_theta2_rad=0.35 if end else math.nan))
    return rows


def grasp(start_s: float, end_s: float, end: str = 'lost_tip', finger: str = 'finger') -> dict:
    """Return a grasp of the summary's list (the columns the figure reads)."""
    return {'finger': finger, 'grasp': 1, 'start_s': start_s, 'end_s': end_s, 'end': end,
            'first_warning_s': start_s + 0.01 if end == 'lost_tip' else None}


def summary(**extra) -> dict:
    info = {'predicted_outcome': 'EJECTION_CLOSING', 'first_warning_s': 100.01,
            'contact_loss_s': 100.39, 'lead_time_s': 0.38,
            'grasps_text': '1 grasp: 1 lost at the tip, 1 warned, leads 0.38 s; 0 false alarms'}
    return {'bag': 'demo_bag', 'start_s': 100.0, 'end_s': 100.5, 'error': None,
            'fingers': {'finger': info}, 'grasps': [grasp(100.0, 100.39)], **extra}


def pixels(path, colour) -> int:
    """Pixels of ``colour`` inside the first finger's plane axes (not its legend)."""
    rgb = np.round(imread(path)[..., :3] * 255).astype(int)
    _height, width = rgb.shape[:2]
    top = round(0.4 * DPI + (1.0 - 0.86) * 6.8 * DPI)
    rgb = rgb[top:top + round(0.66 * 6.8 * DPI), round(0.04 * width):round(0.34 * width)]
    return int(np.all(rgb == colour, axis=-1).sum())


def red_title_pixels(path) -> int:
    """Pixels of the suptitle (top 40 rows) drawn in red (#a50f15, antialiased)."""
    rgb = np.round(imread(path)[:40, :, :3] * 255).astype(int)
    return int(((rgb[..., 0] - rgb[..., 1] > 60) & (rgb[..., 0] - rgb[..., 2] > 60)).sum())


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    return struct.unpack('>II', data[16:24])


def test_report_of_one_finger(plane, tmp_path):
    path = write_report(slide(), summary(), {'finger': plane}, tmp_path / 'out' / 'report.png',
                        dpi=DPI, trajectories=2)
    assert path == tmp_path / 'out' / 'report.png' and path.is_file()
    assert png_size(path) == (16 * DPI, round(7.2 * DPI))    # 16 x (6.8 + 0.4) inches
    assert pixels(path, MAGENTA) > 10
    assert pixels(path, TIP) > 10
    assert red_title_pixels(path) == 0


def test_report_without_a_predicted_end_has_no_end_marker(plane, tmp_path):
    path = write_report(slide(end=False), summary(), {'finger': plane}, tmp_path / 'r.png',
                        dpi=DPI, trajectories=0)
    assert pixels(path, MAGENTA) == 0
    assert pixels(path, TIP) > 10


def test_report_of_two_fingers_one_without_rows(plane, tmp_path):
    path = write_report(slide('left'), summary(fingers={}), {'left': plane, 'right': plane},
                        tmp_path / 'two.png', dpi=DPI, trajectories=0)
    assert png_size(path) == (16 * DPI, round(14.0 * DPI))   # 16 x (2 x 6.8 + 0.4) inches


def test_report_of_a_bag_read_in_part_says_so_in_red(plane, tmp_path):
    path = write_report(slide(), summary(error='demo_bag: truncated'), {'finger': plane},
                        tmp_path / 'error.png', dpi=DPI, trajectories=0)
    assert red_title_pixels(path) > 100


def test_report_with_no_rows_at_all(plane, tmp_path):
    path = write_report([], {'bag': 'empty'}, {'finger': plane}, tmp_path / 'empty.png',
                        dpi=DPI, trajectories=0)
    assert png_size(path) == (16 * DPI, round(7.2 * DPI))
    assert pixels(path, TIP) == 0


def two_grasps(n: int) -> tuple[list[list], list[dict]]:
    """Rows of two grasps far apart on the plane (n / 2 rows each), and the two grasps."""
    near = slide(n=n)[:n // 2]
    for r in near:
        r[TIMELINE_COLUMNS.index('k2_over_l2')] -= 0.4      # k2/l2 from 0.10 to 0.32
    far = slide(n=n)[n // 2:]                                # from 0.71 to 0.95
    t = TIMELINE_COLUMNS.index('stamp_s')
    return near + far, [grasp(100.0, near[-1][t], 'released'),
                        grasp(far[0][t], far[-1][t], 'lost_tip')]


def assert_drawn_apart(path, plane) -> None:
    """Both grasps' colours, and none of them on the plane between their paths."""
    from grasp_state_monitor.viz.report import plane_image

    assert pixels(path, RELEASED) > 10 and pixels(path, TIP) > 10
    # The pixels of the plane between the two paths, along theta2 = 0.3 rad.
    (x0, x1), (y0, y1) = plane_image(plane, 'finger', 0, DPI)[1]
    rgb = np.round(imread(path)[..., :3] * 255).astype(int)
    height, width = rgb.shape[:2]
    left, bottom, w, h = 0.04 * width, 0.2 * 6.8 * DPI, 0.30 * width, 0.66 * 6.8 * DPI
    row = round(height - (bottom + (0.3 - y0) / (y1 - y0) * h))
    cols = [round(left + (u - x0) / (x1 - x0) * w) for u in (0.4, 0.65)]
    between = rgb[row - 3:row + 4, cols[0]:cols[1]]
    for colour in (RELEASED, TIP):
        assert not np.all(between == colour, axis=-1).any()
    assert np.all(rgb[row - 3:row + 4, round(left + (0.85 - x0) / (x1 - x0) * w) - 40:
                      round(left + (0.85 - x0) / (x1 - x0) * w) + 40] == TIP, axis=-1).any()


def test_each_grasp_is_drawn_apart_in_the_colour_of_its_end(plane, tmp_path):
    """Two grasps far apart on the plane: no segment joins them, each in its end's colour."""
    rows, grasps = two_grasps(20)
    assert [t for g in grasps for t in (g['start_s'], g['end_s'])] == pytest.approx(
        [100.0, 100.09, 100.1, 100.19])
    path = write_report(rows, summary(grasps=grasps), {'finger': plane}, tmp_path / 'g.png',
                        dpi=DPI, trajectories=0)
    assert_drawn_apart(path, plane)


def test_grasps_stay_apart_on_a_decimated_path(plane, tmp_path, monkeypatch):
    """A long timeline is drawn from every 16th row: the path is still split at the grasps."""
    from grasp_state_monitor.supervision.fields import row_columns
    from grasp_state_monitor.viz import report as report_module

    monkeypatch.setattr(report_module, 'MAX_POINTS', 16)
    rows, grasps = two_grasps(200)
    kept = report_module.ReportTimeline(['finger'])
    kept.feed(row_columns(rows))
    series = kept.fingers['finger'].series()['stamp_s']
    assert kept.fingers['finger'].stride == 16 and len(series) == 14
    # The last kept row of the first grasp and the first of the second: a path drawn whole
    # would join them across the plane.
    assert series[6] <= grasps[0]['end_s'] < grasps[1]['start_s'] <= series[7]
    path = write_report(kept, summary(grasps=grasps), {'finger': plane}, tmp_path / 'd.png',
                        dpi=DPI, trajectories=0)
    assert_drawn_apart(path, plane)
