"""Declarative parameter specifications (pure Python, no rclpy).

A :class:`ParamSpec` carries a parameter's default, description and constraints. The control
laws publish their specs (a :class:`ParamGroup` each), the nodes declare them to ROS with
descriptors and ranges (:mod:`smc_ros.node_params`) and the offline tools validate CLI input
with the same specs, so each constraint is written once. A checked group comes back as
:class:`ParamValues` (read-only, typed by its specs), which a law takes as it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

Check = Callable[[Any], str | None]


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, human description and constraints.

    ``lo``/``hi`` bound a number (or every element of a number array), ``choices`` enumerates
    the allowed strings, ``length`` fixes an array's size, ``check`` adds a custom rule that
    returns an error message or ``None``.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    min_length: int | None = None
    check: Check | None = field(default=None, compare=False)
    read_only: bool = False
    item: type | None = None   # element type of a list parameter whose default is empty

    @property
    def item_kind(self) -> type | None:
        """Element type of a list parameter (from its default, else :attr:`item`)."""
        if self.kind is not list:
            return None
        return type(self.default[0]) if self.default else self.item

    @property
    def kind(self) -> type:
        """Python type of the value (bool, int, float, str or list)."""
        return type(self.default)

    def constraint_text(self) -> str:
        parts: list[str] = []
        if self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            parts.append(f"in [{lo}, {hi}]")
        if self.choices:
            parts.append("one of " + ", ".join(self.choices))
        if self.length is not None:
            parts.append(f"{self.length} elements")
        if self.min_length is not None:
            parts.append(f"at least {self.min_length} elements")
        return "; ".join(parts)

    def coerce(self, value: Any) -> Any:
        """``value`` in this parameter's type where that loses nothing: an int (or a list of
        ints) for a float parameter becomes a float (list), as a YAML file or ``-p x:=1``
        gives it. Anything else is returned unchanged, for :meth:`validate` to judge."""
        def num(v: Any) -> Any:
            return float(v) if isinstance(v, int) and not isinstance(v, bool) else v

        if self.kind is float:
            return num(value)
        if self.item_kind is float and isinstance(value, list | tuple):
            return [num(v) for v in value]
        return value

    def validate(self, value: Any, label: str | None = None) -> str | None:
        """Return why ``value`` is invalid for this parameter, or ``None`` if it is valid.
        The message names the parameter as ``label`` (default: its own name), the value and
        the constraint it breaks."""
        name = label or self.name
        err = _check_type(self, value, name)
        if err:
            return err
        items = list(value) if isinstance(value, list | tuple) else [value]
        is_seq = isinstance(value, list | tuple)
        if self.length is not None and is_seq and len(items) != self.length:
            return f"{name} needs {self.length} elements, got {len(items)}: {value!r}"
        if self.min_length is not None and len(items) < self.min_length:
            return f"{name} needs at least {self.min_length} elements, got {len(items)}"
        for v in items:
            if isinstance(v, float) and not math.isfinite(v):
                return f"{name} must be finite, got {v}"
            if isinstance(v, int | float) and not isinstance(v, bool):
                if self.lo is not None and v < self.lo:
                    return f"{name} = {v} is below its minimum {self.lo:g}"
                if self.hi is not None and v > self.hi:
                    return f"{name} = {v} is above its maximum {self.hi:g}"
            if self.choices is not None and v not in self.choices:
                return f"{name} = {v!r} is not one of {', '.join(self.choices)}"
        if self.check is not None:
            return self.check(value)
        return None


def _check_type(spec: ParamSpec, value: Any, name: str) -> str | None:
    kind = spec.kind
    if kind is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is list:
        ok = isinstance(value, list | tuple)
        elem = spec.item_kind
        if ok and elem is not None:
            if elem is float:
                ok = all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            else:
                ok = all(isinstance(v, elem) for v in value)
    else:
        ok = isinstance(value, kind)
    if not ok:
        want = kind.__name__
        if kind is list and spec.item_kind is not None:
            want = f"a list of {spec.item_kind.__name__}"
        return f"{name} must be {want}, got {type(value).__name__} {value!r}"
    return None


def odd_positive_int(name: str) -> Check:
    """A check for an odd positive integer (the exponents p, q of a terminal surface)."""

    def check(v: Any) -> str | None:
        if v <= 0 or v % 2 == 0:
            return f"{name} must be an odd positive integer, got {v}"
        return None

    return check


class ParamValues(Mapping[str, Any]):
    """A group's parameter values, each one checked by its spec, read-only: a mapping of the
    specs' names (``**gains`` passes them on) with attribute access (``gains.K``).

    :meth:`ParamGroup.validated` makes one from unchecked input; :meth:`checked` wraps values
    that were checked already (the node's parameter binder checks each value once, as it is
    set), so nothing downstream validates them again."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]) -> None:
        object.__setattr__(self, "_values", {k: list(v) if isinstance(v, list | tuple) else v
                                             for k, v in values.items()})

    @classmethod
    def checked(cls, values: Mapping[str, Any]) -> ParamValues:
        """Values already checked by their specs (the caller's word for it)."""
        return cls(values)

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __getattr__(self, name: str) -> Any:
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"no parameter {name!r} (has {', '.join(self._values)})"
                                 ) from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("parameter values are read-only")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._values!r})"


@dataclass(frozen=True)
class ParamGroup:
    """Parameters declared together under one prefix: a law's gains (``ntsm`` -> the node's
    ``ntsm.K``, ``ntsm.phi``...), the platform's ``limits``, a ``reference``; ``""`` for a
    node's own top-level parameters."""

    prefix: str
    specs: tuple[ParamSpec, ...]

    def declared(self) -> list[tuple[str, ParamSpec]]:
        """``(node parameter name, spec)`` for each spec."""
        return [(f"{self.prefix}.{s.name}" if self.prefix else s.name, s) for s in self.specs]

    def validated(self, values: Mapping[str, Any]) -> ParamValues:
        """The defaults with ``values`` over them, each checked by its spec; ``ValueError``
        naming the first bad or unknown one."""
        specs = {s.name: s for s in self.specs}
        unknown = set(values) - set(specs)
        if unknown:
            raise ValueError(f"{self.prefix or 'the node'} has no parameter(s) "
                             f"{', '.join(sorted(unknown))}")
        full = {s.name: s.default for s in self.specs} | dict(values)
        for key, value in full.items():
            err = specs[key].validate(value)
            if err:
                raise ValueError(err)
        return ParamValues.checked(full)


class NodeValues(ParamValues):
    """Every parameter of a node, checked, read-only: by its declared name
    (``values["ntsm.K"]``, as ROS names it), by group (``values.group("ntsm")``: the law's
    :class:`ParamValues`, keyed by the specs' own names) and as attributes (``values.law`` for
    a top-level parameter, ``values.reference`` for a group)."""

    __slots__ = ("_groups",)

    def __init__(self, groups: Sequence[ParamGroup], flat: Mapping[str, Any]) -> None:
        super().__init__(flat)
        merged: dict[str, dict[str, Any]] = {}
        for g in groups:
            merged.setdefault(g.prefix, {}).update(
                {s.name: flat[name] for name, s in g.declared()})
        object.__setattr__(self, "_groups", {p: ParamValues.checked(v)
                                             for p, v in merged.items()})

    def group(self, prefix: str) -> ParamValues:
        return self._groups[prefix]

    def __getattr__(self, name: str) -> Any:
        if name in self._groups and name:
            return self._groups[name]
        root = self._groups.get("")
        if root is not None and name in root:
            return root[name]
        raise AttributeError(f"no parameter or group {name!r}")
