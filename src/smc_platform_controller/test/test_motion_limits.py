"""Commands kept inside the stability envelope (eqs. S5-S7; no rclpy): the ZMP of every step
inside the support polygon, also under the driver's braking; stops are ramps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mm_description.robots import PAPER_ROBOT, urdf_path
from smc_platform_controller.motion_limits import Envelope, brake_step, limit
from smc_platform_controller.stability import StabilityModel, edge_distance

Q0 = dict(zip(PAPER_ROBOT.arm_joints, (1.0, 0.9, 0.4), strict=True))


@pytest.fixture(scope="module")
def model() -> StabilityModel:
    return StabilityModel(urdf_path(PAPER_ROBOT).read_text(), "base_link",
                          PAPER_ROBOT.wheel_joints, PAPER_ROBOT.caster_links)


def inside(env: Envelope, ax: float, ay: float) -> bool:
    z = env.c - env.k * np.array([ax, ay])
    return min(edge_distance(env.polygon, z, np.array(u)) for u in
               ((1, 0), (-1, 0), (0, 1), (0, -1))) >= -1e-9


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


def test_every_limited_step_is_inside_and_so_is_braking_from_it(model):
    """Random commands at 50 Hz: each step's acceleration (v', v omega) and the driver's
    1 m/s^2 braking from the command sent keep the ZMP inside (safety factor 1.5)."""
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5)
    rng = np.random.default_rng(5)
    v0 = w0 = 0.0
    dt, bound = 0.02, 0
    for _ in range(3000):
        v, w = rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)
        v1, w1, changed = limit(env, v0, w0, v, w, dt, driver_brake=1.0)
        bound += changed
        assert inside(env, (v1 - v0) / dt, v0 * w0) and inside(env, 0.0, v1 * w1)
        if abs(v1) > 1e-9:
            assert inside(env, -math.copysign(1.0, v1), v1 * w1)
        v0, w0 = v1, w1
    assert bound > 2000   # random commands at full scale mostly do not fit


def test_a_stop_is_a_ramp_at_the_safe_deceleration_on_the_same_path(model):
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5)
    v, w, dt, steps = 1.5, 1.0, 0.02, 0
    while v > 0.0:
        v1, w1 = brake_step(env, v, w, dt)
        assert inside(env, (v1 - v) / dt, v * w)
        assert v1 == 0.0 or w1 / v1 == pytest.approx(1.0 / 1.5)
        v, w, steps = v1, w1, steps + 1
    assert w == 0.0
    # 1.5 m/s at the braking margin (2.0 m/s^2 at q(0), / 1.5, less under the turn): >1 s
    assert steps * dt > 1.5 / (2.03 / 1.5)


def test_a_turn_at_full_acceleration_keeps_its_turn_rate_step_after_step(model):
    """Accelerating at the edge of the forward interval puts the ZMP on the polygon's edge:
    up to rounding the lateral interval there is a point, not empty. The paper scenario's
    start (v = 1.5, omega = 2 asked from rest) once had omega dropping to zero and back every
    few steps (total variation 27 rad/s per second instead of 0.9)."""
    env = Envelope.of(model.margins(Q0), model.polygon, 1.5)
    v0, w0, turn = 0.0, 2.0, []
    for _ in range(400):   # 1 ms steps from rest
        v0, w0, _ = limit(env, v0, w0, 1.5, 2.0, 1e-3, driver_brake=1.0)
        turn.append(w0)
        assert inside(env, 0.0, v0 * w0)
    # omega: 2 at low speed, then the lateral margin at full acceleration (down to 1.30 rad/s
    # at 1.49 m/s), back to 2 once the speed stops growing (one step: the margin no longer
    # shared with the forward acceleration); never zero
    steps = np.abs(np.diff(turn))
    assert v0 == 1.5 and min(turn) > 1.25 and min(turn[:50]) == 2.0
    assert np.count_nonzero(steps > 0.05) == 1 and turn[-1] == 2.0
