"""A simulated robot's signals (no rclpy): :mod:`mm_sim_bridge.signals` on a
:class:`~mm_sim_bridge.world.World` (its wheels' geometry, its joints' kinds), and each
control period's outgoing state. Shared by the sim node and the study's robot trials."""

from __future__ import annotations

import numpy as np

from mm_sim_bridge.signals import Outgoing, RobotSignals, SignalConfig, WheelOdometry
from mm_sim_bridge.world import World


def world_signals(world: World, config: SignalConfig, rng: np.random.Generator
                  ) -> RobotSignals:
    """The robot's signals of ``config`` (its wheels' odometry from the URDF's radius and
    separation, its encoders on the revolute joints)."""
    b = world.body
    wheels = WheelOdometry(b.wheel_radius, b.wheel_separation, b.n_left, b.wheel_signs,
                           config.encoder_ticks)
    return RobotSignals(config, world.reader.revolute, wheels, len(b.wheel_ids), rng)


def outgoing(world: World, signals: RobotSignals) -> Outgoing:
    """This control period's state as its signals carry it (computed once per period: a
    copy sent again is the same state)."""
    s = world.state()
    return signals.at(s.t, s.q, s.dq, (s.position, s.orientation, s.twist_body[:3],
                                       s.twist_body[3:]), s.pose[2], world.body.base_height)


__all__ = ["outgoing", "world_signals"]
