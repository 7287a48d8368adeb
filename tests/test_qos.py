"""The control loop's QoS on one host: best-effort (sensor-data) drivers drive the
controllers, QoS overrides work as in other ROS 2 nodes, an incompatible publisher is named,
a repeated state gets the same answer, and realtime mode never steps open-loop."""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import TwistStamped
from inprocess import TestableNode, joint_state_view
from nav_msgs.msg import Odometry
from rclpy.qos import QoSReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_platform_controller_node import odom

from mm_bringup import scenario
from smc_arm_controller.node import ArmControllerNode

JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]


def _joint_state(t: float) -> JointState:
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), round((t - int(t)) * 1e9)
    m.name, m.position, m.velocity = JOINTS, [0.1, 0.2, 0.3], [0.0, 0.0, 0.0]
    return m


def test_best_effort_drivers_drive_both_controllers(procs, probe):
    from geometry_msgs.msg import Twist

    cmds = probe.subscribe("/cmd_vel", Twist)
    efforts = probe.subscribe("/effort_controller/commands", Float64MultiArray)
    pf = procs.start("smc_platform_controller", "platform_controller")
    arm = procs.start("smc_arm_controller", "arm_controller")
    odom_pub = probe.publisher("/odom", Odometry, qos=qos_profile_sensor_data)
    js_pub = probe.publisher("/joint_states", JointState, qos=qos_profile_sensor_data)
    probe.wait_for_subscribers("/odom", timeout=30.0)
    probe.wait_for_subscribers("/joint_states", timeout=30.0)
    probe.wait_for_output_match(pf, ["/cmd_vel"])
    probe.wait_for_output_match(arm, ["/effort_controller/commands"])
    k = [0]

    def feed() -> bool:   # best effort: keep publishing, as a driver does
        k[0] += 1
        odom_pub.publish(odom(1.0 + 0.01 * k[0], 0.0, 0.0, 0.0))
        js_pub.publish(_joint_state(1.0 + 0.01 * k[0]))
        return len(cmds) >= 5 and len(efforts) >= 5
    probe.wait_until(feed, 30.0, "commands from best-effort state input")
    assert "incompatible" not in pf.output() + arm.output()


def test_qos_overrides_are_parameters_as_in_other_ros2_nodes(procs, probe):
    pf = procs.start("smc_platform_controller", "platform_controller",
                     params={"qos_overrides./odom.subscription.reliability": "reliable"})
    procs.start("smc_arm_controller", "arm_controller")
    def subs(topic: str) -> dict:
        return {i.node_name: i for i in probe.node.get_subscriptions_info_by_topic(topic)}

    probe.wait_until(lambda: set(subs("/odom")) == {"platform_controller", "arm_controller"}
                     and "arm_controller" in subs("/joint_states"), 20.0,
                     "the subscriptions in the graph")   # the arm reads /odom too (its base)
    pf_sub, arm_odom = subs("/odom")["platform_controller"], subs("/odom")["arm_controller"]
    arm_sub = subs("/joint_states")["arm_controller"]
    assert pf_sub.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE
    assert arm_sub.qos_profile.reliability == QoSReliabilityPolicy.BEST_EFFORT   # default
    assert arm_odom.qos_profile.reliability == QoSReliabilityPolicy.BEST_EFFORT
    assert "unknown parameter" not in pf.output()


def test_a_publisher_of_another_type_is_named_with_the_fix(procs, probe):
    sim = procs.start("mm_sim_bridge", "sim", params={"start_paused": True})
    pub = probe.publisher("/cmd_vel", TwistStamped)
    probe.wait_until(lambda: "publishes geometry_msgs/msg/TwistStamped" in sim.output(), 30.0,
                     "the sim's warning")
    assert "this node subscribes geometry_msgs/msg/Twist" in sim.output()
    assert "cmd_vel_stamped" in sim.output()
    pub.publish(TwistStamped())


def test_a_repeated_state_gets_the_same_answer_not_a_second_law_step():
    n = TestableNode(ArmControllerNode, {"law": "linear", "reference.type": "paper"})
    try:
        from smc_ros import wire

        state = joint_state_view(1.0, JOINTS, [0.3, 0.2, 0.1], [0.5, -0.2, 0.1])
        n.node._on_state(state)
        first = n.out["/effort_controller/commands"][-1]
        assert n.node.on_repeat()          # the same bytes again: the same command again
        assert n.out["/effort_controller/commands"][-1] == first
        # A lockstep sim held up for longer than state_timeout, then sending the state again:
        # the watchdog's safe output meanwhile, then the same answer (not a second law step).
        n.watchdog(0.3)
        assert n.node.watchdog.tripped and n.out["/effort_controller/commands"][-1] != first
        assert n.node.on_repeat() and not n.node.watchdog.tripped
        assert n.out["/effort_controller/commands"][-1] == first
        n.node._on_state(joint_state_view(1.001, JOINTS, [0.3, 0.2, 0.1], [0.5, -0.2, 0.1]))
        assert n.out["/effort_controller/commands"][-1] != first
        n.node.reject_input("test", state.header)   # after a rejection there is no answer
        assert not n.node.on_repeat()
        assert wire.decode_float64_multi_array(first)
    finally:
        n.close()


def test_realtime_waits_for_controllers_started_later_and_never_steps_open_loop(procs,
                                                                             probe):
    states = probe.subscribe("/joint_states", JointState)
    sim = procs.start("mm_sim_bridge", "sim", params=scenario.sim_params(
        3.0, mode="realtime", control_substeps=4))
    probe.wait_for_publishers("/joint_states", timeout=30.0)
    time.sleep(2.0)   # the controllers come late (what is tested is the sim's wait)
    assert len(states) <= 1, [s.header.stamp for s in states]   # not stepping alone
    # From on the path: what is tested is the wait, not the paper's initial hard turn, which
    # tips the robot over when a loaded machine delays most commands (seen once: 83 of 89
    # periods missed, tilt 0.206 rad at 0.36 s; the stability limits of #28).
    procs.start("smc_platform_controller", "platform_controller",
                params=scenario.platform_params(initial_error=[0.0, 0.0, 0.0]))
    procs.start("smc_arm_controller", "arm_controller", params=scenario.arm_params())
    probe.wait_until(lambda: not sim.alive(), 60.0, "the sim's 3 s")
    assert sim.wait(5) == 0, sim.output()
    out = sim.output()
    assert "loop closed on ['/cmd_vel', '/effort_controller/commands']" in out
    assert "after 0 periods" in out, out   # every period had its answers expected
    q = np.array([list(s.position[2:]) for s in states])
    assert np.abs(q[-1] - [0.0, 1.0, 0.0]).max() < 3.0   # tracking, not fallen
