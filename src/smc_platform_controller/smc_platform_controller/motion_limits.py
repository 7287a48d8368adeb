"""Commands the robot can bear (no rclpy): the platform's (v, omega) kept inside the stability
margins of :mod:`smc_platform_controller.stability`, eqs. S5-S7 (docs/laws.md).

The centre of mass ``c`` (x, y in the base's frame, the axle's middle the origin) of a base
at ``(v, omega)`` accelerating at ``(v', alpha = omega')`` accelerates at

    a = (v' - alpha c_y - omega^2 c_x,  v omega + alpha c_x - omega^2 c_y)            (S5a)

(the axle's own acceleration, the yaw acceleration swinging ``c`` about the axle, the spin
pulling it toward the axle). With the safety factor ``s`` the zero-moment point must stay
inside the support polygon ``P`` (no contact lifts) and, with the factor ``s_t``, inside the
traction region ``T`` (every driven wheel loaded, S2b):

    c_xy - s (h / g) a  in  P,     c_xy - s_t (h / g) a  in  T                         (S5)

Each step, from the command ``(v0, omega0)`` sent ``dt`` earlier (S6):

    omega  first, the speed held at v0: this step (alpha = (omega - omega0)/dt), the
       command held afterwards with any yaw acceleration |alpha| <= alpha_r, and the
       driver's braking at ``driver_brake`` from it (a robot driver that loses its commands
       holds the last one for its timeout, then brakes: that must be safe) inside; omega
       moves toward the law's turn rate only, never away;
    v  then, omega as found: this step (v' = (v - v0)/dt), the command held with
       |alpha| <= alpha_r and the braking inside

so every command held leaves room to change the turn rate at ``alpha_r`` either way: at
the lateral limit turning less swings the centre of mass outward (``alpha c_x``, c behind
the axle), and without that reserve the base could not leave its turn. Each condition is a
line of accelerations through convex regions, an interval; ``omega^2`` is linearised about
omega0 within a step, and the turn rate found is then checked with the spin as it is. A
stop is a ramp: toward zero at the largest deceleration S5 allows, the curvature
``omega / v`` kept (the base stays on its path)                                          (S7)

The command a step starts from is where the driver is, not only what it was told: a driver
that ramps each wheel at its own limit lags a command that asks more, and then catches up at
its own rate, which the envelope never saw (with both sides ramping alike the turn rate
stays where it was, then jumps when one side arrives). So each side's rim speed in the
command ``(v0, omega0)``, ``u = v0 -+ omega0 b / 2`` (separation ``b``), is first kept within
``lead`` of that side's measured rim speed ``m`` (the driven wheels' joint speeds, G4):

    u'  =  min(max(u, m - lead), m + lead)                                             (S9)

and the step starts from the ``(v0, omega0)`` of ``u'``. A driver that keeps up is never
more than a sample's worth behind (``lead`` covers that): S9 leaves its command as it was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from smc_core.functions import PlatformGeometry, body_velocity, wheel_speeds
from smc_platform_controller.stability import Margins

#: A point this close [m] outside a region still counts as inside: an acceleration at the
#: edge of its interval puts the ZMP on the boundary, up to rounding, and the other
#: direction's interval there is a point, not empty (else a turn at full acceleration would
#: drop to zero every other step).
EDGE = 1e-9

Interval = tuple[float, float]
#: The base's motion as the envelope sees it, ``(v', alpha, omega^2, v omega)``: the centre
#: of mass's acceleration (S5a) and the arm's coupling torques (S8) are linear in these.
Features = tuple[float, float, float, float]
#: Lines of features of one direction ``df``: ``(df, f0, reserve, brakes)``
#: (:meth:`Envelope.window`).
Group = tuple[Features, Features, float | None, Sequence[float]]


@dataclass(frozen=True)
class TorqueBounds:
    """(S8) at one pose of the arm: the coupling torques ``tau_c = K f`` the base's motion
    ``f`` demands of the arm joints (rows of ``K``: one per joint) must stay within
    ``[lo, hi]`` (the joint's limit less its gravity torque and the reserve), each row taken
    relative to ``scale`` (the joint's limit: the tolerance EDGE is then a fraction of it)."""

    K: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    scale: np.ndarray


@dataclass(frozen=True)
class Envelope:
    """(S5) for one configuration of the arm: ``c`` the centre of mass (x, y), ``k = s h/g``
    for the support polygon; with ``traction`` (S2b) also ``c - k_traction a`` inside it;
    with ``torque`` the arm's coupling torques within their bounds (S8). Polygons
    counter-clockwise. Every condition is a half-space of the features ``f`` (``w . f + b
    >= 0``)."""

    polygon: np.ndarray
    c: np.ndarray
    k: float
    traction: np.ndarray | None = None
    k_traction: float = 0.0
    torque: TorqueBounds | None = None

    def __post_init__(self) -> None:
        # Python floats: the spans are taken a dozen times per command, and numpy's scalar
        # indexing is slow. Each edge as a half-plane n . z <= b (outward unit n, b with
        # EDGE), for z = c - k a: k n . a >= n . c - b; a = (f1 - f2 c_y - f3 c_x,
        # f4 + f2 c_x - f3 c_y) (S5a) makes it a half-space of f.
        cx, cy = float(self.c[0]), float(self.c[1])
        regions = [(self.polygon, self.k)]
        if self.traction is not None:
            regions.append((self.traction, self.k_traction))
        planes = []
        for polygon, k in regions:
            pts = [(float(x), float(y)) for x, y in polygon]
            for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1], strict=True):
                nx, ny = by - ay, ax - bx
                norm = math.hypot(nx, ny)
                kx, ky = k * nx / norm, k * ny / norm
                planes.append((kx, ky * cx - kx * cy, -kx * cx - ky * cy, ky,
                               (nx * ax + ny * ay) / norm + EDGE - (nx * cx + ny * cy) / norm))
        rows = []
        t = self.torque
        if t is not None:   # each joint's two bounds share their row: w . f + b_lo >= 0 and
            # b_hi - w . f >= 0
            for row, lo, hi, scale in zip(t.K, t.lo, t.hi, t.scale, strict=True):
                w = [float(v) / float(scale) for v in row]
                rows.append((*w, EDGE - float(lo) / float(scale), EDGE + float(hi) / float(scale)))
        object.__setattr__(self, "_planes", tuple(planes))
        object.__setattr__(self, "_rows", tuple(rows))
        # how far a plane moves per (rad/s)^2 of spin: the linearised spin's error bound
        object.__setattr__(self, "spin_error", max(abs(p[2]) for p in planes + rows))
        object.__setattr__(self, "cx", cx)
        object.__setattr__(self, "cy", cy)
        # the yaw acceleration the envelope bears at rest, either way: a yaw reserve beyond
        # half of it (an arm too weak for the reserve asked) would leave no command at all
        rest = self.span((0.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0))
        object.__setattr__(self, "alpha_room",
                           0.0 if rest is None else max(0.5 * min(-rest[0], rest[1]), 0.0))

    @classmethod
    def of(cls, margins: Margins, polygon: np.ndarray, safety: float,
           traction: np.ndarray | None = None, traction_safety: float = 1.0,
           torque: TorqueBounds | None = None) -> Envelope:
        h, g = margins.height, margins.gravity
        return cls(polygon, margins.com[:2].copy(), safety * h / g, traction,
                   traction_safety * h / g, torque)

    def span(self, f0: Features, df: Features) -> Interval | None:
        """The ``t`` for which the motion ``f0 + t df`` keeps every condition (S5, S8): an
        interval (unbounded along an open direction), or None."""
        return self.window(((df, f0, None, ()),))

    def window(self, groups: Sequence[Group]) -> Interval | None:
        """The ``t`` for which every line of motions keeps every condition (S5, S8), or
        None. The lines come in groups ``(df, f0, reserve, brakes)`` of one direction
        ``df``: ``f0 + t df`` alone (``reserve`` None, no brakes), or the command held
        afterwards, ``f0 + (0, +-reserve, 0, 0) + t df`` (its yaw reserve either way) and
        ``f0 + (b, 0, 0, 0) + t df`` for each braking ``b``. Along a group a condition's rate
        is one number and only the start with the least room can bind: the same interval
        as line by line, in fewer steps."""
        lo, hi = -math.inf, math.inf
        for (d1, d2, d3, d4), (a1, a2, a3, a4), reserve, brakes in groups:
            for w1, w2, w3, w4, base in self._planes:
                nd = -(w1 * d1 + w2 * d2 + w3 * d3 + w4 * d4)
                room = base + w1 * a1 + w2 * a2 + w3 * a3 + w4 * a4
                if reserve is not None:
                    least = -abs(w2) * reserve
                    for b in brakes:
                        if w1 * b < least:
                            least = w1 * b
                    room += least
                if nd > 0.0:
                    if room < hi * nd:
                        hi = room / nd
                elif nd < 0.0:
                    if room < lo * nd:
                        lo = room / nd
                elif room < 0.0:
                    return None
            for w1, w2, w3, w4, b_lo, b_hi in self._rows:
                # the lower bound: room b_lo + w . f, rate w . df; the upper: b_hi - w . f,
                # rate -w . df
                dd = w1 * d1 + w2 * d2 + w3 * d3 + w4 * d4
                at = w1 * a1 + w2 * a2 + w3 * a3 + w4 * a4
                r_lo, r_hi = b_lo + at, b_hi - at
                if reserve is not None:
                    most = abs(w2) * reserve
                    least = -most
                    for b in brakes:
                        r = w1 * b
                        if r < least:
                            least = r
                        if r > most:
                            most = r
                    r_lo += least
                    r_hi -= most
                if dd < 0.0:   # the lower bound closes ahead, the upper behind
                    if r_lo < hi * -dd:
                        hi = r_lo / -dd
                    if r_hi < lo * dd:
                        lo = r_hi / dd
                elif dd > 0.0:
                    if r_hi < hi * dd:
                        hi = r_hi / dd
                    if r_lo < lo * -dd:
                        lo = r_lo / -dd
                elif r_lo < 0.0 or r_hi < 0.0:
                    return None
        return (lo, hi) if lo <= hi else None

    def contains(self, *motions: Features) -> bool:
        """Whether every motion of ``motions`` keeps every condition."""
        if not all(base + w1 * f1 + w2 * f2 + w3 * f3 + w4 * f4 >= 0.0
                   for w1, w2, w3, w4, base in self._planes for f1, f2, f3, f4 in motions):
            return False
        for w1, w2, w3, w4, b_lo, b_hi in self._rows:
            for f1, f2, f3, f4 in motions:
                r = w1 * f1 + w2 * f2 + w3 * f3 + w4 * f4
                if b_lo + r < 0.0 or b_hi - r < 0.0:
                    return False
        return True

    def forward(self, lateral: float) -> Interval:
        """The interval of the centre of mass's forward acceleration with its lateral one at
        ``lateral``, the base not turning faster or slower (``(0, 0)``: none is safe)."""
        return self.span((0.0, 0.0, 0.0, lateral), (1.0, 0.0, 0.0, 0.0)) or (0.0, 0.0)

    def lateral(self, forward: float) -> Interval:
        """The interval of the lateral acceleration (``v omega``, the spin negligible) with
        the forward one at ``forward``."""
        return self.span((forward, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)) or (0.0, 0.0)

    @staticmethod
    def motion(v_dot: float, alpha: float, v: float, w: float) -> Features:
        """The features of the base at ``(v, w)`` accelerating at ``(v_dot, alpha)``."""
        return v_dot, alpha, w * w, v * w


#: The least deceleration [m/s^2] of a stop (S7) where none keeps the ZMP inside (the arm
#: moved the margins since the command): the stop still ends.
BRAKE_FLOOR = 0.1


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _brakes(v0: float, v: float, driver_brake: float) -> tuple[float, ...]:
    """The driver's braking decelerations to check: against the motion, both ways where the
    command may cross zero speed in this step, none at rest."""
    if v0 * v > 0.0 or (v0 == 0.0) != (v == 0.0):
        return (-math.copysign(driver_brake, v0 or v),)
    return () if v0 == v == 0.0 else (driver_brake, -driver_brake)


def _turn_rate(env: Envelope, v0: float, w0: float, w: float, dt: float, brakes: tuple,
               alpha_r: float) -> float:
    """(S6) omega, the speed held at ``v0``: this step (``alpha = (omega - w0)/dt``), the
    command held with ``alpha_r`` either way after it, and the braking; ``omega^2``
    linearised about ``w0`` (``2 w0 omega - w0^2``), then the result checked with the spin
    as it is (``(omega - w0)^2 |c|`` more: the change halved until it holds)."""
    w2 = w0 * w0
    # omega^2 ~ 2 w0 omega - w0^2 and v omega = v0 omega: each line f0 + omega df
    lines = (((0.0, 1.0 / dt, 2.0 * w0, v0), (0.0, -w0 / dt, -w2, 0.0), None, ()),
             ((0.0, 0.0, 2.0 * w0, v0), (0.0, 0.0, -w2, 0.0), alpha_r, brakes))
    span = env.window(lines)
    lo, hi = sorted((w0, w))
    if span is None or max(span[0], lo) > min(span[1], hi):
        # w0 outside (the margins moved, a start from the measured twist): toward the
        # admissible turn rates (or zero) at alpha_r
        target = _clip(w0, *span) if span is not None else 0.0
        return w0 + _clip(target - w0, -alpha_r * dt, alpha_r * dt)
    w_new = _clip(_clip(w, *span), lo, hi)   # toward the law's, never away
    acc = env.motion
    for _ in range(8):
        if (w_new - w0) ** 2 * env.spin_error <= EDGE:   # within the edge's tolerance
            return w_new
        if env.contains(acc(0.0, (w_new - w0) / dt, v0, w_new),
                        *(acc(0.0, r, v0, w_new) for r in (alpha_r, -alpha_r)),
                        *(acc(b, 0.0, v0, w_new) for b in brakes)):
            return w_new
        w_new = w0 + 0.5 * (w_new - w0)
    return w0


def driver_anchor(v0: float, w0: float, rims: tuple[float, float], geometry: PlatformGeometry,
                  lead: float) -> tuple[float, float]:
    """(S9): the command ``(v0, w0)`` with each side's rim speed kept within ``lead`` [m/s]
    of that side's measured one, ``rims`` (left, right); ``geometry`` the wheels as rims
    (unit radius, their separation: eqs. 1-7 between rim and body speeds)."""
    u = wheel_speeds(v0, w0, geometry)
    left, right = (min(max(x, m - lead), m + lead) for x, m in zip(u, rims, strict=True))
    if (left, right) == u:
        return v0, w0   # as it was, to the last bit
    return body_velocity(left, right, geometry)


def limit(env: Envelope, v0: float, w0: float, v: float, w: float, dt: float,
          driver_brake: float, alpha_r: float = 6.0) -> tuple[float, float, bool]:
    """(S6): the command ``(v, w)`` after ``(v0, w0)`` sent ``dt`` earlier, kept inside the
    envelope with ``alpha_r`` [rad/s^2] of yaw acceleration in reserve (at most half of what
    the envelope bears at rest: an arm's torque bound, S8, can bear less than the reserve
    asked); and whether it had to change. The turn rate first (the speed held), then the
    speed (the turn rate found)."""
    dt = max(dt, 1e-6)
    alpha_r = min(alpha_r, env.alpha_room)
    brakes = _brakes(v0, v, driver_brake)
    w_new = _turn_rate(env, v0, w0, w, dt, brakes, alpha_r)
    # v, omega as found: this step, the command held with alpha_r either way, braking;
    # each line f0 + v df
    w2 = w_new * w_new
    alpha = (w_new - w0) / dt
    lines = (((1.0 / dt, 0.0, 0.0, w_new), (-v0 / dt, alpha, w2, 0.0), None, ()),
             ((0.0, 0.0, 0.0, w_new), (0.0, 0.0, w2, 0.0), alpha_r, brakes))
    span = env.window(lines)
    if span is not None and span[0] <= v0 <= span[1]:
        v_new = _clip(v, *span)
    else:   # the command held is outside already: no faster, and slowing no faster than
        # a stop (S7)
        v_new = _clip(v, *sorted((v0, brake_step(env, v0, w0, dt)[0])))
    return v_new, w_new, (v_new != v or w_new != w)


def brake_step(env: Envelope, v0: float, w0: float, dt: float, alpha: float = 4.0
               ) -> tuple[float, float]:
    """(S7): one step of a stop from ``(v0, w0)``: ``v`` toward zero at the largest safe
    deceleration (at least :data:`BRAKE_FLOOR`), ``omega`` scaled with it (``alpha = omega
    v'/v`` in S5a too); a turn on the spot slows at ``alpha`` or what S5a bears, if less."""
    f0 = env.motion(0.0, 0.0, v0, w0)
    if abs(v0) > 1e-9:
        # decelerating at d: v' = -d sgn(v0) and, the curvature kept, alpha = -(w0/|v0|) d
        u, r = math.copysign(1.0, v0), w0 / abs(v0)
        span = env.span(f0, (-u, -r, 0.0, 0.0))
        decel = max(span[1] if span else 0.0, BRAKE_FLOOR)
        v = max(abs(v0) - decel * dt, 0.0) * u
        return v, w0 * v / v0
    u = math.copysign(1.0, w0)
    span = env.span(f0, (0.0, -u, 0.0, 0.0))   # alpha = -u d on the spot
    slow = min(alpha, max(span[1] if span else 0.0, BRAKE_FLOOR))
    return 0.0, u * max(abs(w0) - slow * dt, 0.0)
