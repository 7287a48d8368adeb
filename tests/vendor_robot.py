"""A mobile manipulator described as vendors describe theirs (#37), written by the tests:

- a massless root ``base_footprint`` on the ground (the usual KDL workaround), ``base_link``
  fixed to it at axle height, 70 kg;
- the base's collision is one STL mesh, in millimetres (``scale 0.001``): an octagonal body
  with four caster feet under its corners reaching the ground; the casters are no links;
- two driven wheels in the middle of the base, each an STL tyre (millimetres too) about the
  link's y axis, inside the casters' rectangle;
- a prismatic torso lift (0-0.35 m) carrying a pan-tilt head and a 7-DOF arm whose shoulder
  pan is weak (:data:`EFFORT`: 33.8 N m), stretched forward at its zero pose;
- a gripper with two prismatic fingers; ``<dynamics damping>`` on the arm's joints.

Only the wheel joints and the arm joints are named to the suite (:func:`sim_params`,
:func:`platform_params`, :func:`arm_params`); everything else it reads from the URDF.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

from gen_urdf import box_inertia, inertial

WHEEL_RADIUS = 0.076
WHEEL_WIDTH = 0.04
WHEEL_Y = 0.18                   # the wheels' lateral offset from the base's centre [m]
CASTERS = ((0.17, 0.2), (0.17, -0.2), (-0.17, 0.2), (-0.17, -0.2))   # caster feet (x, y)
BASE_MASS = 70.0
LEFT, RIGHT = ("l_wheel_joint",), ("r_wheel_joint",)
ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint",
       "elbow_flex_joint", "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint")
#: The arm joints' torque limits [N m]: a weak shoulder pan.
EFFORT = (33.8, 130.0, 77.0, 66.0, 29.0, 26.0, 7.4)
#: Each arm joint's axis, its origin in the link before (x forward at zero), the link's mass.
AXES = ("0 0 1", "0 1 0", "1 0 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0")
OFFSETS = (0.0, 0.12, 0.2, 0.15, 0.2, 0.14, 0.14)
MASSES = (2.5, 2.6, 2.3, 2.1, 1.6, 1.7, 0.2)
TORSO = "torso_lift_joint"
OTHERS = (TORSO, "head_pan_joint", "head_tilt_joint", "l_gripper_finger_joint",
          "r_gripper_finger_joint")
DAMPING = 1.0


def _stl(path: Path, triangles: list) -> None:
    """Binary STL, coordinates in millimetres."""
    path.write_bytes(bytes(80) + struct.pack("<I", len(triangles)) + b"".join(
        struct.pack("<12fH", 0.0, 0.0, 0.0, *(1000.0 * c for v in t for c in v), 0)
        for t in triangles))


def _prism(ring: list, lo: float, hi: float, axis: int) -> list:
    """A closed prism of the polygon ``ring`` (2-D) from ``lo`` to ``hi`` along ``axis``."""
    def p(u: tuple, h: float) -> tuple:
        out = [u[0], u[1]]
        out.insert(axis, h)
        return tuple(out)

    tris = []
    for k in range(len(ring)):
        a, b = ring[k], ring[(k + 1) % len(ring)]
        tris += [(p(a, lo), p(b, lo), p(b, hi)), (p(a, lo), p(b, hi), p(a, hi)),
                 (p((0, 0), hi), p(a, hi), p(b, hi)), (p((0, 0), lo), p(b, lo), p(a, lo))]
    return tris


def write_meshes(directory: Path) -> None:
    """The base's and the tyre's STL files, in ``directory``."""
    r = WHEEL_RADIUS
    tyre = [(r * math.cos(2 * math.pi * k / 40), r * math.sin(2 * math.pi * k / 40))
            for k in range(40)]
    # about y: the ring's (u, v) are (x, z)
    _stl(directory / "tyre.stl", _prism(tyre, -WHEEL_WIDTH / 2, WHEEL_WIDTH / 2, 1))
    octagon = [(0.3 * math.cos(math.pi / 8 + k * math.pi / 4),
                0.3 * math.sin(math.pi / 8 + k * math.pi / 4)) for k in range(8)]
    body = _prism(octagon, 0.03 - r, 0.3, 2)    # in base_link: the ground at z = -r
    feet = []
    for x, y in CASTERS:   # a pyramid under the body: its apex on the ground
        tip, s, top = (x, y, -r), 0.03, 0.03 - r
        square = [(x - s, y - s, top), (x + s, y - s, top), (x + s, y + s, top),
                  (x - s, y + s, top)]
        feet += [(square[k], square[(k + 1) % 4], tip) for k in range(4)]
    _stl(directory / "base.stl", body + feet)


def _link(name: str, mass: float, com: tuple, size: tuple, collision: str = "") -> str:
    return (f'<link name="{name}">' + inertial(mass, com, *box_inertia(mass, *size))
            + f'<visual><origin xyz="{com[0]} {com[1]} {com[2]}"/><geometry><box '
            f'size="{size[0]} {size[1]} {size[2]}"/></geometry></visual>{collision}</link>')


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str = "",
           limit: str = "", damping: float = 0.0) -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/>'
            + (f'<axis xyz="{axis}"/>' if axis else "") + limit
            + (f'<dynamics damping="{damping}" friction="0.0"/>' if damping else "")
            + "</joint>")


def urdf(mesh_dir: str = "", wheel_lift: float = 0.0) -> str:
    """The URDF text, its meshes named ``<mesh_dir>/base.stl`` and ``tyre.stl`` (relative
    to the URDF file's directory when ``mesh_dir`` is empty); ``wheel_lift``: the wheels
    this much above the caster feet [m]."""
    d = f"{mesh_dir}/" if mesh_dir else ""
    r = WHEEL_RADIUS
    body = inertial(BASE_MASS, (-0.04, 0, 0.08), *box_inertia(BASE_MASS, 0.5, 0.5, 0.3))
    parts = ['<?xml version="1.0"?>', '<robot name="vendor_mm">',
             '<link name="base_footprint"/>',
             f'<link name="base_link">{body}'
             f'<visual><geometry><mesh filename="{d}base.stl" scale="0.001 0.001 0.001"/>'
             '</geometry></visual><collision><geometry>'
             f'<mesh filename="{d}base.stl" scale="0.001 0.001 0.001"/></geometry>'
             '</collision></link>',
             _joint("base_footprint_joint", "fixed", "base_footprint", "base_link",
                    f"0 0 {r}")]
    tyre = (f'<geometry><mesh filename="{d}tyre.stl" scale="0.001 0.001 0.001"/>'
            '</geometry>')
    for joint, side in ((LEFT[0], 1), (RIGHT[0], -1)):
        link = joint.removesuffix("_joint") + "_link"
        parts.append(f'<link name="{link}">' + inertial(2.0, (0, 0, 0), 0.004, 0.006, 0.004)
                     + f"<visual>{tyre}</visual><collision>{tyre}</collision></link>")
        parts.append(_joint(joint, "continuous", "base_link", link,
                            f"0 {side * WHEEL_Y} {wheel_lift}",
                            "0 1 0", '<limit effort="8.85" velocity="17.4"/>'))
    torso = '<limit lower="0.0" upper="0.35" effort="450" velocity="0.1"/>'
    parts += [_link("torso_lift_link", 10.0, (0, 0, 0.25), (0.2, 0.25, 0.6),
                    '<collision><origin xyz="0 0 0.25"/><geometry><box size="0.2 0.25 0.6"/>'
                    '</geometry></collision>'),
              _joint(TORSO, "prismatic", "base_link", "torso_lift_link", "-0.08 0 0.3",
                     "0 0 1", torso),
              _link("head_pan_link", 2.0, (0.02, 0, 0.05), (0.15, 0.15, 0.1)),
              _joint("head_pan_joint", "revolute", "torso_lift_link", "head_pan_link",
                     "0.05 0 0.6", "0 0 1",
                     '<limit lower="-1.57" upper="1.57" effort="0.32" velocity="1.57"/>'),
              _link("head_tilt_link", 1.0, (0.05, 0, 0), (0.1, 0.25, 0.1)),
              _joint("head_tilt_joint", "revolute", "head_pan_link", "head_tilt_link",
                     "0.14 0 0.06", "0 1 0",
                     '<limit lower="-0.76" upper="1.45" effort="0.68" velocity="1.57"/>')]
    parent, xyz = "torso_lift_link", "0.12 0 0.35"
    for i, joint in enumerate(ARM):
        link = joint.removesuffix("_joint") + "_link"
        length = OFFSETS[i + 1] if i + 1 < len(ARM) else 0.1
        parts.append(_link(link, MASSES[i], (length / 2, 0, 0), (length, 0.08, 0.08)))
        kind = "continuous" if joint.endswith("roll_joint") and i > 1 else "revolute"
        limit = (f'<limit effort="{EFFORT[i]}" velocity="1.5"/>' if kind == "continuous" else
                 f'<limit lower="-1.6" upper="1.6" effort="{EFFORT[i]}" velocity="1.5"/>')
        parts.append(_joint(joint, kind, parent, link, xyz, AXES[i], limit, DAMPING))
        parent, xyz = link, f"{OFFSETS[i + 1] if i + 1 < len(ARM) else 0.1} 0 0"
    parts += [_link("gripper_link", 1.5, (0.06, 0, 0), (0.12, 0.15, 0.06)),
              _joint("gripper_axis", "fixed", parent, "gripper_link", xyz)]
    for name, side in (("l_gripper_finger", 1), ("r_gripper_finger", -1)):
        parts += [_link(f"{name}_link", 0.1, (0, 0, 0), (0.06, 0.015, 0.03)),
                  _joint(f"{name}_joint", "prismatic", "gripper_link", f"{name}_link",
                         f"0.16 {side * 0.01} 0", f"0 {side} 0",
                         '<limit lower="0.0" upper="0.05" effort="60" velocity="0.05"/>')]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def with_sphere_casters(text: str, radius: float = 0.03) -> tuple[str, list[str]]:
    """The issue's fourth trial: four sphere casters added by hand under the caster feet,
    their lowest points level with the wheels', the base's mesh (feet and all) left as it
    is; the URDF text and the casters' link names."""
    parts, names = [], []
    for i, (x, y) in enumerate(CASTERS):
        name = f"caster_{i}_link"
        names.append(name)
        parts.append(f'<link name="{name}">' + inertial(0.5, (0, 0, 0), 1e-4, 1e-4, 1e-4)
                     + f'<collision><geometry><sphere radius="{radius}"/></geometry>'
                     '</collision></link>')
        parts.append(_joint(f"caster_{i}_joint", "fixed", "base_link", name,
                            f"{x} {y} {radius - WHEEL_RADIUS}"))
    return text.replace("</robot>", "\n".join(parts) + "\n</robot>"), names


def write(directory: Path) -> Path:
    """The URDF and its meshes in ``directory``; returns the URDF's path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    write_meshes(directory)
    path = directory / "vendor_mm.urdf"
    path.write_text(urdf())
    return path


#: The description package :func:`install` makes.
PACKAGE = "vendor_mm_description"


def install(prefix: Path, wheel_lift: float = 0.0) -> Path:
    """The robot as an installed vendor description package under the ament prefix
    ``prefix`` (its meshes named ``package://vendor_mm_description/meshes/...``: put
    ``prefix`` on AMENT_PREFIX_PATH); returns the URDF's path."""
    prefix = Path(prefix)
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True, exist_ok=True)
    (index / PACKAGE).write_text("")
    share = prefix / "share" / PACKAGE
    (share / "meshes").mkdir(parents=True, exist_ok=True)
    (share / "urdf").mkdir(parents=True, exist_ok=True)
    write_meshes(share / "meshes")
    path = share / "urdf" / "vendor_mm.urdf"
    path.write_text(urdf(f"package://{PACKAGE}/meshes", wheel_lift))
    return path


def sim_params(path: str, **extra) -> dict:
    """The ``sim`` parameters: the URDF, the wheel joints and the arm joints, nothing else."""
    return {"urdf_file": str(path), "left_wheel_joints": list(LEFT),
            "right_wheel_joints": list(RIGHT), "arm_joints": list(ARM), **extra}


def platform_params(**extra) -> dict:
    """The platform controller's: the wheel joints, no casters (found from the URDF), the
    robot's own speed limits, nothing of its driver (whose wheel motors change speed at up to
    20 rad/s^2, 1.52 m/s^2 at this radius: the lead, S9, keeps the commands where the wheels
    are, the shoulder pan bearing 3.9 rad/s^2 of yaw at rest)."""
    return {"stability.wheel_joints": [*LEFT, *RIGHT], "stability.caster_links": [],
            "limits.v_max": 1.0, "limits.omega_max": 1.5, **extra}


def arm_params(**extra) -> dict:
    """The arm controller's: the arm joints, the URDF's model, NTSM holding the zero pose."""
    return {"joints": list(ARM), "model": "pinocchio", "law": "ntsm", **extra}


def circle_params(path, rate: float = 1.0, duration: float = 0.0, start: float = 0.0,
                  **sim) -> tuple[dict, dict, dict]:
    """The (platform, arm, sim) parameters of a lockstep run, the commands stamped (as the
    demo runs them): the platform on the circle v_r = omega_r = ``rate`` from the initial
    error (0.3, 0, 0.3), smc, the arm holding its zero pose, the start moved by ``start``
    [m]; ``sim``: more of the sim's."""
    from mm_bringup import scenario

    return scenario.stamped(
        platform_params(**{"law": "smc", "reference.type": "circle", "reference.v_r": rate,
                           "reference.omega_r": rate, "initial_error": [0.3, 0.0, 0.3],
                           "stability.arm_joints": list(ARM)}),
        arm_params(**{"reference.type": "hold"}),
        sim_params(path, mode="lockstep", duration=duration, initial_pose=[start, 0.0, 0.0],
                   **sim))
