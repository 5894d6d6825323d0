"""The design space: variables by parameter name, constraints, objectives, contact regions.

Text from the command line is parsed here into checked values, and every rule broken raises
:class:`DesignError` naming the option, e.g.
``"--vary model.transmission.q=0:1: unknown parameter (did you mean model.transmission.a?)"``.

* A variable (:func:`parse_variable`) is a ``double`` parameter of the node's table below a
  finger, named without the finger's prefix as the parameter table lists it
  (``model.transmission.a``), with bounds ``LO:HI`` that the parameter's own range admits.
* A constraint (:func:`parse_constraint`) is ``NAME>=VALUE`` or ``NAME<=VALUE``: NAME is
  ``R`` (the transmission factor over the joint range: ``R>=x`` bounds its minimum, ``R<=x``
  its maximum) or a measure of :data:`MEASURES`; an angle may be written in degrees
  (``transmission_angle>=30deg``).
* An objective (:data:`OBJECTIVES`) is maximised; its key names it in the output files.
* A region (:func:`parse_region`) is ``K2LO:K2HI,THETA2LO:THETA2HI`` in k2/l2 and rad.

Units: k2/l2 unitless, angles in rad, forces in N.
"""

from __future__ import annotations

from collections.abc import Sequence
import csv
from dataclasses import dataclass
import math
import os
import re
from typing import Any

from grasp_state_monitor.core.design import DesignObjectiveError, Region
from grasp_state_monitor.errors import GraspStateError
from grasp_state_monitor.supervision import parameters

__all__ = [
    'MEASURES',
    'OBJECTIVES',
    'Constraint',
    'DesignError',
    'Variable',
    'parse_constraint',
    'parse_objectives',
    'parse_region',
    'parse_variable',
    'read_contact_table',
]

#: Objectives by their command-line name: the key of their value in the output files. All
#: are maximised (core/design.py gives each formula).
OBJECTIVES: dict[str, str] = {
    'stable': 'stable_share',
    'weighted': 'weighted_stable_share',
    'positive': 'positive_share',
    'margin': 'ejection_margin',
    'f2_min': 'f2_min',
    'f2_mean': 'f2_mean',
    'transmission_angle': 'transmission_angle',
}
#: What each design is measured by (output columns and constraint names), with its unit.
MEASURES: dict[str, str] = {
    'stable_share': 'share of distal-only states that keep the object (0-1)',
    'weighted_stable_share': 'stable share under the contact distribution --contacts (0-1)',
    'positive_share': 'share of two-contact states with f1 > 0 and f2 > 0 (0-1)',
    'ejection_margin': 'distance from --region to the nearest losing cell (normalised plane)',
    'f2_min': 'smallest distal force f2 over the workspace (N)',
    'f2_mean': 'mean distal force f2 over the workspace (N)',
    'transmission_angle': 'worst linkage transmission angle over the joint range (rad)',
    'R_min': 'smallest transmission factor R over the joint range',
    'R_max': 'largest transmission factor R over the joint range',
}
_NUMBER = r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?'
_CONSTRAINT = re.compile(rf'^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(>=|<=)\s*({_NUMBER})\s*(deg)?\s*$')


class DesignError(GraspStateError, ValueError):
    """A design option breaks a rule; the message names the option and the rule."""


@dataclass(frozen=True)
class Variable:
    """A design variable: a finger parameter and its bounds.

    Attributes:
        name: Parameter name below the finger (``model.transmission.a``).
        low: Lower bound, in the parameter's unit.
        high: Upper bound (> low).
    """

    name: str
    low: float
    high: float

    def full_name(self, finger: str) -> str:
        """Return the node's parameter name of the variable for ``finger``.

        >>> Variable('model.l1', 0.1, 0.2).full_name('right')
        'right.model.l1'
        """
        return f'{finger}.{self.name}'


@dataclass(frozen=True)
class Constraint:
    """A bound on a measure of the design: ``measure >= bound`` or ``measure <= bound``.

    Attributes:
        text: The constraint as the user wrote it.
        measure: Key of :data:`MEASURES` it bounds.
        lower: True for ``>=``, False for ``<=``.
        bound: The bound, in the measure's unit (degrees converted to rad).
    """

    text: str
    measure: str
    lower: bool
    bound: float

    def violation(self, measures: dict[str, Any]) -> float:
        """How far a design's measure is outside the bound (0 when it holds).

        >>> Constraint('R<=-0.2', 'R_max', False, -0.2).violation({'R_max': -0.1})
        0.1
        """
        value = measures.get(self.measure)
        if value is None or not math.isfinite(value):
            return math.inf
        gap = self.bound - value if self.lower else value - self.bound
        return float(round(max(0.0, gap), 15))


def _bound(option: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DesignError(f'{option}: {text!r} is not a number') from None
    if not math.isfinite(value):
        raise DesignError(f'{option}: bounds must be finite (got {text})')
    return value


def _double_specs(finger: str) -> dict[str, parameters.ParamSpec]:
    """Return the finger's model parameters of type double, by their name below the finger."""
    prefix = f'{finger}.'
    return {s.name[len(prefix):]: s for s in parameters.finger_specs(finger)
            if s.name.startswith(f'{prefix}model.')}


def parse_variable(text: str, finger: str) -> Variable:
    """Parse ``--vary PARAM=LO:HI`` for ``finger``.

    Raises:
        DesignError: naming ``--vary`` for a malformed text, an unknown or non-numeric
            parameter, bounds that are not numbers, LO >= HI, or bounds outside the
            parameter's range.

    >>> parse_variable('model.transmission.a=0.33:1.0', 'finger')
    Variable(name='model.transmission.a', low=0.33, high=1.0)
    """
    option = f'--vary {text}'
    name, sep, bounds = text.partition('=')
    low_text, colon, high_text = bounds.partition(':')
    if not sep or not colon:
        raise DesignError(f'{option}: expected PARAM=LO:HI, e.g. model.transmission.a=0.3:1.0')
    name = name.strip()
    specs = _double_specs(finger)
    spec = specs.get(name)
    if spec is None:
        known = {s.name[len(finger) + 1:] for s in parameters.finger_specs(finger)}
        if name in known:
            raise DesignError(f'{option}: not a numeric model parameter (only double '
                              'parameters under model. can be varied)')
        hint = parameters.unknown_parameter(name, specs).rule
        raise DesignError(f'{option}: {hint}')
    if spec.param_type != 'double':
        raise DesignError(f'{option}: {name} is a {spec.param_type} parameter (only double '
                          'parameters can be varied)')
    low, high = _bound(option, low_text), _bound(option, high_text)
    if not low < high:
        raise DesignError(f'{option}: LO must be < HI (got {low:g} >= {high:g})')
    for value in (low, high):
        try:
            parameters.check_value(spec, value)
        except parameters.ParameterError as exc:
            raise DesignError(f'{option}: {name}: {exc.rule}') from None
    return Variable(name, low, high)


def parse_constraint(text: str) -> Constraint:
    """Parse ``--constraint NAME>=VALUE`` (or ``<=``; ``deg`` after VALUE: degrees).

    Raises:
        DesignError: naming ``--constraint`` for a malformed text or an unknown name.

    >>> c = parse_constraint('transmission_angle>=30deg')
    >>> c.measure, c.lower, round(c.bound, 4)
    ('transmission_angle', True, 0.5236)
    >>> parse_constraint('R<=-0.1').measure
    'R_max'
    >>> parse_constraint('stable_share>=30deg')  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    grasp_state_monitor.design.space.DesignError: ...: stable_share is not an angle: ...
    """
    match = _CONSTRAINT.match(text)
    option = f'--constraint {text}'
    if match is None:
        raise DesignError(f'{option}: expected NAME>=VALUE or NAME<=VALUE, e.g. '
                          'transmission_angle>=30deg or R<=-0.1')
    name, op, number, deg = match.groups()
    if deg and not MEASURES.get(name, '').endswith('(rad)'):
        raise DesignError(f'{option}: {name} is not an angle: deg applies to an angle '
                          '(transmission_angle)')
    bound = math.radians(float(number)) if deg else float(number)
    lower = op == '>='
    if name == 'R':
        return Constraint(text, 'R_min' if lower else 'R_max', lower, bound)
    if name not in MEASURES:
        names = ', '.join(['R', *MEASURES])
        raise DesignError(f'{option}: unknown name {name!r} (expected one of: {names})')
    return Constraint(text, name, lower, bound)


def parse_objectives(names: Sequence[str]) -> tuple[str, ...]:
    """Return the output keys of the objectives named (``stable`` if none), checked.

    Raises:
        DesignError: naming ``--objective`` for an unknown or repeated name.

    >>> parse_objectives(['stable', 'margin'])
    ('stable_share', 'ejection_margin')
    """
    keys = []
    for name in names or ['stable']:
        if name not in OBJECTIVES:
            raise DesignError(f'--objective {name}: unknown objective (expected one of: '
                              f"{', '.join(OBJECTIVES)})")
        if OBJECTIVES[name] in keys:
            raise DesignError(f'--objective {name}: given twice')
        keys.append(OBJECTIVES[name])
    return tuple(keys)


def parse_region(text: str, option: str) -> Region:
    """Parse a region ``K2LO:K2HI,THETA2LO:THETA2HI`` (k2/l2 unitless, theta2 in rad).

    Raises:
        DesignError: naming ``option`` for a malformed text or bounds out of order.

    >>> parse_region('0.5:1,0:0.7', '--region')
    Region(k2_lo=0.5, k2_hi=1.0, theta2_lo=0.0, theta2_hi=0.7)
    """
    parts = [p.partition(':') for p in text.split(',')]
    if len(parts) != 2 or not all(colon for _, colon, _ in parts):
        raise DesignError(f'{option} {text}: expected K2LO:K2HI,THETA2LO:THETA2HI '
                          '(k2/l2 and rad), e.g. 0.5:1,0:0.7')
    (a, _, b), (c, _, d) = parts
    where = f'{option} {text}'
    values = [_bound(where, v) for v in (a, b, c, d)]
    if not 0.0 <= values[0] <= values[1] <= 1.0:
        raise DesignError(f'{where}: k2/l2 bounds must satisfy 0 <= K2LO <= K2HI <= 1')
    try:
        return Region(*values)
    except DesignObjectiveError as exc:
        raise DesignError(f'{where}: {exc}') from None


def read_contact_table(path: str) -> tuple[tuple[float, float, float], ...]:
    """Read a contact table: CSV rows ``k2_over_l2,theta2_rad[,weight]`` (a header is skipped).

    Raises:
        DesignError: naming ``--contacts`` and the file for an unreadable file, a row that
            is not numbers, a negative weight or a table without any row.
    """
    option = f'--contacts {path}'
    try:
        with open(path, encoding='utf-8', newline='') as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignError(f'{option}: cannot read the contact table ({exc})') from None
    out = []
    for number, row in enumerate(rows, 1):
        cells = [c.strip() for c in row if c.strip()]
        if not cells or (number == 1 and not _numeric(cells[0])):
            continue
        if len(cells) not in (2, 3) or not all(_numeric(c) for c in cells):
            raise DesignError(f'{option}: line {number}: expected k2_over_l2,theta2_rad'
                              f'[,weight] numbers (got {",".join(cells)})')
        u, th, *w = (float(c) for c in cells)
        weight = w[0] if w else 1.0
        if not (math.isfinite(u) and math.isfinite(th) and math.isfinite(weight)
                and weight >= 0.0):
            raise DesignError(f'{option}: line {number}: values must be finite and the '
                              'weight >= 0')
        out.append((u, th, weight))
    if not out:
        raise DesignError(f'{option}: the table holds no contact')
    return tuple(out)


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def contacts_spec(text: str) -> Region | tuple[tuple[float, float, float], ...]:
    """Return the contact distribution of ``--contacts``: a region, or a table file's rows.

    A text naming an existing file is a table (:func:`read_contact_table`), anything else a
    region (:func:`parse_region`).
    """
    if os.path.exists(text):
        return read_contact_table(text)
    return parse_region(text, '--contacts')
