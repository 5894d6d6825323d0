"""The files of a search: ``designs.csv``, ``front.csv``, ``summary.json`` and ``best.yaml``.

* ``designs.csv`` (:func:`write_designs_csv`): every evaluated design, in evaluation order:
  :func:`design_columns` = ``design, generation``, one column per variable (its parameter
  name), ``feasible, reason``, then every measure
  (:data:`~grasp_state_monitor.design.space.MEASURES`; empty where undefined). Floats keep
  every digit (``repr``).
* ``front.csv``: the same columns, the Pareto front's designs only.
* ``summary.json`` (:func:`summary`): ``{"baseline": {measure: value, ...,
  "fractions": {outcome: share}}, "best": {the same keys, "parameters": {PARAM: value},
  "design": index} or null, "budget": N, "seed": S, ...}``.
* ``best.yaml`` (:func:`best_document`): the base parameter file with the best design's
  values written in, every other parameter as the file gave it: the node and the replay
  start on it unchanged.

Units: those of the parameters (m, rad, N m) and of the measures (MEASURES).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import copy
import csv
import math
import os
from pathlib import Path
from typing import Any

from grasp_state_monitor.design.space import MEASURES, Variable
from grasp_state_monitor.supervision import parameters
import yaml

__all__ = ['best_document', 'design_columns', 'summary', 'write_best_yaml',
           'write_designs_csv']


def design_columns(variables: Sequence[Variable]) -> list[str]:
    """Columns of ``designs.csv`` and ``front.csv``.

    >>> design_columns([Variable('model.l1', 0.1, 0.2)])[:5]
    ['design', 'generation', 'model.l1', 'feasible', 'reason']
    """
    return ['design', 'generation', *(v.name for v in variables), 'feasible', 'reason',
            *MEASURES]


def _cell(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ''
    return str(value)


def write_designs_csv(records: Sequence[Mapping[str, Any]], variables: Sequence[Variable],
                      path: str | os.PathLike[str]) -> int:
    """Write records as ``designs.csv`` rows (module docstring); return the row count."""
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        writer = csv.writer(fh, lineterminator='\n')
        writer.writerow(design_columns(variables))
        for r in records:
            writer.writerow([_cell(r['design']), _cell(r['generation']),
                             *(_cell(r['parameters'][v.name]) for v in variables),
                             _cell(r['feasible']), r['reason'],
                             *(_cell(r['measures'].get(k)) for k in MEASURES)])
    return len(records)


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    return value


def summary(baseline: Mapping[str, Any], best: Mapping[str, Any] | None,
            **fields: Any) -> dict[str, Any]:
    """Return ``summary.json``'s mapping: baseline, best (None if none), then ``fields``.

    ``baseline`` and ``best`` are ``{'measures': ..., 'fractions': ..., 'parameters': ...}``
    (and the best's ``design`` index); non-finite numbers become null.
    """
    def entry(item: Mapping[str, Any], with_parameters: bool) -> dict[str, Any]:
        out: dict[str, Any] = dict(item['measures'])
        out['fractions'] = dict(item['fractions'])
        if with_parameters:
            out['parameters'] = dict(item['parameters'])
            out['design'] = item.get('design')
        return dict(_finite(out))

    return {'baseline': entry(baseline, False),
            'best': None if best is None else entry(best, True),
            **fields}


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    """Set a parameter in a nested ``ros__parameters`` mapping, as ROS 2 reads it.

    A key may hold several name parts (``model.l1: ...`` under the finger): the longest key
    that matches the start of the remaining name is followed; a missing one is created.
    """
    parts = dotted.split('.')
    node = tree
    while parts:
        for n in range(len(parts), 0, -1):
            key = '.'.join(parts[:n])
            if key in node and (n == len(parts) or isinstance(node[key], dict)):
                break
        else:
            key, n = parts[0], 1
        if n == len(parts):
            node[key] = value
            return
        node = node.setdefault(key, {})
        parts = parts[n:]


def best_document(base: str | os.PathLike[str], values: Mapping[str, Any],
                  node_name: str = parameters.NODE_NAME) -> dict[str, Any]:
    """Return the base parameter file's document with ``values`` (full names) written in.

    Each value goes into the last section of the file that applies to the node
    (:func:`~grasp_state_monitor.supervision.parameters.section_applies`), so it overrides
    whatever an earlier section says, as ROS 2 reads the file; the other sections (another
    node's) stay as they are. Numbers are written as floats; other values as they are.
    """
    with open(base, encoding='utf-8') as fh:
        document = copy.deepcopy(yaml.load(fh, Loader=parameters._Loader))
    fqn = parameters.fully_qualified_name(node_name)
    keys = [k for k in document if parameters.section_applies(str(k), fqn)]
    section = document[keys[-1]]['ros__parameters']
    for name, value in values.items():
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        _set_dotted(section, name, float(value) if number else value)
    return dict(document)


def write_best_yaml(base: str | os.PathLike[str], values: Mapping[str, float],
                    path: str | os.PathLike[str], header: str) -> Path:
    """Write :func:`best_document` to ``path`` with ``header`` as comment lines first."""
    text = ''.join(f'# {line}\n' if line else '#\n' for line in header.splitlines())
    text += yaml.safe_dump(best_document(base, values), sort_keys=False)
    out = Path(path)
    out.write_text(text, encoding='utf-8')
    return out
