"""The base of every control law in the suite, arm and platform alike (no rclpy).

A law declares its parameters as :class:`~smc_core.params.ParamSpec` (``SPECS``: its
:meth:`Law.group`), takes them checked (a node's binder checks each value once; values by name
are checked here), stores them in its ``configure`` hook, and computes its unlimited output in
``raw``; the subsystem's base class (``ArmLaw``, ``PlatformLaw``) applies the limits. The
laws of a subsystem sit in a registry (name -> class) that :func:`make` builds from.
"""

from __future__ import annotations

from typing import Any, ClassVar

from smc_core.params import ParamGroup, ParamSpec, ParamValues


class Law:
    name: ClassVar[str] = ""
    #: "paper" (the paper's law as printed), "improved" (fixes its weaknesses) or
    #: "baseline" (a textbook law to compare with).
    role: ClassVar[str] = "improved"
    SPECS: ClassVar[tuple[ParamSpec, ...]] = ()

    def __init__(self, params: ParamValues | None = None, **values: Any) -> None:
        """``params``: the law's values as checked already (a node's parameter binder); or
        the values by name, checked here (offline tools, tests)."""
        if params is None:
            params = self.group().validated(values)
        elif values:
            raise TypeError("give the law's parameters as checked values or by name, not both")
        self.params = params
        self.configure(**params)

    @classmethod
    def group(cls) -> ParamGroup:
        """The law's parameters, declared on a node under the law's name (``ntsm.K``)."""
        return ParamGroup(cls.name, cls.SPECS)

    def configure(self, **values: Any) -> None:
        """Store the law's own parameters (validated); raise ``ValueError`` on a bad
        combination. Default: each becomes an attribute of the same name."""
        for key, value in values.items():
            setattr(self, key, value)

    def reset(self) -> None:
        """Forget internal state (integrators, the last command); called on a reference or
        time reset."""

    def continue_from(self, old: Law) -> None:
        """Take over ``old``'s internal state where it means the same here (a runtime
        parameter change must not make the output jump)."""

    def raw(self, *args: Any) -> Any:
        """The law's output before the subsystem's limits, with its sliding variables."""
        raise NotImplementedError


def by_role(registry: dict[str, type[Law]], role: str) -> tuple[str, ...]:
    """The names of ``registry``'s laws of ``role``, in registry order."""
    return tuple(name for name, cls in registry.items() if cls.role == role)


def make(registry: dict[str, type[Law]], kind: str, name: str, *args: Any,
         **params: Any) -> Law:
    """The law ``name`` of ``registry`` (``kind``: "arm", "platform", for the message) built
    with ``args`` and its ``params`` (validated; raises ``ValueError``)."""
    if name not in registry:
        raise ValueError(f"unknown {kind} law {name!r}; choose one of {', '.join(registry)}")
    return registry[name](*args, **params)
