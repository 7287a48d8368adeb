"""The simulator with a robot of the user's own, from a URDF file and the parameters naming
its parts (tests/own_robot.py: a four-wheel skid-steer base whose base_link is not the root,
right wheels spinning the other way, a 2-DOF arm), in-process: its geometry is read from the
file, it drives as commanded, closes the loop with both controllers (the arm's model from the
sim's URDF), and every wrong description is one clear error at start."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import own_robot
import pytest
from geometry_msgs.msg import Twist
from inprocess import InProcessLoop, TestableNode
from sensor_msgs.msg import JointState
from sim_helpers import assert_gravity_torques_match, t_of
from std_msgs.msg import String

from mm_bringup import scenario
from mm_interfaces.msg import SlidingModeState
from mm_sim_bridge.sim_node import SimNode

CUBE_OBJ = "\n".join(
    [f"v {x} {y} {z}" for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (0.0, 0.3)]
    + ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]) + "\n"


def _with_meshes(urdf: str, link_shapes: dict[str, str]) -> str:
    """``urdf`` with a mesh collision and visual on each named link."""
    for link, uri in link_shapes.items():
        shape = f'<geometry><mesh filename="{uri}"/></geometry>'
        urdf = _modified(urdf, f'<link name="{link}">', f'<link name="{link}"><visual>{shape}'
                         f'</visual><collision>{shape}</collision>')
    return urdf


@pytest.fixture(scope="module")
def urdf_file(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("own_robot") / "skid_steer_arm.urdf"
    path.write_text(own_robot.urdf())
    return str(path)


@pytest.fixture(scope="module", params=["sphere", "cylinder", "mesh", "visual"])
def wheel_urdf(tmp_path_factory, request) -> str:
    """The robot with sphere wheels, and built as real robots' URDFs are: cylinder wheels, a
    sphere caster, the arm's links with mesh shapes beside the file (relative paths); and as
    vendors describe theirs: the tyres as an STL mesh collision (``mesh``), or as an OBJ mesh
    visual with no collision at all (``visual``), beside the file."""
    folder = tmp_path_factory.mktemp("own_robot")
    path = folder / f"skid_steer_arm_{request.param}.urdf"
    mesh = ""
    if request.param in ("mesh", "visual"):
        mesh = own_robot.wheel_mesh(folder / ("tyre.stl" if request.param == "mesh"
                                              else "tyre.obj"))
    text = own_robot.urdf(wheel=request.param, mesh=mesh)
    if request.param == "cylinder":
        text = own_robot.urdf(wheel="cylinder", caster=True)
        (folder / "meshes").mkdir()
        (folder / "meshes" / "link.obj").write_text(CUBE_OBJ)
        text = _with_meshes(text, {"arm_link_1": "meshes/link.obj",
                                   "arm_link_2": "meshes/link.obj"})
    path.write_text(text)
    return str(path)


def _twist(v: float, omega: float) -> Twist:
    msg = Twist()
    msg.linear.x, msg.angular.z = v, omega
    return msg


def test_the_geometry_and_the_joints_come_from_the_urdf(wheel_urdf):
    urdf_file = wheel_urdf
    n = TestableNode(SimNode, own_robot.sim_params(urdf_file))
    try:
        world = n.node.world
        # an STL's vertices are 32-bit floats: 0.1 is 0.1 within 1.5e-9 there
        tol = 1e-8 if "_mesh" in urdf_file else 1e-12
        assert world.body.wheel_radius == pytest.approx(own_robot.WHEEL_RADIUS, abs=tol)
        assert world.body.wheel_separation == pytest.approx(own_robot.TRACK, abs=1e-9)
        assert world.body.wheel_signs == [1.0, 1.0, -1.0, -1.0]
        assert world.urdf == Path(urdf_file).read_text()
        s = world.state()
        # base_link (not the root) stands at axle height, the wheels on the ground.
        assert s.position[2] == pytest.approx(own_robot.WHEEL_RADIUS, abs=2e-3)
        n.node.publish_state()
        js = n.decoded("/joint_states", JointState)[-1]
        assert list(js.name) == [*own_robot.LEFT, *own_robot.RIGHT, *own_robot.ARM]
    finally:
        n.close()


def test_a_skid_steer_base_drives_forward_and_turns_as_commanded(urdf_file):
    n = TestableNode(SimNode, own_robot.sim_params(urdf_file))
    try:
        world = n.node.world
        for k in range(2000):          # 2 s at 0.5 m/s
            if k % 100 == 0:
                n.feed("/cmd_vel", _twist(0.5, 0.0))
            assert n.node.advance() is None, n.log.lines
        x, y, yaw = world.state().pose
        assert 0.8 < x < 1.0 and abs(y) < 0.01 and abs(yaw) < 0.01, (x, y, yaw)
        twist = world.state().twist_body
        assert twist[0] == pytest.approx(0.5, abs=0.02)
        for k in range(2000):          # then 2 s of 0.5 rad/s on the spot
            if k % 100 == 0:
                n.feed("/cmd_vel", _twist(0.0, 0.5))
            assert n.node.advance() is None, n.log.lines
        x2, y2, yaw2 = world.state().pose
        print(f"skid steer: 2 s at 0.5 rad/s turned {yaw2 - yaw:.3f} rad, base moved "
              f"{math.dist((x, y), (x2, y2)):.3f} m")
        # (its stop from 0.5 m/s takes 6 cm; a skidding turn drifts a few more)
        assert 0.5 < yaw2 - yaw < 1.05 and math.dist((x, y), (x2, y2)) < 0.15
        assert world.tilt() < 0.05
    finally:
        n.close()


def test_both_controllers_close_the_loop_on_it_with_the_arm_model_from_its_urdf(wheel_urdf):
    """The platform on a circle of 2 m radius at 0.5 m/s from 0.3 m and 0.3 rad off (a
    skid-steer base turns by slipping: the paper's 1 rad/s circle asks too much of this one);
    the arm (model pinocchio, its URDF from the sim's /robot_description) on sinusoids from
    0.3 rad off."""
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode

    centre = [0.0, 0.6]
    urdf_file = wheel_urdf
    sim = TestableNode(SimNode, own_robot.sim_params(
        urdf_file, initial_arm=[c + 0.3 for c in centre], joint_damping=0.0,
        joint_coulomb=0.0))
    pf = TestableNode(PlatformControllerNode, scenario.platform_params(**{
        "initial_error": [0.3, 0.0, 0.3], "reference.v_r": 0.5, "reference.omega_r": 0.25}))
    arm = TestableNode(ArmControllerNode, {
        "model": "pinocchio", "joints": list(own_robot.ARM), "reference.type": "sine",
        "reference.setpoint": centre, "reference.amplitude": [0.2],
        "reference.frequency": [0.2]})
    nodes = [sim, pf, arm]
    try:
        arm.feed("/robot_description", String(data=sim.node.world.urdf))
        assert arm.log.count("model pinocchio: 2 joints, the URDF from /robot_description") == 1
        loop = InProcessLoop(*nodes, keep=("/arm_controller/state",
                                           "/platform_controller/state"))
        for _ in range(5000):
            assert loop.step() is None, sim.log.lines
        ok = SlidingModeState.STATUS_OK
        arm_e = [(t_of(m), m.error) for m in loop.decoded("/arm_controller/state", SlidingModeState)
                 if m.status == ok]
        pf_e = [m.error for m in loop.decoded("/platform_controller/state", SlidingModeState)
                if m.status == ok]
        assert arm_e[-1][0] == pytest.approx(5.0, abs=2e-3)
        late = np.abs([e for t, e in arm_e if t >= 2.0])
        first, last = np.abs(pf_e[0]), np.abs(pf_e[-1])
        print(f"own robot: arm max |e| after 2 s {late.max(axis=0)}, platform error "
              f"{first} -> {last}")
        assert len(arm_e[-1][1]) == 2 and late.max() < 1e-2
        # Converging, slower than the paper's base, to an offset that the last bits decide: a
        # skid-steer base turns by slipping its wheels sideways, and stick-slip leaves it
        # (xe, ye, the) = (1e-4..1.4e-3 m, 0.06..0.10 m, 0.042..0.094 rad) at 5 s, |e| 0.20..0.32
        # of the start's, over 18 runs with the start moved by 1e-9..1e-7 and 40..100 solver
        # iterations (scripts/perturbed-test.sh); cylinder wheels (implicit shapes) with a
        # frictionless caster carrying part of the weight ye 0.118..0.123 m, the 0.113..0.118
        # rad (|e| 0.39..0.40 of the start's) over 6 such runs. In the slipping runs still
        # falling at the end, in the sticking ones not. Asserted: the along-track error gone
        # and the whole error halved, with a margin over the worst run.
        assert last[0] < 5e-3
        assert np.linalg.norm(last) < 0.5 * np.linalg.norm(first)
        for n in nodes:
            assert not [line for level, line in n.log.lines if level == "error"], n.log.lines
    finally:
        for n in nodes:
            n.close()




def _modified(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


CASES = {
    "file missing": ({"urdf_file": "/nonexistent/robot.urdf"},
                     "urdf_file '/nonexistent/robot.urdf' cannot be read: No such file"),
    "not a URDF": ({"urdf_file": "", "robot_description": "<robot"}, "the URDF does not load"),
    "two URDFs": ({"robot_description": "<robot/>"}, "urdf_file and robot_description are "
                                                     "both set"),
    "no wheels": ({"left_wheel_joints": []}, "needs left_wheel_joints"),
    "no arm": ({"arm_joints": []}, "needs arm_joints"),
    "absent joint": ({"arm_joints": ["arm_yaw", "elbow"]}, "not in the URDF: elbow"),
    "absent link": ({"caster_links": ["caster"]}, "not in the URDF: caster"),
    "fixed joint": ({"arm_joints": ["arm_yaw", "base_joint"]},
                    "fixed joints cannot be driven: base_joint"),
    "moving base": ({"base_link": "arm_link_1"}, "base_link 'arm_link_1' moves relative to "
                                                 "the root link 'chassis'"),
    "sides swapped": ({"left_wheel_joints": list(own_robot.RIGHT),
                       "right_wheel_joints": list(own_robot.LEFT)},
                      "left_wheel_joints are not on the left of right_wheel_joints"),
    "named twice": ({"arm_joints": ["arm_yaw", "front_left_wheel_joint"]},
                    "named more than once in left_wheel_joints, right_wheel_joints and "
                    "arm_joints: front_left_wheel_joint"),
    "payload nowhere": ({"payload": 1.0}, "payload needs payload_link"),
    "initial arm": ({"initial_arm": [0.0, 0.0, 0.0]}, "initial_arm has 3 elements for 2"),
    "massless root": (("<mass value=\"30\"/>", "<mass value=\"0\"/>"),
                      "the root link 'chassis' has no mass"),
    "shapeless wheel": (('<collision><geometry><sphere radius="0.1"/></geometry></collision>'
                         '</link><joint name="front_left', '</link><joint name="front_left'),
                        "the wheel of 'front_left_wheel_joint' (link 'front_left_wheel') has "
                        "no collision or visual shape"),
    "wheel axis": (('rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>',
                    'rpy="-1.5707963267948966 0 0"/><axis xyz="1 0 0"/>'),
                   "does not spin about base_link's y axis"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_wrong_description_is_one_clear_error_at_start(urdf_file, tmp_path, case):
    change, message = CASES[case]
    params = own_robot.sim_params(urdf_file)
    if isinstance(change, tuple):   # an edit of the URDF text
        path = tmp_path / "edited.urdf"
        path.write_text(_modified(own_robot.urdf(), *change))
        params["urdf_file"] = str(path)
    else:
        params.update(change)
    with pytest.raises(ValueError) as error:
        TestableNode(SimNode, params)
    assert message in str(error.value)


@pytest.mark.parametrize(("params", "message"), [
    ({"left_wheel_joints": ["w"]}, "left_wheel_joints: these name the parts of a robot from "
                                   "urdf_file or robot_description"),
    ({"arm_joints": ["arm_joint_1", "arm_joint_2"]}, "arm_joints must be a permutation of"),
])
def test_the_shipped_robots_names_are_their_own(params, message):
    with pytest.raises(ValueError) as error:
        TestableNode(SimNode, params)
    assert message in str(error.value)


def test_a_shipped_robots_arm_joints_in_another_order_reorder_states_and_commands():
    from std_msgs.msg import Float64MultiArray

    order = ["arm_joint_3", "arm_joint_1", "arm_joint_2"]
    n = TestableNode(SimNode, {"arm_joints": order, "fixed_base": True, "arm_idle": "zero",
                               "joint_damping": 0.0, "joint_coulomb": 0.0})
    try:
        n.node.publish_state()
        assert list(n.decoded("/joint_states", JointState)[-1].name)[2:] == order
        n.feed("/effort_controller/commands", Float64MultiArray(data=[0.0, 5.0, 0.0]))
        for _ in range(100):
            n.node.advance()
        q = n.node.world.arm_positions()      # in `order`: joint 1 (yaw) alone turned
        assert q[1] > 1e-3 and abs(q[0]) < 1e-6 and abs(q[2]) < 1e-6, q   # 1e-11 drift here
    finally:
        n.close()


def test_the_sim_publishes_the_urdf_as_given_and_simulates_massless_links_as_massless(
        tmp_path):
    """A link without <inertial> is massless to URDF readers (Pinocchio: the arm
    controller's model); PyBullet alone would give it 1 kg. The payload stays unknown: the
    published URDF is the file as given."""
    from smc_arm_controller.dynamics import PinocchioModel

    text = _modified(own_robot.urdf(), "</robot>",
                     '<link name="tool"/><joint name="tool_joint" type="fixed">'
                     '<parent link="arm_link_2"/><child link="tool"/>'
                     '<origin xyz="0.3 0 0.4"/></joint></robot>')
    path = tmp_path / "with_tool.urdf"
    path.write_text(text)
    n = TestableNode(SimNode, own_robot.sim_params(str(path), fixed_base=True, payload=2.0,
                                                   payload_link="arm_link_2"))
    try:
        world = n.node.world
        assert world.urdf == text
        assert (_masses(world.urdf, "arm_link_2"), _masses(world.loaded_urdf, "arm_link_2")) \
            == ("1.5", "3.5")
        # The payload sits on the pitch axis (arm_link_2's origin): no torque of its own;
        # a 1 kg tool (PyBullet's default for a bare link) would add up to 4 N m.
        assert_gravity_torques_match(world, PinocchioModel(text, own_robot.ARM), seed=3)
    finally:
        n.close()


def _masses(urdf: str, link: str) -> str:
    import xml.etree.ElementTree as ET

    element = next(e for e in ET.fromstring(urdf).iter("link") if e.get("name") == link)
    return element.find("inertial").find("mass").get("value")


def test_a_node_that_fails_to_build_is_destroyed_before_its_error_goes_on():
    """Not left to the garbage collector (which may destroy it after its context is shut
    down: a Fast DDS participant teardown then waited forever once)."""
    import rclpy
    from rclpy.parameter import Parameter

    from smc_arm_controller.node import ArmControllerNode

    context = rclpy.Context()
    rclpy.init(context=context)
    watcher = rclpy.create_node("watcher", context=context)
    try:
        for cls, name, bad in ((SimNode, "sim", Parameter("urdf_file", value="/no/a.urdf")),
                               (ArmControllerNode, "arm_controller",
                                Parameter("torque_limits", value=[1.0, 2.0]))):
            with pytest.raises(ValueError) as error:
                cls(context=context, parameter_overrides=[bad])
            assert error.value is not None   # the traceback (and the half-built node) alive
            assert name not in watcher.get_node_names(), watcher.get_node_names()
    finally:
        watcher.destroy_node()
        rclpy.shutdown(context=context)


def test_meshes_by_relative_path_file_uri_and_package_uri_load_and_a_missing_one_is_named(
        tmp_path, monkeypatch):
    """A URDF as real robots bring it: meshes beside it (relative paths), by file:// and by
    package:// (the ament index); one that is not there is named once and its link
    simulates from its <inertial>. The arm controller builds its model from the same URDF."""
    from smc_arm_controller.dynamics import PinocchioModel
    from smc_arm_controller.node import ArmControllerNode

    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "link.obj").write_text(CUBE_OBJ)
    share = tmp_path / "share" / "my_robot_description"
    (share / "meshes").mkdir(parents=True)
    (share / "meshes" / "link.obj").write_text(CUBE_OBJ)
    monkeypatch.setattr("mm_description.wheels.package_share",
                        lambda name: share if name == "my_robot_description" else None)
    text = _with_meshes(own_robot.urdf(wheel="cylinder"), {
        "arm_link_1": "meshes/link.obj",
        "arm_link_2": "package://my_robot_description/meshes/link.obj",
        "chassis": "file://" + str(tmp_path / "meshes" / "link.obj"),
        "rear_left_wheel": "package://nowhere/meshes/wheel.stl"})
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    n = TestableNode(SimNode, own_robot.sim_params(str(path), fixed_base=True))
    try:
        world = n.node.world
        assert world.urdf == text                      # published as given
        assert world.missing_meshes == ["rear_left_wheel: package://nowhere/meshes/wheel.stl"]
        assert world.warnings == [   # the node logs each at start
            "meshes not found, left out (those links simulate from their <inertial>): "
            "rear_left_wheel: package://nowhere/meshes/wheel.stl"]
        import pybullet as pb
        shapes = pb.getCollisionShapeData(world.robot, world.link_index["arm_link_2"],
                                          physicsClientId=world.client)
        assert [s[2] for s in shapes] == [pb.GEOM_MESH]   # the package:// mesh loaded
        assert_gravity_torques_match(world, PinocchioModel(text, own_robot.ARM), seed=4)
        arm = TestableNode(ArmControllerNode, {"model": "pinocchio", "robot_description": text,
                                               "joints": list(own_robot.ARM)})
        assert arm.node.model.n == 2 and not arm.node.model.no_coupling   # and its base
        arm.close()
    finally:
        n.close()


def test_mesh_uris_resolve_as_ros_tools_resolve_them(tmp_path):
    from mm_sim_bridge.description import mesh_path

    def share(name: str):
        return tmp_path / name if name == "pkg" else None

    assert mesh_path("package://pkg/m/a.stl", None, share) == tmp_path / "pkg" / "m" / "a.stl"
    assert mesh_path("package://other/a.stl", None, share) is None
    assert mesh_path("file:///abs/a.dae", None, share) == Path("/abs/a.dae")
    assert mesh_path("/abs/a.obj", None, share) == Path("/abs/a.obj")
    assert mesh_path("m/a.obj", tmp_path, share) == tmp_path / "m" / "a.obj"
    assert mesh_path("m/a.obj", None, share) is None   # robot_description text: no directory


def test_capsule_wheels_give_their_radius_too(tmp_path):
    path = tmp_path / "capsules.urdf"
    path.write_text(own_robot.urdf(wheel="capsule"))
    n = TestableNode(SimNode, own_robot.sim_params(str(path), fixed_base=True))
    try:
        assert n.node.world.body.wheel_radius == pytest.approx(own_robot.WHEEL_RADIUS, abs=1e-12)
    finally:
        n.close()
