"""The PyBullet world of the mobile manipulator (no rclpy).

Arm joints run in pure torque mode (default motors disabled, the torque re-applied every
physics step); wheel joints are velocity motors with a torque limit driven from ``(v, omega)``
through the inverse kinematics of eq. (7); the casters are frictionless spheres.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mm_sim_bridge.quiet import quiet_stderr

with quiet_stderr():   # pybullet prints its build time on import: noise before every message
    import pybullet as pb

from mm_sim_bridge.urdf import ARM_JOINTS, WHEEL_JOINTS, robot_urdf
from smc_arm_controller.model import TABLE1, ArmModel
from smc_core.functions import clamp, rate_limit
from smc_platform_controller.kinematics import GEOMETRY, wheel_speeds

#: Velocity over which the arm joints' Coulomb friction is smoothed (tanh) [rad/s].
COULOMB_VELOCITY = 0.05


@dataclass
class WorldConfig:
    dt: float = 1e-3
    gui: bool = False
    fixed_base: bool = False
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_arm: tuple[float, float, float] = (1.0, 0.9, 0.4)
    payload: float = 0.0
    wheel_friction: float = 1.5
    joint_viscous: float = 0.0            # arm joint viscous friction [N m s/rad]
    joint_coulomb: float = 0.0            # arm joint Coulomb friction [N m]
    wheel_torque_limit: float = 50.0      # [N m]
    wheel_accel_limit: float = 20.0       # wheel motor acceleration limit [rad/s^2]
    brake_accel_limit: float = 10.0       # ... while braking without a command [rad/s^2]
    max_wheel_speed: float = 100.0        # [rad/s]
    hold_gains: tuple[float, float] = (400.0, 40.0)   # PD of the arm's "hold" idle mode
    arm_hold_force: float = 500.0


@dataclass
class RobotState:
    t: float
    pose: tuple[float, float, float]              # base_link x, y, yaw in odom
    position: tuple[float, float, float]          # base_link x, y, z
    orientation: tuple[float, float, float, float]
    twist_body: tuple[float, float, float, float, float, float]  # vx vy vz wx wy wz in base_link
    joint_names: tuple[str, ...]
    q: np.ndarray
    dq: np.ndarray
    effort: np.ndarray


@dataclass
class World:
    config: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self) -> None:
        c = self.config
        self.client = pb.connect(pb.GUI if c.gui else pb.DIRECT)
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="mm_smc_urdf_")
        self.urdf_path = Path(self._urdf_dir.name) / "mm_smc_robot.urdf"
        self.urdf_path.write_text(robot_urdf(payload=c.payload))
        self._build()

    # -- construction ---------------------------------------------------------------------------
    def _build(self) -> None:
        c, cid = self.config, self.client
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0, 0, -9.8, physicsClientId=cid)
        pb.setTimeStep(c.dt, physicsClientId=cid)
        pb.setPhysicsEngineParameter(numSolverIterations=50, physicsClientId=cid)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        self.ground = pb.createMultiBody(0, plane, physicsClientId=cid)
        pb.changeDynamics(self.ground, -1, lateralFriction=1.0, physicsClientId=cid)
        x, y, yaw = c.initial_pose
        self.robot = pb.loadURDF(
            str(self.urdf_path), [x, y, GEOMETRY.rw], pb.getQuaternionFromEuler([0, 0, yaw]),
            useFixedBase=c.fixed_base, flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        for j in range(pb.getNumJoints(self.robot, physicsClientId=cid)):
            info = pb.getJointInfo(self.robot, j, physicsClientId=cid)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.arm_ids = [self.joint_index[n] for n in ARM_JOINTS]
        self.wheel_ids = [self.joint_index[n] for n in WHEEL_JOINTS]
        self.joint_names = WHEEL_JOINTS + ARM_JOINTS
        for link in [-1, *range(pb.getNumJoints(self.robot, physicsClientId=cid))]:
            pb.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, physicsClientId=cid)
        for w in self.wheel_ids:
            pb.changeDynamics(self.robot, w, lateralFriction=c.wheel_friction,
                              rollingFriction=0.0, spinningFriction=0.0, physicsClientId=cid)
        for name in ("left_caster", "right_caster"):
            pb.changeDynamics(self.robot, self.link_index[name], lateralFriction=0.0,
                              rollingFriction=0.0, spinningFriction=0.0, physicsClientId=cid)
        # Pure torque mode on the arm: disable the default velocity motors.
        pb.setJointMotorControlArray(self.robot, self.arm_ids, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * 3, physicsClientId=cid)
        for jid, q in zip(self.arm_ids, c.initial_arm, strict=True):
            pb.resetJointState(self.robot, jid, q, 0.0, physicsClientId=cid)
        # The analytic model of the simulated arm (payload included), for the hold torque.
        self._arm_model = ArmModel(TABLE1.with_payload(c.payload))
        dyn = pb.getDynamicsInfo(self.robot, -1, physicsClientId=cid)
        # base_link in the base's inertial (centre of mass) frame: the inverse of that frame
        # in base_link, computed once.
        self._link_in_com = pb.invertTransform(dyn[3], dyn[4])
        self.t = 0.0
        self._state: RobotState | None = None
        self.tau = np.zeros(3)
        self.wheel_targets = [0.0, 0.0]     # commanded wheel speeds
        self.wheel_speeds = [0.0, 0.0]      # motor set-points after the acceleration limit
        self._accel_limit = c.wheel_accel_limit
        self._apply_wheels()

    def reset(self) -> None:
        """Back to the initial state (time 0)."""
        self._build()

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)
        self._urdf_dir.cleanup()

    # -- commands -------------------------------------------------------------------------------
    def set_wheels(self, v: float, omega: float) -> None:
        """Wheel speed targets from ``(v, omega)`` by the inverse of eq. (7); the motors reach
        them within ``wheel_accel_limit``."""
        self._accel_limit = self.config.wheel_accel_limit
        w1, w2 = wheel_speeds(float(v), float(omega))
        limit = self.config.max_wheel_speed
        self.wheel_targets = [clamp(float(w1), limit)[0], clamp(float(w2), limit)[0]]

    def brake(self) -> None:
        """Wheels to rest within ``brake_accel_limit`` (no command, a fault): gentler than a
        commanded stop, as an emergency stop with the arm's high centre of mass must not pitch
        the robot over its driven wheels."""
        self.set_wheels(0.0, 0.0)
        self._accel_limit = min(self.config.brake_accel_limit, self.config.wheel_accel_limit)

    def _apply_wheels(self) -> None:
        step = self._accel_limit * self.config.dt
        self.wheel_speeds = [rate_limit(float(x), float(p), step)[0]
                             for x, p in zip(self.wheel_targets, self.wheel_speeds, strict=True)]
        pb.setJointMotorControlArray(
            self.robot, self.wheel_ids, pb.VELOCITY_CONTROL,
            targetVelocities=self.wheel_speeds,
            forces=[self.config.wheel_torque_limit] * 2, physicsClientId=self.client)

    def arm_positions(self) -> np.ndarray:
        return self._arm_state()[1]

    def hold_torque(self, q_hold: np.ndarray) -> np.ndarray:
        """A stiff PD torque holding the arm at ``q_hold`` (the "hold" idle mode)."""
        _, q, dq = self._arm_state()
        kp, kd = self.config.hold_gains
        tau = kp * (q_hold - q) - kd * dq
        limit = self.config.arm_hold_force
        return np.clip(tau, -limit, limit) + self.gravity_torque(q)

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        return self._arm_model.g(q)

    def step(self, tau: np.ndarray, substeps: int = 1) -> None:
        """Advance ``substeps`` physics steps with the arm torque ``tau`` (re-applied every
        step) and the current wheel targets."""
        self.tau = np.asarray(tau, dtype=float)
        for _ in range(substeps):
            applied = self.tau
            c = self.config
            if c.joint_viscous > 0.0 or c.joint_coulomb > 0.0:
                _, _, dq = self._arm_state()
                applied = (applied - c.joint_viscous * dq
                           - c.joint_coulomb * np.tanh(dq / COULOMB_VELOCITY))
            pb.setJointMotorControlArray(self.robot, self.arm_ids, pb.TORQUE_CONTROL,
                                         forces=applied.tolist(), physicsClientId=self.client)
            self._apply_wheels()
            pb.stepSimulation(physicsClientId=self.client)
            self.t += self.config.dt
        self._state = None

    # -- state ----------------------------------------------------------------------------------
    def _arm_state(self):
        states = pb.getJointStates(self.robot, self.arm_ids, physicsClientId=self.client)
        return states, np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def state(self) -> RobotState:
        """The robot's state now (computed once per physics step, then cached)."""
        if self._state is not None and self._state.t == self.t:
            return self._state
        self._state = self._read_state()
        return self._state

    def _read_state(self) -> RobotState:
        # Plain floats (no numpy) for the per-step part: this runs at every control step.
        cid = self.client
        com_pos, com_orn = pb.getBasePositionAndOrientation(self.robot, physicsClientId=cid)
        pos, orn = pb.multiplyTransforms(com_pos, com_orn, *self._link_in_com)
        lin, ang = pb.getBaseVelocity(self.robot, physicsClientId=cid)
        # Velocity of the base_link origin: v_com + omega x (p_link - p_com).
        rx, ry, rz = pos[0] - com_pos[0], pos[1] - com_pos[1], pos[2] - com_pos[2]
        vx = lin[0] + ang[1] * rz - ang[2] * ry
        vy = lin[1] + ang[2] * rx - ang[0] * rz
        vz = lin[2] + ang[0] * ry - ang[1] * rx
        r = pb.getMatrixFromQuaternion(orn)   # row-major R (body -> world): body = R^T world
        twist = (r[0] * vx + r[3] * vy + r[6] * vz, r[1] * vx + r[4] * vy + r[7] * vz,
                 r[2] * vx + r[5] * vy + r[8] * vz,
                 r[0] * ang[0] + r[3] * ang[1] + r[6] * ang[2],
                 r[1] * ang[0] + r[4] * ang[1] + r[7] * ang[2],
                 r[2] * ang[0] + r[5] * ang[1] + r[8] * ang[2])
        yaw = pb.getEulerFromQuaternion(orn)[2]
        js = pb.getJointStates(self.robot, self.wheel_ids + self.arm_ids, physicsClientId=cid)
        return RobotState(t=self.t, pose=(pos[0], pos[1], yaw), position=tuple(pos),
                          orientation=tuple(orn), twist_body=twist,
                          joint_names=self.joint_names, q=np.array([s[0] for s in js]),
                          dq=np.array([s[1] for s in js]),
                          effort=np.array([js[0][3], js[1][3], *self.tau.tolist()]))

    def tilt(self) -> float:
        """The base's tilt from upright [rad]: the angle between its z axis and the
        vertical (roll and pitch together)."""
        r = pb.getMatrixFromQuaternion(self.state().orientation)
        return math.acos(max(-1.0, min(1.0, r[8])))

    def is_finite(self) -> bool:
        """False when the physics state is non-finite or exploding: a velocity or an arm angle
        above 1e3 (PyBullet caps joint speeds at 100 rad/s, so a blown-up arm shows as a joint
        spinning on without bound). The wheel angles and the base position are only checked
        for finiteness: they grow without bound on a long drive."""
        s = self.state()
        q = s.q.tolist()
        n_wheels = len(self.wheel_ids)
        return (all(map(math.isfinite, (*s.position, *s.orientation, *q[:n_wheels])))
                and all(-1e3 < v < 1e3 for v in (*s.twist_body, *q[n_wheels:],
                                                 *s.dq.tolist())))   # False for nan too

    # -- analysis (tests) -----------------------------------------------------------------------
    def arm_mass_matrix(self, q_arm: np.ndarray) -> np.ndarray:
        """PyBullet's joint-space inertia of the arm joints (fixed base, wheels at 0)."""
        full = [0.0, 0.0, *map(float, q_arm)]
        order = self._movable_order()
        qs = [full[order.index(j)] for j in order]
        M = np.array(pb.calculateMassMatrix(self.robot, qs, physicsClientId=self.client))
        idx = [order.index(j) for j in self.arm_ids]
        return M[np.ix_(idx, idx)]

    def arm_gravity(self, q_arm: np.ndarray) -> np.ndarray:
        """PyBullet's inverse dynamics at rest: the torques that hold the arm (= g(q))."""
        order = self._movable_order()
        pos = {self.wheel_ids[0]: 0.0, self.wheel_ids[1]: 0.0,
               **dict(zip(self.arm_ids, map(float, q_arm), strict=True))}
        qs = [pos[j] for j in order]
        zeros = [0.0] * len(order)
        tau = pb.calculateInverseDynamics(self.robot, qs, zeros, zeros,
                                          physicsClientId=self.client)
        return np.array([tau[order.index(j)] for j in self.arm_ids])

    def _movable_order(self) -> list[int]:
        return [j for j in range(pb.getNumJoints(self.robot, physicsClientId=self.client))
                if pb.getJointInfo(self.robot, j, physicsClientId=self.client)[2]
                != pb.JOINT_FIXED]
