"""A real robot's signals from the simulated one (no rclpy, no PyBullet), #40:

- :class:`Sampler`: a driver publishing at its own rate, a sample every ``n`` control periods;
- :func:`quantised`: a position as its encoder counts it (E1);
- :class:`EncoderStates`: joint states as an arm's driver publishes them: positions from the
  encoders, velocities differenced from them between samples (E2);
- :class:`WheelOdometry`: odometry integrated from the driven wheels' encoders as
  ros2_controllers' diff_drive_controller does (O1-O3), so wheel slip becomes drift;
- :class:`DelayLine`: a command taking effect ``delay`` after it arrived (D1).

Equations (docs/signals.md):

    q_e = r round(q / r),  r = 2 pi / ticks                                            (E1)
    q'_e(t_k) = (q_e(t_k) - q_e(t_k-1)) / (t_k - t_k-1)                                 (E2)
    ds = R (dphi_r + dphi_l) / 2,  dth = R (dphi_r - dphi_l) / b                      (O1)
    x += ds/dth (sin(th + dth) - sin th),  y -= ds/dth (cos(th + dth) - cos th)      (O2)
    (|dth| < 1e-9: x += ds cos(th + dth/2),  y += ds sin(th + dth/2)),  th += dth
    v = ds / dt_k,  omega = dth / dt_k                                                 (O3)

with ``R`` the wheel radius, ``b`` the wheels' separation, ``dphi`` each side's wheel angle
change (the mean over a side's wheels, each signed to roll forward) between odometry samples
(O2 is diff_drive_controller's exact arc, its second-order Runge-Kutta step on a straight:
the unicycle's exact step, :func:`smc_core.functions.integrate_pose`, with ``v = ds / dt_k``
and ``omega = dth / dt_k``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from smc_core.functions import integrate_pose, quaternion_from_yaw


class Sampler:
    """A sample at every ``n``-th control period of ``period`` seconds, ``n`` the nearest
    whole number to ``1 / (rate period)`` (``rate`` 0: every period). :attr:`rate` is the
    rate that gives."""

    def __init__(self, rate: float, period: float) -> None:
        self.n = 1 if rate <= 0.0 else max(1, round(1.0 / (rate * period)))
        self.rate = 1.0 / (self.n * period)
        self.asked = rate

    def due(self, step: int) -> bool:
        """Whether the state of control period ``step`` (0 the first) carries a sample."""
        return step % self.n == 0

    @property
    def exact(self) -> bool:
        """The asked rate is one the control period divides (within 1e-9)."""
        return self.asked <= 0.0 or abs(self.rate - self.asked) <= 1e-9 * self.asked


def quantised(q: np.ndarray, ticks: int, revolute: np.ndarray) -> np.ndarray:
    """(E1) each revolute joint's position as an encoder of ``ticks`` counts per revolution
    reads it: the nearest count (an encoder whose zero is calibrated to a count's middle,
    so that it errs by half a count at most either way, not by up to a count one way);
    prismatic joints (``revolute`` False) as they are."""
    if ticks <= 0:
        return q
    r = 2.0 * math.pi / ticks
    return np.where(revolute, np.round(q / r) * r, q)


class EncoderStates:
    """(E1, E2) the published joint positions and velocities: with ``ticks`` > 0 the
    positions quantised and the velocities their differences over the time between samples
    (zero at the first); without, the simulator's own."""

    def __init__(self, ticks: int, revolute: Sequence[bool]) -> None:
        self.ticks, self.revolute = int(ticks), np.asarray(revolute, dtype=bool)
        self._last: tuple[float, np.ndarray] | None = None

    def reset(self) -> None:
        self._last = None

    def sample(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.ticks <= 0:
            return q, dq
        qe = quantised(q, self.ticks, self.revolute)
        last, self._last = self._last, (t, qe)
        if last is None or t <= last[0]:
            return qe, np.zeros_like(qe)
        return qe, (qe - last[1]) / (t - last[0])


class WheelOdometry:
    """(O1-O3) the base's pose and twist from its wheels' angles (``wheel_angles``: every
    driven wheel's joint position, the left side's ``n_left`` first, ``signs`` +1 where a
    positive angle rolls the wheel forward), read by encoders of ``ticks`` counts per
    revolution (0: exact), from the pose ``start`` (x, y, yaw: the simulator's at the first
    sample, so that its odom frame starts on the world's)."""

    def __init__(self, radius: float, separation: float, n_left: int, signs: Sequence[float],
                 ticks: int = 0) -> None:
        self.radius, self.separation = float(radius), float(separation)
        self.n_left, self.signs = int(n_left), np.asarray(signs, dtype=float)
        self.ticks = int(ticks)
        self.pose = (0.0, 0.0, 0.0)
        self._last: tuple[float, float, float] | None = None   # t, left angle, right angle

    def reset(self) -> None:
        self._last = None

    def _sides(self, wheel_angles: np.ndarray) -> tuple[float, float]:
        a = quantised(np.asarray(wheel_angles, dtype=float), self.ticks,
                      np.ones(len(self.signs), dtype=bool)) * self.signs
        return float(np.mean(a[:self.n_left])), float(np.mean(a[self.n_left:]))

    def sample(self, t: float, wheel_angles: np.ndarray, start: tuple[float, float, float]
               ) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """The pose ``(x, y, yaw)`` and twist ``(v, omega)`` at the sample of time ``t``."""
        left, right = self._sides(wheel_angles)
        if self._last is None or t <= self._last[0]:
            self.pose = tuple(float(v) for v in start)
            self._last = (t, left, right)
            return self.pose, (0.0, 0.0)
        t0, left0, right0 = self._last
        h = t - t0
        dl, dr = self.radius * (left - left0), self.radius * (right - right0)
        v, w = 0.5 * (dr + dl) / h, (dr - dl) / (self.separation * h)          # (O1, O3)
        self.pose = tuple(float(c) for c in integrate_pose(*self.pose, v, w, h))   # (O2)
        self._last = (t, left, right)
        return self.pose, (v, w)


class DelayLine:
    """(D1) a command arriving at ``t`` takes effect at ``t + delay``: :meth:`at` gives the
    newest command in effect at a time and when it arrived (None before any)."""

    def __init__(self, delay: float) -> None:
        self.delay = float(delay)
        self._queue: deque[tuple[float, Any]] = deque()
        self._current: tuple[float, Any] | None = None

    def clear(self) -> None:
        self._queue.clear()
        self._current = None

    def push(self, t: float, value: Any) -> None:
        self._queue.append((t, value))

    def at(self, t: float) -> tuple[float, Any] | None:
        # 1e-9 s: a command due exactly at a period's start (in sim time, a sum of steps)
        # takes effect then, not a period later
        while self._queue and self._queue[0][0] + self.delay <= t + 1e-9:
            self._current = self._queue.popleft()
        return self._current


#: An odometry message's fields: position (x, y, z), orientation (x, y, z, w), the body
#: twist's linear and angular parts.
OdomFields = tuple[tuple[float, float, float], tuple[float, float, float, float],
                   tuple[float, float, float], tuple[float, float, float]]


@dataclass
class Outgoing:
    """What one control period's state carries: the joint states ``(q, dq)`` and the
    odometry where a sample is due (None otherwise), the ground truth beside odometry from
    the wheels, and the joints' true ``(q, dq)`` beside joint states that are not
    (:attr:`SignalConfig.joint_truth`)."""

    t: float
    joints: tuple[np.ndarray, np.ndarray] | None
    odom: OdomFields | None
    truth: OdomFields | None
    joint_truth: tuple[np.ndarray, np.ndarray] | None = None


#: A real robot's signals as its drivers give them (docs/signals.md, ``demo --signals real``,
#: the study's ``real_signals``): odometry from the wheels' encoders at diff_drive_controller's
#: 50 Hz, joint states at 500 Hz, 4096 encoder counts per revolution, commands taking effect
#: 2 ms after they came (the :class:`SignalConfig` fields).
REAL_SIGNALS: dict[str, Any] = {"odom_source": "wheels", "odom_rate": 50.0,
                                "joint_state_rate": 500.0, "encoder_ticks": 4096,
                                "command_delay": 0.002}


@dataclass(frozen=True)
class SignalConfig:
    """The sim's signal parameters (``odom_source`` ... ``odom_noise``, ``joint_noise``,
    ``command_delay``) and the control period [s]."""

    period: float                       # [s]
    odom_source: str = "ground_truth"   # or "wheels"
    odom_rate: float = 0.0              # [Hz]; 0: every period
    joint_state_rate: float = 0.0       # [Hz]; 0: every period
    encoder_ticks: int = 0              # per revolution; 0: exact
    odom_noise: float = 0.0             # std on the twist [m/s, rad/s]
    joint_noise: float = 0.0            # std on the positions [rad]
    command_delay: float = 0.0          # [s] (taken by the command inputs, D1)

    @classmethod
    def of(cls, period: float, values: Mapping[str, Any]) -> SignalConfig:
        """From parameters (the sim node's, or a dict of them): the fields they name, the
        rest at their defaults; every other parameter ignored."""
        return cls(period, **{f.name: values[f.name] for f in fields(cls)
                              if f.name != "period" and f.name in values})

    @property
    def odom_truth(self) -> bool:
        """The odometry is not the ground truth: that goes out beside it."""
        return self.odom_source == "wheels"

    @property
    def joint_truth(self) -> bool:
        """The joint states' positions are not the truth (encoders, noise): it goes out beside
        them."""
        return self.encoder_ticks > 0 or self.joint_noise > 0.0

    @property
    def ideal(self) -> bool:
        """Every state exact and at every control period, every command at once (the
        default)."""
        return (self.odom_source == "ground_truth" and self.odom_rate <= 0.0
                and self.joint_state_rate <= 0.0 and self.encoder_ticks <= 0
                and self.odom_noise <= 0.0 and self.joint_noise <= 0.0
                and self.command_delay <= 0.0)


class RobotSignals:
    """Each control period's outgoing state (:class:`Outgoing`) from the simulator's: the
    samples at their rates (:class:`Sampler`), noise (``joint_noise`` on the positions,
    ``odom_noise`` on the odometry's twist), the encoders (:class:`EncoderStates`), the
    odometry from the ground truth or from the wheels (:class:`WheelOdometry`: the first
    ``n_wheels`` joints of the state are the driven wheels). Computed once per period, so a
    state sent again is the same state."""

    def __init__(self, c: SignalConfig, revolute: Sequence[bool], wheels: WheelOdometry,
                 n_wheels: int, rng: np.random.Generator) -> None:
        self.config, self._rng, self._n_wheels = c, rng, n_wheels
        self.odom_sampler = Sampler(c.odom_rate, c.period)
        self.joint_sampler = Sampler(c.joint_state_rate, c.period)
        self.encoders = EncoderStates(c.encoder_ticks, revolute)
        self.wheels = wheels
        self._out: Outgoing | None = None

    def reset(self) -> None:
        self.encoders.reset()
        self.wheels.reset()
        self._out = None

    def at(self, t: float, q: np.ndarray, dq: np.ndarray, truth: OdomFields,
           yaw: float, height: float) -> Outgoing:
        """The state of the period starting at ``t`` (the same object again for the same
        ``t``) from the simulator's joint positions and velocities and its base (``truth``,
        its heading ``yaw``); odometry from the wheels is planar at ``height``."""
        if self._out is not None and self._out.t == t:
            return self._out
        c = self.config
        step = round(t / c.period)
        joints = odom = ground = joint_truth = None
        if self.joint_sampler.due(step):
            noisy = q + self._rng.normal(0.0, c.joint_noise, q.shape) if c.joint_noise else q
            joints = self.encoders.sample(t, noisy, dq)
            if c.joint_truth:
                joint_truth = (q.copy(), dq.copy())
        if self.odom_sampler.due(step):
            if c.odom_source == "wheels":
                (x, y, th), (v, w) = self.wheels.sample(t, q[:self._n_wheels],
                                                        (truth[0][0], truth[0][1], yaw))
                odom = ((x, y, height), quaternion_from_yaw(th), (v, 0.0, 0.0), (0.0, 0.0, w))
                ground = truth
            else:
                odom = truth
            if c.odom_noise > 0.0:
                dv, dw = self._rng.normal(0.0, c.odom_noise, 2)
                lin, ang = odom[2], odom[3]
                odom = (odom[0], odom[1], (lin[0] + float(dv), lin[1], lin[2]),
                        (ang[0], ang[1], ang[2] + float(dw)))
        self._out = Outgoing(t, joints, odom, ground, joint_truth)
        return self._out


__all__ = ["REAL_SIGNALS", "DelayLine", "EncoderStates", "OdomFields", "Outgoing",
           "RobotSignals", "Sampler", "SignalConfig", "WheelOdometry", "quantised"]
