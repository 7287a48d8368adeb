"""``ros2 run mm_bringup live``: the running robot in Foxglove or Lichtblick, over the Foxglove
WebSocket protocol (the ``foxglove-sdk`` server; open a Foxglove WebSocket connection to
``ws://127.0.0.1:8765``).

It serves ``/robot_description``, ``/joint_states``, ``/odom`` and the controllers' ``~/state``
as they are published (CDR, with their ``ros2msg`` schemas), and ``/tf`` and ``/tf_static``
derived from them as a bag's are (:mod:`mm_bag.tf`: every link's transform, stamped with the
time it is served, the clock the viewer's live view runs on). A viewer that connects later
gets ``/robot_description`` and ``/tf_static`` again within a second (the protocol keeps no
latched messages).

Parameters: ``port`` (8765; 0 takes a free one, logged), ``host`` (127.0.0.1: this machine
only; ``0.0.0.0`` serves every interface).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from mm_bag import tf
from mm_bag.writer import message_definition
from smc_core.params import ParamGroup, ParamSpec
from smc_ros.node_params import ParameterBinder
from smc_ros.run import run_node

#: The live node's parameters.
LIVE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("port", 8765, "the WebSocket server's TCP port (0: a free one, logged)", lo=0,
              hi=65535, read_only=True),
    ParamSpec("host", "127.0.0.1", "the address served (127.0.0.1: this machine only; "
              "0.0.0.0: every interface)", read_only=True),
)

#: What is served as published: topic -> type.
SERVED = {tf.DESCRIPTION: "std_msgs/msg/String", tf.JOINT_STATES: "sensor_msgs/msg/JointState",
          tf.ODOM: "nav_msgs/msg/Odometry",
          "/platform_controller/state": "mm_interfaces/msg/SlidingModeState",
          "/arm_controller/state": "mm_interfaces/msg/SlidingModeState"}
#: How often the latched topics go out again [s].
RESEND_PERIOD = 1.0


def _type(type_name: str) -> Any:
    from mm_bag.record import import_type

    return import_type(type_name)


class LiveNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("live", **kwargs)
        import foxglove

        p = ParameterBinder(self, [ParamGroup("", LIVE_SPECS)]).values
        host, port = str(p.host), int(p.port)
        try:
            self.server = foxglove.start_server(name="mm_smc live", host=host, port=port)
        except Exception as exc:   # the port taken, an address not on this machine
            raise ValueError(f"live: cannot serve on {host}:{port}: {exc}") from exc
        self.channels = {}
        for topic, type_name in {**SERVED, tf.TF: tf.TF_TYPE, tf.TF_STATIC: tf.TF_TYPE}.items():
            schema = foxglove.Schema(name=type_name, encoding="ros2msg",
                                     data=message_definition(type_name).encode())
            self.channels[topic] = foxglove.Channel(topic, schema=schema,
                                                    message_encoding="cdr")
        self.deriver = tf.TfDeriver()
        self.description: bytes | None = None   # sent again with /tf_static (latched)
        for topic, type_name in SERVED.items():
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
            if topic == tf.DESCRIPTION:
                qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(_type(type_name), topic,
                                     lambda data, t=topic: self._on(t, data), qos, raw=True)
        self.create_timer(RESEND_PERIOD, self._resend)
        self.get_logger().info(
            f"live: serving {', '.join([*SERVED, tf.TF, tf.TF_STATIC])} on "
            f"ws://{host}:{self.server.port} (Foxglove or Lichtblick: open connection, "
            "Foxglove WebSocket)")

    def _log(self, topic: str, data: bytes, now: int) -> None:
        self.channels[topic].log(data, log_time=now)

    def _on(self, topic: str, data: bytes) -> None:
        now = time.time_ns()
        self._log(topic, data, now)
        if topic == tf.DESCRIPTION:
            self.description = data
        try:
            derived = self.deriver.take(topic, data, now)
        except Exception as exc:   # a URDF that does not parse: the rest is still served
            self.get_logger().error(f"live: no /tf from {topic}: {exc!r}",
                                    throttle_duration_sec=5.0)
            return
        for name, payload in derived:
            self._log(name, payload, now)

    def _resend(self) -> None:
        """The latched topics again, for a viewer that connected since."""
        now = time.time_ns()
        if self.description is not None:
            self._log(tf.DESCRIPTION, self.description, now)
        for name, payload in self.deriver.static(now):
            self._log(name, payload, now)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(LiveNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
