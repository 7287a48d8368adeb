"""#40 item 5: joint friction, as real arms have it, in the arm's model and the sim's plant
alike (eq. F1, smc_core.friction): the paper scenario's arm on the sim's default friction
(0.5 N m s/rad viscous, 0.1 N m Coulomb) reaches 1e-3 rad as on none once its model knows the
friction, given as parameters (Table 1) or declared in the URDF (Pinocchio); without, it
never does (2.66e-3 rad at 5 s, the issue's 2.65e-3)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from inprocess import closed_loop
from rclpy.serialization import deserialize_message
from sim_helpers import t_of

from mm_bringup import scenario
from mm_description.robots import PAPER_ROBOT, urdf_path
from mm_interfaces.msg import SlidingModeState
from smc_core import metrics
from smc_core.friction import urdf_friction

STATE = "/arm_controller/state"
FRICTION = {"joint_damping": 0.5, "joint_coulomb": 0.1}   # the sim's defaults


def _with_dynamics(urdf: str, damping: float, friction: float) -> str:
    """The paper robot's URDF with ``<dynamics>`` on its arm joints."""
    for j in PAPER_ROBOT.arm_joints:
        urdf = re.sub(rf'(<joint name="{j}"[^>]*>)', rf'\1<dynamics damping="{damping}" '
                      rf'friction="{friction}"/>', urdf, count=1)
    return urdf


def _t_conv(sim_extra: dict, arm_extra: dict, duration: float = 3.0) -> tuple[float, float]:
    """The arm's time to 1e-3 rad for good and its largest error over the last second."""
    describe = ("platform", "arm") if arm_extra.get("model") == "pinocchio" else ("platform",)
    with closed_loop(scenario.sim_params(duration, **sim_extra), scenario.platform_params(),
                     scenario.arm_params(**arm_extra), duration, keep=(STATE,),
                     describe=describe) as (*_, loop):
        ok = [m for m in (deserialize_message(b, SlidingModeState) if isinstance(b, bytes)
                          else b for b in loop.kept[STATE])
              if m.status == SlidingModeState.STATUS_OK]
    t = np.array([t_of(m) for m in ok])
    e = np.array([m.error for m in ok])
    return metrics.time_to_below(t, e, 1e-3), float(np.abs(e[t > duration - 1.0]).max())


def test_the_urdf_declares_it_and_both_read_the_same_numbers():
    text = _with_dynamics(urdf_path(PAPER_ROBOT).read_text(), 0.5, 0.1)
    d, f = urdf_friction(text, PAPER_ROBOT.arm_joints)
    assert d.tolist() == [0.5] * 3 and f.tolist() == [0.1] * 3


@pytest.mark.slow
def test_friction_the_model_knows_costs_the_arm_nothing():
    """Measured: frictionless 0.604 s; with friction and the model told (parameters) 0.605 s
    (bound: 2x the frictionless time); the model not told: 2.66e-3 rad at most over the last
    second of 5 s (bound: above 2e-3)."""
    free, _ = _t_conv({}, {})
    told, _ = _t_conv(FRICTION, {"friction.damping": [0.5], "friction.coulomb": [0.1]})
    _, untold = _t_conv(FRICTION, {}, duration=5.0)
    assert free < 0.7 and told <= 2 * free, (free, told)
    assert untold > 2e-3, untold   # the last second's largest error


@pytest.mark.slow
def test_friction_declared_in_the_urdf_is_the_plants_and_the_models():
    """The paper robot's URDF with <dynamics damping="0.5" friction="0.1"> on its arm
    joints: the sim adds it to its plant, the arm controller's Pinocchio model reads it
    (friction.from_urdf): 1e-3 rad within 2x the frictionless time (measured 0.605 s against
    0.604, the start perturbed by 1e-9 m the same); without from_urdf the arm misses it (the
    last second's largest error 1.29e-3 rad at 3 s: bound above 1e-3)."""
    text = _with_dynamics(urdf_path(PAPER_ROBOT).read_text(), 0.5, 0.1)
    own = {"robot_description": text, "base_link": PAPER_ROBOT.base_link,
           "left_wheel_joints": list(PAPER_ROBOT.left_wheel_joints),
           "right_wheel_joints": list(PAPER_ROBOT.right_wheel_joints),
           "arm_joints": list(PAPER_ROBOT.arm_joints),
           "caster_links": list(PAPER_ROBOT.caster_links)}
    pin = {"model": "pinocchio"}
    read, _ = _t_conv(own, {**pin, "friction.from_urdf": True})
    _, unread = _t_conv(own, pin)
    assert read <= 2 * 0.604, read
    assert unread > 1e-3, unread
