"""grasp-state-design: parsing, evaluation, the search on every engine, the files it writes."""

import csv
import json
import math
from pathlib import Path

from grasp_state_monitor.cli.design import main, PROG
from grasp_state_monitor.design import DesignError
from grasp_state_monitor.design.engines import engine
from grasp_state_monitor.design.evaluate import DesignProblem, evaluate
from grasp_state_monitor.design.outputs import best_document, design_columns
from grasp_state_monitor.design.search import run_search
from grasp_state_monitor.design.space import (
    MEASURES,
    parse_constraint,
    parse_region,
    parse_variable,
)
from grasp_state_monitor.replay.bag_replay import load_config
from grasp_state_monitor.supervision import parameters
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SET2 = ROOT / 'config' / 'set2.yaml'
TENDON = ROOT / 'config' / 'tendon_spring.yaml'
#: Table 1 set 2 within +-50 % (the issue's search), as --vary options.
SET2_VARY = ['model.transmission.a=0.3333:1.0', 'model.transmission.b=0.5:1.5',
             'model.transmission.c=0.1667:0.5', 'model.transmission.psi=0.7854:2.3562']
#: A small grid keeps a search of a few dozen designs to seconds.
FAST = ['--grid', '48', '--no-progress']


def set2_problem(constraints=(), steps=48):
    given = parameters.read_parameters_file(SET2)
    variables = tuple(parse_variable(v, 'finger') for v in SET2_VARY)
    return DesignProblem(given, 'finger', variables, tuple(constraints), steps)


def design(tmp_path, *args, config=SET2, vary=SET2_VARY, out='out'):
    argv = ['--config', str(config), '--out', str(tmp_path / out), *FAST, *args]
    for v in vary:
        argv += ['--vary', v]
    return main(argv)


def read_csv(path):
    with open(path, newline='', encoding='utf-8') as fh:
        return list(csv.DictReader(fh))


# -- parsing ---------------------------------------------------------------------------------

@pytest.mark.parametrize(('text', 'match'), [
    ('model.transmission.q=0:1', r'--vary model.transmission.q=0:1: unknown parameter '
                                 r'\(did you mean model.transmission.[abc]\?\)'),
    ('model.transmission.a=1:0.5', 'LO must be < HI'),
    ('model.transmission.a=x:1', "'x' is not a number"),
    ('model.transmission.a=0:nan', 'finite'),
    ('model.transmission.a', 'expected PARAM=LO:HI'),
    ('model.transmission.a=-1:1', r'model.transmission.a: must be > 0 \(got -1\)'),
    ('model.transmission.type=0:1', 'is a string parameter'),
    ('model.transmission.branch=-1:1', 'integer parameter'),
    ('joints.proximal=0:1', 'not a numeric model parameter'),
])
def test_bad_variables_name_the_option(text, match):
    with pytest.raises(DesignError, match=match) as info:
        parse_variable(text, 'finger')
    assert str(info.value).startswith('--vary ')


@pytest.mark.parametrize(('text', 'match'), [
    ('angle>=3', "unknown name 'angle'"), ('R=0', 'expected NAME>=VALUE'),
    ('transmission_angle>=thirty', 'expected NAME>=VALUE'),
    ('stable_share>=30deg', 'stable_share is not an angle')])
def test_bad_constraints_name_the_option(text, match):
    with pytest.raises(DesignError, match=f'--constraint .*{match}'):
        parse_constraint(text)


def test_constraints_bound_their_measure():
    low_r = parse_constraint('R>=-0.4')
    assert (low_r.measure, low_r.lower) == ('R_min', True)
    assert low_r.violation({'R_min': -0.5}) == pytest.approx(0.1)
    assert low_r.violation({'R_min': -0.3}) == 0.0
    angle = parse_constraint('transmission_angle >= 30 deg')
    assert angle.bound == pytest.approx(math.pi / 6)
    assert angle.violation({'transmission_angle': None}) == math.inf


@pytest.mark.parametrize(('text', 'match'), [('0.5:1', 'expected'), ('0.5:1.5,0:1', '<= 1'),
                                             ('0.5:1,1:0', 'lower bound')])
def test_bad_regions_name_the_option(text, match):
    with pytest.raises(DesignError, match=f'--region {text}: .*{match}'):
        parse_region(text, '--region')


# -- one design ------------------------------------------------------------------------------

def test_a_design_that_does_not_assemble_is_infeasible_with_its_reason():
    problem = set2_problem()
    record = evaluate(problem, (0.34, 0.5, 0.5, 1.5708))  # a + b < |O P2| somewhere
    assert not record['feasible']
    assert record['reason'].startswith('finger.model.transmission: linkage cannot be '
                                       'assembled at theta2 = ')
    assert all(v is None for v in record['measures'].values())


def test_a_broken_constraint_is_the_reason_and_its_measure_is_kept():
    problem = set2_problem([parse_constraint('transmission_angle>=40deg'),
                            parse_constraint('R>=-0.45')])
    record = evaluate(problem, (2 / 3, 1.0, 1 / 3, math.pi / 2))  # set 2 itself
    m = record['measures']
    assert not record['feasible']
    assert m['transmission_angle'] == pytest.approx(0.5054, abs=1e-3)  # 29.0 deg
    assert m['R_min'] == pytest.approx(-0.5024, abs=1e-3)
    assert record['reason'] == ('transmission_angle>=40deg broken (transmission_angle = '
                                f"{m['transmission_angle']:.6g}); R>=-0.45 broken (R_min = "
                                f"{m['R_min']:.6g})")
    assert record['violation'] == pytest.approx(
        (math.radians(40) - m['transmission_angle']) + (-0.45 - m['R_min']))


def test_set2_measures_against_its_plane():
    record = evaluate(set2_problem(steps=200), (2 / 3, 1.0, 1 / 3, math.pi / 2))
    m = record['measures']
    assert record['feasible'] and record['reason'] == ''
    assert m['stable_share'] == pytest.approx(1 - 0.0479, abs=1e-4)  # Fig. 10's region 2
    assert m['ejection_margin'] == 0.0
    assert 0.0 < m['positive_share'] < 1.0
    assert m['R_max'] == pytest.approx(-0.25, abs=1e-6)


# -- the search --------------------------------------------------------------------------------

def search_records(problem, budget=24, seed=2, **engine_args):
    with engine(problem, **engine_args) as mapper:
        result = run_search(problem.variables, ('stable_share', 'positive_share'), budget,
                            seed, (2 / 3, 1.0, 1 / 3, math.pi / 2), mapper)
    return result


def test_the_search_is_reproducible_and_keeps_the_budget():
    problem = set2_problem()
    first, again = search_records(problem), search_records(problem)
    assert len(first.records) == 24
    assert first.records == again.records
    assert [r['design'] for r in first.records] == list(range(24))
    assert first.records[0]['parameters']['model.transmission.a'] == pytest.approx(2 / 3)
    other = search_records(problem, seed=3)
    assert other.records[1]['parameters'] != first.records[1]['parameters']
    # Sect. 3.2 over every design the search tried.
    assert max(r['measures']['positive_share'] or 0.0 for r in first.records) < 1.0


@pytest.mark.slow
def test_jobs_and_a_dask_cluster_give_the_same_designs_for_a_seed():
    distributed = pytest.importorskip('distributed')
    problem = set2_problem()
    local = search_records(problem)
    pooled = search_records(problem, jobs=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host='127.0.0.1',
                                  dashboard_address='127.0.0.1:0', processes=True) as cluster:
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        dask = search_records(problem, scheduler=cluster.scheduler_address)
    assert pooled.records == local.records
    assert dask.records == local.records
    assert (pooled.best, pooled.front) == (local.best, local.front) == (dask.best, dask.front)


def test_budget_below_one_is_refused():
    with pytest.raises(DesignError, match=r'--budget: must be >= 1 \(got 0\)'):
        search_records(set2_problem(), budget=0)


# -- the command line --------------------------------------------------------------------------

def test_jobs_beyond_the_cpus_are_lowered_to_them_with_a_note(tmp_path, capsys):
    from grasp_state_monitor.cli.jobs import usable_cpus

    assert design(tmp_path, '--budget', '4', '--jobs', '99') == 0
    cpus = usable_cpus()
    assert (f'{PROG}: note: --jobs 99: this machine has {cpus} usable CPUs: {cpus} processes '
            'run') in capsys.readouterr().err.splitlines()
    assert len(read_csv(tmp_path / 'out' / 'designs.csv')) == 4


def test_set2_search_writes_every_file(tmp_path, capsys):
    assert design(tmp_path, '--objective', 'stable', '--objective', 'transmission_angle',
                  '--budget', '30', '--seed', '1', '--region', '0:0.7,0:1.5708') == 0
    out = tmp_path / 'out'
    assert sorted(p.name for p in out.iterdir()) == [
        'best.yaml', 'design.png', 'designs.csv', 'front.csv', 'summary.json']
    rows = read_csv(out / 'designs.csv')
    assert list(rows[0]) == design_columns([parse_variable(v, 'finger') for v in SET2_VARY])
    assert len(rows) == 30
    summary = json.loads((out / 'summary.json').read_text())
    assert (summary['budget'], summary['seed']) == (30, 1)
    assert set(MEASURES) <= set(summary['baseline'])
    assert set(MEASURES) | {'parameters'} <= set(summary['best'])
    assert summary['best']['stable_share'] > summary['baseline']['stable_share']
    best_row = rows[summary['best']['design']]
    assert float(best_row['stable_share']) == summary['best']['stable_share']
    front = read_csv(out / 'front.csv')
    assert best_row in front
    assert all(r['feasible'] == 'true' for r in front)
    assert (out / 'design.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'EJECTION_CLOSING' in capsys.readouterr().out


def test_best_yaml_is_a_node_parameter_file_of_the_best_design(tmp_path):
    assert design(tmp_path, '--budget', '12', '--seed', '4') == 0
    out = tmp_path / 'out'
    summary = json.loads((out / 'summary.json').read_text())
    best = parameters.config_from_files([out / 'best.yaml'])
    base = parameters.config_from_files([SET2])
    values, base_values = best.values, base.values
    for name, value in summary['best']['parameters'].items():
        assert values[f'finger.{name}'] == value
    changed = {k for k in values if values[k] != base_values[k]}
    assert changed <= {f'finger.{name}' for name in summary['best']['parameters']}
    # The replay reads it as the node does.
    replay = load_config(str(out / 'best.yaml'), {})
    assert replay.monitor.fingers[0].finger == best.monitor.fingers[0].finger


def test_a_tendon_finger_with_a_spring_is_searched_by_r2_and_the_spring(tmp_path):
    vary = ['model.transmission.r2=0.4:1.0', 'model.spring.stiffness=0:0.3',
            'model.spring.rest_angle=-1:1.5']
    assert design(tmp_path, '--budget', '20', '--objective', 'stable', '--objective',
                  'f2_mean', config=TENDON, vary=vary) == 0
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['baseline']['transmission_angle'] is None  # a tendon has no linkage
    assert summary['best']['stable_share'] > summary['baseline']['stable_share']


@pytest.mark.parametrize(('args', 'vary', 'message'), [
    (['--budget', '0'], SET2_VARY, '--budget: must be >= 1 (got 0)'),
    ([], ['model.transmission.zz=0:1'], '--vary model.transmission.zz=0:1: unknown parameter'),
    ([], ['model.transmission.a=1:0.5'], '--vary model.transmission.a=1:0.5: LO must be < HI'),
    ([], ['model.transmission.r1=0.5:2'], '--vary model.transmission.r1: this finger does '
                                          'not read it'),
    ([], SET2_VARY * 2, 'given twice'),
    (['--finger', 'left'], SET2_VARY, "--finger: unknown finger 'left'"),
    (['--objective', 'weighted'], SET2_VARY, '--objective weighted: needs --contacts'),
    (['--constraint', 'R=1'], SET2_VARY, '--constraint R=1: expected NAME>=VALUE'),
    (['--grid', '1'], SET2_VARY, '--grid: must lie in [2, 1000]'),
    (['--contacts', '0:2,0:1'], SET2_VARY, '--contacts 0:2,0:1: k2/l2 bounds'),
])
def test_bad_input_is_a_usage_error_naming_the_option(tmp_path, capsys, args, vary, message):
    assert design(tmp_path, *args, vary=vary) == 2
    err = capsys.readouterr().err
    assert err.startswith(f'{PROG}: error: ')
    assert message in err
    assert not (tmp_path / 'out').exists()


def test_a_tendon_objective_without_a_linkage_is_refused(tmp_path, capsys):
    assert design(tmp_path, '--objective', 'transmission_angle', config=TENDON,
                  vary=['model.transmission.r2=0.4:1.0']) == 2
    assert '--objective transmission_angle: undefined for this finger' in capsys.readouterr().err


def test_an_empty_feasible_set_is_reported_and_every_design_recorded(tmp_path, capsys):
    assert design(tmp_path, '--budget', '10', '--constraint', 'stable_share>=1.5') == 1
    err = capsys.readouterr().err
    assert 'no feasible design among 10' in err and '--constraint' in err
    out = tmp_path / 'out'
    rows = read_csv(out / 'designs.csv')
    assert len(rows) == 10 and all(r['feasible'] == 'false' for r in rows)
    assert all(r['reason'] for r in rows)
    assert json.loads((out / 'summary.json').read_text())['best'] is None
    assert not (out / 'best.yaml').exists()


def test_weighted_stable_share_from_a_contact_table(tmp_path):
    table = tmp_path / 'contacts.csv'
    # Contacts only near the fingertip at small theta2, where set 2 ejects.
    table.write_text('k2_over_l2,theta2_rad,weight\n0.95,0.1,1\n0.9,0.2,1\n0.3,1.0,2\n')
    assert design(tmp_path, '--budget', '10', '--objective', 'weighted', '--contacts',
                  str(table)) == 0
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['baseline']['weighted_stable_share'] == pytest.approx(0.5)
    assert summary['best']['weighted_stable_share'] == 1.0


def test_a_planar_finger_is_searched_by_its_crank_pivot(tmp_path):
    config = ROOT / 'config' / 'robotiq_2f85.yaml'
    vary = ['model.transmission.pivot_x=0.004:0.009', 'model.transmission.c=0.016:0.022']
    assert design(tmp_path, '--budget', '6', '--grid', '30', '--theta1-slices', '1',
                  '--objective', 'stable', '--objective', 'transmission_angle',
                  config=config, vary=vary) == 0
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary['finger'] == 'right'
    assert 0.0 < summary['baseline']['transmission_angle'] < math.pi / 2
    best = parameters.config_from_files([tmp_path / 'out' / 'best.yaml']).monitor.fingers[0]
    pivot = summary['best']['parameters']['model.transmission.pivot_x']
    assert best.planar is not None
    assert best.planar.transmission.pivot_x == pytest.approx(pivot)


def test_best_document_writes_into_dotted_keys_and_the_last_section(tmp_path):
    base = tmp_path / 'base.yaml'
    base.write_text(SET2.read_text() + '/**:\n  ros__parameters:\n'
                    '    finger.model.transmission.a: 0.7\n    finger.model:\n'
                    '      transmission.b: 1.1\n')
    path = tmp_path / 'best.yaml'
    document = best_document(base, {'finger.model.transmission.a': 0.9,
                                    'finger.model.transmission.b': 1.2,
                                    'finger.model.spring.stiffness': 0.01})
    params = document['/**']['ros__parameters']
    assert params['finger.model.transmission.a'] == 0.9
    assert params['finger.model']['transmission.b'] == 1.2
    assert params['finger.model']['spring']['stiffness'] == 0.01
    path.write_text(yaml.safe_dump(document, sort_keys=False))  # as write_best_yaml
    values = parameters.config_from_files([path]).values
    assert values['finger.model.transmission.a'] == 0.9
    assert values['finger.model.transmission.b'] == 1.2
    assert values['finger.model.spring.stiffness'] == 0.01


def test_a_run_without_a_feasible_design_removes_an_earlier_best_yaml(tmp_path, capsys):
    """The directory then holds this run's files only: no best design of another search."""
    assert design(tmp_path, '--budget', '3') == 0
    assert (tmp_path / 'out' / 'best.yaml').exists()
    assert design(tmp_path, '--budget', '3', '--constraint', 'stable_share>=1.5') == 1
    assert not (tmp_path / 'out' / 'best.yaml').exists()


def test_an_out_that_cannot_hold_the_files_is_refused_before_the_search(tmp_path, capsys):
    (tmp_path / 'a_file').write_text('x')
    assert design(tmp_path, '--budget', '200', out='a_file') == 2
    err = capsys.readouterr().err
    assert f'--out: {tmp_path / "a_file"}: it exists and is not a directory' in err
    (tmp_path / 'out' / 'designs.csv').mkdir(parents=True)
    assert design(tmp_path, '--budget', '200') == 2
    assert 'designs.csv: is a directory, where an output file goes' in capsys.readouterr().err


def test_an_interrupted_search_keeps_the_generations_evaluated():
    """Ctrl-C during a generation: the search returns those before it, flagged."""
    problem = set2_problem(steps=20)
    calls = []

    def mapper(batch, tick):
        calls.append(len(batch))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return [evaluate(problem, x) for x in batch]

    start = [0.6667, 1.0, 0.3333, 1.5708]
    result = run_search(problem.variables, ['stable_share'], 30, 0, start, mapper)
    assert result.interrupted
    assert len(result.records) == calls[0] == 10
    assert result.best is not None and result.best < 10


def test_ctrl_c_while_design_png_is_drawn_stops_the_command(tmp_path):
    """Ctrl-C in matplotlib (which would turn it into a ValueError) stops the command."""
    from interrupts import interrupted_while_drawing

    out = tmp_path / 'out'
    run = interrupted_while_drawing('write_design_figure', 'grasp_state_monitor.cli.design', [
        '--config', SET2, '--out', out, *FAST, '--budget', '4', '--vary', SET2_VARY[0]])
    assert run.returncode == 130, run.stdout + run.stderr
    assert run.stderr.splitlines() == [
        f'{PROG}: interrupted before the files of {out} were all written']
    assert (out / 'design.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'   # drawn whole


def test_a_variable_that_no_measure_reads_is_warned_of(tmp_path, capsys):
    """The spring's stiffness limits bound the advice: no plane, no measure changes."""
    assert design(tmp_path, '--budget', '4', vary=['model.spring.stiffness_max=0:10']) == 0
    share = json.loads((tmp_path / 'out' / 'summary.json').read_text())['baseline']
    assert capsys.readouterr().err.splitlines() == [
        f'{PROG}: warning: --vary model.spring.stiffness_max=0:10: no measure of the search '
        f"reads it (stable_share = {share['stable_share']:.4g} from 0 to 10): the search "
        'cannot choose it']


def test_bounds_that_fight_a_fixed_parameter_are_warned_of(tmp_path, capsys):
    """set2.yaml fixes the stiffness at 0: a stiffness_min above it is refused by the node."""
    assert design(tmp_path, '--budget', '4', vary=['model.spring.stiffness_min=0:10']) == 0
    assert capsys.readouterr().err.splitlines() == [
        f'{PROG}: warning: --vary model.spring.stiffness_min=0:10: the bounds fight a parameter '
        f'fixed in {SET2}: at model.spring.stiffness_min = 10 the node refuses the design '
        '(finger.model.spring.stiffness: must lie within [stiffness_min, stiffness_max] (got 0 '
        'outside [10, 0])); designs toward that bound are infeasible']


@pytest.mark.parametrize('vary', [SET2_VARY,
                                  ['model.spring.stiffness=0:1', 'model.spring.rest_angle=-1:1'],
                                  ['model.transmission.a=0.001:100']])
def test_variables_the_search_can_choose_are_not_warned_of(tmp_path, capsys, vary):
    """A rest angle acts once the stiffness varies; a linkage the search can avoid."""
    assert design(tmp_path, '--budget', '4', vary=vary) == 0
    assert 'warning' not in capsys.readouterr().err
