"""URDF text edits the simulator makes before loading a robot (no rclpy, no PyBullet).

The robot is data: the simulator knows it only through its URDF and the names in its
:class:`mm_description.robots.RobotSpec`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from mm_description.wheels import mesh_path, package_share, rpy_matrix, wheel_size

__all__ = [
    "DescriptionError",
    "mesh_path",
    "package_share",
    "support_sphere",
    "with_massless_links_explicit",
    "with_meshes_resolved",
    "with_point_mass",
    "with_support_spheres",
    "with_wheel_cylinders",
]


class DescriptionError(ValueError):
    """The URDF cannot be used as asked (unparsable, a named link missing)."""


def _floats(text: str | None, n: int) -> np.ndarray:
    values = [float(v) for v in (text or " ".join(["0"] * n)).split()]
    if len(values) != n:
        raise DescriptionError(f"expected {n} numbers, got {text!r}")
    return np.array(values)


def _shift(mass: float, d: np.ndarray) -> np.ndarray:
    """Parallel-axis term of a mass ``d`` away from the new centre."""
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def with_point_mass(urdf: str, link: str, mass: float) -> str:
    """``urdf`` with a point ``mass`` [kg] at the origin of ``link``'s frame, merged into that
    link's inertial (new mass, centre of mass and inertia by the parallel-axis theorem)."""
    if mass == 0.0:
        return urdf
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise DescriptionError(f"URDF does not parse: {exc}") from None
    element = next((e for e in root.iter("link") if e.get("name") == link), None)
    if element is None:
        raise DescriptionError(f"payload link {link!r} is not in the URDF")
    inertial = element.find("inertial")
    m1, c1, inertia1 = 0.0, np.zeros(3), np.zeros((3, 3))
    if inertial is not None:
        origin = inertial.find("origin")
        c1 = _floats(origin.get("xyz") if origin is not None else None, 3)
        rot = np.array(rpy_matrix(_floats(origin.get("rpy") if origin is not None else None,
                                          3)))
        m1 = float(inertial.find("mass").get("value"))
        i = inertial.find("inertia")
        g = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        local = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                          [g["ixz"], g["iyz"], g["izz"]]])
        inertia1 = rot @ local @ rot.T
        element.remove(inertial)
    m = m1 + mass
    c = m1 * c1 / m
    inertia = inertia1 + _shift(m1, c1 - c) + _shift(mass, -c)
    new = ET.Element("inertial")
    ET.SubElement(new, "origin", xyz=" ".join(f"{v:.12g}" for v in c), rpy="0 0 0")
    ET.SubElement(new, "mass", value=f"{m:.12g}")
    ET.SubElement(new, "inertia", **{k: f"{inertia[a, b]:.12g}" for k, (a, b) in {
        "ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2),
        "izz": (2, 2)}.items()})
    element.insert(0, new)
    return ET.tostring(root, encoding="unicode")


#: The mass [kg] given to a massless root link carried by a link with mass fixed to it (the
#: KDL workaround: ``base_footprint`` above ``base_link``): PyBullet welds a massless root to
#: the world, and gives one without ``<inertial>`` 1 kg and a unit inertia.
ROOT_MASS = 1e-3


def _inertial(mass: str, inertia: str) -> ET.Element:
    """An ``<inertial>`` of ``mass`` [kg] and a diagonal inertia ``inertia`` [kg m^2]."""
    new = ET.Element("inertial")
    ET.SubElement(new, "mass", value=mass)
    ET.SubElement(new, "inertia", ixx=inertia, ixy="0", ixz="0", iyy=inertia, iyz="0",
                  izz=inertia)
    return new


def _mass(link: ET.Element) -> float:
    m = link.find("inertial/mass")
    return 0.0 if m is None else float(m.get("value", 0.0))


def with_massless_links_explicit(urdf: str) -> str:
    """``urdf`` with a zero ``<inertial>`` on every link that has none but the root, and a
    massless root link carried by a link with mass fixed to it given :data:`ROOT_MASS`.

    The URDF format reads a link without ``<inertial>`` as massless (Pinocchio, and so the
    arm controller's model, do); PyBullet gives it 1 kg and a unit inertia instead. A
    massless root with no mass fixed to it cannot be made explicit this way (PyBullet would
    weld it to the world): the loader refuses that robot with a message."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return urdf   # left to the loader, which reports it
    joints = [j for j in root.iter("joint") if j.find("child") is not None
              and j.find("parent") is not None]
    children = {j.find("child").get("link") for j in joints}
    links = {e.get("name"): e for e in root.iter("link")}
    bare = [e for e in links.values()
            if e.find("inertial") is None and e.get("name") in children]
    tops = [e for n, e in links.items() if n not in children and _mass(e) <= 0.0]
    carried = False
    if len(tops) == 1:
        fixed, stack = [], [tops[0].get("name")]
        while stack:   # the links fixed to the root, through fixed joints only
            name = stack.pop()
            for j in joints:
                if j.find("parent").get("link") == name and j.get("type") == "fixed":
                    fixed.append(j.find("child").get("link"))
                    stack.append(fixed[-1])
        carried = any(_mass(links[n]) > 0.0 for n in fixed if n in links)
    alone = len(tops) == 1 and not carried and tops[0].find("inertial") is None
    if not bare and not carried and not alone:
        return urdf
    if alone:   # explicit: PyBullet would give it 1 kg; the loader refuses it instead
        tops[0].insert(0, _inertial("0", "0"))
    for element in bare:
        element.insert(0, _inertial("0", "0"))
    if carried:
        top = tops[0]
        for old in top.findall("inertial"):
            top.remove(old)
        top.insert(0, _inertial(repr(ROOT_MASS), repr(ROOT_MASS * 1e-3)))
    return ET.tostring(root, encoding="unicode")


def with_meshes_resolved(urdf: str, base_dir: Path | None,
                         share: Callable[[str], Path | None] | None = None
                         ) -> tuple[str, list[str]]:
    """``urdf`` with every mesh named by its absolute path (PyBullet loads a temporary copy,
    where relative paths and ``package://`` mean nothing), and every ``<visual>`` or
    ``<collision>`` whose mesh is not found removed: that link simulates from its
    ``<inertial>`` (with its other shapes, if any). Returns the text and one entry per mesh
    not found (``link: filename``)."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return urdf, []   # left to the loader, which reports it
    missing: list[str] = []
    changed = False
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in list(link.findall(tag)):
                mesh = element.find("geometry/mesh")
                if mesh is None:
                    continue
                uri = mesh.get("filename", "")
                path = mesh_path(uri, base_dir, share)
                changed = True
                if path is not None and path.is_file():
                    mesh.set("filename", str(path.resolve()))
                else:
                    link.remove(element)
                    entry = f"{link.get('name')}: {uri}"
                    if entry not in missing:
                        missing.append(entry)
    return (ET.tostring(root, encoding="unicode") if changed else urdf), missing


#: The radius [m] of the spheres a mesh support touches the ground with.
SUPPORT_SPHERE = 0.005


def support_sphere(link: str, k: int) -> str:
    """The link :func:`with_support_spheres` adds for ``link``'s contact point ``k``."""
    return f"{link}__contact_{k}"


def with_support_spheres(urdf: str, local: dict[str, Sequence[Sequence[float]]]) -> str:
    """``urdf`` with, for each support link of ``local`` (its contact points in its own
    frame), a massless child link per point carrying a sphere of :data:`SUPPORT_SPHERE` whose
    lowest point is the contact point, named ``<link>__contact_<k>``. PyBullet collides a
    mesh by its convex hull grown by a 1 mm margin: a base on casters inside its mesh would
    stand that much high, its wheels in the air. The simulator then keeps the mesh itself off
    the ground (a collision filter) and the spheres carry the robot."""
    if not local:
        return urdf
    root = ET.fromstring(urdf)
    for link, points in local.items():
        for k, (x, y, z) in enumerate(points):
            name = support_sphere(link, k)
            ET.SubElement(ET.SubElement(root, "link", name=name), "collision").append(
                ET.fromstring(f'<geometry><sphere radius="{SUPPORT_SPHERE!r}"/></geometry>'))
            joint = ET.SubElement(root, "joint", name=f"{name}_joint", type="fixed")
            ET.SubElement(joint, "parent", link=link)
            ET.SubElement(joint, "child", link=name)
            ET.SubElement(joint, "origin", xyz=f"{x!r} {y!r} {z + SUPPORT_SPHERE!r}",
                          rpy="0 0 0")
    return ET.tostring(root, encoding="unicode")


#: The shapes PyBullet rolls as a wheel (loaded as implicit shapes, their radius read back).
ROUND = ("sphere", "cylinder", "capsule")


def with_wheel_cylinders(urdf: str, wheel_joints: Sequence[str]) -> tuple[str, list[str]]:
    """``urdf`` (its meshes by absolute path: :func:`with_meshes_resolved`) with every driven
    wheel whose collision is not a sphere, cylinder or capsule (a mesh, a box, or none: then
    its visual) rolling on PyBullet's implicit cylinder of its size (W1-W3,
    :func:`mm_description.wheels.wheel_size`) about its spin axis, as cylinder wheels do: a
    mesh's facets would bump along the ground. Returns the text and one line per wheel
    replaced; :class:`~mm_description.wheels.WheelError` for a wheel without any shape."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return urdf, []   # left to the loader, which reports it
    links = {n.get("name"): n for n in root.iter("link")}
    joints = {j.get("name"): j for j in root.iter("joint")}
    lines: list[str] = []
    for joint in wheel_joints:
        if joint not in joints or joints[joint].find("child") is None:
            continue   # the loader names it
        link = links.get(joints[joint].find("child").get("link"))
        shapes = [] if link is None else [next(iter(g), None) for g in
                                          link.iterfind("collision/geometry")]
        if link is None or (shapes and all(s is not None and s.tag in ROUND for s in shapes)):
            continue
        size = wheel_size(root, joint, lambda uri: Path(uri))
        for element in link.findall("collision"):
            link.remove(element)
        ax, ay, az = size.axis
        pitch, yaw = math.atan2(math.hypot(ax, ay), az), math.atan2(ay, ax)
        collision = ET.SubElement(link, "collision")
        ET.SubElement(collision, "origin", xyz=" ".join(repr(v) for v in size.centre),
                      rpy=f"0 {pitch!r} {yaw!r}")
        ET.SubElement(ET.SubElement(collision, "geometry"), "cylinder",
                      radius=repr(size.radius), length=repr(size.width))
        lines.append(f"{joint}: its {size.source} simulated as a cylinder of radius "
                     f"{size.radius:.4f} m, width {size.width:.4f} m")
    return (ET.tostring(root, encoding="unicode") if lines else urdf), lines
