"""The arm controller's task-space reference (no rclpy): the ``task.*`` parameters, the target
a reference type or the ``~/ee_reference`` stream gives, the differential IK that turns it
into the joint reference, and what ``~/state`` says of the tool in the world.

``reference.type ee_circle``: :class:`~smc_arm_controller.task.CircleTarget` from the
``task.*`` curve parameters, in reference time. ``ee_hold``: the tool's pose in the world at
the first state with a base pose, held there while the base drives. A pose on
``~/ee_reference`` (any reference type) takes over as a
:class:`~smc_arm_controller.task.StreamedTarget`, in the state inputs' time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.diff_ik import DifferentialIK, IKSettings
from smc_arm_controller.kinematics import ArmKinematics
from smc_arm_controller.laws import per_joint
from smc_arm_controller.task import (
    ORIENTATION_AXES,
    POSITION_AXES,
    TASK_NO_MODEL,
    BasePose,
    CircleTarget,
    FixedTarget,
    StreamedTarget,
    Target,
    log_rotation,
    rotation_from_rpy,
    task_error,
    tool_in_world,
)
from smc_core.params import ParamSpec, ParamValues

#: Reference types that track the tool in the world (the others are joint references).
TASK_REFERENCES = ("ee_circle", "ee_hold")

#: Arms of this many joints or more track the tool's orientation too.
FULL_POSE_JOINTS = 6

#: ``task.*``: the tool frame, the target curve of ``ee_circle`` and the IK (eqs. T1-T6).
TASK_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("tool_frame", "", "the URDF link (or frame) tracked in the world; empty: the "
              "last arm joint's child link, down its fixed joints (the paper robot: arm_tip)",
              read_only=True),
    ParamSpec("frame", "odom", "the frame of task-space targets: the odometry's frame "
              "(a target in another frame is refused)"),
    ParamSpec("center", [0.0, 0.0, 0.8], "ee_circle: the circle's centre [m] in the task frame",
              lo=-1e4, hi=1e4, length=3),
    ParamSpec("radius", 0.5, "ee_circle: radius [m]", lo=0.0, hi=1e4),
    ParamSpec("rate", 0.5, "ee_circle: angular rate [rad/s] (counter-clockwise)", lo=-100.0,
              hi=100.0),
    ParamSpec("phase", 0.0, "ee_circle: the angle [rad] of the start point about the centre",
              lo=-10.0, hi=10.0),
    ParamSpec("z_amplitude", 0.0, "ee_circle: amplitude [m] of a vertical sine on the circle",
              lo=0.0, hi=10.0),
    ParamSpec("z_frequency", 0.0, "ee_circle: its frequency [Hz]", lo=0.0, hi=100.0),
    ParamSpec("orientation", [math.pi, 0.0, 0.0], "ee_circle (arms of 6+ joints): the tool's "
              "orientation at the start, roll pitch yaw [rad] in the task frame; it turns "
              "with the circle", lo=-10.0, hi=10.0, length=3),
    ParamSpec("gain", 20.0, "K of the IK's pose loop [1/s] (T3)", lo=0.0, hi=1e4),
    ParamSpec("approach_speed", 0.5, "the fastest [m/s] the reference closes a position "
              "error (T3): a far or unreachable target is approached at this speed, on top of "
              "the target's own motion", lo=1e-3, hi=100.0),
    ParamSpec("approach_rate", 1.0, "the same for an orientation error [rad/s]", lo=1e-3,
              hi=100.0),
    ParamSpec("damping", 0.02, "lambda_0 of the damped least squares (T4); the damping acts "
              "where the Jacobian's smallest singular value is below 2 lambda_0", lo=1e-6,
              hi=10.0),
    ParamSpec("rest_pose", [], "arms with more joints than task axes: the pose the spare "
              "motion is pulled toward [rad], one per joint; empty: the pose at the start",
              lo=-100.0, hi=100.0, min_length=0, item=float),
    ParamSpec("rest_gain", 1.0, "its gain [1/s] (T4)", lo=0.0, hi=1e3),
    ParamSpec("max_velocity", [2.0], "joint reference speed limit [rad/s], one per joint or "
              "one for all (also capped by the URDF's <limit velocity>)", lo=1e-3, hi=1e3,
              min_length=1),
    ParamSpec("max_acceleration", [20.0], "joint reference acceleration limit [rad/s^2], one "
              "per joint or one for all", lo=1e-3, hi=1e5, min_length=1),
    ParamSpec("tolerance", 0.01, "position error [m] of the reference within which the tool "
              "counts as on target (task status)", lo=1e-6, hi=10.0),
    ParamSpec("orientation_tolerance", 0.05, "the same for the orientation [rad]", lo=1e-6,
              hi=3.2),
    ParamSpec("stream_timeout", 0.5, "a streamed target is extrapolated with the velocity of "
              "its last two samples for at most this long [s], then held", lo=1e-3, hi=100.0),
)


def check_task(v: ParamValues, n: int) -> None:
    """Per-joint task vectors of the right length (``ValueError`` naming the parameter)."""
    for key in ("max_velocity", "max_acceleration"):
        per_joint(f"task.{key}", v[key], n)
    if v.rest_pose and len(v.rest_pose) != n:
        raise ValueError(f"task.rest_pose has {len(v.rest_pose)} values for {n} joints")


def ik_settings(v: ParamValues, kin: ArmKinematics) -> IKSettings:
    n, lim = kin.n, kin.limits
    return IKSettings(
        gain=v.gain, damping=v.damping, rest_gain=v.rest_gain,
        approach_speed=v.approach_speed, approach_rate=v.approach_rate,
        v_max=np.minimum(per_joint("task.max_velocity", v.max_velocity, n), lim.velocity),
        a_max=per_joint("task.max_acceleration", v.max_acceleration, n),
        lower=lim.lower, upper=lim.upper, tolerance=v.tolerance,
        orientation_tolerance=v.orientation_tolerance, orientation=n >= FULL_POSE_JOINTS)


def circle_target(v: ParamValues, full_pose: bool) -> CircleTarget:
    R0 = rotation_from_rpy(*v.orientation) if full_pose else None
    return CircleTarget(v.center, v.radius, v.rate, v.phase, v.z_amplitude, v.z_frequency, R0)


@dataclass(frozen=True)
class TaskReport:
    """The task-space part of ``~/state``."""

    names: list[str]
    reference: list[float]
    feedback: list[float]
    error: list[float]
    status: int
    message: str = ""


def _pose_vector(p: np.ndarray, R: np.ndarray | None) -> list[float]:
    return list(p) + ([] if R is None else list(log_rotation(R)))


class TaskReference:
    """One task-space run: the target and the IK from where the joint reference was."""

    def __init__(self, kin: ArmKinematics, v: ParamValues, kind: str,
                 q0: np.ndarray, dq0: np.ndarray | None = None) -> None:
        self.kin, self.kind, self.timeout = kin, kind, v.stream_timeout
        settings = ik_settings(v, kin)
        self.full_pose = settings.orientation
        rest = np.asarray(v.rest_pose, dtype=float) if v.rest_pose else None
        self.ik = DifferentialIK(kin, q0, settings, rest)
        if dq0 is not None:
            self.ik.dq = np.asarray(dq0, dtype=float).copy()
        self.target: Target | None = circle_target(v, self.full_pose) if kind == "ee_circle" \
            else None
        self._streamed: StreamedTarget | None = None
        n = 6 if self.full_pose else 3
        self.names = list(POSITION_AXES + ORIENTATION_AXES)[:n]

    def stream(self, now: float, p, R: np.ndarray | None) -> None:
        """A streamed target of state time ``now`` takes over."""
        self._streamed = StreamedTarget(now, p, R if self.full_pose else None, self.timeout,
                                        self._streamed)
        self.target = self._streamed

    def sample(self, t: float, now: float, dt: float, q: np.ndarray, base: BasePose | None,
               motion: BaseMotion | None, reason: str = ""
               ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], TaskReport]:
        """The joint reference for the state ``(t`` reference time, ``now`` state time) and
        the report: the tool's measured pose (``q`` moved by ``base``) against the target."""
        if self.target is None and self.kind == "ee_hold" and base is not None:
            p, R = tool_in_world(self.kin, q, base)
            self.target = FixedTarget(p, R if self.full_pose else None)
        target = None if self.target is None else self.target.sample(
            now if self.target is self._streamed else t)
        step = self.ik.step(dt, target, base, motion)
        nan = [math.nan] * len(self.names)
        if target is None or base is None:
            message = reason if base is None else "no target yet (~/ee_reference)"
            return (step.q, step.dq, step.ddq), TaskReport(
                self.names, nan if target is None else _pose_vector(target.p, target.R),
                nan, nan, step.status, message)
        p, R = tool_in_world(self.kin, q, base)
        R = R if self.full_pose else None
        return (step.q, step.dq, step.ddq), TaskReport(
            self.names, _pose_vector(target.p, target.R), _pose_vector(p, R),
            list(task_error(target, p, R)), step.status)


def no_model_report(reason: str) -> TaskReport:
    return TaskReport([], [], [], [], TASK_NO_MODEL, reason)
