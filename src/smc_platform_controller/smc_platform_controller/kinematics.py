"""Differential-drive kinematics (eqs. 1-8) and the Kanayama tracking error (eq. 9).

Pose ``p = (x, y, theta)`` of the point M midway between the driven wheels. All functions
broadcast over numpy arrays so a batch of robots can be simulated at once.
"""

from __future__ import annotations

import math

import numpy as np

# re-exported from smc_core: the default robot's wheels (shared with the simulator's URDF and
# the arm's drive model), eqs. (1)-(7) between wheel and body speeds (also the arm's drive
# model and S9) and the unicycle's exact step (eqs. 5-8, also the simulator's wheel odometry)
from smc_core.functions import GEOMETRY as GEOMETRY
from smc_core.functions import PlatformGeometry as PlatformGeometry
from smc_core.functions import body_velocity as body_velocity
from smc_core.functions import cos, sin, wrap_angle
from smc_core.functions import integrate_pose as integrate_pose
from smc_core.functions import wheel_speeds as wheel_speeds


def pose_rate(theta, v, omega):
    """Eqs. (5)-(8): ``(x', y', theta') = (v cos theta, v sin theta, omega)``."""
    return v * np.cos(theta), v * np.sin(theta), omega


def kanayama_error(x_r, y_r, th_r, x, y, th):
    """Eq. (9): the reference pose in the robot frame, ``(xe, ye, the)``, ``the`` wrapped to
    (-pi, pi]."""
    if all(isinstance(a, float) for a in (x_r, y_r, th_r, x, y, th)):
        dx, dy = x_r - x, y_r - y
        c, s = math.cos(th), math.sin(th)
        return c * dx + s * dy, -s * dx + c * dy, wrap_angle(float(th_r - th))
    dx, dy = np.asarray(x_r) - x, np.asarray(y_r) - y
    c, s = np.cos(th), np.sin(th)
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(np.asarray(th_r) - th)


def error_rate(xe, ye, the, v, omega, v_r, omega_r):
    """Eq. (9), the error dynamics: ``xe' = ye omega - v + v_r cos the``,
    ``ye' = -xe omega + v_r sin the``, ``the' = omega_r - omega``."""
    return (ye * omega - v + v_r * cos(the), -xe * omega + v_r * sin(the), omega_r - omega)


def pose_from_error(x_r, y_r, th_r, xe, ye, the):
    """The robot pose whose Kanayama error to the reference pose is ``(xe, ye, the)``."""
    th = wrap_angle(np.asarray(th_r) - the)
    c, s = np.cos(th), np.sin(th)
    return x_r - (c * xe - s * ye), y_r - (s * xe + c * ye), th


def reference_from_error(x, y, th, xe, ye, the):
    """The reference pose that has Kanayama error ``(xe, ye, the)`` to the robot pose."""
    c, s = np.cos(th), np.sin(th)
    return x + c * xe - s * ye, y + s * xe + c * ye, wrap_angle(np.asarray(th) + the)
