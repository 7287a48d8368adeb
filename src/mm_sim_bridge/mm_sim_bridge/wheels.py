"""The driven wheels of a differential-drive or skid-steer base: velocity motors with a
torque limit, driven from a body velocity ``(v, omega)`` through the base's own geometry (read
from its URDF): every wheel of a side gets that side's speed. The set-points are rate-limited."""

from __future__ import annotations

from mm_sim_bridge.body import Body
from mm_sim_bridge.quiet import quiet_stderr
from smc_core.functions import PlatformGeometry, clamp, rate_limit, wheel_speeds

with quiet_stderr():
    import pybullet as pb


class WheelMotors:
    def __init__(self, body: Body, dt: float, torque_limit: float, accel_limit: float,
                 brake_accel_limit: float, max_speed: float) -> None:
        self.body, self.dt = body, dt
        self.torque_limit, self.accel_limit = torque_limit, accel_limit
        self.brake_accel_limit, self.max_speed = brake_accel_limit, max_speed
        self.targets = [0.0, 0.0]     # commanded wheel speeds, left and right side [rad/s]
        self.speeds = [0.0, 0.0]      # the sides' set-points after the acceleration limit
        self._limit = accel_limit
        self._geometry = PlatformGeometry(body.wheel_radius, body.wheel_separation)

    def set_velocity(self, v: float, omega: float) -> None:
        """Targets ``(v -+ omega d/2) / r`` (left, right), clamped to ``max_speed``; the
        motors reach them within ``accel_limit``."""
        self._limit = self.accel_limit
        self.targets = [clamp(w, self.max_speed)[0]   # (eq. 7 at the URDF's wheels)
                        for w in wheel_speeds(float(v), float(omega), self._geometry)]

    def brake(self) -> None:
        """To rest within ``brake_accel_limit`` (no command, a fault): gentler than a
        commanded stop, as an emergency stop with the arm's high centre of mass must not pitch
        the robot over its driven wheels."""
        self.set_velocity(0.0, 0.0)
        self._limit = min(self.brake_accel_limit, self.accel_limit)

    def apply(self) -> None:
        """One physics step of the set-points towards the targets."""
        step = self._limit * self.dt
        self.speeds = [rate_limit(float(x), float(p), step)[0]
                       for x, p in zip(self.targets, self.speeds, strict=True)]
        b = self.body
        left, right = self.speeds
        targets = [s * (left if i < b.n_left else right) for i, s in enumerate(b.wheel_signs)]
        pb.setJointMotorControlArray(
            b.robot, b.wheel_ids, pb.VELOCITY_CONTROL, targetVelocities=targets,
            forces=[self.torque_limit] * len(targets), physicsClientId=b.client)
