"""The platform controller's stability input (rclpy side): the robot's URDF on
``/robot_description`` and the arm's pose on ``/joint_states``, turned into the envelope of
the commands the robot bears (:mod:`smc_platform_controller.motion_limits`), with the last
command sent (stops and catch-ups are ramps from it).

On by default (``stability.enabled``): until the URDF and a joint state have come the envelope is
the fixed ``stability.fallback_accel`` in every direction. A state of time ``t`` takes the
newest joint state *older* than ``t`` (a simulator publishes a step's joint states and
odometry together, in either order at the controller: the rule makes a lockstep run the same
run every time, as the arm controller's base input does).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from mm_description.robots import PAPER_ROBOT
from smc_core.params import ParamSpec, ParamValues
from smc_platform_controller.arm_load import ArmLoad, ArmLoadError
from smc_platform_controller.motion_limits import (
    Envelope,
    TorqueBounds,
    brake_step,
    driver_anchor,
    limit,
)
from smc_platform_controller.stability import Drive, StabilityError, StabilityModel
from smc_ros import wire
from smc_ros.qos import DESCRIPTION, POLLED_IN
from smc_ros.topics import stamp_seconds

#: ``stability.*``.
STABILITY_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("enabled", True, "keep every command inside the robot's stability margins "
              "(the URDF from /robot_description, the arm's pose from /joint_states) and "
              "ramp every stop and start; false: the law's command as it is (limits.* only)",
              read_only=True),
    ParamSpec("safety_factor", 1.5, "the margins are divided by this", lo=1.0, hi=100.0),
    ParamSpec("traction", True, "keep the zero-moment point where every driven wheel stays "
              "loaded (the traction region of the URDF's contacts), not only inside the "
              "support polygon: with one wheel unloaded the base spins out"),
    ParamSpec("traction_factor", 1.2, "the traction region's margins are divided by this",
              lo=1.0, hi=100.0),
    ParamSpec("yaw_reserve", 6.0, "the yaw acceleration [rad/s^2] every command held leaves "
              "room for, either way (a centre of mass off the axle swings sideways when the "
              "turn rate changes)", lo=0.0, hi=1000.0),
    ParamSpec("driver_brake", 1.0, "the deceleration [m/s^2] the robot's driver brakes at "
              "when commands stop: braking from any command sent must be safe",
              lo=0.0, hi=100.0),
    ParamSpec("driver_lead", 0.05, "how far [m/s] each side's rim speed in the command a "
              "step starts from may run ahead of the driven wheels' measured speeds "
              "(/joint_states' velocities, eq. S9): a driver slower than the commands is "
              "then never asked more than the margins from where it is; 0.05 covers a "
              "50 Hz joint state's age at 2 m/s^2; 100: the last command alone",
              lo=0.0, hi=100.0),
    ParamSpec("driver_acceleration", 2.0, "the acceleration [m/s^2] at the rim a wheel's "
              "driver may ramp at (the simulator's default, 20 rad/s^2 at 0.1 m): the lead "
              "(S9) holds only where the turn rate's jump when a ramping wheel arrives, "
              "2 x this / the wheels' separation, exceeds the yaw acceleration the margins "
              "bear at rest (a weak arm); elsewhere a lagging driver is left to catch up; "
              "0: nowhere", lo=0.0, hi=100.0),
    ParamSpec("fallback_accel", 1.0, "the acceleration limit [m/s^2] in every direction "
              "until the URDF and the joint states have come (of the centre of mass, taken "
              "0.1 m behind the axle: at 1 m/s^2 the turn rate's change within 10 rad/s^2, "
              "a turn held at up to 0.4 m/s^2 with the default yaw_reserve)",
              lo=1e-3, hi=100.0),
    ParamSpec("arm_joints", list(PAPER_ROBOT.arm_joints), "the arm's joints: the base's "
              "motion is kept where the torques it demands of them (at their measured pose) "
              "stay within each joint's <limit effort> less its gravity torque and "
              "arm_reserve; empty: no such bound", min_length=0, read_only=True, item=str),
    ParamSpec("arm_reserve", 0.3, "the fraction of each arm joint's torque limit kept for the "
              "arm's own control (the base's motion may take the rest beyond gravity)",
              lo=0.0, hi=0.95, read_only=True),
    ParamSpec("base_link", "base_link", "the URDF link the commands move", read_only=True),
    ParamSpec("wheel_joints", ["left_wheel_joint", "right_wheel_joint"], "the URDF's driven "
              "wheel joints (their links' contacts)", min_length=1, read_only=True),
    ParamSpec("caster_links", [], "the URDF's caster links (their contacts); empty: every "
              "link whose collision geometry touches the ground at rest is a support (a "
              "caster inside the base's mesh makes the base link one)", min_length=0,
              read_only=True, item=str),
)

#: How often the envelope follows the arm [s].
UPDATE_PERIOD = 0.02


#: Where the fallback takes the centre of mass [m]: this far behind the axle, so that the
#: turn rate's change and the spin are bounded too before the URDF and the arm's pose are
#: known (with ``fallback_accel`` 1 m/s^2: alpha within 10 rad/s^2, 3.2 rad/s on the spot,
#: and the yaw reserve of 6 rad/s^2 takes 0.6 m/s^2 of the lateral 1: a turn is held at up
#: to 0.4 m/s^2 of v omega).
FALLBACK_LEVER = 0.1


def box(accel: float) -> Envelope:
    """The envelope ``|a_x| <= accel``, ``|a_y| <= accel`` for the centre of mass's
    acceleration (S5a), the centre of mass :data:`FALLBACK_LEVER` behind the axle."""
    c = np.array([-FALLBACK_LEVER, 0.0])
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return Envelope(square + c, c, 1.0 / accel)


class WheelRims:
    """(S9) the driven wheels' rim speeds in a joint state (G4): each sample read once, the
    wheels' places in the names found once per name layout (messages alike share their
    names)."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._read: tuple[Any, tuple[float, float] | None] = (None, None)
        self._index: tuple[Any, list[int] | None] = (None, None)
        self._warned = False

    def of(self, sample: Any, drive: Drive, view: Callable[[], wire.JointStateView | None]
           ) -> tuple[float, float] | None:
        """The rims of the joint state ``sample`` (``view()`` decodes it; None: malformed)."""
        if self._read[0] is not sample:
            decoded = view()
            self._read = (sample, None if decoded is None else self._rims(decoded, drive))
        return self._read[1]

    def _rims(self, view: wire.JointStateView, drive: Drive) -> tuple[float, float] | None:
        if self._index[0] is not view.name:
            index = {n: i for i, n in enumerate(view.name)}
            found = [index.get(j) for j in drive.joints]
            self._index = (view.name, None if None in found else found)
        found = self._index[1]
        speeds = (None if found is None or len(view.velocity) != len(view.name)
                  else [view.velocity[i] for i in found])
        if speeds is None or not all(math.isfinite(x) for x in speeds):
            if not self._warned:   # once, until the wheels' speeds come again
                self._node.get_logger().warning(
                    "stability: /joint_states carries no finite velocity of every wheel in "
                    f"{', '.join(drive.joints)}: commands are limited from the last one "
                    "sent, not from where the wheels are (eq. S9)")
            self._warned = True
            return None
        self._warned = False
        return drive.rim_speeds(dict(zip(drive.joints, speeds, strict=True)))


class StabilityInput:
    def __init__(self, node: Node, v: ParamValues, by_stamp: bool = True,
                 state_time: Callable[[], float] = lambda: 0.0) -> None:
        # Pinocchio (the model's kinematics) imported now, with the node: imported when the
        # first /robot_description came, it held up the answers to the states arriving then
        # by 0.1-0.2 s here (a lockstep sim waited; on a robot, commands were late).
        import pinocchio  # noqa: F401

        self._node, self.values = node, v
        self._by_stamp, self._state_time = by_stamp, state_time
        self.model: StabilityModel | None = None
        #: (S8) the arm's torque bounds (None: no arm named, or it could not be modelled).
        self.arm: ArmLoad | None = None
        self.envelope = box(v.fallback_accel)
        self._joints: deque[tuple[float, Any]] = deque(maxlen=8)
        self._updated = -math.inf
        #: The last command of the law sent and its time (None before the first).
        self.last: tuple[float, float, float] | None = None
        #: The safe output's ramp to rest: its last command.
        self._ramp: tuple[float, float] | None = None
        #: (S9) the driven wheels' rim speeds, read from the joint states.
        self._rims = WheelRims(node)
        node.create_subscription(String, "/robot_description", self._on_description,
                                 DESCRIPTION)
        # Taken at each update only (every UPDATE_PERIOD), never dispatched: the samples it
        # keeps (POLLED_IN) hold the step before's even when this node was held up while the
        # sim sent its state again and again.
        self._joint_input = node.create_polled_input(
            JointState, "/joint_states", wire.decode_joint_state_header, self._on_joints,
            POLLED_IN, self._refused)

    def reset(self) -> None:
        """A time reset (a simulator reset, a bag replayed again): the limits start over as
        at start-up, from the fallback box until the first joint state of the new run, with
        no last command and no ramp (the model and the arm's bound stay: the same robot; the
        joint states drop the old run's samples themselves, when their time goes back, and
        the new run's first may have come already). Without it the first command after a
        reset was limited by the old run's last envelope, where the arm's pose had been."""
        self.envelope = box(self.values.fallback_accel)
        self._updated = -math.inf
        self.last = self._ramp = None

    def _refused(self, reason: str) -> None:
        self._node.get_logger().warning(f"/joint_states: {reason}; not used",
                                        throttle_duration_sec=5.0)

    def _on_description(self, msg: String) -> None:
        if self.model is not None:
            return
        v = self.values
        try:
            model = StabilityModel(msg.data, v.base_link, v.wheel_joints, v.caster_links)
        except StabilityError as exc:
            self._node.get_logger().error(f"stability: {exc}; the fallback limits stay")
            return
        # the arm's bound (S8) first, the model last: the first envelope has both, and the
        # line below (which a supervisor may start the run on) comes once both are there
        self.arm = self._arm_load(msg.data, model.gravity)
        self.model = model
        log = self._node.get_logger()
        log.info("stability: the robot's margins from /robot_description; "
                 + model.found.summary(v.wheel_joints))
        for line in [*model.found.light_wheels(v.wheel_joints), *model.found.unnamed_lines()]:
            log.warning(f"stability: {line}")
        if model.drive is None:
            log.warning("stability: the driven wheels are not on both sides of "
                        f"{v.base_link}: commands are limited from the last one sent, not "
                        "from where the wheels are (eq. S9)")

    def _arm_load(self, urdf: str, gravity: float) -> ArmLoad | None:
        v, log = self.values, self._node.get_logger()
        if not v.arm_joints:
            return None
        try:
            arm = ArmLoad(urdf, v.base_link, v.arm_joints, v.arm_reserve, gravity)
        except ArmLoadError as exc:
            log.error(f"stability: no arm-torque bound: {exc} (stability.arm_joints names "
                      "the arm's joints; [] for none)")
            return None
        if arm.unlimited:
            log.warning("stability: no <limit effort> in the URDF for "
                        f"{', '.join(arm.unlimited)}: their torques are not bounded")
        log.info(f"stability: the base's motion kept within the arm's torque limits less "
                 f"{100 * v.arm_reserve:.0f} % ({', '.join(arm.joints)})")
        return arm

    def _on_joints(self, msg: wire.LaterJointState | wire.JointStateView) -> None:
        # its header only: the body is decoded for the sample an update reads (one in
        # UPDATE_PERIOD's worth)
        if self.model is None:
            return
        t = stamp_seconds(msg.header.stamp) if self._by_stamp else self._state_time()
        if self._joints and t <= self._joints[-1][0]:
            if t == self._joints[-1][0]:   # a copy (the sim sending a state again): the same
                self._joints.pop()         # step, so no copy pushes the step before's out
            else:
                self._joints.clear()   # time went back (a reset)
        self._joints.append((t, msg))   # read at the next update only

    def _update(self, t: float) -> None:
        if self.model is None or 0.0 <= t - self._updated < UPDATE_PERIOD:
            return   # checked before the search below: this runs for every command
        self._joint_input.take()
        view = self._newest_before(t)
        if view is None:
            return
        joints = {n: p for n, p in zip(view.name, view.position, strict=True)
                  if math.isfinite(p) and self.model.model.existJointName(n)}
        try:
            margins = self.model.margins(joints)
        except StabilityError as exc:
            self._node.get_logger().error(f"stability: {exc}", throttle_duration_sec=5.0)
            return
        v = self.values
        self.envelope = Envelope.of(margins, self.model.polygon, v.safety_factor,
                                    self.model.traction if v.traction else None,
                                    v.traction_factor, self._torque(joints))
        self._updated = t

    def _newest_before(self, t: float) -> wire.JointStateView | None:
        """The newest joint state older than ``t`` whose body reads (a malformed one: one
        line, dropped, and the one before it taken)."""
        for sample in reversed([j for j in self._joints if j[0] < t]):
            msg = sample[1]
            try:   # an rclpy-deserialized message (another encapsulation) is whole already
                view = msg.view() if isinstance(msg, wire.LaterJointState) else msg
                if len(view.position) != len(view.name):
                    raise wire.WireError(f"{len(view.name)} names but {len(view.position)} "
                                         "positions")
            except wire.WireError as exc:
                self._refused(f"malformed JointState: {exc}")
                self._joints.remove(sample)
                continue
            return view
        return None

    def _torque(self, joints: dict[str, float]) -> TorqueBounds | None:
        """(S8) at the arm's measured pose (its other joints locked where measured)."""
        if self.arm is None:
            return None
        missing = [n for n in self.arm.joints if n not in joints]
        if missing:
            self._node.get_logger().warning(
                f"stability: /joint_states lacks {', '.join(missing)}: no arm-torque bound "
                "this update", throttle_duration_sec=5.0)
            return None
        self.arm.lock(joints)
        return self.arm.bounds([joints[n] for n in self.arm.joints])

    def limit(self, t: float, v: float, w: float, measured: tuple[float, float],
              gap: float) -> tuple[float, float, bool]:
        """The command to send at ``t`` for the law's ``(v, w)``: from the last one sent, or,
        after more than ``gap`` without one (a stall, a partition, the first), from the
        base's measured motion."""
        self._update(t)
        if self.last is None or not 0.0 < t - self.last[0] <= gap:
            v0, w0, dt = measured[0], measured[1], 1e-3
        else:
            v0, w0, dt = self.last[1], self.last[2], t - self.last[0]
            rims = self._wheel_rims(t, gap) if self._lead_holds() else None
            if rims is not None:
                v0, w0 = driver_anchor(v0, w0, rims, self.model.drive.geometry,
                                       self.values.driver_lead)
        out = limit(self.envelope, v0, w0, v, w, dt, self.values.driver_brake,
                    self.values.yaw_reserve)
        self.last, self._ramp = (t, out[0], out[1]), None
        return out

    def _lead_holds(self) -> bool:
        """(S9) where the driver's catch-up can leave the envelope: a ramping wheel's
        arrival jumps the turn rate at 2 a / b, beyond the yaw room at rest (2 alpha_room)."""
        drive = None if self.model is None else self.model.drive
        return (drive is not None and self.values.driver_acceleration / drive.separation
                > self.envelope.alpha_room)

    def _wheel_rims(self, t: float, gap: float) -> tuple[float, float] | None:
        """(S9) the driven wheels' rim speeds, left and right, in the newest joint state
        older than ``t`` (None: none within ``gap``, or it lacks them)."""
        self._joint_input.take()
        newest = next((j for j in reversed(self._joints) if j[0] < t), None)
        if newest is None or t - newest[0] > gap:
            return None
        return self._rims.of(newest[1], self.model.drive, lambda: self._newest_before(t))

    def brake(self, t: float, dt: float) -> tuple[float, float]:
        """One step of a ramp to rest from the last command (the watchdog's output, a
        rejected input's). The ramp does not become the law's last command: the law's next
        command is limited from the last one when its state comes within ``gap`` of the
        previous state (a simulator that stalled: its world did not move, the ramp was never
        applied; a lockstep run stays the same run), else from the measured twist (the
        robot ran on the ramp meanwhile). So the choice hangs on the states' stamps only."""
        start = self._ramp or (self.last[1:] if self.last is not None else None)
        if start is None:
            return 0.0, 0.0
        v, w = brake_step(self.envelope, start[0], start[1], dt)
        self._ramp = (v, w)
        return v, w
