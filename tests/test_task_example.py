"""#41 item 8: docs/task.md's `~/ee_reference` example runs as written on the default robot:
its lines (the nodes' parameters and the published target) are read from the page and run
in-process; the tool reaches the target, the base holds still."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from inprocess import InProcessLoop, TestableNode
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from mm_interfaces.msg import SlidingModeState
from mm_sim_bridge.sim_node import SimNode
from smc_arm_controller.node import ArmControllerNode
from smc_platform_controller.node import PlatformControllerNode

PAGE = Path(__file__).resolve().parents[1] / "docs" / "task.md"
STATE, MARKERS = "/arm_controller/state", "/arm_controller/markers"


def example() -> tuple[dict[str, dict], dict, str]:
    """The first bash block with an ee_reference publication: each `ros2 run`'s parameters,
    the target, the publish command."""
    block = next(b for b in re.findall(r"```bash\n(.*?)```", PAGE.read_text(), re.S)
                 if "ee_reference" in b)
    text = block.replace("\\\n", " ")
    params = {m.group(2): {k: yaml.safe_load(v.strip('"')) for k, v in re.findall(
        r"-p (\S+?):=(\"[^\"]*\"|\S+)", m.group(3))}
        for m in re.finditer(r"ros2 run (\S+) (\S+)(.*)", text)}
    pub = next(line for line in text.splitlines() if "ros2 topic pub" in line)
    target = yaml.safe_load(re.search(r"PoseStamped\s+\"(.*)\"", pub).group(1))
    return params, target, pub


@pytest.mark.slow
def test_the_task_pages_target_example_runs_as_written_on_the_default_robot():
    params, target, pub = example()
    assert set(params) == {"sim", "platform_controller", "arm_controller"}
    assert "--once" in pub
    p = target["pose"]["position"]
    goal = (p["x"], p["y"], p["z"])
    nodes = [TestableNode(SimNode, params["sim"]),
             TestableNode(PlatformControllerNode, params["platform_controller"]),
             TestableNode(ArmControllerNode, params["arm_controller"])]
    try:
        loop = InProcessLoop(*nodes, keep=(STATE, MARKERS))
        nodes[2].node.markers.pub.get_subscription_count = lambda: 1   # a viewer watching
        urdf = String(data=nodes[0].node.world.urdf)   # /robot_description, latched
        for n in nodes[1:]:
            n.feed("/robot_description", urdf)
        for _ in range(500):
            assert loop.step() is None
        msg = PoseStamped()
        msg.header.frame_id = target["header"]["frame_id"]
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = goal
        msg.pose.orientation.w = target["pose"]["orientation"]["w"]
        nodes[2].feed("/arm_controller/ee_reference", msg)
        start = nodes[0].node.world.state().pose[:2]
        for _ in range(3000):
            assert loop.step() is None
        last = loop.kept[STATE][-1]
        last = deserialize_message(last, SlidingModeState) if isinstance(last, bytes) else last
        distance = math.dist(last.task_feedback, goal)
        drift = math.dist(nodes[0].node.world.state().pose[:2], start)
        print(f"tool {list(last.task_feedback)} ({distance:.2e} m off), base moved {drift:.2e} m")
        assert last.task_status == SlidingModeState.TASK_TRACKING
        assert distance < 5e-3 and drift < 1e-2
        # ~/markers (#38): the target and the tool, in odom, every 0.1 s
        arrays = loop.decoded(MARKERS, MarkerArray)
        assert 30 <= len(arrays) <= 36
        target, tool = arrays[-1].markers
        assert target.header.frame_id == "odom" == tool.header.frame_id
        p = target.pose.position
        assert (p.x, p.y, p.z) == goal
        assert math.dist((tool.pose.position.x, tool.pose.position.y, tool.pose.position.z),
                         goal) < 5e-3
    finally:
        for n in nodes:
            n.close()
