"""A design job from the command line's values: checked, run and written.

:func:`prepare` reads the base file with the node's reader, picks the finger, parses the
variables, objectives, constraints and contact distribution
(:mod:`~grasp_state_monitor.design.space`), checks that the finger reads every variable
and that every objective and constraint is defined for it, and measures the baseline.
:func:`write_outputs` writes the files of :mod:`~grasp_state_monitor.design.outputs` and
``design.png``. Every refusal is a
:class:`~grasp_state_monitor.design.space.DesignError` (or the parameter file's
:class:`~grasp_state_monitor.supervision.parameters.ParameterError`) naming the option.

It also warns (:attr:`DesignJob.warnings`, naming the variable) of a variable that the
search cannot choose, as far as a few designs show: one that no measure of the search
(objectives, constraints) changes with, over its bounds, with the other variables at their
base values and at the middle of their bounds (a limit of the advice, such as
``model.actuator.torque_max``, shapes no plane); and of a bound that fights a parameter the
file fixes: the node refuses the design there whatever those other variables, by a rule
that names a parameter (``model.spring.stiffness_min`` above a fixed stiffness, a torque
outside fixed limits), so the designs toward it are infeasible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import json
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.design import outputs
from grasp_state_monitor.design.evaluate import (
    DesignProblem,
    evaluate,
    finger_settings,
    measure,
)
from grasp_state_monitor.design.planes import outcome_fractions, PlaneSample
from grasp_state_monitor.design.search import SearchResult
from grasp_state_monitor.design.space import (
    contacts_spec,
    DesignError,
    parse_constraint,
    parse_objectives,
    parse_region,
    parse_variable,
    Variable,
)
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import FingerSettings

__all__ = ['DesignJob', 'prepare', 'write_outputs']


@dataclass(frozen=True)
class DesignJob:
    """A checked design job.

    Attributes:
        config: The base parameter file.
        problem: What every evaluation shares.
        objectives: Keys of the measures maximised, the primary first.
        budget: Designs to evaluate.
        seed: Search seed.
        start: The base file's value of each variable.
        baseline: The base design's record, with its plane's outcome ``fractions``.
        warnings: What the checks found doubtful in the variables (module docstring).
    """

    config: str
    problem: DesignProblem
    objectives: tuple[str, ...]
    budget: int
    seed: int
    start: tuple[float, ...]
    baseline: dict[str, Any]
    warnings: tuple[str, ...] = ()


def _finger_name(config: parameters.NodeConfig, finger: str | None) -> str:
    names = config.fingers
    if finger is None:
        if len(names) > 1:
            raise DesignError(f"--finger: the file declares several fingers ({', '.join(names)})"
                              '; name the one to design')
        return names[0]
    if finger not in names:
        raise DesignError(f'--finger: unknown finger {finger!r} (the file declares: '
                          f"{', '.join(names)})")
    return finger


def _description(settings: FingerSettings) -> str:
    """Return what a finger's design depends on (its models and contact), as canonical text."""
    return json.dumps([settings.finger.to_mapping(), settings.shape.to_mapping(),
                       None if settings.planar is None else settings.planar.to_mapping()],
                      sort_keys=True, default=str)


def _at(values: Sequence[float], index: int, value: float) -> list[float]:
    """Return ``values`` with the ``index``-th one replaced by ``value``."""
    out = list(values)
    out[index] = value
    return out


def _middle(variable: Variable) -> float:
    return 0.5 * (variable.low + variable.high)


def _check_read(problem: DesignProblem, variable: Variable, start: Sequence[float]) -> None:
    """Refuse a variable the finger does not read: its bounds build the same finger."""
    index = problem.variables.index(variable)
    seen = set()
    for value in (variable.low, variable.high, _middle(variable)):
        try:
            seen.add(_description(finger_settings(problem.overrides(_at(start, index, value)),
                                                  problem.finger)))
        except parameters.ParameterError:
            return
    if len(seen) == 1:
        raise DesignError(f'--vary {variable.name}: this finger does not read it (a '
                          'parameter of another transmission type or finger kind)')


def _contexts(problem: DesignProblem, start: Sequence[float]) -> list[list[float]]:
    """Return the designs a variable is checked from: the base, and the bounds' middles."""
    middles = [_middle(v) for v in problem.variables]
    return [list(start)] + ([middles] if len(middles) > 1 else [])


def _refusal(problem: DesignProblem, values: Sequence[float]) -> parameters.ParameterError | None:
    """Return why the node refuses the design ``values``, None if it builds the finger."""
    try:
        finger_settings(problem.overrides(values), problem.finger)
    except parameters.ParameterError as exc:
        return exc
    return None


def _fought_bounds(problem: DesignProblem, variable: Variable, start: Sequence[float],
                   config: str) -> list[str]:
    """Warn of a bound the node refuses in every context by a rule naming a parameter.

    A rule of the linkage's geometry (it does not assemble) names no parameter: finding the
    designs that assemble is the search's work.
    """
    index = problem.variables.index(variable)
    named = {spec.name for spec in parameters.finger_specs(problem.finger)}
    out = []
    for bound in (variable.low, variable.high):
        refusals = [_refusal(problem, _at(x, index, bound)) for x in _contexts(problem, start)]
        first = refusals[0]
        if (first is not None and first.name in named
                and all(r is not None for r in refusals)):
            out.append(f'--vary {variable.name}={variable.low:g}:{variable.high:g}: the bounds '
                       f'fight a parameter fixed in {config}: at {variable.name} = {bound:g} '
                       f'the node refuses the design ({first}); designs toward that bound '
                       'are infeasible')
    return out


def _unmeasured(problem: DesignProblem, variable: Variable, start: Sequence[float],
                baseline: dict[str, Any], keys: Sequence[str]) -> list[str]:
    """Warn of a variable that no measure of the search (``keys``) changes with.

    Measured at its bounds and at its value in each context (:func:`_contexts`: its base
    value, then the middle of its bounds, only if the first shows no change), among the
    designs the node builds.
    """
    index = problem.variables.index(variable)
    same: tuple[Any, ...] | None = None
    for k, context in enumerate(_contexts(problem, start)):
        values = sorted({context[index], variable.low, variable.high})
        records = [baseline if k == 0 and x == start[index]
                   else evaluate(problem, _at(context, index, x)) for x in values]
        built = [tuple(r['measures'][key] for key in keys) for r in records
                 if any(v is not None for v in r['measures'].values())]
        if len({repr(m) for m in built}) > 1:
            return []
        if len(built) > 1 and same is None:
            same = built[0]
    if same is None:   # the node builds too few of them to tell
        return []
    measured = ', '.join(f'{key} = {_shown(v)}' for key, v in zip(keys, same, strict=True))
    return [f'--vary {variable.name}={variable.low:g}:{variable.high:g}: no measure of the '
            f'search reads it ({measured} from {variable.low:g} to {variable.high:g}): the '
            'search cannot choose it']


def _shown(value: float | None) -> str:
    return 'undefined' if value is None else f'{value:.4g}'


def _variables(texts: Sequence[str], finger: str) -> tuple[Variable, ...]:
    variables = tuple(parse_variable(t, finger) for t in texts)
    names = [v.name for v in variables]
    for name in names:
        if names.count(name) > 1:
            raise DesignError(f'--vary {name}: given twice')
    return variables


def _check_defined(baseline: dict[str, Any], objectives: Sequence[str],
                   problem: DesignProblem) -> None:
    """Refuse objectives and constraints that the base design does not define."""
    if 'weighted_stable_share' in objectives and problem.contacts is None:
        raise DesignError('--objective weighted: needs --contacts (a region or a table)')
    measures = baseline['measures']
    if all(value is None for value in measures.values()):
        raise DesignError(f'--contacts/--region: the base design cannot be measured: '
                          f"{baseline['reason']}")
    for key in objectives:
        if measures[key] is None:
            raise DesignError(f'--objective {key}: undefined for this finger (a transmission '
                              'angle needs a linkage or a crank)')
    for c in problem.constraints:
        if measures[c.measure] is None:
            raise DesignError(f'--constraint {c.text}: {c.measure} is undefined for this '
                              'finger')


def prepare(opts: Any) -> DesignJob:
    """Check the command line's values (see the module docstring) and measure the baseline.

    ``opts`` has the attributes of ``grasp-state-design``'s parser.
    """
    config = parameters.config_from_files([opts.config])
    given = parameters.read_parameters_file(opts.config)
    finger = _finger_name(config, opts.finger)
    variables = _variables(opts.vary, finger)
    resolved = parameters.resolve_values(given)
    start = tuple(float(resolved[v.full_name(finger)]) for v in variables)
    problem = DesignProblem(
        given, finger, variables, tuple(parse_constraint(c) for c in opts.constraint),
        opts.grid, parse_region(opts.region, '--region') if opts.region else None,
        contacts_spec(opts.contacts) if opts.contacts else None, opts.theta1_slices)
    for variable in variables:
        _check_read(problem, variable, start)
    objectives = parse_objectives(opts.objective)
    baseline = evaluate(problem, start)
    _check_defined(baseline, objectives, problem)
    keys = list(dict.fromkeys([*objectives, *(c.measure for c in problem.constraints)]))
    warnings = [w for v in variables for w in (
        *_fought_bounds(problem, v, start, opts.config),
        *_unmeasured(problem, v, start, baseline, keys))]
    baseline['fractions'] = fractions(problem, start)
    return DesignJob(opts.config, problem, objectives, opts.budget, opts.seed, start,
                     baseline, tuple(warnings))


def _samples(problem: DesignProblem, values: Sequence[float]) -> list[PlaneSample]:
    settings = finger_settings(problem.overrides(values), problem.finger)
    return measure(settings, problem)[1]


def fractions(problem: DesignProblem, values: Sequence[float]) -> dict[str, float]:
    """Return the share of the plane's cells in each outcome (mean over theta1 slices)."""
    return outcome_fractions(_samples(problem, values))


def explanation(baseline: dict[str, float], best: dict[str, float]) -> list[str]:
    """Return sentences saying how the outcome shares of the plane changed, largest change first.

    >>> explanation({'EJECTION_CLOSING': 0.05, 'STABLE_EQUILIBRIUM': 0.9,
    ...              'STABLE_JOINT_LIMIT': 0.05}, {'STABLE_EQUILIBRIUM': 0.97,
    ...                                            'STABLE_JOINT_LIMIT': 0.03})
    ... # doctest: +NORMALIZE_WHITESPACE
    ['STABLE_EQUILIBRIUM: 90.00 % of the plane -> 97.00 %',
     'EJECTION_CLOSING: 5.00 % of the plane -> 0.00 %',
     'STABLE_JOINT_LIMIT: 5.00 % of the plane -> 3.00 %']
    """
    keys = sorted(baseline, key=lambda k: -abs(best.get(k, 0.0) - baseline[k]))
    return [f'{k}: {100 * baseline[k]:.2f} % of the plane -> {100 * best.get(k, 0.0):.2f} %'
            for k in keys if abs(best.get(k, 0.0) - baseline[k]) >= 5e-5]


def _front_points(job: DesignJob, result: SearchResult) -> dict[str, Any] | None:
    """Return the third panel's points over the first two objectives; None for one objective."""
    if len(job.objectives) < 2:
        return None
    a, b = job.objectives[:2]

    def point(record: dict[str, Any]) -> list[float]:
        return [record['measures'][a], record['measures'][b]]

    feasible = [point(r) for r in result.records if r['feasible']]
    best = None if result.best is None else point(result.records[result.best])
    return {'feasible': feasible, 'front': [point(result.records[i]) for i in result.front],
            'baseline': point(job.baseline), 'best': best}


def _titles(job: DesignJob, best: dict[str, Any] | None) -> list[str]:
    def title(name: str, record: dict[str, Any]) -> str:
        share = record['measures']['stable_share']
        return f'{name}: stable share {100 * share:.1f} %'

    return [title('baseline (' + os.path.basename(job.config) + ')', job.baseline),
            *([title(f"best (design {best['design']})", best)] if best else [])]


def _header(job: DesignJob, best: dict[str, Any]) -> str:
    lines = [f'Written by grasp-state-design from {job.config}: the best of {job.budget} '
             f'designs (seed {job.seed}) by {", ".join(job.objectives)}.',
             'Changed parameters (every other one as in the base file):']
    lines += [f'  {job.problem.finger}.{name}: {base!r} -> {best["parameters"][name]!r}'
              for name, base in zip(best['parameters'], job.start, strict=True)]
    return '\n'.join(lines)


def write_outputs(job: DesignJob, result: SearchResult, out_dir: str | os.PathLike[str]
                  ) -> dict[str, Any]:
    """Write the job's files into ``out_dir`` (created); return the summary written."""
    from grasp_state_monitor.viz.design_plot import write_design_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    variables = job.problem.variables
    outputs.write_designs_csv(result.records, variables, out / 'designs.csv')
    outputs.write_designs_csv([result.records[i] for i in result.front], variables,
                              out / 'front.csv')
    best = None if result.best is None else dict(result.records[result.best])
    best_values = None if best is None else [best['parameters'][v.name] for v in variables]
    if best is not None and best_values is not None:
        best['fractions'] = fractions(job.problem, best_values)
        outputs.write_best_yaml(job.config, {v.full_name(job.problem.finger): x for v, x in
                                             zip(variables, best_values, strict=True)},
                                out / 'best.yaml', _header(job, best))
    else:   # no feasible design: no best.yaml, not even an earlier run's
        (out / 'best.yaml').unlink(missing_ok=True)
    data = _summary(job, result, best, out)
    (out / 'summary.json').write_text(json.dumps(data, indent=2, allow_nan=False) + '\n',
                                      encoding='utf-8')
    planes = _samples(job.problem, job.start)
    best_planes = None if best_values is None else _samples(job.problem, best_values)
    write_design_figure(planes[len(planes) // 2].plane,
                        None if best_planes is None else best_planes[len(best_planes) // 2].plane,
                        out / 'design.png', _titles(job, best), job.problem.region,
                        _front_points(job, result), job.objectives[:2])
    return data


def _summary(job: DesignJob, result: SearchResult, best: dict[str, Any] | None,
             out: Path) -> dict[str, Any]:
    feasible = sum(1 for r in result.records if r['feasible'])
    return outputs.summary(
        job.baseline, best, budget=job.budget, seed=job.seed, objectives=list(job.objectives),
        constraints=[c.text for c in job.problem.constraints],
        variables={v.name: [v.low, v.high] for v in job.problem.variables},
        base_parameters={v.name: x for v, x in zip(job.problem.variables, job.start,
                                                   strict=True)},
        config=job.config, finger=job.problem.finger, grid=job.problem.steps,
        evaluations=len(result.records), feasible=feasible, front_size=len(result.front),
        explanation=[] if best is None else explanation(job.baseline['fractions'],
                                                        best['fractions']),
        out=str(out))
