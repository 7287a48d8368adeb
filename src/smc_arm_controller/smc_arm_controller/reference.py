"""Desired joint motions ``(q_d, q_d', q_d'')`` for the arm (no rclpy).

* :class:`PaperReference`: section 3.3, ``q_d = (sin t, cos t, t cos t)`` with analytic
  derivatives, on the paper's 5 s horizon; beyond it the third joint's growing amplitude
  levels off (bounded, C1).
* :class:`Setpoint`: a constant configuration.
* :class:`Sine`: ``q_d = c + A sin(2 pi f t)`` per joint (smooth, bounded: any arm).
* :class:`JointTrajectory`: waypoints ``(time_from_start, positions[, velocities])`` like
  ``trajectory_msgs/JointTrajectory``, interpolated by piecewise cubic Hermite splines (C1:
  positions and velocities continuous). Velocities not given are estimated from the
  neighbouring points (zero at the first and last waypoints); after the last point the final
  position is held with zero velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

Desired = tuple[np.ndarray, np.ndarray, np.ndarray]


class Reference:
    """A desired motion as a function of the reference time ``t`` (s, from its start)."""

    name = ""

    def sample(self, t: float) -> Desired:
        raise NotImplementedError


class PaperReference(Reference):
    """``q_d = (sin t, cos t, a(t) cos t)`` (section 3.3: ``a = t`` on the paper's horizon
    ``T`` = 5 s). Beyond ``T`` the amplitude levels off, ``a = T + tau (1 - exp(-(t - T) /
    tau))`` (tau = 1 s: at most 6 rad; ``a`` and ``a'`` continuous at ``T``, so ``q_d`` and
    ``q_d'`` are): ``t cos t`` itself swings the arm ever faster (at 34 s a realtime run's
    reaction tipped the base over)."""

    name = "paper"
    #: The paper's horizon [s] and the time constant [s] of the amplitude's levelling off.
    HORIZON, TAU = 5.0, 1.0

    def amplitude(self, t: float) -> tuple[float, float, float]:
        """``a, a', a''`` at ``t``."""
        T, tau = self.HORIZON, self.TAU
        if t <= T:
            return t, 1.0, 0.0
        decay = math.exp(-(t - T) / tau)
        return T + tau * (1.0 - decay), decay, -decay / tau

    def sample(self, t: float) -> Desired:
        s, c = math.sin(t), math.cos(t)
        a, da, dda = self.amplitude(t)
        q = np.array([s, c, a * c])
        dq = np.array([c, -s, da * c - a * s])
        ddq = np.array([-s, -c, dda * c - 2.0 * da * s - a * c])
        return q, dq, ddq


class Setpoint(Reference):
    """A constant configuration."""

    name = "setpoint"

    def __init__(self, q: Sequence[float]):
        self.q = np.asarray(q, dtype=float)

    def sample(self, t: float) -> Desired:
        z = np.zeros_like(self.q)
        return self.q.copy(), z, z.copy()


class Sine(Reference):
    """``q_d = c + A sin(2 pi f t)``, per joint."""

    name = "sine"

    def __init__(self, center: Sequence[float], amplitude: Sequence[float],
                 frequency: Sequence[float]):
        self.c = np.asarray(center, dtype=float)
        self.a = np.asarray(amplitude, dtype=float)
        self.w = 2.0 * math.pi * np.asarray(frequency, dtype=float)

    def sample(self, t: float) -> Desired:
        s, c = np.sin(self.w * t), np.cos(self.w * t)
        return self.c + self.a * s, self.a * self.w * c, -self.a * self.w * self.w * s


class JointTrajectory(Reference):
    """Piecewise cubic Hermite interpolation of waypoints (C1)."""

    name = "trajectory"

    def __init__(self, times: Sequence[float], positions: Sequence[Sequence[float]],
                 velocities: Sequence[Sequence[float]] | None = None):
        t = np.asarray(times, dtype=float)
        p = np.asarray(positions, dtype=float)
        if t.ndim != 1 or p.ndim != 2 or p.shape[0] != t.size or t.size < 1:
            raise ValueError("a trajectory needs N times and N position vectors")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise ValueError("trajectory times and positions must be finite")
        if t.size > 1 and np.any(np.diff(t) <= 0.0):
            raise ValueError("trajectory times must be strictly increasing")
        if velocities is not None:
            v = np.asarray(velocities, dtype=float)
            if v.shape != p.shape or not np.all(np.isfinite(v)):
                raise ValueError("trajectory velocities must be finite, one per position")
        else:
            v = np.zeros_like(p)
            if t.size > 2:
                # Central differences over non-uniform spacing at interior points.
                v[1:-1] = (p[2:] - p[:-2]) / (t[2:] - t[:-2])[:, None]
        self.t, self.p, self.v = t, p, v

    def sample(self, t: float) -> Desired:
        ts, p, v = self.t, self.p, self.v
        if t <= ts[0] or ts.size == 1:
            z = np.zeros(p.shape[1])
            if t <= ts[0]:
                return p[0].copy(), z, z.copy()
        if t >= ts[-1]:
            z = np.zeros(p.shape[1])
            return p[-1].copy(), z, z.copy()
        i = int(np.searchsorted(ts, t, side="right") - 1)
        h = ts[i + 1] - ts[i]
        u = (t - ts[i]) / h
        p0, p1, m0, m1 = p[i], p[i + 1], v[i] * h, v[i + 1] * h
        # Hermite basis and its first two derivatives with respect to u.
        h00, h10, h01, h11 = 2*u**3 - 3*u**2 + 1, u**3 - 2*u**2 + u, -2*u**3 + 3*u**2, u**3 - u**2
        d00, d10, d01, d11 = 6*u**2 - 6*u, 3*u**2 - 4*u + 1, -6*u**2 + 6*u, 3*u**2 - 2*u
        e00, e10, e01, e11 = 12*u - 6, 6*u - 4, -12*u + 6, 6*u - 2
        q = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        dq = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h
        ddq = (e00 * p0 + e10 * m0 + e01 * p1 + e11 * m1) / (h * h)
        return q, dq, ddq


#: Reference types by name: ``(q0, values) -> Reference``, built at the first valid state
#: after a (re)start, ``q0`` being that state's joint positions and ``values`` the per-joint
#: ``setpoint``, ``amplitude`` and ``frequency``. ``hold`` (the node's default) keeps the arm
#: where it is until it is given a trajectory.
REFERENCES: dict[str, Callable[[np.ndarray, dict[str, np.ndarray]], Reference]] = {
    "hold": lambda q0, r: Setpoint(q0),
    "paper": lambda q0, r: PaperReference(),
    "setpoint": lambda q0, r: Setpoint(r["setpoint"]),
    "sine": lambda q0, r: Sine(r["setpoint"], r["amplitude"], r["frequency"]),
}
