"""The parameters of the package's nodes in ROS: descriptors, and changes screened first.

Each node declares its parameters from one table of
:class:`~grasp_state_monitor.supervision.parameters.ParamSpec` (:func:`parameter_descriptor`:
type, description, range, read-only). A change at runtime (``ros2 param set``, a
SetParameters service call) goes through :class:`ScreenedNode` first: rclpy's own reasons for
an unknown name or a wrong type name neither the parameter nor the types, and an empty name
passes its check on undeclared names; here the reason names the parameter (clipped), and a
rule between parameters that a change broke names the change (:func:`naming_the_change`).
``use_sim_time`` cannot change at runtime: the node's clock, timers and stamps are chosen
with it at start.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import Any

from grasp_state_monitor.supervision import parameters
from grasp_state_monitor.supervision.parameters import ParameterError, ParamSpec
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ['ScreenedNode', 'naming_the_change', 'parameter_descriptor', 'plain']

_PARAMETER_TYPES = {
    'bool': Parameter.Type.BOOL,
    'integer': Parameter.Type.INTEGER,
    'double': Parameter.Type.DOUBLE,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
    'string_array': Parameter.Type.STRING_ARRAY,
}

#: The parameter types in words, for rejection reasons (by table type and rclpy type name).
_TYPE_WORDS = {
    'bool': 'true or false', 'integer': 'an integer',
    'double': 'a double (a number with a decimal point)', 'string': 'a string',
    'double_array': 'a list of doubles', 'string_array': 'a list of strings',
    'NOT_SET': 'no value', 'BOOL': 'true or false', 'INTEGER': 'an integer', 'DOUBLE': 'a double',
    'STRING': 'a string', 'BYTE_ARRAY': 'a byte array', 'BOOL_ARRAY': 'a list of bools',
    'INTEGER_ARRAY': 'a list of integers', 'DOUBLE_ARRAY': 'a list of doubles',
    'STRING_ARRAY': 'a list of strings',
}


def parameter_descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of a table entry: type, description, range, read-only."""
    descriptor = ParameterDescriptor(
        name=spec.name, type=_PARAMETER_TYPES[spec.param_type].value,
        description=spec.description, additional_constraints=spec.constraints,
        read_only=spec.read_only)
    if spec.minimum is not None:
        if spec.param_type == 'double':
            top = math.inf if spec.maximum is None else float(spec.maximum)
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(spec.minimum), to_value=top, step=0.0)]
        elif spec.param_type == 'integer':
            top_int = 2 ** 62 if spec.maximum is None else int(spec.maximum)
            descriptor.integer_range = [
                IntegerRange(from_value=int(spec.minimum), to_value=top_int, step=1)]
    return descriptor


def plain(value: Any) -> Any:
    """Return a parameter value as plain Python (rclpy gives arrays as array.array)."""
    return value.tolist() if hasattr(value, 'tolist') else value


def _type_error(param: Parameter, expected: str) -> ParameterError:
    """Return the error for a value of the wrong type, naming the parameter and the types."""
    got = parameters.clip(repr(plain(param.value)), parameters.MAX_VALUE_CHARS)
    kind = _TYPE_WORDS.get(param.type_.name, param.type_.name)
    return ParameterError(param.name, f'must be {expected} (got {kind} {got})')


class ScreenedNode(Node):
    """An rclpy node whose parameter changes are screened against its table first.

    The subclass sets ``self._table`` (``{name: ParamSpec}``) once its parameters are
    declared; before that nothing is screened.
    """

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        """Set parameters as rclpy does, first refusing unknown names and wrong types.

        rclpy's own reasons for those do not name the parameter, and an empty name passes
        its check on undeclared names; here the reason names the parameter (clipped).
        """
        refused = self._screen(parameter_list)
        if refused is not None:
            return refused
        return super().set_parameters_atomically(parameter_list)

    def set_parameters(self, parameter_list: list[Parameter]) -> list[SetParametersResult]:
        """Set parameters one by one (see :meth:`set_parameters_atomically`)."""
        return [self.set_parameters_atomically([param]) for param in parameter_list]

    def _screen(self, params: Sequence[Parameter]) -> SetParametersResult | None:
        table = getattr(self, '_table', None)
        if table is None:
            return None
        for param in params:
            spec = table.get(param.name)
            if spec is None:
                if not (param.name and self.has_parameter(param.name)):
                    return self._reject(parameters.unknown_parameter(param.name, table))
                current = self.get_parameter(param.name).type_  # rclpy's own: use_sim_time...
                if (param.type_ != current
                        and not self.describe_parameter(param.name).dynamic_typing):
                    return self._reject(_type_error(param, _TYPE_WORDS[current.name]))
                if param.name == 'use_sim_time' and (
                        param.value != self.get_parameter('use_sim_time').value):
                    return self._reject(ParameterError(
                        'use_sim_time', 'is chosen when the node starts (its clock, its '
                                        'timers and the stamps it compares): restart the '
                                        'node with the other value'))
                continue
            if param.type_ != _PARAMETER_TYPES[spec.param_type]:
                return self._reject(_type_error(param, _TYPE_WORDS[spec.param_type]))
            try:
                parameters.check_value(spec, param.value)
            except ParameterError as exc:
                return self._reject(exc)
        return None

    def _reject(self, exc: ParameterError) -> SetParametersResult:
        self.get_logger().warning(f'parameter change rejected: {exc}')
        return SetParametersResult(successful=False, reason=str(exc))


def naming_the_change(exc: ParameterError, changed: Sequence[Parameter]) -> ParameterError:
    """Return the error of a rule between parameters, naming the changes that broke it.

    Such a rule names the field it checks (``finger.contact.length: must be ... > 0 for a
    line contact``), which may not be the one that was set (``finger.contact.shape``): the
    reason then ends with ``(setting finger.contact.shape)``.
    """
    names = [p.name for p in changed if p.name != exc.name]
    if not names:
        return exc
    suffix = f" (setting {parameters.clip(', '.join(names), parameters.MAX_NAME_CHARS)})"
    # Room for the suffix within the reason's length limit (clip() adds ~25 characters).
    rule = parameters.clip(exc.rule, parameters.MAX_REASON_CHARS - len(suffix) - 30)
    return ParameterError(exc.name, rule + suffix, exc.path)
