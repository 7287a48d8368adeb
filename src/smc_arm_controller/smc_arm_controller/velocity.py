"""The arm's joint positions and velocities from a driver's encoders (no rclpy), #40: an
observer of ``(q, q')`` driven by the arm's model, for joint states whose positions come
quantised (a velocity differenced from 4096 counts per revolution at 500 Hz moves in steps of
0.77 rad/s) or slow.

Between the samples ``t_k-1`` and ``t_k`` (``h`` apart) the observer predicts with the
model's acceleration under the torque in effect then (the command sent at least ``delay``
before the interval began, less the base's coupling torque), and corrects with the measured
position:

    a = R(q)^-1 (tau - tau_c - M(q) xi - g(q))  at (q^, q'^)                           (V1)
    q_p = q^ + q'^ h + a h^2 / 2,   q'_p = q'^ + a h
    r = q_m - q_p,   q^ = q_p + alpha r,   q'^ = q'_p + (beta / h) r                    (V2)
    alpha = 1 - p^2,   beta = (1 - p)^2,   p = exp(-omega h)                             (V3)

With encoders of known resolution ``c`` (``2 pi / ticks``, read to the nearest count, so the
true position is within ``c / 2`` of the reading) the residual inside that interval is no
evidence against the prediction, and only what lies beyond it corrects (a set-membership
correction):

    r  <-  r - clip(r, -c / 2, c / 2)                                                  (V4)

With the model right it is finer than the count (a joint swinging 0.5 rad at 2 rad/s, 4096
counts at 500 Hz: 0.036 of a count RMS from the truth, against 0.135 with every residual
correcting); the price is a model error's: the estimate then rides the count's edge (that
swing, its model 10 rad/s^2 wrong: 1.03 counts RMS against 0.54). The paper scenario's
REAL signals: docs/signals.md.

V3 puts both poles of the error's dynamics at ``p``, the discrete image of a double pole at
``-omega`` (``bandwidth``): the estimate follows the measurement within about ``3/omega``,
and the quantisation's noise reaches the velocity scaled by about ``omega`` instead of
``1/h``. A model error (a payload, friction it does not know) becomes a lag of the order of
``(its acceleration) / omega^2``, which the sliding-mode terms then carry.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

#: A time between samples beyond this [s] (a partition, a stall) restarts the observer from
#: the measurement: its prediction over the gap would be a guess.
GAP = 0.1
#: Commands kept for the delay's look-up.
COMMANDS = 64


class JointObserver:
    """(V1-V3) for ``n`` joints at ``bandwidth`` [rad/s]; the commands take effect ``delay``
    [s] after the state they answer."""

    def __init__(self, n: int, bandwidth: float, delay: float = 0.0,
                 encoder_ticks: int = 0) -> None:
        self.n, self.bandwidth, self.delay = n, float(bandwidth), float(delay)
        #: Half a count [rad] (V4); 0: every residual corrects.
        self.half_count = math.pi / encoder_ticks if encoder_ticks > 0 else 0.0
        self._t: float | None = None
        self._q = np.zeros(n)
        self._v = np.zeros(n)
        self._sent: deque[tuple[float, np.ndarray]] = deque(maxlen=COMMANDS)

    def reset(self) -> None:
        self._t = None
        self._sent.clear()

    def sent(self, t: float, tau: np.ndarray) -> None:
        """The command answering the state of time ``t``."""
        self._sent.append((t, np.asarray(tau, dtype=float).copy()))

    def _torque(self, t0: float) -> np.ndarray | None:
        """The command in effect at ``t0``: the newest sent at least :attr:`delay` before."""
        for t_sent, tau in reversed(self._sent):
            if t_sent + self.delay <= t0 + 1e-9:
                return tau
        return None

    def update(self, t: float, q_m: np.ndarray, dq_m: np.ndarray,
               accel: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
               ) -> tuple[np.ndarray, np.ndarray]:
        """The estimate at the sample of time ``t`` with the measured ``q_m`` (``dq_m``, the
        driver's velocities, only to start from); ``accel(q, q', tau)`` is V1's model
        acceleration (the coupling included by the caller)."""
        q_m = np.asarray(q_m, dtype=float)
        t0 = self._t
        if t0 is None or not t0 < t <= t0 + GAP or not np.all(np.isfinite(self._v)):
            self._t, self._q = t, q_m.copy()
            self._v = np.where(np.isfinite(dq_m), np.asarray(dq_m, dtype=float), 0.0)
            return self._q.copy(), self._v.copy()
        h = t - t0
        tau = self._torque(t0)
        a = np.zeros(self.n) if tau is None else np.asarray(accel(self._q, self._v, tau))
        if not np.all(np.isfinite(a)):
            a = np.zeros(self.n)
        q_p = self._q + self._v * h + 0.5 * a * h * h                             # (V1)
        v_p = self._v + a * h
        p = math.exp(-self.bandwidth * h)                                          # (V3)
        r = q_m - q_p                                                              # (V2)
        if self.half_count > 0.0:
            r = r - np.clip(r, -self.half_count, self.half_count)                  # (V4)
        self._q = q_p + (1.0 - p * p) * r
        self._v = v_p + ((1.0 - p) ** 2 / h) * r
        self._t = t
        return self._q.copy(), self._v.copy()


class VelocityInput:
    """The node's ``velocity.*``: the joint states as measured, or through a
    :class:`JointObserver` (rebuilt when its parameters or the joint count change)."""

    def __init__(self) -> None:
        self.observer: JointObserver | None = None
        self._key: tuple | None = None

    def configure(self, v: Any, n: int) -> None:
        key = (v.estimate, v.bandwidth, v.delay, v.encoder_ticks, n)
        if key != self._key:
            self._key = key
            self.observer = (JointObserver(n, v.bandwidth, v.delay, v.encoder_ticks)
                             if v.estimate == "observer" else None)

    def reset(self) -> None:
        if self.observer is not None:
            self.observer.reset()

    def estimate(self, t: float, q: np.ndarray, dq: np.ndarray, model: Any, base: Any
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The positions and velocities of the state of time ``t`` for the laws; ``model``
        gives V1's acceleration (its coupling with the base's motion ``base`` taken off the
        torque)."""
        if self.observer is None:
            return q, dq

        def accel(qh: np.ndarray, vh: np.ndarray, tau: np.ndarray) -> np.ndarray:
            if base is not None:
                tau = tau - model.coupling(qh, vh, base)
            return model.forward_dynamics(qh, vh, tau)
        return self.observer.update(t, q, dq, accel)

    def sent(self, t: float, tau: np.ndarray) -> None:
        if self.observer is not None:
            self.observer.sent(t, tau)


__all__ = ["GAP", "JointObserver", "VelocityInput"]
