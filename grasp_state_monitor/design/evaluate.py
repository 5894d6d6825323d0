"""One design: its finger built from the node's parameters, its measures and feasibility.

A :class:`DesignProblem` holds what every evaluation shares (the parameter values read from
the base file, the finger, the variables, the constraints, the grid). :func:`evaluate`
builds the design's finger exactly as the node does
(:func:`~grasp_state_monitor.supervision.parameters.config_from_overrides` of the base
values with the design's), computes its planes (:mod:`~grasp_state_monitor.design.planes`)
and its measures (:mod:`grasp_state_monitor.core.design`), and checks the constraints. It is
a pure function of the design, so a local process, a Dask worker or this process give the
same record.

A design is infeasible, with its reason, when the node's parameters refuse it (the linkage
does not assemble over the whole joint range, a value is outside a parameter's range...) or
when a constraint does not hold. The measures of a planar finger are the means over its
theta1 slices (the smallest over the slices for f2_min and the transmission angle).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import math
from typing import Any

from grasp_state_monitor.core import design as objectives
from grasp_state_monitor.core.design import Region
from grasp_state_monitor.design.planes import (
    finger_planes,
    linkage_joints,
    PlaneSample,
    slice_angles,
    transmission_factor,
)
from grasp_state_monitor.design.space import Constraint, DesignError, MEASURES, Variable
from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.supervisor import FingerSettings
import numpy as np

__all__ = ['DesignProblem', 'evaluate', 'finger_settings', 'measure']

#: A contact distribution: a region, or rows (k2/l2, theta2 rad, weight).
Contacts = Region | tuple[tuple[float, float, float], ...] | None


@dataclass(frozen=True)
class DesignProblem:
    """What every evaluation of a search shares.

    Attributes:
        given: Flat parameter values read from the base file (dotted names).
        finger: The finger designed.
        variables: The design variables.
        constraints: The constraints.
        steps: Plane grid cells along k2/l2 and along theta2.
        region: Working region of the ejection margin and of the force quality (None: the
            whole plane).
        contacts: Contact distribution of the weighted stable share (None: no weighting).
        slices: theta1 slices of a planar finger.
        k1_steps: Cells along k1 of the positive share.
    """

    given: Mapping[str, Any]
    finger: str
    variables: tuple[Variable, ...]
    constraints: tuple[Constraint, ...] = ()
    steps: int = 200
    region: Region | None = None
    contacts: Contacts = None
    slices: int = 3
    k1_steps: int = 10

    def overrides(self, values: Sequence[float]) -> dict[str, Any]:
        """Return the flat parameter values of the design ``values`` (one per variable)."""
        out = dict(self.given)
        for variable, value in zip(self.variables, values, strict=True):
            out[variable.full_name(self.finger)] = float(value)
        return out


def finger_settings(values: Mapping[str, Any], finger: str) -> FingerSettings:
    """Build the finger ``finger`` from flat parameter values, as the node does.

    Raises:
        ParameterError: naming the parameter and the rule.
        DesignError: if the values declare no such finger.
    """
    config = parameters.config_from_overrides(values)
    for settings in config.monitor.fingers:
        if settings.name == finger:
            return settings
    raise DesignError(f'--finger: unknown finger {finger!r} (the file declares: '
                      f"{', '.join(config.fingers)})")


def _region_mask(sample: PlaneSample, region: Region | None) -> np.ndarray | None:
    if region is None:
        return None
    return objectives.region_weights(sample.plane.k2_over_l2, sample.plane.theta2,
                                     region) > 0.0


def _weights(sample: PlaneSample, contacts: Contacts) -> np.ndarray | None:
    plane = sample.plane
    if contacts is None:
        return None
    if isinstance(contacts, Region):
        return objectives.region_weights(plane.k2_over_l2, plane.theta2, contacts)
    return objectives.table_weights(plane.k2_over_l2, plane.theta2, sample.theta2_range,
                                    contacts)


def _plane_measures(sample: PlaneSample, problem: DesignProblem) -> dict[str, float | None]:
    """Return the measures of one plane (one theta1 slice)."""
    plane = sample.plane
    weights = _weights(sample, problem.contacts)
    whole = Region(0.0, 1.0, *sample.theta2_range)
    mask = _region_mask(sample, problem.region)
    f2_min, f2_mean = objectives.force_quality(plane.f2, mask)
    return {
        'stable_share': objectives.stable_share(plane.outcome),
        'weighted_stable_share': (None if weights is None
                                  else objectives.stable_share(plane.outcome, weights)),
        'positive_share': objectives.positive_share(sample.f1, sample.f2),
        'ejection_margin': objectives.ejection_margin(
            plane.outcome, plane.k2_over_l2, plane.theta2, sample.theta2_range,
            problem.region or whole),
        'f2_min': f2_min,
        'f2_mean': f2_mean,
    }


def _transmission_measures(settings: FingerSettings,
                           thetas: Sequence[float]) -> dict[str, float | None]:
    """R_min, R_max and the worst transmission angle over the joint range and the slices."""
    r = np.concatenate([transmission_factor(settings, t) for t in thetas])
    r = r[np.isfinite(r)]
    angles = []
    for theta1 in thetas:
        joints = linkage_joints(settings, theta1)
        if joints is not None:
            angles.append(objectives.worst_transmission_angle(
                objectives.transmission_angles(*joints)))
    return {'R_min': float(r.min()) if r.size else None,
            'R_max': float(r.max()) if r.size else None,
            'transmission_angle': min(angles) if angles else None}


def _combine(per_slice: list[dict[str, float | None]]) -> dict[str, float | None]:
    """Mean over the slices; the smallest for the worst-case measures (f2_min, margin)."""
    out: dict[str, float | None] = {}
    for key in per_slice[0]:
        values = [m[key] for m in per_slice]
        if any(v is None for v in values):
            out[key] = None
        elif key in ('f2_min', 'ejection_margin'):
            out[key] = min(v for v in values if v is not None)
        else:
            out[key] = float(np.mean([v for v in values if v is not None]))
    return out


def measure(settings: FingerSettings, problem: DesignProblem
            ) -> tuple[dict[str, float | None], list[PlaneSample]]:
    """Return a finger's measures (every key of :data:`MEASURES`) and its planes."""
    with np.errstate(invalid='ignore', divide='ignore'):  # NaN where a linkage toggles
        samples = finger_planes(settings, problem.steps, problem.slices, problem.k1_steps)
        values = _combine([_plane_measures(s, problem) for s in samples])
        values.update(_transmission_measures(settings, slice_angles(settings, problem.slices)))
    return {key: values.get(key) for key in MEASURES}, samples


def evaluate(problem: DesignProblem, values: Sequence[float]) -> dict[str, Any]:
    """Evaluate one design (one value per variable); return its record.

    Returns:
        ``{'parameters': {name: value}, 'measures': {key: value or None}, 'feasible': bool,
        'reason': str, 'violation': float}``; ``reason`` is '' for a feasible design,
        ``violation`` the sum of the constraints' violations (1e3 where the node refuses
        the design, as there is nothing to measure).
    """
    record: dict[str, Any] = {
        'parameters': {v.name: float(x) for v, x in zip(problem.variables, values,
                                                        strict=True)},
        'measures': dict.fromkeys(MEASURES), 'feasible': False, 'reason': '',
        'violation': 1e3}
    try:
        settings = finger_settings(problem.overrides(values), problem.finger)
        record['measures'] = measure(settings, problem)[0]
    except (parameters.ParameterError, objectives.DesignObjectiveError) as exc:
        record['reason'] = str(exc)
        return record
    broken = [(c, c.violation(record['measures'])) for c in problem.constraints]
    broken = [(c, v) for c, v in broken if v > 0.0]
    record['violation'] = float(sum(min(v, 1e3) for _, v in broken))
    record['feasible'] = not broken
    record['reason'] = '; '.join(
        f'{c.text} broken ({c.measure} = {_shown(record["measures"][c.measure])})'
        for c, _ in broken)
    return record


def _shown(value: float | None) -> str:
    return 'undefined' if value is None or not math.isfinite(value) else f'{value:.6g}'
