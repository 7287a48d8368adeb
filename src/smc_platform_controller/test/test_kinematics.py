"""Differential-drive kinematics and the Kanayama error."""

import math

import numpy as np
import pytest

from smc_platform_controller.kinematics import (
    GEOMETRY,
    body_velocity,
    error_rate,
    integrate_pose,
    kanayama_error,
    pose_from_error,
    reference_from_error,
    wheel_speeds,
)


@pytest.mark.parametrize("v,omega", [(0.5, 0.0), (0.0, 1.0), (1.0, -2.0), (-0.3, 0.7)])
def test_wheel_speed_round_trip(v, omega):
    w1, w2 = wheel_speeds(v, omega)
    v2, omega2 = body_velocity(w1, w2)
    assert v2 == pytest.approx(v) and omega2 == pytest.approx(omega)


def test_a_controllers_floats_get_the_arrays_bits():
    """The scalar path (a controller's step, the sim's wheels) is the broadcast one's, to the
    last bit."""
    for v, omega in ((1.0, 2.0), (-0.37, 0.123456789), (1e-9, -3.0)):
        w = wheel_speeds(v, omega)
        assert all(isinstance(x, float) for x in w)
        assert w == tuple(float(x) for x in wheel_speeds(np.array(v), np.array(omega)))
        b = body_velocity(*w)
        assert b == tuple(float(x) for x in body_velocity(np.array(w[0]), np.array(w[1])))


def test_wheel_speeds_hand_worked():
    # rw = 0.1, Ld = 0.5: v = 1, omega = 2 -> rims 1 -/+ 0.5 -> 5 and 15 rad/s.
    assert GEOMETRY.rw == 0.1 and GEOMETRY.Ld == 0.5
    w1, w2 = wheel_speeds(1.0, 2.0)
    assert (w1, w2) == (pytest.approx(5.0), pytest.approx(15.0))


@pytest.mark.parametrize("ref,robot,expected", [
    ((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),           # straight ahead
    ((0.0, 1.0, 0.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),           # to the left
    ((0.0, 1.0, 0.0), (0.0, 0.0, math.pi / 2), (1.0, 0.0, -math.pi / 2)),  # ahead when facing +y
    ((1.0, 1.0, 3.0), (1.0, 1.0, -3.0), (0.0, 0.0, 6.0 - 2 * math.pi)),  # wrapped heading
    ((2.0, 0.0, math.pi), (0.0, 0.0, -math.pi), (-2.0, 0.0, 0.0)),  # facing away
])
def test_kanayama_error_hand_worked(ref, robot, expected):
    got = kanayama_error(*ref, *robot)
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_error_angle_interval_is_half_open():
    _, _, the = kanayama_error(0, 0, math.pi, 0, 0, 0)
    assert the == pytest.approx(math.pi)
    _, _, the = kanayama_error(0, 0, -math.pi, 0, 0, 0)
    assert the == pytest.approx(math.pi)


def test_pose_from_error_inverts_kanayama_error():
    rng = np.random.default_rng(1)
    for _ in range(20):
        ref = rng.uniform(-3, 3, 3)
        e = rng.uniform(-2, 2, 3)
        robot = pose_from_error(*ref, *e)
        np.testing.assert_allclose(kanayama_error(*ref, *robot), e, atol=1e-12)
        np.testing.assert_allclose(reference_from_error(*robot, *e)[:2], ref[:2], atol=1e-12)


def test_error_rate_matches_finite_difference_of_eq9():
    ref, robot = np.array([1.0, 2.0, 0.3]), np.array([0.2, 1.5, -0.4])
    v, omega, v_r, omega_r, h = 0.8, -0.6, 1.2, 0.5, 1e-6
    e0 = np.array(kanayama_error(*ref, *robot))
    ref1 = integrate_pose(*ref, v_r, omega_r, h)
    robot1 = integrate_pose(*robot, v, omega, h)
    fd = (np.array(kanayama_error(*ref1, *robot1)) - e0) / h
    np.testing.assert_allclose(fd, error_rate(*e0, v, omega, v_r, omega_r), atol=1e-5)


def test_integrate_pose_exact_arc():
    x, y, th = integrate_pose(0.0, -1.0, 0.0, 1.0, 1.0, math.pi / 2)
    np.testing.assert_allclose([x, y, th], [1.0, 0.0, math.pi / 2], atol=1e-12)
    x, y, th = integrate_pose(0.0, 0.0, 0.0, 2.0, 0.0, 1.5)
    np.testing.assert_allclose([x, y, th], [3.0, 0.0, 0.0], atol=1e-12)


def test_float_path_of_the_kinematics_equals_the_array_path():
    """The node calls these with floats (math path), the offline batches with arrays."""
    from smc_platform_controller.kinematics import error_rate, integrate_pose, kanayama_error

    rng = np.random.default_rng(9)
    args = rng.uniform(-4, 4, (6, 200))
    batch = kanayama_error(*args)
    for j in range(200):
        one = kanayama_error(*map(float, args[:, j]))
        assert all(isinstance(v, float) for v in one)
        np.testing.assert_allclose(one, [b[j] for b in batch], rtol=1e-13, atol=1e-13)
    x, y, th, v = rng.uniform(-3, 3, (4, 200))
    omega = np.concatenate([rng.uniform(-3, 3, 150), np.zeros(25), np.full(25, 1e-12)])
    batch = integrate_pose(x, y, th, v, omega, 0.01)
    for j in range(200):
        one = integrate_pose(float(x[j]), float(y[j]), float(th[j]), float(v[j]),
                             float(omega[j]), 0.01)
        np.testing.assert_allclose(one, [b[j] for b in batch], rtol=1e-12, atol=1e-12)
    e = error_rate(*args[:5], 1.0, 0.5)
    for j in range(5):
        np.testing.assert_allclose(error_rate(*map(float, args[:5, j]), 1.0, 0.5),
                                   [c[j] for c in e], rtol=1e-13)
