"""The robot as data: the installed paper-robot URDF is the generator's output, and the
simulator's URDF edits (the payload's point mass) are exact."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from gen_urdf import iiwa_urdf, paper_urdf
from sim_helpers import assert_gravity_torques_match

from mm_description.robots import PAPER_ROBOT, urdf_path
from mm_sim_bridge.description import DescriptionError, with_point_mass


def test_the_installed_urdf_is_the_generators_output():
    assert urdf_path(PAPER_ROBOT).read_text() == paper_urdf()


def test_the_generator_checks_the_committed_files(tmp_path):
    import gen_urdf

    assert gen_urdf.main(check=True) == 0
    (tmp_path / PAPER_ROBOT.urdf).write_text("<robot/>")
    assert gen_urdf.main(check=True, urdf_dir=tmp_path) == 1
    assert gen_urdf.main(urdf_dir=tmp_path) == 0
    assert gen_urdf.main(check=True, urdf_dir=tmp_path) == 0
    assert (tmp_path / PAPER_ROBOT.urdf).read_text() == paper_urdf()


def test_every_name_of_the_spec_is_in_the_urdf():
    root = ET.fromstring(urdf_path(PAPER_ROBOT).read_text())
    joints = {j.get("name") for j in root.iter("joint")}
    links = {link.get("name") for link in root.iter("link")}
    assert set(PAPER_ROBOT.wheel_joints + PAPER_ROBOT.arm_joints) <= joints
    assert {PAPER_ROBOT.base_link, PAPER_ROBOT.payload_link, *PAPER_ROBOT.caster_links} <= links


def _inertial(urdf: str, link: str) -> tuple[float, np.ndarray, np.ndarray]:
    el = next(e for e in ET.fromstring(urdf).iter("link") if e.get("name") == link)
    inertial = el.find("inertial")
    c = np.array([float(v) for v in inertial.find("origin").get("xyz").split()])
    i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
    inertia = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                        [i["ixz"], i["iyz"], i["izz"]]])
    return float(inertial.find("mass").get("value")), c, inertia


def test_a_point_mass_merges_by_the_parallel_axis_theorem():
    urdf = ('<robot name="r"><link name="a"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/>'
            '<mass value="2"/><inertia ixx="0.3" ixy="0" ixz="0" iyy="0.2" iyz="0" '
            'izz="0.1"/></inertial></link></robot>')
    m, c, inertia = _inertial(with_point_mass(urdf, "a", 3.0), "a")
    assert m == 5.0
    np.testing.assert_allclose(c, [0.0, 0.0, 0.04], atol=1e-12)
    # About the new centre: each mass's offset along z adds m d^2 to ixx and iyy.
    shift = 2.0 * 0.06**2 + 3.0 * 0.04**2
    np.testing.assert_allclose(inertia, np.diag([0.3 + shift, 0.2 + shift, 0.1]), atol=1e-12)


def test_a_payload_on_a_massless_frame_is_a_point_mass_there():
    m, c, inertia = _inertial(with_point_mass(paper_urdf(), PAPER_ROBOT.payload_link, 2.0),
                              PAPER_ROBOT.payload_link)
    assert m == 2.0 and not c.any() and not inertia.any()


def test_bad_urdf_edits_say_what_is_wrong():
    with pytest.raises(DescriptionError, match="does not parse"):
        with_point_mass("<robot", "a", 1.0)
    with pytest.raises(DescriptionError, match="'nosuch' is not in the URDF"):
        with_point_mass(paper_urdf(), "nosuch", 1.0)


def test_the_installed_iiwa_urdf_is_the_generators_output_with_its_licence():
    from mm_description.robots import IIWA_ROBOT

    text = urdf_path(IIWA_ROBOT).read_text()
    assert text == iiwa_urdf()
    assert "Robert Krug & Todor Stoyanov" in text and "Redistribution and use" in text
    root = ET.fromstring(text)
    assert not list(root.iter("visual")) or all(
        v.find("geometry/mesh") is None for v in root.iter("visual"))   # no mesh files
    joints = {j.get("name") for j in root.iter("joint")}
    assert set(IIWA_ROBOT.arm_joints + IIWA_ROBOT.wheel_joints) <= joints


def test_the_iiwa_robot_in_the_simulator_matches_its_pinocchio_model():
    """The composed URDF loads in PyBullet on the platform (wheel geometry as the paper
    robot's) and the simulator's gravity torques equal Pinocchio's of the same file."""
    from mm_description.robots import IIWA_ROBOT
    from mm_sim_bridge.world import World, WorldConfig
    from smc_arm_controller.dynamics import PinocchioModel
    from smc_platform_controller.kinematics import GEOMETRY

    world = World(WorldConfig(robot=IIWA_ROBOT, fixed_base=True))
    try:
        assert world.body.wheel_radius == pytest.approx(GEOMETRY.rw)
        assert world.body.wheel_separation == pytest.approx(GEOMETRY.Ld)
        assert_gravity_torques_match(world, PinocchioModel(world.urdf, IIWA_ROBOT.arm_joints),
                                     seed=5)
    finally:
        world.close()
