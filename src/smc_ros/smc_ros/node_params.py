"""Declare :class:`~smc_core.params.ParamSpec` parameters on an rclpy node (the thin ROS side).

Each spec becomes a parameter with a descriptor (description, numeric range, constraint text,
read-only flag). Every change is checked by the spec and then by the node's own
``on_change(values)`` hook, which builds the new controller configuration; a change that fails
either is rejected with the reason, so the node keeps running with its previous values.
"""

from __future__ import annotations

import array
import difflib
import sys
from collections.abc import Callable, Iterable
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from smc_core.params import ParamSpec

OnChange = Callable[[dict[str, Any]], str | None]


def _descriptor(spec: ParamSpec, name: str) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, description=spec.description, read_only=spec.read_only)
    d.additional_constraints = spec.constraint_text()
    if spec.kind is float and (spec.lo is not None or spec.hi is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.lo if spec.lo is not None else -sys.float_info.max),
            to_value=float(spec.hi if spec.hi is not None else sys.float_info.max),
            step=0.0)]
    elif spec.kind is int and (spec.lo is not None or spec.hi is not None):
        d.integer_range = [IntegerRange(
            from_value=int(spec.lo if spec.lo is not None else -(2**63)),
            to_value=int(spec.hi if spec.hi is not None else 2**63 - 1),
            step=1)]
    return d


_ARRAY_TYPES = {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
                str: Parameter.Type.STRING_ARRAY, bool: Parameter.Type.BOOL_ARRAY}


def _ros_type(spec: ParamSpec) -> Parameter.Type:
    if spec.kind is list:
        if spec.item_kind is None:
            raise ValueError(f"{spec.name}: an empty list default needs ParamSpec.item")
        return _ARRAY_TYPES[spec.item_kind]
    return Parameter.Type.from_parameter_value(spec.default)


def to_python(value: Any) -> Any:
    """Parameter values as plain Python: arrays (``array.array``, tuples) become lists."""
    if isinstance(value, list | tuple | array.array):
        return list(value)
    return value


#: Parameters rclpy itself declares or reads on every node: never reported as unknown.
ROS_OWN_PARAMETERS = ("use_sim_time", "start_type_description_service")
ROS_OWN_PREFIXES = ("qos_overrides.",)


class ParameterBinder:
    """Declares specs on ``node``, keeps their current values and validates every change.

    Start-up values (``-p`` and ``--params-file`` overrides) are checked here, before rclpy
    sees them: an int for a float parameter is taken as that float, and an invalid value
    raises ``ValueError`` with one line per parameter naming the value and the constraint
    (the node's runner turns it into exit code 2), instead of rclpy's own exception."""

    def __init__(self, node: Node, specs: Iterable[tuple[str, ParamSpec]], on_change: OnChange):
        self._node = node
        self._specs: dict[str, ParamSpec] = {}
        self._on_change = on_change
        self.values: dict[str, Any] = {}
        overrides = getattr(node, "_parameter_overrides", {})
        errors: list[str] = []
        for name, spec in specs:
            self._specs[name] = spec
            value = spec.default
            if name in overrides:
                value = self._python(name, overrides[name].value)
                err = spec.validate(value, name)
                if err:
                    errors.append(err)
                    value = spec.default
            kind = _ros_type(spec)
            if spec.kind is list and not spec.default:
                # An empty list has no type of its own (rclpy would take a byte array).
                node.declare_parameter(name, kind, _descriptor(spec, name),
                                       ignore_override=True)
                node.set_parameters([Parameter(name, kind, value)])
            else:
                node.declare_parameter(name, spec.default, _descriptor(spec, name),
                                       ignore_override=True)
                if value != spec.default:
                    node.set_parameters([Parameter(name, kind, value)])
            self.values[name] = value
        if errors:
            raise ValueError("invalid parameter(s): " + "; ".join(errors))
        err = self.check(self.values)
        if err:
            raise ValueError(f"invalid parameters: {err}")
        node.add_on_set_parameters_callback(self._on_set)

    def _python(self, name: str, value: Any) -> Any:
        spec = self._specs[name]
        value = to_python(value)
        if value is None and spec.kind is list:
            return []   # a YAML "[]" override carries no element type: empty list
        return spec.coerce(value)

    def check(self, values: dict[str, Any]) -> str | None:
        for name, value in values.items():
            spec = self._specs.get(name)
            if spec is not None:
                err = spec.validate(value, name)
                if err:
                    return err
        return self._on_change(values)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self.values)
        for p in params:
            if p.name in self._specs:
                proposed[p.name] = self._python(p.name, p.value)
        err = self.check(proposed)
        if err:
            self._node.get_logger().warn(f"parameter change rejected: {err}")
            return SetParametersResult(successful=False, reason=err)
        self.values = proposed
        return SetParametersResult(successful=True)


def unknown_overrides(node: Node) -> list[str]:
    """One line per start-up override (``-p`` or this node's ``--params-file`` section) that
    names no declared parameter, with the nearest declared name: a misspelt key would
    otherwise leave the node silently on its default."""
    overrides = getattr(node, "_parameter_overrides", {})
    declared = [n for n in node._parameters if n not in ROS_OWN_PARAMETERS]
    lines = []
    for name in sorted(overrides):
        if name in node._parameters or name.startswith(ROS_OWN_PREFIXES):
            continue
        near = difflib.get_close_matches(name, declared, n=1, cutoff=0.5)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        lines.append(f"unknown parameter '{name}' ignored{hint}")
    return lines
