"""#40 item 1: the sim's signals like a real robot's (in-process, the node as ``ros2 run``
builds it): odometry from the wheels at its driver's rate beside the ground truth, joint
states at theirs, encoders, a command delay; the defaults as before."""

from __future__ import annotations

import math

import numpy as np
import pytest
from inprocess import InProcessLoop, TestableNode, closed_loop
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from sim_helpers import t_of

from mm_bringup import scenario
from mm_sim_bridge.sim_node import SimNode
from smc_core.functions import yaw_from_quaternion

#: The issue's realistic signals: a diff-drive driver's odometry, an arm driver's states.
REAL = scenario.REAL_SIGNALS
KEEP = ("/odom", "/ground_truth/odom", "/joint_states", "/ground_truth/joint_states")



def _paper_run(sim_extra: dict, duration: float, arm_extra: dict | None = None,
               keep: tuple[str, ...] = KEEP):
    """The paper scenario on ``sim_extra`` (:func:`inprocess.closed_loop`)."""
    return closed_loop(scenario.sim_params(duration, **sim_extra), scenario.platform_params(),
                       scenario.arm_params(**(arm_extra or {})), duration, keep=keep)


def test_real_signals_come_at_their_rates_and_the_wheels_odometry_follows_the_truth():
    """The paper scenario for 1 s on REAL: /odom at 50 Hz from the wheels, planar, with the
    ground truth beside it at the same stamps; /joint_states at 500 Hz, positions on the
    encoders' ticks, velocities their differences, the true ones beside them at the same
    stamps (within half a count of the reading); the start line says so. The wheels'
    odometry stays near the ground truth, its drift the wheels' creep on the hard start
    (measured 10.6 mm and 0.0037 rad after 1 s; bounds 30 mm, 0.02 rad)."""
    with _paper_run(REAL, 1.0) as (sim, _, _, loop):
        assert sim.node.signal_line.startswith(
            "sim: signals /odom from the wheels at 50 Hz, /joint_states at 500 Hz, encoders "
            "4096 ticks/rev, command delay 2 ms")
        odom = loop.decoded("/odom", Odometry)
        truth = loop.decoded("/ground_truth/odom", Odometry)
        joints = loop.decoded("/joint_states", JointState)
        assert [round(t_of(m), 6) for m in odom] == [round(0.02 * k, 6) for k in range(50)]
        assert [t_of(m) for m in truth] == [t_of(m) for m in odom]
        assert [round(t_of(m), 6) for m in joints] == [round(0.002 * k, 6) for k in range(500)]
        tick = 2 * math.pi / 4096
        q = np.array([m.position for m in joints])
        assert np.abs(q / tick - np.round(q / tick)).max() < 1e-6   # on the ticks
        dq = np.array([m.velocity for m in joints])
        assert np.allclose(dq[1:], np.diff(q, axis=0) / 0.002, atol=1e-9)
        true = loop.decoded("/ground_truth/joint_states", JointState)
        assert [t_of(m) for m in true] == [t_of(m) for m in joints]
        assert true[-1].name == joints[-1].name
        q_true = np.array([m.position for m in true])
        assert 0.0 < np.abs(q_true - q).max() <= tick / 2 + 1e-12
        o, g = odom[-1].pose.pose, truth[-1].pose.pose
        assert o.position.z == pytest.approx(sim.node.world.body.base_height)
        assert (o.orientation.x, o.orientation.y) == (0.0, 0.0)   # planar
        drift = math.hypot(o.position.x - g.position.x, o.position.y - g.position.y)
        yaw, yaw_t = (yaw_from_quaternion(m.orientation.x, m.orientation.y, m.orientation.z,
                                          m.orientation.w) for m in (o, g))
        assert drift < 0.03 and abs(math.remainder(yaw - yaw_t, 2 * math.pi)) < 0.02, drift


def test_slip_becomes_drift_in_the_wheels_odometry_only():
    """1 m/s commanded from rest for 1 s: on ice (wheel_friction 0.05) the wheels spin and
    their odometry runs ahead of the base (measured 0.58 m; the base made 0.17 m); on the
    default friction it rolls (4e-6 m); the ground truth's /odom is the truth itself."""
    drift = {}
    for source, friction in (("wheels", 0.05), ("wheels", 1.5), ("ground_truth", 0.05)):
        sim = TestableNode(SimNode, {"mode": "lockstep", "wheel_friction": friction,
                                     "odom_source": source, "odom_rate": 50.0})
        try:
            world = sim.node.world
            for _ in range(1000):
                sim.node.publish_state()
                world.set_wheels(1.0, 0.0)
                world.step(world.hold_torque(np.zeros(3)))
            sim.node.publish_state()
            last = deserialize_message(sim.out["/odom"][-1], Odometry).pose.pose.position
            s = world.state()
            drift[source, friction] = math.hypot(last.x - s.position[0],
                                                 last.y - s.position[1])
        finally:
            sim.close()
    assert drift["wheels", 0.05] > 0.3 and drift["wheels", 1.5] < 1e-4, drift
    assert drift["ground_truth", 0.05] == 0.0


def test_a_command_takes_effect_command_delay_after_it_came():
    """2 ms: a velocity command answering the state of t = 10 ms sets the wheels' targets
    at the step of 12 ms, not before; without the delay at 10 ms."""
    from mm_sim_bridge.commands import CMD_VEL

    for delay, at in ((0.002, 12), (0.0, 10)):
        sim = TestableNode(SimNode, {"mode": "lockstep", "command_delay": delay})
        try:
            node = sim.node
            first = None
            for k in range(20):
                if k == 10:
                    node.inputs.accept(CMD_VEL, (0.5, 0.0))
                node.apply_commands()
                if first is None and node.world.wheels.targets[0] > 0.0:
                    first = k
            assert first == at, (delay, first)
        finally:
            sim.close()


def test_the_ideal_signals_are_the_default_and_say_nothing():
    sim = TestableNode(SimNode, {"mode": "lockstep"})
    try:
        assert sim.node.signals.config.ideal and sim.node.signal_line == ""
        sim.node.publish_state()
        assert sorted(sim.out) == ["/joint_states", "/odom"]
    finally:
        sim.close()


def test_the_driver_says_which_command_it_took_and_when():
    """publish_limited_velocity: /cmd_vel_out (TwistStamped) once per command the sim took,
    stamped with the sim time it took it at (the period it first ran on), so the arm's model
    of the drive sees the commands a step ran on with the next state; nothing without."""
    from geometry_msgs.msg import Twist, TwistStamped, Vector3

    sim = TestableNode(SimNode, {"mode": "lockstep", "publish_limited_velocity": True})
    try:
        sim.node.publish_state()
        assert "/cmd_vel_out" not in sim.out   # no command yet
        for v in (0.3, 0.3, -0.1):
            sim.feed("/cmd_vel", Twist(linear=Vector3(x=v)))
            sim.node.advance()
            sim.node.publish_state()
        sim.node.publish_state()   # the same state again: no new command
        out = [deserialize_message(m, TwistStamped) for m in sim.out["/cmd_vel_out"]]
        assert [(round(t_of(m), 6), m.twist.linear.x) for m in out] == [
            (0.0, 0.3), (0.001, 0.3), (0.002, -0.1)]
    finally:
        sim.close()
    plain = TestableNode(SimNode, {"mode": "lockstep"})
    try:
        plain.feed("/cmd_vel", Twist())
        plain.node.advance()
        plain.node.publish_state()
        assert "/cmd_vel_out" not in plain.out
    finally:
        plain.close()


@pytest.mark.slow
def test_lockstep_on_real_signals_awaits_each_answer_at_its_rate_and_is_one_run(procs, probe,
                                                                                tmp_path):
    """Over DDS, three processes, REAL signals, the arm controller told of the drivers (its
    observer, its model of the drive on /cmd_vel: scenario.real_arm_params): the sim awaits
    /cmd_vel at the odometry's 50 Hz and the efforts at the joint states' 500 Hz (no
    timeout: run_loop asserts it), /odom and /ground_truth/odom at the same 51 stamps and
    /joint_states at 501 in 1 s; a second run with the sim and then the arm controller held
    up 0.4 s each (the same controllers, a sim of its own) is the same run bit for bit."""
    from loop import BIG, by_stamp, held_up, paper_params, run_loop, start_controllers

    from harness import ProcessGroup

    def stalls(sim, arm, joints, pf):
        held_up(probe, sim, 0.4)
        probe.spin(0.02)
        held_up(probe, arm, 0.4)

    controllers = start_controllers(procs, *paper_params(arm=scenario.real_arm_params())[:2])
    runs = []
    for k, during in enumerate((None, stalls)):
        group = ProcessGroup(tmp_path / f"run{k}")
        try:
            odom = probe.subscribe("/odom", Odometry, qos=BIG)
            truth = probe.subscribe("/ground_truth/odom", Odometry, qos=BIG)
            sim, arm_ok, _, joints = run_loop(group, probe, 1.0, during=during,
                                              sim_params=scenario.REAL_SIM,
                                              arm=scenario.real_arm_params(),
                                              controllers=controllers)
            stamps = [sorted({round(t_of(m), 6) for m in msgs}) for msgs in (odom, truth)]
            assert stamps[0] == stamps[1] == [round(0.02 * i, 6) for i in range(51)]
            assert "lockstep timeouts" in sim.output()   # (0 of them: run_loop asserts)
            assert not [m.message for m in arm_ok if "drive model unused" in m.message]
            runs.append(by_stamp(list(joints)))
        finally:
            group.stop_all(at_once=True)
        probe.unsubscribe_all()
    a, b = runs
    assert len(a) == 501 and a == b


#: The arm controller's observer on REAL (its command delay the sim's).
OBSERVER = {"velocity.estimate": "observer", "velocity.delay": REAL["command_delay"]}


def _arm_figures(loop: InProcessLoop, duration: float) -> tuple[float, float]:
    from mm_interfaces.msg import SlidingModeState

    states = [s for s in loop.decoded("/arm_controller/state", SlidingModeState)
              if s.status == SlidingModeState.STATUS_OK]
    u = np.array([s.output for s in states])
    return (float(np.abs(states[-1].error).max()),
            float(np.abs(np.diff(u, axis=0)).sum() / duration))


@pytest.mark.slow
def test_the_observer_keeps_quantised_velocities_from_driving_the_arms_law():
    """The paper scenario on REAL for 5 s: with the joint states' differenced velocities
    the NTSM chatters (total variation of its torques measured 87111 /s, 11x the ideal
    signals' 7763) and ends 5.4e-3 rad off; with the observer (V1-V3, 100 rad/s, the 2 ms
    delay) 8126 /s and 4.0e-4 rad (bounds: within 2x the ideal's chattering, under 1e-3 rad;
    the raw run's above 5x and 2e-3)."""
    figures = {}
    for name, arm in (("measured", {}), ("observer", OBSERVER)):
        with _paper_run(REAL, 5.0, arm, keep=("/arm_controller/state",)) as (*_, loop):
            figures[name] = _arm_figures(loop, 5.0)
    (e_raw, tv_raw), (e_obs, tv_obs) = figures["measured"], figures["observer"]
    assert e_obs < 1e-3 and tv_obs < 2 * 7763, figures
    assert e_raw > 2e-3 and tv_raw > 5 * 7763, figures
