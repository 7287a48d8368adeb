"""Differential-drive kinematics (eqs. 1-8) and the Kanayama tracking error (eq. 9).

Pose ``p = (x, y, theta)`` of the point M midway between the driven wheels. All functions
broadcast over numpy arrays so a batch of robots can be simulated at once.
"""

from __future__ import annotations

import math

import numpy as np

# the default robot's wheels, shared with the simulator's URDF and the arm's drive model
from smc_core.functions import GEOMETRY as GEOMETRY
from smc_core.functions import PlatformGeometry as PlatformGeometry
from smc_core.functions import cos, sin, wrap_angle

# the unicycle's exact step (eqs. 5-8), shared with the simulator's wheel odometry
from smc_core.functions import integrate_pose as integrate_pose


def body_velocity(w1, w2, geometry: PlatformGeometry = GEOMETRY):
    """Eqs. (1)-(6): wheel angular speeds (left ``w1``, right ``w2``) -> ``(v, omega)``."""
    v1, v2 = geometry.rw * np.asarray(w1), geometry.rw * np.asarray(w2)   # (1)-(2)
    return 0.5 * (v1 + v2), (v2 - v1) / geometry.Ld                       # (3)-(4)


def wheel_speeds(v, omega, geometry: PlatformGeometry = GEOMETRY):
    """Inverse of :func:`body_velocity` (eq. 7):
    ``w1 = (v - omega Ld/2)/rw``, ``w2 = (v + omega Ld/2)/rw``."""
    half = 0.5 * geometry.Ld * np.asarray(omega)
    return (np.asarray(v) - half) / geometry.rw, (np.asarray(v) + half) / geometry.rw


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
