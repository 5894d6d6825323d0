"""The grasp-state-demo command: MuJoCo scenario or scripted finger, live over DDS on loopback."""

from __future__ import annotations

import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from grasp_state_monitor.cli.demo import (
    build_parser,
    default_config,
    DEFAULT_SCENARIO,
    scenario_parameters,
)
from grasp_state_monitor.sim import CATALOGUE, get_scenario
from grasp_state_monitor.supervision.parameters import (
    config_from_overrides,
    flatten_parameters,
    read_parameters_file,
)
from processes import running
import pytest

REPO = Path(__file__).resolve().parents[2]
#: A change line: [bag or wall time] finger LEVEL OUTCOME message (or '  live: ...').
LINE = re.compile(r'\[ *(-?\d+\.\d+|--) s\] finger +(\w+) +(\w+) +(.*)')
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def _demo_env(tmp_path: Path) -> dict[str, str]:
    """Return a demo process's environment: this checkout, plane cache and logs in tmp_path."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    env['GRASP_STATE_CACHE'] = str(tmp_path / 'cache')
    env['ROS_LOG_DIR'] = str(tmp_path / 'log')
    return env


def run_demo(tmp_path: Path, *args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    """Run ``python -m grasp_state_monitor.cli.demo ARGS`` with a plane cache in tmp_path."""
    return subprocess.run([sys.executable, '-m', 'grasp_state_monitor.cli.demo', *args],
                          env=_demo_env(tmp_path), capture_output=True, text=True,
                          timeout=timeout)


def changes(stdout: str) -> list[tuple[float | None, str, str]]:
    """Return the (time, level, outcome) change lines of the demo's output (no live lines)."""
    out = []
    for line in stdout.splitlines():
        m = LINE.match(line)
        if m and not m.group(4).startswith('live:'):
            t = None if m.group(1) == '--' else float(m.group(1))
            out.append((t, m.group(2), m.group(3)))
    return out


def verdict(stdout: str) -> dict[str, str]:
    """Return the 'key: value' lines of the verdict block."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('verdict: '))
    out = {'verdict': lines[start][len('verdict: '):]}
    for line in lines[start + 1:]:
        if not line.startswith('  '):
            break
        key, _, value = line.strip().partition(':')
        out[key] = value.strip()
    return out


def check_png(path: Path) -> None:
    from PIL import Image

    assert path.read_bytes()[:8] == PNG_MAGIC
    with Image.open(path) as image:
        assert image.size == (320, 320) and image.mode == 'RGB'


def test_defaults_are_the_set2_closing_ejection_scenario_played_slowly() -> None:
    args = build_parser().parse_args([])
    assert args.scenario == DEFAULT_SCENARIO == 'set2_closing_ejection'
    assert DEFAULT_SCENARIO in CATALOGUE
    assert args.rate is None and not args.scripted and not args.list  # 0.1 when played
    assert not args.closed_loop and args.case is None
    assert args.out == Path('demo_output') and args.duration is None and args.config is None
    assert 90 <= args.domain_id <= 101
    path = default_config()
    assert path.name == 'set2.yaml' and path.is_file()


def test_scenario_parameters_give_the_node_the_scenario_finger() -> None:
    scenario = get_scenario(DEFAULT_SCENARIO)
    params = scenario_parameters(scenario)
    values = flatten_parameters(params['grasp_state_monitor']['ros__parameters'])
    settings = config_from_overrides(values).monitor.fingers[0]
    assert settings.name == 'finger' and settings.actuator_joint == 'finger_actuator'
    assert settings.finger.l2 == pytest.approx(2.0 / 3.0)
    assert settings.finger.transmission.a == pytest.approx(2.0 / 3.0)
    assert settings.shape.kind == 'point'
    # Same finger geometry as the bundled set2.yaml; only the actuator limits differ.
    bundled = config_from_overrides(read_parameters_file(default_config())).monitor.fingers[0]
    assert bundled.finger.transmission == settings.finger.transmission
    assert (bundled.finger.actuator.torque_min, settings.finger.actuator.torque_min) == (
        0.5, 0.1)


@pytest.mark.ros
def test_default_demo_plays_mujoco_and_warns_before_the_ejection(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    proc = run_demo(tmp_path, '--out', str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr
    # The run's files: bag, MuJoCo's ground truth and the node's parameter file.
    target = out / DEFAULT_SCENARIO
    assert (target / 'bag' / 'metadata.yaml').is_file()
    truth = json.loads((target / 'ground_truth.json').read_text(encoding='utf-8'))
    assert truth['outcome'] == 'EJECTION_CLOSING' and truth['termination'] == 'tip'
    lost = truth['time_lost']
    assert 0.1 < lost < 1.0
    values = read_parameters_file(target / 'config.yaml')
    assert values['finger.model.transmission.a'] == pytest.approx(2.0 / 3.0)
    # Live changes in bag time: only STALE/OK/WARN, then the ejection alarm before the loss.
    seen = changes(proc.stdout)
    alarm = seen.index(next(c for c in seen if c[1:] == ('ERROR', 'EJECTION_CLOSING')))
    assert all(level in ('STALE', 'OK', 'WARN') for _, level, _ in seen[:alarm])
    t_alarm = seen[alarm][0]
    assert t_alarm is not None and 0.0 <= t_alarm < lost
    assert all(o in ('EJECTION_CLOSING', 'NO_CONTACT') for t, _, o in seen[alarm:]
               if t is not None and t < lost)
    assert ('OK', 'NO_CONTACT') in [c[1:] for c in seen[alarm:]]  # the object is gone
    lives = [line for line in proc.stdout.splitlines() if 'live: k2/l2 = ' in line]
    assert len(lives) >= 3  # played at 0.1x: the state is shown while it slides
    # Without a contact the live line says so (no NaN shown), and MuJoCo's contact on the
    # fingertip's end, past l2, is no contact for the simulated sensor: no input problem.
    assert not [line for line in proc.stdout.splitlines() if 'live:' in line and 'nan' in line]
    assert 'outside the distal phalanx' not in proc.stdout + proc.stderr
    # The verdict: the monitor's prediction next to MuJoCo's ground truth.
    v = verdict(proc.stdout)
    assert v['verdict'] == 'the monitor agrees with MuJoCo'
    assert v['predicted outcome'].split()[0] == truth['outcome']
    assert v['ground truth'].startswith('EJECTION_CLOSING (MuJoCo')
    assert v['first warning'] == f't = {t_alarm:.3f} s (ERROR EJECTION_CLOSING)'
    assert v['observed loss'] == f't = {lost:.3f} s (ground truth)'
    lead = float(v['lead time'].split()[0])
    assert lead == pytest.approx(lost - t_alarm, abs=1.5e-3) and lead > 0.1
    # The plane images received over DDS.
    check_png(out / 'grasp_plane.png')
    check_png(out / 'grasp_plane_EJECTION_CLOSING.png')
    assert f'plane image: {out / "grasp_plane.png"}' in proc.stdout


@pytest.mark.ros
def test_scripted_demo_still_runs_and_saves_the_plane_image(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    proc = run_demo(tmp_path, '--scripted', '--out', str(out), '--duration', '5')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    seen = [c[1:] for c in changes(proc.stdout)]
    assert len(re.findall(r'^\[ *\d+\.\d+ s\] script ', proc.stdout, re.M)) == 5
    assert ('OK', 'STABLE_TWO_CONTACT') in seen
    assert ('ERROR', 'EJECTION_CLOSING') in seen
    assert seen.index(('OK', 'STABLE_TWO_CONTACT')) < seen.index(('ERROR', 'EJECTION_CLOSING'))
    after = seen[seen.index(('ERROR', 'EJECTION_CLOSING')):]
    assert ('OK', 'STABLE_EQUILIBRIUM') in after  # the regrasp converges
    assert 'Traceback' not in proc.stderr
    check_png(out / 'grasp_plane.png')
    assert (out / 'grasp_plane_EJECTION_CLOSING.png').is_file()
    assert not (out / DEFAULT_SCENARIO).exists()  # no MuJoCo run


def test_list_prints_the_catalogue(tmp_path: Path) -> None:
    proc = run_demo(tmp_path, '--list')
    assert proc.returncode == 0, proc.stderr
    names = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    assert names == list(CATALOGUE)
    line = next(x for x in proc.stdout.splitlines() if x.startswith(DEFAULT_SCENARIO))
    assert 'EJECTION_CLOSING' in line


def test_unknown_scenario_is_a_usage_error_that_lists_the_names(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    proc = run_demo(tmp_path, '--scenario', 'set2_no_such_thing', '--out', str(out))
    assert proc.returncode == 2
    assert "unknown scenario 'set2_no_such_thing'" in proc.stderr
    listed = [line.strip() for line in proc.stderr.splitlines()[1:]]
    assert listed == list(CATALOGUE)
    assert not out.exists()


@pytest.mark.parametrize('args, message', [
    (['--rate', '0'], '--rate must be > 0'),
    (['--closed-loop', '--rate', '0'], '--rate must be > 0'),
    (['--closed-loop', '--scripted'], '--closed-loop and --scripted exclude each other'),
    (['--case', 'spring_0.93_0.20'], '--case applies to --closed-loop only'),
    (['--closed-loop', '--case', 'no_such_case'], "unknown case 'no_such_case'"),
    (['--duration', '3'], '--duration apply to --scripted only'),
    (['--scripted', '--duration', '-1'], '--duration must be > 0'),
])
def test_bad_options_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    proc = run_demo(tmp_path, *args, '--out', str(tmp_path / 'out'))
    assert proc.returncode == 2 and message in proc.stderr


@pytest.mark.ros
@pytest.mark.parametrize('mode, sig, ready', [
    ('mujoco', signal.SIGINT, '  playing '),
    ('mujoco', signal.SIGTERM, '  playing '),
    ('scripted', signal.SIGINT, ' script '),
    ('scripted', signal.SIGTERM, ' script '),
    ('closed_loop', signal.SIGINT, 'run 1 of 2'),
    ('closed_loop', signal.SIGTERM, 'run 1 of 2'),
])
def test_interrupted_demo_exits_0_without_traceback(tmp_path: Path, mode: str, sig: int,
                                                    ready: str) -> None:
    """Ctrl-C or SIGTERM while the bag plays (or the script runs) ends the demo cleanly."""
    args = ['--out', str(tmp_path / 'out')]
    if mode == 'scripted':
        args += ['--scripted', '--duration', '30']
    elif mode == 'closed_loop':
        args += ['--closed-loop', '--rate', '0.2']  # 5 s of wall time a run
    lines = []
    with running([sys.executable, '-m', 'grasp_state_monitor.cli.demo', *args],
                 env=_demo_env(tmp_path)) as proc:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if ready in line:
                break
        assert any(ready in line for line in lines), ''.join(lines)
        time.sleep(0.5)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, ''.join(lines) + out + err
    assert 'Traceback' not in err, err
    assert 'verdict: ' not in out and 'summary:' not in out  # stopped before the end


def test_scripted_demo_refuses_a_bad_parameter_file(tmp_path: Path) -> None:
    """A parameter file the node rejects: exit 1, naming the parameter, no traceback."""
    text = (REPO / 'config' / 'set2.yaml').read_text(encoding='utf-8')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(re.sub(r'(\n\s+l2: )[^\n]+', r'\g<1>-1.0', text, count=1), encoding='utf-8')
    assert bad.read_text(encoding='utf-8') != text
    proc = run_demo(tmp_path, '--scripted', '--config', str(bad), '--duration', '2')
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'l2' in proc.stderr
    assert 'Traceback' not in proc.stderr


def test_closed_loop_list_prints_the_cases(tmp_path: Path) -> None:
    from grasp_state_monitor.demo.closed_loop import CASES

    proc = run_demo(tmp_path, '--closed-loop', '--list')
    assert proc.returncode == 0, proc.stderr
    assert [line.split() for line in proc.stdout.splitlines()] == [
        [case.name, case.kind] for case in CASES]


@pytest.mark.ros
def test_closed_loop_demo_loses_the_object_without_the_guard_and_holds_it_with(
        tmp_path: Path) -> None:
    """MuJoCo, the monitor and the guard over DDS: the README's closed-loop demo."""
    out = tmp_path / 'out'
    proc = run_demo(tmp_path, '--closed-loop', '--out', str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr
    text = proc.stdout
    first, _, second = text.partition('run 2 of 2: with the guard (guard enabled: True)')
    assert 'run 1 of 2: without the guard (guard enabled: False)' in first and second
    assert 'DDS on 127.0.0.1 domain' in first
    # Run 1: the monitor warns, the disabled guard only says what it would do; lost.
    assert ('ERROR', 'EJECTION_CLOSING') in [c[1:] for c in changes(first)]
    # (the reason printed is that of the guard's latest tick: its ramp may have begun)
    assert re.search(r'guard +off +would ramp: \w+: lower Ta from 0.0[12]\d* to 0.007\d* N m',
                     first)
    assert re.search(r'guard +(ramp|hold) ', first) is None
    assert re.search(r'MuJoCo: EJECTION_CLOSING: the object is lost at t = 0\.5\d\d s', first)
    # Run 2: the guard lowers Ta at its rate limit; held.
    assert ('ERROR', 'EJECTION_CLOSING') in [c[1:] for c in changes(second)]
    # Both nodes on the simulated clock: the rate limit is 0.05 N m per simulated s.
    assert 'both on the simulated clock' in first
    assert re.search(r'guard +ramp +EJECTION_CLOSING: lower Ta from 0.0[12]\d* to 0.007\d* N m '
                     r'at 0.05 N m/s', second)
    # Run 2 starts from the monitor's NO_CONTACT (the object was taken away), not from run 1.
    assert changes(first)[-1][1:] == ('OK', 'NO_CONTACT'), text
    assert re.search(r'guard +hold +NO_CONTACT', second.partition('EJECTION_CLOSING')[0])
    # In lockstep: each sample waits for the monitor's report and the guard's tick. A wait
    # cut off by its wall-clock limit (a stall of the machine) is reported; it must stay rare.
    for total, waited in re.findall(r'note: of (\d+) samples, (\d+) waited the full', text):
        assert int(waited) <= int(total) // 100, text
    assert 'would ' not in second and 'regrasp' not in second
    held = re.search(r'MuJoCo: STABLE_EQUILIBRIUM: the object is held \(Ta = (0.00\d+) N m\)',
                     second)
    assert held and 0.006 < float(held.group(1)) < 0.009
    summary = text.partition('summary:')[2].splitlines()
    assert summary[1].strip().startswith('without the guard:  EJECTION_CLOSING (lost at t = ')
    assert summary[2].strip().startswith('with the guard:     STABLE_EQUILIBRIUM (held, Ta 0.02')
    reaction = re.search(r'first command (\d+) ms after it', summary[2])
    assert reaction and int(reaction.group(1)) < 200  # the loop closes over DDS in time
    assert f'figure: {out / "closed_loop.png"}' in text
    assert (out / 'closed_loop.png').read_bytes()[:8] == PNG_MAGIC
    values = read_parameters_file(out / 'closed_loop.yaml')
    assert values['finger.contact.shape'] == 'circle'
