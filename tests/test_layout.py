"""#38 item 2: the Foxglove/Lichtblick layout in the repo (installed with mm_bringup) names
only panels it defines and topics and fields the suite records: a 3D panel in ``odom`` with the
URDF from ``/robot_description`` and the controllers' ``~/markers``, and the error plots."""

from __future__ import annotations

import json
import re
from pathlib import Path

from ament_index_python.packages import get_package_share_directory

from mm_bag.record import SUITE_TOPICS
from mm_interfaces.msg import SlidingModeState

SOURCE = Path(__file__).resolve().parents[1] / "src" / "mm_bringup" / "layouts" / "mm_smc.json"


def panels(node) -> list[str]:
    return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])


def test_the_layout_is_installed_and_names_what_the_suite_records():
    installed = Path(get_package_share_directory("mm_bringup")) / "layouts" / "mm_smc.json"
    assert installed.read_text() == SOURCE.read_text()
    layout = json.loads(SOURCE.read_text())
    assert sorted(panels(layout["layout"])) == sorted(layout["configById"])
    three_d = layout["configById"]["3D!mm_smc"]
    assert three_d["followTf"] == "odom"
    urdf = [la for la in three_d["layers"].values() if la["layerId"] == "foxglove.Urdf"]
    assert urdf and urdf[0]["sourceType"] == "topic"
    topics = {urdf[0]["topic"], *three_d["topics"]}
    for cfg in layout["configById"].values():
        for path in cfg.get("paths", []):
            topic, field, index = re.fullmatch(r"(/[\w/]+)\.(\w+)\[(\d+)\]",
                                               path["value"]).groups()
            assert field in SlidingModeState.get_fields_and_field_types()
            topics.add(topic)
    assert topics <= set(SUITE_TOPICS), topics - set(SUITE_TOPICS)
    assert {"/platform_controller/markers", "/arm_controller/markers"} <= topics
