"""A stopping node waits for its readers' acknowledgements, bounded (over real DDS): at once
when every reader has everything, ``timeout`` and a warning naming the topic when a reader
never acknowledges (its process frozen), so a supervisor's escalation (ros2 launch: SIGTERM
5 s after SIGINT) never kills a node that is only flushing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import rclpy
from std_msgs.msg import Float64MultiArray

from harness import udp_only
from smc_ros.qos import COMMAND_PUB
from smc_ros.topics import FLUSH_TIMEOUT, flush_publishers

READER = textwrap.dedent("""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    rclpy.init()
    node = rclpy.create_node("flush_reader")
    node.create_subscription(Float64MultiArray, "/flush_test", lambda m: None,
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    print("ready", flush=True)
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
""")


class Warnings:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, line: str) -> None:
        self.lines.append(line)


def test_the_flush_waits_for_a_live_reader_and_bounds_a_frozen_one(probe, tmp_path):
    assert FLUSH_TIMEOUT < 5.0   # inside ros2 launch's sigterm_timeout
    node = rclpy.create_node("flush_writer", context=probe.context)   # only its publisher
    reader = subprocess.Popen([sys.executable, "-c", READER], stdout=subprocess.PIPE,
                              text=True, env=os.environ | udp_only(tmp_path))   # it is killed
    try:
        assert reader.stdout.readline().strip() == "ready"
        pub = node.create_publisher(Float64MultiArray, "/flush_test", COMMAND_PUB)
        probe.wait_until(lambda: pub.get_subscription_count() == 1, 30.0, "the reader")
        msg = Float64MultiArray(data=[1.0, 2.0, 3.0])
        warnings = Warnings()
        node.get_logger = lambda: warnings   # what the flush logs

        for _ in range(100):
            pub.publish(msg)
        t0 = time.monotonic()
        assert flush_publishers(node, timeout=2.0) == []
        assert time.monotonic() - t0 < 1.0 and warnings.lines == []

        os.kill(reader.pid, signal.SIGSTOP)   # matched, but it will not acknowledge
        for _ in range(100):
            pub.publish(msg)
        t0 = time.monotonic()
        assert flush_publishers(node, timeout=0.6) == ["/flush_test"]
        waited = time.monotonic() - t0
        assert 0.5 < waited < 1.5
        assert len(warnings.lines) == 1 and "/flush_test" in warnings.lines[0]

        os.kill(reader.pid, signal.SIGCONT)   # awake: it takes the rest and acknowledges
        warnings.lines.clear()
        t0 = time.monotonic()
        assert flush_publishers(node, timeout=5.0) == []
        assert time.monotonic() - t0 < 4.0 and warnings.lines == []
    finally:
        os.kill(reader.pid, signal.SIGCONT)
        reader.kill()
        reader.wait(10)
        node.destroy_node()
