"""Echo process of the ping-pong benchmark: JointState in, Float64MultiArray out."""

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

rclpy.init()
node = rclpy.create_node("ponger")
pub = node.create_publisher(Float64MultiArray, "/bench_pong", 10)
node.create_subscription(JointState, "/bench_ping",
                         lambda m: pub.publish(Float64MultiArray(data=list(m.position))), 10)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
