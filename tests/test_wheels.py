"""A driven wheel's size from its URDF link whatever its shape (mm_description.wheels, W1-W3):
meshes as vendors ship them (STL binary and ASCII, OBJ, COLLADA), scaled and placed by their
origin; a visual when there is no collision; no shape at all is one error naming the wheel.
The simulator rolls such a wheel on a cylinder of that size, and the platform controller's
stability model takes the same contacts from it as from a cylinder wheel."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import own_robot
import pytest

from mm_description.wheels import WheelError, mesh_vertices, wheel_size

R, W = own_robot.WHEEL_RADIUS, own_robot.WHEEL_WIDTH


def wheel_urdf(shape: str, origin: str = "", axis: str = "0 0 1", tag: str = "collision"
               ) -> ET.Element:
    return ET.fromstring(
        f'<robot name="r"><link name="base"/><link name="tyre"><{tag}>{origin}<geometry>'
        f'{shape}</geometry></{tag}></link><joint name="wheel_joint" type="continuous">'
        f'<parent link="base"/><child link="tyre"/><axis xyz="{axis}"/></joint></robot>')


def collada(points, meter: float) -> str:
    values = " ".join(f"{v!r}" for p in points for v in p)
    return ('<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/'
            f'COLLADASchema" version="1.4.1"><asset><unit meter="{meter}"/></asset>'
            '<library_geometries><geometry id="g"><mesh><source id="pos"><float_array '
            f'id="pos-array" count="{3 * len(points)}">{values}</float_array></source>'
            '<vertices id="v"><input semantic="POSITION" source="#pos"/></vertices></mesh>'
            '</geometry></library_geometries></COLLADA>')


@pytest.mark.parametrize("name", ["tyre.stl", "tyre.obj"])
def test_a_mesh_tyre_gives_its_radius_width_and_centre(tmp_path, name):
    path = tmp_path / name
    own_robot.wheel_mesh(path)
    size = wheel_size(wheel_urdf(f'<mesh filename="{path}"/>'), "wheel_joint")
    tol = 1e-8 if name.endswith(".stl") else 1e-15   # an STL holds 32-bit floats
    assert size.radius == pytest.approx(R, abs=tol) and size.width == pytest.approx(W, abs=tol)
    assert np.allclose(size.centre, 0.0, atol=tol) and size.source == f"collision mesh {name}"


def test_ascii_stl_collada_in_millimetres_scale_and_origin(tmp_path):
    own_robot.wheel_mesh(tmp_path / "tyre.obj")
    points = mesh_vertices(tmp_path / "tyre.obj")
    stl = "solid t\n" + "".join(
        "facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in
                                                      points[k:k + 3])
        + "endloop\nendfacet\n" for k in range(0, len(points), 3)) + "endsolid t\n"
    (tmp_path / "ascii.stl").write_text(stl)
    assert np.allclose(mesh_vertices(tmp_path / "ascii.stl"), points)
    # the tyre drawn in millimetres, its axis along its own x; the URDF turns it onto the
    # spin axis (z) and puts its centre 0.02 m along it
    mm = [(1000.0 * z, 1000.0 * x, 1000.0 * y) for x, y, z in points]
    (tmp_path / "tyre.dae").write_text(collada(mm, 0.001))
    assert np.allclose(mesh_vertices(tmp_path / "tyre.dae"), [(z, x, y) for x, y, z in points])
    origin = '<origin xyz="0 0 0.02" rpy="0 1.5707963267948966 0"/>'
    size = wheel_size(wheel_urdf(f'<mesh filename="{tmp_path / "tyre.dae"}"/>', origin),
                      "wheel_joint")
    assert size.radius == pytest.approx(R, abs=1e-12) and size.width == pytest.approx(W)
    assert np.allclose(size.centre, (0.0, 0.0, 0.02), atol=1e-12)
    # the same mesh in metres, scaled
    (tmp_path / "tyre_m.dae").write_text(collada(mm, 1.0))
    scaled = wheel_size(wheel_urdf(f'<mesh filename="{tmp_path / "tyre_m.dae"}" '
                                   'scale="0.001 0.001 0.001"/>', origin), "wheel_joint")
    assert scaled.radius == pytest.approx(R, abs=1e-12)


def test_round_shapes_are_exact_and_a_visual_stands_in_for_a_missing_collision():
    turned = '<origin rpy="1.5707963267948966 0 0"/>'   # the cylinder's z onto -y
    size = wheel_size(wheel_urdf(f'<cylinder radius="{R}" length="{W}"/>', turned,
                                 axis="0 1 0"), "wheel_joint")
    assert size.radius == pytest.approx(R, abs=1e-15) and size.width == pytest.approx(W)
    sphere = wheel_size(wheel_urdf(f'<sphere radius="{R}"/>'), "wheel_joint")
    assert (sphere.radius, sphere.width) == (R, 2 * R)
    capsule = wheel_size(wheel_urdf(f'<capsule radius="{R}" length="{W}"/>'), "wheel_joint")
    assert capsule.radius == R and capsule.width == pytest.approx(W + 2 * R)
    visual = wheel_size(wheel_urdf(f'<cylinder radius="{R}" length="{W}"/>', tag="visual"),
                        "wheel_joint")
    assert visual.radius == pytest.approx(R, abs=1e-15) and visual.source == "visual cylinder"


def test_a_wheel_without_a_readable_shape_is_one_error_naming_it(tmp_path):
    root = ET.fromstring('<robot name="r"><link name="base"/><link name="tyre"/>'
                         '<joint name="wheel_joint" type="continuous"><parent link="base"/>'
                         '<child link="tyre"/></joint></robot>')
    with pytest.raises(WheelError, match=r"the wheel of 'wheel_joint' \(link 'tyre'\) has no "
                                         r"collision or visual shape"):
        wheel_size(root, "wheel_joint")
    with pytest.raises(WheelError, match=r"its mesh 'package://nowhere/t\.stl' is not found"):
        wheel_size(wheel_urdf('<mesh filename="package://nowhere/t.stl"/>'), "wheel_joint")
    (tmp_path / "t.ply").write_text("ply\n")
    with pytest.raises(WheelError, match="not an STL, OBJ or COLLADA"):
        wheel_size(wheel_urdf(f'<mesh filename="{tmp_path / "t.ply"}"/>'), "wheel_joint")
    with pytest.raises(WheelError, match="wheel joint 'nope' is not in the URDF"):
        wheel_size(root, "nope")


def test_the_sim_rolls_a_mesh_wheel_on_a_cylinder_of_its_size(tmp_path):
    from mm_sim_bridge.description import with_wheel_cylinders

    own_robot.wheel_mesh(tmp_path / "tyre.stl")
    text = own_robot.urdf(wheel="mesh", mesh=str(tmp_path / "tyre.stl"))
    joints = own_robot.LEFT + own_robot.RIGHT
    out, lines = with_wheel_cylinders(text, joints)
    assert len(lines) == 4 and "collision mesh tyre.stl simulated as a cylinder of radius " \
        "0.1000 m, width 0.0600 m" in lines[0]
    root = ET.fromstring(out)
    for joint in joints:
        size = wheel_size(root, joint)
        assert size.source == "collision cylinder"
        assert size.radius == pytest.approx(R, abs=1e-8) and size.width == pytest.approx(W)
    round_wheels = own_robot.urdf(wheel="cylinder")
    assert with_wheel_cylinders(round_wheels, joints) == (round_wheels, [])


def test_the_cylinder_turns_onto_any_spin_axis():
    from mm_sim_bridge.description import with_wheel_cylinders

    for axis in ("1 0 0", "0 1 0", "0 -1 0", "0.6 0.8 0", "0 0 1"):
        text = ET.tostring(wheel_urdf(f'<box size="{2 * R} {2 * R} {2 * R}"/>', axis=axis),
                           encoding="unicode")
        out, _ = with_wheel_cylinders(text, ["wheel_joint"])
        origin = ET.fromstring(out).find("link[@name='tyre']/collision/origin")
        r, p, y = (float(v) for v in origin.get("rpy").split())
        z = (math.sin(p) * math.cos(y), math.sin(p) * math.sin(y), math.cos(p))
        a = np.array([float(v) for v in axis.split()])
        assert np.allclose(z, a / np.linalg.norm(a), atol=1e-12), axis


def test_the_stability_model_stands_a_mesh_wheeled_robot_on_the_same_contacts(tmp_path):
    from smc_platform_controller.stability import StabilityModel

    own_robot.wheel_mesh(tmp_path / "tyre.obj")
    wheels = list(own_robot.LEFT + own_robot.RIGHT)
    cylinders = StabilityModel(own_robot.urdf(wheel="cylinder", caster=True), "base_link",
                               wheels, [own_robot.CASTER])
    meshes = StabilityModel(own_robot.urdf(wheel="visual", caster=True,
                                           mesh=str(tmp_path / "tyre.obj")),
                            "base_link", wheels, [own_robot.CASTER])
    assert np.allclose(meshes.contacts, cylinders.contacts, atol=1e-12)
    assert np.allclose(meshes.polygon, cylinders.polygon, atol=1e-12)
