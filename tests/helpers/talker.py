"""A minimal publisher process for the harness tests: SlidingModeState on /harness_chatter."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from mm_interfaces.msg import SlidingModeState


def main() -> None:
    rclpy.init(args=sys.argv)
    node = rclpy.create_node("harness_talker")
    pub = node.create_publisher(SlidingModeState, "/harness_chatter", 10)
    count = [0]

    def tick() -> None:
        count[0] += 1
        pub.publish(SlidingModeState(law="talker", error=[float(count[0])], status=0))

    node.create_timer(0.02, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:   # a tick that fired while SIGINT shut the context down
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
