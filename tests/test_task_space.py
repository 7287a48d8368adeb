"""The tool in the world, through the arm controller's node (in-process, no DDS): the task
fields of ``~/state``, missing odometry, a target in another frame, a streamed target, the
kinematics waiting for the URDF; and the iiwa's full-pose task closed in lockstep with the
sim (the paper robot's runs over DDS in test_closed_loop)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from inprocess import InProcessLoop, TestableNode
from std_msgs.msg import String

from mm_bringup import scenario
from mm_interfaces.msg import SlidingModeState
from mm_sim_bridge.sim_node import SimNode
from smc_arm_controller.node import ArmControllerNode
from smc_platform_controller.node import PlatformControllerNode
from smc_ros import wire

JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
Q0 = [1.0, 0.9, 0.4]
STATE = "/arm_controller/state"
S = SlidingModeState


def joint_bytes(t: float, q=Q0) -> bytes:
    sec, nanosec = wire.split_seconds(t)
    return wire.encode_joint_state(sec, nanosec, "", JOINTS, list(q), [0.0] * 3, [0.0] * 3)


def odom_bytes(t: float, x: float = 0.0, y: float = 0.0, frame: str = "odom",
               vx: float = 0.0) -> bytes:
    sec, nanosec = wire.split_seconds(t)
    return wire.encode_odometry(sec, nanosec, frame, "base_link", (x, y, 0.1),
                                (0.0, 0.0, 0.0, 1.0), (vx, 0.0, 0.0), (0.0, 0.0, 0.0))


def pose(x: float, y: float, z: float, frame: str = "odom") -> PoseStamped:
    m = PoseStamped()
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
    m.pose.orientation.w = 1.0
    return m


def states(n: TestableNode) -> list[SlidingModeState]:
    return n.decoded(STATE, SlidingModeState)


@pytest.fixture
def arm(make_node, paper_urdf):
    def start(**params) -> TestableNode:
        return make_node(ArmControllerNode, **{"robot_description": paper_urdf,
                                               "reference.type": "ee_hold", **params})
    return start


def test_without_odometry_the_arm_holds_and_says_why_then_holds_the_tool(arm):
    """ee_hold, joint states only: every state says no base pose (the reason in its message),
    the joint reference stays at the first state's q, the commands are finite. /odom comes:
    the tool's pose is taken as the target, on it (error 0, status tracking), and it stays
    there in the world while the base drives forward at 0.3 m/s (the arm reaches back)."""
    n = arm()
    for k in range(50):
        n.feed("/joint_states", joint_bytes(k * 1e-3))
    got = states(n)
    assert len(got) == 50 and {s.task_status for s in got} == {S.TASK_NO_BASE_POSE}
    assert all("no /odom yet" in s.message for s in got)
    assert all(np.allclose(s.reference, Q0) for s in got)
    assert all(np.all(np.isfinite(s.output)) and s.status == S.STATUS_OK for s in got)
    assert got[-1].task_names == [] or all(math.isnan(v) for v in got[-1].task_feedback)
    for k in range(50, 60):
        n.feed("/odom", odom_bytes(k * 1e-3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4))
    last = states(n)[-1]
    assert last.task_status == S.TASK_TRACKING and last.task_frame == "odom"
    assert last.task_names == ["x", "y", "z"] and np.abs(last.task_error).max() < 1e-12
    target = np.array(last.task_reference)
    x = 0.0
    for k in range(60, 560):   # the base drives on; the joint states follow the reference
        x += 0.3e-3
        n.feed("/odom", odom_bytes(k * 1e-3, x=x, vx=0.3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4, n.last(STATE, S).reference))
    last = states(n)[-1]
    assert np.allclose(last.task_reference, target)
    assert last.task_status == S.TASK_TRACKING and np.abs(last.task_error).max() < 1e-3
    assert abs(last.reference[0] - Q0[0]) > 0.1   # the arm moved to keep the tool still


def test_a_target_in_another_frame_is_refused_with_one_line_and_one_in_odom_taken(arm):
    n = arm()
    for k in range(5):
        n.feed("/odom", odom_bytes(k * 1e-3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4))
    held = states(n)[-1].task_reference
    n.feed("/arm_controller/ee_reference", pose(0.5, -0.3, 0.9, frame="map"))
    n.feed("/arm_controller/ee_reference", pose(0.5, -0.3, 0.9, frame="map"))
    n.feed("/joint_states", joint_bytes(6e-3))
    assert n.log.count("~/ee_reference in frame 'map' refused: targets must be in "
                       "task.frame 'odom' (no transforms here)", "error") == 1
    assert states(n)[-1].task_reference == held
    n.feed("/arm_controller/ee_reference", pose(0.5, -0.3, 0.9))
    for k in range(7, 12):
        n.feed("/odom", odom_bytes(k * 1e-3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4))
    last = states(n)[-1]
    assert np.allclose(last.task_reference, [0.5, -0.3, 0.9])
    assert last.task_status in (S.TASK_APPROACHING, S.TASK_TRACKING)
    assert n.log.count("~/ee_reference: tracking the streamed tool target", "info") == 1
    bad = pose(math.nan, 0.0, 0.9)
    n.feed("/arm_controller/ee_reference", bad)
    assert n.log.count("~/ee_reference with non-finite values", "error") == 1


def test_the_kinematics_wait_for_the_urdf(make_node, paper_urdf):
    """model table1 without a robot_description: the task-space reference holds (no model,
    the reason in the message) until /robot_description brings the URDF."""
    n = make_node(ArmControllerNode, **{"reference.type": "ee_circle"})
    for k in range(3):
        n.feed("/odom", odom_bytes(k * 1e-3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4))
    last = states(n)[-1]
    assert last.task_status == S.TASK_NO_MODEL and "no URDF yet" in last.message
    assert np.allclose(last.reference, Q0) and last.status == S.STATUS_OK
    n.feed("/robot_description", String(data=paper_urdf))
    assert n.log.count("kinematics: the URDF from /robot_description", "info") == 1
    n.feed("/odom", odom_bytes(3e-3))
    n.feed("/joint_states", joint_bytes(3e-3 + 1e-4))
    assert states(n)[-1].task_status in (S.TASK_OUT_OF_REACH, S.TASK_APPROACHING)


def test_the_drives_model_needs_the_odometry(arm):
    with pytest.raises(ValueError, match=r"base_motion\.drive_acceleration models the drive "
                                         r"beside odometry .*base_motion\.source odom"):
        arm(**{"reference.type": "hold", "base_motion.drive_acceleration": 2.0,
               "base_motion.source": "cmd_vel"})
    assert arm(**{"reference.type": "hold", "base_motion.drive_acceleration": 2.0}
               ).node.base.input.drive is not None


def test_a_task_reference_needs_the_odometry(arm):
    with pytest.raises(ValueError, match=r"reference\.type ee_circle needs the base's pose: "
                                         r"base_motion\.source odom"):
        arm(**{"reference.type": "ee_circle", "base_motion.source": "off"})
    n = arm(**{"reference.type": "hold", "base_motion.source": "cmd_vel"})
    result = n.set(**{"reference.type": "ee_hold"})
    assert not result.successful and "needs the base's pose" in result.reason
    result = n.set(**{"task.max_velocity": [1.0, 2.0]})
    assert not result.successful and "task.max_velocity has 2 values for 3 joints" in result.reason


def test_the_iiwa_tracks_a_full_pose_in_the_world_while_its_base_converges():
    """--robot iiwa --task ee in-process, lockstep, 4 s: from 3 s on the tool within 5 mm and
    0.01 rad of its target (measured over DDS: below 5 mm from 2.58 s; after 3 s at most
    0.54 mm and 6.4e-4 rad) while the platform has not converged (it does at 5.65 s)."""
    duration = 4.0
    nodes = [TestableNode(SimNode, scenario.ee_sim_params("iiwa", duration)),
             TestableNode(PlatformControllerNode, scenario.platform_params()),
             TestableNode(ArmControllerNode, scenario.ee_arm_params("iiwa"))]
    try:
        sim, platform, arm_node = nodes
        for node in (platform, arm_node):   # as the sim's transient-local description would
            node.feed("/robot_description", String(data=sim.node.world.urdf))
        loop = InProcessLoop(*nodes, keep=(STATE, "/platform_controller/state"))
        for _ in range(round(duration / 1e-3)):
            assert loop.step() is None, sim.log.lines
        got = loop.decoded(STATE, S)
        plat = loop.decoded("/platform_controller/state", S)
    finally:
        for n in nodes:
            n.close()
    t = np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in got])
    assert got[-1].task_names == ["x", "y", "z", "rx", "ry", "rz"]
    late = t >= 3.0
    e = np.array([s.task_error for s, keep in zip(got, late, strict=True) if keep])
    assert np.linalg.norm(e[:, :3], axis=1).max() < 5e-3 / 3
    assert np.linalg.norm(e[:, 3:], axis=1).max() < 1e-2 / 3
    at3 = next(s for s in plat if s.header.stamp.sec == 3)
    assert np.abs(at3.error).max() > 0.05   # the base is still well off its path


@pytest.mark.parametrize("robot", ["paper", "iiwa"])
def test_demo_task_ee_gives_each_node_the_task_scenario(robot):
    """``demo --task ee``'s parameters: 8 s by default, the arm on the circle fixed to the
    base's path, the sim's arm starting where the scenario says (the iiwa near its tool
    pose: from its joint scenario's pose the local IK flipped the elbow and ran into joint 6's
    limit, out of reach to the end, measured)."""
    from mm_bringup.demo import node_params, parse_args

    args = parse_args(["--task", "ee", "--robot", robot])
    assert args.duration == 8.0 and parse_args([]).duration == 5.0
    _, arm_p, sim_p = node_params(args)
    assert arm_p["reference.type"] == "ee_circle" and sim_p["duration"] == 8.0
    assert arm_p["task.rate"] == 1.0 and arm_p["task.max_velocity"] == [4.0]
    if robot == "iiwa":
        assert sim_p["initial_arm"] == pytest.approx(
            [c + 0.3 for c in scenario.IIWA_TOOL_POSE])
        assert arm_p["task.rest_pose"] == scenario.IIWA_TOOL_POSE
    else:
        assert sim_p["initial_arm"] == [1.0, 0.9, 0.4]


def test_parameter_changes_keep_the_task_and_its_target(arm):
    """A law's gain changed at run time leaves the task-space reference as it is (ee_hold's
    target not taken again); a task.* change rebuilds it from where the joint reference is,
    the streamed target still the target."""
    n = arm()
    for k in range(5):
        n.feed("/odom", odom_bytes(k * 1e-3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4))
    held = states(n)[-1].task_reference
    assert n.set(**{"ntsm.K": [25.0]}).successful
    n.feed("/odom", odom_bytes(5e-3))
    n.feed("/joint_states", joint_bytes(5e-3 + 1e-4, [1.0, 0.9, 0.41]))   # the arm moved a bit
    assert states(n)[-1].task_reference == held
    n.feed("/arm_controller/ee_reference", pose(0.5, -0.3, 0.9))
    n.feed("/odom", odom_bytes(6e-3))
    n.feed("/joint_states", joint_bytes(6e-3 + 1e-4))
    before = states(n)[-1].reference
    assert n.set(**{"task.gain": 10.0}).successful
    n.feed("/odom", odom_bytes(7e-3))
    n.feed("/joint_states", joint_bytes(7e-3 + 1e-4))
    last = states(n)[-1]
    assert np.allclose(last.task_reference, [0.5, -0.3, 0.9])
    assert np.abs(np.array(last.reference) - before).max() < 1e-2   # continued, no jump


def test_a_stamped_stream_gives_the_target_its_velocity(arm):
    """Two stamped poses 0.1 s apart: the target moves on with their velocity (0.5 m/s along
    x) between samples, in the state inputs' time."""
    n = arm()
    for k in range(3):
        n.feed("/odom", odom_bytes(k * 1e-3))
        n.feed("/joint_states", joint_bytes(k * 1e-3 + 1e-4))
    for t, x in ((0.1, 0.40), (0.2, 0.45)):
        m = pose(x, -0.3, 0.9)
        m.header.stamp.sec, m.header.stamp.nanosec = 0, int(t * 1e9)
        n.feed("/arm_controller/ee_reference", m)
    n.feed("/odom", odom_bytes(0.25))
    n.feed("/joint_states", joint_bytes(0.25 + 1e-4))
    assert np.allclose(states(n)[-1].task_reference, [0.45 + 0.5 * (0.25 + 1e-4 - 0.2),
                                                      -0.3, 0.9])
