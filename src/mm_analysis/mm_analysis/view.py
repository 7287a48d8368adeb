"""``view.html``: a run in 3D in one file that opens from ``file://`` with no server and no
network (``ros2 run mm_analysis report RUN --html``; #38).

The robot from the bag's ``/robot_description`` (its STL meshes embedded where found, a small
box for a mesh that is not), posed at each frame by the bag's ``/odom`` and ``/joint_states``;
the base's path and its reference (the platform's states), the tool's path and its target (the
arm's task fields) in the odom frame; a time slider, play/pause at real speed;
``view.html#t=SECONDS`` opens paused at that time. Times are the report's: seconds from the
bag's first stamp. The page's script is three.js and urdf-loader (npm, pinned in
``web/package.json``) bundled with ``web/viewer.js`` by esbuild at setup and inlined here.
"""

from __future__ import annotations

import base64
import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from mm_analysis.report import ARM_STATE, ODOM, PLATFORM_STATE, _stamp, time_origin
from mm_description.tf_tree import TfTree
from mm_description.wheels import mesh_path

JOINT_STATES, DESCRIPTION = "/joint_states", "/robot_description"
#: At most this many frames in the page (every k-th state; the slider interpolates none).
MAX_FRAMES = 2000
BUNDLE = "viewer.bundle.js"


def bundle_path() -> Path | None:
    """The built script: installed with mm_analysis, or in the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = Path(get_package_share_directory("mm_analysis")) / "web" / BUNDLE
        if installed.is_file():
            return installed
    except (ImportError, LookupError, ValueError):
        pass
    local = Path(__file__).resolve().parents[1] / "web" / BUNDLE
    return local if local.is_file() else None


def _every(items: list, n: int) -> list:
    step = max(1, -(-len(items) // n))
    return items[::step] + ([items[-1]] if items and (len(items) - 1) % step else [])


def run_data(msgs: dict[str, list[tuple[int, Any]]]) -> dict[str, Any]:
    """The page's data from a bag's decoded messages (``report.read_messages``)."""
    if not msgs.get(DESCRIPTION):
        raise ValueError("the bag has no /robot_description (record it, or add it with "
                         "ros2 run mm_bag tf RUN --urdf FILE)")
    urdf = msgs[DESCRIPTION][0][1].data
    joints_msgs = [m for _, m in msgs.get(JOINT_STATES, [])]
    odom_by_stamp = {_stamp(m): m for _, m in msgs.get(ODOM, [])}
    if not joints_msgs or not odom_by_stamp:
        raise ValueError("the bag has no /joint_states or no /odom: nothing to pose the robot by")
    t0 = time_origin(msgs)
    tree = TfTree(urdf)
    movable = set(tree.movable)
    names = [n for n in joints_msgs[0].name if n in movable]
    frames = []
    for js in _every([m for m in joints_msgs if _stamp(m) in odom_by_stamp], MAX_FRAMES):
        odom = odom_by_stamp[_stamp(js)]
        o = odom.pose.pose
        # the URDF's root is what the page places (odometry may name a link below it)
        _, (p, q) = tree.root_pose(odom.child_frame_id or "base_link", (
            (o.position.x, o.position.y, o.position.z),
            (o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w)))
        position = dict(zip(js.name, js.position, strict=False))
        frames.append({"t": _stamp(js) - t0, "p": list(p), "q": list(q),
                       "j": [float(position[n]) for n in names]})
    if not frames:
        raise ValueError("no /joint_states stamped as an /odom: nothing to pose the robot by")
    base = [[o.pose.pose.position.x, o.pose.pose.position.y, 0.0]
            for o in _every(list(odom_by_stamp.values()), MAX_FRAMES)]
    platform = [m for _, m in msgs.get(PLATFORM_STATE, []) if m.status == 0]
    arm = [m for _, m in msgs.get(ARM_STATE, []) if m.status == 0
           and len(getattr(m, "task_reference", ())) >= 3]
    return {"urdf": urdf, "joints": names, "frames": frames, "meshes": meshes(urdf),
            "paths": {"base": base,
                      "reference": [[*m.reference[:2], 0.0] for m in _every(platform, 1000)],
                      "tool_target": [list(m.task_reference[:3]) for m in _every(arm, 1000)],
                      "tool": [list(m.task_feedback[:3]) for m in _every(arm, 1000)]}}


def meshes(urdf: str) -> dict[str, dict[str, str]]:
    """The URDF's STL meshes that resolve (``package://`` through the ament index, absolute
    paths), embedded: ``{filename: {"format": "stl", "base64": ...}}``."""
    out: dict[str, dict[str, str]] = {}
    for mesh in ET.fromstring(urdf).iter("mesh"):
        uri = mesh.get("filename", "")
        path = mesh_path(uri, None)
        if uri in out or path is None or not path.is_file() or path.suffix.lower() != ".stl":
            continue
        out[uri] = {"format": "stl", "base64": base64.b64encode(path.read_bytes()).decode()}
    return out


PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>
html, body {{ margin: 0; height: 100%; font: 14px sans-serif; }}
#view {{ position: absolute; top: 0; bottom: 40px; left: 0; right: 0; }}
#bar {{ position: absolute; bottom: 0; height: 40px; left: 0; right: 0; display: flex;
        align-items: center; gap: 12px; padding: 0 12px; background: #ddd; }}
#time {{ flex: 1; }}
</style></head>
<body><div id="view"></div>
<div id="bar"><button id="play">play</button><input id="time" type="range">
<span id="status"></span></div>
<script id="run-data" type="application/json">{data}</script>
<script>{script}</script>
</body></html>
"""


def write_view(msgs: dict[str, list[tuple[int, Any]]], out: Path, title: str) -> Path:
    """``out/view.html`` for the run; ``ValueError`` naming what is missing."""
    bundle = bundle_path()
    if bundle is None:
        raise ValueError(f"no {BUNDLE}: scripts/setup.sh builds it (with npm); without npm "
                         "there is no 3D page")
    data = json.dumps(run_data(msgs), separators=(",", ":")).replace("</", "<\\/")
    path = out / "view.html"
    path.write_text(PAGE.format(title=title, data=data, script=bundle.read_text()))
    return path
