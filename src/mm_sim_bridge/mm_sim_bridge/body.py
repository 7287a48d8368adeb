"""Building the robot in a PyBullet world from its URDF and its :class:`RobotSpec` names.

Everything the simulator knows about the robot comes from here: the joint and link indices,
the wheel radius (the wheel link's collision sphere or cylinder), the wheel separation and the
wheels' spin directions, read from the loaded URDF, never from controller code.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from mm_description.robots import RobotSpec
from mm_sim_bridge.quiet import quiet_stderr

with quiet_stderr():   # pybullet prints its build time on import: noise before every message
    import pybullet as pb


class RobotBuildError(ValueError):
    """The URDF does not load or lacks a joint or link its spec names."""


@dataclass(frozen=True)
class Held:
    """A movable joint that is neither a wheel nor an arm joint (a torso, a head, a finger):
    held at a position by a motor at the URDF's effort limit (its position at rest, within
    its limits: :func:`mm_description.contacts.rest_positions`)."""

    index: int
    effort: float    # the URDF's effort limit (0: none given)


@dataclass
class Body:
    """A loaded robot: PyBullet ids and the geometry read from its URDF."""

    client: int
    robot: int
    joint_index: dict[str, int]
    link_index: dict[str, int]
    arm_ids: list[int]
    wheel_ids: list[int]     # the left side's first
    wheel_signs: list[float]  # +1: a positive joint speed rolls the wheel forward; -1: back
    n_left: int              # wheels on the left side
    wheel_radius: float
    wheel_separation: float
    base_height: float       # base_link above the ground with the wheels on it [m]
    link_in_com: tuple       # base_link in the root's inertial (centre of mass) frame
    held: dict[str, Held]    # every other movable joint, by name (URDF order)
    base_frame: str = "base_link"   # the link whose pose /odom carries (its child frame)


def _index(client: int, robot: int) -> tuple[dict[str, int], dict[str, int]]:
    joints: dict[str, int] = {}
    links: dict[str, int] = {}
    for j in range(pb.getNumJoints(robot, physicsClientId=client)):
        info = pb.getJointInfo(robot, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return joints, links


def _wheel_radius(client: int, robot: int, link: int, joint: str) -> float:
    shapes = pb.getCollisionShapeData(robot, link, physicsClientId=client)
    for shape in shapes:
        geometry, dims = shape[2], shape[3]
        if geometry == pb.GEOM_SPHERE:
            return float(dims[0])
        if geometry in (pb.GEOM_CYLINDER, pb.GEOM_CAPSULE):
            return float(dims[1])   # (length, radius): loaded as implicit shapes
    raise RobotBuildError(f"the wheel of {joint!r} has no sphere, cylinder or capsule "
                          "collision shape (the wheel radius is read from it)")


def _base_index(client: int, robot: int, spec: RobotSpec, links: dict[str, int]) -> int:
    """The PyBullet index of ``spec.base_link``: -1 for the root link; a link fixed to the
    root otherwise (its pose then follows the root's rigidly)."""
    root = pb.getBodyInfo(robot, physicsClientId=client)[0].decode()
    if spec.base_link in ("", root):
        return -1
    if spec.base_link not in links:
        raise RobotBuildError(f"base_link {spec.base_link!r} is not a link of the URDF "
                              f"(its root link is {root!r})")
    k = links[spec.base_link]
    while k != -1:
        info = pb.getJointInfo(robot, k, physicsClientId=client)
        if info[2] != pb.JOINT_FIXED:
            raise RobotBuildError(
                f"base_link {spec.base_link!r} moves relative to the root link {root!r} "
                f"(joint {info[1].decode()!r} is not fixed): name the root link or a link "
                "fixed to it")
        k = info[16]
    return links[spec.base_link]


def _frame(client: int, robot: int, link: int) -> tuple:
    """The URDF frame of ``link`` (-1: the root) in the world, as loaded."""
    if link != -1:
        state = pb.getLinkState(robot, link, computeForwardKinematics=True,
                                physicsClientId=client)
        return state[4], state[5]
    com = pb.getBasePositionAndOrientation(robot, physicsClientId=client)
    dyn = pb.getDynamicsInfo(robot, -1, physicsClientId=client)
    return pb.multiplyTransforms(*com, *pb.invertTransform(dyn[3], dyn[4]))


def load(client: int, urdf: str, spec: RobotSpec, fixed_base: bool,
         pose: tuple[float, float, float]) -> Body:
    """Load ``urdf`` (text) with ``spec.base_link`` at ``pose`` (x, y, yaw), its wheels on
    the ground. The wheels' geometry comes from their frames in ``base_link`` at the zero
    configuration: the separation is the lateral distance between the two sides' mean wheel
    positions; each wheel's spin sign makes a positive speed roll it forward (+x)."""
    robot, joints, links = _load_checked(client, urdf, spec, fixed_base)
    base = _base_index(client, robot, spec, links)
    wheel_ids = [joints[n] for n in spec.wheel_joints]
    com = pb.getBasePositionAndOrientation(robot, physicsClientId=client)
    base_pose = _frame(client, robot, base)
    link_in_com = pb.multiplyTransforms(*pb.invertTransform(*com), *base_pose)
    centres, signs = _wheel_frames(client, robot, wheel_ids, pb.invertTransform(*base_pose))
    radii = [_wheel_radius(client, robot, w, n) for w, n in zip(wheel_ids, spec.wheel_joints,
                                                                strict=True)]
    if max(radii) - min(radii) > 1e-6:
        raise RobotBuildError(f"the driven wheels differ in radius: {radii}")
    n_left = len(spec.left_wheel_joints)
    left_y = sum(c[1] for c in centres[:n_left]) / n_left
    right_y = sum(c[1] for c in centres[n_left:]) / (len(centres) - n_left)
    if left_y <= right_y:
        raise RobotBuildError("left_wheel_joints are not on the left of right_wheel_joints "
                              f"(y in base_link: {left_y:.3f} m vs {right_y:.3f} m)")
    driven = set(wheel_ids) | {joints[n] for n in spec.arm_joints}
    held = {}
    for name, j in joints.items():
        info = pb.getJointInfo(robot, j, physicsClientId=client)
        if j not in driven and info[2] in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
            held[name] = Held(j, float(info[10]))
    body = Body(client=client, robot=robot, joint_index=joints, link_index=links,
                arm_ids=[joints[n] for n in spec.arm_joints], wheel_ids=wheel_ids,
                wheel_signs=signs, n_left=n_left, wheel_radius=radii[0],
                wheel_separation=left_y - right_y,
                base_height=radii[0] - sum(c[2] for c in centres) / len(centres),
                link_in_com=link_in_com, held=held,
                base_frame=spec.base_link or pb.getBodyInfo(
                    robot, physicsClientId=client)[0].decode())
    x, y, yaw = pose
    pos, orn = pb.multiplyTransforms([x, y, body.base_height],
                                     pb.getQuaternionFromEuler([0, 0, yaw]),
                                     *pb.invertTransform(*link_in_com))
    pb.resetBasePositionAndOrientation(robot, pos, orn, physicsClientId=client)
    return body


def _load_checked(client: int, urdf: str, spec: RobotSpec, fixed_base: bool
                  ) -> tuple[int, dict[str, int], dict[str, int]]:
    """The loaded robot's body id and its joint and link indices, once it has every joint
    and link ``spec`` names, its driven joints movable and (free base) a root with mass."""
    with tempfile.TemporaryDirectory(prefix="mm_smc_urdf_") as tmp:
        path = Path(tmp) / f"{spec.name}.urdf"
        path.write_text(urdf)
        with quiet_stderr():
            try:
                robot = pb.loadURDF(str(path), [0, 0, 0], useFixedBase=fixed_base,
                                    flags=pb.URDF_USE_INERTIA_FROM_FILE
                                    | pb.URDF_USE_IMPLICIT_CYLINDER,
                                    physicsClientId=client)
            except pb.error as exc:
                raise RobotBuildError(f"the URDF does not load: {exc}") from None
    if not fixed_base and pb.getDynamicsInfo(robot, -1, physicsClientId=client)[0] <= 0.0:
        root = pb.getBodyInfo(robot, physicsClientId=client)[0].decode()
        raise RobotBuildError(f"the root link {root!r} has no mass, nor any link fixed to it: "
                              "PyBullet would weld it to the world; give it an <inertial> "
                              "(or set fixed_base)")
    joints, links = _index(client, robot)
    links[pb.getBodyInfo(robot, physicsClientId=client)[0].decode()] = -1   # the root
    missing = [n for n in (*spec.wheel_joints, *spec.arm_joints) if n not in joints]
    missing += [n for n in (*spec.caster_links, spec.payload_link) if n and n not in links]
    if missing:
        raise RobotBuildError(f"not in the URDF: {', '.join(missing)}")
    fixed = [n for n in (*spec.wheel_joints, *spec.arm_joints)
             if pb.getJointInfo(robot, joints[n], physicsClientId=client)[2] == pb.JOINT_FIXED]
    if fixed:
        raise RobotBuildError(f"fixed joints cannot be driven: {', '.join(fixed)}")
    return robot, joints, links


def _wheel_frames(client: int, robot: int, wheel_ids: list[int], to_base
                  ) -> tuple[list, list[float]]:
    """Each wheel's centre in ``base_link`` and its spin sign (positive rolls it forward)."""
    centres, signs = [], []
    for w in wheel_ids:
        frame = _frame(client, robot, w)
        centres.append(pb.multiplyTransforms(*to_base, *frame)[0])
        info = pb.getJointInfo(robot, w, physicsClientId=client)
        rotation = pb.multiplyTransforms([0, 0, 0], to_base[1], [0, 0, 0], frame[1])[1]
        lateral = pb.multiplyTransforms([0, 0, 0], rotation, info[13], [0, 0, 0, 1])[0][1]
        if abs(lateral) < 0.9:
            raise RobotBuildError(f"wheel joint {info[1].decode()!r} "
                                  "does not spin about base_link's y axis")
        signs.append(1.0 if lateral > 0 else -1.0)
    return centres, signs
