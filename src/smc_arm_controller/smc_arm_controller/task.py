"""The tool in the world: a target for the arm's tool in the odom frame, turned into the joint
reference ``(q_d, q_d', q_d'')`` the sliding-mode laws track, on a base that moves (no rclpy).

Eqs. T1-T6 (docs/laws.md, "The tool in the world"). The base's pose in odom is
``(x_b, y_b, z_b, psi)`` with ``E = Rz(psi)``, its body twist ``(vx, vy, omega)``:

    p* = E^T (p_t - p_b),  R* = E^T R_t                     the target in base_link     (T1)
    v* = E^T v_t - (vx, vy, 0) - omega z x p*,
    w* = E^T w_t - omega z                                   its motion on the base      (T2)
    x' = [v* + cap(K e_p, u_max);  w* + cap(K e_o, r_max)],  e_p = p* - p(q_d),
         e_o = log(R* R(q_d)^T), cap(u, m) = u min(1, m/|u|)  the task velocity asked (T3)
    q_d' = J^T (J J^T + lambda^2 I)^-1 x'
           + (I - J^T (J J^T + lambda^2 I)^-1 J) k_r (q_rest - q_d)   damped least sq.  (T4)
    |q_d'_i| <= v_max,i (one scale for all joints: the direction kept),
    q_d' within the braking speed sqrt(2 a_max (q_max - q_d)) of each position limit,
    |q_d''_i| <= a_max,i                                     the joints' limits          (T5)
    q_d <- q_d + q_d' dt,  q_d'' = (q_d' - q_d'_before) / dt                            (T6)

(T2) is where the base's velocity is fed forward: the arm moves against the base's motion
in the same step, so the tool does not lag the base by ``v dt``. The reference's own pose
(``p(q_d)``, not the measured one) closes the loop of (T3): the joint reference is a
consistent trajectory the laws track, and the arm's tracking error never feeds back into it.
The cap of (T3) bounds how fast the reference closes a large error (a target out of reach,
far away at the start): the arm approaches it gently instead of whipping its base; the
target's own motion is fed forward in full. Orientation rows are used for arms of six joints
or more; fewer track the position only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.kinematics import ArmKinematics

# Task status, as mm_interfaces/SlidingModeState's TASK_* constants.
TASK_NONE = 0           # the reference is in joint space
TASK_TRACKING = 1       # the reference's tool is on the target (within tolerance)
TASK_APPROACHING = 2    # moving toward the target, within the joints' limits
TASK_OUT_OF_REACH = 3   # beyond reach or a joint limit: at / moving to the nearest point
TASK_SINGULAR = 4       # on the target near a singular configuration (damped)
TASK_NO_BASE_POSE = 5   # no usable base pose: the arm holds (decelerating)
TASK_NO_TARGET = 6      # no target (yet): the arm holds
TASK_NO_MODEL = 7       # no kinematics (no URDF, an unknown tool frame): the arm holds

TASK_STATUS_NAMES = {TASK_NONE: "none", TASK_TRACKING: "tracking",
                     TASK_APPROACHING: "approaching", TASK_OUT_OF_REACH: "out of reach",
                     TASK_SINGULAR: "singular", TASK_NO_BASE_POSE: "no base pose",
                     TASK_NO_TARGET: "no target", TASK_NO_MODEL: "no model"}

POSITION_AXES = ("x", "y", "z")
ORIENTATION_AXES = ("rx", "ry", "rz")


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's convention: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    import pinocchio as pin

    return pin.rpy.rpyToMatrix(roll, pitch, yaw)


def log_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation vector of ``R`` (axis times angle, the angle in [0, pi])."""
    import pinocchio as pin

    return pin.log3(R)


def rotation_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The rotation of a quaternion (normalised first)."""
    import pinocchio as pin

    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


@dataclass(frozen=True)
class BasePose:
    """``base_link``'s pose in the odom frame (planar: position and yaw)."""

    x: float
    y: float
    z: float
    yaw: float

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @cached_property
    def rotation(self) -> np.ndarray:
        """``E = Rz(yaw)``."""
        return rot_z(self.yaw)

    def advanced(self, motion: BaseMotion, dt: float) -> BasePose:
        """The pose ``dt`` later with the body twist of ``motion`` held (an exact arc to
        second order: the displacement taken at the mid-interval heading)."""
        mid = self.yaw + 0.5 * motion.omega * dt
        c, s = math.cos(mid), math.sin(mid)
        return BasePose(self.x + (c * motion.vx - s * motion.vy) * dt,
                        self.y + (s * motion.vx + c * motion.vy) * dt, self.z,
                        self.yaw + motion.omega * dt)


@dataclass(frozen=True)
class TargetSample:
    """The tool's target in the odom frame: position and velocity; orientation and angular
    velocity (world axes) where tracked, else None."""

    p: np.ndarray
    v: np.ndarray
    R: np.ndarray | None = None
    w: np.ndarray | None = None


class Target:
    name = ""

    def sample(self, t: float) -> TargetSample:
        raise NotImplementedError


class FixedTarget(Target):
    """A pose held still in the world (``reference.type ee_hold``, a streamed set-point)."""

    name = "fixed"

    def __init__(self, p: np.ndarray, R: np.ndarray | None = None) -> None:
        self._s = TargetSample(np.asarray(p, dtype=float), np.zeros(3), R,
                               None if R is None else np.zeros(3))

    def sample(self, t: float) -> TargetSample:
        return self._s


class CircleTarget(Target):
    """``p = c + rho (cos phi, sin phi, 0) + (0, 0, A sin(2 pi f t))``, ``phi = phase +
    rate t``; the orientation ``Rz(rate t) R0`` turns with it (``reference.type
    ee_circle``)."""

    name = "circle"

    def __init__(self, center, radius: float, rate: float, phase: float = 0.0,
                 z_amplitude: float = 0.0, z_frequency: float = 0.0,
                 R0: np.ndarray | None = None) -> None:
        self.c = np.asarray(center, dtype=float)
        self.rho, self.rate, self.phase = radius, rate, phase
        self.az, self.wz = z_amplitude, 2.0 * math.pi * z_frequency
        self.R0 = R0

    def sample(self, t: float) -> TargetSample:
        phi = self.phase + self.rate * t
        c, s = math.cos(phi), math.sin(phi)
        r, k = self.rho, self.rate
        p = self.c + np.array([r * c, r * s, self.az * math.sin(self.wz * t)])
        v = np.array([-r * k * s, r * k * c, self.az * self.wz * math.cos(self.wz * t)])
        if self.R0 is None:
            return TargetSample(p, v)
        return TargetSample(p, v, rot_z(self.rate * t) @ self.R0, np.array([0.0, 0.0, k]))


class StreamedTarget(Target):
    """The latest streamed pose (``~/ee_reference``) with the velocity of the difference to
    the one before (when it came at most ``timeout`` earlier), extrapolated for at most
    ``timeout`` after it, then held still."""

    name = "streamed"

    def __init__(self, t: float, p, R: np.ndarray | None, timeout: float,
                 before: StreamedTarget | None = None) -> None:
        self.t, self.p, self.R, self.timeout = t, np.asarray(p, dtype=float), R, timeout
        self.v, self.w = np.zeros(3), None if R is None else np.zeros(3)
        if before is not None and 0.0 < t - before.t <= timeout:
            dt = t - before.t
            self.v = (self.p - before.p) / dt
            if R is not None and before.R is not None:
                self.w = log_rotation(R @ before.R.T) / dt

    def sample(self, t: float) -> TargetSample:
        tau = t - self.t
        if tau <= 0.0 or tau > self.timeout:
            return TargetSample(self.p, np.zeros(3), self.R,
                                None if self.R is None else np.zeros(3))
        R = self.R
        if R is not None and self.w is not None and self.w.any():
            import pinocchio as pin

            R = pin.exp3(self.w * tau) @ R
        return TargetSample(self.p + self.v * tau, self.v, R, self.w)


def tool_in_world(kin: ArmKinematics, q: np.ndarray, base: BasePose
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The tool's position and orientation in odom (K1 moved by the base's pose)."""
    p, R = kin.pose(q)
    E = base.rotation
    return base.position + E @ p, E @ R


def task_error(target: TargetSample, p: np.ndarray, R: np.ndarray | None) -> np.ndarray:
    """The tool's error in odom: position less target; with orientation the rotation vector
    of ``R R_t^T`` (world axes) after it."""
    e = p - target.p
    if target.R is None or R is None:
        return e
    return np.concatenate((e, log_rotation(R @ target.R.T)))
