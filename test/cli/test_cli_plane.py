"""The ``grasp-state-plane`` tool on the Table 1 fingers, and the plane pictures it draws."""

import csv
import json
import math
from pathlib import Path
import subprocess
import sys

from grasp_state_monitor.cli.plane import CSV_HEADER, main, PROG
from grasp_state_monitor.core.model.statics import contact_forces
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import FingerSettings
from grasp_state_monitor.viz.plotting import (
    OUTCOME_COLOURS,
    outcome_palette,
    overlay_state,
    plot_plane,
    render_plane_rgb,
)
import matplotlib.image
import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
CONFIG_DIR = ROOT / 'config'
TABLE_1 = ('set1', 'set2', 'soft_gripper')
N, M = 60, 60
GRID = ['--k2-steps', str(N), '--theta2-steps', str(M)]
VOCABULARY = {o.value for o in Outcome}
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def first_finger(path: Path) -> FingerSettings:
    """Return the first finger of a parameter file, read with the node's reader."""
    return config_from_files([path]).monitor.fingers[0]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline='') as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def spring_config(tmp_path: Path) -> Path:
    """Set 1 with a stiff spring whose rest angle lies inside the joint range 0..pi/2."""
    doc = yaml.safe_load((CONFIG_DIR / 'set1.yaml').read_text())
    model = doc['grasp_state_monitor']['ros__parameters']['finger']['model']
    model['spring'] = {'stiffness': 5.0, 'rest_angle': 1.2}
    model['actuator'] = {'torque': 1.0, 'torque_min': 0.5, 'torque_max': 2.0}
    model['theta2_min'], model['theta2_max'] = 0.0, math.pi / 2
    path = tmp_path / 'stiff_spring.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope='module')
def outputs(tmp_path_factory) -> dict[str, dict]:
    """Run the tool once per Table 1 finger with CSV, PNG and JSON output."""
    results = {}
    for name in TABLE_1:
        folder = tmp_path_factory.mktemp(name)
        csv_path, png_path = folder / f'{name}.csv', folder / f'{name}.png'
        code = main(['--config', str(CONFIG_DIR / f'{name}.yaml'), *GRID, '--csv', str(csv_path),
                     '--png', str(png_path), '--json', '--cache-dir', str(folder / 'cache')])
        cache = sorted((folder / 'cache').glob('plane-*.npz'))
        results[name] = {'code': code, 'csv': csv_path, 'png': png_path, 'folder': folder,
                         'cache': {p: p.stat().st_mtime_ns for p in cache}}
    return results


@pytest.fixture(scope='module')
def summaries(outputs) -> dict[str, dict]:
    """Return the JSON summaries of a second run, which reads the cached planes."""
    result = {}
    for name in TABLE_1:
        folder = outputs[name]['folder']
        out = subprocess.run(
            [sys.executable, '-m', 'grasp_state_monitor.cli.plane', '--config',
             str(CONFIG_DIR / f'{name}.yaml'), *GRID, '--json', '--cache-dir',
             str(folder / 'cache')], cwd=ROOT, capture_output=True, text=True, check=True)
        result[name] = json.loads(out.stdout)
    return result


@pytest.mark.parametrize('name', TABLE_1)
def test_csv_has_one_row_per_grid_state(outputs, name: str):
    assert outputs[name]['code'] == 0
    header, rows = read_csv(outputs[name]['csv'])
    assert header == list(CSV_HEADER) == ['k2_over_l2', 'theta2_rad', 'f1', 'f2', 'outcome']
    assert len(rows) == N * M
    assert {row[4] for row in rows} <= VOCABULARY
    u = sorted({float(row[0]) for row in rows})
    assert u == pytest.approx((np.arange(N) + 0.5) / N)
    theta = sorted({float(row[1]) for row in rows})
    assert theta[0] == pytest.approx(0.5 * (math.pi / 2) / M)
    assert theta[-1] == pytest.approx(math.pi / 2 - 0.5 * (math.pi / 2) / M)


@pytest.mark.parametrize('name', TABLE_1)
def test_csv_forces_are_those_of_the_statics_at_half_l1(outputs, name: str):
    finger = first_finger(CONFIG_DIR / f'{name}.yaml').finger
    _, rows = read_csv(outputs[name]['csv'])
    for row in rows[::397]:
        u, th, f1, f2 = (float(x) for x in row[:4])
        e1, e2 = contact_forces(finger, finger.l1 / 2, u * finger.l2, th)
        assert f1 == pytest.approx(float(e1), rel=1e-12)
        assert f2 == pytest.approx(float(e2), rel=1e-12)


def test_set1_never_ejects_and_set2_ejects_while_closing(outputs):
    set1 = {row[4] for row in read_csv(outputs['set1']['csv'])[1]}
    assert not {o for o in set1 if o.startswith('EJECTION')}
    assert 'STABLE_EQUILIBRIUM' in set1
    set2 = [row for row in read_csv(outputs['set2']['csv'])[1] if row[4] == 'EJECTION_CLOSING']
    assert set2
    # Paper Fig. 10, region 2: near the fingertip, below the equilibrium curve.
    assert min(float(row[0]) for row in set2) > 0.75
    assert max(float(row[1]) for row in set2) < math.radians(45)


@pytest.mark.parametrize('name', TABLE_1)
def test_png_is_a_real_figure(outputs, name: str):
    path = outputs[name]['png']
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert 30_000 < len(data) < 5_000_000
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 400 and image.shape[1] > 600
    colours = np.unique((image[..., :3] * 255).round().astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 100
    # The regions are painted with the outcome colours.
    pixels = {tuple(c) for c in colours.tolist()}
    assert tuple(OUTCOME_COLOURS[Outcome.STABLE_EQUILIBRIUM]) in pixels


def test_json_summaries(summaries):
    for name in TABLE_1:
        summary = summaries[name]
        assert set(summary['fractions']) == VOCABULARY
        assert sum(summary['fractions'].values()) == pytest.approx(1.0)
        assert summary['grid']['k2_steps'] == N and summary['grid']['theta2_steps'] == M
        assert summary['contact']['shape'] == 'point'
        assert summary['config'].endswith(f'{name}.yaml')
        assert 0.0 < summary['positive_fraction'] < 1.0
        assert summary['in_joint_range'] == []
        assert summary['degeneracy_angles_rad'] == []
    set1 = summaries['set1']
    # DESIGN.md sect. 1: f2 < 0 below -41.8 deg and above 160.5 deg.
    assert set1['hyperflexion_hyperextension_angles_rad'] == pytest.approx(
        [-0.7297, 2.8017], abs=2e-4)
    assert [math.degrees(a) for a in set1['hyperflexion_hyperextension_angles_rad']] == (
        pytest.approx([-41.8, 160.5], abs=0.05))
    assert set1['fractions']['EJECTION_CLOSING'] == 0.0
    assert set1['equilibrium_max_over_l2'] < 1.0
    assert len(set1['paradox_points']) == 1
    u, th = set1['paradox_points'][0]
    assert 0.6 < u < 0.8 and 0.1 < th < 0.4
    set2 = summaries['set2']
    assert set2['fractions']['EJECTION_CLOSING'] > 0.01
    assert set2['equilibrium_max_over_l2'] > 1.0  # e(theta2) > l2: paper Fig. 10
    assert summaries['soft_gripper']['hyperflexion_hyperextension_angles_rad'] == []


@pytest.mark.parametrize('name', TABLE_1)
def test_second_run_reads_the_cache(outputs, summaries, name: str):
    first = outputs[name]['cache']
    assert len(first) == 1
    now = {p: p.stat().st_mtime_ns for p in (outputs[name]['folder'] / 'cache').glob('*.npz')}
    assert now == first  # the JSON run read the plane, it did not write it again
    # The cached plane is the one the first run wrote as CSV.
    outcomes = [row[4] for row in read_csv(outputs[name]['csv'])[1]]
    counted = {o: outcomes.count(o) / len(outcomes) for o in VOCABULARY}
    assert summaries[name]['fractions'] == pytest.approx(counted)


def test_no_cache_writes_nothing(capsys, tmp_path: Path, monkeypatch):
    monkeypatch.setenv('GRASP_STATE_CACHE', str(tmp_path / 'cache'))
    code, out, _ = run(capsys, '--config', str(CONFIG_DIR / 'set1.yaml'), *GRID, '--no-cache',
                       '--json')
    assert code == 0
    assert json.loads(out)['fractions']['STABLE_EQUILIBRIUM'] > 0.5
    assert not (tmp_path / 'cache').exists()


def test_stiff_spring_degenerates_inside_the_range(capsys, tmp_path: Path):
    path = spring_config(tmp_path)
    finger = first_finger(path).finger
    ta = finger.actuator.torque
    th = np.linspace(finger.theta2_min, finger.theta2_max, 2001)
    excess = finger.spring.torque(th) / ta - (1.0 + finger.R(th))
    assert np.any(np.sign(excess[:-1]) != np.sign(excess[1:]))  # T2/Ta = 1 + R in range

    code, out, _ = run(capsys, '--config', str(path), *GRID, '--no-cache', '--json')
    assert code == 0
    summary = json.loads(out)
    angles = summary['degeneracy_angles_rad']
    assert len(angles) == 1
    angle = angles[0]
    assert 0.0 < angle < math.pi / 2
    spring_over_ta = finger.spring.torque(angle).item() / ta
    assert spring_over_ta == pytest.approx(1.0 + finger.R(angle).item(), abs=1e-9)
    assert summary['fractions']['DEGENERATE'] > 0.1


def test_overrides(capsys, tmp_path: Path):
    csv_path = tmp_path / 'wide.csv'
    code, out, _ = run(capsys, '--config', str(CONFIG_DIR / 'set1.yaml'), '--k2-steps', '20',
                       '--theta2-steps', '30', '--theta2-min', '-1.2', '--theta2-max', '3.0',
                       '--contact', 'circle', '--radius', '0.1', '--torque', '1.5',
                       '--k1', '0.25', '--no-cache', '--json', '--csv', str(csv_path))
    assert code == 0
    summary = json.loads(out)
    assert summary['grid']['theta2_min_rad'] == -1.2 and summary['grid']['theta2_max_rad'] == 3.0
    assert summary['grid']['torque'] == 1.5 and summary['grid']['k1'] == 0.25
    assert summary['contact'] == {'shape': 'circle', 'radius': 0.1, 'length': 0.0}
    # With the range widened past -41.8 and 160.5 deg, the distal contact is lost there.
    assert summary['in_joint_range'] == pytest.approx([-0.7297, 2.8017], abs=2e-4)
    assert summary['fractions']['DISTAL_CONTACT_LOST'] > 0.1
    _, rows = read_csv(csv_path)
    assert len(rows) == 20 * 30
    thetas = [float(r[1]) for r in rows]
    assert min(thetas) > -1.2 and max(thetas) < 3.0
    finger = first_finger(CONFIG_DIR / 'set1.yaml').finger
    u, th, f1 = (float(x) for x in rows[123][:3])
    expected, _ = contact_forces(finger, 0.25, u * finger.l2, th, torque=1.5)
    assert f1 == pytest.approx(float(expected), rel=1e-12)


def test_line_contact(capsys):
    code, out, _ = run(capsys, '--config', str(CONFIG_DIR / 'set2.yaml'), *GRID, '--contact',
                       'line', '--length', '0.1', '--no-cache', '--json')
    assert code == 0
    summary = json.loads(out)
    assert summary['contact']['shape'] == 'line'
    assert sum(summary['fractions'].values()) == pytest.approx(1.0)


def test_summary_table(capsys):
    code, out, err = run(capsys, '--config', str(CONFIG_DIR / 'set2.yaml'), *GRID, '--no-cache')
    assert code == 0 and err == ''
    assert "finger 'finger'" in out
    assert 'four-bar linkage' in out
    assert 'EJECTION_CLOSING' in out
    assert 'STABLE_EQUILIBRIUM' in out
    assert 'DEGENERATE' not in out  # absent outcomes are not listed


@pytest.mark.parametrize(('argv', 'message'), [
    (['--contact', 'circle'], '--contact circle requires --radius'),
    (['--contact', 'line'], '--contact line requires --length'),
    (['--radius', '0.1'], '--radius applies only to --contact circle'),
    (['--contact', 'circle', '--radius', '-1'], 'contact.radius: must be a finite number > 0'),
    (['--theta2-min', '1.0', '--theta2-max', '0.5'], 'theta2_min: must be < theta2_max'),
    (['--theta2-max', '4'], 'theta2_max: must be <= 3.14159'),
    (['--torque', '-1'], '--torque: must be a finite number > 0'),
    (['--k2-steps', '1'], '--k2-steps: must be >= 2 (got 1)'),
    (['--k1', '5'], 'must lie on the proximal phalanx'),
    (['--finger', 'thumb'], "unknown finger 'thumb'"),
    (['--k2-steps', 'many'], "invalid int value: 'many'"),
])
def test_bad_options_exit_2(capsys, argv: list[str], message: str):
    code, out, err = run(capsys, '--config', str(CONFIG_DIR / 'set1.yaml'), '--no-cache', *argv)
    assert code == 2
    assert message in err
    assert 'Traceback' not in err
    assert out == ''


@pytest.mark.parametrize(('argv', 'message'), [
    # Grids beyond the node's limit (10^5 x 2 asked for a 298 GiB table).
    (['--k2-steps', '100000', '--theta2-steps', '2'], '--k2-steps: must be <= 1000 (got 100000)'),
    (['--theta2-steps', '4000'], '--theta2-steps: must be <= 1000 (got 4000)'),
    (['--k2-steps', str(10 ** 30)], '--k2-steps: must be <= 1000 (got 1e+30)'),
    (['--theta2-steps', '-5'], '--theta2-steps: must be >= 2 (got -5)'),
    # Shapes far larger than the finger (Rc = 1e308 overflowed).
    (['--contact', 'circle', '--radius', '1e308'],
     '--radius: contact.radius: must be <= 10000 l2 = 6666.67 for this finger (got 1e+308)'),
    (['--contact', 'circle', '--radius', 'inf'], '--radius: contact.radius: must be a finite'),
    (['--contact', 'line', '--length', '1e308'],
     '--length: contact.length: must be <= 10000 l2 = 6666.67 for this finger (got 1e+308)'),
    (['--contact', 'line', '--length', 'nan'], '--length: contact.length: must be a finite'),
    (['--torque', '1e308'], '--torque: must be a finite number > 0 and <= 1e+06 N m (got 1e+308)'),
    (['--torque', 'nan'], '--torque: must be a finite number > 0'),
    (['--theta2-min=-1e-300', '--theta2-max=1e-300'],
     '--theta2-min/--theta2-max: theta2_max: must exceed theta2_min by at least 0.001 rad'),
    (['--theta2-min', 'nan'], '--theta2-min/--theta2-max: theta2_min: must be'),
    (['--k1', '0'], '--k1: k1 = 0 must lie on the proximal phalanx (0, 1]'),
    (['--k1', 'nan'], '--k1: k1 = nan must lie on the proximal phalanx'),
    (['--finger', 'thumb'], "--finger: unknown finger 'thumb' (the file declares: finger)"),
])
@pytest.mark.filterwarnings('error')  # no overflow warnings either
def test_nonsense_exits_2_naming_the_option(capsys, argv: list[str], message: str):
    code, out, err = run(capsys, '--config', str(CONFIG_DIR / 'set1.yaml'), '--no-cache', *argv)
    assert (code, out) == (2, '')
    assert f'{PROG}: error: {message}' in err
    assert 'Traceback' not in err


def test_largest_grid_runs_in_bounded_memory(tmp_path: Path):
    # 1000 x 2 (the thinnest grid at the limit) needs a 2000 x 2000 trajectory table.
    code = ('import resource, sys\n'
            'from grasp_state_monitor.cli.plane import main\n'
            "sys.exit(main(['--config', 'config/set1.yaml', '--k2-steps', '1000',\n"
            "               '--theta2-steps', '2', '--no-cache', '--json']))\n")
    limit = 'import resource; resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))\n'
    out = subprocess.run([sys.executable, '-c', limit + code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)['grid']['k2_steps'] == 1000


def test_bad_config_exit_2_names_the_file(capsys, tmp_path: Path):
    doc = yaml.safe_load((CONFIG_DIR / 'set1.yaml').read_text())
    doc['grasp_state_monitor']['ros__parameters']['finger']['model']['l2'] = -1
    path = tmp_path / 'bad_finger.yaml'
    path.write_text(yaml.safe_dump(doc))
    code, out, err = run(capsys, '--config', str(path), '--no-cache', '--json')
    assert code == 2
    assert str(path) in err
    assert f'{path}: finger.model.l2: must be > 0 (got -1)' in err
    assert 'Traceback' not in err and out == ''
    code, _, err = run(capsys, '--config', str(tmp_path / 'absent.yaml'))
    assert code == 2 and 'absent.yaml: file not found' in err


def test_unwritable_output_exit_2(capsys, tmp_path: Path):
    target = tmp_path / 'no' / 'such' / 'dir' / 'plane.csv'
    code, _, err = run(capsys, '--config', str(CONFIG_DIR / 'set1.yaml'), *GRID, '--no-cache',
                       '--csv', str(target))
    assert code == 2
    assert f'cannot write {target}' in err


def test_help_exits_0(capsys):
    code, out, _ = run(capsys, '--help')
    assert code == 0 and '--theta2-min' in out


# -- the pictures ------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def set2_plane() -> GraspPlane:
    config = first_finger(CONFIG_DIR / 'set2.yaml')
    return GraspPlane.compute(config.finger, config.shape, 80, 80)


def pixel(plane: GraspPlane, image: np.ndarray, u: float, theta2: float) -> tuple[int, int]:
    """Row and column of a state in the raster (x: k2/l2 to 1.05, y: the range + 5 %)."""
    height, width = image.shape[:2]
    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    pad = 0.05 * (hi - lo)
    return (int((hi + pad - theta2) / (hi - lo + 2 * pad) * height), int(u / 1.05 * width))


def test_render_plane_rgb(set2_plane: GraspPlane):
    image = render_plane_rgb(set2_plane)
    assert image.shape == (320, 320, 3) and image.dtype == np.uint8
    assert render_plane_rgb(set2_plane) is image  # cached
    assert not image.flags.writeable
    other = render_plane_rgb(set2_plane, width=200, height=120)
    assert other.shape == (120, 200, 3)
    # Regions in their outcome colours: closing ejection near the tip, low theta2 (Fig. 10).
    row, col = pixel(set2_plane, image, 0.97, 0.1)
    assert tuple(image[row, col]) == OUTCOME_COLOURS[Outcome.EJECTION_CLOSING]
    row, col = pixel(set2_plane, image, 0.2, 0.5)
    assert tuple(image[row, col]) == OUTCOME_COLOURS[Outcome.STABLE_EQUILIBRIUM]
    # The equilibrium curve (dark blue) crosses the middle of the plane.
    blue = np.all(image == (8, 48, 107), axis=-1)
    assert blue.sum() > 200
    assert outcome_palette().shape == (len(Outcome), 3)
    with pytest.raises(ValueError, match='at least 16 x 16'):
        render_plane_rgb(set2_plane, width=8)


def test_overlay_state_draws_near_the_live_state(set2_plane: GraspPlane):
    base = render_plane_rgb(set2_plane)
    before = base.copy()
    path = np.array([[0.3, 0.4], [0.35, 0.6], [0.4, 0.8]])
    out = overlay_state(base, set2_plane, 0.3, 0.4, path=path, end=(0.4, 0.8))
    assert out.shape == base.shape and out.dtype == np.uint8
    assert np.array_equal(base, before)  # the cached base is untouched
    changed = np.any(out != base, axis=-1)
    row, col = pixel(set2_plane, base, 0.3, 0.4)
    assert changed[row - 3:row + 4, col - 3:col + 4].all()
    row_e, col_e = pixel(set2_plane, base, 0.4, 0.8)
    assert changed[row_e - 7:row_e + 8, col_e - 7:col_e + 8].sum() > 40
    row_m, col_m = pixel(set2_plane, base, 0.35, 0.6)
    assert changed[row_m - 2:row_m + 3, col_m - 2:col_m + 3].any()
    assert not changed[:60, 250:].any()  # far from the drawing
    assert changed.sum() < 2000
    # A state alone, and a non-finite state (nothing to draw).
    only = overlay_state(base, set2_plane, 0.9, 1.2)
    assert 50 < np.any(only != base, axis=-1).sum() < 300
    assert np.array_equal(overlay_state(base, set2_plane, math.nan, 0.3), base)
    with pytest.raises(ValueError, match='path must be'):
        overlay_state(base, set2_plane, 0.3, 0.4, path=[1.0, 2.0, 3.0])


def test_plot_plane_on_given_axes(set2_plane: GraspPlane):
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    assert plot_plane(set2_plane, ax, trajectories=4, live=(0.5, 0.5)) is ax
    assert ax.get_xlim() == pytest.approx((0.0, 1.05))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(label.startswith('ejection, closing (') for label in labels)
    assert 'equilibrium curve, attractive' in labels
    assert 'live state' in labels
    assert len(ax.lines) >= 4 + 2


def test_raster_path_does_not_import_matplotlib():
    code = (
        'import sys\n'
        'from grasp_state_monitor.cli import plane as cli\n'
        'from grasp_state_monitor.supervision.parameters import config_from_files\n'
        'from grasp_state_monitor.core.plane.plane import GraspPlane\n'
        'from grasp_state_monitor.viz.plotting import overlay_state, render_plane_rgb\n'
        "c = config_from_files(['config/set1.yaml']).monitor.fingers[0]\n"
        'p = GraspPlane.compute(c.finger, c.shape, 20, 20)\n'
        'overlay_state(render_plane_rgb(p), p, 0.5, 0.5, path=[[0.5, 0.5], [0.6, 0.6]])\n'
        "assert 'matplotlib' not in sys.modules, 'matplotlib was imported'\n"
    )
    subprocess.run([sys.executable, '-c', code], cwd=ROOT, check=True)


# -- planar fingers: the theta1 slice -------------------------------------------------------

ROBOTIQ = CONFIG_DIR / 'robotiq_2f85.yaml'
SMALL = ('--k2-steps', '20', '--theta2-steps', '20')


def test_planar_finger_slice_at_the_named_theta1(capsys, tmp_path: Path):
    from grasp_state_monitor.core.plane.slices import slice_plane

    csv_path = tmp_path / 'slice.csv'
    code, out, _ = run(capsys, '--config', str(ROBOTIQ), *SMALL, '--theta1', '0.3',
                       '--csv', str(csv_path), '--json')
    assert code == 0
    summary = json.loads(out)
    assert summary['grid']['theta1_rad'] == 0.3
    settings = config_from_files([ROBOTIQ]).monitor.fingers[0]
    plane = slice_plane(settings.planar, settings.shape, 0.3, 20, 20)
    assert summary['fractions'] == pytest.approx(plane.fractions())
    rows = list(csv.reader(csv_path.open()))
    assert rows[0] == list(CSV_HEADER) and len(rows) == 401
    assert float(rows[1][2]) == pytest.approx(float(plane.f1[0, 0]))
    # tau2 = 0 (f2 = 0) at the reported angles, none inside the 2F-85's joint range.
    planar = settings.planar
    for angle in summary['hyperflexion_hyperextension_angles_rad']:
        assert float(planar.joint_torques(0.3, angle)[1]) == pytest.approx(0.0, abs=1e-3)
    assert summary['in_joint_range'] == []


def test_planar_finger_default_slice_is_the_middle_of_the_theta1_range(capsys):
    code, out, _ = run(capsys, '--config', str(ROBOTIQ), *SMALL)
    assert code == 0
    theta1 = 0.5 * (-0.2967059728 + 0.8)
    assert f'planar finger, slice theta1 = {theta1:.4g} rad' in out


@pytest.mark.parametrize(('args', 'message'), [
    (('--config', str(CONFIG_DIR / 'set2.yaml'), '--theta1', '0.1'),
     '--theta1: applies only to a planar finger'),
    (('--config', str(ROBOTIQ), '--theta1', '1.0'),
     '--theta1: must lie in the proximal joint range [-0.2967, 0.8] rad (got 1)'),
    (('--config', str(ROBOTIQ), '--k1', '0.01'), "--k1: applies only to the paper's fingers"),
    (('--config', str(ROBOTIQ), '--contact', 'line', '--length', '0.01'),
     "--contact: a planar finger takes 'point' or 'circle'"),
])
def test_planar_options_are_checked(capsys, args: tuple[str, ...], message: str):
    code, _, err = run(capsys, *args, *SMALL)
    assert code == 2 and message in err


def test_a_finger_degenerate_everywhere_is_summed_up_not_listed(tmp_path, capsys):
    # Equal pulleys without a spring: Ta (1 + R) = T2 = 0 at every theta2 (paper eq. 15), so
    # the equilibrium locus is nowhere defined; the angles were printed one by one (57 kB).
    doc = yaml.safe_load((CONFIG_DIR / 'soft_gripper.yaml').read_text())
    doc['grasp_state_monitor']['ros__parameters']['finger']['model']['transmission']['r2'] = 1.0
    path = tmp_path / 'equal_pulleys.yaml'
    path.write_text(yaml.safe_dump(doc))
    code, out, _ = run(capsys, '--config', str(path), *GRID, '--no-cache')
    assert code == 0
    assert len(out) < 2000
    line = next(row for row in out.splitlines() if 'spring degeneracy' in row)
    count = int(line.split(': ')[1].split()[0])
    assert count > 100 and 'angles from 0.0' in line and 'to 1.5708 rad' in line
    assert 'DEGENERATE              100.00%' in out
