"""The floor of the closed loop: two "controllers" that do no work at all. One process per
controller, as the real ones: ``echo_controllers.py platform`` answers every /odom with a
TwistStamped carrying the odometry's stamp (zero velocity), ``echo_controllers.py arm`` every
/joint_states with zero efforts (a JointState carrying the state's stamp), both straight from
and to the bytes (no decoding, no law, no ~/state): stamped as the suite's commands are.
``make bench`` runs the realtime sim against them: what no Python controller can beat here.

``--suite-inputs``: the same answers, but each also takes the second input its suite
counterpart takes (the data flow of the suite without any work on it): the arm /odom,
dispatched (the coupling's base motion, :data:`~smc_ros.qos.BASE_MOTION_IN`), the platform
/joint_states, polled as often as the stability margins update (their arm pose,
:data:`~smc_ros.qos.POLLED_IN`). The sim writes each state to one more reader then, as it
does in the suite."""

import sys

import rclpy
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from mm_description.robots import PAPER_ROBOT
from smc_platform_controller.stability_topics import UPDATE_PERIOD
from smc_ros import wire
from smc_ros.qos import BASE_MOTION_IN, LATEST, POLLED_IN, RELIABLE_PUB
from smc_ros.run import run_node
from smc_ros.topics import PolledSubscription

#: The platform's polled input is taken at every this many odometries: its margins' update
#: period at the bench's 1 kHz.
POLL_EVERY = round(UPDATE_PERIOD / 1e-3)


def _ignore(_data) -> None:
    pass


def make_node():
    role, suite_inputs = sys.argv[1], "--suite-inputs" in sys.argv[2:]
    node = rclpy.create_node(f"echo_{role}")
    if role == "platform":
        pub = node.create_publisher(TwistStamped, "/cmd_vel", RELIABLE_PUB)
        tail = wire.encode_twist_stamped(0, 0, "", 0.0, 0.0)[12:]   # frame_id "" and the twist
        polled = (PolledSubscription(node, JointState, "/joint_states", bytes, _ignore,
                                     POLLED_IN, _ignore) if suite_inputs else None)
        count = [0]

        def answer(data: bytes) -> None:
            pub.publish(data[:12] + tail)   # encapsulation + the odometry's stamp
            count[0] += 1
            if polled is not None and count[0] % POLL_EVERY == 0:
                polled.take()

        node.create_subscription(Odometry, "/odom", answer, LATEST, raw=True)
    else:
        pub = node.create_publisher(JointState, "/effort_controller/commands", RELIABLE_PUB)
        # frame_id "", the paper arm's names, no positions or velocities, zero efforts
        tail = wire.encode_joint_state(0, 0, "", list(PAPER_ROBOT.arm_joints), (), (),
                                       [0.0] * len(PAPER_ROBOT.arm_joints))[12:]
        node.create_subscription(JointState, "/joint_states",
                                 lambda data: pub.publish(data[:12] + tail), LATEST, raw=True)
        if suite_inputs:
            node.create_subscription(Odometry, "/odom", _ignore, BASE_MOTION_IN, raw=True)
    return node


raise SystemExit(run_node(make_node, argv=[]))
