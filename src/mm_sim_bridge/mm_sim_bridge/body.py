"""Building the robot in a PyBullet world from its URDF and its :class:`RobotSpec` names.

Everything the simulator knows about the robot comes from here: the joint and link indices,
the wheel radius (the wheel link's collision sphere or cylinder) and the wheel separation (the
distance between the wheel joints), read from the loaded URDF, never from controller code.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from mm_description.robots import RobotSpec
from mm_sim_bridge.quiet import quiet_stderr

with quiet_stderr():   # pybullet prints its build time on import: noise before every message
    import pybullet as pb


class RobotBuildError(ValueError):
    """The URDF does not load or lacks a joint or link its spec names."""


@dataclass
class Body:
    """A loaded robot: PyBullet ids and the geometry read from its URDF."""

    client: int
    robot: int
    joint_index: dict[str, int]
    link_index: dict[str, int]
    arm_ids: list[int]
    wheel_ids: list[int]
    wheel_radius: float
    wheel_separation: float
    base_height: float       # base_link above the ground with the wheels on it [m]
    link_in_com: tuple       # base_link in the base's inertial (centre of mass) frame


def _index(client: int, robot: int) -> tuple[dict[str, int], dict[str, int]]:
    joints: dict[str, int] = {}
    links: dict[str, int] = {}
    for j in range(pb.getNumJoints(robot, physicsClientId=client)):
        info = pb.getJointInfo(robot, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return joints, links


def _wheel_radius(client: int, robot: int, link: int) -> float:
    shapes = pb.getCollisionShapeData(robot, link, physicsClientId=client)
    for shape in shapes:
        geometry, dims = shape[2], shape[3]
        if geometry == pb.GEOM_SPHERE:
            return float(dims[0])
        if geometry == pb.GEOM_CYLINDER:
            return float(dims[1])
    raise RobotBuildError(f"wheel link {link} has no sphere or cylinder collision shape")


def load(client: int, urdf: str, spec: RobotSpec, fixed_base: bool,
         pose: tuple[float, float, float]) -> Body:
    """Load ``urdf`` (text) with the base at ``pose`` (x, y, yaw), its wheels on the ground."""
    with tempfile.TemporaryDirectory(prefix="mm_smc_urdf_") as tmp:
        path = Path(tmp) / f"{spec.name}.urdf"
        path.write_text(urdf)
        with quiet_stderr():
            try:
                robot = pb.loadURDF(str(path), [0, 0, 0], useFixedBase=fixed_base,
                                    flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                    physicsClientId=client)
            except pb.error as exc:
                raise RobotBuildError(f"the URDF does not load: {exc}") from None
    joints, links = _index(client, robot)
    missing = [n for n in (*spec.wheel_joints, *spec.arm_joints) if n not in joints]
    missing += [n for n in spec.caster_links if n not in links]
    if missing:
        raise RobotBuildError(f"not in the URDF: {', '.join(missing)}")
    wheel_ids = [joints[n] for n in spec.wheel_joints]
    # The wheels' link frames in base_link: radius, separation, height of base_link.
    com_pos, com_orn = pb.getBasePositionAndOrientation(robot, physicsClientId=client)
    dyn = pb.getDynamicsInfo(robot, -1, physicsClientId=client)
    link_in_com = pb.invertTransform(dyn[3], dyn[4])
    base_pos, base_orn = pb.multiplyTransforms(com_pos, com_orn, *link_in_com)
    to_base = pb.invertTransform(base_pos, base_orn)
    left, right = (pb.multiplyTransforms(*to_base, pb.getLinkState(
        robot, w, computeForwardKinematics=True, physicsClientId=client)[4], [0, 0, 0, 1])[0]
        for w in wheel_ids)
    radius = _wheel_radius(client, robot, wheel_ids[0])
    body = Body(client=client, robot=robot, joint_index=joints, link_index=links,
                arm_ids=[joints[n] for n in spec.arm_joints], wheel_ids=wheel_ids,
                wheel_radius=radius, wheel_separation=math.dist(left, right),
                base_height=radius - (left[2] + right[2]) / 2, link_in_com=link_in_com)
    x, y, yaw = pose
    pos, orn = pb.multiplyTransforms([x, y, body.base_height],
                                     pb.getQuaternionFromEuler([0, 0, yaw]), dyn[3], dyn[4])
    pb.resetBasePositionAndOrientation(robot, pos, orn, physicsClientId=client)
    return body
