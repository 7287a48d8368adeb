"""The arm's bounded return to its reference after a gap in its state input (no rclpy).

After a partition or a stall the reference has moved on while the arm was held still by its
driver: tracked at once, the error is closed by the law at full torque, and the arm's swing
throws the base over (docs/laws.md, #28). Instead, the first state after a gap longer than
``gap`` starts a blend (eqs. R1-R2, docs/laws.md)::

    q_r(t) = q_d(t) + h(t - t0),    h(0) = q(t0) - q_d(t0),  h'(0) = dq(t0) - dq_d(t0),
                                    h''(0) = 0,  h(T) = h'(T) = h''(T) = 0            (R1)

a quintic in ``s = tau / T`` per joint, so the error the law sees starts at zero and the
reference rejoins ``q_d`` with the offset's acceleration at most ``acceleration``::

    h(tau) = h0 g(s) + T v0 f(s),   |h''| <= 10/sqrt(3) |h0| / T^2 + F |v0| / T  (R2)

with ``g = 1 - 10 s^3 + 15 s^4 - 6 s^5``, ``f = s - 6 s^3 + 8 s^4 - 3 s^5`` and ``F`` the
largest ``|f''|`` on ``[0, 1]``; ``T`` is the smallest duration (one for all joints, so the
arm moves as one) that keeps R2's bound within ``acceleration``.
"""

from __future__ import annotations

import math

import numpy as np

#: max |g''| on [0, 1]: g'' = -60 s + 180 s^2 - 120 s^3, extreme at s = 1/2 -+ 1/sqrt(12).
G2_MAX = 10.0 / math.sqrt(3.0)
#: max |f''| on [0, 1]: f'' = -36 s + 96 s^2 - 60 s^3, extreme where its derivative
#: -36 + 192 s - 180 s^2 is zero, at s = (8 - sqrt 19) / 15 = 0.243 (3.94; at the other root,
#: 0.824, f'' is 0.78).
_S = (8.0 - math.sqrt(19.0)) / 15.0
F2_MAX = 36.0 * _S - 96.0 * _S**2 + 60.0 * _S**3
del _S

Desired = tuple[np.ndarray, np.ndarray, np.ndarray]


def blend_duration(h0: np.ndarray, v0: np.ndarray, acceleration: float,
                   shortest: float = 0.0) -> float:
    """The smallest ``T >= shortest`` whose R2 bound is within ``acceleration`` for every
    joint: the positive root of ``G2_MAX |h0| x^2 + F2_MAX |v0| x = acceleration``,
    ``x = 1/T``, taken over the joints, as ``2 acceleration / (b + sqrt(b^2 + 4 a
    acceleration))`` (the same root, without the cancellation of ``-b + sqrt(...)`` and, with
    ``hypot``, without overflow for any finite state: a fuzzed 1e300 rad gives a long blend,
    not an infinite one)."""
    T = shortest
    for hi, vi in zip(h0.tolist(), v0.tolist(), strict=True):
        a, b = G2_MAX * abs(hi), F2_MAX * abs(vi)
        if a == 0.0 and b == 0.0:
            continue
        x = 2.0 * acceleration / (b + math.hypot(b, 2.0 * math.sqrt(a * acceleration)))
        if x > 0.0:
            T = max(T, 1.0 / x)
    return T


class Rejoin:
    """The blend R1 after a gap: :meth:`apply` maps each state's desired ``(q_d, dq_d,
    ddq_d)`` to the one to track (unchanged outside a blend)."""

    def __init__(self, gap: float, acceleration: float) -> None:
        self.gap, self.acceleration = gap, acceleration
        self._t0: float | None = None
        self._h0 = self._v0 = np.zeros(0)
        self.T = 0.0
        #: How many blends were started (diagnostics, tests).
        self.count = 0

    @property
    def active(self) -> bool:
        return self._t0 is not None

    def cancel(self) -> None:
        """A new reference or a reset: nothing to rejoin."""
        self._t0 = None

    def start(self, t0: float, q: np.ndarray, dq: np.ndarray, desired: Desired) -> None:
        q_d, dq_d, _ = desired
        self._h0, self._v0 = q - q_d, dq - dq_d
        self.T = blend_duration(self._h0, self._v0, self.acceleration)
        self._t0 = t0 if self.T > 0.0 else None
        self.count += 1

    def apply(self, t: float, dt: float, q: np.ndarray, dq: np.ndarray,
              desired: Desired) -> Desired:
        """Start a blend when this state comes more than ``gap`` after the previous one
        (``dt``; ``gap`` 0: never), then the blended reference until it has rejoined."""
        if self.gap > 0.0 and dt > self.gap:
            self.start(t, q, dq, desired)
        if self._t0 is None:
            return desired
        tau = t - self._t0
        if tau >= self.T or tau < 0.0:
            self._t0 = None
            return desired
        s, T = tau / self.T, self.T
        g = (1.0 - 10.0 * s**3 + 15.0 * s**4 - 6.0 * s**5,
             (-30.0 * s**2 + 60.0 * s**3 - 30.0 * s**4) / T,
             (-60.0 * s + 180.0 * s**2 - 120.0 * s**3) / T / T)
        f = ((s - 6.0 * s**3 + 8.0 * s**4 - 3.0 * s**5) * T,
             1.0 - 18.0 * s**2 + 32.0 * s**3 - 15.0 * s**4,
             (-36.0 * s + 96.0 * s**2 - 60.0 * s**3) / T)
        return tuple(d + self._h0 * gk + self._v0 * fk for d, gk, fk in
                     zip(desired, g, f, strict=True))

    def message(self, t: float) -> str:
        if self._t0 is None:
            return ""
        return f"rejoining the reference ({t - self._t0:.2f} of {self.T:.2f} s)"
