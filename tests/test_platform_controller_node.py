"""platform_controller as a process over real DDS: cmd_vel equals the core's for the same state."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry

from mm_interfaces.msg import PlatformReference, SlidingModeState
from smc_core.functions import quaternion_from_yaw
from smc_platform_controller.kinematics import kanayama_error, reference_from_error
from smc_platform_controller.laws import make_law
from smc_platform_controller.reference import make_reference


def odom(t: float, x: float, y: float, th: float, quat=None) -> Odometry:
    m = Odometry()
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = round((t - int(t)) * 1e9)
    m.header.frame_id, m.child_frame_id = "odom", "base_link"
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    q = quat or quaternion_from_yaw(th)
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    return m


@pytest.fixture
def platform(procs, probe):
    def start(stamped=False, **params):
        proc = procs.start("smc_platform_controller", "platform_controller",
                           params={"stamped": stamped, "state_timeout": 60.0,
                                   "reference.type": "circle", **params})
        cmds = probe.subscribe("/cmd_vel", TwistStamped if stamped else Twist)
        states = probe.subscribe("/platform_controller/state", SlidingModeState)
        pub = probe.publisher("/odom", Odometry)
        probe.wait_for_subscribers("/odom", timeout=30.0)
        probe.wait_for_publishers("/cmd_vel", timeout=30.0)
        probe.wait_for_publishers("/platform_controller/state", timeout=30.0)
        probe.wait_for_output_match(proc, ["/cmd_vel", "/platform_controller/state"])
        return proc, pub, cmds, states
    return start


def exchange(probe, pub, cmds, msg, timeout=10.0):
    n = len(cmds)
    pub.publish(msg)
    probe.wait_for_messages("/cmd_vel", n + 1, timeout)
    return cmds[n]


def vw(cmd) -> tuple[float, float]:
    tw = cmd.twist if isinstance(cmd, TwistStamped) else cmd
    return tw.linear.x, tw.angular.z


@pytest.mark.parametrize("stamped", [False, True])
@pytest.mark.parametrize("law", ["smc", "paper", "kanayama"])
def test_cmd_vel_equals_core_for_same_state(platform, probe, stamped, law):
    e0 = [1.0, 0.0, 1.0]
    proc, pub, cmds, states = platform(stamped=stamped, law=law, initial_error=e0)
    p0 = (0.5, -0.25, 0.3)
    x0, y0, th0 = reference_from_error(*p0, *e0)
    ref = make_reference("circle", float(x0), float(y0), float(th0))
    core = make_law(law)
    rng = np.random.default_rng(5)
    t0 = 50.0
    for k, dt in enumerate([0.0, 0.4, 1.3]):
        pose = p0 if k == 0 else (p0[0] + rng.uniform(-1, 1), p0[1] + rng.uniform(-1, 1),
                                  rng.uniform(-3, 3))
        cmd = exchange(probe, pub, cmds, odom(t0 + dt, *pose))
        x_r, y_r, th_r, v_r, w_r, v_dot = ref.sample(dt)
        e = kanayama_error(x_r, y_r, th_r, *pose)
        if k == 0:
            np.testing.assert_allclose(e, e0, atol=1e-12)
        out = core.compute(*e, v_r, w_r, v_dot)
        assert vw(cmd) == (pytest.approx(float(out.v), abs=1e-12),
                           pytest.approx(float(out.omega), abs=1e-12))
        if stamped:
            assert cmd.header.stamp.sec == int(t0 + dt)
            assert cmd.header.frame_id == "base_link"
    probe.wait_for_messages("/platform_controller/state", 3)
    st = states[-1]
    assert st.law == law and list(st.axis_names) == ["x", "y", "theta"]
    assert list(st.output) == list(vw(cmd))
    assert proc.alive()


def test_paper_law_singularity_flagged_on_the_wire(platform, probe):
    proc, pub, cmds, states = platform(law="paper", initial_error=[0.0, 0.5, 0.5])
    v, w = vw(exchange(probe, pub, cmds, odom(1.0, 0.0, 0.0, 0.0)))
    assert math.isfinite(v) and abs(v) <= 2.0 and abs(w) <= 4.0
    probe.wait_for_messages("/platform_controller/state", 1)
    assert states[-1].status == SlidingModeState.STATUS_SINGULAR
    assert "xe = 0" in states[-1].message


def test_invalid_odometry_brakes_and_streamed_reference_is_followed(platform, probe):
    proc, pub, cmds, states = platform(law="kanayama")
    exchange(probe, pub, cmds, odom(1.0, 0.0, 0.0, 0.0))
    bad = odom(1.01, float("nan"), 0.0, 0.0)
    assert vw(exchange(probe, pub, cmds, bad)) == (0.0, 0.0)
    zero_q = odom(1.02, 0.0, 0.0, 0.0, quat=(0.0, 0.0, 0.0, 0.0))
    assert vw(exchange(probe, pub, cmds, zero_q)) == (0.0, 0.0)
    probe.wait_until(lambda: sum(s.status == SlidingModeState.STATUS_INVALID_INPUT
                                 for s in states) >= 2, 10.0, "two invalid-input states")
    # A non-normalized quaternion is normalized, not rejected.
    qx, qy, qz, qw = quaternion_from_yaw(0.2)
    v, w = vw(exchange(probe, pub, cmds, odom(1.03, 0, 0, 0, quat=(0, 0, 2 * qz, 2 * qw))))
    assert (v, w) != (0.0, 0.0)

    rpub = probe.publisher("/platform_controller/reference", PlatformReference)
    probe.wait_for_subscribers("/platform_controller/reference")
    ref = PlatformReference(x=2.0, y=1.0, theta=0.5, v=0.3, omega=0.0, v_dot=0.0)
    ref.header.stamp.sec = 2
    rpub.publish(ref)
    core = make_law("kanayama")

    def matches() -> bool:
        cmd = exchange(probe, pub, cmds, odom(2.0, 0.0, 0.0, 0.0))
        e = kanayama_error(2.0, 1.0, 0.5, 0.0, 0.0, 0.0)
        out = core.compute(*e, 0.3, 0.0, 0.0)
        return np.allclose(vw(cmd), [float(out.v), float(out.omega)])
    probe.wait_until(matches, 10.0, "command computed from the streamed reference")


def odom_big_endian(t: float, x: float, y: float, th: float) -> bytes:
    """nav_msgs/Odometry in big-endian CDR (as another middleware or machine may send it),
    written field by field."""
    out = bytearray(b"\x00\x00\x00\x00")

    def put(fmt: str, *values, align: int) -> None:
        out.extend(bytes((-(len(out) - 4)) % align))
        out.extend(struct.pack(">" + fmt, *values))

    def text(s: str) -> None:
        b = s.encode() + b"\x00"
        put("I", len(b), align=4)
        out.extend(b)

    put("iI", int(t), round((t - int(t)) * 1e9), align=4)
    text("odom")
    text("base_link")
    put("7d", x, y, 0.0, *quaternion_from_yaw(th), align=8)
    put("36d", *([0.0] * 36), align=8)
    put("6d", *([0.0] * 6), align=8)
    put("36d", *([0.0] * 36), align=8)
    return bytes(out)


def test_other_encodings_are_read_and_garbage_brakes(platform, probe):
    """The per-step input is read from its bytes: a big-endian Odometry gives the same
    result as the usual little-endian one; bytes that are no Odometry are rejected with the
    reason, and the base brakes."""
    proc, pub, cmds, states = platform(law="kanayama")
    exchange(probe, pub, cmds, odom(1.0, 0.0, 0.0, 0.0))
    for k, pose in enumerate([(0.2, -0.1, 0.3), (-1.5, 2.25, -2.0)]):
        for j, msg in enumerate([odom(1.1 + k * 0.2, *pose),
                                 odom_big_endian(1.2 + k * 0.2, *pose)]):
            assert vw(exchange(probe, pub, cmds, msg)) != (0.0, 0.0)
            probe.wait_until(lambda n=2 + 2 * k + j: len(states) >= n, 10.0, "its state")
            assert states[-1].status == SlidingModeState.STATUS_OK
            np.testing.assert_allclose(states[-1].feedback, pose, rtol=0, atol=1e-12)
    good = bytes(odom_big_endian(2.0, 0.0, 0.0, 0.0))
    for garbage in (b"\x00\x01\x00\x00" + good[4:40], b"\x13\x37" * 30, b"\x00"):
        assert vw(exchange(probe, pub, cmds, garbage)) == (0.0, 0.0)
        probe.wait_until(lambda: states[-1].status == SlidingModeState.STATUS_INVALID_INPUT,
                         10.0, "an invalid-input state")
        assert "Odometry" in states[-1].message and "bytes" in states[-1].message
    assert proc.alive()


def test_runtime_parameter_validation(platform, probe):
    proc, pub, cmds, states = platform(law="smc")
    assert not probe.set_parameters("/platform_controller", {"smc.Q1": -1.0})[0].successful
    res = probe.set_parameters("/platform_controller", {"limits.v_max": float("nan")})
    assert not res[0].successful
    assert not probe.set_parameters("/platform_controller", {"stamped": True})[0].successful
    assert probe.set_parameters("/platform_controller", {"limits.v_max": 0.2})[0].successful
    v, _ = vw(exchange(probe, pub, cmds, odom(1.0, 0.0, 0.0, 0.0)))
    assert abs(v) <= 0.2


def test_watchdog_brakes_on_stale_odometry_and_resumes(platform, probe):
    _, pub, cmds, states = platform(law="kanayama", state_timeout=0.2)
    v, _ = vw(exchange(probe, pub, cmds, odom(1.0, 0.0, 0.0, 0.0)))
    assert v != 0.0
    probe.wait_until(lambda: any(s.status == SlidingModeState.STATUS_WATCHDOG for s in states),
                     10.0, "watchdog state")
    probe.wait_until(lambda: vw(cmds[-1]) == (0.0, 0.0), 10.0, "zero command")
    assert "stale" in next(s.message for s in states
                           if s.status == SlidingModeState.STATUS_WATCHDOG)
    n = len(cmds)
    pub.publish(odom(1.1, 0.0, 0.0, 0.0))
    probe.wait_until(lambda: any(vw(c)[0] != 0.0 for c in cmds[n:]), 10.0, "resumed command")
    probe.wait_until(lambda: states[-1].status == SlidingModeState.STATUS_OK, 10.0, "resumed")


def test_runtime_change_takes_effect_next_step_within_the_rate_limits(platform, probe):
    """A law switch mid-run: the next command is the new law's, rate-limited against the
    last one sent (|dv| <= a_max dt, |domega| <= alpha_max dt through the switch)."""
    lim = {"v_max": 10.0, "omega_max": 20.0, "a_max": 2.0, "alpha_max": 5.0,
           "lat_accel_max": 0.0}   # the rate limits alone (that limit cuts omega at once)
    e0 = [0.5, 0.2, 0.1]
    proc, pub, cmds, states = platform(law="kanayama", initial_error=e0,
                                       **{f"limits.{k}": v for k, v in lim.items()})
    p0 = (0.3, 0.1, 0.2)
    ref = make_reference("circle", *map(float, reference_from_error(*p0, *e0)))
    core = make_law("kanayama", lim)
    stamps = [odom(10.0 + 0.01 * k, *p0) for k in range(60)]
    secs = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in stamps]
    sent, expected, kanayama_only = [], [], make_law("kanayama", lim)
    for k, msg in enumerate(stamps):
        if k == 30:
            res = probe.set_parameters("/platform_controller", {"law": "smc", "smc.Q1": 5.0})
            assert res[0].successful, res[0].reason
            new = make_law("smc", lim, Q1=5.0)
            new.continue_from(core)
            core = new
        sent.append(vw(exchange(probe, pub, cmds, msg)))
        x_r, y_r, th_r, v_r, w_r, v_dot = ref.sample(secs[k] - secs[0])
        e = kanayama_error(x_r, y_r, th_r, *p0)
        dt = secs[k] - secs[k - 1] if k else 0.0
        out = core.compute(*e, v_r, w_r, v_dot, dt)
        expected.append((float(out.v), float(out.omega)))
        other = kanayama_only.compute(*e, v_r, w_r, v_dot, dt)
        if k == 30:
            switched_raw = float(out.v_raw)
            stayed = (float(other.v), float(other.omega))
    np.testing.assert_allclose(sent, expected, atol=1e-9)
    d = np.abs(np.diff(np.array(sent), axis=0))
    assert d[:, 0].max() <= 2.0 * 0.01 + 1e-9 and d[:, 1].max() <= 5.0 * 0.01 + 1e-9
    # The switch took effect at once (not the old law's command) and asked for far more than
    # the rate limit let through.
    assert not np.allclose(sent[30], stayed, atol=1e-6)
    assert abs(switched_raw - sent[29][0]) > 0.1
    assert proc.alive()
