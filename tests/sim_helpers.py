"""Shared pieces of the simulator tests."""

from __future__ import annotations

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
