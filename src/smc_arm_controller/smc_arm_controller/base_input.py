"""The base's motion as the arm controller sees it (no rclpy): twist samples from odometry
(or the commanded base velocity), their acceleration by a filtered derivative, and the rule
that picks the sample for a state.

Each sample carries a time in the state inputs' time base (the message's stamp, or the
controller's latest state time for an unstamped command). For the state of time ``t`` the
controller takes the newest sample *older* than ``t``: a simulator publishes a state's
joint states before its odometry, so the odometry of the same step may or may not have
arrived, while the step before's always has; the rule makes a lockstep run the same run
every time. A sample older than ``timeout`` at ``t``, none at all, or a non-finite one: no
base motion (the arm is controlled as on a fixed base) and the reason.

The acceleration is the derivative of the twist's components between consecutive samples,
of the last ``agree`` derivatives the part they all agree on,

    a = s min(|r_1|, ..., |r_n|)  when every r_i has the sign s, else 0                (B5)

(a minmod: a steady acceleration passes, a jolt of fewer than ``n`` samples, a contact's
kick or a bump, is not fed forward as if it lasted), low-passed with time constant
``filter_tau`` (``dv/dt`` of a 1 kHz odometry is mostly noise; a commanded velocity has
none). With a :class:`~smc_arm_controller.drive.BaseDrive`
(the driver's ramps of the commanded velocity, B1-B4) the acceleration is the drive's over
the coming interval instead, and the twist the sample's plus the drive's change since the
sample's time (odometry gives the level, the commands its change between samples).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.drive import BaseDrive
from smc_arm_controller.task import BasePose

#: Samples kept: enough for the state of a step to find the step before's.
HISTORY = 8


def agreed(raws: Sequence[float]) -> float:
    """(B5) the part of the derivatives ``raws`` they all agree on."""
    if all(r > 0.0 for r in raws):
        return min(raws)
    if all(r < 0.0 for r in raws):
        return max(raws)
    return 0.0


class BaseMotionInput:
    def __init__(self, source: str, timeout: float, filter_tau: float,
                 drive: BaseDrive | None = None, agree: int = 1) -> None:
        self.source, self.timeout, self.filter_tau = source, timeout, filter_tau
        self.agree = agree
        #: The last ``agree`` raw derivatives, newest last (B5); and as before the last.
        self._raws: tuple[tuple[float, float, float], ...] = ()
        self._raws_before = self._raws
        #: The driver's model beside odometry, fed the commands the driver took
        #: (:meth:`command`); None: the acceleration is the twist's derivative.
        self.drive = drive
        #: Why the latest motion's acceleration is the twist's derivative, not the drive's.
        self.drive_reason = ""
        # Each sample: its time, its motion, its pose, the drive's twist at its time.
        self._samples: deque[tuple[float, BaseMotion, BasePose | None,
                                   tuple[float, float] | None]] = deque(maxlen=HISTORY)
        self._last: tuple[float, float, float, float] | None = None   # t, vx, vy, omega
        self._before: tuple[float, float, float, float] | None = None  # the one before it
        self._accel = self._accel_before = (0.0, 0.0, 0.0)
        #: Why the latest state got no base motion ("" when it got one).
        self.reason = f"no {source} yet"

    def add(self, t: float, vx: float, vy: float, omega: float,
            pose: BasePose | None = None) -> str:
        """A twist sample of time ``t`` (with the base's pose, from odometry); returns why it
        is refused ("" when taken). A sample not newer than the last one restarts the
        derivative (a reset)."""
        if not all(map(math.isfinite, (t, vx, vy, omega))):
            return f"non-finite {self.source} twist {[vx, vy, omega]}"
        if pose is not None and not all(map(math.isfinite, (pose.x, pose.y, pose.z,
                                                            pose.yaw))):
            return f"non-finite {self.source} pose {pose}"
        last = self._last
        if last is not None and t == last[0]:
            # Another sample of the same time (an unstamped command taking the latest state's
            # time): it replaces that one, its derivative taken against the one before.
            self._samples.pop()
            last, self._accel = self._before, self._accel_before
            self._raws = self._raws_before
        self._accel_before, self._raws_before = self._accel, self._raws
        if last is None or t < last[0]:
            if last is not None:
                self._samples.clear()
                if self.drive is not None:
                    self.drive.reset()   # the time went back: the odometry restarts it
            self._accel, self._raws = (0.0, 0.0, 0.0), ()
        else:
            dt = t - last[0]
            k = dt / (self.filter_tau + dt)
            self._raws = (*self._raws, ((vx - last[1]) / dt, (vy - last[2]) / dt,
                                        (omega - last[3]) / dt))[-self.agree:]
            raw = tuple(agreed(c) for c in zip(*self._raws, strict=True))
            self._accel = tuple(a + k * (r - a) for a, r in zip(self._accel, raw, strict=True))
        self._before, self._last = last, (t, vx, vy, omega)
        ax, ay, alpha = self._accel
        self._samples.append((t, BaseMotion(vx, vy, omega, ax, ay, alpha), pose,
                              self._drive_twist(t, vx, omega)))
        return ""

    def command(self, t: float, v: float, omega: float) -> str:
        """The velocity command the driver took at ``t`` (its ``cmd_vel_out``), for the
        drive; returns why it is refused."""
        if not all(map(math.isfinite, (t, v, omega))):
            return f"non-finite command {[v, omega]}"
        if self.drive is not None:
            self.drive.command(t, v, omega)
        return ""

    def _drive_twist(self, t: float, v: float, omega: float) -> tuple[float, float] | None:
        """The drive's twist at a sample's time (the model started on the first sample)."""
        if self.drive is None:
            return None
        self.drive.start(t, v, omega)
        return self.drive.twist_at(t, t)

    def motion(self, t: float, h: float = 0.0) -> BaseMotion | None:
        """The base's motion for the state of time ``t`` (``h`` after the state before): the
        newest sample older than ``t`` and at most :attr:`timeout` old, or None
        (:attr:`reason` says why); with the drive (its commands fresh) its acceleration over
        ``[t, t + h]`` and its twist's change since the sample."""
        sample = self._pick(t)
        if sample is None:
            return None
        stamp, m, _, at_sample = sample
        self.drive_reason = ""
        if self.drive is None or at_sample is None:
            return m
        newest = self.drive.newest()
        d = None if newest is None or t - newest > self.timeout else self.drive.motion(t, h)
        if d is None:
            self.drive_reason = ("no /cmd_vel_out for the drive yet" if newest is None else
                                 f"/cmd_vel_out {t - newest:.3f} s old (base_motion.timeout "
                                 f"{self.timeout} s)")
            return m
        v, omega, a, alpha = d
        return BaseMotion(m.vx + v - at_sample[0], m.vy, m.omega + omega - at_sample[1],
                          a, 0.0, alpha)

    def pose(self, t: float) -> BasePose | None:
        """The base's pose at ``t``: the sample :meth:`motion` picks, advanced from its time
        to ``t`` with its twist (the state is newer than its odometry: without this the tool
        would lag the base by ``v dt``). None without one, or from a source without poses."""
        sample = self._pick(t)
        if sample is None:
            return None
        stamp, motion, pose, _ = sample
        if pose is None:
            self.reason = f"{self.source} carries no pose"
            return None
        return pose.advanced(motion, t - stamp)

    def _pick(self, t: float) -> tuple | None:
        older = [s for s in self._samples if s[0] < t]
        if not older:
            newest = self._samples[-1][0] if self._samples else None
            self.reason = (f"no {self.source} yet" if newest is None else
                           f"no {self.source} older than the state (newest at "
                           f"{newest:.3f} s, state at {t:.3f} s)")
            return None
        stamp = older[-1][0]
        if t - stamp > self.timeout:
            self.reason = (f"{self.source} stale: {t - stamp:.3f} s old (base_motion.timeout "
                           f"{self.timeout} s)")
            return None
        self.reason = ""
        return older[-1]

    def reset(self) -> None:
        """Forget every sample (the state inputs' time went back)."""
        self._samples.clear()
        self._last = self._before = None
        self._accel = self._accel_before = (0.0, 0.0, 0.0)
        if self.drive is not None:
            self.drive.reset()
        self.reason = f"no {self.source} yet"
