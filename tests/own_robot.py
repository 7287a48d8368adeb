"""A robot of a user's own for the tests, as a URDF file would bring it: a four-wheel
skid-steer base with a 2-DOF arm, built unlike the shipped robots on purpose.

- The root link is ``chassis`` (frame at the box centre); ``base_link`` is fixed to it at
  axle height, so the simulator's base_link is not the URDF's root.
- The wheels spin about their own z axes, rotated onto the base's y axis: the left wheels'
  positive spin rolls forward, the right wheels' rolls backward (as many real URDFs have it).
- The arm: ``arm_yaw`` (z) and ``arm_pitch`` (y) on the chassis top.
"""

from __future__ import annotations

import math

from gen_urdf import box_inertia, inertial

WHEEL_RADIUS = 0.1
#: Lateral distance between the left and right wheel centres [m].
TRACK = 0.5
WHEELBASE = 0.4
AXLE_BELOW_CENTRE = 0.05          # the wheel axles below the chassis centre [m]
LEFT = ("front_left_wheel_joint", "rear_left_wheel_joint")
RIGHT = ("front_right_wheel_joint", "rear_right_wheel_joint")
ARM = ("arm_yaw", "arm_pitch")
LINKS = (0.3, 0.4)                # arm link lengths [m]
MASSES = (3.0, 1.5)               # arm link masses [kg]
CASTER = "rear_caster"            # a passive sphere, frictionless in the sim (caster_links)


#: The mesh wheels' width [m] (their tyre's extent along the spin axis).
WHEEL_WIDTH = 0.06


def wheel_mesh(path, sides: int = 48) -> str:
    """A tyre as a vendor's mesh: a closed prism of ``sides`` faces about its own z axis,
    radius :data:`WHEEL_RADIUS`, width :data:`WHEEL_WIDTH`, written to ``path`` as a binary
    STL (``.stl``) or an OBJ (``.obj``); returns ``path``'s name."""
    import struct
    from pathlib import Path

    r, h = WHEEL_RADIUS, WHEEL_WIDTH / 2
    rim = [(r * math.cos(2 * math.pi * k / sides), r * math.sin(2 * math.pi * k / sides))
           for k in range(sides)]
    tris = []
    for k in range(sides):
        (x0, y0), (x1, y1) = rim[k], rim[(k + 1) % sides]
        tris += [((x0, y0, -h), (x1, y1, -h), (x1, y1, h)), ((x0, y0, -h), (x1, y1, h),
                                                            (x0, y0, h)),
                 ((0.0, 0.0, h), (x0, y0, h), (x1, y1, h)), ((0.0, 0.0, -h), (x1, y1, -h),
                                                             (x0, y0, -h))]
    path = Path(path)
    if path.suffix == ".stl":
        data = bytes(80) + struct.pack("<I", len(tris)) + b"".join(
            struct.pack("<12fH", 0.0, 0.0, 0.0, *(c for v in t for c in v), 0) for t in tris)
        path.write_bytes(data)
    else:
        verts = [v for t in tris for v in t]
        path.write_text("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in verts) + "".join(
            f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}\n" for i in range(len(tris))))
    return path.name


def urdf(wheel: str = "sphere", caster: bool = False, mesh: str = "") -> str:
    """The URDF text; ``wheel``: the wheels' collision shape, ``sphere``, ``cylinder`` or
    ``capsule`` (as nearly every real robot's URDF has it: along the wheel's own z, its spin
    axis), ``mesh`` (the tyre ``mesh`` names, :func:`wheel_mesh`) or ``visual`` (no
    collision, the tyre ``mesh`` as the visual only); ``caster``: a passive sphere caster
    behind the rear axle (:data:`CASTER`)."""
    box = (0.6, 0.4, 0.15)
    parts = ['<?xml version="1.0"?>', '<robot name="skid_steer_arm">',
             '<link name="chassis">' + inertial(30.0, (0, 0, 0), *box_inertia(30.0, *box))
             + f'<collision><geometry><box size="{box[0]} {box[1]} {box[2]}"/></geometry>'
             '</collision></link>',
             '<link name="base_link"/>',
             '<joint name="base_joint" type="fixed"><parent link="chassis"/>'
             f'<child link="base_link"/><origin xyz="0 0 {-AXLE_BELOW_CENTRE}"/></joint>']
    r = WHEEL_RADIUS
    for joint in (*LEFT, *RIGHT):
        link = joint.removesuffix("_joint")
        x = WHEELBASE / 2 if joint.startswith("front") else -WHEELBASE / 2
        y = TRACK / 2 if joint in LEFT else -TRACK / 2
        roll = -math.pi / 2 if joint in LEFT else math.pi / 2
        parts.append(
            f'<link name="{link}">' + inertial(1.5, (0, 0, 0), *(0.4 * 1.5 * r * r,) * 3)
            + (f'<collision><geometry><sphere radius="{r}"/></geometry></collision></link>'
               if wheel == "sphere" else
               f'<collision><geometry><mesh filename="{mesh}"/></geometry></collision></link>'
               if wheel == "mesh" else
               f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>'
               if wheel == "visual" else
               f'<collision><geometry><{wheel} radius="{r}" length="{WHEEL_WIDTH}"/>'
               '</geometry></collision></link>')
            + f'<joint name="{joint}" type="continuous"><parent link="chassis"/>'
            f'<child link="{link}"/><origin xyz="{x} {y} {-AXLE_BELOW_CENTRE}" '
            f'rpy="{roll} 0 0"/><axis xyz="0 0 1"/></joint>')
    if caster:
        cr = 0.04
        parts.append(
            f'<link name="{CASTER}">' + inertial(0.2, (0, 0, 0), *(0.4 * 0.2 * cr * cr,) * 3)
            + f'<collision><geometry><sphere radius="{cr}"/></geometry></collision></link>'
            f'<joint name="caster_joint" type="fixed"><parent link="chassis"/>'
            f'<child link="{CASTER}"/><origin xyz="-0.35 0 {cr - r - AXLE_BELOW_CENTRE}"/>'
            '</joint>')
    parents = ("chassis", "arm_link_1")
    origins = (f"0 0 {box[2] / 2}", f"0 0 {LINKS[0]}")
    axes = ("0 0 1", "0 1 0")
    for i, joint in enumerate(ARM):
        m, length = MASSES[i], LINKS[i]
        i_side = m * length * length / 12
        parts.append(
            f'<link name="arm_link_{i + 1}">'
            + inertial(m, (0, 0, length / 2), i_side, i_side, 0.01 * m)
            + f'</link><joint name="{joint}" type="revolute"><parent link="{parents[i]}"/>'
            f'<child link="arm_link_{i + 1}"/><origin xyz="{origins[i]}"/>'
            f'<axis xyz="{axes[i]}"/><limit lower="-2.5" upper="2.5" effort="80" '
            'velocity="10"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def sim_params(path: str, **extra) -> dict:
    """The ``sim`` parameters that load this robot from the file ``path`` (its caster, when
    the file has one, named as such: frictionless)."""
    from pathlib import Path

    casters = [CASTER] if f'name="{CASTER}"' in Path(path).read_text() else []
    return {"urdf_file": path, "base_link": "base_link", "left_wheel_joints": list(LEFT),
            "right_wheel_joints": list(RIGHT), "arm_joints": list(ARM),
            "caster_links": casters, **extra}
