"""platform_controller's node logic in-process (no DDS): cmd_vel equals the core's for the
same state, other encodings and garbage, streamed references, parameters, the watchdog. Each
message goes through the node's own subscription callback (its wire decode path)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import Twist, TwistStamped
from inprocess import TestableNode
from nav_msgs.msg import Odometry

from mm_interfaces.msg import PlatformReference, SlidingModeState
from smc_core.functions import quaternion_from_yaw
from smc_platform_controller.kinematics import kanayama_error, reference_from_error
from smc_platform_controller.laws import make_law
from smc_platform_controller.node import PlatformControllerNode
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


class Platform:
    """An in-process platform_controller: ``send`` an Odometry (or bytes), read its outputs."""

    def __init__(self, node: TestableNode, stamped: bool) -> None:
        self.n, self.type = node, TwistStamped if stamped else Twist

    @property
    def cmds(self) -> list:
        return self.n.decoded("/cmd_vel", self.type)

    @property
    def states(self) -> list[SlidingModeState]:
        return self.n.decoded("/platform_controller/state", SlidingModeState)

    def send(self, msg):
        before = len(self.n.out["/cmd_vel"])
        self.n.feed("/odom", msg)
        assert len(self.n.out["/cmd_vel"]) == before + 1, "one command per odometry"
        return self.cmds[-1]


@pytest.fixture
def platform(make_node):
    # The law's commands as they are: the stability limits (on by default; here without a
    # URDF, so the 1 m/s^2 fallback) have their own tests (tests/test_stability.py).
    def start(stamped=False, **params) -> Platform:
        return Platform(make_node(PlatformControllerNode, **{
            "stamped": stamped, "reference.type": "circle", "stability.enabled": False,
            **params}), stamped)
    return start


def vw(cmd) -> tuple[float, float]:
    tw = cmd.twist if isinstance(cmd, TwistStamped) else cmd
    return tw.linear.x, tw.angular.z


@pytest.mark.parametrize("stamped", [False, True])
@pytest.mark.parametrize("law", ["smc", "paper", "kanayama"])
def test_cmd_vel_equals_core_for_same_state(platform, stamped, law):
    e0 = [1.0, 0.0, 1.0]
    a = platform(stamped=stamped, law=law, initial_error=e0)
    p0 = (0.5, -0.25, 0.3)
    x0, y0, th0 = reference_from_error(*p0, *e0)
    ref = make_reference("circle", float(x0), float(y0), float(th0))
    core = make_law(law)
    rng = np.random.default_rng(5)
    t0 = 50.0
    for k, dt in enumerate([0.0, 0.4, 1.3]):
        pose = p0 if k == 0 else (p0[0] + rng.uniform(-1, 1), p0[1] + rng.uniform(-1, 1),
                                  rng.uniform(-3, 3))
        cmd = a.send(odom(t0 + dt, *pose))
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
    assert len(a.states) == 3
    st = a.states[-1]
    assert st.law == law and list(st.axis_names) == ["x", "y", "theta"]
    assert list(st.output) == list(vw(cmd))


def test_paper_law_singularity_flagged_on_the_wire(platform):
    a = platform(law="paper", initial_error=[0.0, 0.5, 0.5])
    v, w = vw(a.send(odom(1.0, 0.0, 0.0, 0.0)))
    assert math.isfinite(v) and abs(v) <= 2.0 and abs(w) <= 4.0
    assert a.states[-1].status == SlidingModeState.STATUS_SINGULAR
    assert "xe = 0" in a.states[-1].message


def test_invalid_odometry_brakes_and_streamed_reference_is_followed(platform):
    a = platform(law="kanayama")
    a.send(odom(1.0, 0.0, 0.0, 0.0))
    bad = odom(1.01, float("nan"), 0.0, 0.0)
    assert vw(a.send(bad)) == (0.0, 0.0)
    zero_q = odom(1.02, 0.0, 0.0, 0.0, quat=(0.0, 0.0, 0.0, 0.0))
    assert vw(a.send(zero_q)) == (0.0, 0.0)
    assert [s.status for s in a.states[-2:]] == [SlidingModeState.STATUS_INVALID_INPUT] * 2
    # A non-normalized quaternion is normalized, not rejected.
    qx, qy, qz, qw = quaternion_from_yaw(0.2)
    v, w = vw(a.send(odom(1.03, 0, 0, 0, quat=(0, 0, 2 * qz, 2 * qw))))
    assert (v, w) != (0.0, 0.0)

    ref = PlatformReference(x=2.0, y=1.0, theta=0.5, v=0.3, omega=0.0, v_dot=0.0)
    ref.header.stamp.sec = 2
    a.n.feed("/platform_controller/reference", ref)
    core = make_law("kanayama")
    cmd = a.send(odom(2.0, 0.0, 0.0, 0.0))
    e = kanayama_error(2.0, 1.0, 0.5, 0.0, 0.0, 0.0)
    out = core.compute(*e, 0.3, 0.0, 0.0)
    np.testing.assert_allclose(vw(cmd), [float(out.v), float(out.omega)], atol=1e-12)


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


def test_other_encodings_are_read_and_garbage_brakes(platform):
    """The per-step input is read from its bytes: a big-endian Odometry gives the same
    result as the usual little-endian one; bytes that are no Odometry are rejected with the
    reason, and the base brakes."""
    a = platform(law="kanayama")
    a.send(odom(1.0, 0.0, 0.0, 0.0))
    for k, pose in enumerate([(0.2, -0.1, 0.3), (-1.5, 2.25, -2.0)]):
        for j, msg in enumerate([odom(1.1 + k * 0.2, *pose),
                                 odom_big_endian(1.2 + k * 0.2, *pose)]):
            assert vw(a.send(msg)) != (0.0, 0.0)
            assert len(a.states) == 2 + 2 * k + j
            assert a.states[-1].status == SlidingModeState.STATUS_OK
            np.testing.assert_allclose(a.states[-1].feedback, pose, rtol=0, atol=1e-12)
    good = bytes(odom_big_endian(2.0, 0.0, 0.0, 0.0))
    for garbage in (b"\x00\x01\x00\x00" + good[4:40], b"\x13\x37" * 30, b"\x00"):
        assert vw(a.send(garbage)) == (0.0, 0.0)
        assert a.states[-1].status == SlidingModeState.STATUS_INVALID_INPUT
        assert "Odometry" in a.states[-1].message and "bytes" in a.states[-1].message


def test_runtime_parameter_validation(platform):
    a = platform(law="smc")
    law = a.n.node.law
    assert not a.n.set(**{"smc.Q1": -1.0}).successful
    assert not a.n.set(**{"limits.v_max": float("nan")}).successful
    assert not a.n.set(stamped=True).successful   # read-only
    assert a.n.node.law is law   # rejected changes installed nothing
    assert a.n.set(**{"limits.v_max": 0.2}).successful
    assert a.n.node.law is not law
    v, _ = vw(a.send(odom(1.0, 0.0, 0.0, 0.0)))
    assert abs(v) <= 0.2


def test_watchdog_brakes_on_stale_odometry_and_resumes(platform):
    a = platform(law="kanayama", state_timeout=0.2)
    v, _ = vw(a.send(odom(1.0, 0.0, 0.0, 0.0)))
    assert v != 0.0
    a.n.watchdog(after=0.25)
    assert a.states[-1].status == SlidingModeState.STATUS_WATCHDOG
    assert vw(a.cmds[-1]) == (0.0, 0.0)
    assert "stale" in a.states[-1].message
    a.n.watchdog(after=0.02)   # still stale: braking again, logged once
    assert vw(a.cmds[-1]) == (0.0, 0.0) and a.n.log.count("watchdog tripped") == 1
    v, _ = vw(a.send(odom(1.1, 0.0, 0.0, 0.0)))
    assert v != 0.0 and a.states[-1].status == SlidingModeState.STATUS_OK


def test_runtime_change_takes_effect_next_step_within_the_rate_limits(platform):
    """A law switch mid-run: the next command is the new law's, rate-limited against the
    last one sent (|dv| <= a_max dt, |domega| <= alpha_max dt through the switch)."""
    lim = {"v_max": 10.0, "omega_max": 20.0, "a_max": 2.0, "alpha_max": 5.0,
           "lat_accel_max": 0.0}   # the rate limits alone (that limit cuts omega at once)
    e0 = [0.5, 0.2, 0.1]
    a = platform(law="kanayama", initial_error=e0,
                                       **{f"limits.{k}": v for k, v in lim.items()})
    p0 = (0.3, 0.1, 0.2)
    ref = make_reference("circle", *map(float, reference_from_error(*p0, *e0)))
    core = make_law("kanayama", lim)
    stamps = [odom(10.0 + 0.01 * k, *p0) for k in range(60)]
    secs = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in stamps]
    sent, expected, kanayama_only = [], [], make_law("kanayama", lim)
    for k, msg in enumerate(stamps):
        if k == 30:
            res = a.n.set(law="smc", **{"smc.Q1": 5.0})
            assert res.successful, res.reason
            new = make_law("smc", lim, Q1=5.0)
            new.continue_from(core)
            core = new
        sent.append(vw(a.send(msg)))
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
