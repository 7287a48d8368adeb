"""Shared pieces of the simulator tests."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from std_srvs.srv import SetBool, Trigger

from smc_ros.topics import stamp_seconds


def resume(probe, paused: bool = False) -> None:
    client = probe.wait_for_service(SetBool, "/sim/pause", timeout=30.0)
    assert probe.call(client, SetBool.Request(data=paused), resend=2.0).success


def trigger(probe, name: str):
    """``~/reset`` or ``~/step``; a reset (idempotent) is asked again if its reply is lost, a
    step never (two would step twice)."""
    client = probe.wait_for_service(Trigger, name, timeout=30.0)
    return probe.call(client, Trigger.Request(),
                      resend=2.0 if name.endswith("/reset") else None)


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


# -- the simulated arm's dynamics, as PyBullet computes them (for model checks) ---------------
def _movable(world) -> list[int]:
    import pybullet as pb

    cid = world.client
    return [j for j in range(pb.getNumJoints(world.robot, physicsClientId=cid))
            if pb.getJointInfo(world.robot, j, physicsClientId=cid)[2] != pb.JOINT_FIXED]


def arm_mass_matrix(world, q_arm) -> np.ndarray:
    """PyBullet's joint-space inertia of the arm joints (fixed base, other joints at 0)."""
    import pybullet as pb

    order = _movable(world)
    pos = {j: 0.0 for j in order} | dict(zip(world.arm_ids, map(float, q_arm), strict=True))
    M = np.array(pb.calculateMassMatrix(world.robot, [pos[j] for j in order],
                                        physicsClientId=world.client))
    idx = [order.index(j) for j in world.arm_ids]
    return M[np.ix_(idx, idx)]


def arm_gravity(world, q_arm) -> np.ndarray:
    """PyBullet's inverse dynamics at rest: the torques that hold the arm (= g(q))."""
    import pybullet as pb

    order = _movable(world)
    pos = {j: 0.0 for j in order} | dict(zip(world.arm_ids, map(float, q_arm), strict=True))
    zeros = [0.0] * len(order)
    tau = pb.calculateInverseDynamics(world.robot, [pos[j] for j in order], zeros, zeros,
                                      physicsClientId=world.client)
    return np.array([tau[order.index(j)] for j in world.arm_ids])



def assert_gravity_torques_match(world, model, seed: int, draws: int = 5) -> None:
    """The sim's gravity torques (from its links' masses) equal ``model.g(q)`` on random arm
    poses (PyBullet's link states carry about 7 significant digits)."""
    import pybullet as pb

    rng = np.random.default_rng(seed)
    for _ in range(draws):
        q = rng.uniform(-1.5, 1.5, len(world.arm_ids))
        for jid, qi in zip(world.arm_ids, q, strict=True):
            pb.resetJointState(world.robot, jid, qi, 0.0, physicsClientId=world.client)
        np.testing.assert_allclose(world.reader.gravity_torque(), model.g(q), rtol=1e-6,
                                   atol=1e-5)
