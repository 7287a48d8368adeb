"""The joint observer (eqs. V1-V4, no rclpy): velocities from quantised positions, its poles,
the command delay, restarts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smc_arm_controller.velocity import GAP, JointObserver

TICK = 2 * math.pi / 4096
H = 0.002   # 500 Hz


def _motion(t: float) -> tuple[float, float, float]:
    """q, q', q'' of a joint swinging 0.5 rad at 2 rad/s."""
    return 0.5 * math.sin(2 * t), math.cos(2 * t), -2.0 * math.sin(2 * t)


def test_velocities_from_quantised_positions_are_far_finer_than_their_differences():
    """4096 counts at 500 Hz: differenced, the velocity moves in 0.77 rad/s steps (RMS
    error measured 0.31 rad/s); the observer with the model's acceleration (here the true
    one) at 100 rad/s: RMS 0.0097 rad/s (bound 0.05), its positions 0.14 of a count RMS
    from the truth (0.52 at most; bounds 0.25, 1)."""
    obs = JointObserver(1, 100.0)
    diff_err, obs_err, pos_err = [], [], []
    last = None
    for k in range(2000):
        t = k * H
        q, v, a = _motion(t)
        q_m = np.array([round(q / TICK) * TICK])
        obs.sent(t, np.array([a]))   # the "torque" is the acceleration: accel below is its
        qh, vh = obs.update(t, q_m, np.array([0.0]), lambda q_, v_, tau: tau)
        if last is not None and k > 200:
            diff_err.append((q_m[0] - last) / H - v)
            obs_err.append(vh[0] - v)
            pos_err.append(qh[0] - q)
        last = q_m[0]
    rms = lambda e: float(np.sqrt(np.mean(np.square(e))))   # noqa: E731
    assert rms(diff_err) > 0.15 and rms(obs_err) < 0.05, (rms(diff_err), rms(obs_err))
    assert rms(pos_err) < TICK / 4 and np.abs(pos_err).max() < TICK


def test_both_poles_at_the_bandwidth():
    """No acceleration, a measurement that jumps by 1: the estimate's error decays as a
    double pole at exp(-omega h) does, (1 + k(1 - p)) p^k of it after k samples... within
    3/omega (7.5 samples at 200 rad/s) below 0.2 of the jump, within 6/omega below 0.02."""
    obs = JointObserver(1, 200.0)
    obs.update(0.0, np.array([0.0]), np.array([0.0]), lambda *a: np.zeros(1))
    errors = []
    for k in range(1, 40):
        qh, _ = obs.update(k * H, np.array([1.0]), np.array([0.0]), lambda *a: np.zeros(1))
        errors.append(1.0 - qh[0])
    assert errors[7] < 0.2 and errors[15] < 0.02 and min(errors) > -0.1   # little overshoot


def test_the_torque_in_effect_is_the_command_sent_a_delay_before():
    obs = JointObserver(1, 100.0, delay=0.002)
    seen = []

    def accel(q, v, tau):
        seen.append(float(tau[0]))
        return np.zeros(1)

    for k in range(5):
        t = k * H
        obs.update(t, np.zeros(1), np.zeros(1), accel)
        obs.sent(t, np.array([float(k)]))
    # the interval from t_k-1 runs on the command of t_k-2 (sent 2 ms before it began)
    assert seen == [0.0, 1.0, 2.0]


@pytest.mark.parametrize("gap", [-H, GAP + H])
def test_a_gap_or_time_going_back_restarts_from_the_measurement(gap):
    obs = JointObserver(2, 100.0)
    for k in range(10):
        obs.update(k * H, np.full(2, 0.1 * k), np.full(2, 50.0), lambda *a: np.zeros(2))
    q, v = obs.update(9 * H + gap, np.array([3.0, 4.0]), np.array([0.5, np.nan]),
                      lambda *a: np.zeros(2))
    assert q.tolist() == [3.0, 4.0] and v.tolist() == [0.5, 0.0]


def _swing_errors(ticks: int, model_error: float) -> tuple[float, float]:
    """The observer's position error over 4 s of the swing read by 4096 counts, its model's
    acceleration off by ``model_error`` [rad/s^2]: RMS and largest, in counts."""
    obs = JointObserver(1, 100.0, encoder_ticks=ticks)
    err = []
    for k in range(2000):
        t = k * H
        q, _, a = _motion(t)
        obs.sent(t, np.array([a + model_error]))
        qh, _ = obs.update(t, np.array([round(q / TICK) * TICK]), np.zeros(1),
                           lambda q_, v_, tau: tau)
        if k > 200:
            err.append(qh[0] - q)
    return float(np.sqrt(np.mean(np.square(err)))) / TICK, float(np.abs(err).max()) / TICK


def test_known_counts_leave_the_prediction_alone_within_half_a_count():
    """(V4) The encoders' resolution known: with the model right the positions come 0.036 of
    a count RMS from the truth (0.10 at most) where every residual correcting leaves 0.135
    (0.52); the price, a model 10 rad/s^2 wrong: the estimate rides the count's edge, 1.03
    counts RMS (1.51 at most) against 0.54 (1.01). Bounds: 0.1 and 0.25; within 2 counts."""
    exact, exact_max = _swing_errors(4096, 0.0)
    plain, _ = _swing_errors(0, 0.0)
    assert exact < 0.1 < plain and exact_max < 0.25, (exact, exact_max, plain)
    _, wrong_max = _swing_errors(4096, 10.0)
    assert wrong_max < 2.0, wrong_max
