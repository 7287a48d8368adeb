"""The sim node's command subscriptions (rclpy side): ``/cmd_vel`` (Twist or TwistStamped)
and the effort commands, read as bytes (:mod:`smc_ros.wire`) into
:class:`~mm_sim_bridge.commands.CommandInputs`."""

from __future__ import annotations

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from mm_sim_bridge.commands import CMD_VEL, EFFORT, CommandInputs
from smc_ros import wire
from smc_ros.qos import COMMANDS_IN
from smc_ros.topics import create_wire_subscription


def subscribe_commands(node: Node, inputs: CommandInputs, stamped: bool,
                       effort_stamped: bool = False) -> None:
    """Both command subscriptions (``stamped``: /cmd_vel as TwistStamped; ``effort_stamped``:
    the efforts as JointState); ``inputs.names`` becomes the topics' names as subscribed
    (remappings applied), for checks and logs."""
    inputs.stamped = {CMD_VEL: stamped, EFFORT: effort_stamped}
    effort = (create_wire_subscription(
        node, JointState, EFFORT, wire.decode_joint_state, inputs.on_effort_state,
        COMMANDS_IN, inputs.undecodable(EFFORT),
        fix="set the sim's effort_stamped parameter to match the publisher (true for "
            "sensor_msgs/msg/JointState)") if effort_stamped else create_wire_subscription(
        node, Float64MultiArray, EFFORT, wire.decode_float64_multi_array,
        inputs.on_effort, COMMANDS_IN, inputs.undecodable(EFFORT),
        fix="set the sim's effort_stamped parameter to match the publisher (false for "
            "std_msgs/msg/Float64MultiArray)"))
    subs = {
        CMD_VEL: create_wire_subscription(
            node, TwistStamped if stamped else Twist, CMD_VEL,
            wire.decode_twist_stamped if stamped else wire.decode_twist,
            inputs.on_cmd_vel, COMMANDS_IN, inputs.undecodable(CMD_VEL),
            fix="set the sim's cmd_vel_stamped parameter to match the publisher (true "
                "for geometry_msgs/msg/TwistStamped)"),
        EFFORT: effort,
    }
    inputs.names = {key: sub.topic_name for key, sub in subs.items()}
