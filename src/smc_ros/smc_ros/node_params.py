"""Declare :class:`~smc_core.params.ParamSpec` parameters on an rclpy node (the thin ROS side).

Each spec becomes a parameter with a descriptor (description, numeric range, constraint text,
read-only flag). A change is validated in rclpy's on-set callback: by the specs, then by the
node's ``validate(candidate, previous)``, which builds what the change needs (a new law) or
raises ``ValueError`` with the reason, so a rejected change leaves the node as it was. The
side effects come after the set, in the post-set callback: ``install(values, previous,
prepared)`` with what ``validate`` built (rclpy's and rclcpp's separation of the two).
"""

from __future__ import annotations

import array
import difflib
import sys
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from smc_core.params import NodeValues, ParamGroup, ParamSpec

#: ``validate(candidate, previous)``: what the change needs, or ``ValueError`` (``previous``
#: is None for the start-up values).
Validate = Callable[[NodeValues, NodeValues | None], Any]
#: ``install(values, previous, prepared)``: the side effects of an accepted change.
Install = Callable[[NodeValues, NodeValues | None, Any], None]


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
    """Declares the ``groups`` on ``node``, keeps their current values (:attr:`values`, a
    read-only :class:`~smc_core.params.NodeValues`), checks every change once and installs
    the accepted ones. Create it once the node holds everything ``install`` uses.

    Start-up values (``-p`` and ``--params-file`` overrides) are checked here, before rclpy
    sees them: an int for a float parameter is taken as that float, and an invalid value
    raises ``ValueError`` with one line per parameter naming the value and the constraint
    (the node's runner turns it into exit code 2), instead of rclpy's own exception. Each
    value is checked by its spec once; ``validate`` and ``install`` get the checked values
    and pass a group on as it is (a law takes its :class:`~smc_core.params.ParamValues`
    without checking them again)."""

    def __init__(self, node: Node, groups: Sequence[ParamGroup],
                 validate: Validate | None = None, install: Install | None = None):
        self._node = node
        self._groups = tuple(groups)
        self._specs: dict[str, ParamSpec] = dict(
            item for g in self._groups for item in g.declared())
        self._validate = validate
        self._install = install
        self._pending: tuple[NodeValues, Any] | None = None
        overrides = getattr(node, "_parameter_overrides", {})
        errors: list[str] = []
        flat: dict[str, Any] = {}
        for name, spec in self._specs.items():
            value = spec.default
            if name in overrides:
                value = self._python(name, overrides[name].value)
                err = spec.validate(value, name)
                if err:
                    errors.append(err)
                    value = spec.default
            self._declare(name, spec, value)
            flat[name] = value
        if errors:
            raise ValueError("invalid parameter(s): " + "; ".join(errors))
        self.values = NodeValues(self._groups, flat)
        try:
            prepared = self._prepare(self.values, None)
        except ValueError as exc:
            raise ValueError(f"invalid parameters: {exc}") from None
        if self._install is not None:
            self._install(self.values, None, prepared)
        node.add_pre_set_parameters_callback(self._as_declared)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _as_declared(self, params: list[Parameter]) -> list[Parameter]:
        """An integer (or integer array) for a float parameter, as ``ros2 param set NODE
        limits.v_max 1`` sends it, is taken as the float it means, as at start-up (rclpy
        would refuse it: expected DOUBLE, got INTEGER)."""
        out = []
        for p in params:
            spec = self._specs.get(p.name)
            if spec is not None and spec.kind is float and p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            elif (spec is not None and spec.kind is list and spec.item_kind is float
                  and p.type_ == Parameter.Type.INTEGER_ARRAY):
                p = Parameter(p.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in p.value])
            out.append(p)
        return out

    def _declare(self, name: str, spec: ParamSpec, value: Any) -> None:
        node, kind = self._node, _ros_type(spec)
        if spec.kind is list and not spec.default:
            # An empty list has no type of its own (rclpy would take a byte array).
            node.declare_parameter(name, kind, _descriptor(spec, name), ignore_override=True)
            node.set_parameters([Parameter(name, kind, value)])
        else:
            node.declare_parameter(name, spec.default, _descriptor(spec, name),
                                   ignore_override=True)
            if value != spec.default:
                node.set_parameters([Parameter(name, kind, value)])

    def _python(self, name: str, value: Any) -> Any:
        spec = self._specs[name]
        value = to_python(value)
        if value is None and spec.kind is list:
            return []   # a YAML "[]" override carries no element type: empty list
        return spec.coerce(value)

    def _prepare(self, values: NodeValues, previous: NodeValues | None) -> Any:
        """What the node's ``validate`` builds for ``values`` (``ValueError``: rejected)."""
        return None if self._validate is None else self._validate(values, previous)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        ours = [p for p in params if p.name in self._specs]
        if not ours:   # rclpy's own (use_sim_time...): nothing of ours to check or install
            self._pending = None
            return SetParametersResult(successful=True)
        flat = dict(self.values)
        err = None
        for p in ours:
            flat[p.name] = self._python(p.name, p.value)
            err = err or self._specs[p.name].validate(flat[p.name], p.name)
        if err is None:
            proposed = NodeValues(self._groups, flat)
            try:
                self._pending = (proposed, self._prepare(proposed, self.values))
            except ValueError as exc:
                err = str(exc)
        if err is not None:
            self._pending = None
            self._node.get_logger().warn(f"parameter change rejected: {err}")
            return SetParametersResult(successful=False, reason=err)
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        """The change is set: install what its validation built."""
        if self._pending is None:
            return
        (values, prepared), self._pending = self._pending, None
        previous, self.values = self.values, values
        if self._install is not None:
            self._install(values, previous, prepared)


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
