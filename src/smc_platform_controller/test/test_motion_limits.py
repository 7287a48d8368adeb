"""Commands kept inside the stability envelope (eqs. S5-S7; no rclpy): the ZMP of every step
inside the support polygon and the traction region, the yaw acceleration and the spin
included (S5a), also for the command held and under the driver's braking; stops are ramps,
and so is every change of the turn rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mm_description.robots import PAPER_ROBOT, urdf_path
from smc_platform_controller.motion_limits import Envelope, brake_step, limit
from smc_platform_controller.stability import StabilityModel

Q0 = dict(zip(PAPER_ROBOT.arm_joints, (1.0, 0.9, 0.4), strict=True))
#: The arm reaching back (the centre of mass 13 cm behind the axle): the base spins out at
#: 2.4 m/s^2 of v omega in the simulator (tests/test_stability.py), inside the support
#: polygon's margins.
REACH_BACK = dict(zip(PAPER_ROBOT.arm_joints, (0.0, 1.6, 0.0), strict=True))
RESERVE = 6.0


@pytest.fixture(scope="module")
def model() -> StabilityModel:
    return StabilityModel(urdf_path(PAPER_ROBOT).read_text(), "base_link",
                          PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)


def _distance(polygon: np.ndarray, z: np.ndarray) -> float:
    """How far inside the counter-clockwise ``polygon`` the point ``z`` is (negative
    outside): its distance to the nearest edge's line."""
    dist = []
    for i in range(len(polygon)):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % len(polygon)]
        ex, ey = bx - ax, by - ay
        dist.append((ex * (z[1] - ay) - ey * (z[0] - ax)) / math.hypot(ex, ey))
    return float(min(dist))


def margin(env: Envelope, v_dot: float, alpha: float, v: float, w: float) -> float:
    """The ZMP's least distance inside the regions [m] for the base at ``(v, w)``
    accelerating at ``(v_dot, alpha)``: S5a and S5 written out here."""
    cx, cy = env.c
    a = np.array([v_dot - alpha * cy - w * w * cx, v * w + alpha * cx - w * w * cy])
    out = _distance(env.polygon, env.c - env.k * a)
    if env.traction is not None:
        out = min(out, _distance(env.traction, env.c - env.k_traction * a))
    return out


def inside(env: Envelope, v_dot: float, alpha: float, v: float, w: float,
           slack: float = 1e-8) -> bool:
    """The limiter counts 1e-9 m beyond an edge as on it (``EDGE``)."""
    return margin(env, v_dot, alpha, v, w) >= -slack


def held_margin(env: Envelope, v: float, w: float) -> float:
    """The least margin of the command held (the yaw reserve either way) and braked from."""
    out = min(margin(env, 0.0, r, v, w) for r in (RESERVE, -RESERVE))
    return min(out, margin(env, -math.copysign(1.0, v), 0.0, v, w)) if v else out


def test_the_envelope_is_the_margins(model):
    m = model.margins(Q0)
    env = Envelope.of(m, model.polygon, 1.0)
    lo, hi = env.forward(0.0)
    assert lo == pytest.approx(-m.acceleration("rear")) and hi == pytest.approx(
        m.acceleration("front"))
    lo, hi = env.lateral(0.0)
    assert lo == pytest.approx(-m.acceleration("right")) and hi == pytest.approx(
        m.acceleration("left"))
    half = Envelope.of(m, model.polygon, 2.0)
    assert half.forward(0.0) == pytest.approx(tuple(x / 2 for x in env.forward(0.0)))
    # the traction region is inside the support polygon: it only ever narrows
    both = Envelope.of(m, model.polygon, 1.0, model.traction, 1.0)
    for a in (-1.0, 0.0, 1.0):
        (lo1, hi1), (lo2, hi2) = env.lateral(a), both.lateral(a)
        assert lo1 <= lo2 <= hi2 <= hi1
    assert both.lateral(0.0)[1] == pytest.approx(3.67, abs=0.01)   # docs/laws.md


@pytest.mark.parametrize("dt", [0.02, 0.004, 0.001])
@pytest.mark.parametrize("traction", [False, True])
def test_every_limited_step_is_inside_and_so_are_holding_and_braking(model, dt, traction):
    """Random commands: each step's acceleration (v', alpha, v omega, the spin), the command
    held with the yaw reserve either way, and the driver's 1 m/s^2 braking from it keep the
    ZMP inside (safety factor 1.5; the traction region at 1.2), up to the spin linearised
    about the last turn rate ((d omega)^2 |c| of acceleration: 1e-4 m of ZMP at 1 kHz)."""
    for q in (Q0, REACH_BACK):
        env = Envelope.of(model.margins(q), model.polygon, 1.5,
                          model.traction if traction else None, 1.2)
        rng = np.random.default_rng(5)
        v0 = w0 = 0.0
        bound, alpha_max = 0, 0.0
        for _ in range(3000):
            v, w = rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)
            v1, w1, changed = limit(env, v0, w0, v, w, dt, 1.0, RESERVE)
            bound += changed
            v_dot, alpha = (v1 - v0) / dt, (w1 - w0) / dt
            slack = env.k * (w1 - w0) ** 2 * float(np.hypot(*env.c)) + 1e-8
            alpha_max = max(alpha_max, abs(alpha))
            assert inside(env, v_dot, alpha, v1, w1, slack)
            for r in (RESERVE, -RESERVE):
                assert inside(env, 0.0, r, v1, w1, slack)
            if abs(v1) > 1e-9:
                assert inside(env, -math.copysign(1.0, v1), 0.0, v1, w1, slack)
            v0, w0 = v1, w1
        assert bound > 2000   # random commands at full scale mostly do not fit
        # omega's steps bounded by what the centre of mass (9-13 cm behind the axle) bears
        # swinging sideways: tens of rad/s^2, where a free step of up to 6 rad/s would be
        # 300-6000
        assert 10.0 < alpha_max < 80.0, alpha_max


def test_a_step_of_the_turn_rate_is_a_ramp_the_margins_bear(model):
    """The paper's law steps omega by 2 k2 when its surface changes sign: the command ramps
    instead, at the yaw acceleration S5a allows (the centre of mass behind the axle swings
    sideways by alpha c_x), here at 1 m/s from omega = -1 to 1."""
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5, model.traction, 1.2)
    v, w, dt, turn = 1.0, -1.0, 1e-3, []
    for _ in range(300):
        v, w, _ = limit(env, v, w, 1.0, 1.0, dt, 1.0, RESERVE)
        turn.append(w)
    rates = np.diff([-1.0, *turn]) / dt
    assert rates.min() >= 0.0 and 10.0 < rates.max() < 60.0, rates.max()
    done = int(np.argmax(np.array(turn) == 1.0))
    assert turn[-1] == 1.0 and 0.03 < done * dt < 0.2, done


def test_the_base_can_always_leave_a_turn_at_the_lateral_limit(model):
    """At the lateral limit turning less swings the centre of mass (behind the axle)
    outward: without the yaw reserve no change of the turn rate would keep the step inside,
    and the base would ride its turn. Held with the reserve, omega comes down at least at it
    and the speed then grows as the turn allows."""
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5, model.traction, 1.2)
    v, w, dt = 1.0, 0.5, 1e-3
    for _ in range(3000):   # the law asks for a hard turn at 1.5 m/s: the limit
        v, w, _ = limit(env, v, w, 1.5, 3.0, dt, 1.0, RESERVE)
    assert abs(held_margin(env, v, w)) < 1e-6 and 1.4 < v * w < 2.8   # at the limit
    path = []
    for _ in range(1000):   # now straight on
        v, w, _ = limit(env, v, w, 1.5, 0.0, dt, 1.0, RESERVE)
        path.append((v, w))
    vs, ws = np.array(path).T
    assert np.all(np.diff(ws) <= 0.0) and ws[-1] == 0.0 and vs[-1] == 1.5
    assert np.argmax(ws == 0.0) * dt < 3.0 / RESERVE   # at the reserve at least


def test_a_stop_is_a_ramp_at_the_safe_deceleration_on_the_same_path(model):
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5, model.traction, 1.2)
    v, w, dt, steps = 1.5, 1.0, 0.02, 0
    while v > 0.0:
        v1, w1 = brake_step(env, v, w, dt)
        assert inside(env, (v1 - v) / dt, (w1 - w) / dt, v, w)
        assert v1 == 0.0 or w1 / v1 == pytest.approx(1.0 / 1.5)
        v, w, steps = v1, w1, steps + 1
    assert w == 0.0
    # 1.5 m/s at the braking margin (2.0 m/s^2 at q(0), / 1.5, less under the turn): >1 s
    assert steps * dt > 1.5 / (2.03 / 1.5)
    w, turns = 2.0, 0
    while w > 0.0:   # a turn on the spot slows at 4 rad/s^2, inside S5a
        v1, w1 = brake_step(env, 0.0, w, dt)
        assert v1 == 0.0 and inside(env, 0.0, (w1 - w) / dt, 0.0, w)
        w, turns = w1, turns + 1
    assert turns == math.ceil(2.0 / (4.0 * dt))


def test_a_start_from_rest_turns_and_speeds_up_without_steps(model):
    """The paper scenario's start (v = 1.5, omega = 2 asked from rest, 1 ms steps): omega
    ramps up first (the heading), then the speed grows as far as the turn leaves room (the
    lateral limit less the reserve); no step of omega, never back to zero. (A first version
    of the limiter dropped omega to zero and back every few steps: the ZMP on the polygon's
    edge, rounding put it outside.)"""
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5, model.traction, 1.2)
    v0, w0, path = 0.0, 0.0, []
    for _ in range(1500):
        v1, w1, _ = limit(env, v0, w0, 1.5, 2.0, 1e-3, 1.0, RESERVE)
        assert inside(env, (v1 - v0) / 1e-3, (w1 - w0) / 1e-3, v1, w1, 1e-7)
        v0, w0 = v1, w1
        path.append((v0, w0))
    vs, ws = np.array(path).T
    assert np.abs(np.diff(ws)).max() < 0.06 and ws[100:].min() > 1.0
    assert np.all(np.diff(vs) >= 0.0)
    assert abs(held_margin(env, vs[-1], ws[-1])) < 1e-6 and ws[-1] > 1.0   # at the limit


def test_a_command_outside_the_margins_is_brought_back_not_chased(model):
    """The command held already outside (the arm moved the margins, a start from the
    measured twist after a partition): v omega = 3.75 m/s^2 where the traction region bears
    2.45 held. The turn rate comes down toward what holding bears, never the other way (a
    first version followed the yaw acceleration that would have kept the step inside, which
    raised omega, which needed more); the speed does not grow."""
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5, model.traction, 1.2)
    v, w, dt = 1.5, 2.5, 1e-3
    assert not inside(env, 0.0, 0.0, v, w)
    path = []
    for _ in range(1000):
        v, w, _ = limit(env, v, w, 1.5, 2.5, dt, 1.0, RESERVE)
        path.append((v, w))
    vs, ws = np.array(path).T
    assert vs.max() <= 1.5 and np.all(np.diff(ws) <= 1e-12) and ws[0] < 2.5
    assert inside(env, 0.0, RESERVE, vs[-1], ws[-1], 1e-7)
    first = next(i for i, (a, b) in enumerate(path) if inside(env, 0.0, 0.0, a, b))
    assert first * dt < 0.5


def _line_by_line(env: Envelope, lines) -> tuple[float, float] | None:
    """The interval of ``t`` where every line ``f0 + t df`` keeps every condition, taken
    one line and one half-space at a time from S5a, S5 and S8 written out here (the
    regions' edges and the torque rows), not from the envelope's own planes."""
    cx, cy = (float(x) for x in env.c)
    lo, hi = -math.inf, math.inf

    def cut(room: float, rate: float) -> bool:   # room + t rate >= 0
        nonlocal lo, hi
        if rate > 0.0:
            lo = max(lo, -room / rate)
        elif rate < 0.0:
            hi = min(hi, -room / rate)
        return rate != 0.0 or room >= 0.0

    regions = [(env.polygon, env.k)] + ([(env.traction, env.k_traction)]
                                        if env.traction is not None else [])
    for f0, df in lines:
        def accel(f):   # S5a
            return np.array([f[0] - f[1] * cy - f[2] * cx, f[3] + f[1] * cx - f[2] * cy])

        a0, da = accel(f0), accel(df)
        for polygon, k in regions:
            for i in range(len(polygon)):
                p, q = polygon[i], polygon[(i + 1) % len(polygon)]
                n = np.array([q[1] - p[1], p[0] - q[0]]) / math.hypot(*(q - p))
                # z = c - k a inside the edge: n . (z - p) <= EDGE
                if not cut(1e-9 - n @ (env.c - k * a0 - p), k * n @ da):
                    return None
        t = env.torque
        if t is not None:
            for row, b_lo, b_hi, scale in zip(t.K, t.lo, t.hi, t.scale, strict=True):
                tau0, dtau = row @ np.asarray(f0) / scale, row @ np.asarray(df) / scale
                if not (cut(1e-9 + tau0 - b_lo / scale, dtau)
                        and cut(1e-9 + b_hi / scale - tau0, -dtau)):
                    return None
    return (lo, hi) if lo <= hi else None


def test_the_grouped_window_is_the_interval_line_by_line():
    """Envelope.window takes the held command's lines (its yaw reserve either way, its
    brakes) as one group of one direction: the interval is the one every line gives on
    its own, for envelopes with and without traction and torque rows."""
    from smc_platform_controller.motion_limits import TorqueBounds

    rng = np.random.default_rng(7)
    square = np.array([[-0.3, -0.25], [0.3, -0.25], [0.3, 0.25], [-0.3, 0.25]])
    checked = empty = 0
    for trial in range(400):
        c = rng.normal(0.0, 0.05, 2)
        n = int(rng.integers(0, 8))
        K = rng.normal(0.0, 5.0, (n, 4))
        limit_ = np.abs(rng.normal(30.0, 10.0, n)) + 1.0
        g = rng.normal(0.0, 5.0, n)
        torque = TorqueBounds(K, np.minimum(-0.7 * limit_ - g, 0.0),
                              np.maximum(0.7 * limit_ - g, 0.0), limit_) if n else None
        k = float(rng.uniform(0.02, 0.1))
        env = Envelope(square, c, k, square * 0.8 if trial % 2 else None, 1.2 * k, torque)
        for _ in range(5):
            f0 = tuple(rng.normal(0.0, 1.0, 4))
            df = tuple(rng.normal(0.0, 1.0, 4))
            g0 = tuple(rng.normal(0.0, 1.0, 4))
            dg = tuple(rng.normal(0.0, 1.0, 4))
            reserve = float(rng.uniform(0.0, 6.0))
            brakes = [(), (1.5,), (-1.5,), (1.5, -1.5)][int(rng.integers(0, 4))]
            lines = [(f0, df)] + [((g0[0] + o1, g0[1] + o2, *g0[2:]), dg) for o1, o2 in
                                  [(0.0, reserve), (0.0, -reserve)]
                                  + [(b, 0.0) for b in brakes]]
            got = env.window(((df, f0, None, ()), (dg, g0, reserve, brakes)))
            want = _line_by_line(env, lines)
            checked += 1
            if want is None:
                assert got is None
                empty += 1
                continue
            assert got is not None
            for x, y in zip(got, want, strict=True):
                assert x == y or abs(x - y) <= 1e-9 * max(1.0, abs(y)), (got, want)
    assert checked == 2000 and 0 < empty < checked


def test_the_command_a_step_starts_from_is_kept_within_the_lead_of_the_wheels():
    """(S9) each side's rim speed in (v0, omega0) within ``lead`` of the measured one: a
    driver within the lead leaves the command as it was (to the last bit); one side lagging
    pulls only that side."""
    from smc_core.functions import PlatformGeometry
    from smc_platform_controller.motion_limits import driver_anchor

    axle = PlatformGeometry(1.0, 0.5)   # the rims of a 0.5 m axle

    # v0 = 1, omega0 = 0.4 on a 0.5 m axle: the sides at 0.9 and 1.1 m/s
    assert driver_anchor(1.0, 0.4, (0.88, 1.13), axle, 0.05) == (1.0, 0.4)
    # the right side at 0.6 m/s (its driver ramping): the command's right side at 0.65
    v, w = driver_anchor(1.0, 0.4, (0.9, 0.6), axle, 0.05)
    assert (v - w * 0.25, v + w * 0.25) == pytest.approx((0.9, 0.65), abs=1e-12)
    # the wheels at rest, the command's left side at -2 m/s, its right at 0: the left
    # side at its lead, the right as it was
    v, w = driver_anchor(-1.0, 4.0, (0.0, 0.0), axle, 0.05)
    assert (v, w) == pytest.approx((-0.025, 0.1), abs=1e-12)
    # lead 0: the wheels themselves
    assert driver_anchor(1.0, 0.4, (0.3, 0.5), axle, 0.0) == pytest.approx((0.4, 0.4))
