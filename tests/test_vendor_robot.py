"""#37: a robot described as vendors describe theirs (tests/vendor_robot.py) loads unmodified:
its meshes by ``package://`` through the ament index, its casters found inside the base's
collision mesh, its massless root accepted, its torso, head and fingers held and published,
the same contacts in the simulator and in the stability model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import vendor_robot as vr

from mm_description.contacts import ground_contacts, rest_positions
from mm_sim_bridge.body import RobotBuildError
from mm_sim_bridge.robot_config import robot_from_params
from mm_sim_bridge.sim_params import SIM_SPECS
from mm_sim_bridge.world import World, WorldConfig
from smc_platform_controller.stability import StabilityModel

WHEELS = [*vr.LEFT, *vr.RIGHT]


def _world(path: Path, sim_extra: dict | None = None, **config) -> World:
    values = {s.name: s.default for s in SIM_SPECS}
    values.update(vr.sim_params(path, **(sim_extra or {})))
    spec, text = robot_from_params(values)
    return World(WorldConfig(robot=spec, urdf=text, urdf_dir=str(path.parent), **config))


def _drive(world: World, circle_steps: int) -> tuple[float, tuple, float]:
    """Open loop, the arm held: 0.3 s at rest, 1 s at 0.5 m/s, then ``circle_steps`` ms on
    the circle of 0.5 m/s and 0.5 rad/s: the speed on the straight, the body twist at the
    end and the largest tilt on the circle."""
    hold = np.zeros(len(vr.ARM))
    for _ in range(300):
        world.step(world.hold_torque(hold))
    world.set_wheels(0.5, 0.0)
    for _ in range(1000):
        world.step(world.hold_torque(hold))
    straight = world.state().twist_body[0]
    world.set_wheels(0.5, 0.5)
    tilt = 0.0
    for _ in range(circle_steps):
        world.step(world.hold_torque(hold))
        tilt = max(tilt, world.tilt())
    return straight, world.state().twist_body, tilt


def _normal_forces(world: World) -> dict[str, float]:
    names = {v: k for k, v in world.link_index.items()}
    out: dict[str, float] = {}
    for c in pb.getContactPoints(world.robot, world.ground, physicsClientId=world.client):
        name = names[c[3]].split("__contact_")[0]
        out[name] = out.get(name, 0.0) + c[9]
    return out


def test_the_casters_inside_the_base_mesh_are_found_and_carry_what_the_model_says(vendor):
    """(G1-G3): no caster link, yet the base's four caster feet are its supports; the
    wheels carry 36 % each at rest (rigid wheels, sprung supports), in the model and in the
    simulator (measured 39 % and 32 %: its contact solver splits the two wheels' share
    unevenly, their sum 71.7 % against 72.5 %)."""
    text = vendor.read_text()
    c = ground_contacts(text, "base_link", WHEELS)
    assert c.found and list(c.supports) == ["base_link"]
    feet = sorted((round(x, 6), round(y, 6)) for x, y, _ in c.supports["base_link"])
    assert feet == sorted(vr.CASTERS)
    assert c.loads == pytest.approx((0.3627, 0.3627), abs=2e-3)
    assert c.mass == pytest.approx(101.7)
    world = _world(vendor)
    try:
        hold = np.zeros(len(vr.ARM))
        for _ in range(1000):
            world.step(world.hold_torque(hold))
        forces = _normal_forces(world)
        weight = c.mass * 9.8
        wheels = sum(forces.get(n.removesuffix("_joint") + "_link", 0.0) for n in WHEELS)
        assert wheels / weight == pytest.approx(sum(c.loads), abs=0.03)
        assert min(forces.get(n.removesuffix("_joint") + "_link", 0.0) for n in WHEELS) \
            > 0.25 * weight
        assert world.tilt() < 0.005
        assert np.abs(world.arm_positions()).max() < 1e-3
        lines = [t for _, t in world.notes]
        assert any("supports (found in the collision geometry): base_link (4 points" in t
                   for t in lines), lines
        assert any("wheels: radius 0.0760 m, separation 0.3600 m" in t for t in lines)
    finally:
        world.close()


def test_the_stability_model_reads_the_same_contacts_from_the_topic_urdf(vendor):
    """The platform controller's model from the URDF as published (package:// meshes):
    the caster rectangle is its support polygon, the wheels inside it."""
    m = StabilityModel(vendor.read_text(), "base_link", WHEELS, [])
    xs, ys = m.polygon[:, 0], m.polygon[:, 1]
    assert sorted(set(np.round(xs, 6))) == [-0.17, 0.17]
    assert sorted(set(np.round(ys, 6))) == [-0.2, 0.2]
    margins = m.margins({})
    assert margins.distance["front"] == pytest.approx(0.17 - margins.com[0], abs=1e-6)
    # naming the base link as the caster gives the same polygon
    named = StabilityModel(vendor.read_text(), "base_link", WHEELS, ["base_link"])
    assert np.allclose(named.polygon, m.polygon)


def test_the_drive_reads_each_wheels_rim_as_the_simulator_rolls_it(vendor):
    """(G4) the platform's model of the drive (its S9 anchor) and the simulator agree on
    each mesh wheel's radius, spin sign and the separation, also with one wheel's axis
    flipped in the URDF."""
    text = vendor.read_text()
    flipped = vendor.with_name("flipped.urdf")
    joint = text.index('<joint name="l_wheel_joint"')
    end = text.index("</joint>", joint)
    flipped.write_text(text[:joint] + text[joint:end].replace('xyz="0 1 0"', 'xyz="0 -1 0"')
                       + text[end:])
    for path, signs in ((vendor, (1.0, 1.0)), (flipped, (-1.0, 1.0))):
        drive = StabilityModel(path.read_text(), "base_link", WHEELS, []).drive
        world = _world(path)
        try:
            b = world.body
            assert tuple(b.wheel_signs) == signs
            # (PyBullet's frames in single precision)
            assert drive.rims == pytest.approx([s * b.wheel_radius for s in signs], abs=1e-6)
            assert drive.separation == pytest.approx(b.wheel_separation, abs=1e-6)
            assert drive.left == (True, False)
        finally:
            world.close()


def _gravity_by_matrices(world: World) -> np.ndarray:
    """The arm's gravity torques by the formula of :meth:`StateReader.gravity_torque`, in
    numpy arrays (``np.cross`` and ``sum`` of vectors, as it was written first)."""
    r = world.reader
    links = r._moved
    states = dict(zip(links, pb.getLinkStates(world.robot, links, computeForwardKinematics=True,
                                              physicsClientId=world.client), strict=True))
    tau = np.zeros(len(world.arm_ids))
    for i, j in enumerate(world.arm_ids):
        p_j = np.array(states[j][4])
        a_j = np.array(pb.getMatrixFromQuaternion(states[j][5])).reshape(3, 3) @ r._axis[j]
        if r._prismatic[j]:
            tau[i] = -a_j @ sum((r._mass[k] * r._g for k in r._subtree[j]), np.zeros(3))
        else:
            tau[i] = -a_j @ sum((np.cross(np.array(states[k][0]) - p_j, r._mass[k] * r._g)
                                 for k in r._subtree[j]), np.zeros(3))
    return tau


def test_the_hold_modes_gravity_torque_is_the_matrix_formula_bit_for_bit(vendor):
    """The sim's hold computes the arm's gravity torques at every step in plain floats (a
    7-joint arm's 49 cross products in numpy took 2.9 ms a step, 0.15 ms now): the same
    bits as the matrix formula, the torso lift (prismatic) taken as an arm joint too, the
    base moving and the arm swinging."""
    world = _world(vendor, {"arm_joints": [vr.TORSO, *vr.ARM]})
    try:
        rng = np.random.default_rng(5)
        world.set_wheels(0.5, 0.5)
        for _ in range(100):
            world.step(rng.normal(0.0, 10.0, len(world.arm_ids)))
            assert world.reader.gravity_torque().tobytes() == \
                _gravity_by_matrices(world).tobytes()
        assert world.reader._prismatic[world.arm_ids[0]]
    finally:
        world.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0.0, 1e-9])
def test_the_vendor_robot_drives_on_its_found_casters(vendor, seed):
    """Open loop: 0.5 m/s, then a circle at 0.5 rad/s: the base follows (the issue's fourth
    trial stood still with its wheels spinning) and stays level; with the start perturbed by
    1e-9 m the same within the margins (measured both ways: 0.49999 m/s; on the circle
    0.4905 m/s and 0.50002 rad/s; tilt at most 0.0021 rad)."""
    world = _world(vendor, initial_pose=(seed, 0.0, 0.0))
    try:
        straight, twist, tilt = _drive(world, 2000)
        assert straight == pytest.approx(0.5, abs=0.02)
        assert twist[0] == pytest.approx(0.5, abs=0.02)
        assert twist[5] == pytest.approx(0.5, abs=0.03)
        assert tilt < 0.02   # the largest over the circle (World.max_tilt is the sim node's)
    finally:
        world.close()


@pytest.mark.slow
def test_casters_added_by_hand_beside_the_mesh_feet_roll(vendor):
    """The issue's fourth trial: sphere casters added under the feet, level with the wheels,
    and named. The base's hull touches the ground at its feet too: before, it was no
    support (only the named ones were), kept its friction and held the base still while the
    wheels spun. Now both nodes name it in one warning and take it as a support too; the
    base follows 0.5 m/s and the circle (measured 0.50009 m/s; 0.4914 m/s and 0.4967 rad/s)."""
    text, casters = vr.with_sphere_casters(vendor.read_text())
    vendor.write_text(text)
    model = StabilityModel(text, "base_link", WHEELS, casters)
    assert model.found.unnamed == ("base_link",)
    world = _world(vendor, {"caster_links": casters})
    try:
        warnings = [t for level, t in world.notes if level == "warning"]
        assert sum("'base_link' touches the ground at rest (4 points)" in t
                   for t in warnings) == 1
        assert model.found.unnamed_lines() == [t for t in warnings if "touches" in t]
        straight, twist, _ = _drive(world, 1500)
        assert straight == pytest.approx(0.5, abs=0.02)
        assert twist[0] == pytest.approx(0.5, abs=0.03)
        assert twist[5] == pytest.approx(0.5, abs=0.03)
    finally:
        world.close()


def test_the_other_joints_are_held_and_published(vendor):
    """Torso, head and fingers: held by position motors at ``initial_positions`` (else the
    URDF's zero within its limits), published with the wheels and the arm."""
    world = _world(vendor, initial_positions={vr.TORSO: 0.2, "head_tilt_joint": 0.3})
    try:
        assert world.joint_names == (*WHEELS, *vr.ARM, *vr.OTHERS)
        hold = np.zeros(len(vr.ARM))
        for _ in range(1000):
            world.step(world.hold_torque(hold))
        q = dict(zip(world.joint_names, world.state().q, strict=True))
        assert q[vr.TORSO] == pytest.approx(0.2, abs=2e-3)
        assert q["head_tilt_joint"] == pytest.approx(0.3, abs=1e-2)
        assert abs(q["head_pan_joint"]) < 1e-2 and abs(q["l_gripper_finger_joint"]) < 2e-3
        assert any("held at their positions: torso_lift_joint 0.2" in t for _, t in world.notes)
    finally:
        world.close()
    with pytest.raises(ValueError, match="initial_positions names nosuch_joint: not a joint"):
        _world(vendor, initial_positions={"nosuch_joint": 0.1})


def test_rest_positions_clamp_to_the_limits(vendor):
    import xml.etree.ElementTree as ET

    rest = rest_positions(ET.fromstring(vendor.read_text()), {vr.TORSO: 1.0,
                                                              "head_pan_joint": -3.0})
    assert rest[vr.TORSO] == 0.35 and rest["head_pan_joint"] == -1.57
    assert rest["l_wheel_joint"] == 0.0


def test_a_wheel_in_the_air_is_named(tmp_path, monkeypatch):
    """Wheels 5 mm above the caster feet: the model gives them nothing at rest and says so
    (one warning per wheel); the sim logs it as a warning."""
    path = vr.install(tmp_path, wheel_lift=0.005)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    c = ground_contacts(path.read_text(), "base_link", WHEELS)
    lines = c.light_wheels(WHEELS)
    assert len(lines) == 2 and "'l_wheel_joint' carries 0.0 %" in lines[0]
    world = _world(path)
    try:
        assert sum(level == "warning" and "hardly touches" in t
                   for level, t in world.notes) == 2
    finally:
        world.close()


def test_a_massless_root_with_nothing_fixed_below_is_still_refused(tmp_path):
    """The KDL root is accepted because base_link (70 kg) is fixed to it; a massless root
    with only moving children stays refused (PyBullet would weld it to the world)."""
    text = vr.urdf().replace('type="fixed"><parent link="base_footprint"/>',
                             'type="prismatic"><parent link="base_footprint"/>', 1)
    text = text.replace('<child link="base_link"/><origin xyz="0 0 0.076" rpy="0 0 0"/>',
                        '<child link="base_link"/><origin xyz="0 0 0.076" rpy="0 0 0"/>'
                        '<axis xyz="0 0 1"/><limit lower="0" upper="0" effort="1" '
                        'velocity="1"/>', 1)
    vr.write_meshes(tmp_path)
    path = tmp_path / "rootless.urdf"
    path.write_text(text)
    with pytest.raises(RobotBuildError, match="has no mass, nor any link fixed to it"):
        _world(path)


def test_the_arm_controller_takes_the_torso_where_measured(make_node):
    """The arm controller on the vendor robot's URDF (from /robot_description): a joint state
    with the torso lifted 0.2 m and the fingers open locks its model's chain there; the head
    and the wheels are no part of the arm's model."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from smc_arm_controller.node import ArmControllerNode

    n = make_node(ArmControllerNode, **vr.arm_params(**{"rejoin.gap": 0.0}))
    n.feed("/robot_description", String(data=vr.urdf("/nowhere")))
    names = [*WHEELS, *vr.ARM, *vr.OTHERS]
    position = [3.0, -2.0, *[0.0] * len(vr.ARM), 0.2, 0.5, 0.1, 0.04, 0.04]
    msg = JointState(name=names, position=position, velocity=[0.0] * len(names),
                     effort=[0.0] * len(names))
    msg.header.stamp.sec = 1
    n.feed("/joint_states", msg)
    model = n.node.model
    assert model.locked == {vr.TORSO: 0.2, "l_gripper_finger_joint": 0.04,
                            "r_gripper_finger_joint": 0.04}
