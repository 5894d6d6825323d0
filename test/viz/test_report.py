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
MAGENTA = (255, 0, 255)   # the last predicted end
YELLOW = (255, 255, 0)    # the last grasp state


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


def summary(**extra) -> dict:
    info = {'predicted_outcome': 'EJECTION_CLOSING', 'first_warning_s': 100.01,
            'contact_loss_s': 100.3, 'lead_time_s': 0.29}
    return {'bag': 'demo_bag', 'start_s': 100.0, 'end_s': 100.5, 'error': None,
            'fingers': {'finger': info}, **extra}


def pixels(path, colour) -> int:
    rgb = np.round(imread(path)[..., :3] * 255).astype(int)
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
    assert pixels(path, YELLOW) > 10
    assert red_title_pixels(path) == 0


def test_report_without_a_predicted_end_has_no_end_marker(plane, tmp_path):
    path = write_report(slide(end=False), summary(), {'finger': plane}, tmp_path / 'r.png',
                        dpi=DPI, trajectories=0)
    assert pixels(path, MAGENTA) == 0
    assert pixels(path, YELLOW) > 10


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
    assert pixels(path, YELLOW) == 0
