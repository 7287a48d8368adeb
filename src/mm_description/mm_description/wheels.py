"""A driven wheel's size from its URDF link, whatever shape the vendor gave it (#37): the one
function the simulator and the platform controller's stability model both read.

A wheel is the child link of its joint, turning about the joint's ``<axis>`` through the link's
origin. Its shape is the link's ``<collision>`` geometry, or its ``<visual>`` where it has no
collision element: a cylinder, capsule, sphere or box, or a mesh (STL binary or ASCII, OBJ,
COLLADA ``.dae``; its ``scale`` and the element's ``<origin>`` applied). Of that shape:

    radius  the largest distance of its points from the spin axis          (W1)
    width   its extent along the spin axis                                 (W2)
    centre  the midpoint of that extent, on the axis, in the link's frame  (W3)

A cylinder, capsule or sphere is exact; a box and a mesh are taken at their vertices (a
tessellated tyre's vertices lie on its circle). A mesh's file is found by ``resolve`` (the
``package://``, ``file://`` and relative forms: :func:`mesh_path`). No shape at all, or a
mesh that cannot be read: :class:`WheelError`, naming the wheel.

Standard library only (the package is a leaf of the project).
"""

from __future__ import annotations

import math
import re
import struct
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

Vec = tuple[float, float, float]
Mat = list[list[float]]

#: Points on each rim circle of a cylinder or capsule taken off the spin axis (only then are
#: they sampled; one along the axis is exact).
RIM_POINTS = 64


class WheelError(ValueError):
    """A wheel whose size cannot be read from the URDF (the text names the wheel)."""


@dataclass(frozen=True)
class WheelSize:
    radius: float   # (W1) [m]
    width: float    # (W2) [m]
    centre: Vec     # (W3) in the wheel link's frame [m]
    axis: Vec       # the spin axis (unit) in the wheel link's frame
    source: str     # what it was read from: "collision cylinder", "visual mesh tyre.stl", ...


# -- URIs ------------------------------------------------------------------------------------
def package_share(name: str) -> Path | None:
    """``share/<name>`` of an installed ament package (what ``package://name/`` means), or
    None where there is no such package (or no ament index)."""
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(name))
    except (PackageNotFoundError, ValueError):
        return None


def mesh_path(uri: str, base_dir: Path | None,
              share: Callable[[str], Path | None] | None = None) -> Path | None:
    """The file a URDF ``<mesh filename>`` names: ``package://PKG/rest`` in PKG's share
    directory (the ament index), ``file://path``, an absolute path, or a path relative to
    the URDF file's directory ``base_dir``; None where it cannot be resolved."""
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://"):].partition("/")
        root = (share or package_share)(package)
        return None if root is None else root / rest
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    path = Path(uri)
    if path.is_absolute():
        return path
    return None if base_dir is None else base_dir / path


# -- meshes ----------------------------------------------------------------------------------
def mesh_vertices(path: Path) -> list[Vec]:
    """The vertices of a mesh file (STL binary or ASCII, OBJ, COLLADA), in its own units
    (COLLADA's ``<unit meter>`` applied); ``ValueError`` for another format or a file that
    holds none."""
    data = path.read_bytes()
    suffix = path.suffix.lower()
    if suffix == ".stl":
        points = _stl(data)
    elif suffix == ".obj":
        points = [tuple(float(v) for v in line.split()[1:4]) for line in
                  data.decode(errors="replace").splitlines() if line.startswith("v ")]
    elif suffix == ".dae":
        points = _collada(data)
    else:
        raise ValueError(f"{path.name}: not an STL, OBJ or COLLADA (.dae) mesh")
    if not points:
        raise ValueError(f"{path.name}: no vertices")
    return points


def _stl(data: bytes) -> list[Vec]:
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * n == len(data):   # binary: the size says so (ASCII files start "solid")
            return [struct.unpack_from("<3f", data, 84 + 50 * k + 12 + 12 * v)
                    for k in range(n) for v in range(3)]
    text = data.decode(errors="replace")
    return [tuple(float(x) for x in m.groups()) for m in
            re.finditer(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", text)]


def _collada(data: bytes) -> list[Vec]:
    root = ET.fromstring(data)
    ns = root.tag[:root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    unit = root.find(f"{ns}asset/{ns}unit")
    scale = float(unit.get("meter", 1.0)) if unit is not None else 1.0
    sources = {s.get("id"): s for s in root.iter(f"{ns}source")}
    points: list[Vec] = []
    for vertices in root.iter(f"{ns}vertices"):
        for inp in vertices.iter(f"{ns}input"):
            if inp.get("semantic") != "POSITION":
                continue
            source = sources.get(inp.get("source", "").lstrip("#"))
            array = None if source is None else source.find(f"{ns}float_array")
            if array is None or not array.text:
                continue
            values = [float(v) * scale for v in array.text.split()]
            points += [tuple(values[i:i + 3]) for i in range(0, len(values) - 2, 3)]
    return points


# -- geometry --------------------------------------------------------------------------------
def rpy_matrix(rpy: Sequence[float]) -> Mat:
    """The rotation of a URDF ``rpy`` (fixed-axis roll, pitch, yaw: ``Rz Ry Rx``)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def _floats(text: str | None, n: int, default: float = 0.0) -> list[float]:
    values = [float(v) for v in text.split()] if text else []
    return values if len(values) == n else [default] * n


def origin_xyz_rpy(element: ET.Element) -> tuple[list[float], list[float]]:
    """An element's ``<origin>``: ``xyz`` and ``rpy`` (zeros where absent)."""
    o = element.find("origin")
    return (_floats(None if o is None else o.get("xyz"), 3),
            _floats(None if o is None else o.get("rpy"), 3))


def _origin(element: ET.Element) -> tuple[Mat, list[float]]:
    xyz, rpy = origin_xyz_rpy(element)
    return rpy_matrix(rpy), xyz


def _apply(R: Mat, t: Sequence[float], p: Sequence[float]) -> Vec:
    return tuple(sum(R[i][j] * p[j] for j in range(3)) + t[i] for i in range(3))


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return sum(x * y for x, y in zip(a, b, strict=True))


def joint_axis(joint: ET.Element) -> Vec:
    """A joint's ``<axis>``, unit (the URDF's default ``1 0 0`` where none or a zero one is
    given)."""
    axis = joint.find("axis")
    a = _floats(None if axis is None else axis.get("xyz"), 3)
    if not any(a):
        return (1.0, 0.0, 0.0)
    norm = math.sqrt(_dot(a, a))
    return tuple(v / norm for v in a)


def _circle(radius: float, z: float) -> list[Vec]:
    return [(radius * math.cos(2 * math.pi * k / RIM_POINTS),
             radius * math.sin(2 * math.pi * k / RIM_POINTS), z) for k in range(RIM_POINTS)]


def _shape_points(geometry: ET.Element, resolve: Callable[[str], Path | None]
                  ) -> tuple[str, list[Vec], float]:
    """The shape's name, its points in the element's frame, and a radius to add round each
    point (a sphere's or capsule's ends: exact, not sampled)."""
    g = next(iter(geometry), None)
    if g is None:
        raise ValueError("an empty <geometry>")
    kind = g.tag
    if kind == "sphere":
        return kind, [(0.0, 0.0, 0.0)], float(g.get("radius"))
    if kind in ("cylinder", "capsule"):
        r, half = float(g.get("radius")), float(g.get("length")) / 2.0
        if kind == "capsule":   # two spheres on the segment's ends, and the segment
            return kind, [(0.0, 0.0, -half), (0.0, 0.0, half)], r
        return kind, _circle(r, -half) + _circle(r, half), 0.0
    if kind == "box":
        sx, sy, sz = (v / 2.0 for v in _floats(g.get("size"), 3))
        return kind, [(a * sx, b * sy, c * sz) for a in (-1, 1) for b in (-1, 1)
                      for c in (-1, 1)], 0.0
    if kind == "mesh":
        uri = g.get("filename", "")
        path = resolve(uri)
        if path is None or not path.is_file():
            raise ValueError(f"its mesh {uri!r} is not found")
        scale = _floats(g.get("scale"), 3, 1.0)
        return (f"mesh {path.name}",
                [tuple(v * s for v, s in zip(p, scale, strict=True))
                 for p in mesh_vertices(path)], 0.0)
    raise ValueError(f"an unknown shape <{kind}>")


def _size(points: list[Vec], pad: float, axis: Vec) -> tuple[float, float, Vec]:
    along = [_dot(p, axis) for p in points]
    off = [math.sqrt(max(0.0, _dot(p, p) - a * a)) for p, a in zip(points, along, strict=True)]
    lo, hi = min(along) - pad, max(along) + pad
    mid = (lo + hi) / 2.0
    return max(off) + pad, hi - lo, tuple(mid * a for a in axis)


def wheel_size(root: ET.Element, joint: str,
               resolve: Callable[[str], Path | None] = lambda uri: mesh_path(uri, None)
               ) -> WheelSize:
    """(W1-W3) of the wheel turned by ``joint`` in the URDF ``root``: from the child link's
    collision shapes, else from its visual ones (all of a link's shapes of that kind
    together)."""
    node = next((j for j in root.iter("joint") if j.get("name") == joint), None)
    if node is None or node.find("child") is None:
        raise WheelError(f"wheel joint {joint!r} is not in the URDF")
    link_name = node.find("child").get("link")
    link = next((n for n in root.iter("link") if n.get("name") == link_name), None)
    axis = joint_axis(node)
    for tag in ("collision", "visual"):
        elements = [] if link is None else link.findall(tag)
        if not elements:
            continue
        points: list[Vec] = []
        pads, kinds = [], []
        for element in elements:
            geometry = element.find("geometry")
            try:
                kind, local, pad = _shape_points(geometry if geometry is not None
                                                 else ET.Element("geometry"), resolve)
            except (ValueError, TypeError, OSError, ET.ParseError, struct.error) as exc:
                raise WheelError(f"the wheel of {joint!r} (link {link_name!r}): its {tag} "
                                 f"shape cannot be read: {exc}") from None
            R, t = _origin(element)
            points += [_apply(R, t, p) for p in local]
            pads.append(pad)
            kinds.append(kind)
        radius, width, centre = _size(points, max(pads), axis)
        return WheelSize(radius, width, centre, axis, f"{tag} {', '.join(kinds)}")
    raise WheelError(f"the wheel of {joint!r} (link {link_name!r}) has no collision or visual "
                     "shape: its radius cannot be read (give the link a <collision>)")
