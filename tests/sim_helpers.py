"""Shared pieces of the simulator tests."""

from __future__ import annotations

import time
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


def publish_until(probe, pub, msg, done: Callable[[], bool], what: str,
                  timeout: float = 20.0, period: float = 0.05) -> None:
    """Publish ``msg`` every ``period`` until ``done()``: the sim takes its commands best
    effort (latest wins), so a single message sent right after the match may be lost, as a
    controller's next command would replace it."""
    last = [0.0]

    def check() -> bool:
        if done():
            return True
        if time.monotonic() - last[0] >= period:
            pub.publish(msg)
            last[0] = time.monotonic()
        return False
    probe.wait_until(check, timeout, what)


def step_until(probe, box: list[Any], done: Callable[[Any], bool], what: str,
               timeout: float = 30.0, send: Callable[[], None] | None = None) -> None:
    """While the sim is paused: one ``~/step`` at a time until the newest message in ``box``
    satisfies ``done``; ``send()`` before each step publishes the command again (the sim
    takes commands best effort: one sent right after the match may be lost)."""
    def step() -> bool:
        if send is not None:
            send()
        n = len(box)
        assert trigger(probe, "/sim/step").success
        probe.wait_until(lambda: len(box) > n, 10.0, "the stepped state")
        return done(box[-1])
    probe.wait_until(step, timeout, what)
