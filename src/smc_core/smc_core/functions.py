"""Scalar functions shared by every sliding-mode law of the suite (one definition each).

All functions accept floats or numpy arrays and broadcast; none of them can produce NaN from
finite input (fractional powers are written as ``sign(x) * |x|**a``). A Python float (or
numpy float64) argument takes a plain-``math`` path that returns floats: the same function,
an order of magnitude cheaper per call, which is what a controller node calls at 1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def sgn(x: ArrayLike) -> np.ndarray | float:
    """Signum with ``sgn(0) = 0``: the discontinuous switching function of eq. (11)."""
    if isinstance(x, float):
        return math.copysign(1.0, x) if x != 0.0 and x == x else (x if x != x else 0.0)
    return np.sign(x)


def sat(x: ArrayLike) -> np.ndarray | float:
    """Unit saturation ``sat(x) = clip(x, -1, 1)``; ``sat(s / phi)`` is the boundary-layer
    substitute of ``sgn(s)`` (linear inside ``|s| < phi``)."""
    if isinstance(x, float):
        return x if x != x else (-1.0 if x < -1.0 else (1.0 if x > 1.0 else float(x)))
    return np.minimum(np.maximum(x, -1.0), 1.0)   # ufuncs: np.clip's wrapper costs more


def switching(s: ArrayLike, phi: float) -> np.ndarray | float:
    """``sgn(s)`` when ``phi == 0``, else the boundary-layer ``sat(s / phi)``."""
    if phi <= 0.0:
        return sgn(s)
    if isinstance(s, float):
        return sat(float(s) / phi)
    with np.errstate(over="ignore"):   # |s| / tiny phi -> inf -> sat = +-1, as intended
        return sat(np.asarray(s) / phi)


def sin(x: ArrayLike) -> np.ndarray | float:
    return math.sin(x) if isinstance(x, float) else np.sin(x)


def cos(x: ArrayLike) -> np.ndarray | float:
    return math.cos(x) if isinstance(x, float) else np.cos(x)


def atan(x: ArrayLike) -> np.ndarray | float:
    return math.atan(x) if isinstance(x, float) else np.arctan(x)


def sig(x: ArrayLike, a: float) -> np.ndarray | float:
    """Signed power ``sig(x)^a = sign(x) |x|^a`` (Feng, Yu, Man 2002): real and finite for
    every finite ``x`` and every ``a > 0``, including at ``x = 0``."""
    x = np.asarray(x, dtype=float)
    return np.sign(x) * np.abs(x) ** a


def wrap_angle(a: ArrayLike) -> np.ndarray | float:
    """Wrap an angle to ``(-pi, pi]``."""
    if isinstance(a, float):
        w = (a + math.pi) % (2.0 * math.pi) - math.pi
        return w + 2.0 * math.pi if w <= -math.pi else w
    w = np.mod(np.asarray(a, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    # np.mod maps +pi to -pi: move that end to +pi so the interval is (-pi, pi].
    return np.where(w <= -math.pi, w + 2.0 * math.pi, w)


def clamp(x: ArrayLike, limit: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Clamp ``x`` to ``[-limit, limit]`` element-wise; returns ``(clamped, saturated_flags)``.

    A non-finite ``x`` is replaced by 0 and flagged, so a clamped value is always finite.
    """
    if isinstance(x, float) and isinstance(limit, (float, int)):
        if not math.isfinite(x):
            return 0.0, True
        out = -limit if x < -limit else (limit if x > limit else float(x))
        return out, out != x
    x = np.asarray(x, dtype=float)
    limit = np.asarray(limit, dtype=float)
    finite = np.isfinite(x)
    if finite.all():   # the common case, fewer operations
        out = np.minimum(np.maximum(x, -limit), limit)
        return out, out != x
    safe = np.where(finite, x, 0.0)
    out = np.minimum(np.maximum(safe, -limit), limit)
    return out, (out != safe) | ~finite


def rate_limit(x: ArrayLike, previous: ArrayLike,
               max_step: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Limit the change of ``x`` from ``previous`` to ``max_step`` (an acceleration limit times
    the control period); returns ``(limited, limited_flags)``. ``max_step = inf`` disables it."""
    if (isinstance(x, float) and isinstance(previous, float)
            and isinstance(max_step, (float, int))):
        lo, hi = previous - max_step, previous + max_step
        out = lo if x < lo else (hi if x > hi else float(x))
        return out, out != x
    x = np.asarray(x, dtype=float)
    previous = np.asarray(previous, dtype=float)
    out = np.minimum(np.maximum(x, previous - max_step), previous + max_step)
    return out, out != x


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z) of a quaternion, normalised first; ``nan`` for a zero quaternion."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0.0 or not math.isfinite(n):
        return math.nan
    x, y, z, w = x / n, y / n, z / n, w / n
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class PlatformGeometry:
    """Wheel radius ``rw`` and driven-wheel separation ``Ld`` [m] of the default robot (the
    paper gives none: these are the suite's documented choices, used by the platform
    controller, the simulator's URDF and the arm's model of the base's drive)."""

    rw: float = 0.1
    Ld: float = 0.5


GEOMETRY = PlatformGeometry()


def body_velocity(w1, w2, geometry: PlatformGeometry = GEOMETRY):
    """Eqs. (1)-(6): wheel angular speeds (left ``w1``, right ``w2``) -> ``(v, omega)``
    (with ``rw = 1`` the wheels' rim speeds in)."""
    if isinstance(w1, float) and isinstance(w2, float):   # a controller's step: plain floats
        v1, v2 = geometry.rw * w1, geometry.rw * w2
        return 0.5 * (v1 + v2), (v2 - v1) / geometry.Ld
    v1, v2 = geometry.rw * np.asarray(w1), geometry.rw * np.asarray(w2)   # (1)-(2)
    return 0.5 * (v1 + v2), (v2 - v1) / geometry.Ld                       # (3)-(4)


def wheel_speeds(v, omega, geometry: PlatformGeometry = GEOMETRY):
    """Inverse of :func:`body_velocity` (eq. 7):
    ``w1 = (v - omega Ld/2)/rw``, ``w2 = (v + omega Ld/2)/rw`` (with ``rw = 1`` the rims')."""
    if isinstance(v, float) and isinstance(omega, float):
        half = 0.5 * geometry.Ld * omega
        return (v - half) / geometry.rw, (v + half) / geometry.rw
    half = 0.5 * geometry.Ld * np.asarray(omega)
    return (np.asarray(v) - half) / geometry.rw, (np.asarray(v) + half) / geometry.rw


def integrate_pose(x, y, theta, v, omega, dt: float):
    """Exact integration of the unicycle (eqs. 5-8) over ``dt`` with constant ``(v, omega)``
    (an arc; a straight where ``|omega dt| < 1e-9``): the platform's references and rollouts
    and the simulator's wheel odometry."""
    if all(isinstance(a, float) for a in (x, y, theta, v, omega)):
        th1 = theta + omega * dt
        if abs(omega * dt) < 1e-9:
            mid = theta + 0.5 * omega * dt
            return x + v * dt * math.cos(mid), y + v * dt * math.sin(mid), wrap_angle(th1)
        r = v / omega
        return (x + r * (math.sin(th1) - math.sin(theta)),
                y - r * (math.cos(th1) - math.cos(theta)), wrap_angle(th1))
    omega = np.asarray(omega, dtype=float)
    small = np.abs(omega * dt) < 1e-9
    w_safe = np.where(small, 1.0, omega)
    th1 = theta + omega * dt
    x_arc = x + v / w_safe * (np.sin(th1) - np.sin(theta))
    y_arc = y - v / w_safe * (np.cos(th1) - np.cos(theta))
    mid = theta + 0.5 * omega * dt
    x_lin = x + v * dt * np.cos(mid)
    y_lin = y + v * dt * np.sin(mid)
    return np.where(small, x_lin, x_arc), np.where(small, y_lin, y_arc), wrap_angle(th1)


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)
