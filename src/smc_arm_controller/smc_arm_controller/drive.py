"""The base's driver as the arm controller models it (no rclpy), #40: the base's acceleration
between slow odometry samples, from the velocity commands the driver ramps.

A platform law answering 50 Hz odometry sends a velocity step every 20 ms; the driver ramps
each wheel to its new speed at its acceleration limit, so the base accelerates in pulses (2
m/s^2 for ``dv / 2`` seconds on the default robot) that the odometry, one mean twist per 20
ms, cannot show. The coupling feed-forward differencing the odometry then feeds the mean of the
last interval, up to 20 ms late, and the arm carries the pulses by feedback alone. Knowing the
commands and the driver's limit the pulses are known ahead:

    s_L = v - omega d / 2,   s_R = v + omega d / 2   (each side's rim speed, eq. 7)      (B1)
    s'  = clip((s* - s) / dt, -A, A)                  (s* the command acting then)       (B2)
    a command the driver took at t_c acts from t_c + delay                               (B3)
    (v, omega) = ((s_L + s_R) / 2, (s_R - s_L) / d)   (eqs. 3-4),
    a = mean of (v', omega') over the coming interval [t, t + h]                         (B4)

(eqs. 1-7 by :func:`smc_core.functions.wheel_speeds` and ``body_velocity`` at a unit radius).

B2 in continuous time (the ramp is exact between command times). ``A`` is the driver's rim
acceleration (the simulator's ``wheel_accel_limit`` times the wheel radius), ``d`` the
wheels' separation. The commands are those the driver took, stamped with when
(diff_drive_controller's ``~/cmd_vel_out``). A state of time ``t`` takes only commands
stamped before ``t`` (the rule of :mod:`~smc_arm_controller.base_input`: one of the same
state's time may or may not have arrived), and a command arriving after a newer state was
answered acts from then on (the past is not rewritten). diff_drive_controller's stop on a
command timeout shows as the zero command it then publishes; a driver that stops without
saying so (the sim brakes) leaves its newest command older than the base-motion timeout, and
the drive unused (the odometry's derivative again).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from smc_core.functions import PlatformGeometry, body_velocity, wheel_speeds

#: Commands kept that have not yet taken effect (a delay of this many command periods).
PENDING = 64


@dataclass
class _Sides:
    """The two sides' rim speeds at time ``t`` and the targets they ramp to."""

    t: float
    left: float
    right: float
    target_left: float
    target_right: float

    def advanced(self, t: float, a: float) -> _Sides:
        """(B2) from :attr:`t` to ``t`` at ``a`` toward the targets (no command between)."""
        step = a * max(t - self.t, 0.0)

        def ramp(s: float, target: float) -> float:
            return s + min(max(target - s, -step), step)
        return _Sides(t, ramp(self.left, self.target_left), ramp(self.right, self.target_right),
                      self.target_left, self.target_right)


class BaseDrive:
    """(B1-B4) for a driver of rim acceleration ``acceleration`` [m/s^2], wheels
    ``separation`` [m] apart, commands acting ``delay`` [s] after their stamp."""

    def __init__(self, acceleration: float, separation: float, delay: float = 0.0) -> None:
        self.a, self.d, self.delay = float(acceleration), float(separation), float(delay)
        #: The wheels as rims (unit radius): eqs. 1-7 between rim and body speeds.
        self._rims = PlatformGeometry(1.0, self.d)
        self._pending: deque[tuple[float, float, float]] = deque(maxlen=PENDING)
        self._sides: _Sides | None = None
        self._newest: float | None = None   # the newest command's stamp

    def reset(self) -> None:
        self._pending.clear()
        self._sides = self._newest = None

    def start(self, t: float, v: float, omega: float) -> None:
        """The driver's state at ``t`` when nothing is known yet (the base's measured twist,
        or rest): its ramps start from there."""
        if self._sides is None:
            left, right = wheel_speeds(float(v), float(omega), self._rims)
            self._sides = _Sides(t, left, right, left, right)

    def command(self, t: float, v: float, omega: float) -> None:
        """The command answering the state of time ``t`` (it acts from ``t + delay``); a
        stamp older than the newest restarts the model (the time went back)."""
        if self._newest is not None and t < self._newest:
            self.reset()
        self._newest = t
        self._pending.append((t, float(v), float(omega)))

    def newest(self) -> float | None:
        """The newest command's stamp (None before one)."""
        return self._newest

    def motion(self, t: float, h: float) -> tuple[float, float, float, float] | None:
        """(B4) ``(v, omega, v', omega')`` at the state of time ``t``, the accelerations the
        mean over ``[t, t + h]``; None before the model has a state. The model moves on to
        ``t`` (a later state never takes a command stamped before this one that is not here
        yet)."""
        if self._sides is None:
            return None
        now = self._at(t, t)
        later = self._at(t + max(h, 1e-6), t)
        self._commit(now, t)
        v, omega = body_velocity(now.left, now.right, self._rims)
        dv, domega = body_velocity(later.left - now.left, later.right - now.right,
                                   self._rims)
        dt = later.t - now.t
        return v, omega, dv / dt, domega / dt

    def twist_at(self, t: float, cutoff: float) -> tuple[float, float] | None:
        """The model's ``(v, omega)`` at ``t`` (not before its state), with the commands
        stamped before ``cutoff``."""
        if self._sides is None:
            return None
        s = self._at(max(t, self._sides.t), cutoff)
        return body_velocity(s.left, s.right, self._rims)

    def _at(self, t: float, cutoff: float) -> _Sides:
        """The sides at ``t`` from the model's state, the commands stamped before ``cutoff``
        acting from their stamp plus the delay."""
        s = self._sides
        for stamp, v, omega in self._pending:
            if stamp >= cutoff:
                break
            acts = stamp + self.delay
            if acts > t:
                break
            s = s.advanced(max(acts, s.t), self.a)
            s.target_left, s.target_right = wheel_speeds(v, omega, self._rims)
        return s.advanced(t, self.a)

    def _commit(self, state: _Sides, cutoff: float) -> None:
        """The model's state moves to ``state``; the commands that acted are dropped."""
        while self._pending and self._pending[0][0] < cutoff and (
                self._pending[0][0] + self.delay <= state.t):
            self._pending.popleft()
        self._sides = state


__all__ = ["BaseDrive"]
