"""#38 item 1: the transforms a bag carries (derived from its /robot_description,
/joint_states and /odom, :mod:`mm_bag.tf`) compose, from ``odom``, to every link's pose as
PyBullet has its URDF frame, for the paper robot and the iiwa, the base driving and the arm
moving; encoded as tf2_msgs/TFMessage without tf2_msgs (decoded here by mcap_ros2 from the
schema text alone)."""

from __future__ import annotations

import math

import pybullet as pb
import pytest
from geometry_msgs.msg import Twist
from inprocess import TestableNode
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from std_msgs.msg import Float64MultiArray

from mm_bag import tf
from mm_bag.writer import message_definition
from mm_bringup import scenario
from mm_description.tf_tree import Frame, link_poses
from mm_sim_bridge.sim_node import SimNode

#: Per robot: the sim's parameters and the torque on the arm's first joint once the sim's
#: hold is released (the arm turns and sags while the base drives its circle).
ROBOTS = {"paper": ({"initial_arm": [0.3, 0.5, -0.4]}, 5.0),
          "iiwa": (scenario.iiwa_sim_params(), 5.0)}


def decode_tf():
    schema = Schema(id=1, name=tf.TF_TYPE, encoding="ros2msg",
                    data=message_definition(tf.TF_TYPE).encode())
    return DecoderFactory().decoder_for("cdr", schema)


def frames_of(decoded) -> list[Frame]:
    return [Frame(t.header.frame_id, t.child_frame_id,
                  (t.transform.translation.x, t.transform.translation.y,
                   t.transform.translation.z),
                  (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                   t.transform.rotation.w)) for t in decoded.transforms]


def pybullet_frames(world) -> dict[str, tuple]:
    """Every link's URDF frame in the world (the odom frame), as PyBullet has it."""
    cid, robot = world.client, world.robot
    com = pb.getBasePositionAndOrientation(robot, physicsClientId=cid)
    dyn = pb.getDynamicsInfo(robot, -1, physicsClientId=cid)
    root = pb.getBodyInfo(robot, physicsClientId=cid)[0].decode()
    out = {root: pb.multiplyTransforms(*com, *pb.invertTransform(dyn[3], dyn[4]))}
    for j in range(pb.getNumJoints(robot, physicsClientId=cid)):
        name = pb.getJointInfo(robot, j, physicsClientId=cid)[12].decode()
        s = pb.getLinkState(robot, j, computeForwardKinematics=True, physicsClientId=cid)
        out[name] = (s[4], s[5])
    return out


def angle_between(q1, q2) -> float:
    """The rotation angle of ``q1^-1 q2`` (by atan2: acos of the dot product loses digits
    near zero)."""
    from mm_description.tf_tree import quat_multiply

    x, y, z, w = quat_multiply((-q1[0], -q1[1], -q1[2], q1[3]), q2)
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_the_bags_transforms_compose_to_pybullets_link_frames(robot):
    params, spin = ROBOTS[robot]
    compare_with_pybullet(robot, {**params, "robot": robot}, spin)


def test_a_vendor_robots_transforms_hang_from_its_root_not_base_link(tmp_path, monkeypatch):
    """The vendor-style robot: a massless base_footprint root over base_link, a torso, head
    and fingers held by the sim. Odometry's child frame is base_link, which hangs below the
    root by a fixed joint: the odometry's transform goes to the root (one parent per frame)."""
    import os

    import vendor_robot as vr

    path = vr.install(tmp_path)
    monkeypatch.setenv("AMENT_PREFIX_PATH",
                       f"{tmp_path}{os.pathsep}{os.environ.get('AMENT_PREFIX_PATH', '')}")
    parents = compare_with_pybullet("vendor", vr.sim_params(path), 2.0)
    assert parents["base_footprint"] == "odom" and parents["base_link"] == "base_footprint"


def compare_with_pybullet(robot: str, params: dict, spin: float) -> dict[str, str]:
    """Drive the sim in-process, compose its transforms (as a bag carries them) from odom at
    six states and compare with PyBullet's link frames; returns each frame's parent."""
    sim = TestableNode(SimNode, {**params, "lockstep_topics": []})
    try:
        world = sim.node.world
        deriver = tf.TfDeriver(world.urdf)
        decode = decode_tf()
        static = frames_of(decode(deriver.static(0)[0][1]))
        import xml.etree.ElementTree as ET

        described = {link.get("name") for link in ET.fromstring(world.urdf).iter("link")}
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = 0.5, 0.8
        worst, checked = (0.0, 0.0), 0
        for k in range(1500):
            sim.feed("/cmd_vel", cmd)
            if k >= 300:   # held where it starts, then its first joint driven (hold released)
                tau = [0.0] * len(world.arm_positions())
                tau[0] = spin
                sim.feed("/effort_controller/commands", Float64MultiArray(data=tau))
            sim.node.publish_state()
            if k % 250 == 249:
                moving = []
                for topic in ("/joint_states", "/odom"):
                    for name, data in deriver.take(topic, sim.out[topic][-1], k):
                        assert name == tf.TF
                        moving += frames_of(decode(data))
                poses = link_poses(static + moving, "odom")
                truth = {k: v for k, v in pybullet_frames(world).items()
                         if k in described}   # not the sim's own support spheres
                assert set(truth) == described, described - set(truth)
                assert set(truth) <= set(poses), set(truth) - set(poses)
                for link, (p, q) in truth.items():
                    mine = poses[link]
                    worst = (max(worst[0], math.dist(p, mine[0])),
                             max(worst[1], angle_between(q, mine[1])))
                checked += 1
            sim.out.clear()
            assert sim.node.advance() is None
        print(f"{robot}: {checked} states, {len(truth)} links: worst {worst[0]:.2e} m, "
              f"{worst[1]:.2e} rad")
        assert worst[0] < 1e-6 and worst[1] < 1e-6
        state = world.state()
        assert math.hypot(*state.pose[:2]) > 0.3   # the base drove
        parents = {}
        for f in static + moving:
            assert parents.setdefault(f.child, f.parent) == f.parent   # a tree
        return parents
    finally:
        sim.close()


def test_the_tf_schema_is_tf2_msgs_own_over_geometry_msgs():
    text = message_definition(tf.TF_TYPE)
    assert text.startswith("geometry_msgs/TransformStamped[] transforms\n")
    assert "MSG: geometry_msgs/TransformStamped" in text and "MSG: std_msgs/Header" in text


def test_the_tf_channels_type_hash_is_jazzys():
    from rosbags.typesys import Stores, get_typestore

    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01(tf.TF_TYPE) == tf.TF_TYPE_HASH


def test_mm_bag_tf_adds_the_transforms_and_the_urdf_to_a_bag_without_them(tmp_path, capsys):
    from mm_bag.reader import read_bag
    from mm_bag.writer import BagWriter, QosOffer, TopicInfo

    sim = TestableNode(SimNode, {"lockstep_topics": []})
    try:
        bag = tmp_path / "old.mcap"
        w = BagWriter(bag)
        w.add_topic(TopicInfo("/joint_states", "sensor_msgs/msg/JointState", [QosOffer()]))
        w.add_topic(TopicInfo("/odom", "nav_msgs/msg/Odometry", [QosOffer()]))
        for k in range(20):
            sim.node.publish_state()
            for topic in ("/joint_states", "/odom"):
                w.write(topic, sim.out[topic][-1], 10**9 + k * 10**6)
            sim.out.clear()
            sim.node.advance()
        w.close()
        urdf = tmp_path / "robot.urdf"
        urdf.write_text(sim.node.world.urdf)
    finally:
        sim.close()
    assert tf.main([str(bag)]) == 2
    assert "has no /robot_description: give the robot's URDF with --urdf" in (
        capsys.readouterr().err)
    assert tf.main([str(bag), "--urdf", str(urdf)]) == 0
    assert "added 40 /tf and 1 /tf_static messages" in capsys.readouterr().out
    contents = read_bag(bag)
    counts = {t: sum(m.topic == t for m in contents.messages) for t in contents.types}
    assert counts == {"/joint_states": 20, "/odom": 20, "/tf": 40, "/tf_static": 1,
                      "/robot_description": 1}
    assert not list(tmp_path.glob(".*tf-tmp*"))   # nothing left behind


def test_odometry_of_base_link_below_a_footprint_root_places_the_root():
    """A driver whose odometry names base_link (diff_drive_controller's base_frame_id) on a
    URDF rooted at base_footprint: the odometry's transform goes to the root, so every frame
    keeps one parent; composed, base_link is where the odometry says."""
    from mm_description.tf_tree import TfTree, compose, quat_from_rpy

    tree = TfTree('<robot name="r"><link name="base_footprint"/><link name="base_link"/>'
                  '<link name="arm"/><joint name="f" type="fixed"><parent link="base_footprint"/>'
                  '<child link="base_link"/><origin xyz="0 0 0.076" rpy="0 0 0.3"/></joint>'
                  '<joint name="a" type="revolute"><parent link="base_link"/><child link="arm"/>'
                  '<axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-1" upper="1"/>'
                  '</joint></robot>')
    pose = ((1.0, 2.0, 0.176), quat_from_rpy(0.0, 0.0, 0.7))
    frame, placed = tree.root_pose("base_link", pose)
    assert frame == "base_footprint"
    again = compose(placed, tree.fixed_offset("base_link"))
    assert max(abs(a - b) for a, b in zip(again[0] + again[1], pose[0] + pose[1],
                                          strict=True)) < 1e-12
    assert tree.root_pose("arm", pose) == ("arm", pose)   # a moving joint between: as given
    assert tree.root_pose("base_footprint", pose) == ("base_footprint", pose)


def test_joint_states_before_the_urdf_get_no_transforms_and_are_counted():
    """The recorder names them at its end (``record: N joint state(s) came before
    /robot_description``): transforms missing from a bag are never silent."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from mm_description.robots import PAPER_ROBOT, share_directory

    urdf = (share_directory() / "urdf" / PAPER_ROBOT.urdf).read_text()
    js = serialize_message(JointState(name=["arm_joint_1"], position=[0.3]))
    deriver = tf.TfDeriver()
    assert deriver.take("/joint_states", js, 1) == [] and deriver.before_description == 1
    assert [t for t, _ in deriver.take("/robot_description",
                                       serialize_message(String(data=urdf)), 2)] == [tf.TF_STATIC]
    assert [t for t, _ in deriver.take("/joint_states", js, 3)] == [tf.TF]
    assert deriver.before_description == 1


def _joint_state_be(sec: int, nanosec: int, frame: str, names: list[str],
                    position: list[float]) -> bytes:
    """A sensor_msgs/JointState in big-endian CDR (as a big-endian host would publish it)."""
    import struct

    buf = bytearray(b"\x00\x00\x00\x00")

    def align(n: int) -> None:
        buf.extend(b"\x00" * (-(len(buf) - 4) % n))

    def u32(v: int, fmt: str = ">I") -> None:
        align(4)
        buf.extend(struct.pack(fmt, v))

    def string(s: str) -> None:
        u32(len(s) + 1)
        buf.extend(s.encode() + b"\x00")

    u32(sec, ">i")
    u32(nanosec)
    string(frame)
    u32(len(names))
    for n in names:
        string(n)
    for values in (position, [], []):
        u32(len(values))
        if values:
            align(8)
            buf.extend(struct.pack(f">{len(values)}d", *values))
    return bytes(buf)


def test_the_transforms_are_read_straight_from_the_cdr_and_through_rclpy_alike(monkeypatch):
    """The recorder derives /tf from every joint state and odometry with the suite's CDR
    reader (rclpy's deserializer cost most of its CPU); a big-endian message, which that
    reader does not take, goes through rclpy: the transforms are the same bytes either way."""
    import random

    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from mm_description.robots import PAPER_ROBOT, share_directory
    from smc_ros import wire

    urdf = (share_directory() / "urdf" / PAPER_ROBOT.urdf).read_text()
    rng = random.Random(5)
    names = ["arm_joint_1", "arm_joint_2", "arm_joint_3", "left_wheel_joint"]
    msgs = []
    for k in range(20):
        js = JointState(name=names, position=[rng.uniform(-3, 3) for _ in names])
        js.header.stamp.sec, js.header.frame_id = k, "base_link"
        o = Odometry(child_frame_id="base_link")
        o.header.frame_id = "odom"
        p, q = o.pose.pose.position, o.pose.pose.orientation
        p.x, p.y, p.z = (rng.uniform(-5, 5) for _ in range(3))
        q.z, q.w = math.sin(k / 7), math.cos(k / 7)
        msgs += [("/joint_states", serialize_message(js)), ("/odom", serialize_message(o))]

    def derived() -> list:
        deriver = tf.TfDeriver()
        deriver.take("/robot_description", serialize_message(String(data=urdf)), 0)
        return [deriver.take(topic, data, k) for k, (topic, data) in enumerate(msgs)]

    import rclpy.serialization

    calls = []
    rclpy_deserialize = rclpy.serialization.deserialize_message
    monkeypatch.setattr(rclpy.serialization, "deserialize_message",
                        lambda data, t: calls.append(t) or rclpy_deserialize(data, t))
    direct = derived()
    assert all(d and d[0][0] == tf.TF for d in direct)
    assert calls == [String]   # the URDF's message only: the 40 others read straight

    def refuse(buf: bytes):
        raise wire.UnsupportedEncodingError("as for big-endian CDR")

    monkeypatch.setattr(wire, "decode_joint_state", refuse)
    monkeypatch.setattr(wire, "decode_odometry", refuse)
    assert derived() == direct
    monkeypatch.undo()

    be = _joint_state_be(3, 7, "base_link", names, [0.1, -0.2, 0.3, 1.5])
    with pytest.raises(wire.UnsupportedEncodingError):
        wire.decode_joint_state(be)
    back = deserialize_message(be, JointState)
    assert list(back.name) == names and list(back.position) == [0.1, -0.2, 0.3, 1.5]
    le = serialize_message(back)
    deriver = tf.TfDeriver(urdf)
    assert deriver.take("/joint_states", be, 9) == deriver.take("/joint_states", le, 9) != []
