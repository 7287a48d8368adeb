"""The static stability model (smc_platform_controller.stability, eqs. S1-S4) against the
simulator: the robot on flat ground, its wheels braked, its casters given friction (the
slope must tip it, not slide it) and its arm locked in a pose, gravity tilted slowly toward
one side until the base lifts off a contact; the slope it tipped at
against the model's ``atan(d / h)``, for the paper robot and the iiwa robot in two arm poses
each, toward the front (over the wheel axle) and the right (over the wheel-caster edge).
Measured: the simulated slope within 0.6 % of the model's in all eight (the issue asks 10 %;
the test holds 3 %)."""

from __future__ import annotations

import math
import re

import numpy as np
import pybullet as pb
import pytest

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT, urdf_path
from mm_sim_bridge.world import World, WorldConfig
from smc_platform_controller.stability import (
    DIRECTIONS,
    StabilityError,
    StabilityModel,
    traction_polygon,
)
from smc_ros import wire

G = 9.8
#: The sweep of the slope [rad/s] (slow: quasi-static) and the tilt that counts as tipped.
RATE, LIFTED = 0.05, 0.03

POSES = {"paper": [(1.0, 0.9, 0.4), (0.0, 0.3, 0.6)],
         "iiwa": [(0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0), (1.2, 0.8, 0.0, -0.6, 0.0, 0.5, 0.0)]}
ROBOTS = {"paper": PAPER_ROBOT, "iiwa": IIWA_ROBOT}


def tipping_slope(robot: str, pose, direction: str, start: float) -> float:
    """The slope [rad] toward ``direction`` at which the simulated robot lifts off."""
    spec = ROBOTS[robot]
    world = World(WorldConfig(robot=spec, initial_arm=tuple(pose), joint_damping=0.0,
                              joint_coulomb=0.0))
    try:
        n = len(spec.arm_joints)
        pb.setJointMotorControlArray(world.robot, world.arm_ids, pb.POSITION_CONTROL,
                                     targetPositions=list(pose), forces=[5000.0] * n,
                                     physicsClientId=world.client)
        world.set_wheels(0.0, 0.0)
        for link in spec.caster_links:   # no sliding: the slope tips the robot, not slides it
            pb.changeDynamics(world.robot, world.link_index[link], lateralFriction=1.5,
                              physicsClientId=world.client)
        ux, uy = DIRECTIONS[direction]
        phi = start
        while phi < 1.2:
            s, c = math.sin(phi), math.cos(phi)
            pb.setGravity(G * s * ux, G * s * uy, -G * c, physicsClientId=world.client)
            world.wheels.apply()
            pb.stepSimulation(physicsClientId=world.client)
            world.t += world.config.dt
            world._state = None
            if world.tilt() > LIFTED:
                return phi - LIFTED   # the base has turned by LIFTED since it lifted
            phi += RATE * world.config.dt
        raise AssertionError(f"{robot} {pose} never tipped toward {direction}")
    finally:
        world.close()


@pytest.mark.parametrize("robot", ["paper", "iiwa"])
@pytest.mark.parametrize("pose", [0, 1])
@pytest.mark.parametrize("direction", ["front", "right"])
def test_the_static_margin_is_the_simulated_robots_within_10_percent(robot, pose, direction):
    spec = ROBOTS[robot]
    q = POSES[robot][pose]
    model = StabilityModel(urdf_path(spec).read_text(), spec.base_link, spec.wheel_joints,
                           spec.caster_links)
    predicted = model.margins(dict(zip(spec.arm_joints, q, strict=True))).tip_angle(direction)
    assert 0.1 < predicted < 1.0
    simulated = tipping_slope(robot, q, direction, start=0.6 * predicted)
    assert simulated == pytest.approx(predicted, rel=0.03), (predicted, simulated)


def test_the_paper_arm_at_q0_tips_the_robot_at_0_21_rad_forward():
    """The figures of the field report (#28): forward pitch 0.21 rad, roll 0.45 rad; the base
    brakes at most 2.0 m/s^2 with the arm there, accelerates at 9.8."""
    m = StabilityModel(urdf_path(PAPER_ROBOT).read_text(), "base_link",
                       PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)
    g = m.margins(dict(zip(PAPER_ROBOT.arm_joints, (1.0, 0.9, 0.4), strict=True)))
    assert g.tip_angle("front") == pytest.approx(0.205, abs=0.005)
    assert g.tip_angle("right") == pytest.approx(0.463, abs=0.005)
    assert g.acceleration("rear") == pytest.approx(2.03, abs=0.02)     # braking
    assert g.acceleration("front") == pytest.approx(9.83, abs=0.05)
    assert m.mass == pytest.approx(73.0)
    assert np.allclose(m.contacts[:, 2], -0.1)


def test_a_description_without_contacts_is_refused():
    urdf = urdf_path(PAPER_ROBOT).read_text()
    with pytest.raises(StabilityError, match="not in the URDF: nosuch"):
        StabilityModel(urdf, "base_link", PAPER_ROBOT.wheel_joints, ["nosuch"])
    with pytest.raises(StabilityError, match="'arm_link_1' has no collision shape"):
        StabilityModel(urdf, "base_link", PAPER_ROBOT.wheel_joints, ["arm_link_1"])
    # no caster touching the ground: the casters' collisions taken out
    bare = re.sub(r'(<link name="(left|right)_caster">.*?)<collision>.*?</collision>', r"\1",
                  urdf)
    with pytest.raises(StabilityError, match="2 distinct ground contacts"):
        StabilityModel(bare, "base_link", PAPER_ROBOT.wheel_joints, [])


def test_the_casters_found_are_the_casters_named():
    """(G1): with caster_links empty the paper robot's two casters are found in its collision
    geometry (nothing else reaches the ground), and the model is the named one's."""
    urdf = urdf_path(PAPER_ROBOT).read_text()
    named = StabilityModel(urdf, "base_link", PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)
    found = StabilityModel(urdf, "base_link", PAPER_ROBOT.wheel_joints, [])
    assert sorted(found.found.supports) == ["left_caster", "right_caster"]
    assert found.found.found and not named.found.found
    assert np.allclose(found.polygon, named.polygon)
    assert np.allclose(found.traction, named.traction)


# -- the platform controller with stability.enabled ---------------------------------------------

def _odom_bytes(t: float, x: float, v: float = 0.0) -> bytes:
    from smc_ros import wire

    sec, nanosec = wire.split_seconds(t)
    return wire.encode_odometry(sec, nanosec, "odom", "base_link", (x, 0.0, 0.1),
                                (0.0, 0.0, 0.0, 1.0), (v, 0.0, 0.0), (0.0, 0.0, 0.0))


def _joint_bytes(t: float, q) -> bytes:
    from smc_ros import wire

    sec, nanosec = wire.split_seconds(t)
    names = list(PAPER_ROBOT.arm_joints)
    return wire.encode_joint_state(sec, nanosec, "", names, list(q), [0.0] * 3, [0.0] * 3)


def _cmds(n) -> list[tuple[float, float]]:
    from geometry_msgs.msg import Twist

    return [(m.linear.x, m.angular.z) for m in n.decoded("/cmd_vel", Twist)]


def _last_v(n) -> float:
    """The speed of the last command sent."""
    from geometry_msgs.msg import Twist

    return n.last("/cmd_vel", Twist).linear.x


@pytest.mark.slow
def test_commands_stay_in_the_margins_and_the_watchdog_ramps_to_rest(make_node):
    """Without the URDF yet, the fallback: the first command from rest rises at 1 m/s^2.
    With it and the arm at q(0): the line at 1.5 m/s, then the odometry stops: every
    watchdog tick brakes by at most (2.03 / 1.5) m/s^2 x 0.02 s, on to rest: a ramp, not a
    step to zero."""
    from std_msgs.msg import String

    from smc_platform_controller.node import PlatformControllerNode

    n = make_node(PlatformControllerNode, **{"stability.enabled": True, "law": "smc",
                                             "reference.type": "line", "reference.v_r": 1.5,
                                             "state_timeout": 0.1})
    n.feed("/odom", _odom_bytes(1e-3, 0.0))
    assert _cmds(n)[-1][0] == pytest.approx(1e-3, rel=1e-6)      # 1 m/s^2 x 1 ms
    n.feed("/robot_description", String(data=urdf_path(PAPER_ROBOT).read_text()))
    assert n.log.count("stability: the robot's margins from /robot_description") == 1
    x = v = 0.0
    for k in range(2, 1500):
        t = k * 1e-3
        n.feed("/joint_states", _joint_bytes(t, (1.0, 0.9, 0.4)))
        n.feed("/odom", _odom_bytes(t, x, v))
        v = _last_v(n)
        x += v * 1e-3
    assert v == pytest.approx(1.5)
    n.watchdog(after=0.12)   # stale from 0.1 s: tripped, the first step of the ramp sent
    speeds = [_last_v(n)]
    for _ in range(80):
        n.watchdog(after=0.02)
        speeds.append(_last_v(n))
    steps = -np.diff([1.5, *speeds])
    brake = 2.03 / 1.5
    assert steps.max() <= brake * 0.02 * 1.01 and steps.max() > 0.5 * brake * 0.02
    assert speeds[0] > 1.4 and speeds[-1] == 0.0


def test_the_command_starts_from_where_the_driven_wheels_are(make_node, paper_urdf):
    """(S9) A driver that lags (its wheels held at rest while the commands rise) is not asked
    more than ``driver_lead`` beyond where its wheels are, whatever the last command was; a
    driver that keeps up is not held back (the same ramp as with no wheel speeds at all).
    Joint states without the wheels: one warning, the commands from the last one sent. The
    paper robot's margins bear the turn-rate jump of a 2 m/s^2 driver (4 rad/s^2 against
    the 15 its margins bear at rest): by default its lagging driver is left to catch up."""
    from std_msgs.msg import String

    from smc_platform_controller.node import PlatformControllerNode

    drive = StabilityModel(paper_urdf, "base_link", list(PAPER_ROBOT.wheel_joints), []).drive
    assert drive.separation == pytest.approx(0.5) and drive.left == (True, False)
    names = [*PAPER_ROBOT.arm_joints, *drive.joints]

    def run(wheels: str, accel: float = 100.0) -> list[tuple[float, float]]:
        n = make_node(PlatformControllerNode, **{"law": "smc", "reference.type": "line",
                                                 "reference.v_r": 1.5,
                                                 "stability.driver_acceleration": accel})
        n.feed("/robot_description", String(data=paper_urdf))
        v = 0.0
        for k in range(1, 300):
            t = k * 1e-3
            rim = {"rest": 0.0, "follow": v}.get(wheels)
            qd = [0.0] * 3 + ([rim / r for r in drive.rims] if rim is not None else [])
            sec, nanosec = wire.split_seconds(t - 5e-4)
            n.feed("/joint_states", wire.encode_joint_state(
                sec, nanosec, "", names if rim is not None else names[:3],
                [0.0] * len(qd), qd, [0.0] * len(qd)))
            n.feed("/odom", _odom_bytes(t, 0.0, 0.0))
            v = _last_v(n)
        warned = n.log.count("stability: /joint_states carries no finite velocity of every "
                             "wheel in left_wheel_joint, right_wheel_joint: commands are "
                             "limited from the last one sent, not from where the wheels are "
                             "(eq. S9)")
        assert (warned == 1) == (wheels == "none" and accel == 100.0), n.log
        return _cmds(n)

    lead = 0.05
    held, followed, unknown = run("rest"), run("follow"), run("none")
    # the anchor within the lead, and one step of the envelope (the 1 kHz step's share)
    assert max(v for v, _ in held) <= lead + 0.005 and held[-1][0] > lead
    assert followed[-1][0] > 0.2 and followed == unknown
    assert run("rest", accel=2.0) == unknown


def test_copies_of_a_state_never_push_the_step_befores_joint_state_out(make_node):
    """A lockstep sim held up sends its state again and again: the envelope at the next
    update still follows the joint state of the step before (the newest older than the
    odometry), as without the copies; the poll's history (POLLED_IN) holds them all."""
    from std_msgs.msg import String

    from smc_platform_controller.node import PlatformControllerNode
    from smc_ros.qos import POLLED_IN

    urdf = String(data=urdf_path(PAPER_ROBOT).read_text())
    centres = []
    for before, copies in ((1.6, 1), (1.6, 50), (0.2, 1)):
        n = make_node(PlatformControllerNode, **{"law": "smc", "reference.type": "line"})
        n.feed("/robot_description", urdf)
        n.feed("/joint_states", _joint_bytes(0.999, (0.0, before, 0.0)))   # the step before's
        for _ in range(copies):   # this step's, sent again and again
            n.feed("/joint_states", _joint_bytes(1.0, (0.0, 0.2, 0.0)))
        n.feed("/odom", _odom_bytes(1.0, 0.0))
        centres.append(n.node.stability.envelope.c)
    one, many, other = centres
    assert np.array_equal(one, many) and np.abs(one - other).max() > 0.01   # q2 moves the CoM
    assert POLLED_IN.depth >= 1000   # 3 ms copies of a state held up for 3 s


def test_a_malformed_joint_state_is_named_and_the_one_before_it_used(make_node):
    """The envelope's joint states are kept with their header only; the body of the one an
    update reads is decoded then: a body cut short or with fewer positions than names is
    one warning line, and the update takes the sample before it."""
    from std_msgs.msg import String

    from smc_platform_controller.node import PlatformControllerNode
    from smc_ros import wire

    urdf = String(data=urdf_path(PAPER_ROBOT).read_text())
    sec, nanosec = wire.split_seconds(0.9995)
    short = wire.encode_joint_state(sec, nanosec, "", list(PAPER_ROBOT.arm_joints),
                                    [0.0, 0.2], [0.0] * 3, [0.0] * 3)
    for bad, line in ((_joint_bytes(0.9995, (0.0, 0.2, 0.0))[:60], "malformed JointState"),
                      (short, "3 names but 2 positions")):
        centres = []
        for feed_bad in (False, True):
            n = make_node(PlatformControllerNode, **{"law": "smc", "reference.type": "line"})
            n.feed("/robot_description", urdf)
            n.feed("/joint_states", _joint_bytes(0.999, (0.0, 1.6, 0.0)))
            if feed_bad:
                n.feed("/joint_states", bad)
            n.feed("/odom", _odom_bytes(1.0, 0.0))
            centres.append(n.node.stability.envelope.c)
            assert (n.log.count(line) == 1) == feed_bad, n.log
        assert np.array_equal(*centres)


@pytest.mark.slow
def test_a_hard_stop_with_the_arm_leaning_forward(make_node):
    """The base on a line at 1.5 m/s with the arm leaning forward (braking margin 1.71 m/s^2),
    told to stop at 3 s (the reference switched to hold): without the margins it brakes at
    the wheels' 2 m/s^2 and tips over (0.2 rad); with them it ramps down and stays level
    (largest tilt 7e-7 rad, measured)."""
    from inprocess import InProcessLoop, TestableNode
    from std_msgs.msg import String

    from mm_bringup import scenario
    from mm_sim_bridge.sim_node import EXIT_DIVERGED, SimNode
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode

    tilts = {}
    for enabled in (False, True):
        nodes = [TestableNode(SimNode, scenario.sim_params(5.0, initial_arm=[math.pi / 2, 1.2,
                                                                            0.3])),
                 TestableNode(PlatformControllerNode, {
                     "law": "smc", "reference.type": "line", "reference.v_r": 1.5,
                     "stability.enabled": enabled}),
                 TestableNode(ArmControllerNode, {"reference.type": "hold"})]
        try:
            sim, pf, _ = nodes
            if enabled:
                pf.feed("/robot_description", String(data=sim.node.world.urdf))
            loop = InProcessLoop(*nodes)
            code = None
            for k in range(5000):
                if k == 3000:
                    assert pf.set(**{"reference.type": "hold"}).successful
                code = loop.step()
                if code is not None:
                    break
            tilts[enabled] = (sim.node.world.max_tilt[0], code)
        finally:
            for node in nodes:
                node.close()
    assert tilts[False][0] > 0.1 and tilts[False][1] == EXIT_DIVERGED
    assert tilts[True][0] < 0.01 and tilts[True][1] is None


def _largest_yaw_rate(odometry: list) -> float:
    """The largest |yaw rate| of the sim's odometry (bytes, read by the suite's own decoder:
    a tenth of rclpy's cost a message, over thousands of them)."""
    return max((abs(wire.decode_odometry(m).angular[2]) for m in odometry), default=0.0)


def _partitioned(cut: set[str] | None, at: float = 0.2, down: float = 2.0,
                 duration: float = 3.0, pf_extra: dict | None = None,
                 arm_extra: dict | None = None, **sim_extra
                 ) -> tuple[float, int | None, float]:
    """The paper scenario in lockstep with a link cut for ``down`` seconds from ``at``:
    ``cut`` the command topics that do not reach the sim (the controllers still see its
    states), or None for a partition (nothing passes either way; the controllers' steady
    clocks run with the sim's and their watchdogs fire). The sim holds each topic's last
    command for its timeout, then brakes the base / holds the arm. The largest tilt, the
    sim's fault code and the base's largest yaw rate (a spin-out shows there)."""
    from inprocess import InProcessLoop, TestableNode
    from std_msgs.msg import String

    from mm_bringup import scenario
    from mm_sim_bridge.sim_node import SimNode
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode

    nodes = [TestableNode(SimNode, scenario.sim_params(duration, **sim_extra)),
             TestableNode(PlatformControllerNode, scenario.platform_params(**(pf_extra or {}))),
             TestableNode(ArmControllerNode, scenario.arm_params(**(arm_extra or {})))]
    try:
        sim, *controllers = nodes
        if (pf_extra or {}).get("stability.enabled", True):
            controllers[0].feed("/robot_description", String(data=sim.node.world.urdf))
        loop = InProcessLoop(*nodes, keep=("/odom",))
        links = [(wanted, set(wanted)) for src, dst, wanted in loop.routes
                 if (src is sim) != (dst is sim) and (cut is None or dst is sim)]
        code = None
        for k in range(round(duration / 1e-3)):
            down_now = round(at / 1e-3) <= k < round((at + down) / 1e-3)
            for wanted, topics in links:
                if down_now:
                    wanted.difference_update(topics if cut is None else cut)
                else:
                    wanted.update(topics)
            for c in controllers:
                if down_now and cut is None:
                    c.watchdog(1e-3)
                else:
                    c.now += 1e-3
            code = loop.step()
            if code is not None:
                break
        return sim.node.world.max_tilt[0], code, _largest_yaw_rate(loop.kept["/odom"])
    finally:
        for node in nodes:
            node.close()


#: The suite's defaults before #28: the base's last command held 0.5 s, the arm's too, no
#: stability limits, no blend back to the arm's reference.
BEFORE = {"effort_timeout": 0.5, "pf_extra": {"stability.enabled": False},
          "arm_extra": {"rejoin.gap": 0.0}}


@pytest.mark.slow
def test_the_partition_tip_over_is_the_arms_held_effort_not_the_bases_hold_and_brake():
    """#28's tip-over (the link down 2 s, 0.2 s into the paper scenario), in lockstep, with
    the defaults it was measured with: the base's command held 0.5 s and then braked, the arm
    still commanded, leaves the base level (0.005 rad, as without a partition); the arm's
    last effort held 0.5 s, the base still commanded, tips the robot over (0.204 rad at
    0.58 s), as losing both does; held for 0.05 s instead (effort_timeout) it does not."""
    from mm_sim_bridge.sim_node import EXIT_DIVERGED

    base, arm = "/cmd_vel", "/effort_controller/commands"
    tilt, code, _ = _partitioned({base}, **BEFORE)
    assert code is None and tilt < 0.02, tilt
    tilt, code, _ = _partitioned({arm}, **BEFORE)
    assert code == EXIT_DIVERGED and tilt > 0.2, tilt
    tilt, code, _ = _partitioned({base, arm}, **{**BEFORE, "effort_timeout": 0.05})
    assert code is None and tilt < 0.18, tilt


@pytest.mark.slow
@pytest.mark.parametrize("at", [0.2, 0.4, 0.6, 3.0])
def test_a_partition_leaves_the_robot_level_with_the_defaults(at):
    """Nothing passes for 2 s, ``at`` seconds into the paper scenario (the controllers'
    watchdogs fire, the sim brakes the base after command_timeout and holds the arm after
    effort_timeout), then the link is back: with the defaults (stability limits, the arm's
    blend back to its reference) the largest tilt is the run's without a partition (0.0050
    rad, measured; at 0.2 s 0.0075 rad, as the link goes down; limit 0.05, the issue's 0.1);
    with the old defaults (:data:`BEFORE`) the robot tipped over
    at 0.2 s (0.204 rad) and at 3.0 s (on link-up: 0.201 rad at 6.24 s, as #28's field runs
    did), 0.061-0.071 rad at 0.4-0.6 s."""
    from mm_sim_bridge.sim_node import EXIT_DIVERGED

    # 7 s, as the field runs: a limiter that left the base hunting for its path after
    # link-up let the arm's reach spin it out and tip it near 6 s (measured on a branch: up to
    # 0.17 rad at 6.1 s after the 0.2 s partition, in-process too)
    tilt, code, yaw_rate = _partitioned(None, at=at, duration=7.0)
    assert code is None and tilt < 0.05, tilt
    # and no spin-out: the turn rate stays what was commanded (at most omega_max, 3 rad/s;
    # measured 2.0-2.5). With the support polygon alone the base spun at up to 8.9 rad/s
    # after the partition at 0.2 s (9.7 with the yaw bound but not the traction region,
    # 2.2 with the physics perturbed: a spin-out hangs on the last bits)
    assert yaw_rate < 3.3, yaw_rate
    if at == 3.0:   # the catch-up after link-up, as it was
        tilt, code, _ = _partitioned(None, at=at, duration=7.0, **BEFORE)
        assert code == EXIT_DIVERGED and tilt > 0.2, tilt


def test_the_traction_region_is_where_both_wheels_stay_loaded():
    """(S2b) The paper robot (wheels at the front corners, casters behind): the triangle of
    the wheel contacts and the diagonals' crossing. A support triangle is its own region (no
    contact can be spared), and wheels on edges (not corners) do not cut it."""
    m = StabilityModel(urdf_path(PAPER_ROBOT).read_text(), "base_link",
                       PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)
    assert np.allclose(m.traction, [[0.0, -0.25], [0.0, 0.25], [-0.3125, 0.0]])
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert np.allclose(traction_polygon(tri, tri[:2]), tri)
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    assert np.allclose(traction_polygon(square, np.array([[0.0, -1.0], [0.0, 1.0]])), square)


@pytest.mark.slow
@pytest.mark.parametrize("q", [(0.0, 1.6, 0.0), (-0.5, 1.6, 2.0), (1.0, 0.9, 0.4)])
def test_the_base_spins_out_where_the_traction_region_ends(q):
    """The turn's lateral acceleration unloads the inner wheel long before the robot would
    tip; with one wheel on the ground and frictionless casters nothing holds the yaw and the
    base spins out. The traction region's edge (S2b, no safety factor: 2.26, 2.20 and 3.67
    m/s^2 here; the support polygon allows 4.25, 4.62 and 4.89) is where: at 0.85 of it the
    base holds its turn, at 1.15 it spins out. Measured, yaw-rate error at 0.85/0.95/1.05/
    1.15 of it: 0.29/0.41/5.3/5.1, 0.31/0.49/7.7/7.7 and 0.07/6.7/6.4/5.6 rad/s (with the
    arm at q(0) the onset is between 0.85 and 0.95)."""
    from spin_out import drive  # scripts/spin_out.py: the drive with the arm held

    from smc_platform_controller.motion_limits import Envelope

    m = StabilityModel(urdf_path(PAPER_ROBOT).read_text(), "base_link",
                       PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)
    margins = m.margins(dict(zip(PAPER_ROBOT.arm_joints, q, strict=True)))
    limit = Envelope.of(margins, m.traction, 1.0).lateral(0.0)[1]
    assert 2.0 < limit < 0.8 * Envelope.of(margins, m.polygon, 1.0).lateral(0.0)[1]
    v = 1.5
    assert drive(q, v, 0.85 * limit / v, duration=3.5)[0] < 0.5
    assert drive(q, v, 1.15 * limit / v, duration=3.5)[0] > 2.0


@pytest.mark.parametrize("traction", [True, False])
def test_a_hard_turn_with_the_arm_reaching_back_is_held_not_spun_out(traction):
    """The arm held reaching back (q = (0, 1.6, 0): the centre of mass 13 cm behind the
    axle), the platform told to drive a circle at 1.5 m/s and 1.6 rad/s (2.4 m/s^2, past
    this pose's spin-out onset of 2.25 but inside the support polygon's 2.83 at the safety
    factor): with the traction region in the limits (the default) the command stays at
    what keeps both wheels loaded (measured: v omega at most 1.2 m/s^2) and the base turns
    as commanded; with the support polygon alone the base spins out (yaw rate off by 3.4
    rad/s in the second half, 5.2 at most; before the yaw bound was in the limits it also
    tipped over, 0.200 rad)."""
    from geometry_msgs.msg import Twist
    from inprocess import InProcessLoop, TestableNode
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from mm_bringup import scenario
    from mm_sim_bridge.sim_node import SimNode
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode

    nodes = [TestableNode(SimNode, scenario.sim_params(4.0, initial_arm=[0.0, 1.6, 0.0])),
             TestableNode(PlatformControllerNode, {
                 "law": "smc", "reference.type": "circle", "reference.v_r": 1.5,
                 "reference.omega_r": 1.6, "stability.traction": traction}),
             TestableNode(ArmControllerNode, {"reference.type": "hold"})]
    try:
        sim, pf, arm = nodes
        pf.feed("/robot_description", String(data=sim.node.world.urdf))
        loop = InProcessLoop(*nodes, keep=("/odom", "/cmd_vel"))
        for _ in range(4000):
            pf.now += 1e-3
            arm.now += 1e-3
            assert loop.step() is None
        turn = [deserialize_message(m, Odometry).twist.twist.angular.z
                for m in loop.kept["/odom"]]
        cmds = [deserialize_message(m, Twist) for m in loop.kept["/cmd_vel"]]
    finally:
        for node in nodes:
            node.close()
    # each command against the turn rate of the state after it, over the last 2 s
    n = min(len(turn) - 1, len(cmds))
    error = np.abs(np.array(turn[1:n + 1]) - [c.angular.z for c in cmds[:n]])[n // 2:]
    lateral = max(abs(c.linear.x * c.angular.z) for c in cmds)
    if traction:
        assert error.max() < 0.3 and lateral < 1.9, (error.max(), lateral)
    else:
        assert error.max() > 2.0, error.max()
