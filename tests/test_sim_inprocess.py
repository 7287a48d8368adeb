"""The sim node's logic in-process (no DDS): tip-over detection and the idle arm's damping."""

from __future__ import annotations

import numpy as np
import pybullet as pb
from inprocess import TestableNode

from mm_sim_bridge.sim_node import EXIT_DIVERGED, SimNode
from mm_sim_bridge.world import World, WorldConfig
from smc_arm_controller.offline import PAPER_Q0


def _push(world: World, force: float) -> None:
    """A sideways shove at the top of the arm."""
    tip = world.link_index["arm_link_3"]
    pos = pb.getLinkState(world.robot, tip, physicsClientId=world.client)[0]
    pb.applyExternalForce(world.robot, tip, [0.0, force, 0.0], pos, pb.WORLD_FRAME,
                          physicsClientId=world.client)


def test_a_side_push_that_tips_the_base_is_reported_and_the_base_braked():
    n = TestableNode(SimNode, {"arm_idle": "hold", "initial_arm": list(PAPER_Q0)})
    try:
        world = n.node.world
        n.node.commands["/cmd_vel"].value = (1.0, 0.0)   # driving when it is pushed
        n.node.commands["/cmd_vel"].t_received = 0.0
        code = None
        for k in range(3000):
            if k < 300:
                _push(world, 900.0)
            code = n.node.advance()
            if code is not None:
                break
        assert code == EXIT_DIVERGED
        assert n.log.count("tip-over: the base is tilted", "error") == 1
        assert world.wheel_targets == [0.0, 0.0]
        assert world.tilt() > 0.2
    finally:
        n.close()


def test_normal_driving_is_no_tip_over_and_reset_is_the_other_choice():
    n = TestableNode(SimNode, {"on_divergence": "reset", "arm_idle": "hold",
                                  "initial_arm": list(PAPER_Q0)})
    try:
        world = n.node.world
        cmd = n.node.commands["/cmd_vel"]
        for _ in range(2000):   # 2 s at the default limits: 1.5 m/s, turning at 2 rad/s
            cmd.value, cmd.t_received = (1.5, 2.0), world.t
            assert n.node.advance() is None
        assert world.tilt() < 0.1 and n.log.count("tip-over") == 0
        for _ in range(300):
            _push(world, 900.0)
            assert n.node.advance() is None   # reset, not stopped
            if n.log.count("tip-over"):
                break
        assert n.log.count("resetting the world") == 1
        assert world.t == 0.0 and world.tilt() < 1e-6
    finally:
        n.close()


def test_the_default_joint_damping_lets_an_idle_arm_settle():
    """An arm with no torque (no controller, arm_idle zero) falls and swings; the default
    damping and friction bring it to rest hanging down, where the undamped one swings on."""
    damped = World(WorldConfig(initial_arm=PAPER_Q0))   # the sim's default friction
    free = World(WorldConfig(initial_arm=PAPER_Q0, joint_damping=0.0, joint_coulomb=0.0))
    try:
        for _ in range(60000):
            damped.step(np.zeros(3))
            free.step(np.zeros(3))
        assert damped.is_finite() and free.is_finite()
        assert np.abs(damped.state().dq[2:]).max() < 1e-3
        assert np.abs(free.state().dq[2:]).max() > 0.1
    finally:
        damped.close()
        free.close()
