"""``platform_controller``: the platform's kinematic sliding-mode controller as a ROS 2 node.

Subscribes ``/odom`` (nav_msgs/Odometry: pose of ``base_link``, the point M midway between
the driven wheels), computes the law on every message and publishes ``/cmd_vel``
(geometry_msgs/Twist, or TwistStamped with ``stamped: true`` as ros2_control's Jazzy
diff_drive_controller expects) and ``~/state`` (mm_interfaces/SlidingModeState). Streamed
``mm_interfaces/PlatformReference`` samples on ``~/reference`` replace the trajectory set by
the parameters. The math lives in :mod:`smc_platform_controller.laws`; the per-step messages
are read and written as bytes through :mod:`smc_ros.wire`.
"""

from __future__ import annotations

import math
from typing import Any

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry

from mm_interfaces.msg import PlatformReference as PlatformReferenceMsg
from mm_interfaces.msg import SlidingModeState
from smc_core.functions import quaternion_from_yaw, yaw_from_quaternion
from smc_core.params import NodeValues, ParamGroup, ParamSpec
from smc_platform_controller.kinematics import error_rate, kanayama_error, reference_from_error
from smc_platform_controller.laws import LAWS, LIMITS, PlatformLaw, make_law
from smc_platform_controller.reference import (
    REFERENCES,
    PlatformReference,
    Streamed,
    make_reference,
)
from smc_platform_controller.stability_topics import STABILITY_SPECS, StabilityInput
from smc_ros import wire
from smc_ros.controller_node import WATCHDOG_PERIOD, SlidingModeControllerNode, bools, floats
from smc_ros.markers import marker
from smc_ros.qos import COMMAND_PUB, RELIABLE
from smc_ros.run import destroyed_on_failure, run_node
from smc_ros.topics import stamp_seconds

AXES = ("x", "y", "theta")
OUTPUTS = ("v", "omega")

NODE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("law", "smc", "control law variant", choices=tuple(LAWS)),
    ParamSpec("stamped", False, "publish geometry_msgs/TwistStamped instead of Twist",
              read_only=True),
    ParamSpec("frame_id", "base_link", "frame_id of TwistStamped commands"),
    ParamSpec("initial_error", [0.0, 0.0, 0.0], "the reference starts at the robot's first "
              "pose offset by this Kanayama error (xe [m], ye [m], the [rad])",
              lo=-100.0, hi=100.0, length=3),
)

#: ``reference.*``: the trajectory until a streamed reference arrives (a change restarts it
#: from the current pose).
REFERENCE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("type", "hold", "trajectory until a streamed reference arrives: "
              "hold (stand still at the first pose seen), circle, line or figure_eight",
              choices=tuple(REFERENCES)),
    ParamSpec("v_r", 1.0, "reference speed v_r of circle/line [m/s]",
              lo=-10.0, hi=10.0),
    ParamSpec("omega_r", 1.0, "reference turn rate omega_r of the circle [rad/s]",
              lo=-10.0, hi=10.0),
    ParamSpec("a", 2.0, "figure-eight half-width a [m]", lo=1e-3, hi=1e3),
    ParamSpec("w", 0.5, "figure-eight angular rate w [rad/s]", lo=1e-3, hi=10.0),
)

#: Every parameter of the node but the common ones: its own, ``reference.*``, ``limits.*``,
#: each law's.
PARAM_GROUPS: tuple[ParamGroup, ...] = (
    ParamGroup("", NODE_SPECS), ParamGroup("reference", REFERENCE_SPECS), LIMITS,
    ParamGroup("stability", STABILITY_SPECS), *(cls.group() for cls in LAWS.values()))

QUATERNION_TOLERANCE = 1e-3


class PlatformControllerNode(SlidingModeControllerNode):
    """Thin ROS wrapper around a :class:`PlatformLaw`."""

    @destroyed_on_failure
    def __init__(self, **kwargs: Any):
        super().__init__("platform_controller", **kwargs)
        self.law: PlatformLaw | None = None
        self.reference: PlatformReference | None = None
        self._streamed: Streamed | None = None
        self.stability: StabilityInput | None = None
        self.bind_parameters(PARAM_GROUPS)
        if self.params.stability.enabled:
            self.stability = StabilityInput(self, self.params.stability,
                                            self.params.time_source == "stamp",
                                            lambda: self.step_clock.last or 0.0)
        self._stamped = bool(self.params.stamped)
        self.cmd_pub = self.create_output_publisher(TwistStamped if self._stamped else Twist,
                                                    "/cmd_vel", COMMAND_PUB)
        self.subscribe_state(Odometry, "/odom", wire.decode_odometry, self._on_odom)
        self.create_subscription(PlatformReferenceMsg, "~/reference", self._on_reference,
                                 RELIABLE)
        self.get_logger().info(
            f"platform_controller: law {self.params.law}, reference "
            f"{self.params.reference.type}, {'TwistStamped' if self._stamped else 'Twist'}")

    # -- parameters -----------------------------------------------------------------------------
    def validate_parameters(self, v: NodeValues, previous: NodeValues | None
                            ) -> PlatformLaw:
        """The law the values ask for (not installed)."""
        return make_law(v.law, v.limits, params=v.group(v.law))

    def install_parameters(self, v: NodeValues, previous: NodeValues | None,
                           law: PlatformLaw) -> None:
        """The new law takes over at the next odometry, continuing the old one's state; a
        changed reference restarts from the current pose."""
        if previous is not None and (v.reference != previous.reference
                                     or v.initial_error != previous.initial_error):
            self.step_clock.restart()   # the new reference starts from the current pose
            self.reference = None
        if self.law is not None:
            law.continue_from(self.law)
        self.law = law
        self._reference_values = (v.reference, v.initial_error)
        if self.stability is not None:
            self.stability.values = v.stability

    def on_time_reset(self) -> None:
        self.reference = None
        self._streamed = None
        self.law.reset()
        if self.stability is not None:
            self.stability.reset()

    # -- inputs ---------------------------------------------------------------------------------
    def _parse(self, msg: wire.OdometryView) -> tuple[float, float, float] | str:
        (x, y, _), (ox, oy, oz, ow) = msg.position, msg.orientation
        isfinite = math.isfinite
        if not (isfinite(x) and isfinite(y) and isfinite(ox) and isfinite(oy) and isfinite(oz)
                and isfinite(ow)):
            return f"Odometry pose has non-finite values {(x, y, ox, oy, oz, ow)}"
        norm = math.sqrt(ox * ox + oy * oy + oz * oz + ow * ow)
        if norm < 1e-6:
            return "Odometry orientation is a zero quaternion"
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            self.get_logger().warning(f"Odometry quaternion not normalized (|q| = {norm:.6f}): "
                                      "normalized", throttle_duration_sec=1.0)
        return x, y, yaw_from_quaternion(ox, oy, oz, ow)

    def _make_reference(self, x: float, y: float, th: float) -> PlatformReference:
        r, initial_error = self._reference_values
        x0, y0, th0 = reference_from_error(x, y, th, *initial_error)
        return make_reference(r.type, float(x0), float(y0), float(th0), v_r=r.v_r,
                              omega_r=r.omega_r, a=r.a, w=r.w)

    def _on_odom(self, msg: wire.OdometryView) -> None:
        try:
            parsed = self._parse(msg)
            if isinstance(parsed, str):
                self.reject_input(parsed, msg.header)
                return
            x, y, th = parsed
            t, dt = self.accept_input(msg.header)
            if self.reference is None:
                self.reference = self._make_reference(x, y, th)
            if self._streamed is not None:
                x_r, y_r, th_r, v_r, w_r, v_r_dot = self._streamed.sample(self.step_clock.last)
            else:
                x_r, y_r, th_r, v_r, w_r, v_r_dot = self.reference.sample(t)
            xe, ye, the = kanayama_error(x_r, y_r, th_r, x, y, th)
            out = self.law.compute(xe, ye, the, v_r, w_r, v_r_dot, dt)
            v, w, kept = float(out.v), float(out.omega), False
            if self.stability is not None:
                v, w, kept = self.stability.limit(self.step_clock.last, v, w,
                                                  (msg.linear[0], msg.angular[2]),
                                                  self.watchdog.timeout)
                self.law.sent(v, w)
            self.answer(self._command(v, w, msg.header))
            singular = bool(out.singular)
            status = SlidingModeState.STATUS_SINGULAR if singular else SlidingModeState.STATUS_OK
            self.publish_state(msg.header, lambda: dict(
                law=self.law.name, axis_names=AXES, reference=floats((x_r, y_r, th_r)),
                feedback=[x, y, th], error=floats((xe, ye, the)),
                error_dot=floats(error_rate(xe, ye, the, v, w, v_r, w_r)),
                sliding_names=self.law.SLIDING_NAMES, sliding_variable=floats(out.s),
                output_names=OUTPUTS, output=[v, w],
                output_raw=floats((out.v_raw, out.omega_raw)),
                saturated=bools((out.sat_v or kept, out.sat_omega or kept)), status=status,
                message="xe = 0: law (12) undefined, ye/xe term left out" if singular else ""))
            if self._streamed is None and self.markers.due(t):
                self.markers.publish(reference_markers(self.reference, t, msg.header,
                                                       (x_r, y_r, th_r)))
        except Exception as exc:
            self.reject_input(f"internal error: {exc!r}", msg.header)

    def _on_reference(self, msg: PlatformReferenceMsg) -> None:
        values = (msg.x, msg.y, msg.theta, msg.v, msg.omega, msg.v_dot)
        if not all(math.isfinite(x) for x in values):
            self.get_logger().error(f"PlatformReference rejected: non-finite values {values}",
                                    throttle_duration_sec=1.0)
            return
        # An unstamped sample is valid from the latest state's time (the input time base).
        stamp = stamp_seconds(msg.header.stamp) or (self.step_clock.last or 0.0)
        if self._streamed is None:
            self.get_logger().info("following the streamed reference on ~/reference")
        self._streamed = Streamed(*values, t_sample=stamp)

    # -- outputs --------------------------------------------------------------------------------
    def _command(self, v: float, w: float, header: wire.Header) -> bytes:
        if self._stamped:
            return wire.encode_twist_stamped(header.stamp.sec, header.stamp.nanosec,
                                             self.params.frame_id, v, w)
        return wire.encode_twist(v, w)

    def _send(self, v: float, w: float, header: wire.Header) -> None:
        self.publish(self.cmd_pub, self._command(v, w, header))

    def send_safe(self, reason: str, status: int, header) -> None:
        """Zero velocity (the base brakes); with ``stability.enabled`` one step of a ramp
        to rest from the last command, within the margins (S7)."""
        v = w = 0.0
        if self.stability is not None:
            v, w = self.stability.brake(self.step_clock.last or 0.0, WATCHDOG_PERIOD)
        self._send(v, w, header)
        nan = [math.nan] * 3
        self.publish_state(header, lambda: dict(
            law=self.params.law, axis_names=AXES, reference=nan, feedback=nan, error=nan,
            error_dot=nan, sliding_names=self.law.SLIDING_NAMES,
            sliding_variable=[math.nan] * len(self.law.SLIDING_NAMES), output_names=OUTPUTS,
            output=[v, w], output_raw=[0.0, 0.0], saturated=[False, False],
            status=status, message=reason))

    def on_shutdown(self) -> None:
        """A zero on the way out; with ``stability.enabled`` none: the robot's driver holds
        the last command for its timeout and brakes at ``driver_brake`` (safe, S6), where a
        zero would be braked at the driver's full acceleration."""
        if self.watchdog.last_arrival is not None and self.stability is None:
            self._send(0.0, 0.0, self.unanswered_header())


#: The reference path drawn from this long before the current time to this long after [s].
PATH_BEHIND, PATH_AHEAD, PATH_STEP = 2.0, 4.0, 0.05


def reference_markers(reference: PlatformReference, t: float, header: wire.Header,
                      pose: tuple[float, float, float]) -> list:
    """``~/markers``: the reference path around ``t`` (a line) and the reference pose now (an
    arrow), in the odometry's frame."""
    from visualization_msgs.msg import Marker

    times = [max(0.0, t - PATH_BEHIND) + k * PATH_STEP
             for k in range(int((PATH_BEHIND + PATH_AHEAD) / PATH_STEP) + 1)]
    path = [(*reference.sample(s)[:2], 0.0) for s in times]
    x_r, y_r, th_r = pose
    heading = quaternion_from_yaw(th_r)
    return [marker(Marker.LINE_STRIP, "reference_path", header, path, (0.1, 0.6, 1.0, 0.8),
                   0.02),
            marker(Marker.ARROW, "reference_pose", header, [(x_r, y_r, 0.0)],
                   (0.1, 0.6, 1.0, 1.0), 0.4, heading)]


def main(argv: list[str] | None = None) -> int:
    return run_node(PlatformControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
