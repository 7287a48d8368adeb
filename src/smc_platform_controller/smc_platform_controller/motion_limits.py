"""Commands the robot can bear (no rclpy): the platform's (v, omega) kept inside the stability
margins of :mod:`smc_platform_controller.stability`, eqs. S5-S7 (docs/laws.md).

The base's acceleration in its own frame is ``a = (v', v omega)`` (forward, and centripetal
toward the left). With the safety factor ``s`` the zero-moment point must stay inside the
support polygon ``P``:

    c_xy - s (h / g) a  in  P                                                        (S5)

For a given lateral acceleration this is an interval of ``v'``, for a given ``v'`` one of
``v omega`` (a line through a convex polygon). Each step the command is limited so that

    v' is inside the interval for the lateral acceleration being held, and
    v omega is inside the intervals for this step's v', for v' = 0 (the command held)
    and for a braking of ``driver_brake`` (a robot driver that loses its commands holds
    the last one for its timeout, then brakes: that must be safe too)               (S6)

and a stop is a ramp: toward zero at the largest deceleration (S5) allows, the curvature
``omega / v`` kept (the base stays on its path while it slows)                       (S7)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smc_platform_controller.stability import Margins

#: A line this close [m] to the polygon still touches it: an acceleration at the edge of its
#: interval puts the ZMP on the polygon's boundary, up to rounding, and the other direction's
#: interval there is a point, not empty (else a turn at full acceleration would drop to zero
#: every other step).
EDGE = 1e-9


def _line_through(polygon, axis: int, value: float) -> tuple[float, float] | None:
    """Where the line ``coordinate[axis] == value`` crosses the convex polygon (within
    :data:`EDGE`): the interval of the other coordinate, or None when it misses it."""
    other = 1 - axis
    hits = []
    n = len(polygon)
    for i in range(n):
        a, b = polygon[i], polygon[(i + 1) % n]
        lo, hi = min(a[axis], b[axis]), max(a[axis], b[axis])
        if not lo - EDGE <= value <= hi + EDGE:
            continue
        if b[axis] == a[axis]:
            hits += [a[other], b[other]]
        else:
            u = min(max((value - a[axis]) / (b[axis] - a[axis]), 0.0), 1.0)
            hits.append(a[other] + u * (b[other] - a[other]))
    return (min(hits), max(hits)) if hits else None


@dataclass(frozen=True)
class Envelope:
    """(S5) for one configuration of the arm: ``c`` the centre of mass (x, y), ``k = s h/g``."""

    polygon: np.ndarray
    c: np.ndarray
    k: float

    def __post_init__(self) -> None:
        # The same numbers as Python floats: the intervals are taken a few times per command,
        # and numpy's scalar indexing made a command's limit 26 us (13.5 on floats).
        object.__setattr__(self, "_vertices", tuple((float(x), float(y))
                                                     for x, y in self.polygon))
        object.__setattr__(self, "_c", (float(self.c[0]), float(self.c[1])))

    @classmethod
    def of(cls, margins: Margins, polygon: np.ndarray, safety: float) -> Envelope:
        return cls(polygon, margins.com[:2].copy(), safety * margins.height / margins.gravity)

    def forward(self, lateral: float) -> tuple[float, float]:
        """The interval of ``v'`` with ``v omega = lateral`` (``(0, 0)``: none is safe)."""
        return self._interval(1, lateral)

    def lateral(self, forward: float) -> tuple[float, float]:
        """The interval of ``v omega`` with ``v' = forward``."""
        return self._interval(0, forward)

    def _interval(self, axis: int, a: float) -> tuple[float, float]:
        """The other axis's accelerations with ``a`` along ``axis`` (0 forward, 1 lateral):
        the ZMP's line ``c[axis] - k a`` through the polygon, mapped back by S5."""
        c = self._c
        span = _line_through(self._vertices, axis, c[axis] - self.k * a)
        if span is None:
            return 0.0, 0.0
        other = c[1 - axis]
        return (other - span[1]) / self.k, (other - span[0]) / self.k


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def limit(env: Envelope, v0: float, w0: float, v: float, w: float, dt: float,
          driver_brake: float) -> tuple[float, float, bool]:
    """(S6): the command ``(v, w)`` after ``(v0, w0)`` sent ``dt`` earlier, kept inside the
    envelope; and whether it had to change."""
    lo, hi = env.forward(v0 * w0)
    v_new = _clip(v, v0 + min(lo, 0.0) * dt, v0 + max(hi, 0.0) * dt)
    a_x = (v_new - v0) / dt if dt > 0.0 else 0.0
    brake = -math.copysign(driver_brake, v_new) if v_new else 0.0
    # The held command (v' = 0), this step and the driver's braking: the admissible set is
    # convex, so these three bound every acceleration in between.
    spans = [env.lateral(a) for a in (a_x, 0.0, brake)]
    lat_lo = min(max(lo for lo, _ in spans), 0.0)
    lat_hi = max(min(hi for _, hi in spans), 0.0)
    w_new = w
    if abs(v_new) > 1e-9:
        w_new = _clip(w, *sorted((lat_lo / v_new, lat_hi / v_new)))
    return v_new, w_new, (v_new != v or w_new != w)


def brake_step(env: Envelope, v0: float, w0: float, dt: float, alpha: float = 4.0
               ) -> tuple[float, float]:
    """(S7): one step of a stop from ``(v0, w0)``: ``v`` toward zero at the largest safe
    deceleration, ``omega`` scaled with it; a turn on the spot slows at ``alpha``."""
    lo, hi = env.forward(v0 * w0)
    if abs(v0) > 1e-9:
        decel = -lo if v0 > 0.0 else hi
        v = max(abs(v0) - max(decel, 0.0) * dt, 0.0) * math.copysign(1.0, v0)
        return v, w0 * v / v0
    return 0.0, math.copysign(max(abs(w0) - alpha * dt, 0.0), w0)
