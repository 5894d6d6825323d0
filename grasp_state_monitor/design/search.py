"""The search: NSGA-II (pymoo) over the design variables, by the plane's objectives.

**Why pymoo's NSGA-II.** A designer weighs several objectives (the stable share against the
force or the transmission angle), and NSGA-II gives their Pareto front, not one arbitrary
compromise; it is pymoo's reference algorithm (Deb et al. 2002), handles inequality
constraints by constraint domination (a feasible design beats an infeasible one, two
infeasible ones compare by their violation), needs no gradient (the stable share is a
step function of the parameters) and evaluates a whole generation at once, which is what
runs in parallel. optuna's samplers are sequential at heart, and CMA-ES (cma) is
single-objective. pymoo's ask-and-tell interface leaves the evaluation loop here, so the
budget is exact and the engine (:mod:`~grasp_state_monitor.design.engines`) cannot change
the result: every random draw is pymoo's, from the seed, and every batch comes back in
order.

The first generation is a Latin hypercube over the bounds whose first design is the base
file's (clipped into the bounds), so the search starts from what the designer has. A
generation has :func:`population_size` designs; the last one is cut to the budget.

The **best design** is the feasible one with the highest first objective, ties broken by the
next objectives in order, then by the earlier design. The **front** holds the feasible
designs that no other feasible design dominates over all the objectives.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.design.engines import Mapper
from grasp_state_monitor.design.space import DesignError, Variable
import numpy as np

__all__ = ['SearchResult', 'best_index', 'front_indices', 'population_size', 'run_search']

#: Worst value given to pymoo for an objective that a design does not have (minimised).
_WORST = 1e9


@dataclass(frozen=True)
class SearchResult:
    """The records of a search, in evaluation order, with its best design and front.

    Attributes:
        records: One record per design (:func:`~grasp_state_monitor.design.evaluate.evaluate`),
            each with its ``design`` index and ``generation``.
        best: Index of the best design, None if no design is feasible.
        front: Indices of the Pareto front (empty if no design is feasible).
        interrupted: Whether Ctrl-C stopped the search: the records are the generations
            evaluated before it.
    """

    records: list[dict[str, Any]]
    best: int | None
    front: list[int]
    interrupted: bool = False


def population_size(budget: int) -> int:
    """Return the designs per generation: a fifth of the budget, within 10 to 40.

    A budget below 10 is one generation.

    >>> population_size(300), population_size(100), population_size(5)
    (40, 20, 5)
    """
    return min(budget, max(10, min(40, budget // 5)))


def _objective_matrix(records: Sequence[dict[str, Any]],
                      objectives: Sequence[str]) -> np.ndarray:
    """Pymoo's F (minimised): the objectives negated, :data:`_WORST` where undefined."""
    rows = []
    for record in records:
        row = []
        for key in objectives:
            value = record['measures'].get(key)
            ok = value is not None and math.isfinite(value)
            row.append(-float(value) if ok else _WORST)
        rows.append(row)
    return np.array(rows, dtype=float)


def _violations(records: Sequence[dict[str, Any]]) -> np.ndarray:
    return np.array([[r['violation'] if not r['feasible'] else 0.0] for r in records])


def _algorithm(variables: Sequence[Variable], objectives: Sequence[str], budget: int,
               seed: int, start: Sequence[float]) -> Any:
    """Return pymoo's NSGA-II, set up on the variables' box with ``start`` as first design."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.operators.sampling.lhs import LHS

    low = np.array([v.low for v in variables])
    high = np.array([v.high for v in variables])
    first = np.clip(np.asarray(start, dtype=float), low, high)

    class _StartedLHS(LHS):  # type: ignore[misc]
        def _do(self, problem: Any, n_samples: int, *args: Any, **kwargs: Any) -> Any:
            x = super()._do(problem, n_samples, *args, **kwargs)
            x[0] = first
            return x

    problem = Problem(n_var=len(variables), n_obj=len(objectives), n_ieq_constr=1,
                      xl=low, xu=high)
    algorithm = NSGA2(pop_size=population_size(budget), sampling=_StartedLHS(),
                      eliminate_duplicates=True)
    algorithm.setup(problem, seed=seed)
    return algorithm


def run_search(variables: Sequence[Variable], objectives: Sequence[str], budget: int,
               seed: int, start: Sequence[float], mapper: Mapper,
               tick: Callable[[], None] = lambda: None) -> SearchResult:
    """Search ``budget`` designs with NSGA-II from ``seed``; evaluate them with ``mapper``.

    Args:
        variables: The design variables (their bounds make the box searched).
        objectives: Keys of the measures maximised, the first one the primary.
        budget: Number of designs evaluated, >= 1.
        seed: Seed of every random draw of the search.
        start: The base file's value of each variable (the first design, clipped).
        mapper: Evaluates a batch in order (:func:`~grasp_state_monitor.design.engines.engine`).
        tick: Called once per evaluated design (a progress bar).

    Raises:
        DesignError: naming ``--budget`` for a budget below 1.
    """
    if budget < 1:
        raise DesignError(f'--budget: must be >= 1 (got {budget})')
    algorithm = _algorithm(variables, objectives, budget, seed, start)
    records: list[dict[str, Any]] = []
    try:
        _generations(algorithm, objectives, budget, mapper, tick, records)
    except KeyboardInterrupt:   # keep what was evaluated: the caller writes it
        return SearchResult(records, best_index(records, objectives),
                            front_indices(records, objectives), interrupted=True)
    return SearchResult(records, best_index(records, objectives),
                        front_indices(records, objectives))


def _generations(algorithm: Any, objectives: Sequence[str], budget: int, mapper: Mapper,
                 tick: Callable[[], None], records: list[dict[str, Any]]) -> None:
    """Ask, evaluate and tell generations until ``records`` holds ``budget`` designs."""
    generation = 0
    while len(records) < budget:
        offspring = algorithm.ask()
        offspring = offspring[:budget - len(records)]
        if len(offspring) == 0:  # the population has converged: no new design to try
            break
        batch = mapper(offspring.get('X').tolist(), tick)
        for record in batch:
            record.update(design=len(records), generation=generation)
            records.append(record)
        offspring.set('F', _objective_matrix(batch, objectives), 'G', _violations(batch))
        algorithm.evaluator.n_eval += len(batch)
        algorithm.tell(infills=offspring)
        generation += 1


def best_index(records: Sequence[dict[str, Any]], objectives: Sequence[str]) -> int | None:
    """Return the index of the best feasible record (module docstring), None if none is feasible.

    >>> recs = [{'feasible': True, 'measures': {'a': 0.5, 'b': 1.0}},
    ...         {'feasible': True, 'measures': {'a': 0.5, 'b': 2.0}},
    ...         {'feasible': False, 'measures': {'a': 0.9, 'b': 0.0}}]
    >>> best_index(recs, ['a', 'b'])
    1
    """
    feasible = [i for i, r in enumerate(records) if r['feasible']]
    if not feasible:
        return None
    f = _objective_matrix([records[i] for i in feasible], objectives)
    order = np.lexsort([np.arange(len(feasible)), *f.T[::-1]])
    return feasible[int(order[0])]


def front_indices(records: Sequence[dict[str, Any]], objectives: Sequence[str]) -> list[int]:
    """Return the indices of the feasible records on the Pareto front, in evaluation order.

    >>> recs = [{'feasible': True, 'measures': {'a': 1.0, 'b': 0.0}},
    ...         {'feasible': True, 'measures': {'a': 0.0, 'b': 1.0}},
    ...         {'feasible': True, 'measures': {'a': 0.0, 'b': 0.5}}]
    >>> front_indices(recs, ['a', 'b'])
    [0, 1]
    """
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    feasible = [i for i, r in enumerate(records) if r['feasible']]
    if not feasible:
        return []
    f = _objective_matrix([records[i] for i in feasible], objectives)
    front = NonDominatedSorting().do(f, only_non_dominated_front=True)
    return sorted(feasible[int(i)] for i in front)
