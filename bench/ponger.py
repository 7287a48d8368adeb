"""Echo process of the ping-pong benchmark: JointState in, Float64MultiArray out."""

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from smc_core.node_runtime import make_executor

rclpy.init()
node = rclpy.create_node("ponger")
pub = node.create_publisher(Float64MultiArray, "/bench_pong", 10)
node.create_subscription(JointState, "/bench_ping",
                         lambda m: pub.publish(Float64MultiArray(data=list(m.position))), 10)
executor = make_executor()
executor.add_node(node)
try:
    while rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
