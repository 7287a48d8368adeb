"""The arm controller's task-space input (rclpy side): ``~/ee_reference``
(geometry_msgs/PoseStamped, the tool's target in the task frame) and the
:class:`~smc_arm_controller.task_reference.TaskReference` the node samples its joint
reference from while the tool is tracked in the world."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from smc_arm_controller.base_topics import BaseMotionSubscriber
from smc_arm_controller.model_source import ModelSource
from smc_arm_controller.task import TASK_NONE, rotation_from_quaternion
from smc_arm_controller.task_reference import (
    TASK_REFERENCES,
    TaskReference,
    TaskReport,
    no_model_report,
)
from smc_core.params import ParamValues
from smc_ros.qos import RELIABLE
from smc_ros.topics import stamp_seconds

Desired = tuple[np.ndarray, np.ndarray, np.ndarray]

#: What ``~/state`` carries while the reference is in joint space.
NO_TASK = TaskReport([], [], [], [], TASK_NONE)


def parse_pose(frame_id: str, task_frame: str, position: Sequence[float],
               orientation: Sequence[float]) -> tuple[np.ndarray, np.ndarray] | str:
    """A target's position and orientation, or why it is refused (another frame: there is no
    transform here; non-finite values; a zero quaternion)."""
    if frame_id not in ("", task_frame):
        return (f"~/ee_reference in frame {frame_id!r} refused: targets must be in task.frame "
                f"{task_frame!r} (no transforms here)")
    values = list(position) + list(orientation)
    if not all(map(math.isfinite, values)):
        return f"~/ee_reference with non-finite values {values} refused"
    if not any(orientation):
        return "~/ee_reference with a zero quaternion refused"
    return np.array(position, dtype=float), rotation_from_quaternion(*orientation)


class TaskInput:
    def __init__(self, node: Node, source: ModelSource) -> None:
        self._node, self._source = node, source
        self.reference: TaskReference | None = None
        self._kind, self._values, self._joints = "", None, ()
        #: Streamed samples not yet given to the reference, and the last two given (a
        #: rebuilt reference takes them again: the target and its velocity kept).
        self._pending: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=2)
        self._recent: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=2)
        self._streaming = False
        self._refused: set[str] = set()
        self.now = 0.0
        node.create_subscription(PoseStamped, "~/ee_reference", self._on_pose, RELIABLE)

    def configure(self, kind: str, values: ParamValues, joints: Sequence[str]) -> None:
        """The parameters. A change of the reference type, the ``task.*`` values or the
        joints rebuilds the task-space reference at the next state, from where the joint
        reference is (a streamed target stays the target); any other change leaves it."""
        if (kind, values, tuple(joints)) == (self._kind, self._values, self._joints):
            return
        self._kind, self._values, self._joints = kind, values, tuple(joints)
        self.reference = None
        if self._streaming:
            self._pending = deque(self._recent, maxlen=2)

    def stop(self) -> None:
        """Back to the joint reference (a trajectory, a new reference, a time reset)."""
        self.reference, self._streaming = None, False
        self._pending, self._recent = deque(maxlen=2), deque(maxlen=2)

    @property
    def active(self) -> bool:
        return self._kind in TASK_REFERENCES or self._streaming

    def _on_pose(self, msg: PoseStamped) -> None:
        if self._values is None:
            return
        p, o = msg.pose.position, msg.pose.orientation
        parsed = parse_pose(msg.header.frame_id, self._values.frame, (p.x, p.y, p.z),
                            (o.x, o.y, o.z, o.w))
        if isinstance(parsed, str):
            if parsed not in self._refused:
                self._refused.add(parsed)
                self._node.get_logger().error(parsed)
            return
        if not self._streaming:
            self._node.get_logger().info("~/ee_reference: tracking the streamed tool target")
        self._streaming = True
        stamp = stamp_seconds(msg.header.stamp)   # zero: unstamped, the latest state's time
        sample = (stamp if stamp > 0.0 else self.now, *parsed)
        self._pending.append(sample)
        self._recent.append(sample)

    def sample(self, t: float, now: float, dt: float, q: np.ndarray,
               base: BaseMotionSubscriber | None, start: Desired) -> tuple[Desired, TaskReport]:
        """The joint reference of the state (``t`` reference time, ``now`` the state's time)
        and its report. ``start``: the joint reference the task takes over from."""
        self.now = now
        if self.reference is None:
            try:
                kin = self._source.kinematics(self._joints, self._values.tool_frame)
            except ValueError as exc:
                still = np.zeros_like(start[0])
                return (start[0], still, still.copy()), no_model_report(str(exc))
            self.reference = TaskReference(kin, self._values, self._kind, start[0], start[1])
        while self._pending:
            self.reference.stream(*self._pending.popleft())
        pose, motion, reason = self._base_state(base)
        return self.reference.sample(t, self.now, dt, q, pose, motion, reason)

    def _base_state(self, base: BaseMotionSubscriber | None):
        if base is None or base.input.source != "/odom":
            return None, None, "task-space targets need the base's pose: base_motion.source odom"
        if base.frame_id is not None and base.frame_id != self._values.frame:
            return None, None, (f"/odom is in frame {base.frame_id!r}, task.frame is "
                                f"{self._values.frame!r} (no transforms here)")
        pose, reason = base.pose(self.now)
        return pose, base.input.motion(self.now), reason
