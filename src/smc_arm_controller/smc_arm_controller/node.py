"""``arm_controller``: the arm's sliding-mode controller as a ROS 2 node.

Subscribes ``/joint_states`` (sensor_msgs/JointState, joints picked by name), computes the law
on every message (event driven, optionally decimated) and publishes
``/effort_controller/commands`` (std_msgs/Float64MultiArray in ``joints`` order, the
JointGroupEffortController convention) and ``~/state`` (mm_interfaces/SlidingModeState).
A ``trajectory_msgs/JointTrajectory`` on ``~/joint_trajectory`` replaces the reference set by
the parameters, as joint_trajectory_controller does.

The arm's model: ``model: table1`` (the default) is the paper's arm in closed form;
``model: pinocchio`` builds it from the robot's URDF, the ``robot_description`` parameter
(as ros2_control takes it) or, when that is empty, the ``/robot_description`` topic
(std_msgs/String, transient local, as robot_state_publisher publishes it), for the ``joints``
named. Until that model exists every state gets the safe output (zero effort), with the
reason. The math lives in
:mod:`smc_arm_controller.laws`; this module only converts messages and parameters (the
per-step ones as bytes, through :mod:`smc_ros.wire`).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg

from smc_arm_controller.base_topics import subscribe_base_motion
from smc_arm_controller.dynamics import DynamicsModel
from smc_arm_controller.friction import with_friction
from smc_arm_controller.joint_inputs import JointPicker, not_in_latest, trajectory_from_points
from smc_arm_controller.laws import (
    DEFAULT_TORQUE_LIMITS,
    LAWS,
    ArmLaw,
    check_gains,
    make_law,
    per_joint,
)
from smc_arm_controller.model import GRAVITY
from smc_arm_controller.model_source import ModelSource
from smc_arm_controller.reference import REFERENCES, JointTrajectory, Reference
from smc_arm_controller.rejoin import Rejoin
from smc_arm_controller.task_reference import TASK_REFERENCES, TASK_SPECS, TaskReport, check_task
from smc_arm_controller.task_topics import NO_TASK, TaskInput
from smc_arm_controller.velocity import VelocityInput
from smc_core.friction import urdf_friction
from smc_core.functions import GEOMETRY
from smc_core.params import NodeValues, ParamGroup, ParamSpec
from smc_ros import wire
from smc_ros.controller_node import SlidingModeControllerNode, bools, floats
from smc_ros.markers import MarkerOutput, marker
from smc_ros.qos import COMMAND_PUB, DESCRIPTION, RELIABLE
from smc_ros.run import destroyed_on_failure, run_node
from smc_ros.topics import stamp_seconds


def _unique_names(v: list[str]) -> str | None:
    if len(set(v)) != len(v) or any(not n for n in v):
        return f"joints must be distinct non-empty names, got {v}"
    return None


NODE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("joints", ["arm_joint_1", "arm_joint_2", "arm_joint_3"],
              "names of the arm joints in JointState, in command order (model table1: the "
              "paper arm's three)", min_length=1, check=_unique_names),
    ParamSpec("model", "table1", "the arm's dynamics: table1 (the paper's arm, closed form) "
              "or pinocchio (from robot_description)", choices=("table1", "pinocchio"),
              read_only=True),
    ParamSpec("robot_description", "", "the robot's URDF (model pinocchio); empty: from the "
              "/robot_description topic", read_only=True),
    ParamSpec("law", "ntsm", "control law variant", choices=tuple(LAWS)),
    ParamSpec("torque_limits", [], "per-joint |tau| limits [N m], one per joint or one for "
              "all; empty: the URDF's <limit effort> (table1: "
              + ", ".join(f"{v:g}" for v in DEFAULT_TORQUE_LIMITS) + ")",
              lo=0.0, hi=1e5, min_length=0, item=float),
    ParamSpec("gravity", GRAVITY, "the site's gravitational acceleration [m/s^2] in the model",
              lo=0.0, hi=100.0, read_only=True),
    ParamSpec("base_link", "base_link", "model pinocchio: the URDF link whose twist the "
              "base-motion input gives (odometry's child frame)", read_only=True),
    ParamSpec("stamped", False, "publish the efforts as sensor_msgs/JointState (header: the "
              "answered state's stamp, name: joints, effort) instead of "
              "std_msgs/Float64MultiArray (topic_based_ros2_control's command form; a lockstep "
              "simulator matches each answer to its state by the stamp)", read_only=True),
    ParamSpec("decimation", 1, "compute on every N-th JointState", lo=1, hi=1000),
    ParamSpec("safe_effort", "gravity", "command while the watchdog is tripped or input is "
              "invalid: gravity compensation at the last valid state, or zero",
              choices=("gravity", "zero")),
)

#: ``reference.*``: the reference until a JointTrajectory arrives (a change restarts it, and
#: the law's state, at the next state).
REFERENCE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("type", "hold",
              "reference until a JointTrajectory arrives: hold (the joint positions of the "
              "first state seen), paper (sin t, cos t, t cos t; past its 5 s the amplitude "
              "levels off at 6 rad), setpoint, sine "
              "(setpoint + amplitude sin(2 pi frequency t)); the tool in the world: "
              "ee_circle (the task.* circle) or ee_hold (the tool's first pose, held)",
              choices=tuple(REFERENCES) + TASK_REFERENCES),
    ParamSpec("setpoint", [0.0], "set-point [rad] of reference.type setpoint (the "
              "centre of sine), one per joint or one for all", lo=-100.0, hi=100.0,
              min_length=1),
    ParamSpec("amplitude", [0.2], "amplitude [rad] of reference.type sine, one per "
              "joint or one for all", lo=0.0, hi=10.0, min_length=1),
    ParamSpec("frequency", [0.2], "frequency [Hz] of reference.type sine, one per "
              "joint or one for all", lo=0.0, hi=100.0, min_length=1),
)
REFERENCE_VECTORS = ("setpoint", "amplitude", "frequency")

#: ``base_motion.*``: where the base's motion comes from, for the model-based laws' coupling
#: feed-forward (eqs. C1-C6); ``off``: the arm is controlled as on a fixed base.
BASE_MOTION_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("source", "odom", "the base's motion: odom (the twist of /odom, its "
              "acceleration a filtered derivative), cmd_vel (the commanded base velocity) or "
              "off (a fixed-base model)", choices=("odom", "cmd_vel", "off"), read_only=True),
    ParamSpec("timeout", 0.1, "a base-motion sample older than this [s] at a state is stale: "
              "the fixed-base model until a fresh one comes", lo=1e-3, hi=10.0),
    ParamSpec("filter", 0.0, "time constant [s] of the low-pass on the base's acceleration "
              "(0: none; raise it for noisy odometry)",
              lo=0.0, hi=10.0),
    ParamSpec("agree", 3, "the base's acceleration fed forward is what the last this many "
              "derivatives of its twist agree on (eq. B5: the least of them when all have "
              "one sign, else 0): a contact's kick or a bump of fewer samples is not fed "
              "forward as if it lasted; 1: the derivative as it is", lo=1, hi=100,
              read_only=True),
    ParamSpec("cmd_vel_stamped", False, "source cmd_vel: geometry_msgs/TwistStamped instead "
              "of Twist", read_only=True),
    ParamSpec("drive_acceleration", 0.0, "the base driver's wheel acceleration limit [m/s^2] at "
              "the rim: > 0 takes the base's acceleration from the commands the driver took "
              "(/cmd_vel_out, diff_drive_controller's publish_limited_velocity) ramped at it "
              "(eqs. B1-B4, for odometry slower than the joint states; source odom); 0: from "
              "the twist's derivative", lo=0.0, hi=1e3, read_only=True),
    ParamSpec("drive_separation", GEOMETRY.Ld, "the driven wheels' separation [m] (the drive's "
              "model; the default robot's)", lo=1e-3, hi=100.0, read_only=True),
    ParamSpec("drive_delay", 0.0, "the base driver's latency [s]: a command acts this long after "
              "the driver took it (the drive's model)", lo=0.0, hi=1.0, read_only=True),
)

#: ``velocity.*``: the joint positions and velocities the laws take (eqs. V1-V4).
VELOCITY_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("estimate", "measured", "measured (the joint states' own velocities) or "
              "observer (positions and velocities from an observer driven by the arm's "
              "model, for quantised or slow joint states: docs/signals.md)",
              choices=("measured", "observer")),
    ParamSpec("bandwidth", 100.0, "the observer's bandwidth [rad/s] (both poles at it)",
              lo=1.0, hi=1e4),
    ParamSpec("delay", 0.0, "the observer's command delay [s]: the torque in effect is the "
              "command answering a state at least this long before (a driver's latency)",
              lo=0.0, hi=1.0),
    ParamSpec("encoder_ticks", 0, "the joint encoders' counts per revolution (revolute joints, "
              "read to the nearest count): the observer then trusts its prediction within half "
              "a count of the reading (eq. V4); 0: unknown, every residual corrects",
              lo=0, hi=1 << 30),
)

#: ``friction.*``: the joints' friction in the model (eq. F1), compensated by every
#: model-based law (not the paper's, whose law has no such term).
FRICTION_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("damping", [0.0], "viscous friction [N m s/rad] of each joint (one value: all) "
              "in the model", lo=0.0, hi=1e4, min_length=1),
    ParamSpec("coulomb", [0.0], "Coulomb friction [N m] of each joint (one value: all) in "
              "the model, smoothed over 0.05 rad/s as the simulator's", lo=0.0, hi=1e4,
              min_length=1),
    ParamSpec("from_urdf", False, "model pinocchio: add the URDF's <dynamics damping "
              "friction> of the joints (what the simulator adds to its plant)"),
)

#: ``rejoin.*``: the bounded return to the reference after a gap in the state input (eqs.
#: R1-R2).
REJOIN_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("gap", 0.1, "a state this long [s] after the previous one (a partition, a "
              "stall: the reference moved on while the driver held the arm) starts a blend "
              "back to the reference instead of closing the whole error at once; 0: never",
              lo=0.0, hi=3600.0),
    ParamSpec("acceleration", 2.0, "the blend's largest acceleration [rad/s^2] on top of the "
              "reference's own (it sets the blend's duration)", lo=1e-3, hi=1e4),
)

#: Every parameter of the node but the common ones: its own, ``reference.*``, each law's.
PARAM_GROUPS: tuple[ParamGroup, ...] = (
    ParamGroup("", NODE_SPECS), ParamGroup("reference", REFERENCE_SPECS),
    ParamGroup("base_motion", BASE_MOTION_SPECS), ParamGroup("task", TASK_SPECS),
    ParamGroup("rejoin", REJOIN_SPECS), ParamGroup("velocity", VELOCITY_SPECS),
    ParamGroup("friction", FRICTION_SPECS),
    *(cls.group() for cls in LAWS.values()))


@functools.lru_cache(maxsize=8)
def _indices(names: tuple[str, ...]) -> dict[str, int]:
    """Each name's index (a driver sends the same order every state: built once)."""
    return {n: i for i, n in enumerate(names)}


def _others_locked(model, names: tuple[str, ...], position, q: np.ndarray) -> np.ndarray:
    """``q``, once the model's other joints (a torso, fingers) are locked where this state
    measures them."""
    others = getattr(model, "others", ())
    if others:
        where = _indices(names)
        model.lock({n: position[where[n]] for n in others if n in where})
    return q


class ArmControllerNode(SlidingModeControllerNode):
    """Thin ROS wrapper around an :class:`ArmLaw`."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any):
        super().__init__("arm_controller", **kwargs)
        self.law: ArmLaw | None = None
        self.reference: Reference | None = None   # built at the first state (REFERENCES)
        self._trajectory: JointTrajectory | None = None
        self._traj_start, self._count = 0.0, 0
        self._last_q: np.ndarray | None = None
        self._last_desired: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._latest_names: tuple[str, ...] | None = None
        self.rejoin = Rejoin(REJOIN_SPECS[0].default, REJOIN_SPECS[1].default)
        self.velocity = VelocityInput()
        start = {s.name: self.start_up_value(s.name, s.default) for s in NODE_SPECS}
        self.source = ModelSource(start["model"], start["robot_description"], start["joints"],
                                  start["gravity"], start["base_link"])
        self.task = TaskInput(self, self.source)
        self.bind_parameters(PARAM_GROUPS)
        self.base = subscribe_base_motion(self, self.params.base_motion,
                                          self.params.time_source == "stamp",
                                          lambda: self.step_clock.last or 0.0)
        if self.source.waiting:
            self.get_logger().info(f"model pinocchio: {self.source.error}")
        if self.source.wants_description:
            self.create_subscription(String, "/robot_description", self._on_description,
                                     DESCRIPTION)
        self._stamped = bool(self.params.stamped)
        self.cmd_pub = self.create_output_publisher(
            JointState if self._stamped else Float64MultiArray, "/effort_controller/commands",
            COMMAND_PUB)
        self.subscribe_state(JointState, "/joint_states", wire.decode_joint_state,
                             self._on_state)
        self.create_subscription(JointTrajectoryMsg, "~/joint_trajectory",
                                 self._on_trajectory, RELIABLE)
        self.get_logger().info(
            f"arm_controller: law {self.params.law}, joints {self.params.joints}")

    # -- the model ------------------------------------------------------------------------------
    @property
    def model(self) -> DynamicsModel | None:
        return self.source.model

    def _on_description(self, msg: String) -> None:
        """The URDF from /robot_description (:meth:`ModelSource.take`): the law is built for
        the model, or the safe output goes on with the reason."""
        try:
            known = bool(self.source.description)
            if not self.source.take(msg.data, self.params.joints):
                if self.source.model is None and self.law is not None:
                    self.law = None
                    self.get_logger().error(f"model pinocchio: {self.source.error}")
                elif not known and self.source.description:
                    self.get_logger().info("kinematics: the URDF from /robot_description")
                return
            law = self.validate_parameters(self.params, None)
        except ValueError as exc:
            self.source.forget(f"/robot_description unusable: {exc}")
            self.get_logger().error(f"model pinocchio: {self.source.error}")
            return
        self.law = law
        self.get_logger().info(f"model pinocchio: {self.model.n} joints, the URDF from "
                               "/robot_description")

    # -- parameters -----------------------------------------------------------------------------
    def validate_parameters(self, v: NodeValues, previous: NodeValues | None
                            ) -> ArmLaw | None:
        """The law the values ask for (not installed; None while the pinocchio model waits
        for its URDF); a runtime ``joints`` change checked against the latest JointState."""
        n = len(v.joints)
        check_values(v, self.source.kind)
        if previous is not None and v.joints != previous.joints:
            if self.source.kind == "pinocchio":
                raise ValueError("joints cannot change at run time with model pinocchio (the "
                                 "model is built for them at start)")
            err = not_in_latest(list(v.joints), self._latest_names)
            if err:
                raise ValueError(err)
        if self.model is None:
            return None
        if self.model.n != n:
            raise ValueError(f"the model has {self.model.n} joints, joints has {n}")
        limits = self.source.torque_limits(v.torque_limits, v.joints)
        return make_law(v.law, model_with_friction(self.model, self.source, v), limits,
                        params=v.group(v.law))

    def install_parameters(self, v: NodeValues, previous: NodeValues | None,
                           law: ArmLaw) -> None:
        """The new law takes over at the next state: its integrator continues the old one's,
        unless the reference or the joints changed (then the reference restarts)."""
        if previous is not None and (v.reference != previous.reference
                                     or v.joints != previous.joints):
            self.step_clock.restart()  # a new reference starts now, from the next state
            self.reference = self._last_desired = None
            self.task.stop()
            self.rejoin.cancel()
        elif self.law is not None and law is not None:
            law.continue_from(self.law)
        self.law = law
        self._joints = list(v.joints)
        self._ref_values = (v.reference.type, _reference_vectors(v.reference, len(v.joints)))
        self._picker = JointPicker(self._joints)
        self.task.configure(v.reference.type, v.task, self._joints)
        self._decimation = int(v.decimation)
        self.velocity.configure(v.velocity, len(v.joints))
        self.rejoin.gap, self.rejoin.acceleration = v.rejoin.gap, v.rejoin.acceleration
        self._safe_mode = v.safe_effort

    def on_time_reset(self) -> None:
        self._trajectory = None
        self.velocity.reset()
        self.reference = self._last_desired = None
        self.task.stop()
        self.rejoin.cancel()
        if self.base is not None:
            self.base.reset()
        if self.law is not None:
            self.law.reset()

    # -- inputs ---------------------------------------------------------------------------------
    def _on_state(self, msg: wire.JointStateView) -> None:
        try:
            self._count += 1
            if self._count % self._decimation:
                return
            if self.law is None:
                self.reject_input(self.source.error or "no model", msg.header, kind="model")
                return
            self._latest_names = names = tuple(msg.name)
            parsed = self._picker.pick(names, msg.position, msg.velocity)
            if isinstance(parsed, str):
                self.reject_input(parsed, msg.header)
                return
            t, dt = self.accept_input(msg.header)
            base, note = (None, "") if self.base is None else self.base.motion(
                self.step_clock.last, self.model.no_coupling, dt)
            q, dq = self.velocity.estimate(t, *parsed, self.law.model, base)
            self._last_q = _others_locked(self.model, names, msg.position, q)
            desired, task = self._desired(t, dt, q)
            q_d, dq_d, ddq_d = self.rejoin.apply(t, dt, q, dq, desired)
            out = self.law.compute(q, dq, q_d, dq_d, ddq_d, dt if dt > 0.0 else 1e-3, base)
            self.velocity.sent(t, out.tau)
            self.answer(effort_command(out.tau, msg.header, self._joints, self._stamped))
            note = "; ".join(m for m in (note, self.rejoin.message(t)) if m)
            self.publish_state(msg.header, lambda: _state(
                self.law.name, self._joints, q_d, q, out, note, task, self.params.task.frame))
            task_markers(self.markers, task, t, msg.header, self.params.task.frame)
        except Exception as exc:
            self.reject_input(f"internal error: {exc!r}", msg.header)

    def _desired(self, t: float, dt: float, q: np.ndarray):
        """The joint reference of the state: a JointTrajectory, else the task-space
        reference while the tool is tracked in the world, else the parameters' reference."""
        if self.reference is None:
            kind, values = self._ref_values
            self.reference = REFERENCES.get(kind, REFERENCES["hold"])(q.copy(), values)
        if self._trajectory is not None:
            return self._trajectory.sample(self.step_clock.last - self._traj_start), NO_TASK
        if self.task.active:
            held = self._last_desired or self.reference.sample(t)
            self._last_desired, report = self.task.sample(
                t, self.step_clock.last, dt if dt > 0.0 else 1e-3, q, self.base, held)
            return self._last_desired, report
        self._last_desired = self.reference.sample(t)
        return self._last_desired, NO_TASK

    def _on_trajectory(self, msg: JointTrajectoryMsg) -> None:
        follow_trajectory(self, msg)

    def safe_effort(self) -> np.ndarray:
        """Gravity compensation at the last valid state (clamped), or zero."""
        if self._safe_mode == "gravity" and self._last_q is not None and self.law is not None:
            return np.clip(self.model.g(self._last_q), -self.law.torque_limits,
                           self.law.torque_limits)
        return np.zeros(len(self._joints))

    def send_safe(self, reason: str, status: int, header) -> None:
        tau = self.safe_effort()
        self.publish(self.cmd_pub, effort_command(tau, header, self._joints, self._stamped))
        self.publish_state(header, lambda: _safe_state(self.params.law, self._joints, tau,
                                                       status, reason))

    def on_shutdown(self) -> None:
        """Last command on the way out: the safe effort."""
        if self.watchdog.last_arrival is not None:
            self.publish(self.cmd_pub, effort_command(self.safe_effort(), self.unanswered_header(),
                                                      self._joints, self._stamped))


def model_with_friction(model: DynamicsModel, source: ModelSource, v: NodeValues):
    """``model`` with ``friction.*`` (F1): the parameters' damping and Coulomb friction, and
    with ``friction.from_urdf`` the URDF's (model pinocchio)."""
    n = len(v.joints)
    damping = per_joint("friction.damping", v.friction.damping, n)
    coulomb = per_joint("friction.coulomb", v.friction.coulomb, n)
    if v.friction.from_urdf and source.kind == "pinocchio" and source.urdf:
        d, f = urdf_friction(source.urdf, v.joints)
        damping, coulomb = damping + d, coulomb + f
    return with_friction(model, damping, coulomb)


def follow_trajectory(node: ArmControllerNode, msg: JointTrajectoryMsg) -> None:
    """``~/joint_trajectory``: follow it from its stamp (or now); an empty one: back to the
    parameter reference."""
    if not msg.points:
        node.get_logger().info("empty JointTrajectory: back to the parameter reference")
        node._trajectory = None
        node.step_clock.restart()
        return
    try:
        traj = trajectory_from_points(msg.joint_names, _points(msg), node._joints,
                                      node._last_q)
    except (ValueError, IndexError) as exc:
        node.get_logger().error(f"JointTrajectory rejected: {exc}")
        return
    now = node.step_clock.last
    now = node.get_clock().now().nanoseconds * 1e-9 if now is None else now
    node._trajectory, node._traj_start = traj, stamp_seconds(msg.header.stamp) or now
    node.task.stop()
    node.rejoin.cancel()
    node.get_logger().info(f"following a JointTrajectory of {traj.t.size} points "
                           f"({traj.t[-1]:.2f} s)")


def task_markers(markers: MarkerOutput, task, t: float, header: wire.Header, frame: str
                 ) -> None:
    """``~/markers`` while a task is tracked: the tool's target (a sphere) and the tool (a
    smaller one) in the task's frame."""
    from visualization_msgs.msg import Marker

    if len(task.reference) < 3 or not markers.due(t):
        return
    in_frame = wire.Header(header.stamp, frame)
    markers.publish([marker(Marker.SPHERE, "tool_target", in_frame, [task.reference[:3]],
                            (1.0, 0.5, 0.0, 0.8), 0.06),
                     marker(Marker.SPHERE, "tool", in_frame, [task.feedback[:3]],
                            (0.2, 0.9, 0.2, 0.8), 0.04)])


def effort_command(tau: np.ndarray, header: wire.Header, joints: list[str], stamped: bool
                   ) -> bytes:
    """The effort command: Float64MultiArray in ``joints`` order, or (``stamped``) a
    JointState stamped as the state it answers."""
    if stamped:
        return wire.encode_joint_state(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                                       joints, (), (), tau.tolist())
    return wire.encode_float64_multi_array(tau.tolist())


def check_values(v: NodeValues, model: str) -> None:
    """The rules between parameters (``ValueError`` naming them): joint counts of the model,
    the reference, the gains and the task vectors; a task-space reference needs /odom."""
    n = len(v.joints)
    if model == "table1" and n != 3:
        raise ValueError(f"model table1 is the paper's 3-joint arm, joints has {n}: for "
                         "another arm set model: pinocchio and robot_description")
    _reference_vectors(v.reference, n)
    check_gains({name: v.group(name) for name in LAWS}, n)
    if v.reference.type == "paper" and n != 3:
        raise ValueError(f"reference.type paper is the paper's 3-joint q_d, joints has {n}")
    check_task(v.task, n)
    if v.reference.type in TASK_REFERENCES and v.base_motion.source != "odom":
        raise ValueError(f"reference.type {v.reference.type} needs the base's pose: "
                         "base_motion.source odom")
    if v.base_motion.drive_acceleration > 0.0 and v.base_motion.source != "odom":
        raise ValueError("base_motion.drive_acceleration models the drive beside odometry "
                         "(its twist's level): base_motion.source odom")


def _reference_vectors(r, n: int) -> dict[str, np.ndarray]:
    """``reference.setpoint``, ``amplitude``, ``frequency``: one value per joint each."""
    return {key: per_joint(f"reference.{key}", r[key], n) for key in REFERENCE_VECTORS}


def _points(msg: JointTrajectoryMsg) -> list:
    return [(stamp_seconds(p.time_from_start), p.positions, p.velocities) for p in msg.points]


def _sliding_names(joints: list[str]) -> list[str]:
    return [f"s{i + 1}" for i in range(len(joints))]


def _state(law: str, joints: list[str], q_d, q, out, note: str, task: TaskReport,
           frame: str) -> dict[str, Any]:
    """A control step's ``~/state`` fields; the task-space ones empty while the reference is
    in joint space."""
    return dict(
        law=law, axis_names=joints, reference=floats(q_d), feedback=floats(q),
        error=floats(out.e), error_dot=floats(out.e_dot), sliding_names=_sliding_names(joints),
        sliding_variable=floats(out.s), output_names=joints, output=floats(out.tau),
        output_raw=floats(out.tau_raw), saturated=bools(out.saturated),
        message="; ".join(m for m in (note, task.message) if m),
        task_frame=frame if task.names else "", task_names=task.names,
        task_reference=floats(task.reference), task_feedback=floats(task.feedback),
        task_error=floats(task.error), task_status=task.status)


def _safe_state(law: str, joints: list[str], tau: np.ndarray, status: int, reason: str
                ) -> dict[str, Any]:
    """``~/state`` fields of a step that sent the safe effort: no reference, no error."""
    nan = [math.nan] * len(joints)
    return dict(
        law=law, axis_names=joints, reference=nan, feedback=nan, error=nan, error_dot=nan,
        sliding_names=_sliding_names(joints), sliding_variable=nan, output_names=joints,
        output=floats(tau), output_raw=floats(tau), saturated=[False] * len(tau),
        status=status, message=reason)


def main(argv: list[str] | None = None) -> int:
    return run_node(ArmControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
