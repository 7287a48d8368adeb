"""The floor of the closed loop: two "controllers" that do no work at all. One process per
controller, as the real ones: ``echo_controllers.py platform`` answers every /odom with a
TwistStamped carrying the odometry's stamp (zero velocity), ``echo_controllers.py arm`` every
/joint_states with zero efforts, both straight from and to the bytes (no decoding, no law,
no ~/state). ``make bench`` runs the realtime sim against them: what no Python controller can
beat here."""

import sys

import rclpy
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from smc_ros import wire
from smc_ros.qos import LATEST, RELIABLE_PUB
from smc_ros.run import run_node


def make_node():
    node = rclpy.create_node(f"echo_{sys.argv[1]}")
    if sys.argv[1] == "platform":
        pub = node.create_publisher(TwistStamped, "/cmd_vel", RELIABLE_PUB)
        tail = wire.encode_twist_stamped(0, 0, "", 0.0, 0.0)[12:]   # frame_id "" and the twist

        def answer(data: bytes) -> None:
            pub.publish(data[:12] + tail)   # encapsulation + the odometry's stamp

        node.create_subscription(Odometry, "/odom", answer, LATEST, raw=True)
    else:
        pub = node.create_publisher(Float64MultiArray, "/effort_controller/commands",
                                    RELIABLE_PUB)
        zeros = wire.encode_float64_multi_array([0.0, 0.0, 0.0])
        node.create_subscription(JointState, "/joint_states", lambda data: pub.publish(zeros),
                                 LATEST, raw=True)
    return node


raise SystemExit(run_node(make_node, argv=[]))
