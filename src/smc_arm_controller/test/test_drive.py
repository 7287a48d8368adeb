"""The arm's model of the base's driver (eqs. B1-B4, smc_arm_controller.drive) and its use by
the base-motion input: the pulses of acceleration a driver makes of velocity steps, known
from the commands before any odometry shows them."""

from __future__ import annotations

import pytest

from smc_arm_controller.base_input import BaseMotionInput
from smc_arm_controller.drive import BaseDrive

A, D = 2.0, 0.5   # the default robot's rim acceleration [m/s^2] and wheel separation [m]


def _drive(delay: float = 0.0) -> BaseDrive:
    d = BaseDrive(A, D, delay)
    d.start(0.0, 0.0, 0.0)
    return d


def test_a_step_is_a_ramp_at_the_drivers_acceleration():
    d = _drive()
    d.command(0.0, 1.0, 0.0)
    v, w, a, alpha = d.motion(0.1, 0.002)
    assert (v, w) == pytest.approx((0.2, 0.0)) and (a, alpha) == pytest.approx((2.0, 0.0))
    # the ramp ends inside the interval [0.499, 0.501]: its mean is half the slope
    _, _, a, _ = d.motion(0.499, 0.002)
    assert a == pytest.approx(1.0)
    v, _, a, _ = d.motion(0.6, 0.002)
    assert v == pytest.approx(1.0) and a == pytest.approx(0.0, abs=1e-12)


def test_a_turn_ramps_each_side():
    """omega = 1 rad/s: the sides to -+0.25 m/s at 2 m/s^2, so omega' = 2 A / d = 8 rad/s^2
    for 0.125 s."""
    d = _drive()
    d.command(0.0, 0.0, 1.0)
    v, w, a, alpha = d.motion(0.05, 0.002)
    assert (v, w, a, alpha) == pytest.approx((0.0, 0.4, 0.0, 8.0))
    _, w, _, alpha = d.motion(0.2, 0.002)
    assert w == pytest.approx(1.0) and alpha == pytest.approx(0.0, abs=1e-12)


def test_a_command_acts_after_the_delay():
    d = _drive(delay=0.01)
    d.command(0.0, 1.0, 0.0)
    assert d.motion(0.005, 0.002)[2] == 0.0
    assert d.motion(0.009, 0.002)[2] == pytest.approx(1.0)   # from 0.010 of [0.009, 0.011]
    assert d.motion(0.05, 0.002)[:3] == pytest.approx((0.08, 0.0, 2.0))


def test_a_state_takes_only_commands_stamped_before_it():
    """The rule of the base-motion input: the command answering the odometry of the same
    time may or may not have arrived, so it is not used (a run is the same run either
    way); the next state takes it."""
    d = _drive()
    d.command(0.0, 1.0, 0.0)
    d.command(0.1, 0.0, 0.0)
    assert d.motion(0.1, 0.002)[2] == pytest.approx(2.0)     # the stop not yet known
    assert d.motion(0.102, 0.002)[2] == pytest.approx(-2.0)  # braking from 0.1 on


def test_the_time_going_back_restarts_the_model():
    d = _drive()
    d.command(1.0, 1.0, 0.0)
    d.command(0.5, 0.0, 0.0)
    assert d.motion(0.6, 0.002) is None      # no state until one is known again
    d.start(0.5, 0.0, 0.0)
    assert d.motion(0.6, 0.002) == pytest.approx((0.0, 0.0, 0.0, 0.0))


def test_the_odometry_gives_the_level_the_commands_the_change():
    """Odometry of 1 m/s at 0 (the drive started there); a stop commanded at 0: at the state
    of 0.1 the base decelerates at 2 m/s^2 and its twist is the odometry's less the 0.2 m/s
    the drive shed since (the odometry itself 20 ms old)."""
    b = BaseMotionInput("/odom", timeout=0.1, filter_tau=0.0, drive=BaseDrive(A, D))
    assert b.add(0.0, 1.0, 0.0, 0.0) == ""
    assert b.command(0.0, 0.0, 0.0) == ""
    m = b.motion(0.1, 0.002)
    assert (m.vx, m.ax) == pytest.approx((0.8, -2.0)) and b.drive_reason == ""


def test_without_fresh_commands_the_acceleration_is_the_odometrys():
    b = BaseMotionInput("/odom", timeout=0.1, filter_tau=0.0, drive=BaseDrive(A, D))
    b.add(0.00, 0.0, 0.0, 0.0)
    b.add(0.02, 0.02, 0.0, 0.0)
    m = b.motion(0.03, 0.002)
    assert m.ax == pytest.approx(1.0) and "no /cmd_vel" in b.drive_reason
    b.command(0.02, 1.0, 0.0)
    b.add(0.2, 0.3, 0.0, 0.0)
    m = b.motion(0.21, 0.002)   # the command 0.19 s old: stale
    assert m.ax == pytest.approx((0.3 - 0.02) / 0.18) and "0.190 s old" in b.drive_reason
    assert b.command(0.2, float("nan"), 0.0).startswith("non-finite")
