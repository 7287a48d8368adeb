"""Echo process of the ping-pong benchmark: JointState in, Float64MultiArray out.

``ponger.py raw`` answers from the serialized bytes (raw subscription, pre-serialized answer):
the DDS floor without rclpy's message conversion, which the suite's nodes avoid the same way.
"""

import sys

import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from smc_ros.run import run_node


def make_node():
    node = rclpy.create_node("ponger")
    pub = node.create_publisher(Float64MultiArray, "/bench_pong", 10)
    if sys.argv[1:] == ["raw"]:
        answer = serialize_message(Float64MultiArray(data=[0.1, 0.2, 0.3]))
        node.create_subscription(JointState, "/bench_ping", lambda b: pub.publish(answer), 10,
                                 raw=True)
    else:
        node.create_subscription(
            JointState, "/bench_ping",
            lambda m: pub.publish(Float64MultiArray(data=list(m.position))), 10)
    return node


raise SystemExit(run_node(make_node, argv=[]))
