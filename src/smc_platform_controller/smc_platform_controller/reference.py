"""Platform references: unicycle trajectories ``(x_r, y_r, th_r, v_r, omega_r, v_r')`` (no rclpy).

* :class:`Arc`: constant ``v_r``, ``omega_r`` from a start pose: the paper's circle
  (``v_r = omega_r = 1``, section 2.2) or, with ``omega_r = 0``, a straight line.
* :class:`FigureEight`: the lemniscate of Gerono ``x = a sin(w t)``, ``y = (a/2) sin(2 w t)``
  in the frame of a start pose, with analytic ``v_r``, ``omega_r``, ``v_r'``.
* :class:`Streamed`: the latest streamed sample, propagated with its feed-forward velocities.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from smc_core.functions import wrap_angle
from smc_platform_controller.kinematics import integrate_pose

RefSample = tuple[float, float, float, float, float, float]


class PlatformReference:
    name = ""

    def sample(self, t: float) -> RefSample:
        """``(x_r, y_r, th_r, v_r, omega_r, v_r')`` at time ``t`` from the reference start."""
        raise NotImplementedError


@dataclass
class Arc(PlatformReference):
    """Uniform motion with ``v_r``, ``omega_r`` from ``(x0, y0, th0)``."""

    v_r: float = 1.0
    omega_r: float = 1.0
    x0: float = 0.0
    y0: float = -1.0
    th0: float = 0.0
    name: str = "circle"

    def sample(self, t: float) -> RefSample:
        x, y, th = integrate_pose(self.x0, self.y0, self.th0, self.v_r, self.omega_r, t)
        return float(x), float(y), float(th), self.v_r, self.omega_r, 0.0


@dataclass
class FigureEight(PlatformReference):
    """Lemniscate of Gerono of half-width ``a`` [m] and angular rate ``w`` [rad/s]."""

    a: float = 2.0
    w: float = 0.5
    x0: float = 0.0
    y0: float = 0.0
    th0: float = math.pi / 4.0   # the curve's own initial heading: no rotation
    name: str = "figure_eight"

    def sample(self, t: float) -> RefSample:
        a, w = self.a, self.w
        s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
        px, py = a * s1, 0.5 * a * s2
        dx, dy = a * w * c1, a * w * c2
        ddx, ddy = -a * w * w * s1, -2.0 * a * w * w * s2
        v = math.hypot(dx, dy)
        omega = (dx * ddy - dy * ddx) / (v * v)
        v_dot = (dx * ddx + dy * ddy) / v
        # Curve frame -> world: rotate so the initial tangent points along th0.
        rot = self.th0 - math.pi / 4.0
        cr, sr = math.cos(rot), math.sin(rot)
        x = self.x0 + cr * px - sr * py
        y = self.y0 + sr * px + cr * py
        th = float(wrap_angle(math.atan2(dy, dx) + rot))
        return x, y, th, v, omega, v_dot


@dataclass
class Streamed(PlatformReference):
    """A streamed sample ``(x, y, theta, v, omega, v_dot)`` valid at ``t_sample``, propagated
    as a unicycle to the requested time (``v`` grows with ``v_dot``)."""

    x: float
    y: float
    theta: float
    v: float
    omega: float
    v_dot: float
    t_sample: float
    name: str = "streamed"

    def sample(self, t: float) -> RefSample:
        dt = t - self.t_sample
        v_mid = self.v + 0.5 * self.v_dot * dt
        x, y, th = integrate_pose(self.x, self.y, self.theta, v_mid, self.omega, dt)
        return float(x), float(y), float(th), self.v + self.v_dot * dt, self.omega, self.v_dot


#: Reference types by name: ``(x0, y0, th0, v_r, omega_r, a, w) -> PlatformReference``.
#: ``hold`` (the nodes' default) stands still at the start pose: a controller pointed at a
#: robot keeps it where it is until it is given a trajectory.
REFERENCES: dict[str, Callable[..., PlatformReference]] = {
    "hold": lambda x0, y0, th0, v_r, omega_r, a, w: Arc(0.0, 0.0, x0, y0, th0, name="hold"),
    "circle": lambda x0, y0, th0, v_r, omega_r, a, w: Arc(v_r, omega_r, x0, y0, th0,
                                                          name="circle"),
    "line": lambda x0, y0, th0, v_r, omega_r, a, w: Arc(v_r, 0.0, x0, y0, th0, name="line"),
    "figure_eight": lambda x0, y0, th0, v_r, omega_r, a, w: FigureEight(a, w, x0, y0, th0),
}


def make_reference(kind: str, x0: float, y0: float, th0: float, v_r: float = 1.0,
                   omega_r: float = 1.0, a: float = 2.0, w: float = 0.5) -> PlatformReference:
    """A reference of :data:`REFERENCES` starting at ``(x0, y0, th0)``."""
    if kind not in REFERENCES:
        raise ValueError(f"unknown reference {kind!r}: one of {', '.join(REFERENCES)}")
    return REFERENCES[kind](x0, y0, th0, v_r, omega_r, a, w)


def sample_many(ref: PlatformReference, t: np.ndarray) -> np.ndarray:
    """Samples at every time of ``t`` as an array of shape (len(t), 6)."""
    return np.array([ref.sample(float(tk)) for tk in t])
