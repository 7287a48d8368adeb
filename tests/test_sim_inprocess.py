"""The sim node's logic in-process (no DDS): bad and stale commands, exploding physics,
tip-over detection, the idle arm's damping, and the default loop closed in-process."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest
from inprocess import InProcessLoop, TestableNode

from mm_sim_bridge.sim_node import EXIT_DIVERGED, SimNode
from mm_sim_bridge.world import World, WorldConfig
from smc_arm_controller.rollout import PAPER_Q0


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
        n.node.inputs.commands["/cmd_vel"].value = (1.0, 0.0)   # driving when it is pushed
        n.node.inputs.commands["/cmd_vel"].t_received = 0.0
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
        assert world.tilt() > 0.2 and world.max_tilt[0] == world.tilt()
    finally:
        n.close()


def test_normal_driving_is_no_tip_over_and_reset_is_the_other_choice():
    n = TestableNode(SimNode, {"on_divergence": "reset", "arm_idle": "hold",
                                  "initial_arm": list(PAPER_Q0)})
    try:
        world = n.node.world
        cmd = n.node.inputs.commands["/cmd_vel"]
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
        tilt, at = world.max_tilt   # the run's largest tilt outlives the reset
        assert tilt > 0.2 and 2.0 < at < 2.3
    finally:
        n.close()


def test_the_default_joint_damping_lets_an_idle_arm_settle():
    """An arm with no torque (no controller, arm_idle zero) falls and swings; the default
    damping and friction bring it to rest hanging down, where the undamped one swings on."""
    damped = World(WorldConfig(initial_arm=PAPER_Q0))   # the sim's default friction
    free = World(WorldConfig(initial_arm=PAPER_Q0, joint_damping=0.0, joint_coulomb=0.0))
    try:
        for _ in range(25000):   # 25 s: the damped arm is below 1e-4 rad/s from 20 s on
            damped.step(np.zeros(3))
            free.step(np.zeros(3))
        assert damped.is_finite() and free.is_finite()
        assert np.abs(damped.state().dq[2:]).max() < 1e-3
        assert np.abs(free.state().dq[2:]).max() > 0.1
    finally:
        damped.close()
        free.close()


def _effort(*values: float):
    from std_msgs.msg import Float64MultiArray

    return Float64MultiArray(data=list(values))


def test_bad_commands_are_rejected_and_the_last_valid_one_kept():
    """Through the sim's own subscriptions (their wire decode path): wrong length, NaN and
    bytes that are no message are rejected, one line per kind; efforts beyond effort_limit
    are clamped."""
    from geometry_msgs.msg import Twist

    n = TestableNode(SimNode, {"effort_limit": 50.0, "command_timeout": 1000.0,
                               "effort_timeout": 1000.0})
    try:
        eff = n.node.inputs.commands["/effort_controller/commands"]
        n.feed("/effort_controller/commands", _effort(1.0, 2.0, 3.0))
        assert eff.value == [1.0, 2.0, 3.0]
        for bad in (_effort(1.0, 2.0), _effort(float("nan"), 0.0, 0.0),
                    b"\x00\x01\x00\x00\x05\x00\x00\x00"):
            n.feed("/effort_controller/commands", bad)
            assert eff.value == [1.0, 2.0, 3.0]
        n.feed("/effort_controller/commands", _effort(1.0, 2.0, 3.0))   # same kind again
        assert n.log.count("expected 3 efforts", "warning") == 1
        assert n.log.count("non-finite efforts", "warning") == 1
        assert n.log.count("malformed Float64MultiArray", "warning") == 1
        n.feed("/effort_controller/commands", _effort(80.0, -90.0, 10.0))
        assert eff.value == [50.0, -50.0, 10.0] and n.log.count("clamped to +-50") == 1
        vel = n.node.inputs.commands["/cmd_vel"]
        tw = Twist()
        tw.linear.x, tw.angular.z = 0.5, 0.1
        n.feed("/cmd_vel", tw)
        tw.linear.x = float("inf")
        n.feed("/cmd_vel", tw)
        n.feed("/cmd_vel", b"\x00\x01\x00\x00" + bytes(20))
        assert tuple(vel.value) == (0.5, 0.1)
        assert n.log.count("non-finite v/omega") == 1 and n.log.count("malformed Twist") == 1
        assert vel.arrivals == 3 and eff.arrivals == 6   # each one an answer for lockstep
    finally:
        n.close()


def test_stale_commands_brake_the_base_and_hold_the_arm():
    """The base's command is held for command_timeout (0.2 s here), the arm's effort only for
    effort_timeout (0.05 s, the default): a torque is not safe to hold."""
    n = TestableNode(SimNode, {"command_timeout": 0.2, "initial_arm": list(PAPER_Q0)})
    try:
        world = n.node.world
        from geometry_msgs.msg import Twist

        tw = Twist()
        tw.linear.x = 1.0
        n.feed("/cmd_vel", tw)
        n.feed("/effort_controller/commands", _effort(0.0, 0.0, 0.0))
        for _ in range(40):
            assert n.node.advance() is None
        assert world.wheel_targets == [10.0, 10.0]   # 1 m/s on 0.1 m wheels
        assert n.log.count("last command") == 0
        for _ in range(20):   # past effort_timeout (sim time in lockstep)
            n.node.advance()
        q_then = world.arm_positions()
        assert n.log.count("/effort_controller/commands: last command 0.05") == 1
        assert n.log.count("(> effort_timeout 0.05 s): arm idle") == 1
        assert world.wheel_targets == [10.0, 10.0] and n.log.count("/cmd_vel: last") == 0
        for _ in range(150):   # past command_timeout
            n.node.advance()
        assert world.wheel_targets == [0.0, 0.0]
        assert n.log.count("/cmd_vel: last command 0.2") == 1
        assert n.log.count("(> command_timeout 0.2 s): braking") == 1
        for _ in range(500):
            n.node.advance()
        # Held where the arm was when its commands stopped (it fell a little before that).
        np.testing.assert_allclose(world.arm_positions(), q_then, atol=0.05)
    finally:
        n.close()


def test_exploding_physics_resets_the_world_when_asked():
    n = TestableNode(SimNode, {"fixed_base": True, "effort_limit": 1e15,
                               "command_timeout": 1000.0, "effort_timeout": 1000.0,
                               "on_divergence": "reset",
                               "joint_damping": 0.0, "joint_coulomb": 0.0})
    try:
        n.feed("/effort_controller/commands", _effort(1e14, 1e14, 1e14))
        for _ in range(20000):   # the joints spin up to PyBullet's cap, 100 rad/s: 10 s
            assert n.node.advance() is None   # reset, not stopped
            if n.log.count("resetting the world"):
                break
        assert n.log.count("physics state non-finite or exploding", "error") == 1
        assert n.node.world.t == 0.0 and n.node.world.is_finite()
        assert n.node.inputs.commands["/effort_controller/commands"].value is None   # forgotten
    finally:
        n.close()


@pytest.mark.slow
def test_no_parameters_at_all_keep_the_robot_still_and_upright_for_60_s():
    """sim, platform_controller and arm_controller with no parameters (the default robot, the
    controllers holding what they first see), closed in lockstep for 60 s of sim time: the
    base stays upright and in place, the arm where it started."""
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode

    nodes = [TestableNode(SimNode), TestableNode(PlatformControllerNode),
             TestableNode(ArmControllerNode)]
    try:
        loop = InProcessLoop(*nodes)
        world = nodes[0].node.world
        start, tilt, drift, arm = world.state().pose, 0.0, 0.0, 0.0
        for k in range(60000):
            assert loop.step() is None, nodes[0].log.lines
            if k % 100 == 0:
                s = world.state()
                tilt = max(tilt, world.tilt())
                drift = max(drift, math.dist(s.pose[:2], start[:2]))
                arm = max(arm, float(np.abs(world.arm_positions()).max()))
        assert world.t == pytest.approx(60.0)
        assert tilt < 0.02 and drift < 0.02 and arm < 1e-2, (tilt, drift, arm)
        for n in nodes:
            assert not [line for level, line in n.log.lines if level in ("warning", "error")]
    finally:
        for n in nodes:
            n.close()


def test_gravity_is_the_sites_in_the_sim_and_in_the_arm_model(make_node):
    """A site's own g (3.71 m/s^2) in both: the sim's gravity torque on the arm is the arm
    controller's model's, and differs from the default's."""
    from smc_arm_controller.node import ArmControllerNode

    sim = make_node(SimNode, gravity=3.71, fixed_base=True, initial_arm=[0.3, 0.8, -0.5])
    arm = make_node(ArmControllerNode, gravity=3.71)
    default = make_node(ArmControllerNode)
    q = sim.node.world.arm_positions()
    tau = sim.node.world.reader.gravity_torque()
    np.testing.assert_allclose(tau, arm.node.model.g(q), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(default.node.model.g(q) * 3.71 / 9.8, tau, rtol=1e-6, atol=1e-6)
    assert np.abs(tau).max() > 5.0


def test_the_sim_says_when_it_is_paused_and_resumed(make_node):
    """#41 item 9: one line per change of ~/pause, with the world's time; none for a request
    that changes nothing."""
    from std_srvs.srv import SetBool

    from mm_sim_bridge.sim_node import SimNode
    from mm_sim_bridge.sim_services import on_pause

    n = make_node(SimNode, mode="lockstep", start_paused=True)
    for on in (True, False, False, True):
        res = on_pause(n.node, SetBool.Request(data=on), SetBool.Response())
        assert res.success and res.message == ("paused" if on else "running")
    assert n.log.count("sim: resumed at t = 0.000 s (~/pause)", "info") == 1
    assert n.log.count("sim: paused at t = 0.000 s (~/pause)", "info") == 1


@pytest.mark.parametrize("robot", ["paper", "vendor"])
def test_after_a_sim_reset_the_same_nodes_run_the_fresh_run_bit_for_bit(robot, request):
    """The sim reset (``~/reset``) 0.4 s into a run, the controllers going on: each sees its
    input time go back (one warning) and starts over, and the 0.3 s after the reset are the
    first 0.3 s bit for bit (every state of the sim), as if all three had been started anew:
    trials can run on the same processes. Before the platform's limits started over too, the
    first command after a reset was limited by the old run's last envelope (the arm's pose
    then) and the runs parted at the second step. The paper scenario, and the vendor-style
    robot's circle (its URDF to both controllers)."""
    from inprocess import closed_loop, decode_all
    from loop import paper_params
    from sensor_msgs.msg import JointState

    if robot == "paper":
        (pf, arm, sim), describe = paper_params(), ("platform",)
    else:
        import vendor_robot as vr

        (pf, arm, sim), describe = (vr.circle_params(request.getfixturevalue("vendor")),
                                    ("platform", "arm"))

    def states(kept: list) -> list[tuple]:
        msgs = decode_all(kept, JointState)
        kept.clear()
        return [(m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.position),
                 tuple(m.velocity)) for m in msgs]

    with closed_loop(sim, pf, arm, 0.4, keep=("/joint_states",), describe=describe) as (
            s, p, a, loop):
        first = states(loop.kept["/joint_states"])[:300]
        s.node.reset_world()
        for _ in range(300):
            assert loop.step() is None, s.log.lines
        assert states(loop.kept["/joint_states"]) == first
        for node in (p, a):
            assert node.log.count("input time went backwards", "warning") == 1


def test_on_duration_pause_holds_the_run_at_its_end_and_a_reset_runs_it_again(make_node):
    """``on_duration: pause``: at ``duration`` the last state goes out, the run's line is
    logged, and the sim holds (``~/step`` and ``~/pause false`` say why) until ``~/reset``,
    which starts a new run: ``~/pause false`` then runs it, the same run bit for bit, its
    steps counted from zero. The sim's own loop (``run``), served by an executor that answers
    the services once the run has ended, as ``rclpy`` would serve a request then."""
    from std_srvs.srv import SetBool, Trigger

    from mm_sim_bridge.sim_services import ENDED, on_pause, on_reset, on_step

    sim = make_node(SimNode, lockstep_topics=[], duration=0.05, on_duration="pause")
    node, runs, stop = sim.node, [], type("Stop", (), {"requested": False})()

    class Executor:
        def spin_once(self, timeout_sec: float = 0.0) -> None:
            if not node.ended or stop.requested:
                return
            runs.append((node.world.t, node.steps, list(sim.out["/joint_states"])))
            sim.out["/joint_states"].clear()
            if len(runs) == 2:
                stop.requested = True
                return
            assert on_step(node, Trigger.Response()).message == ENDED
            assert ENDED in on_pause(node, SetBool.Request(data=False),
                                     SetBool.Response()).message
            assert node.ended and node.gate.paused is False
            assert on_reset(node, Trigger.Response()).success
            assert node.world.t == 0.0 and node.steps == 0 and not node.ended
            on_pause(node, SetBool.Request(data=True), SetBool.Response())
            on_pause(node, SetBool.Request(data=False), SetBool.Response())

    assert node.run(Executor(), stop) == 0
    (t1, steps1, first), (t2, steps2, second) = runs
    assert t1 == pytest.approx(0.05) and t2 == pytest.approx(0.05)
    assert steps1 == steps2 == 50 and len(first) == 51
    assert second == first
    lines = [t for lv, t in sim.log.lines if "duration 0.05 s reached after 50 steps" in t]
    assert len(lines) == 2 and sim.log.count(f"sim: {ENDED}", "info") == 2
