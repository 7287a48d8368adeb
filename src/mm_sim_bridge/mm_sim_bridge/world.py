"""The PyBullet world of the mobile manipulator (no rclpy): a robot built from its URDF
(:mod:`mm_sim_bridge.body`), its wheel motors (:mod:`mm_sim_bridge.wheels`) and its state
(:mod:`mm_sim_bridge.state`).

Arm joints run in pure torque mode (default motors disabled, the torque re-applied every
physics step, joint damping and Coulomb friction added here); wheel joints are velocity
motors; caster links are frictionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from mm_description.robots import PAPER_ROBOT, RobotSpec, urdf_path
from mm_sim_bridge.body import Body, load
from mm_sim_bridge.fitting import (
    Prepared,
    StableGains,
    fit_supports,
    held_positions,
    hold_joints,
    prepare,
    stable_gains,
)
from mm_sim_bridge.quiet import quiet_stderr
from mm_sim_bridge.sim_params import SIM_SPECS
from mm_sim_bridge.state import RobotState, StateReader
from mm_sim_bridge.wheels import WheelMotors
from smc_core.friction import joint_friction

with quiet_stderr():
    import pybullet as pb


_DEFAULT = {s.name: s.default for s in SIM_SPECS}


def _spec(name: str) -> Any:
    """A field whose default is the sim parameter's (one definition: :data:`SIM_SPECS`)."""
    value = _DEFAULT[name]
    if isinstance(value, list):
        return field(default_factory=lambda: tuple(value))
    return field(default=value)


@dataclass
class WorldConfig:
    """The world's settings: the ``sim`` parameters of the same names, plus the robot."""

    dt: float = _spec("dt")
    gravity: float = _spec("gravity")
    gui: bool = _spec("gui")
    fixed_base: bool = _spec("fixed_base")
    initial_pose: tuple[float, ...] = _spec("initial_pose")
    initial_arm: tuple[float, ...] = _spec("initial_arm")   # empty: the URDF's zero pose
    payload: float = _spec("payload")
    wheel_friction: float = _spec("wheel_friction")
    joint_damping: float = _spec("joint_damping")
    joint_coulomb: float = _spec("joint_coulomb")
    wheel_torque_limit: float = _spec("wheel_torque_limit")
    wheel_accel_limit: float = _spec("wheel_accel_limit")
    brake_accel_limit: float = _spec("brake_accel_limit")
    max_wheel_speed: float = _spec("max_wheel_speed")
    #: The joints held still (neither wheels nor arm) and their positions; the rest at the
    #: URDF's zero clamped to its limits.
    initial_positions: dict[str, float] = field(default_factory=dict)
    robot: RobotSpec = PAPER_ROBOT
    urdf: str = ""                                     # empty: the robot's installed file
    urdf_dir: str = ""                 # the URDF file's directory: its relative mesh paths
    hold_gains: tuple[float, float] = (400.0, 40.0)    # PD of the arm's "hold" idle mode
    arm_hold_force: float = 500.0

    @classmethod
    def from_params(cls, values: dict[str, Any], **extra: Any) -> WorldConfig:
        """From the ``sim`` node's parameter values (those with a field of the same name)."""
        names = {f.name for f in fields(cls)}
        picked = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()
                  if k in names}
        return cls(**{**picked, **extra})


class World:
    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config or WorldConfig()
        c = self.config
        #: The URDF as given (published on /robot_description: the controllers' model).
        self.urdf = c.urdf or urdf_path(c.robot).read_text()
        #: The URDF as loaded (:func:`mm_sim_bridge.fitting.prepare`): meshes by absolute
        #: path, wheels on cylinders, mesh supports on spheres, massless links explicit,
        #: the payload added; the contacts and the rest configuration.
        self.prepared: Prepared = prepare(self.urdf, c)
        self.loaded_urdf = self.prepared.loaded_urdf
        self.missing_meshes, self.wheel_lines = (self.prepared.missing_meshes,
                                                 self.prepared.wheel_lines)
        self.contacts, self.rest = self.prepared.contacts, self.prepared.rest
        #: The largest tilt of the base [rad] (roll and pitch together) and its time, since
        #: start (a reset on divergence keeps it).
        self.max_tilt = (0.0, 0.0)
        self.client = pb.connect(pb.GUI if c.gui else pb.DIRECT)
        try:
            self._build()
        except BaseException:   # a robot that does not build: no physics server left behind
            self.close()
            raise

    @property
    def warnings(self) -> list[str]:
        """What the node logs as warnings once the world is built."""
        if not self.missing_meshes:
            return []
        return ["meshes not found, left out (those links simulate from their <inertial>): "
                + ", ".join(self.missing_meshes)]

    @property
    def notes(self) -> list[tuple[str, str]]:
        """Everything the node logs once the world is built, ``(level, text)``: the warnings,
        a line per wheel that rolls on a cylinder of its size, the wheels' geometry and the
        ground contacts with their loads at rest, a warning per wheel hardly loaded."""
        b, r = self.body, self.config.robot
        held = ", ".join(f"{n} {q:.4g}" for n, q in self.held_positions.items())
        return ([("warning", w) for w in self.warnings]
                + [("info", w) for w in self.wheel_lines]
                + [("info", f"wheels: radius {b.wheel_radius:.4f} m, separation "
                    f"{b.wheel_separation:.4f} m"),
                   ("info", self.contacts.summary(r.wheel_joints))]
                + [("warning", w) for w in self.contacts.light_wheels(r.wheel_joints)]
                + [("warning", w) for w in self.contacts.unnamed_lines()]
                + ([("info", f"held at their positions: {held}")] if held else [])
                + [("info", line) for line in self._stable.lines])

    # -- construction ---------------------------------------------------------------------------
    def _build(self) -> None:
        c, cid = self.config, self.client
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -c.gravity, physicsClientId=cid)
        pb.setTimeStep(c.dt, physicsClientId=cid)
        # A skid-steer base turns by slipping its wheels sideways. Bullet's cone friction
        # (its default) holds them there: 0.07 rad of a 1 rad turn commanded over 2 s on the
        # tests' four-wheel base, against 0.68 rad with its pyramid (per-direction)
        # friction. Differential drive (the shipped robots) keeps the default.
        skid = max(len(c.robot.left_wheel_joints), len(c.robot.right_wheel_joints)) > 1
        pb.setPhysicsEngineParameter(numSolverIterations=50, enableConeFriction=not skid,
                                     physicsClientId=cid)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        self.ground = pb.createMultiBody(0, plane, physicsClientId=cid)
        pb.changeDynamics(self.ground, -1, lateralFriction=1.0, physicsClientId=cid)
        self.body: Body = load(cid, self.loaded_urdf, c.robot, c.fixed_base,
                               tuple(c.initial_pose))
        b = self.body
        self.robot, self.joint_index, self.link_index = b.robot, b.joint_index, b.link_index
        self.arm_ids, self.wheel_ids = b.arm_ids, b.wheel_ids
        for link in [-1, *range(pb.getNumJoints(b.robot, physicsClientId=cid))]:
            pb.changeDynamics(b.robot, link, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, physicsClientId=cid)
        for w in b.wheel_ids:
            pb.changeDynamics(b.robot, w, lateralFriction=c.wheel_friction,
                              rollingFriction=0.0, spinningFriction=0.0, physicsClientId=cid)
        self.held_positions = held_positions(b, self.rest, c.initial_positions)
        fit_supports(b, self.ground, self.prepared, c.payload)
        hold_joints(b, self.held_positions)
        # Pure torque mode on the arm: disable the default velocity motors.
        pb.setJointMotorControlArray(b.robot, b.arm_ids, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(b.arm_ids), physicsClientId=cid)
        q0 = c.initial_arm or (0.0,) * len(b.arm_ids)
        if len(q0) != len(b.arm_ids):
            raise ValueError(f"initial_arm has {len(q0)} elements for {len(b.arm_ids)} arm "
                             "joints")
        for jid, q in zip(b.arm_ids, q0, strict=True):
            pb.resetJointState(b.robot, jid, q, 0.0, physicsClientId=cid)
        self._stable: StableGains = stable_gains(b, c, self.prepared.urdf_dynamics)
        self.wheels = WheelMotors(b, c.dt, c.wheel_torque_limit, c.wheel_accel_limit,
                                  c.brake_accel_limit, c.max_wheel_speed)
        #: Published in /joint_states: the wheels, the arm, the joints held.
        self.joint_names = c.robot.wheel_joints + c.robot.arm_joints + tuple(b.held)
        self.reader = StateReader(b, self.joint_names, c.gravity)
        self.t = 0.0
        self._state: RobotState | None = None
        self.tau = np.zeros(len(b.arm_ids))
        #: The pose the idle arm holds (the start: held until a command comes).
        self._hold_q: np.ndarray | None = self.arm_positions()
        self.wheels.apply()

    def reset(self) -> None:
        """Back to the initial state (time 0)."""
        self._build()

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)

    # -- commands -------------------------------------------------------------------------------
    def set_wheels(self, v: float, omega: float) -> None:
        self.wheels.set_velocity(v, omega)

    def brake(self) -> None:
        self.wheels.brake()

    @property
    def wheel_targets(self) -> list[float]:
        return self.wheels.targets

    def arm_positions(self) -> np.ndarray:
        return self.reader.arm()[0]

    def idle_torque(self, mode: str) -> np.ndarray:
        """The arm's torque while it has no fresh effort command (``arm_idle``): ``hold``
        keeps it where it was when its commands stopped (:meth:`hold_torque`), ``zero``
        lets it hang. :meth:`release_hold` forgets that pose (a fresh command came)."""
        if mode != "hold":
            return np.zeros(len(self.arm_ids))
        if self._hold_q is None:
            self._hold_q = self.arm_positions()
        return self.hold_torque(self._hold_q)

    def release_hold(self) -> None:
        self._hold_q = None

    def hold_torque(self, q_hold: np.ndarray) -> np.ndarray:
        """A stiff PD torque holding the arm at ``q_hold`` (the "hold" idle mode), gravity
        compensated."""
        q, dq = self.reader.arm()
        g = self._stable
        tau = g.kp * (q_hold - q) - g.kd * dq
        limit = self.config.arm_hold_force
        return np.clip(tau, -limit, limit) + self.reader.gravity_torque()

    def step(self, tau: np.ndarray, substeps: int = 1) -> None:
        """Advance ``substeps`` physics steps with the arm torque ``tau`` (re-applied every
        step) and the current wheel targets."""
        self.tau = np.asarray(tau, dtype=float)
        c = self.config
        for _ in range(substeps):
            applied = self.tau
            if self._stable.damped:
                dq = self.reader.arm()[1]
                applied = applied - joint_friction(dq, self._stable.damping,
                                                   self._stable.coulomb)   # (F1)
            pb.setJointMotorControlArray(self.robot, self.arm_ids, pb.TORQUE_CONTROL,
                                         forces=applied.tolist(), physicsClientId=self.client)
            self.wheels.apply()
            pb.stepSimulation(physicsClientId=self.client)
            self.t += c.dt
        self._state = None

    # -- state ----------------------------------------------------------------------------------
    def state(self) -> RobotState:
        """The robot's state now (computed once per physics step, then cached)."""
        if self._state is None or self._state.t != self.t:
            self._state = self.reader.read(self.t, self.tau)
        return self._state

    def tilt(self) -> float:
        return self.reader.tilt(self.state())

    def fault(self, tip_angle: float) -> str | None:
        """What is wrong with the physics now: a non-finite or exploding state, or the base
        tilted over ``tip_angle`` [rad]; ``None`` when nothing is."""
        if not self.is_finite():
            return "physics state non-finite or exploding"
        tilt = self.tilt()
        if tilt > self.max_tilt[0]:
            self.max_tilt = (tilt, self.t)
        if tilt > tip_angle:
            return f"tip-over: the base is tilted {tilt:.3f} rad (> tip_angle {tip_angle})"
        return None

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
