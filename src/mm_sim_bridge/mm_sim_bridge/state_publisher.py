"""The sim's outputs: the robot's URDF on ``/robot_description`` (transient local), and its
state: ``/joint_states`` and ``/odom`` written as bytes (:mod:`smc_ros.wire`), each where
its sample is due (:mod:`mm_sim_bridge.signals`), ``/ground_truth/odom`` beside odometry from
the wheels and ``/ground_truth/joint_states`` beside quantised or noisy joint states, then
``/clock`` (so the controllers' inputs go out first) and ``/tf`` (odom ->
base_link, where tf2_msgs is importable), the last two only with a subscriber. A state sent
again is the same bytes. With ``publish_limited_velocity`` the velocity command the base's
driver took, on ``/cmd_vel_out`` (TwistStamped, as diff_drive_controller publishes it),
stamped with the sim time it was taken at, once per command taken."""

from __future__ import annotations

from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from mm_sim_bridge.signals import Outgoing, SignalConfig
from smc_ros import wire
from smc_ros.qos import DESCRIPTION, RELIABLE_PUB
from smc_ros.topics import PublishCounter, create_matched_publisher

try:  # tf2_msgs is not in the PyPI wheel set; /tf is published only where it exists.
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the installation
    TFMessage = None


#: What the sim says at start when ``publish_tf`` asks for /tf and tf2_msgs is not there.
TF_OFF = ("publish_tf: /tf is off: tf2_msgs is not importable here (the ROS 2 wheels from "
          "PyPI have none; an installed Jazzy does); /odom carries the same pose")


class StatePublisher:
    def __init__(self, node, counter: PublishCounter, urdf: str, tf: bool = False,
                 base_frame: str = "base_link", signals: SignalConfig | None = None,
                 limited: bool = False) -> None:
        """``tf``: /tf asked for (``publish_tf``): one line at start if it cannot be;
        ``base_frame``: the link whose pose /odom carries (its child frame); ``signals``: the
        ground truth's topics beside signals that are not (``odom_source: wheels``, encoders
        or noise on the joints); ``limited``: ``/cmd_vel_out``."""
        self._counter, self.base_frame = counter, base_frame
        if tf and TFMessage is None:
            node.get_logger().info(TF_OFF)
        # The robot's URDF for the controllers (model pinocchio), RViz, Foxglove: latched.
        self.description_pub = node.create_publisher(String, "/robot_description",
                                                     DESCRIPTION)
        self.description_pub.publish(String(data=urdf))
        # Matches logged: a supervisor (demo) starts the sim once these reach the recorder.
        self.clock_pub = create_matched_publisher(node, Clock, "/clock", RELIABLE_PUB)
        self.js_pub = create_matched_publisher(node, JointState, "/joint_states", RELIABLE_PUB)
        self.odom_pub = create_matched_publisher(node, Odometry, "/odom", RELIABLE_PUB)
        self.tf_pub = (node.create_publisher(TFMessage, "/tf", RELIABLE_PUB)
                       if TFMessage is not None else None)
        self.truth_pub = (create_matched_publisher(node, Odometry, "/ground_truth/odom",
                                                   RELIABLE_PUB)
                          if signals is not None and signals.odom_truth else None)
        self.joint_truth_pub = (
            create_matched_publisher(node, JointState, "/ground_truth/joint_states",
                                     RELIABLE_PUB)
            if signals is not None and signals.joint_truth else None)
        self.limited_pub = (create_matched_publisher(node, TwistStamped, "/cmd_vel_out",
                                                     RELIABLE_PUB) if limited else None)
        self._limited_sent = 0
        #: The last state's messages, by its Outgoing (one per period and per reset).
        self._bytes: tuple[Outgoing, list[tuple[object, bytes]]] | None = None

    def publish(self, out: Outgoing, names: tuple[str, ...], effort: list[float],
                tf: bool) -> list[str]:
        """The state ``out`` (joint ``names``, the applied ``effort``); the state topics
        that went out."""
        if self._bytes is None or self._bytes[0] is not out:
            self._bytes = (out, self._encode(out, names, effort))
        for pub, data in self._bytes[1]:
            self._counter.publish(pub, data)
        sec, nanosec = wire.split_seconds(out.t)
        if self.clock_pub.get_subscription_count() > 0:   # use_sim_time nodes, recorders
            self._counter.publish(self.clock_pub, wire.encode_clock(sec, nanosec))
        if (tf and out.odom is not None and self.tf_pub is not None
                and self.tf_pub.get_subscription_count() > 0):
            self._counter.publish(self.tf_pub, self._tf(sec, nanosec, out.odom))
        return [pub.topic_name for pub, _ in self._bytes[1]]

    def limited_velocity(self, cmd) -> None:
        """``/cmd_vel_out``: the velocity command the driver took (a
        :class:`~mm_sim_bridge.commands.Command`: its value, the sim time it took it at),
        once per command taken."""
        value = cmd.value
        if self.limited_pub is None or cmd.taken == self._limited_sent or value is None:
            return
        self._limited_sent = cmd.taken
        sec, nanosec = wire.split_seconds(cmd.t_sim)
        self._counter.publish(self.limited_pub, wire.encode_twist_stamped(
            sec, nanosec, self.base_frame, float(value[0]), float(value[1])))

    def _encode(self, out: Outgoing, names: tuple[str, ...], effort: list[float]
                ) -> list[tuple[object, bytes]]:
        sec, nanosec = wire.split_seconds(out.t)
        msgs = []
        if out.joints is not None:
            q, dq = out.joints
            msgs.append((self.js_pub, wire.encode_joint_state(
                sec, nanosec, "", names, q.tolist(), dq.tolist(), effort)))
        if out.odom is not None:
            msgs.append((self.odom_pub, wire.encode_odometry(
                sec, nanosec, "odom", self.base_frame, *out.odom)))
        if out.truth is not None and self.truth_pub is not None:
            msgs.append((self.truth_pub, wire.encode_odometry(
                sec, nanosec, "odom", self.base_frame, *out.truth)))
        if out.joint_truth is not None and self.joint_truth_pub is not None:
            q, dq = out.joint_truth
            msgs.append((self.joint_truth_pub, wire.encode_joint_state(
                sec, nanosec, "", names, q.tolist(), dq.tolist(), effort)))
        return msgs

    def _tf(self, sec: int, nanosec: int, odom) -> object:
        msg = TransformStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = "odom"
        msg.child_frame_id = self.base_frame
        tr = msg.transform
        tr.translation.x, tr.translation.y, tr.translation.z = odom[0]
        r = tr.rotation
        r.x, r.y, r.z, r.w = odom[1]
        return TFMessage(transforms=[msg])
