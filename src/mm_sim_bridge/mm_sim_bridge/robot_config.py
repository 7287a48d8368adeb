"""Which robot the simulator loads (no rclpy): a shipped one by name (``robot``), or a robot
of the user's own from a URDF (``urdf_file`` or ``robot_description``) with the parameters
naming its parts. Everything is checked before the world is built, with messages that name
the parameter to fix."""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

from mm_description.robots import ROBOTS, RobotSpec, urdf_path

#: The parameters that name the parts of a robot of the user's own.
OWN_ROBOT_NAMES = ("base_link", "left_wheel_joints", "right_wheel_joints", "caster_links",
                   "payload_link")


def robot_from_params(values: dict[str, Any]) -> tuple[RobotSpec, str]:
    """The robot the ``sim`` parameters ``values`` describe, and its URDF text; ValueError
    naming the parameter when they do not describe one."""
    text, path = values["robot_description"], values["urdf_file"]
    if text and path:
        raise ValueError("urdf_file and robot_description are both set: give the URDF one way")
    if not (text or path):
        return _shipped(values)
    if path:
        try:
            text = Path(path).expanduser().read_text()
        except (OSError, UnicodeDecodeError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc)
            raise ValueError(f"urdf_file {path!r} cannot be read: {reason}") from None
    source = f"urdf_file {path!r}" if path else "robot_description"
    required = [n for n in ("left_wheel_joints", "right_wheel_joints", "arm_joints")
                if not values[n]]
    if required:
        raise ValueError(f"a robot from {source} needs {', '.join(required)}: the joints "
                         "the simulator drives (wheels: velocity motors, arm: torque mode)")
    names = [*values["left_wheel_joints"], *values["right_wheel_joints"],
             *values["arm_joints"]]
    repeated = sorted(n for n, k in Counter(names).items() if k > 1)
    if repeated:
        raise ValueError(f"named more than once in left_wheel_joints, right_wheel_joints and "
                         f"arm_joints: {', '.join(repeated)}")
    if values["payload"] and not values["payload_link"]:
        raise ValueError("payload needs payload_link on a robot of your own")
    spec = RobotSpec(
        name=Path(path).stem if path else "robot_description", urdf="",
        base_link=values["base_link"],
        left_wheel_joints=tuple(values["left_wheel_joints"]),
        right_wheel_joints=tuple(values["right_wheel_joints"]),
        arm_joints=tuple(values["arm_joints"]), caster_links=tuple(values["caster_links"]),
        payload_link=values["payload_link"])
    return spec, text


def _shipped(values: dict[str, Any]) -> tuple[RobotSpec, str]:
    spec = ROBOTS[values["robot"]]
    given = [n for n in OWN_ROBOT_NAMES if values[n]]
    if given:
        raise ValueError(f"{', '.join(given)}: these name the parts of a robot from urdf_file "
                         f"or robot_description; the shipped robot {spec.name!r} has its own")
    arm = values["arm_joints"]
    if arm:
        if sorted(arm) != sorted(spec.arm_joints):
            raise ValueError(f"arm_joints must be a permutation of {list(spec.arm_joints)} "
                             f"(robot {spec.name!r})")
        spec = replace(spec, arm_joints=tuple(arm))
    return spec, urdf_path(spec).read_text()


def urdf_directory(values: dict[str, Any]) -> str:
    """The directory of ``urdf_file`` (its relative mesh paths start there); "" for a URDF
    given as text."""
    path = values["urdf_file"]
    return str(Path(path).expanduser().resolve().parent) if path else ""
