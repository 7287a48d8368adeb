"""Fitting a robot's URDF to the PyBullet world (no rclpy), for any robot as its vendor
describes it (#37):

- :func:`prepare`: the URDF as loaded (meshes by absolute path, mesh wheels on cylinders,
  the ground contacts at rest found by :func:`mm_description.contacts.ground_contacts`,
  a mesh support's contacts on small spheres, massless links explicit, the payload added);
- :func:`fit_supports`: every support frictionless (a caster), a mesh's contacts sprung;
- :func:`held_positions`, :func:`hold_joints`: every movable joint that is neither a wheel
  nor an arm joint (a torso, a head, fingers) held by a position motor at its URDF effort;
- :func:`stable_gains`: the idle hold's gains and the joints' damping within what the
  physics step resolves.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mm_description.contacts import ContactError, Contacts, ground_contacts, rest_positions
from mm_description.wheels import WheelError
from mm_sim_bridge.body import Body, RobotBuildError
from mm_sim_bridge.description import (
    support_sphere,
    with_massless_links_explicit,
    with_meshes_resolved,
    with_point_mass,
    with_support_spheres,
    with_wheel_cylinders,
)
from mm_sim_bridge.quiet import quiet_stderr
from mm_sim_bridge.state import GRAVITY
from smc_core.friction import urdf_friction

with quiet_stderr():
    import pybullet as pb

#: How far [m] the whole weight would press one of a mesh support's contact points into the
#: ground: those contacts are springs (their stiffness from the robot's weight), the wheels
#: rigid. A rigid base on more than three rigid contacts has no one load per contact: the
#: solver's split left a vendor's base on its four caster feet with its wheels loaded at
#: 1-2 %. Named casters and round supports stay rigid (sprung, the paper robot's casters
#: moved its spin-out onset past its test's margin).
SUPPORT_SINK = 2e-3

#: The force [N or N m] holding a held joint whose URDF gives no effort limit.
HOLD_FORCE = 1e4


@dataclass
class Prepared:
    loaded_urdf: str
    missing_meshes: list[str]
    wheel_lines: list[str]
    rest: dict[str, float]               # every movable joint's position at rest
    contacts: Contacts
    spheres: dict[str, tuple]            # mesh supports: their contact points (own frame)
    urdf_dynamics: np.ndarray            # the arm joints' URDF damping and friction (2 x n)

    @property
    def sphere_links(self) -> list[str]:
        """The links carrying the mesh supports' spheres."""
        return [support_sphere(n, k) for n, pts in self.spheres.items()
                for k in range(len(pts))]


def prepare(urdf: str, c: Any) -> Prepared:
    """The URDF ``urdf`` fitted for loading with the world config ``c``."""
    resolved, missing = with_meshes_resolved(urdf, Path(c.urdf_dir) if c.urdf_dir else None)
    try:   # mesh, box or shapeless wheels roll on cylinders of their size
        resolved, wheel_lines = with_wheel_cylinders(resolved, c.robot.wheel_joints)
    except WheelError as exc:   # no shape to read a radius from
        raise RobotBuildError(str(exc)) from None
    try:
        parsed = ET.fromstring(resolved)
    except ET.ParseError as exc:
        raise RobotBuildError(f"the URDF does not load: {exc}") from None
    rest = rest_positions(parsed, {
        **dict(zip(c.robot.arm_joints, c.initial_arm or (), strict=False)),
        **c.initial_positions})
    try:
        contacts = ground_contacts(parsed, c.robot.base_link, c.robot.wheel_joints,
                                   c.robot.caster_links, rest, lambda uri: Path(uri))
    except ContactError as exc:
        raise RobotBuildError(str(exc)) from None
    spheres = {n: p for n, p in contacts.local.items() if n in contacts.meshes}
    loaded = with_massless_links_explicit(with_support_spheres(resolved, spheres))
    if c.payload:
        loaded = with_point_mass(loaded, c.robot.payload_link, c.payload)
    return Prepared(loaded, missing, wheel_lines, rest, contacts, spheres,
                    np.array(urdf_friction(parsed, c.robot.arm_joints)))


def fit_supports(b: Body, ground: int, p: Prepared, payload: float) -> None:
    """Every support frictionless; a mesh support's spheres sprung (:data:`SUPPORT_SINK`,
    critically damped for the whole robot) and its hull kept off the ground."""
    cid = b.client
    for name in [*p.contacts.supports, *p.sphere_links]:
        pb.changeDynamics(b.robot, b.link_index[name], lateralFriction=0.0,
                          rollingFriction=0.0, spinningFriction=0.0, physicsClientId=cid)
    m = p.contacts.mass + payload
    k = m * GRAVITY / SUPPORT_SINK
    for name in p.sphere_links:
        pb.changeDynamics(b.robot, b.link_index[name], contactStiffness=k,
                          contactDamping=2.0 * math.sqrt(k * m), physicsClientId=cid)
    for name in p.spheres:   # the spheres touch the ground, not the mesh's hull
        pb.setCollisionFilterPair(b.robot, ground, b.link_index[name], -1, 0,
                                  physicsClientId=cid)


def held_positions(b: Body, rest: Mapping[str, float], given: Mapping[str, float]
                   ) -> dict[str, float]:
    """Each held joint's position at ``rest`` (``initial_positions``, ``given``, else the
    URDF's zero, within its limits); ValueError naming a joint of ``given`` that is not
    held."""
    unknown = sorted(set(given) - set(b.held))
    if unknown:
        raise ValueError(
            f"initial_positions names {', '.join(unknown)}: not a joint the sim holds "
            f"(held: {', '.join(b.held) or 'none'}; the arm's start is initial_arm)")
    return {n: rest[n] for n in b.held}


def hold_joints(b: Body, positions: Mapping[str, float]) -> None:
    """Each held joint at its position, a position motor at its URDF effort holding it."""
    for name, q in positions.items():
        h = b.held[name]
        pb.resetJointState(b.robot, h.index, q, 0.0, physicsClientId=b.client)
        pb.setJointMotorControl2(b.robot, h.index, pb.POSITION_CONTROL, targetPosition=q,
                                 force=h.effort if h.effort > 0.0 else HOLD_FORCE,
                                 physicsClientId=b.client)


@dataclass(frozen=True)
class StableGains:
    kp: np.ndarray        # the idle hold's PD
    kd: np.ndarray
    damping: np.ndarray   # viscous [N m s/rad], applied every physics step
    coulomb: np.ndarray   # Coulomb [N m]
    damped: bool
    lines: list[str]      # what was capped


def stable_gains(b: Body, c: Any, urdf_dynamics: np.ndarray) -> StableGains:
    """Per arm joint: the hold PD's gains and the viscous damping (``joint_damping`` plus
    the URDF's ``<dynamics damping>``), each capped where an explicit torque would make the
    joint unstable at the physics step: ``kp <= (0.2/dt)^2 I``, ``d + kd <= 0.5 I/dt`` (the
    damping first) with ``I = 1 / (M^-1)_ii`` the inertia the joint meets at the start with
    every other joint and the base free (a vendor arm's roll joints' 2e-3 kg m^2 took the
    stiff hold and the damping into an oscillation at 100 rad/s). The paper's and the iiwa's
    joints are far from the caps."""
    cid = b.client
    movable = [j for j in range(pb.getNumJoints(b.robot, physicsClientId=cid))
               if pb.getJointInfo(b.robot, j, physicsClientId=cid)[2] != pb.JOINT_FIXED]
    q = [s[0] for s in pb.getJointStates(b.robot, movable, physicsClientId=cid)]
    M = np.array(pb.calculateMassMatrix(b.robot, q, physicsClientId=cid))
    offset = 0 if c.fixed_base else 6
    free = np.diag(np.linalg.inv(M))   # the inertia each joint meets, the others free
    inertia = np.array([1.0 / free[offset + movable.index(j)] for j in b.arm_ids])
    kp, kd = c.hold_gains
    damping = c.joint_damping + urdf_dynamics[0]
    cap = 0.5 * inertia / c.dt
    lines = [f"{n}: its damping {d:.3g} N m s/rad capped at {m:.3g} (its inertia "
             f"{i:.2g} kg m^2 at the physics step {c.dt} s)"
             for n, d, m, i in zip(c.robot.arm_joints, damping, cap, inertia, strict=True)
             if d > m]
    coulomb = c.joint_coulomb + urdf_dynamics[1]
    damped = bool(np.any(damping > 0.0) or np.any(coulomb > 0.0))
    damping = np.minimum(damping, cap)
    return StableGains(np.minimum(kp, (0.2 / c.dt) ** 2 * inertia),
                       np.minimum(kd, np.maximum(cap - damping, 0.0)), damping, coulomb,
                       damped, lines)
