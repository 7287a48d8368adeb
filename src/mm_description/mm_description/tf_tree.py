"""The URDF's transform tree, as robot_state_publisher publishes it (#38): each joint's
``parent -> child`` transform, the fixed ones once (``/tf_static``), the movable ones at the
joints' positions (``/tf``). Link frames, not centres of mass.

A joint's transform is its ``<origin>`` (translation ``xyz``, rotation ``rpy``: ``Rz Ry Rx``)
followed by its motion about or along its unit ``<axis>`` (the URDF's default ``1 0 0``):

    revolute, continuous   T = (xyz, q_rpy * q(axis, position))                       (F1)
    prismatic              T = (xyz + R_rpy axis position, q_rpy)                      (F2)
    fixed                  T = (xyz, q_rpy)                                            (F3)

Quaternions are ``(x, y, z, w)``, as geometry_msgs' are. Floating and planar joints (no single
position) are left out and named in :attr:`TfTree.skipped`.

Standard library only (the package is a leaf of the project).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from mm_description.wheels import joint_axis, origin_xyz_rpy, rpy_matrix

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True)
class Frame:
    """One transform: ``child``'s frame in ``parent``'s."""

    parent: str
    child: str
    translation: Vec
    rotation: Quat


def quat_multiply(a: Quat, b: Quat) -> Quat:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def quat_from_rpy(r: float, p: float, y: float) -> Quat:
    """The URDF's fixed-axis ``rpy`` (``Rz(y) Ry(p) Rx(r)``) as a quaternion."""
    cr, sr = math.cos(r / 2.0), math.sin(r / 2.0)
    cp, sp = math.cos(p / 2.0), math.sin(p / 2.0)
    cy, sy = math.cos(y / 2.0), math.sin(y / 2.0)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quat_about(axis: Vec, angle: float) -> Quat:
    s = math.sin(angle / 2.0)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2.0))


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: Vec
    rotation: Quat
    axis: Vec                 # unit, in the joint frame
    axis_in_parent: Vec       # R_rpy axis (prismatic motion)


class TfTree:
    """The transforms of a URDF's joints (``urdf``: its text)."""

    MOVABLE = ("revolute", "continuous", "prismatic")

    def __init__(self, urdf: str) -> None:
        root = ET.fromstring(urdf)
        self.joints: list[_Joint] = []
        self.skipped: list[str] = []
        children = set()
        for j in root.iter("joint"):
            kind, name = j.get("type", ""), j.get("name", "")
            if kind not in (*self.MOVABLE, "fixed"):
                self.skipped.append(name)
                continue
            xyz, rpy = origin_xyz_rpy(j)
            axis = joint_axis(j)
            R = rpy_matrix(rpy)
            in_parent = tuple(sum(R[i][k] * axis[k] for k in range(3)) for i in range(3))
            child = j.find("child").get("link")
            children.add(child)
            self.joints.append(_Joint(name, kind, j.find("parent").get("link"), child,
                                      tuple(xyz), quat_from_rpy(*rpy), axis, in_parent))
        links = [link.get("name") for link in root.iter("link")]
        roots = [n for n in links if n not in children]
        #: The tree's root link (the first link no joint moves).
        self.root = roots[0] if roots else ""
        #: The movable joints' names, in the URDF's order.
        self.movable = [j.name for j in self.joints if j.kind in self.MOVABLE]
        self._by_child = {j.child: j for j in self.joints}
        self._offsets: dict[str, tuple[Vec, Quat] | None] = {}   # fixed_offset, per link

    def fixed(self) -> list[Frame]:
        """Every fixed joint's transform (F3): ``/tf_static``."""
        return [Frame(j.parent, j.child, j.xyz, j.rotation) for j in self.joints
                if j.kind == "fixed"]

    def fixed_offset(self, link: str) -> tuple[Vec, Quat] | None:
        """``link``'s pose in the root frame when only fixed joints lie between them (the
        root a massless ``base_footprint`` above ``base_link``), else None. Walked once per
        link (odometry asks at every sample)."""
        if link not in self._offsets:
            self._offsets[link] = self._fixed_chain(link)
        return self._offsets[link]

    def _fixed_chain(self, link: str) -> tuple[Vec, Quat] | None:
        pose: tuple[Vec, Quat] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        while link != self.root:
            j = self._by_child.get(link)
            if j is None or j.kind != "fixed":
                return None
            pose = compose((j.xyz, j.rotation), pose)
            link = j.parent
        return pose

    def root_pose(self, link: str, pose: tuple[Vec, Quat]) -> tuple[str, tuple[Vec, Quat]]:
        """The frame to place and its pose, given ``link``'s ``pose`` (odometry's child
        frame): the root's, where ``link`` hangs below it by fixed joints (one parent per
        frame, as a TF tree needs), else ``link``'s own."""
        offset = self.fixed_offset(link) if link != self.root else None
        if offset is None:
            return link, pose
        return self.root, compose(pose, invert(offset))

    def moving(self, positions: Mapping[str, float]) -> list[Frame]:
        """The transform of each movable joint in ``positions`` (F1, F2): ``/tf``."""
        out = []
        for j in self.joints:
            q = positions.get(j.name)
            if j.kind not in self.MOVABLE or q is None or not math.isfinite(q):
                continue
            if j.kind == "prismatic":
                t = tuple(j.xyz[i] + j.axis_in_parent[i] * q for i in range(3))
                out.append(Frame(j.parent, j.child, t, j.rotation))
            else:
                out.append(Frame(j.parent, j.child, j.xyz,
                                 quat_multiply(j.rotation, quat_about(j.axis, q))))
        return out


def compose(a: tuple[Vec, Quat], b: tuple[Vec, Quat]) -> tuple[Vec, Quat]:
    """``a * b``: frame ``b`` given in frame ``a``, in ``a``'s parent."""
    (ta, qa), (tb, qb) = a, b
    rotated = quat_multiply(quat_multiply(qa, (*tb, 0.0)), (-qa[0], -qa[1], -qa[2], qa[3]))
    return (tuple(ta[i] + rotated[i] for i in range(3)), quat_multiply(qa, qb))


def invert(a: tuple[Vec, Quat]) -> tuple[Vec, Quat]:
    t, q = a
    qi = (-q[0], -q[1], -q[2], q[3])
    back = compose(((0.0, 0.0, 0.0), qi), (t, (0.0, 0.0, 0.0, 1.0)))[0]
    return (-back[0], -back[1], -back[2]), qi


def link_poses(frames: Sequence[Frame], root: str) -> dict[str, tuple[Vec, Quat]]:
    """Every link's pose in ``root`` from a set of transforms (a tree): what a TF reader
    composes."""
    by_child = {f.child: f for f in frames}
    poses: dict[str, tuple[Vec, Quat]] = {root: ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))}

    def pose(link: str) -> tuple[Vec, Quat] | None:
        if link in poses:
            return poses[link]
        f = by_child.get(link)
        if f is None:
            return None
        up = pose(f.parent)
        if up is None:
            return None
        poses[link] = compose(up, (f.translation, f.rotation))
        return poses[link]

    for child in by_child:
        pose(child)
    return poses
