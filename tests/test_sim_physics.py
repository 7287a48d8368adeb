"""The simulated robot: it IS the paper's arm, rolls straight, turns, and obeys commands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from inprocess import TestableNode
from nav_msgs.msg import Odometry
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sim_helpers import (
    arm_gravity,
    arm_mass_matrix,
    publish_until,
    resume,
    t_of,
    trigger,
)
from std_msgs.msg import Float64MultiArray

from mm_sim_bridge.sim_node import SimNode
from mm_sim_bridge.world import World, WorldConfig
from smc_arm_controller.model import ArmModel
from smc_arm_controller.rollout import PAPER_Q0
from smc_core.functions import yaw_from_quaternion
from smc_ros.topics import stamp_seconds

BIG = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE,
                 history=HistoryPolicy.KEEP_LAST)
FREE_RUN = {"lockstep_topics": [], "start_paused": True, "command_timeout": 1000.0,
            "effort_timeout": 1000.0,
            "joint_damping": 0.0, "joint_coulomb": 0.0,   # the model is frictionless
            "initial_arm": list(PAPER_Q0)}


@pytest.fixture(scope="module")
def fixed_world():
    w = World(WorldConfig(fixed_base=True))
    yield w
    w.close()


@pytest.mark.parametrize("seed", range(10))
def test_pybullet_arm_equals_core_model(fixed_world, seed):
    import pybullet as pb

    q = np.random.default_rng(seed).uniform(-math.pi, math.pi, 3)
    model = ArmModel()
    R, g = model.R(q), model.g(q)
    np.testing.assert_allclose(arm_mass_matrix(fixed_world, q), R, rtol=1e-6,
                               atol=1e-6 * np.abs(R).max())
    np.testing.assert_allclose(arm_gravity(fixed_world, q), g, rtol=1e-6,
                               atol=1e-6 * max(1.0, np.abs(g).max()))
    # The hold mode's own gravity torque (from the links' masses, any URDF) agrees.
    for jid, qi in zip(fixed_world.arm_ids, q, strict=True):
        pb.resetJointState(fixed_world.robot, jid, qi, 0.0, physicsClientId=fixed_world.client)
    np.testing.assert_allclose(fixed_world.reader.gravity_torque(), g, rtol=1e-6,
                               atol=1e-6 * max(1.0, np.abs(g).max()))


def test_wheel_geometry_is_read_from_the_urdf(fixed_world):
    from smc_platform_controller.kinematics import GEOMETRY

    assert fixed_world.body.wheel_radius == pytest.approx(GEOMETRY.rw, abs=1e-12)
    assert fixed_world.body.wheel_separation == pytest.approx(GEOMETRY.Ld, abs=1e-12)
    assert fixed_world.body.base_height == pytest.approx(GEOMETRY.rw, abs=1e-12)


def test_payload_in_the_urdf_matches_the_analytic_payload():
    w = World(WorldConfig(fixed_base=True, payload=2.0))
    try:
        from smc_arm_controller.model import TABLE1
        q = np.array([0.3, 0.8, -0.5])
        model = ArmModel(TABLE1.with_payload(2.0))
        np.testing.assert_allclose(arm_mass_matrix(w, q), model.R(q), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(arm_gravity(w, q), model.g(q), rtol=1e-6, atol=1e-9)
        import pybullet as pb
        for jid, qi in zip(w.arm_ids, q, strict=True):
            pb.resetJointState(w.robot, jid, qi, 0.0, physicsClientId=w.client)
        q = w.arm_positions()   # as the sim holds it (a perturbed start moves it)
        np.testing.assert_allclose(w.reader.gravity_torque(), model.g(q), rtol=1e-6,
                                   atol=1e-9)
    finally:
        w.close()


def test_state_read_matches_the_matrix_formulas():
    """The per-step state read (plain floats) against the matrix formulas: base_link velocity
    v_com + omega x (p_link - p_com), rotated into the body frame by R^T."""
    import pybullet as pb

    w = World(WorldConfig(initial_arm=PAPER_Q0))
    try:
        w.set_wheels(1.0, 2.0)
        for k in range(400):
            w.step(np.array([5.0 * math.sin(k / 50), -3.0, 2.0]))
        s = w.reader.read(w.t, w.tau)
        cid = w.client
        com, _ = pb.getBasePositionAndOrientation(w.robot, physicsClientId=cid)
        lin, ang = (np.array(v) for v in pb.getBaseVelocity(w.robot, physicsClientId=cid))
        pos = np.array(s.position)
        rot = np.array(pb.getMatrixFromQuaternion(s.orientation)).reshape(3, 3)
        v_link = lin + np.cross(ang, pos - np.array(com))
        np.testing.assert_allclose(s.twist_body, np.r_[rot.T @ v_link, rot.T @ ang],
                                   rtol=1e-12, atol=1e-12)
        assert abs(s.twist_body[0]) > 0.1 and abs(s.twist_body[5]) > 0.1   # it moved
        assert s.pose[2] == pytest.approx(pb.getEulerFromQuaternion(s.orientation)[2])
        assert w.is_finite()
    finally:
        w.close()


def test_long_drives_are_not_divergence_but_a_spinning_arm_is():
    import pybullet as pb

    w = World(WorldConfig(fixed_base=True))
    try:
        pb.resetJointState(w.robot, w.wheel_ids[0], 5000.0, 10.0, physicsClientId=w.client)
        w.step(np.zeros(3))
        assert w.is_finite()   # a wheel 5000 rad on (about 800 turns): a long drive
        pb.resetJointState(w.robot, w.arm_ids[1], 2000.0, 0.0, physicsClientId=w.client)
        w.step(np.zeros(3))
        assert not w.is_finite()
        pb.resetJointState(w.robot, w.arm_ids[1], 0.0, math.nan, physicsClientId=w.client)
        w.step(np.zeros(3))
        assert not w.is_finite()
    finally:
        w.close()


def _run(params: dict, commands: dict, duration: float) -> list:
    """The sim in-process (no DDS): ``commands`` (topic -> message) delivered through its own
    subscriptions, then ``duration`` of sim time; the published ``/odom`` and
    ``/joint_states`` of every step, decoded."""
    n = TestableNode(SimNode, {**FREE_RUN, **params})
    try:
        for topic, msg in commands.items():
            n.feed(topic, msg)
        for _ in range(round(duration / n.node.p["dt"]) + 1):
            n.node.publish_state()
            assert n.node.advance() is None
        return (n.decoded("/odom", Odometry), n.decoded("/joint_states", JointState))
    finally:
        n.close()


def _drive(v: float, omega: float, duration: float) -> list:
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = v, omega
    return _run({"arm_idle": "hold"}, {"/cmd_vel": cmd}, duration)[0]


def test_straight_line_speed_and_drift():
    odoms = _drive(0.5, 0.0, 5.0)
    last = odoms[-1]
    assert last.twist.twist.linear.x == pytest.approx(0.5, rel=0.02)
    steady = [o for o in odoms if t_of(o) >= 1.0]
    x = np.array([o.pose.pose.position.x for o in steady])
    y = np.array([o.pose.pose.position.y for o in steady])
    assert x[-1] - x[0] > 2.0
    assert np.abs(y - y[0]).max() < 0.01
    assert last.header.frame_id == "odom" and last.child_frame_id == "base_link"
    # base_link (not the centre of mass) sits at the axle height, rw above the ground.
    assert last.pose.pose.position.z == pytest.approx(0.1, abs=2e-3)


def test_turn_rate():
    odoms = _drive(0.0, 1.0, 3.0)
    w = [o.twist.twist.angular.z for o in odoms if t_of(o) >= 2.0]
    assert np.mean(w) == pytest.approx(1.0, rel=0.02)
    yaw = np.unwrap([yaw_from_quaternion(o.pose.pose.orientation.x, o.pose.pose.orientation.y,
                                         o.pose.pose.orientation.z, o.pose.pose.orientation.w)
                     for o in odoms])
    t = np.array([t_of(o) for o in odoms])
    rate = np.polyfit(t[t >= 2.0], yaw[t >= 2.0], 1)[0]
    assert rate == pytest.approx(1.0, rel=0.02)


def test_constant_torque_on_joint_1_accelerates_at_tau_over_r11():
    q0 = np.array(PAPER_Q0)
    model = ArmModel()
    tau1 = 5.0
    g = model.g(q0)
    hold = Float64MultiArray(data=[tau1, g[1], g[2]])   # hold joints 2, 3 up
    _, states = _run({"fixed_base": True}, {"/effort_controller/commands": hold}, 0.1)
    assert states[0].effort[states[0].name.index("arm_joint_1")] == 0.0   # before the step
    t = np.array([t_of(m) for m in states])
    joints = [f"arm_joint_{i}" for i in (1, 2, 3)]
    q = np.array([[m.position[m.name.index(j)] for j in joints] for m in states])
    dq = np.array([[m.velocity[m.name.index(j)] for j in joints] for m in states])
    after = t > 0.001
    assert after.sum() > 80
    accel = np.polyfit(t[after], dq[after, 0], 1)[0]
    # The prediction is eq. (13) along the recorded states, R(q)^-1 (tau - M xi - g) for
    # joint 1 = (tau1 - h1(q, dq)) / r11(q).
    tau = np.array([tau1, g[1], g[2]])
    predicted = np.mean([model.forward_dynamics(qk, dqk, tau)[0]
                         for qk, dqk in zip(q[after], dq[after], strict=True)])
    assert accel == pytest.approx(predicted, rel=1e-3)
    assert np.abs(q[after] - q0).max() < 0.05          # still the configuration of the name
    assert predicted == pytest.approx(tau1 / model.R(q0)[0, 0], rel=1e-2)
    assert states[-1].effort[states[-1].name.index("arm_joint_1")] == pytest.approx(tau1)

def test_topics_stamps_bad_commands_timeout_and_reset(procs, probe):
    sim = procs.start("mm_sim_bridge", "sim", params={
        "lockstep_topics": [], "start_paused": True, "command_timeout": 0.3,
        "initial_arm": list(PAPER_Q0),
        "mode": "realtime", "real_time_factor": 1.0, "arm_idle": "zero"})
    clocks = probe.subscribe("/clock", Clock, qos=BIG)
    states = probe.subscribe("/joint_states", JointState, qos=BIG)
    odoms = probe.subscribe("/odom", Odometry, qos=BIG)
    eff = probe.publisher("/effort_controller/commands", Float64MultiArray)
    vel = probe.publisher("/cmd_vel", Twist)
    probe.wait_for_subscribers("/cmd_vel", timeout=30.0)
    probe.wait_for_subscribers("/effort_controller/commands", timeout=30.0)
    for topic in ("/clock", "/joint_states", "/odom"):
        probe.wait_for_publishers(topic, timeout=30.0)
    # Paused: each ~/step publishes the state of one control period and advances it.
    for _ in range(4):
        assert trigger(probe, "/sim/step").success
    probe.wait_until(lambda: len(states) >= 4 and len(odoms) >= 4 and len(clocks) >= 4, 20.0,
                     "state after four steps")
    probe.spin(0.2)
    assert len(states) == 4   # paused: nothing more
    for c, s, o in zip(clocks[:4], states[:4], odoms[:4], strict=True):
        assert stamp_seconds(c.clock) == t_of(s) == t_of(o)
    assert [round(t_of(s), 6) for s in states[:4]] == [0.0, 0.001, 0.002, 0.003]
    assert list(states[0].name) == ["left_wheel_joint", "right_wheel_joint", "arm_joint_1",
                                    "arm_joint_2", "arm_joint_3"]
    np.testing.assert_allclose(states[0].position[2:], PAPER_Q0, atol=1e-12)

    # Running in real time; a valid effort command is applied (seen as measured effort).
    resume(probe)
    arm_effort = lambda: list(states[-1].effort[2:])  # noqa: E731
    publish_until(probe, eff, Float64MultiArray(data=[1.0, 2.0, 3.0]),
                  lambda: arm_effort() == [1.0, 2.0, 3.0], "applied effort")
    # Wrong length and NaN are rejected: the applied effort stays, the sim keeps running.
    n = len(states)
    for pub, bad, logged in (
            (eff, Float64MultiArray(data=[1.0, 2.0]), "expected 3 efforts"),
            (eff, Float64MultiArray(data=[float("nan"), 0.0, 0.0]), "non-finite efforts"),
            (eff, b"\x00\x01\x00\x00\x05\x00\x00\x00",   # bytes that are no Float64MultiArray
             "/effort_controller/commands command rejected: malformed Float64MultiArray"),
            (vel, b"\x00\x01\x00\x00" + bytes(20), "malformed Twist")):   # a Twist cut short
        publish_until(probe, pub, bad, lambda t=logged: t in sim.output(), logged,
                      period=0.1)
    probe.wait_until(lambda: len(states) > n + 50, 10.0, "sim still running")
    assert arm_effort() == [1.0, 2.0, 3.0] or arm_effort() == [0.0, 0.0, 0.0]
    # Command timeout: 0.3 s after the last valid command the torque is zero.
    probe.wait_until(lambda: arm_effort() == [0.0, 0.0, 0.0], 10.0, "effort timeout")
    # cmd_vel then brake after the timeout.
    tw = Twist()
    tw.linear.x = 0.5
    publish_until(probe, vel, tw, lambda: odoms[-1].twist.twist.linear.x > 0.2, "base moving")
    probe.wait_until(lambda: abs(odoms[-1].twist.twist.linear.x) < 0.01, 10.0, "base braked")
    assert "braking" in sim.output()
    # Reset: back to t = 0 and the initial state.
    assert trigger(probe, "/sim/reset").success
    probe.wait_until(lambda: any(t_of(s) < 0.05 for s in states[n + 50:]), 10.0, "reset")
    after = next(s for s in states[n + 50:] if t_of(s) < 0.05)
    np.testing.assert_allclose(after.position[2:], PAPER_Q0, atol=0.05)
    assert sim.alive()


@pytest.mark.serial
def test_realtime_accounting_matches_stamped_answers_to_their_state(procs, probe):
    """A stamped cmd_vel answering the state of two periods ago: every period missed, with
    its true latency (about two periods); the unstamped effort answered at once: on time.
    Alone (``serial``): the answers come from this process's callbacks, and beside three
    workers it was descheduled past a 10 ms period in 53 of 198 periods once (the sim counted
    them missed, rightly)."""
    import re

    from geometry_msgs.msg import TwistStamped

    sim = procs.start("mm_sim_bridge", "sim", params={
        "mode": "realtime", "dt": 0.01, "duration": 2.0, "cmd_vel_stamped": True,
        "start_paused": True, "command_timeout": 1000.0,
        "effort_timeout": 1000.0})
    vel = probe.publisher("/cmd_vel", TwistStamped)
    eff = probe.publisher("/effort_controller/commands", Float64MultiArray)
    seen: list = []

    def on_odom(m: Odometry) -> None:
        seen.append(m.header.stamp)
        if len(seen) > 2:
            cmd = TwistStamped()
            cmd.header.stamp = seen[-3]
            vel.publish(cmd)

    probe.node.create_subscription(Odometry, "/odom", on_odom, 100)
    probe.node.create_subscription(
        JointState, "/joint_states",
        lambda m: eff.publish(Float64MultiArray(data=[0.0, 0.0, 0.0])), 100)
    probe.wait_for_subscribers("/cmd_vel", timeout=30.0)
    probe.wait_for_subscribers("/effort_controller/commands", timeout=30.0)
    probe.wait_for_publishers("/odom", timeout=30.0)
    probe.wait_for_publishers("/joint_states", timeout=30.0)
    resume(probe)
    probe.wait_until(lambda: not sim.alive(), 60.0, "the end of the run")
    out = sim.output()
    m = re.search(r"/cmd_vel \(matched by stamp\) p50 (\d+) p99 \d+ max \d+, missed (\d+) of "
                  r"(\d+); /effort_controller/commands \(unstamped: first after each state\) "
                  r"p50 (\d+) p99 \d+ max \d+, missed (\d+) of (\d+)", out)
    assert m, out
    vel_p50, vel_missed, periods, eff_p50, eff_missed, _ = map(int, m.groups())
    assert 190 <= periods <= 198   # from the first answer on both topics (state 3 or so)
    assert vel_missed == periods   # never the answer to its own period's state
    assert 19_000 < vel_p50 < 30_000   # two periods of 10 ms and a little
    assert eff_p50 < 9_000 and eff_missed < periods // 4


def test_a_paused_realtime_run_counts_no_overrun_and_its_rate_leaves_the_pause_out(
        procs, probe):
    """#41 item 4: paused, stepped by hand and resumed, a realtime run's figures add up: the
    pause is said and left out of the real-time factor, and no overrun comes of it."""
    import re

    sim = procs.start("mm_sim_bridge", "sim", params={
        "mode": "realtime", "dt": 0.01, "duration": 2.0, "start_paused": True,
        "command_timeout": 1000.0, "effort_timeout": 1000.0})
    eff = probe.publisher("/effort_controller/commands", Float64MultiArray)
    vel = probe.publisher("/cmd_vel", Twist)
    states: list[float] = []

    def answer(m: JointState) -> None:   # a controller answering every state at once
        states.append(t_of(m))
        eff.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))
        vel.publish(Twist())

    probe.node.create_subscription(JointState, "/joint_states", answer, 100)
    probe.wait_for_subscribers("/cmd_vel", timeout=30.0)
    probe.wait_for_subscribers("/effort_controller/commands", timeout=30.0)
    probe.wait_for_publishers("/joint_states", timeout=30.0)
    resume(probe)
    probe.wait_until(lambda: states and states[-1] >= 0.5, 30.0, "half a second run")
    resume(probe, paused=True)
    probe.spin(1.5)
    for _ in range(3):
        assert trigger(probe, "/sim/step").success
    resume(probe)
    probe.wait_until(lambda: not sim.alive(), 60.0, "the end of the run")
    out = sim.output()
    assert "sim: paused at t = " in out and out.count("sim: resumed at t = ") == 2
    m = re.search(r"in ([0-9.]+) s wall \(([0-9.]+) s of it paused\): real-time factor "
                  r"([0-9.]+)", out)
    assert m, out
    wall, paused, rtf = map(float, m.groups())
    d = re.search(r"(\d+) overruns \(the sim itself later than a period end; ([0-9.]+) ms", out)
    assert d, out
    dropped = float(d.group(2)) * 1e-3
    print(f"wall {wall} s, paused {paused} s, rtf {rtf}, {d.group(1)} overruns, "
          f"{dropped:.3f} s dropped")
    assert paused >= 1.5 and wall > paused + 1.9
    assert dropped < 0.5                        # the 1.5 s pause is no overrun
    assert rtf == pytest.approx(2.0 / (wall - paused), rel=0.02) and 0.7 < rtf < 1.1
