"""The arm controller's base-motion input (rclpy side): ``/odom`` (nav_msgs/Odometry, the
twist of ``base_link`` in its own frame) or ``/cmd_vel`` (Twist or TwistStamped: the motion the
base is asked for), and with the model of the base's drive ``/cmd_vel_out`` (TwistStamped: the
commands its driver took), read as bytes into
:class:`~smc_arm_controller.base_input.BaseMotionInput`, and the log lines of the fixed-base
fallback."""

from __future__ import annotations

from collections.abc import Callable

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from smc_arm_controller.base_input import BaseMotionInput
from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.drive import BaseDrive
from smc_arm_controller.task import BasePose
from smc_core.functions import yaw_from_quaternion
from smc_ros import wire
from smc_ros.qos import BASE_MOTION_IN
from smc_ros.topics import stamp_seconds

TOPICS = {"odom": "/odom", "cmd_vel": "/cmd_vel"}
#: The velocity commands the base's driver took (diff_drive_controller's ``~/cmd_vel_out``
#: with ``publish_limited_velocity``; the sim's with its own): the drive's model's input.
DRIVE_TOPIC = "/cmd_vel_out"


class BaseMotionSubscriber:
    """Feeds the base's twist samples in; :meth:`motion` gives a state's base motion.
    ``state_time()`` is the latest state's time (the time of an unstamped command, and of
    every sample with ``time_source: clock``)."""

    def __init__(self, node: Node, source: str, stamped: bool, timeout: float,
                 filter_tau: float, state_time: Callable[[], float], by_stamp: bool,
                 drive: BaseDrive | None = None, agree: int = 1) -> None:
        self._node, self._state_time, self._by_stamp = node, state_time, by_stamp
        topic = TOPICS[source]
        self.input = BaseMotionInput(topic, timeout, filter_tau, drive, agree)
        msg_type, decode = ((Odometry, wire.decode_odometry) if source == "odom" else
                            (TwistStamped, wire.decode_twist_stamped) if stamped
                            else (Twist, wire.decode_twist))
        # Taken at each state (polled), not dispatched: a state of time t takes the newest
        # sample older than t, the step before's, and the executor may run the next state
        # before that sample's callback (seen under load: the state of 8 ms answered with the
        # odometry of 6 ms). What has arrived is taken first, so it is always there (the sim
        # publishes a step's odometry before the next step's joint states). A thousand deep
        # (BASE_MOTION_IN): copies of a state re-sent while this node was held up must not
        # push the step before's sample out.
        self._sub = node.create_polled_input(msg_type, topic, decode, self._on_twist,
                                             BASE_MOTION_IN, self._refused)
        # With the driver's model: the commands it took (diff_drive_controller's
        # ~/cmd_vel_out), taken the same way. The driver's, not the platform's /cmd_vel: in
        # lockstep the sim takes each answer before it steps and says so with the next state,
        # so a state finds the commands its step ran on; the platform's own copy may come
        # after it (a writer preempted between its two readers), and a watchdog's safe output
        # the sim sets aside never shows.
        self._commands = None if drive is None else node.create_polled_input(
            TwistStamped, DRIVE_TOPIC, wire.decode_twist_stamped, self._on_command,
            BASE_MOTION_IN, self._refused)
        # The state whose time is the latest (_state_t) and the one before it (_label_t):
        # what a take finds waiting came before the state being answered, so an unstamped
        # sample (every sample with time_source: clock) gets the time of the state before,
        # as it did when it was dispatched on arrival.
        self._state_t: float | None = None
        self._label_t: float | None = None
        self._taking = False
        self._since: float | None = None   # the state time the current fallback began at
        self._warned = False
        #: The frame of the odometry's pose (its header's frame_id), once one came.
        self.frame_id: str | None = None

    def _refused(self, reason: str) -> None:
        self._node.get_logger().warning(f"{self.input.source}: {reason}; not used",
                                        throttle_duration_sec=1.0)

    def _time_of(self, msg) -> float:
        header = getattr(msg, "header", None)
        return (stamp_seconds(header.stamp) if header is not None and self._by_stamp
                else self._label_t if self._taking and self._label_t is not None
                else self._state_time())

    def _on_command(self, msg) -> None:
        err = self.input.command(self._time_of(msg), msg.linear[0], msg.angular[2])
        if err:
            self._refused(err)

    def _on_twist(self, msg) -> None:
        header = getattr(msg, "header", None)
        t = self._time_of(msg)
        pose = None
        position = getattr(msg, "position", None)
        if position is not None:   # odometry: the base's pose too (the tool in the world)
            pose = BasePose(position[0], position[1], position[2],
                            yaw_from_quaternion(*msg.orientation))
            self.frame_id = header.frame_id
        err = self.input.add(t, msg.linear[0], msg.linear[1], msg.angular[2], pose)
        if err:
            self._refused(err)

    def motion(self, t: float, no_coupling: str = "", h: float = 0.0
               ) -> tuple[BaseMotion | None, str]:
        """The base's motion for the state of time ``t`` (``h`` after the one before) and
        what ``~/state`` says of it ("" with a motion). A fallback that lasts
        ``base_motion.timeout`` is one warning (a run's first state, whose step has no older
        sample, is none); its end one line.
        ``no_coupling``: why the model cannot use it (then never a motion)."""
        if no_coupling:
            return None, f"fixed-base model: {no_coupling}"
        self._take(t)
        motion = self.input.motion(t, h)
        if motion is not None:
            if self._warned:
                self._node.get_logger().info(f"{self.input.source}: base motion back: "
                                             "coupling feed-forward resumed")
            self._since, self._warned = None, False
            if self.input.drive_reason:
                note = (f"drive model unused ({self.input.drive_reason}): the base's "
                        f"acceleration from the {self.input.source} twist")
                self._node.get_logger().warning(note, throttle_duration_sec=5.0)
                return motion, note
            return motion, ""
        if self._since is None:
            self._since = t
        if not self._warned and t - self._since >= self.input.timeout:
            self._node.get_logger().warning(
                f"base motion unavailable ({self.input.reason}): the arm is controlled as on "
                "a fixed base until it returns")
            self._warned = True
        return None, f"fixed-base model: {self.input.reason}"

    def pose(self, t: float) -> tuple[BasePose | None, str]:
        """The base's pose at the state of time ``t`` (odometry only) and, without one, why."""
        self._take(t)
        pose = self.input.pose(t)
        return pose, "" if pose is not None else self.input.reason

    def _take(self, t: float) -> None:
        """The samples that have arrived, before the state of time ``t`` is answered."""
        if t != self._state_t:
            self._label_t, self._state_t = self._state_t, t
        self._taking = True
        try:
            self._sub.take()
            if self._commands is not None:
                self._commands.take()
        finally:
            self._taking = False

    def reset(self) -> None:
        self.input.reset()
        self._state_t = self._label_t = None
        self._since, self._warned = None, False


def subscribe_base_motion(node: Node, b, by_stamp: bool, state_time: Callable[[], float]
                          ) -> BaseMotionSubscriber | None:
    """The input ``b`` (the node's ``base_motion`` parameters) asks for; None for ``off``."""
    if b.source == "off":
        return None
    drive = (BaseDrive(b.drive_acceleration, b.drive_separation, b.drive_delay)
             if b.drive_acceleration > 0.0 else None)
    return BaseMotionSubscriber(node, b.source, b.cmd_vel_stamped, b.timeout, b.filter,
                                state_time, by_stamp, drive, b.agree)
