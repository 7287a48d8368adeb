"""The base's motion from twist samples: the sample older than the state, its filtered
derivative, staleness and bad samples (no rclpy)."""

from __future__ import annotations

import math

import pytest

from smc_arm_controller.base_input import BaseMotionInput


def test_the_state_takes_the_newest_sample_older_than_itself_with_its_acceleration():
    b = BaseMotionInput("/odom", timeout=0.1, filter_tau=0.0)
    assert b.motion(0.0) is None and b.reason == "no /odom yet"
    for k in range(5):   # v = 2 t, omega = -t: accelerations 2 and -1
        assert b.add(k * 1e-3, 2 * k * 1e-3, 0.0, -k * 1e-3) == ""
    m = b.motion(4e-3)   # the sample of the same time is not taken: the one before is
    assert m.vx == pytest.approx(6e-3) and m.omega == pytest.approx(-3e-3)
    assert m.ax == pytest.approx(2.0) and m.alpha == pytest.approx(-1.0) and m.ay == 0.0
    assert b.motion(5e-3).vx == pytest.approx(8e-3) and b.reason == ""


def test_the_derivative_is_low_passed():
    b = BaseMotionInput("/odom", timeout=1.0, filter_tau=0.01)
    b.add(0.0, 0.0, 0.0, 0.0)
    b.add(0.001, 0.001, 0.0, 0.0)   # 1 m/s^2 from here on: the filter approaches it
    assert b.motion(0.002).ax == pytest.approx(1.0 / 11.0)
    for k in range(2, 200):
        b.add(k * 1e-3, k * 1e-3, 0.0, 0.0)
    assert b.motion(0.2).ax == pytest.approx(1.0, abs=1e-6)


def test_stale_missing_and_non_finite_samples_give_no_motion_with_the_reason():
    b = BaseMotionInput("/odom", timeout=0.1, filter_tau=0.02)
    b.add(1.0, 0.5, 0.0, 0.2)
    assert b.motion(1.05) is not None
    assert b.motion(1.2) is None and b.reason.startswith("/odom stale: 0.200 s old")
    assert "non-finite" in b.add(1.1, math.nan, 0.0, 0.0)
    assert b.motion(1.09).vx == 0.5   # the bad sample was not taken
    assert b.motion(0.5) is None and "no /odom older than the state" in b.reason
    b.reset()
    assert b.motion(2.0) is None and b.reason == "no /odom yet"


def test_a_sample_going_back_in_time_restarts_the_derivative():
    b = BaseMotionInput("/cmd_vel", timeout=1.0, filter_tau=0.0)
    b.add(1.0, 0.0, 0.0, 0.0)
    b.add(1.001, 1.0, 0.0, 0.0)
    b.add(0.0, 1.0, 0.0, 0.0)   # the sim reset: no 1000 m/s^2 spike
    assert b.motion(0.001).ax == 0.0


def test_a_second_sample_of_the_same_time_replaces_the_first():
    b = BaseMotionInput("/cmd_vel", timeout=1.0, filter_tau=0.0)
    b.add(1.0, 0.0, 0.0, 0.0)
    b.add(1.001, 5.0, 0.0, 0.0)
    b.add(1.001, 1.0, 0.0, 2.0)   # a later command for the same state: this one counts
    m = b.motion(1.002)
    assert (m.vx, m.omega) == (1.0, 2.0)
    assert m.ax == pytest.approx(1000.0) and m.alpha == pytest.approx(2000.0)


def test_the_pose_is_the_sample_older_than_the_state_advanced_to_it():
    """Odometry's pose of the step before, moved on by its twist to the state's time (the
    tool would otherwise lag the base by v dt); a twist source has none; a NaN pose is
    refused with the reason."""
    from smc_arm_controller.task import BasePose

    b = BaseMotionInput("/odom", timeout=0.1, filter_tau=0.0)
    assert b.add(1.000, 1.5, 0.0, 0.0, BasePose(2.0, 1.0, 0.1, math.pi / 2)) == ""
    assert b.add(1.001, 1.5, 0.0, 0.0, BasePose(2.0, 1.0015, 0.1, math.pi / 2)) == ""
    p = b.pose(1.001)   # the 1.000 sample, 1 ms on at 1.5 m/s heading +y
    assert (p.x, p.y, p.z, p.yaw) == pytest.approx((2.0, 1.0015, 0.1, math.pi / 2), abs=1e-12)
    assert b.pose(1.2) is None and "stale" in b.reason
    assert "non-finite /odom pose" in b.add(1.002, 1.5, 0.0, 0.0,
                                            BasePose(math.nan, 1.0, 0.1, 0.0))
    twist = BaseMotionInput("/cmd_vel", timeout=0.1, filter_tau=0.0)
    twist.add(1.0, 1.0, 0.0, 0.0)
    assert twist.pose(1.001) is None and twist.reason == "/cmd_vel carries no pose"


def test_what_the_last_derivatives_agree_on_is_fed_forward():
    """(B5) a steady acceleration passes (after ``agree`` samples); a kick of fewer samples
    (a contact's jolt: +20 m/s^2 for 1 ms, then back) is not fed forward; ``agree`` 1 is
    the derivative itself."""
    from smc_arm_controller.base_input import agreed

    assert agreed([2.0, 3.0, 2.5]) == 2.0 and agreed([-2.0, -3.0]) == -2.0
    assert agreed([2.0, -1.0, 3.0]) == 0.0 and agreed([0.0, 1.0]) == 0.0

    def fed(agree: int, v: list[float]) -> list[float]:
        b = BaseMotionInput("/odom", timeout=1.0, filter_tau=0.0, agree=agree)
        out = []
        for k, x in enumerate(v):
            b.add(k * 1e-3, x, 0.0, 0.0)
            out.append(b.motion(k * 1e-3 + 5e-4).ax)
        return out

    ramp = [k * 1e-3 for k in range(8)]            # 1 m/s^2
    assert fed(3, ramp)[3:] == pytest.approx([1.0] * 5)
    kick = [1.0, 1.0, 1.0, 1.02, 1.0, 1.0, 1.0]    # +20 then -20 m/s^2 for 1 ms each
    assert fed(1, kick)[3:5] == pytest.approx([20.0, -20.0])
    assert fed(3, kick) == [0.0] * 7
