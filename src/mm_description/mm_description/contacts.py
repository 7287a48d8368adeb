"""Where a robot touches the ground, read from its URDF (#37): the one function the simulator
and the platform controller's stability model both use.

At the rest configuration (every joint at ``positions``, zero where not given) the robot
stands on its driven wheels; the ground is the plane through the wheels' lowest points
(each wheel's centre less its radius, W1-W3 of :mod:`mm_description.wheels`). Its passive
supports are

    the ``caster_links`` named, or, when none is named, every other link whose collision
    geometry reaches within :data:`TOUCH` of the ground                            (G1)

and each support's contact points are its collision geometry's points within
:data:`TOUCH` of its own lowest one: a sphere's lowest point, a cylinder's lowest rim points
(its whole bottom circle when it stands upright), a box's lowest corners, a mesh's lowest
vertices (the bottom of the convex hull PyBullet collides with)                      (G2)

A caster that exists only inside the base's collision mesh is found this way: the base link
itself is then a support (the simulator makes its ground contact frictionless). The load each
contact carries at rest is statically indeterminate beyond three contacts; it is taken as
that of springs under a rigid base: the driven wheels stiff (:data:`WHEEL_STIFFNESS`), the
supports sprung alike (as the simulator has them: a caster's spring, a base's suspension),
the weight and its moments balanced, a support that would pull lifted off           (G3)

Each driven wheel rolls its rim forward (base_link's +x) at

    r_i s_i qdot_i,    s_i = sign(a_i . y)                                             (G4)

per unit of its joint's speed ``qdot_i``: its radius (W1) and the sign of its spin axis ``a_i``
(in base_link's frame) along base_link's y (a wheel spinning about +y rolls forward).

Standard library only (the package is a leaf of the project).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from mm_description.wheels import (
    Mat,
    Vec,
    WheelError,
    _apply,
    _floats,
    _origin,
    _shape_points,
    joint_axis,
    mesh_path,
    wheel_size,
)

#: How close [m] to the ground a link's collision geometry must come to be a support (G1),
#: and a point to its link's lowest to be a contact point (G2).
TOUCH = 2e-3

#: A driven wheel carrying less than this share of the weight at rest is warned of (G3).
LIGHT_WHEEL = 0.02

Frame = tuple[Mat, Vec]


class ContactError(ValueError):
    """The URDF's contacts cannot be read (a link or joint missing, a shape unreadable)."""


@dataclass(frozen=True)
class Contacts:
    """The robot's ground contacts in ``base_link``'s frame at the rest configuration."""

    wheels: tuple[Vec, ...]               # each driven wheel's lowest point, in wheel order
    supports: dict[str, tuple[Vec, ...]]  # each passive support link's contact points (G2)
    found: bool                           # the supports were found (G1), not named
    mass: float                           # the robot's mass [kg]
    com: Vec                              # its centre of mass at rest
    loads: tuple[float, ...]              # (G3) each wheel's share of the weight
    support_loads: dict[str, float]       # (G3) each support link's share
    local: dict[str, tuple[Vec, ...]]     # each support's contact points in its own frame
    meshes: frozenset[str]                # the supports whose contacts are a mesh's vertices
    unnamed: tuple[str, ...] = ()         # supports found touching beside the named casters
    rims: tuple[float, ...] = ()          # (G4) each wheel's forward rim speed per rad/s

    @property
    def points(self) -> list[Vec]:
        """Every contact point: the wheels' first."""
        return [*self.wheels, *(p for pts in self.supports.values() for p in pts)]

    def light_wheels(self, joints: Sequence[str]) -> list[str]:
        """One line per driven wheel that carries (almost) no load at rest (G3)."""
        return [f"the driven wheel {j!r} carries {100 * w:.1f} % of the weight at rest: "
                "it hardly touches the ground (the supports around it carry the robot), so "
                "the base cannot be driven; lower it or raise the supports"
                for j, w in zip(joints, self.loads, strict=True) if w < LIGHT_WHEEL]

    def unnamed_lines(self) -> list[str]:
        """One line per link the named casters left out that touches the ground at rest."""
        return [f"{n!r} touches the ground at rest ({len(self.supports[n])} point"
                f"{'s' if len(self.supports[n]) > 1 else ''}) and is not among the named "
                "caster_links: taken as a support too (frictionless), else it would drag "
                "the base; name it there, or leave caster_links empty to find every support"
                for n in self.unnamed]

    def summary(self, joints: Sequence[str]) -> str:
        """One line: the contacts and their loads at rest."""
        wheels = ", ".join(f"{j} {100 * w:.0f} %" for j, w in zip(joints, self.loads,
                                                                     strict=True))
        how = ("found in the collision geometry" if self.found else
               "named" + (f", and {', '.join(self.unnamed)} touching" if self.unnamed else ""))
        supports = ", ".join(f"{n} ({len(p)} point{'s' if len(p) > 1 else ''}, "
                             f"{100 * self.support_loads[n]:.0f} %)"
                             for n, p in self.supports.items()) or "none"
        return (f"ground contacts at rest: wheels {wheels}; supports ({how}): {supports}; "
                f"{self.mass:.1f} kg")


# -- kinematics ------------------------------------------------------------------------------
def _mul(A: Mat, B: Mat) -> Mat:
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _axis_angle(axis: Vec, angle: float) -> Mat:
    x, y, z = axis
    c, s, C = math.cos(angle), math.sin(angle), 1.0 - math.cos(angle)
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]


def link_frames(root: ET.Element, positions: Mapping[str, float] | None = None
                ) -> dict[str, Frame]:
    """Every link's frame in the root link's, the joints at ``positions`` (revolute,
    continuous and prismatic; zero where not given; other kinds at their origin)."""
    positions = positions or {}
    children: dict[str, list[ET.Element]] = {}
    child_links = set()
    for j in root.iter("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is not None and child is not None:
            children.setdefault(parent.get("link"), []).append(j)
            child_links.add(child.get("link"))
    roots = [n.get("name") for n in root.iter("link") if n.get("name") not in child_links]
    if len(roots) != 1:
        raise ContactError(f"the URDF has {len(roots)} root links: {roots}")
    eye: Mat = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    frames: dict[str, Frame] = {roots[0]: (eye, (0.0, 0.0, 0.0))}
    stack = [roots[0]]
    while stack:
        parent = stack.pop()
        R0, t0 = frames[parent]
        for j in children.get(parent, []):
            R, t = _origin(j)
            R, t = _mul(R0, R), _apply(R0, list(t0), t)
            axis = joint_axis(j)
            q = positions.get(j.get("name"), 0.0)
            kind = j.get("type")
            if kind in ("revolute", "continuous") and q:
                R = _mul(R, _axis_angle(axis, q))
            elif kind == "prismatic" and q:
                t = _apply(R, list(t), tuple(q * v for v in axis))
            child = j.find("child").get("link")
            frames[child] = (R, t)
            stack.append(child)
    return frames


def rest_positions(root: ET.Element, given: Mapping[str, float] | None = None
                   ) -> dict[str, float]:
    """Every revolute, continuous and prismatic joint's position at rest: ``given``, else
    zero, clamped to the joint's ``<limit lower upper>`` (revolute and prismatic)."""
    given = given or {}
    out: dict[str, float] = {}
    for j in root.iter("joint"):
        kind, name = j.get("type"), j.get("name")
        if kind not in ("revolute", "continuous", "prismatic"):
            continue
        q = float(given.get(name, 0.0))
        limit = j.find("limit")
        if kind != "continuous" and limit is not None and "lower" in limit.attrib \
                and "upper" in limit.attrib:
            lo, hi = float(limit.get("lower")), float(limit.get("upper"))
            if lo <= hi:
                q = min(max(q, lo), hi)
        out[name] = q
    return out


def _relative(base: Frame, frame: Frame) -> Frame:
    """``frame`` (in the root's) in ``base``'s."""
    Rb, tb = base
    RbT = [list(r) for r in zip(*Rb, strict=True)]
    R, t = frame
    d = [t[i] - tb[i] for i in range(3)]
    return _mul(RbT, R), _apply(RbT, [0.0, 0.0, 0.0], d)


def centre_of_mass(root: ET.Element, frames: Mapping[str, Frame]) -> tuple[float, Vec]:
    """The robot's mass and centre of mass (in the root's frame) from its ``<inertial>``s."""
    mass, moment = 0.0, [0.0, 0.0, 0.0]
    for link in root.iter("link"):
        inertial = link.find("inertial")
        m = None if inertial is None else inertial.find("mass")
        if m is None or link.get("name") not in frames:
            continue
        value = float(m.get("value", 0.0))
        R, t = frames[link.get("name")]
        o = inertial.find("origin")
        c = _apply(R, list(t), _floats(None if o is None else o.get("xyz"), 3))
        mass += value
        moment = [moment[i] + value * c[i] for i in range(3)]
    if mass <= 0.0:
        raise ContactError("the URDF's links have no mass")
    return mass, tuple(v / mass for v in moment)


# -- contacts --------------------------------------------------------------------------------
def _collision_points(link: ET.Element, frame: Frame,
                      resolve: Callable[[str], Path | None]) -> tuple[list[Vec], bool]:
    """The link's collision geometry's points in the frame ``frame`` is given in, lowest
    points of the round shapes exact (a sphere's radius taken off its centre); and whether
    a mesh is among its shapes."""
    R, t = frame
    out: list[Vec] = []
    mesh = False
    for element in link.findall("collision"):
        geometry = element.find("geometry")
        if geometry is None:
            continue
        try:
            kind, local, pad = _shape_points(geometry, resolve)
            mesh = mesh or kind.startswith("mesh")
        except (ValueError, TypeError, OSError, ET.ParseError) as exc:
            raise ContactError(f"link {link.get('name')!r}: its collision shape cannot be "
                               f"read: {exc}") from None
        Re, te = _origin(element)
        Rw, tw = _mul(R, Re), _apply(R, list(t), te)
        out += [(x, y, z - pad) for x, y, z in (_apply(Rw, list(tw), p) for p in local)]
    return out, mesh


#: How much stiffer than a support a driven wheel's contact is taken in (G3): the wheels
#: rigid, the supports sprung (as the simulator has them).
WHEEL_STIFFNESS = 1e3


def _solve3(G: list[list[float]], b: list[float]) -> list[float] | None:
    def det(M: list[list[float]]) -> float:
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
                - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
                + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))
    d = det(G)
    if abs(d) < 1e-12 * max(1.0, max(abs(v) for row in G for v in row)) ** 3:
        return None
    return [det([[b[i] if j == k else G[i][j] for j in range(3)] for i in range(3)]) / d
            for k in range(3)]   # Cramer's rule


def _loads(points: Sequence[Vec], stiffness: Sequence[float], com: Vec) -> list[float]:
    """(G3): the forces (shares of the weight) on ``points``, each a spring of the given
    ``stiffness`` under a rigid base, balancing a unit weight at ``com``: the base's small
    displacement is a plane, ``f_i = k_i (l_0 + l_1 x_i + l_2 y_i)``, the ``l`` from the
    balance of force and moments (``A K A^T l = b``, rows of A ``1, x, y``, b ``1, c_x,
    c_y``); a spring that would pull lifts off (left out, solved again)."""
    active = list(range(len(points)))
    for _ in range(len(points)):
        rows = [[1.0, points[i][0], points[i][1]] for i in active]
        ks = [stiffness[i] for i in active]
        G = [[sum(k * r[a] * r[b] for k, r in zip(ks, rows, strict=True)) for b in range(3)]
             for a in range(3)]
        lam = _solve3(G, [1.0, com[0], com[1]])
        if lam is None:   # collinear contacts: no polygon; the stability model says so
            break
        f = {i: stiffness[i] * (lam[0] + lam[1] * points[i][0] + lam[2] * points[i][1])
             for i in active}
        pulling = [i for i in active if f[i] < 0.0]
        if not pulling:
            return [f.get(i, 0.0) for i in range(len(points))]
        active.remove(min(pulling, key=lambda i: f[i]))
    return [1.0 / len(points)] * len(points)


def _wheel_bottoms(root: ET.Element, frames: Mapping[str, Frame], base: Frame,
                   wheel_joints: Sequence[str], resolve: Callable[[str], Path | None]
                   ) -> tuple[list[Vec], set[str], list[float]]:
    """Each driven wheel's lowest point in ``base``'s frame (its centre less its radius,
    W1-W3), the wheels' links, and each wheel's rim speed per unit joint speed (G4)."""
    child = {j.get("name"): j.find("child").get("link") for j in root.iter("joint")
             if j.find("child") is not None}
    wheels: list[Vec] = []
    rims: list[float] = []
    for joint in wheel_joints:
        if joint not in child:
            raise ContactError(f"wheel joint {joint!r} is not in the URDF")
        try:
            size = wheel_size(root, joint, resolve)
        except WheelError as exc:
            raise ContactError(str(exc)) from None
        R, t = _relative(base, frames[child[joint]])
        c = _apply(R, list(t), size.centre)
        wheels.append((c[0], c[1], c[2] - size.radius))
        lateral = _apply(R, [0.0, 0.0, 0.0], size.axis)[1]
        rims.append(math.copysign(size.radius, lateral))
    return wheels, {child[j] for j in wheel_joints}, rims


def _touching(links: Mapping[str, ET.Element], frames: Mapping[str, Frame], base: Frame,
              skip: set[str], ground: float, resolve: Callable[[str], Path | None]
              ) -> list[tuple[str, tuple[Frame, list[Vec], bool]]]:
    """Every link but ``skip`` whose collision geometry reaches ``ground`` (within
    :data:`TOUCH`) in ``base``'s frame: its frame there, its points, whether a mesh."""
    out = []
    for name, link in links.items():
        if name in skip:
            continue
        frame = _relative(base, frames[name])
        pts, mesh = _collision_points(link, frame, resolve)
        if pts and min(p[2] for p in pts) <= ground + TOUCH:
            out.append((name, (frame, pts, mesh)))
    return out


def ground_contacts(urdf: str | ET.Element, base_link: str, wheel_joints: Sequence[str],
                    caster_links: Sequence[str] = (),
                    positions: Mapping[str, float] | None = None,
                    resolve: Callable[[str], Path | None] = lambda uri: mesh_path(uri, None)
                    ) -> Contacts:
    """(G1)-(G3) for the robot of ``urdf`` (text or parsed) resting on the wheels of
    ``wheel_joints``, in ``base_link``'s frame (``""``: the root link's)."""
    root = urdf if isinstance(urdf, ET.Element) else ET.fromstring(urdf)
    frames = link_frames(root, positions)
    links = {n.get("name"): n for n in root.iter("link")}
    base_name = base_link or next(iter(frames))
    missing = [n for n in (base_name, *caster_links) if n not in links]
    if missing:
        raise ContactError(f"not in the URDF: {', '.join(missing)}")
    base = frames[base_name]
    wheels, wheel_links, rims = _wheel_bottoms(root, frames, base, wheel_joints, resolve)
    ground = sum(w[2] for w in wheels) / len(wheels)
    shapes: dict[str, tuple[Frame, list[Vec], bool]] = {}
    for name in caster_links:
        frame = _relative(base, frames[name])
        pts, mesh = _collision_points(links[name], frame, resolve)
        if not pts:
            raise ContactError(f"caster link {name!r} has no collision shape (its ground "
                               "contact is read from it)")
        shapes[name] = (frame, pts, mesh)
    # a support reaching below the wheels: the robot stands on it, the wheels above
    ground = min([ground, *(min(p[2] for p in pts) for _, pts, _ in shapes.values())])
    # every other link whose collision geometry touches the ground at rest: all of the
    # supports when none is named (G1), else ones the names left out (the base's hull on
    # its caster feet beside casters added by hand): supports too, named in `unnamed`
    touching = _touching(links, frames, base, {*wheel_links, *shapes}, ground, resolve)
    shapes.update(touching)
    ground = min([ground, *(min(p[2] for p in pts) for _, pts, _ in shapes.values())])
    supports: dict[str, tuple[Vec, ...]] = {}
    local: dict[str, tuple[Vec, ...]] = {}
    meshes = set()
    for name, (frame, pts, mesh) in shapes.items():
        low = min(p[2] for p in pts)
        supports[name] = tuple(sorted({(round(p[0], 9), round(p[1], 9), round(p[2], 9))
                                       for p in pts if p[2] <= low + TOUCH}))
        local[name] = tuple(_relative(frame, (frame[0], p))[1] for p in supports[name])
        if mesh:
            meshes.add(name)
    mass, com_root = centre_of_mass(root, frames)
    com = _relative(base, ([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]], com_root))[1]
    points = [*wheels, *(p for pts in supports.values() for p in pts)]
    shares = _loads(points, [WHEEL_STIFFNESS if w[2] <= ground + TOUCH else 0.0
                             for w in wheels] + [1.0] * (len(points) - len(wheels)), com)
    n = len(wheels)
    support_loads, k = {}, n
    for name, pts in supports.items():
        support_loads[name] = sum(shares[k:k + len(pts)])
        k += len(pts)
    return Contacts(tuple(wheels), supports, not caster_links, mass, com,
                    tuple(shares[:n]), support_loads, local, frozenset(meshes),
                    tuple(n for n, _ in touching) if caster_links else (), tuple(rims))


__all__ = ["LIGHT_WHEEL", "TOUCH", "ContactError", "Contacts", "centre_of_mass",
           "ground_contacts", "link_frames", "rest_positions"]
