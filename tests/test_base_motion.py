"""The arm controller on a moving base, in-process: the odometry's twist before each state
becomes the coupling feed-forward of the model-based laws; missing, stale or non-finite base
input falls back to the fixed-base model with one warning and says so in ~/state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mm_interfaces.msg import SlidingModeState
from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.model import ArmModel
from smc_arm_controller.node import ArmControllerNode
from smc_ros import wire

JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
Q, DQ = [0.4, 0.7, -0.3], [0.5, -0.2, 0.3]
STATE = "/arm_controller/state"


def odom(t: float, vx: float, omega: float) -> bytes:
    sec, nanosec = wire.split_seconds(t)
    return wire.encode_odometry(sec, nanosec, "odom", "base_link", (0.0, 0.0, 0.0),
                                (0.0, 0.0, 0.0, 1.0), (vx, 0.0, 0.0), (0.0, 0.0, omega))


def joint_state(t: float) -> bytes:
    sec, nanosec = wire.split_seconds(t)
    return wire.encode_joint_state(sec, nanosec, "", JOINTS, Q, DQ, [0.0] * 3)


def states(n) -> list[SlidingModeState]:
    return n.decoded(STATE, SlidingModeState)


def test_the_odometry_before_the_state_is_the_coupling_feed_forward(make_node):
    params = {"law": "linear", "reference.type": "setpoint", "reference.setpoint": Q,
              "base_motion.filter": 0.0}
    on = make_node(ArmControllerNode, **params)
    off = make_node(ArmControllerNode, **params, **{"base_motion.source": "off"})
    assert not [s for s in off.subscriptions() if s.topic_name == "/odom"]
    (odom_sub,) = [s for s in on.subscriptions() if s.topic_name == "/odom"]
    # the step before's sample is never overwritten, even by a thousand copies of a state
    assert odom_sub.qos_profile.depth == 1000
    for n in (on, off):
        n.feed("/joint_states", joint_state(0.998))   # the reference starts here
    on.feed("/odom", odom(0.998, 1.0, 1.0))
    on.feed("/odom", odom(0.999, 1.0005, 1.001))   # dv/dt = 0.5, domega/dt = 1
    for n in (on, off):
        n.feed("/joint_states", joint_state(1.0))
    on.feed("/odom", odom(1.0, 9.0, 9.0))          # the same step's: not taken for it
    got, fixed = states(on)[-1], states(off)[-1]
    assert got.status == SlidingModeState.STATUS_OK and got.message == ""
    expected = ArmModel().coupling(np.array(Q), np.array(DQ), BaseMotion(
        vx=1.0005, omega=1.001, ax=0.5, alpha=1.0))
    np.testing.assert_allclose(np.subtract(got.output_raw, fixed.output_raw), expected,
                               rtol=1e-9, atol=1e-9)
    assert np.abs(expected).max() > 1.0


def test_no_odometry_is_the_fixed_base_model_with_one_warning(make_node):
    params = {"law": "ntsm", "reference.type": "setpoint", "reference.setpoint": Q}
    on = make_node(ArmControllerNode, **params)
    off = make_node(ArmControllerNode, **params, **{"base_motion.source": "off"})
    for t in (1.0, 1.05, 1.09):
        for n in (on, off):
            n.feed("/joint_states", joint_state(t))
        assert states(on)[-1].message == "fixed-base model: no /odom yet"
        assert list(states(on)[-1].output) == list(states(off)[-1].output)
    assert on.log.count("base motion unavailable") == 0   # a run's start: no warning
    for t in (1.10, 1.2, 1.3):
        on.feed("/joint_states", joint_state(t))
    assert on.log.count("base motion unavailable (no /odom yet)", "warning") == 1


def test_stale_and_non_finite_odometry_fall_back_and_fresh_odometry_resumes(make_node):
    n = make_node(ArmControllerNode, **{"law": "ctc", "reference.type": "setpoint",
                                        "reference.setpoint": Q,
                                        "rejoin.gap": 0.0})   # states 0.2 s apart: no blend
    n.feed("/odom", odom(0.99, 1.0, 1.0))
    n.feed("/joint_states", joint_state(1.0))
    assert states(n)[-1].message == ""
    for t in (1.2, 1.35):
        n.feed("/joint_states", joint_state(t))
    assert states(n)[-1].message.startswith("fixed-base model: /odom stale: 0.360 s old")
    assert n.log.count("base motion unavailable (/odom stale", "warning") == 1
    n.feed("/odom", odom(1.36, math.nan, 1.0))
    assert n.log.count("/odom: non-finite /odom twist", "warning") == 1
    n.feed("/joint_states", joint_state(1.37))
    assert "stale" in states(n)[-1].message          # the NaN sample was not taken
    n.feed("/odom", odom(1.38, 1.0, 1.0))
    n.feed("/joint_states", joint_state(1.39))
    assert states(n)[-1].message == "" and n.log.count("coupling feed-forward resumed") == 1


def test_a_model_that_cannot_couple_says_why_in_every_state(make_node, paper_urdf):
    n = make_node(ArmControllerNode, **{"model": "pinocchio", "robot_description": paper_urdf,
                                        "base_link": "nosuch"})
    n.feed("/odom", odom(0.99, 1.0, 1.0))
    n.feed("/joint_states", joint_state(1.0))
    assert states(n)[-1].status == SlidingModeState.STATUS_OK
    assert states(n)[-1].message == ("fixed-base model: base_link 'nosuch' is not a link of "
                                     "the URDF")


@pytest.mark.parametrize("stamped", [False, True])
def test_the_commanded_base_velocity_is_a_source_too(make_node, stamped):
    from geometry_msgs.msg import Twist, TwistStamped

    n = make_node(ArmControllerNode, **{"law": "linear", "reference.type": "setpoint",
                                        "reference.setpoint": Q, "base_motion.filter": 0.0,
                                        "base_motion.source": "cmd_vel",
                                        "base_motion.cmd_vel_stamped": stamped})
    n.feed("/joint_states", joint_state(0.999))
    if stamped:
        msg = TwistStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0, 999_000_000
        msg.twist.linear.x, msg.twist.angular.z = 1.0, 1.0
    else:
        msg = Twist()
        msg.linear.x, msg.angular.z = 1.0, 1.0
    n.feed("/cmd_vel", msg)
    n.feed("/joint_states", joint_state(1.0))
    assert states(n)[-1].message == ""


def test_a_command_waiting_when_the_next_state_comes_is_that_states_base_motion(procs, probe):
    """Over DDS (the base-motion input is taken when a state comes, not dispatched): an
    unstamped command that reached the arm controller after the state of 1.0 s and before
    the state of 1.001 s is the latter's base motion, as it was when the command was
    dispatched on arrival: it takes the earlier state's time, not the state's own (which
    would leave the state of 1.001 s on the fixed-base model, a step behind)."""
    from geometry_msgs.msg import Twist
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from mm_bringup.demo import matched_subscribers

    got = probe.subscribe("/arm_controller/state", SlidingModeState)
    arm = procs.start("smc_arm_controller", "arm_controller", params={
        "law": "linear", "reference.type": "setpoint", "reference.setpoint": Q,
        "base_motion.source": "cmd_vel"})
    js = probe.publisher("/joint_states", JointState)
    vel = probe.publisher("/cmd_vel", Twist)
    for topic in ("/joint_states", "/cmd_vel"):
        probe.wait_for_subscribers(topic, timeout=30.0)
    probe.wait_until(lambda: matched_subscribers(arm.output()).get(
        "/arm_controller/state", 0) >= 1, 30.0, "the arm's ~/state matched to this probe")

    def answered(t: float) -> bool:
        return any(abs(s.header.stamp.nanosec * 1e-9 + s.header.stamp.sec - t) < 1e-9
                   for s in got)

    def state_at(t: float) -> SlidingModeState:
        # Sent again every 0.5 s until answered, as the lockstep sim does (lockstep_retry):
        # a reader that has not matched this writer yet drops the first sample (seen once
        # in a fresh clone's make test: "1 publisher(s) on /joint_states but no message
        # arrived"), though the writer had matched the reader.
        for _ in range(20):
            js.publish(deserialize_message(joint_state(t), JointState))
            try:
                probe.wait_until(lambda: answered(t), 0.5, f"the state of {t} s answered")
                break
            except TimeoutError:
                continue
        assert answered(t), f"the state of {t} s unanswered after 10 s"
        return next(s for s in got if abs(s.header.stamp.nanosec * 1e-9
                                          + s.header.stamp.sec - t) < 1e-9)

    first = state_at(1.0)
    assert first.message.startswith("fixed-base model: no /cmd_vel yet")
    command = Twist()
    command.linear.x, command.angular.z = 1.0, 1.0
    vel.publish(command)
    probe.spin(0.01)   # a lockstep step's time between the answer and the next state
    assert state_at(1.001).message == ""   # the command fed forward
