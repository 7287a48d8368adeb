"""Shared pieces of the simulator tests."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from std_srvs.srv import SetBool, Trigger

from smc_core.node_runtime import stamp_seconds


def resume(probe, paused: bool = False) -> None:
    client = probe.wait_for_service(SetBool, "/sim/pause", timeout=30.0)
    assert probe.call(client, SetBool.Request(data=paused)).success


def trigger(probe, name: str):
    client = probe.wait_for_service(Trigger, name, timeout=30.0)
    return probe.call(client, Trigger.Request())


def t_of(msg) -> float:
    return stamp_seconds(msg.header.stamp)


def step_until(probe, box: list[Any], done: Callable[[Any], bool], what: str,
               timeout: float = 30.0) -> None:
    """While the sim is paused: one ``~/step`` at a time until the newest message in ``box``
    satisfies ``done`` (a command sent just before can take a moment more to arrive when one
    side of a match comes late)."""
    def step() -> bool:
        n = len(box)
        assert trigger(probe, "/sim/step").success
        probe.wait_until(lambda: len(box) > n, 10.0, "the stepped state")
        return done(box[-1])
    probe.wait_until(step, timeout, what)
