"""Generate the robot descriptions that ``mm_description`` installs as data.

``mm_description`` is a leaf: it ships URDF files and the names a simulator needs, and imports
no package of the project. The files are generated here from the suite's single definitions
and committed; a test keeps them equal to this script's output.

- ``mm_smc_robot.urdf``, the paper's mobile manipulator: the arm from
  :data:`smc_arm_controller.model.TABLE1` (and its torque limits), the wheel radius and
  separation from :data:`smc_platform_controller.kinematics.GEOMETRY`, plus the platform
  choices of :class:`PlatformBody`. Frames: ``base_link`` is the point M midway between the
  two driven front wheels, at axle height, x forward, z up. The chassis box reaches a little
  ahead of the axle and mostly behind it; two passive rear casters (frictionless spheres)
  carry its back. The arm stands on the chassis top: ``arm_joint_1`` yaws about z,
  ``arm_joint_2`` and ``arm_joint_3`` pitch about the link x axes, all links upright at
  q = 0, each link's centroidal inertia ``diag(Ix, Iy, Iz)`` (Table 1).
- ``mm_iiwa_robot.urdf``, the worked example: the KUKA LBR iiwa 7 of ``kuka_iiwa/model.urdf``
  in the pybullet wheel's ``pybullet_data`` (BSD-2-Clause, Robert Krug & Todor Stoyanov, AASS
  Research Center, Orebro University; the licence is repeated in the generated file) on the
  same platform, without its meshes (the URDF then loads anywhere, with no mesh files beside
  it) and without its joint damping (the simulator's ``joint_damping`` sets that); its base
  link is mounted where the paper's arm stands, its payload link is the flange.

    python scripts/gen_urdf.py          # write src/mm_description/urdf/
    python scripts/gen_urdf.py --check  # exit 1 if a committed file differs
"""

from __future__ import annotations

import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT
from smc_arm_controller.laws import DEFAULT_TORQUE_LIMITS
from smc_arm_controller.model import PAPER_MOUNT, TABLE1, ArmParams
from smc_platform_controller.kinematics import GEOMETRY, PlatformGeometry

URDF_DIR = Path(__file__).resolve().parents[1] / "src" / "mm_description" / "urdf"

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


def paper_urdf(arm: ArmParams = TABLE1, geometry: PlatformGeometry = GEOMETRY,
               body: PlatformBody = BODY) -> str:
    """The URDF text of the paper's robot (``mm_smc_robot.urdf``)."""
    b = body
    top = b.height - b.clearance          # chassis top above base_link (which is at axle)
    mount_x, mount_y, mount_z = PAPER_MOUNT   # the arm's model knows it too (the coupling)
    if abs(mount_z - top) > 1e-12:
        raise ValueError(f"PAPER_MOUNT z {mount_z} is not the chassis top {top}")
    parts = platform_parts("mm_smc_robot", geometry, body)
    # The arm (Table 1). Link i's frame sits on joint i; its centroid is r_i up the link.
    m, L, r = arm.m, arm.L, arm.r
    link1_ixy = max(arm.Ix[0], 1e-4)
    parents = ("base_link", "arm_link_1", "arm_link_2")
    origins = (f"{mount_x} {mount_y:g} {top}", f"0 0 {L[0]}", f"0 0 {L[1]}")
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


#: The source model inside the pybullet wheel.
SOURCE = Path("kuka_iiwa") / "model.urdf"


def source_text() -> str:
    import pybullet_data

    return (Path(pybullet_data.getDataPath()) / SOURCE).read_text()


def _licence(text: str) -> str:
    block = text[text.index("<!--LICENSE"):text.index("<robot")]
    lines = [re.sub(r"^<!--\s?|\s*-->$", "", line).rstrip() for line in block.splitlines()]
    return "\n".join(lines).strip()


def iiwa_urdf(source: str | None = None) -> str:
    """The iiwa robot's URDF text (``mm_iiwa_robot.urdf``) from ``source``, the iiwa model's
    text (default: pybullet_data's)."""
    text = source if source is not None else source_text()
    arm = ET.fromstring(text)
    for link in arm.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for joint in arm.iter("joint"):
        for el in joint.findall("dynamics"):
            joint.remove(el)
    top = BODY.height - BODY.clearance
    mount_x = PAPER_MOUNT[0]   # where the paper's arm stands
    base = arm.find("link").get("name")     # lbr_iiwa_link_0, the arm's own base
    parts = platform_parts(IIWA_ROBOT.name)
    parts.insert(1, "<!-- The KUKA LBR iiwa 7 arm of pybullet_data's kuka_iiwa/model.urdf, "
                    "under this licence:\n" + _licence(text) + "\n-->")
    parts.append(f'<joint name="arm_mount" type="fixed"><parent link="base_link"/>'
                 f'<child link="{base}"/><origin xyz="{mount_x} 0 {top}"/></joint>')
    for el in arm:
        if el.tag in ("link", "joint"):
            parts.append(ET.tostring(el, encoding="unicode").strip())
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def generated() -> dict[str, str]:
    """Each installed file's name and its text."""
    return {PAPER_ROBOT.urdf: paper_urdf(), IIWA_ROBOT.urdf: iiwa_urdf()}


def main(check: bool = False, urdf_dir: Path = URDF_DIR) -> int:
    stale = []
    for name, text in generated().items():
        path = urdf_dir / name
        if path.exists() and path.read_text() == text:
            continue
        stale.append(name)
        if not check:
            path.write_text(text)
    if check and stale:
        print(f"out of date: {', '.join(stale)} (run python scripts/gen_urdf.py)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main(check="--check" in sys.argv[1:]))
