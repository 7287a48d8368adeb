"""The robot's static stability (no rclpy): the centre of mass of base and arm together at the
joints' positions, the support polygon of its ground contacts, and the accelerations and
slopes it bears before a contact lifts (quasi-static ZMP). Eqs. S1-S4, S2b (docs/laws.md):

    c(q), M: the centre of mass in base_link, the arm at q (Pinocchio, the URDF)      (S1)
    P: the convex hull of the contacts (x, y): each wheel's lowest point (its size, of
       any shape) and the passive supports' contact points, named (caster_links) or found
       in the collision geometry (G1-G2 of mm_description.contacts, the simulator's own
       function); the ground at their height z_g                                      (S2)
    p_zmp = c_xy - (h / g) a,  h = c_z - z_g: the zero-moment point under a
       horizontal acceleration a of the base (its frame)                               (S3)
    d_e: the distance from c_xy to P's edge along the direction e (front +x, rear -x,
       left +y, right -y); a forward acceleration moves p_zmp to the rear:
       a_forward = g d_rear / h, a_brake = g d_front / h, a toward the left (a turn to
       the left) g d_right / h, toward the right g d_left / h; a slope tilting the
       robot toward e tips it at atan(d_e / h)                                         (S4)
    T: P cut, for each driven wheel at a corner of P, by the chord joining its two
       neighbours (the wheel's side kept): where the ZMP keeps every driven wheel
       loaded (beyond a chord the other contacts carry the robot without it)          (S2b)

Rigid bodies on rigid ground, quasi-static: the arm's own accelerations, the wheels'
compliance and a dynamic tip are not in it (hence a safety factor where it is used).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mm_description.contacts import ContactError, ground_contacts, rest_positions
from smc_core.functions import PlatformGeometry

GRAVITY = 9.8

#: The directions of (S4), in base_link's frame.
DIRECTIONS: dict[str, tuple[float, float]] = {"front": (1.0, 0.0), "rear": (-1.0, 0.0),
                                               "left": (0.0, 1.0), "right": (0.0, -1.0)}


class StabilityError(ValueError):
    """A URDF the stability model cannot be built from (a link or joint it lacks, a contact
    without a round collision shape, fewer than three contacts)."""


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) < 3:
        raise StabilityError(f"{len(pts)} distinct ground contacts: no support polygon")

    def cross(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _clip(polygon: list, a: np.ndarray, b: np.ndarray, keep: np.ndarray) -> list:
    """The convex ``polygon`` cut by the line through ``a`` and ``b``: the side of ``keep``."""
    normal = np.array([b[1] - a[1], a[0] - b[0]])
    normal *= np.sign(normal @ (keep - a))          # positive on the kept side
    d = [float(normal @ (p - a)) for p in polygon]
    out = []
    for k, p in enumerate(polygon):
        n = (k + 1) % len(polygon)
        if d[k] >= -1e-12:
            out.append(p)
        if (d[k] >= -1e-12) != (d[n] >= -1e-12):
            out.append(p + (polygon[n] - p) * d[k] / (d[k] - d[n]))
    return out


def traction_polygon(polygon: np.ndarray, wheels: np.ndarray) -> np.ndarray:
    """(S2b): where the zero-moment point leaves every driven wheel loaded. A rigid base on
    more than three contacts can stand without one of them whenever the ZMP is inside the
    hull of the others; for a wheel at a corner of ``polygon`` that is everything beyond the
    chord joining its two neighbours. So the region is ``polygon`` cut, for each wheel at a
    corner, by that chord (the wheel's side kept); a wheel not at a corner (on an edge, in
    between) cannot be kept loaded by the ZMP alone and is left out. Counter-clockwise."""
    pts = [np.asarray(p, dtype=float) for p in polygon]
    region, n = list(pts), len(pts)
    for w in wheels if n > 3 else ():   # a triangle: no contact can be spared
        k = next((i for i, p in enumerate(pts) if np.allclose(p, w[:2], atol=1e-9)), None)
        if k is not None:
            region = _clip(region, pts[k - 1], pts[(k + 1) % n], pts[k])
    unique = [p for i, p in enumerate(region) if not np.allclose(p, region[i - 1], atol=1e-12)]
    return np.array(unique)


def edge_distance(polygon: np.ndarray, c: np.ndarray, u: np.ndarray) -> float:
    """How far from ``c`` along the unit direction ``u`` the polygon's edge is (negative when
    ``c`` is outside it on that side)."""
    best = math.inf
    n = len(polygon)
    for i in range(n):
        a, b = polygon[i], polygon[(i + 1) % n]
        edge = b - a
        normal = np.array([edge[1], -edge[0]])   # outward for a counter-clockwise polygon
        normal /= np.linalg.norm(normal)
        along = float(normal @ u)
        if along > 1e-12:
            best = min(best, float(normal @ (a - c)) / along)
    return best


@dataclass(frozen=True)
class Margins:
    """(S3)-(S4) at one configuration."""

    com: np.ndarray                 # c in base_link [m]
    height: float                   # h [m]
    distance: dict[str, float]      # d_e [m] per direction of DIRECTIONS
    gravity: float

    def tip_angle(self, direction: str) -> float:
        """The slope [rad] tilting the robot toward ``direction`` that tips it (S4)."""
        return math.atan2(self.distance[direction], self.height)

    def acceleration(self, direction: str) -> float:
        """The largest acceleration [m/s^2] of the base *toward* ``direction`` that keeps
        the ZMP inside: the ZMP moves the other way (S4)."""
        opposite = {"front": "rear", "rear": "front", "left": "right", "right": "left"}
        return self.gravity * max(self.distance[opposite[direction]], 0.0) / self.height


@dataclass(frozen=True)
class Drive:
    """The driven wheels as a differential drive (G4 of mm_description.contacts): each
    wheel's rim speed per rad/s, its side (left: +y in base_link), the sides' separation."""

    joints: tuple[str, ...]
    rims: tuple[float, ...]
    left: tuple[bool, ...]
    #: The sides as rims: a unit radius, their separation (eqs. 1-7 at the rim, S9).
    geometry: PlatformGeometry

    @property
    def separation(self) -> float:
        return self.geometry.Ld

    @classmethod
    def of(cls, joints: Sequence[str], wheels: Sequence[Sequence[float]],
           rims: Sequence[float]) -> Drive | None:
        """From the wheels' contact points and rim factors; None without a wheel on each
        side."""
        left = tuple(w[1] > 0.0 for w in wheels)
        if all(left) or not any(left):
            return None
        ys = [[w[1] for w, s in zip(wheels, left, strict=True) if s is side]
              for side in (True, False)]
        return cls(tuple(joints), tuple(rims), left,
                   PlatformGeometry(1.0, sum(ys[0]) / len(ys[0]) - sum(ys[1]) / len(ys[1])))

    def rim_speeds(self, speed: Mapping[str, float]) -> tuple[float, float]:
        """The left and the right side's mean forward rim speed [m/s] at the wheels' joint
        speeds ``speed`` [rad/s]."""
        sides: tuple[list[float], list[float]] = ([], [])
        for joint, rim, left in zip(self.joints, self.rims, self.left, strict=True):
            sides[0 if left else 1].append(rim * speed[joint])
        return sum(sides[0]) / len(sides[0]), sum(sides[1]) / len(sides[1])


class StabilityModel:
    """The robot of ``urdf`` standing on its contacts: the wheels (the child links of
    ``wheel_joints``) and the casters (``caster_links``), in ``base_link``'s frame."""

    def __init__(self, urdf: str, base_link: str, wheel_joints: Sequence[str],
                 caster_links: Sequence[str], gravity: float = GRAVITY) -> None:
        import pinocchio as pin

        self._pin, self.gravity = pin, gravity
        try:
            root = ET.fromstring(urdf)
            self.model = pin.buildModelFromXML(urdf)
        except (ET.ParseError, RuntimeError, ValueError) as exc:
            raise StabilityError(f"the URDF does not load: {str(exc).strip()}") from None
        self.data = self.model.createData()
        if not self.model.existFrame(base_link):
            raise StabilityError(f"{base_link!r} is not a link of the URDF")
        try:   # at rest: every joint at zero, clamped to its limits
            found = ground_contacts(root, base_link, wheel_joints, caster_links,
                                    rest_positions(root))
        except ContactError as exc:
            raise StabilityError(str(exc)) from None
        #: The contacts as found (G1-G3): which links, their loads at rest.
        self.found = found
        pin.framesForwardKinematics(self.model, self.data, pin.neutral(self.model))
        self._base_inv = self.data.oMf[self.model.getFrameId(base_link)].inverse()
        self.contacts = np.array(found.points)
        self.ground = float(self.contacts[:, 2].mean())
        self.polygon = convex_hull(self.contacts[:, :2])
        #: (S2b) where the ZMP keeps the driven wheels loaded (with one unloaded, frictionless
        #: casters hold no yaw: the base spins out); checked against the simulator, and the
        #: commands' second region (motion_limits, ``stability.traction``)
        self.traction = traction_polygon(self.polygon, self.contacts[:len(wheel_joints)])
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        #: The driven wheels as a differential drive (None: not one wheel on each side).
        self.drive = Drive.of(wheel_joints, found.wheels, found.rims)

    def configuration(self, joints: Mapping[str, float]) -> np.ndarray:
        """Pinocchio's configuration with the named joints at their angles, the rest at
        zero (``StabilityError`` for a joint the URDF lacks)."""
        q = self._pin.neutral(self.model)
        for name, value in joints.items():
            if not self.model.existJointName(name):
                raise StabilityError(f"joint {name!r} is not in the URDF")
            j = self.model.joints[self.model.getJointId(name)]
            if j.nq == 2:
                q[j.idx_q], q[j.idx_q + 1] = math.cos(value), math.sin(value)
            else:
                q[j.idx_q] = value
        return q

    def com(self, joints: Mapping[str, float]) -> np.ndarray:
        """(S1): the centre of mass in base_link, every body's included (Pinocchio's
        ``centerOfMass`` leaves out the bodies fixed to the universe: the root link's)."""
        pin, model, data = self._pin, self.model, self.data
        pin.forwardKinematics(model, data, self.configuration(joints))
        moment = np.zeros(3)
        for i, inertia in enumerate(model.inertias):
            moment += inertia.mass * data.oMi[i].act(inertia.lever)
        return self._base_inv.act(moment / self.mass)

    def margins(self, joints: Mapping[str, float]) -> Margins:
        """(S2)-(S4) with the arm's joints at ``joints``."""
        c = self.com(joints)
        h = float(c[2] - self.ground)
        if h <= 0.0:
            raise StabilityError(f"the centre of mass is {h:.3f} m above the contacts")
        dist = {name: edge_distance(self.polygon, c[:2], np.array(u))
                for name, u in DIRECTIONS.items()}
        return Margins(c, h, dist, self.gravity)
