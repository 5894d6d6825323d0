"""Many bags: the fleet table and figure, and the same results on a real Dask cluster."""

import csv
import functools
import json
from pathlib import Path
import tempfile

from grasp_state_monitor.bags import write_bag
from grasp_state_monitor.cli.replay import main as replay_main
from grasp_state_monitor.replay import fleet
from grasp_state_monitor.replay.fleet import FLEET_COLUMNS, fleet_rows, late_or_missing
from grasp_state_monitor.sim import CATALOGUE, simulate
import pytest

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'set2.yaml'
#: Bags of the set-2 finger (config/set2.yaml): an ejection, a convergence, a wrap.
SCENARIOS = ('set2_closing_ejection', 'set2_equilibrium', 'set2_two_contact')


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('fleet')
    paths = []
    for name in SCENARIOS:
        write_bag(simulate(CATALOGUE[name], rate=200.0).samples, root / name)
        paths.append(str(root / name))
    return paths


def replay(bags, out, *extra):
    return replay_main([*bags, '--config', str(CONFIG), '--out', str(out), '--no-progress',
                        *extra])


def tree(out):
    """Every file under ``out`` by relative path; summaries without their wall time."""
    files = {}
    for path in sorted(Path(out).rglob('*')):
        if not path.is_file():
            continue
        data = path.read_bytes()
        if path.name == 'summary.json':
            summary = json.loads(data)
            summary.pop('wall_time_s')
            data = json.dumps(summary, sort_keys=True).encode()
        files[str(path.relative_to(out))] = data
    return files


def read_fleet(out):
    with (Path(out) / 'fleet.csv').open(newline='') as fh:
        return list(csv.DictReader(fh))


def test_fleet_table_has_one_row_per_bag_and_finger(bags, tmp_path):
    assert replay(bags, tmp_path) == 0
    rows = read_fleet(tmp_path)
    assert tuple(rows[0]) == FLEET_COLUMNS
    assert [(Path(r['bag']).name, r['finger']) for r in rows] == [(n, 'finger') for n in SCENARIOS]
    eject, converge, wrap = rows
    assert eject['predicted_outcome'] == 'EJECTION_CLOSING'
    lead = float(eject['contact_loss_s']) - float(eject['first_warning_s'])
    assert float(eject['lead_time_s']) == pytest.approx(lead)
    assert float(eject['lead_time_s']) > 0.1
    assert int(eject['error_reports']) > 0
    assert converge['predicted_outcome'] == 'STABLE_EQUILIBRIUM'
    assert wrap['predicted_outcome'] == 'STABLE_TWO_CONTACT'
    for row in (converge, wrap):
        assert row['first_warning_s'] == row['lead_time_s'] == row['error'] == ''
        assert late_or_missing(row) is None
    for row in rows:
        summary = json.loads((Path(tmp_path) / Path(row['bag']).name / 'summary.json')
                             .read_text())['fingers']['finger']
        counts = {level: int(row[f'{level.lower()}_reports']) for level in summary['level_counts']}
        assert counts == summary['level_counts']
        assert int(row['messages']) > 0
    assert (tmp_path / 'fleet.png').stat().st_size > 10_000


def test_late_and_missing_warnings_are_named():
    results = [
        {'bag': 'a', 'messages': 5, 'error': None, 'fingers': {'f': {
            'predicted_outcome': 'EJECTION_CLOSING', 'first_warning_s': None,
            'contact_loss_s': 2.0, 'lead_time_s': None, 'level_counts': {'OK': 3}}}},
        {'bag': 'b', 'messages': 5, 'error': None, 'fingers': {'f': {
            'predicted_outcome': 'EJECTION_CLOSING', 'first_warning_s': 2.5,
            'contact_loss_s': 2.0, 'lead_time_s': -0.5, 'level_counts': {'ERROR': 1}}}},
        {'bag': 'c', 'messages': 0, 'error': 'c: cannot open', 'fingers': {}},
    ]
    rows = list(fleet_rows(results))
    assert [late_or_missing(r) for r in rows] == ['missing', 'late', None]
    assert rows[0]['ok_reports'] == '3' and rows[0]['error_reports'] == '0'
    assert rows[2]['finger'] == '' and rows[2]['error'] == 'c: cannot open'


def test_unreadable_bag_is_a_fleet_row_with_its_error(bags, tmp_path):
    missing = str(tmp_path / 'no_such_bag')
    assert replay([bags[0], missing], tmp_path / 'out', '--no-report') == 1
    rows = read_fleet(tmp_path / 'out')
    assert [r['bag'] for r in rows] == [bags[0], missing]
    assert rows[0]['error'] == ''
    assert 'no_such_bag' in rows[1]['error']
    assert rows[1]['finger'] == '' and rows[1]['predicted_outcome'] == ''   # not read at all


@pytest.mark.parametrize('jobs', ['1', '2'])
def test_a_bag_that_does_not_exist_gets_no_directory(bags, tmp_path, capsys, jobs):
    missing = str(tmp_path / 'no_such_bag')
    assert replay([bags[0], missing], tmp_path / 'out', '--no-report', '--jobs', jobs) == 1
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert f'{missing}: not read, nothing written' in out
    assert out[-1].startswith('2 bags (1 not read), ')
    assert f'grasp-state-replay: error: {missing}: no such bag' in captured.err.splitlines()
    assert sorted(p.name for p in (tmp_path / 'out').iterdir()) == [
        'fleet.csv', Path(bags[0]).name]


def test_a_replay_of_bags_that_do_not_exist_creates_nothing(tmp_path, capsys):
    missing = [str(tmp_path / 'no_such_bag'), str(tmp_path / 'nor_this_one')]
    out = tmp_path / 'new' / 'out'
    assert replay(missing, out) == 1
    captured = capsys.readouterr()
    assert captured.out.splitlines() == [f'{missing[0]}: not read, nothing written',
                                         f'{missing[1]}: not read, nothing written',
                                         '2 bags (2 not read), 0 grasps: none lost; 0 false '
                                         'alarms']
    assert [f'grasp-state-replay: error: {m}: no such bag' for m in missing] == \
        captured.err.splitlines()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """Give this test, and the processes it starts, a temporary directory of their own.

    So that the scratch directories it counts are its tasks', not those of a replay that
    runs beside it on the machine.
    """
    scratch = tmp_path / 'scratch'
    scratch.mkdir()
    monkeypatch.setenv('TMPDIR', str(scratch))
    monkeypatch.setattr(tempfile, 'tempdir', None)    # gettempdir() reads TMPDIR again
    return scratch


def test_local_jobs_give_the_serial_results(bags, tmp_path, private_tmp):
    assert replay(bags, tmp_path / 'serial') == 0
    before = scratch_dirs()
    assert replay(bags, tmp_path / 'pool', '--jobs', '2') == 0
    assert tree(tmp_path / 'pool') == tree(tmp_path / 'serial')
    assert scratch_dirs() <= before


def test_jobs_beyond_the_cpus_are_lowered_to_them_with_a_note(
        bags, tmp_path, capsys, private_tmp):
    from grasp_state_monitor.cli.jobs import usable_cpus

    assert replay(bags, tmp_path / 'serial', '--no-report') == 0
    capsys.readouterr()
    assert replay(bags, tmp_path / 'pool', '--jobs', '99', '--no-report') == 0
    cpus = usable_cpus()
    assert (f'grasp-state-replay: note: --jobs 99: this machine has {cpus} usable CPUs: '
            f'{cpus} processes run') in capsys.readouterr().err.splitlines()
    assert tree(tmp_path / 'pool') == tree(tmp_path / 'serial')


def scratch_dirs():
    """Return the replay tasks' scratch directories left in the temporary directory."""
    return set(Path(tempfile.gettempdir()).glob('grasp-state-replay-*'))


@pytest.mark.slow
def test_dask_cluster_gives_the_local_results(bags, tmp_path, monkeypatch, private_tmp):
    """The files come back from the workers in parts (of 1 kB here), scratch removed."""
    distributed = pytest.importorskip('distributed')
    assert replay(bags, tmp_path / 'local') == 0
    before = scratch_dirs()
    monkeypatch.setattr(fleet, 'PART_BYTES', 1000)
    # Scheduler, workers and their http servers on loopback only, ports chosen by the OS.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host='127.0.0.1',
                                  dashboard_address='127.0.0.1:0', processes=True) as cluster:
        address = cluster.scheduler_address
        assert address.startswith('tcp://127.0.0.1:')
        assert replay(bags, tmp_path / 'dask', '--scheduler', address) == 0
    files = tree(tmp_path / 'dask')
    assert files == tree(tmp_path / 'local')
    assert max(len(data) for data in files.values()) > 10 * 1000     # several parts each
    assert scratch_dirs() <= before


def test_unreachable_scheduler_is_a_usage_error(bags, tmp_path, capsys):
    pytest.importorskip('distributed')
    assert replay(bags[:1], tmp_path, '--scheduler', 'tcp://127.0.0.1:9',
                  '--scheduler-timeout', '1') == 2
    err = capsys.readouterr().err
    assert '--scheduler tcp://127.0.0.1:9' in err and 'cannot connect' in err


def test_the_collector_is_paused_in_its_block_and_restored_as_it_was():
    import gc

    was = gc.isenabled()
    try:
        for before in (True, False):
            (gc.enable if before else gc.disable)()
            with pytest.raises(RuntimeError), fleet.collector_paused():
                assert not gc.isenabled()
                raise RuntimeError('the block fails')
            assert gc.isenabled() is before
    finally:
        (gc.enable if was else gc.disable)()


def test_a_configuration_is_built_once_then_frozen_out_of_the_collectors_way(tmp_path):
    import gc

    fleet._CONFIGURED.clear()
    gc.unfreeze()
    assert gc.get_freeze_count() == 0
    first = fleet.configured(str(CONFIG), {}, {})
    frozen = gc.get_freeze_count()
    assert frozen > 1000 and gc.isenabled()
    assert fleet.configured(str(CONFIG), {}, {}) is first
    assert gc.get_freeze_count() == frozen       # nothing built: nothing more frozen
    for k in range(fleet._KEPT_CONFIGURATIONS - 1):
        fleet.configured(str(CONFIG), {'contact_timeout': 0.05 + 0.01 * k}, {})
    assert len(fleet._CONFIGURED) == fleet._KEPT_CONFIGURATIONS
    other = fleet.configured(str(CONFIG), {'contact_timeout': 0.2}, {})
    # the configurations kept were dropped and given back to the collector first
    assert list(fleet._CONFIGURED.values()) == [other]
    assert fleet._CONFIGURED and gc.get_freeze_count() > 0
    assert fleet.configured(str(CONFIG), {}, {}) is not first


@pytest.mark.slow
def test_files_on_a_worker_that_does_not_answer_are_an_error_not_a_hang(tmp_path):
    """A bag whose worker has left: WorkerLostError, not an endless wait; no file cut short."""
    distributed = pytest.importorskip('distributed')
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host='127.0.0.1',
                                  dashboard_address='127.0.0.1:0', processes=True) as cluster, \
            distributed.Client(cluster) as client:
        def pinned(worker):   # as grasp-state-replay --scheduler pins its fetches
            return functools.partial(client.submit, workers=[worker],
                                     allow_other_workers=False, pure=False, priority=1)

        gone = fleet.BagFiles('another-host', 'tcp://127.0.0.1:9', str(tmp_path / 'scratch'),
                              {'timeline.csv': 10})

        def alive(worker):   # as grasp-state-replay --scheduler asks the scheduler
            return worker in client.scheduler_info().get('workers', {})

        with pytest.raises(fleet.WorkerLostError) as info:
            fleet.fetch_bag_files(gone, tmp_path / 'out', pinned, alive, poll_s=0.2)
        assert 'tcp://127.0.0.1:9 that replayed it has left the cluster' in str(info.value)
        assert not (tmp_path / 'out' / 'timeline.csv').exists()


def test_jobs_and_a_scheduler_exclude_each_other(bags, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        replay(bags[:1], tmp_path, '--scheduler', 'tcp://127.0.0.1:9', '--jobs', '2')
    assert info.value.code == 2
    assert '--jobs and --scheduler exclude each other' in capsys.readouterr().err


def test_ctrl_c_while_a_report_is_drawn_stops_the_fleet(bags, tmp_path):
    """Ctrl-C in matplotlib (which would turn it into a ValueError) stops the command."""
    from interrupts import interrupted_while_drawing

    out = tmp_path / 'out'
    run = interrupted_while_drawing('write_report', 'grasp_state_monitor.cli.replay', [
        *bags[:2], '--config', CONFIG, '--out', out, '--report', 'all', '--no-progress'])
    assert run.returncode == 130, run.stdout + run.stderr
    assert run.stderr.splitlines() == [
        f"grasp-state-replay: interrupted: 0 of 2 bags done, in {out / 'fleet.csv'}"]
    assert read_fleet(out) == []
    assert not (out / Path(bags[1]).name).exists()   # the fleet stopped at the first bag


def test_ctrl_c_while_the_fleet_figure_is_drawn_keeps_the_table(bags, tmp_path):
    from interrupts import interrupted_while_drawing

    out = tmp_path / 'out'
    run = interrupted_while_drawing('write_fleet_figure', 'grasp_state_monitor.cli.replay', [
        *bags[:2], '--config', CONFIG, '--out', out, '--no-progress'])
    assert run.returncode == 130, run.stdout + run.stderr
    assert run.stderr.splitlines() == [
        f"grasp-state-replay: interrupted: 2 of 2 bags done, in {out / 'fleet.csv'}"]
    assert [Path(r['bag']).name for r in read_fleet(out)] == [Path(b).name for b in bags[:2]]
