"""A second robot, shipped as a worked example: a KUKA LBR iiwa 7 (7-DOF) on the paper
robot's differential-drive platform.

The arm's links, inertias, joints and limits are those of ``kuka_iiwa/model.urdf`` in the
pybullet wheel's ``pybullet_data`` (BSD-2-Clause, Robert Krug & Todor Stoyanov, AASS Research
Center, Orebro University; the licence is repeated in the generated file), without its meshes
(visual and collision shapes: the arm does not touch anything here, and the URDF then loads
anywhere, with no mesh files beside it) and without its joint damping (the simulator's
``joint_damping`` sets that). Its base link is mounted on the chassis top, where the paper's
arm stands. The payload link is the flange, ``lbr_iiwa_link_7``.

The installed file ``urdf/mm_iiwa_robot.urdf`` is this module's output from the
``pybullet_data`` of the pinned pybullet (a test keeps them equal); regenerate it with
``python -m mm_description.iiwa_robot > urdf/mm_iiwa_robot.urdf``.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from mm_description.paper_robot import BODY, platform_parts
from mm_description.robots import IIWA_ROBOT

#: The source model inside the pybullet wheel.
SOURCE = Path("kuka_iiwa") / "model.urdf"


def source_text() -> str:
    import pybullet_data

    return (Path(pybullet_data.getDataPath()) / SOURCE).read_text()


def _licence(text: str) -> str:
    block = text[text.index("<!--LICENSE"):text.index("<robot")]
    lines = [re.sub(r"^<!--\s?|\s*-->$", "", line).rstrip() for line in block.splitlines()]
    return "\n".join(lines).strip()


def robot_urdf(source: str | None = None) -> str:
    """The URDF text (from ``source``, the iiwa model's text; default: pybullet_data's)."""
    text = source if source is not None else source_text()
    arm = ET.fromstring(text)
    for link in arm.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for joint in arm.iter("joint"):
        for el in joint.findall("dynamics"):
            joint.remove(el)
    top = BODY.height - BODY.clearance
    base = arm.find("link").get("name")     # lbr_iiwa_link_0, the arm's own base
    parts = platform_parts(IIWA_ROBOT.name)
    parts.insert(1, "<!-- The KUKA LBR iiwa 7 arm of pybullet_data's kuka_iiwa/model.urdf, "
                    "under this licence:\n" + _licence(text) + "\n-->")
    parts.append(f'<joint name="arm_mount" type="fixed"><parent link="base_link"/>'
                 f'<child link="{base}"/><origin xyz="{BODY.arm_mount_x} 0 {top}"/></joint>')
    for el in arm:
        if el.tag in ("link", "joint"):
            parts.append(ET.tostring(el, encoding="unicode").strip())
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


if __name__ == "__main__":
    print(robot_urdf(), end="")
