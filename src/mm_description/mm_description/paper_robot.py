"""URDF of the paper's mobile manipulator, generated from the suite's single definitions:
the arm from :data:`smc_arm_controller.model.TABLE1`, the wheel radius and separation from
:data:`smc_platform_controller.kinematics.GEOMETRY`, plus the platform choices below.

Frames: ``base_link`` is the point M midway between the two driven front wheels, at axle
height, x forward, z up. The chassis box reaches a little ahead of the axle and mostly behind
it; two passive rear casters (frictionless spheres) carry its back. The arm stands on the
chassis top: ``arm_joint_1`` yaws about z, ``arm_joint_2`` and ``arm_joint_3`` pitch about
the link x axes, all links upright at q = 0, each link's centroidal inertia
``diag(Ix, Iy, Iz)`` (Table 1).

Run ``python -m mm_description.paper_robot`` to print it.
"""

from __future__ import annotations

from dataclasses import dataclass

from mm_description.robots import PAPER_ROBOT
from smc_arm_controller.laws import DEFAULT_TORQUE_LIMITS
from smc_arm_controller.model import TABLE1, ArmParams
from smc_platform_controller.kinematics import GEOMETRY, PlatformGeometry

ARM_JOINTS = PAPER_ROBOT.arm_joints
#: The arm joints' speed limit in the URDF [rad/s]: PyBullet's own cap on joint speeds.
MAX_JOINT_SPEED = 100.0


@dataclass(frozen=True)
class PlatformBody:
    """Documented choices for what the paper leaves open."""

    mass: float = 40.0               # chassis [kg]
    length: float = 0.8              # chassis box along x [m]
    front: float = 0.25              # chassis front ahead of the axle [m]
    width: float = 0.4               # [m], between the wheels
    height: float = 0.2              # [m]
    clearance: float = 0.02          # chassis bottom below base_link (the axle) [m]
    wheel_mass: float = 2.0          # [kg]
    wheel_width: float = 0.05        # [m]
    caster_radius: float = 0.05      # [m]
    caster_x: float = -0.5           # caster centres [m] (behind the axle)
    caster_y: float = 0.15
    arm_mount_x: float = -0.1        # arm joint 1 axis on the chassis top [m]
    # With these numbers the centre of mass of the whole robot (arm upright) is about 0.13 m
    # behind the axle, so the driven wheels carry about 75 % of the weight: enough traction
    # for the yaw torques the controllers ask for (the casters carry no lateral force).


BODY = PlatformBody()


def inertial(mass: float, xyz: tuple[float, float, float], ixx: float, iyy: float,
              izz: float) -> str:
    return (f'<inertial><origin xyz="{xyz[0]:.9g} {xyz[1]:.9g} {xyz[2]:.9g}" rpy="0 0 0"/>'
            f'<mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>'
            '</inertial>')


def box_inertia(m: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    return m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12


def platform_parts(name: str, geometry: PlatformGeometry = GEOMETRY,
                   body: PlatformBody = BODY) -> list[str]:
    """The head of a URDF named ``name`` and the differential-drive platform: ``base_link``
    (the chassis, frame at M), the two driven wheels, the two casters. An arm mounts on the
    chassis top, ``body.height - body.clearance`` above ``base_link``."""
    rw, Ld = geometry.rw, geometry.Ld
    b = body
    cx, cz = b.front - b.length / 2, b.height / 2 - b.clearance
    bi = box_inertia(b.mass, b.length, b.width, b.height)
    wi_axial = b.wheel_mass * rw * rw / 2
    wi_other = b.wheel_mass * (3 * rw * rw + b.wheel_width ** 2) / 12
    parts = ['<?xml version="1.0"?>', f'<robot name="{name}">',
             '<material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>',
             '<material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>',
             '<material name="orange"><color rgba="1 0.5 0.1 1"/></material>']
    # base_link: the chassis, frame at M; its centre of mass is behind the axle.
    parts.append(
        '<link name="base_link">'
        + inertial(b.mass, (cx, 0, cz), *bi)
        + f'<visual><origin xyz="{cx} 0 {cz}"/><geometry><box size="{b.length} {b.width} '
        f'{b.height}"/></geometry><material name="grey"/></visual>'
        f'<collision><origin xyz="{cx} 0 {cz}"/><geometry><box size="{b.length} {b.width} '
        f'{b.height}"/></geometry></collision></link>')
    for name, side in (("left", 1.0), ("right", -1.0)):
        parts.append(
            f'<link name="{name}_wheel">'
            + inertial(b.wheel_mass, (0, 0, 0), wi_other, wi_axial, wi_other)
            + f'<visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="{rw}" '
            f'length="{b.wheel_width}"/></geometry><material name="dark"/></visual>'
            # A sphere contact stays exactly under the axle (a cylinder's edge contacts jitter).
            f'<collision><geometry><sphere radius="{rw}"/></geometry></collision></link>'
            f'<joint name="{name}_wheel_joint" type="continuous"><parent link="base_link"/>'
            f'<child link="{name}_wheel"/><origin xyz="0 {side * Ld / 2} 0"/>'
            '<axis xyz="0 1 0"/><dynamics damping="0" friction="0"/></joint>')
    for name, side in (("left", 1.0), ("right", -1.0)):
        r = b.caster_radius
        parts.append(
            f'<link name="{name}_caster">' + inertial(0.5, (0, 0, 0), *(0.4 * 0.5 * r * r,) * 3)
            + f'<visual><geometry><sphere radius="{r}"/></geometry><material name="dark"/>'
            f'</visual><collision><geometry><sphere radius="{r}"/></geometry></collision></link>'
            f'<joint name="{name}_caster_joint" type="fixed"><parent link="base_link"/>'
            f'<child link="{name}_caster"/><origin xyz="{b.caster_x} {side * b.caster_y} '
            f'{r - rw}"/></joint>')
    return parts


def robot_urdf(arm: ArmParams = TABLE1, geometry: PlatformGeometry = GEOMETRY,
               body: PlatformBody = BODY) -> str:
    """The URDF text of the paper's robot."""
    b = body
    top = b.height - b.clearance          # chassis top above base_link (which is at axle)
    parts = platform_parts("mm_smc_robot", geometry, body)
    # The arm (Table 1). Link i's frame sits on joint i; its centroid is r_i up the link.
    m, L, r = arm.m, arm.L, arm.r
    link1_ixy = max(arm.Ix[0], 1e-4)
    parents = ("base_link", "arm_link_1", "arm_link_2")
    origins = (f"{b.arm_mount_x} 0 {top}", f"0 0 {L[0]}", f"0 0 {L[1]}")
    axes = ("0 0 1", "1 0 0", "1 0 0")
    for i in range(3):
        ix = link1_ixy if i == 0 else arm.Ix[i]
        iy = max(arm.Iy[0], 1e-4) if i == 0 else arm.Iy[i]
        parts.append(
            f'<link name="arm_link_{i + 1}">' + inertial(m[i], (0, 0, r[i]), ix, iy, arm.Iz[i])
            + f'<visual><origin xyz="0 0 {L[i] / 2}"/><geometry><cylinder radius="0.04" '
            f'length="{L[i]}"/></geometry><material name="orange"/></visual></link>'
            f'<joint name="{ARM_JOINTS[i]}" type="continuous"><parent link="{parents[i]}"/>'
            f'<child link="arm_link_{i + 1}"/><origin xyz="{origins[i]}"/>'
            f'<axis xyz="{axes[i]}"/><limit effort="{DEFAULT_TORQUE_LIMITS[i]:g}" '
            f'velocity="{MAX_JOINT_SPEED:g}"/><dynamics damping="0" friction="0"/></joint>')
    parts.append(
        f'<link name="{PAPER_ROBOT.payload_link}">' + inertial(0.0, (0, 0, 0), 0.0, 0.0, 0.0)
        + '</link>'
        f'<joint name="arm_tip_joint" type="fixed"><parent link="arm_link_3"/>'
        f'<child link="{PAPER_ROBOT.payload_link}"/><origin xyz="0 0 {L[2]}"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


if __name__ == "__main__":
    print(robot_urdf(), end="")
