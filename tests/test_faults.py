"""Fault injection: over real DDS, exploding physics, killed and restarted controllers and a
fuzz of 10,000 random and malformed commands at the sim (realtime); in-process, the same
fuzz of states at each controller (each message through the node's subscription and wire
decode path, as DDS delivers it)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sim_helpers import publish_until, resume, t_of
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from harness import udp_only
from mm_bringup import scenario
from mm_interfaces.msg import PlatformReference, SlidingModeState
from smc_arm_controller.rollout import PAPER_Q0

BIG = QoSProfile(depth=50000, reliability=ReliabilityPolicy.RELIABLE,
                 history=HistoryPolicy.KEEP_LAST)
JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
N_FUZZ = 10_000
#: Without the default joint damping a 50 ms kick spins the arm on until it counts as exploded.
UNDAMPED = {"joint_damping": 0.0, "joint_coulomb": 0.0}


def test_exploding_physics_stops_the_sim(procs, probe):
    sim = procs.start("mm_sim_bridge", "sim", params={
        "lockstep_topics": [], "start_paused": True, "command_timeout": 1000.0,
        "effort_timeout": 1000.0, "fixed_base": True, "effort_limit": 1e15, **UNDAMPED})
    pub = probe.publisher("/effort_controller/commands", Float64MultiArray)
    probe.wait_for_subscribers("/effort_controller/commands", timeout=30.0)
    resume(probe)
    publish_until(probe, pub, Float64MultiArray(data=[1e14, 1e14, 1e14]),
                  lambda: not sim.alive(), "the sim to stop", timeout=60.0)
    assert sim.wait(5) == 3
    assert "non-finite or exploding" in sim.output()


@pytest.mark.slow
def test_killed_controllers_brake_the_base_and_restarts_resume(procs, probe):
    odoms = probe.subscribe("/odom", Odometry, qos=BIG)
    joints = probe.subscribe("/joint_states", JointState, qos=BIG)
    pf_states = probe.subscribe("/platform_controller/state", SlidingModeState, qos=BIG)
    udp = udp_only(procs.workdir)   # for the controller it kills (harness.udp_only)
    platform = procs.start("smc_platform_controller", "platform_controller",
                           params=scenario.platform_params(), env=udp)
    # The arm holds a set-point: the paper's arm reference (t cos t on joint 3) swings link 3
    # ever wider, and from t ~ 4 s its reaction makes the wheels slip (README, known
    # limitations); this test is about the platform controller's kill and restart.
    arm = procs.start("smc_arm_controller", "arm_controller", params=scenario.arm_params(
        **{"reference.type": "setpoint", "reference.setpoint": list(PAPER_Q0)}))
    probe.wait_for_publishers("/cmd_vel", timeout=30.0)
    probe.wait_for_publishers("/effort_controller/commands", timeout=30.0)
    sim = procs.start("mm_sim_bridge", "sim", params=scenario.sim_params(
        0.0, command_timeout=0.2, lockstep_timeout=0.2))
    speed = lambda: abs(odoms[-1].twist.twist.linear.x) if odoms else 0.0  # noqa: E731
    probe.wait_until(lambda: odoms and pf_states and t_of(odoms[-1]) > 1.0 and speed() > 0.3,
                     120.0, "the base moving under control (and its states arriving)")
    platform.kill()
    # The probe may lag the sim: time the kill by the last state the controller answered.
    probe.wait_until(lambda: joints and t_of(joints[-1]) > t_of(pf_states[-1]) + 2.0, 60.0,
                     "the probe past the kill")
    t_kill = t_of(pf_states[-1])
    at_kill = next(m for m in joints if t_of(m) >= t_kill)
    w_wheel = max(abs(at_kill.velocity[0]), abs(at_kill.velocity[1]))
    # Braking starts within command_timeout; the wheels then decelerate at brake_accel_limit
    # (10 rad/s^2).
    bound = 0.2 + w_wheel / 10.0 + 0.05
    probe.wait_until(lambda: t_of(joints[-1]) > t_kill + bound + 0.01, 60.0,
                     "the probe past the braking bound")
    late = [m for m in joints if t_of(m) > t_kill + bound]
    assert late and max(abs(late[0].velocity[0]), abs(late[0].velocity[1])) < 0.5
    probe.wait_until(lambda: speed() < 0.01, 60.0, "the base at rest")
    out = sim.output()
    # (Another topic may be named in the same line: a busy machine can hold the arm
    # controller's answer back past lockstep_timeout at the same moment.)
    assert "braking" in out and re.search(r"lockstep: no answer on \[[^]]*'/cmd_vel'", out), out
    assert arm.alive()
    # Restart (reference from where the robot now is): it rejoins lockstep and tracks. The sim
    # is paused until the probe has matched the new controller's ~/state, so that none of its
    # first states (the spin-up, checked below) go out before.
    resume(probe, paused=True)
    n_states = len(pf_states)
    restarted = procs.start("smc_platform_controller", "platform_controller",
                            params=scenario.platform_params(initial_error=[0.0, 0.0, 0.0]))
    probe.wait_for_output_match(restarted, ["/platform_controller/state"])
    resume(probe)
    probe.wait_until(lambda: len(pf_states) > n_states + 5000, 120.0, "new controller steps")
    new = [s for s in pf_states[n_states:] if s.status == SlidingModeState.STATUS_OK
           and t_of(s) > t_kill + bound]   # not late arrivals from the killed controller
    assert len(new) >= 4500, (len(new), len(pf_states) - n_states)
    assert "/cmd_vel: commands resumed" in sim.output()
    # The restarted controller tracks its new circle (started at the robot's pose, the robot
    # at rest): the error grows while the wheels spin up, then converges (about 2.5 s here).
    e = np.array([s.error for s in new])
    assert np.abs(e[0]).max() < 1e-9, e[0]        # its reference starts at the robot's pose
    assert np.abs(e[:1000]).max() > 0.1, np.abs(e[:1000]).max(axis=0)   # falls behind
    t_new = np.array([t_of(s) for s in new])
    last = e[t_new > t_new[-1] - 1.0]
    assert len(last) >= 900 and np.abs(last).max() < 0.05, np.abs(last).max(axis=0)
    assert speed() > 0.5, speed()
    assert sim.alive(), sim.output()


def test_killed_arm_controller_zeroes_the_torque_and_a_restart_resumes(procs, probe):
    joints = probe.subscribe("/joint_states", JointState, qos=BIG)
    states = probe.subscribe("/arm_controller/state", SlidingModeState, qos=BIG)
    udp = udp_only(procs.workdir)   # for the controller it kills (harness.udp_only)
    arm = procs.start("smc_arm_controller", "arm_controller", params=scenario.arm_params(),
                      env=udp)
    probe.wait_for_publishers("/effort_controller/commands", timeout=30.0)
    sim = procs.start("mm_sim_bridge", "sim", params=scenario.sim_params(
        0.0, fixed_base=True, lockstep_topics=["/effort_controller/commands"],
        command_timeout=0.2, lockstep_timeout=0.2, arm_idle="zero"))
    probe.wait_until(lambda: states and t_of(states[-1]) > 1.0, 120.0, "the arm controlled")
    arm.kill()
    probe.wait_until(lambda: joints and list(joints[-1].effort[2:]) == [0.0, 0.0, 0.0], 60.0,
                     "zero arm torque after command_timeout")
    assert "arm idle" in sim.output()
    # Restart with the sim paused until the new controller's outputs are matched (by the sim
    # and by the probe), as in the platform test: alone, the sim free-runs at several kHz and
    # the idle arm swings freely; the restart is about the controller, not about that.
    resume(probe, paused=True)
    n = len(states)
    restarted = procs.start("smc_arm_controller", "arm_controller",
                            params=scenario.arm_params())
    probe.wait_for_output_match(restarted, ["/effort_controller/commands", "/arm_controller/state"])
    resume(probe)
    probe.wait_until(lambda: len(states) > n + 200 and
                     any(e != 0.0 for e in joints[-1].effort[2:]), 120.0, "control resumed")
    assert sim.alive()


# -- fuzz ------------------------------------------------------------------------------------

def _fuzz_value(rng: np.random.Generator) -> float:
    kind = rng.integers(6)
    return [float("nan"), float("inf"), -float("inf"), 1e300, -1e300,
            float(rng.normal(0, 10))][kind]


def _joint_state(rng, k: int) -> JointState:
    m = JointState()
    m.header.stamp.sec = int(rng.integers(0, 1000))
    names = list(JOINTS)
    kind = rng.integers(8)
    if kind == 0:
        names = names[:2]
    elif kind == 1:
        names = [JOINTS[0], JOINTS[0], JOINTS[2]]
    elif kind == 2:
        names = [*names, "wheel"]
    m.name = names
    n = len(names) if kind != 3 else len(names) - 1
    m.position = [_fuzz_value(rng) if kind >= 5 else float(rng.normal(0, 3)) for _ in range(n)]
    m.velocity = [_fuzz_value(rng) if kind == 6 else float(rng.normal(0, 5))
                  for _ in range(len(names) if kind != 4 else 0)]
    return m


def _odometry(rng) -> Odometry:
    m = Odometry()
    m.header.stamp.sec = int(rng.integers(0, 1000))
    kind = rng.integers(5)
    p, o = m.pose.pose.position, m.pose.pose.orientation
    p.x, p.y = (_fuzz_value(rng), _fuzz_value(rng)) if kind == 0 else rng.normal(0, 5, 2)
    q = rng.normal(0, 1, 4)
    if kind == 1:
        q[:] = 0.0
    elif kind == 2:
        q *= 1e3
    elif kind == 3:
        q[int(rng.integers(4))] = _fuzz_value(rng)
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    return m


def _pump(probe, pub, make, n: int) -> None:
    """Publish n messages, spinning the probe between bursts of 100."""
    for k in range(n):
        pub.publish(make())
        if k % 100 == 0:
            probe.spin(0.005)


def test_fuzz_arm_controller(make_node):
    """In-process: each message through the node's own subscription (its wire decode path,
    as DDS delivers the bytes), every one answered at once."""
    from smc_arm_controller.node import ArmControllerNode

    rng = np.random.default_rng(1)
    arm = make_node(ArmControllerNode, law="linear")
    for k in range(1, N_FUZZ + 1):
        if k % 100 == 0:
            bad = JointTrajectory(joint_names=list(JOINTS[:int(rng.integers(4))]))
            bad.points = [JointTrajectoryPoint(positions=[_fuzz_value(rng)] * 3)]
            arm.feed("/arm_controller/joint_trajectory", bad)
        arm.feed("/joint_states", _joint_state(rng, k))
    cmds = arm.decoded("/effort_controller/commands", Float64MultiArray)
    assert len(cmds) >= N_FUZZ
    data = np.array([c.data for c in cmds])
    assert np.all(np.isfinite(data))
    assert np.all(np.abs(data) <= np.array([200.0, 200.0, 100.0]))


def test_fuzz_platform_controller(make_node):
    """In-process, as the arm controller's fuzz."""
    from smc_platform_controller.node import PlatformControllerNode

    rng = np.random.default_rng(2)
    platform = make_node(PlatformControllerNode, law="paper")
    for k in range(1, N_FUZZ + 1):
        if k % 50 == 0:
            platform.feed("/platform_controller/reference", PlatformReference(
                x=_fuzz_value(rng), y=float(rng.normal()), theta=_fuzz_value(rng),
                v=_fuzz_value(rng)))
        platform.feed("/odom", _odometry(rng))
    cmds = platform.decoded("/cmd_vel", Twist)
    assert len(cmds) >= N_FUZZ
    v = np.array([c.linear.x for c in cmds])
    w = np.array([c.angular.z for c in cmds])
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(w))
    assert np.all(np.abs(v) <= 2.0) and np.all(np.abs(w) <= 4.0)


def test_fuzz_sim(procs, probe):
    rng = np.random.default_rng(3)
    states = probe.subscribe("/joint_states", JointState, qos=BIG)
    sim = procs.start("mm_sim_bridge", "sim", params={
        "lockstep_topics": [], "mode": "realtime", "command_timeout": 0.05,
        "on_divergence": "reset"})   # random commands tip the robot over
    vel = probe.publisher("/cmd_vel", Twist, qos=BIG)
    eff = probe.publisher("/effort_controller/commands", Float64MultiArray, qos=BIG)
    probe.wait_for_subscribers("/cmd_vel", timeout=30.0)
    probe.wait_for_subscribers("/effort_controller/commands", timeout=30.0)

    def twist():
        t = Twist()
        t.linear.x, t.angular.z = _fuzz_value(rng), _fuzz_value(rng)
        return t

    def effort():
        n = int(rng.choice([0, 2, 3, 3, 3, 4]))
        return Float64MultiArray(data=[_fuzz_value(rng) for _ in range(n)])

    _pump(probe, vel, twist, N_FUZZ)
    _pump(probe, eff, effort, N_FUZZ)
    n = len(states)
    probe.wait_until(lambda: len(states) > n + 50, 30.0, "the sim still stepping")
    assert sim.alive(), sim.output()
    assert all(np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.velocity))
               for m in states)
    out = sim.output()
    assert "rejected" in out and "clamped" in out
    assert not math.isnan(t_of(states[-1]))
