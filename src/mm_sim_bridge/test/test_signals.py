"""A real robot's signals from the simulated one (mm_sim_bridge.signals, no rclpy): rates,
encoders (E1, E2), odometry from the wheels (O1-O3), command delay (D1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mm_sim_bridge.signals import (
    DelayLine,
    EncoderStates,
    RobotSignals,
    Sampler,
    SignalConfig,
    WheelOdometry,
    quantised,
)


def test_a_rate_is_a_sample_every_n_control_periods():
    s = Sampler(50.0, 1e-3)
    assert (s.n, s.rate, s.exact) == (20, pytest.approx(50.0), True)
    assert [k for k in range(61) if s.due(k)] == [0, 20, 40, 60]
    odd = Sampler(300.0, 1e-3)   # 3.33 periods: every 3rd, 333 Hz, said
    assert (odd.n, odd.exact) == (3, False) and odd.rate == pytest.approx(1000 / 3)
    assert Sampler(0.0, 1e-3).n == 1 and Sampler(5000.0, 1e-3).n == 1


def test_an_encoder_reads_the_nearest_count_and_leaves_prismatic_joints():
    ticks, r = 4096, 2 * math.pi / 4096
    q = np.array([0.0, 2.4 * r, -2.4 * r, 2.6 * r, 3 * r, 0.123])
    got = quantised(q, ticks, np.array([True, True, True, True, True, False]))
    assert got.tolist() == pytest.approx([0.0, 2 * r, -2 * r, 3 * r, 3 * r, 0.123])
    assert np.abs(quantised(np.linspace(-1, 1, 1001), ticks, np.ones(1001, bool))
                  - np.linspace(-1, 1, 1001)).max() <= r / 2 + 1e-12
    assert quantised(q, 0, np.ones(5, bool)) is q


def test_encoder_velocities_are_the_differences_between_samples():
    r = 2 * math.pi / 1000
    enc = EncoderStates(1000, [True])
    q0, dq0 = enc.sample(0.0, np.array([0.0]), np.array([9.0]))
    assert dq0.tolist() == [0.0]            # the first sample: no difference yet
    q1, dq1 = enc.sample(0.002, np.array([3.3 * r]), np.array([9.0]))
    assert q1.tolist() == pytest.approx([3 * r])
    assert dq1.tolist() == pytest.approx([3 * r / 0.002])   # 9.42 rad/s, not the true 9
    exact = EncoderStates(0, [True])
    q, dq = np.array([0.3]), np.array([1.2])
    assert exact.sample(0.0, q, dq) == (q, dq)


def _wheels(v: float, w: float, t: float, radius=0.1, sep=0.5):
    """Both wheels' angles after ``t`` of (v, w) from rest at angle 0."""
    return np.array([(v - w * sep / 2) * t / radius, (v + w * sep / 2) * t / radius])


@pytest.mark.parametrize("v,w", [(0.5, 0.0), (1.0, 1.0), (0.3, -2.0), (0.0, 1.5)])
def test_wheel_odometry_integrates_an_arc_exactly(v, w):
    """(O1-O3) rolling without slip at (v, w) for 2 s, sampled at 50 Hz: the pose on the
    arc from the start, the twist (v, w)."""
    odo = WheelOdometry(0.1, 0.5, 1, [1.0, 1.0])
    start = (1.0, -2.0, 0.4)
    for k in range(101):
        t = 0.02 * k
        pose, twist = odo.sample(t, _wheels(v, w, t), start)
    x0, y0, th0 = start
    th = th0 + w * 2.0
    want = ((x0 + v / w * (math.sin(th) - math.sin(th0)), y0 - v / w * (math.cos(th) -
             math.cos(th0))) if w else (x0 + v * 2.0 * math.cos(th0),
                                        y0 + v * 2.0 * math.sin(th0)))
    assert pose[:2] == pytest.approx(want, abs=1e-12)
    assert math.remainder(pose[2] - th, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert twist == pytest.approx((v, w), abs=1e-12)


def test_wheel_odometry_reads_the_sides_signs_and_encoders():
    """Skid steer (two wheels a side, the right ones mounted mirrored: -1) at 4096 ticks."""
    odo = WheelOdometry(0.1, 0.5, 2, [1.0, 1.0, -1.0, -1.0], ticks=4096)
    odo.sample(0.0, np.zeros(4), (0.0, 0.0, 0.0))
    a = 10.0   # rad: 1 m on every wheel
    pose, twist = odo.sample(1.0, np.array([a, a, -a, -a]), (0.0, 0.0, 0.0))
    tick = 2 * math.pi / 4096 * 0.1   # [m] of travel
    assert pose[0] == pytest.approx(1.0, abs=tick / 2) and abs(pose[1]) < 1e-12
    assert twist[0] == pytest.approx(1.0, abs=tick / 2) and abs(twist[1]) < 1e-12


def test_a_command_takes_effect_its_delay_after_it_arrived():
    line = DelayLine(0.002)
    assert line.at(0.0) is None
    line.push(0.001, "a")
    line.push(0.002, "b")
    assert line.at(0.002) is None
    assert line.at(0.003) == (0.001, "a")   # 1 + 2 ms, taken at the period's start
    assert line.at(0.0035) == (0.001, "a")
    assert line.at(0.004) == (0.002, "b")
    line.clear()
    assert line.at(1.0) is None


def _truth(x: float):
    return ((x, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0), (0.5, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_each_period_has_its_samples_and_a_copy_is_the_same_state():
    c = SignalConfig(period=1e-3, odom_source="wheels", odom_rate=50.0,
                     joint_state_rate=500.0, encoder_ticks=4096, odom_noise=0.01,
                     joint_noise=1e-3)
    sig = RobotSignals(c, [True, True, True], WheelOdometry(0.1, 0.5, 1, [1.0, 1.0]), 2,
                       np.random.default_rng(3))
    kinds = []
    for k in range(41):
        t = k * 1e-3
        q = np.array([5.0 * t, 5.0 * t, 0.2])
        out = sig.at(t, q, np.zeros(3), _truth(0.5 * t), 0.0, 0.1)
        again = sig.at(t, q, np.zeros(3), _truth(0.5 * t), 0.0, 0.1)
        assert again is out   # a state sent again: the same samples, the same noise
        kinds.append((out.joints is not None, out.odom is not None))
    assert [k for k, (j, _) in enumerate(kinds) if j] == list(range(0, 41, 2))
    assert [k for k, (_, o) in enumerate(kinds) if o] == [0, 20, 40]
    assert out.truth == _truth(0.04 * 0.5)   # the ground truth beside wheel odometry
    assert out.odom[0][2] == 0.1 and out.odom[1][:2] == (0.0, 0.0)   # planar, at height
    assert not c.ideal and SignalConfig(period=1e-3).ideal
