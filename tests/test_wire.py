"""smc_ros.wire against rclpy's own serializer: every encoder's bytes deserialize to the same
message, every decoder reads rclpy's bytes to the same values, on random messages covering
every alignment; broken bytes raise WireError, never anything else."""

from __future__ import annotations

import math
import random
import string

import pytest
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from mm_interfaces.msg import SlidingModeState
from smc_ros import wire

N = 200


def _name(rng: random.Random) -> str:
    alphabet = string.ascii_letters + "_/" + "éß中"
    return "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 9)))


def _float(rng: random.Random) -> float:
    r = rng.random()
    if r < 0.05:
        return rng.choice([math.nan, math.inf, -math.inf, -0.0, 5e-324])
    return rng.uniform(-1e3, 1e3) * 10.0 ** rng.randint(-8, 8)


def _floats(rng: random.Random, n: int | None = None) -> list[float]:
    return [_float(rng) for _ in range(rng.randint(0, 5) if n is None else n)]


def _same(a, b) -> bool:
    a, b = list(a), list(b)
    return len(a) == len(b) and all(
        (math.isnan(x) and math.isnan(y)) or (x == y and math.copysign(1, x) == math.copysign(1, y))
        for x, y in zip(a, b, strict=True))


def _stamp(rng: random.Random) -> tuple[int, int]:
    return rng.randint(-2**31, 2**31 - 1), rng.randint(0, 2**32 - 1)


def test_joint_state_both_ways():
    for seed in range(N):
        _joint_state_both_ways(random.Random(seed))


def _joint_state_both_ways(rng: random.Random) -> None:
    sec, nsec = _stamp(rng)
    frame = _name(rng)
    names = [_name(rng) for _ in range(rng.randint(0, 6))]
    pos, vel, eff = _floats(rng), _floats(rng), _floats(rng)
    back = deserialize_message(wire.encode_joint_state(sec, nsec, frame, names, pos, vel, eff),
                               JointState)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (sec, nsec)
    assert back.header.frame_id == frame and list(back.name) == names
    assert _same(back.position, pos) and _same(back.velocity, vel) and _same(back.effort, eff)

    msg = JointState(name=names, position=pos, velocity=vel, effort=eff)
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nsec, frame
    view = wire.decode_joint_state(serialize_message(msg))
    assert (view.header.stamp.sec, view.header.stamp.nanosec, view.header.frame_id) == (
        sec, nsec, frame)
    assert list(view.name) == names
    assert _same(view.position, pos) and _same(view.velocity, vel) and _same(view.effort, eff)


def test_odometry_both_ways():
    for seed in range(N):
        _odometry_both_ways(random.Random(seed))


def _odometry_both_ways(rng: random.Random) -> None:
    sec, nsec = _stamp(rng)
    frame, child = _name(rng), _name(rng)
    p, o, lin, ang = _floats(rng, 3), _floats(rng, 4), _floats(rng, 3), _floats(rng, 3)
    back = deserialize_message(wire.encode_odometry(sec, nsec, frame, child, p, o, lin, ang),
                               Odometry)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (sec, nsec)
    assert (back.header.frame_id, back.child_frame_id) == (frame, child)
    bp, bo = back.pose.pose.position, back.pose.pose.orientation
    bl, ba = back.twist.twist.linear, back.twist.twist.angular
    assert _same((bp.x, bp.y, bp.z), p) and _same((bo.x, bo.y, bo.z, bo.w), o)
    assert _same((bl.x, bl.y, bl.z), lin) and _same((ba.x, ba.y, ba.z), ang)
    assert not any(back.pose.covariance) and not any(back.twist.covariance)

    msg = Odometry(child_frame_id=child)
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nsec, frame
    pp, po = msg.pose.pose.position, msg.pose.pose.orientation
    pp.x, pp.y, pp.z = p
    po.x, po.y, po.z, po.w = o
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    tl.x, tl.y, tl.z = lin
    ta.x, ta.y, ta.z = ang
    msg.pose.covariance = [rng.random() for _ in range(36)]   # read past, not mistaken
    msg.twist.covariance = [rng.random() for _ in range(36)]
    for view in (wire.decode_odometry(serialize_message(msg)), wire.view_of(msg)):
        assert (view.header.stamp.sec, view.header.stamp.nanosec) == (sec, nsec)
        assert (view.header.frame_id, view.child_frame_id) == (frame, child)
        assert _same(view.position, p) and _same(view.orientation, o)
        assert _same(view.linear, lin) and _same(view.angular, ang)


def test_twists_both_ways():
    for seed in range(N):
        _twists_both_ways(random.Random(seed))


def _twists_both_ways(rng: random.Random) -> None:
    sec, nsec = _stamp(rng)
    frame = _name(rng)
    v, w = _float(rng), _float(rng)
    back = deserialize_message(wire.encode_twist(v, w), Twist)
    assert _same((back.linear.x, back.angular.z), (v, w))
    assert (back.linear.y, back.linear.z, back.angular.x, back.angular.y) == (0, 0, 0, 0)
    back = deserialize_message(wire.encode_twist_stamped(sec, nsec, frame, v, w), TwistStamped)
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == (
        sec, nsec, frame)
    assert _same((back.twist.linear.x, back.twist.angular.z), (v, w))

    lin, ang = _floats(rng, 3), _floats(rng, 3)
    tw = Twist()
    tw.linear.x, tw.linear.y, tw.linear.z = lin
    tw.angular.x, tw.angular.y, tw.angular.z = ang
    ts = TwistStamped(twist=tw)
    ts.header.stamp.sec, ts.header.stamp.nanosec, ts.header.frame_id = sec, nsec, frame
    for view in (wire.decode_twist(serialize_message(tw)), wire.view_of(tw)):
        assert view.header is None and _same(view.linear, lin) and _same(view.angular, ang)
    for view in (wire.decode_twist_stamped(serialize_message(ts)), wire.view_of(ts)):
        assert (view.header.stamp.sec, view.header.stamp.nanosec, view.header.frame_id) == (
            sec, nsec, frame)
        assert _same(view.linear, lin) and _same(view.angular, ang)


def test_float64_multi_array_both_ways():
    for seed in range(N):
        _float64_multi_array_both_ways(random.Random(seed))


def _float64_multi_array_both_ways(rng: random.Random) -> None:
    data = _floats(rng)
    back = deserialize_message(wire.encode_float64_multi_array(data), Float64MultiArray)
    assert _same(back.data, data) and not back.layout.dim and back.layout.data_offset == 0
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=_name(rng), size=rng.randint(0, 9),
                                          stride=rng.randint(0, 9))
                      for _ in range(rng.randint(0, 3))]
    msg.layout.data_offset = rng.randint(0, 5)
    assert _same(wire.decode_float64_multi_array(serialize_message(msg)), data)
    assert _same(wire.view_of(msg), data)


def test_sliding_mode_state_both_ways():
    """A controller's ``~/state`` written straight to the wire reads back, through rclpy's
    deserializer, as the message with the same fields (numpy arrays among the numbers, their
    bytes taken as they are, strided views among them; every alignment)."""
    import numpy as np

    names = ("axis_names", "sliding_names", "output_names", "task_names")
    numbers = ("reference", "feedback", "error", "error_dot", "sliding_variable", "output",
               "output_raw", "task_reference", "task_feedback", "task_error")
    for seed in range(N):
        rng = random.Random(seed)
        sec, nsec = _stamp(rng)
        frame = _name(rng)
        fields = {k: [_name(rng) for _ in range(rng.randint(0, 4))] for k in names}
        fields |= {k: _floats(rng) for k in numbers}
        fields |= {"law": _name(rng), "message": _name(rng), "task_frame": _name(rng),
                   "saturated": [rng.random() < 0.5 for _ in range(rng.randint(0, 4))],
                   "status": rng.randint(0, 3), "task_status": rng.randint(0, 255)}
        arrays = {k: np.array(v, dtype=float) if rng.random() < 0.5 else   # or a strided view
                  np.repeat(np.array(v, dtype=float), 2)[::2]
                  for k, v in fields.items() if k in numbers and rng.random() < 0.5}
        back = deserialize_message(
            wire.encode_sliding_mode_state(sec, nsec, frame, **(fields | arrays)),
            SlidingModeState)
        assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == (
            sec, nsec, frame)
        for k, v in fields.items():
            got = getattr(back, k)
            assert _same(got, v) if k in numbers else list(got) == v if isinstance(
                v, list) else got == v, (seed, k, got, v)


def _sliding_mode_state(rng: random.Random) -> SlidingModeState:
    msg = SlidingModeState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = _stamp(rng)
    msg.header.frame_id = _name(rng)
    for field, kind in msg.get_fields_and_field_types().items():
        if kind == "sequence<string>":
            setattr(msg, field, [_name(rng) for _ in range(rng.randint(0, 4))])
        elif kind == "sequence<double>":
            setattr(msg, field, _floats(rng))
        elif kind == "sequence<boolean>":
            setattr(msg, field, [rng.random() < 0.5 for _ in range(rng.randint(0, 4))])
        elif kind == "string":
            setattr(msg, field, _name(rng))
        elif kind == "uint8":
            setattr(msg, field, rng.randint(0, 255))
    return msg


def test_sliding_mode_state_reads_every_field_of_rclpys_bytes():
    """What the tests and the bag tools read: every field of the message (the view has them
    all: a field added to the message fails here), at every alignment."""
    for seed in range(N):
        msg = _sliding_mode_state(random.Random(seed))
        view = wire.decode_sliding_mode_state(serialize_message(msg))
        assert (view.header.stamp.sec, view.header.stamp.nanosec, view.header.frame_id) == (
            msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id)
        for field, kind in msg.get_fields_and_field_types().items():
            if field == "header":
                continue
            got, want = getattr(view, field), getattr(msg, field)
            if kind == "sequence<double>":
                assert isinstance(got, tuple) and _same(got, want), (seed, field)
            else:
                assert got == want and type(got) is type(want), (seed, field, got, want)


def test_repeated_names_are_reused_only_when_their_bytes_repeat():
    def js(names, x, frame=""):
        m = JointState(name=names, position=[x] * len(names), velocity=[x] * len(names))
        m.header.frame_id = frame
        return serialize_message(m)

    first = wire.decode_joint_state(js(["ab", "c"], 1.0))
    again = wire.decode_joint_state(js(["ab", "c"], 2.0))
    assert again.name is first.name and again.name == ("ab", "c")
    assert again.position == (2.0, 2.0)
    for names in (["ab", "d"], ["ab", "cd"], ["ab"], ["ab", "c", "e"], []):
        assert wire.decode_joint_state(js(names, 3.0)).name == tuple(names)
    # the same names after a longer frame_id start elsewhere: decoded, not mistaken
    assert wire.decode_joint_state(js(["ab", "c"], 1.0, "odom")).name == ("ab", "c")
    assert wire.decode_joint_state(js(["x", "y"], 1.0, "odom")).name == ("x", "y")


def test_two_streams_at_once_keep_their_name_lists():
    """A process that reads two JointState streams (joint states and a stamped effort
    command; several robots) alternately: each stream's names are reused, none decoded
    wrong, and a fifth stream pushes the oldest out, never a wrong match."""
    def js(names, x):
        return serialize_message(JointState(name=names, position=[x] * len(names)))

    streams = [["a", "b", "c"], ["a", "b"], ["w_l", "w_r", "a", "b", "c"], ["x"], ["y", "z"]]
    firsts = [wire.decode_joint_state(js(n, 0.0)).name for n in streams[:2]]
    for k in range(6):
        for n, first in zip(streams[:2], firsts, strict=True):
            got = wire.decode_joint_state(js(n, float(k)))
            assert got.name == tuple(n) and got.name is first and got.position[0] == k
    for _ in range(3):
        for n in streams:
            assert wire.decode_joint_state(js(n, 1.0)).name == tuple(n)
    assert len(wire._last_names) <= wire.NAME_STREAMS


def test_a_header_now_and_the_body_later():
    msg = JointState(name=["a", "b"], position=[1.0, 2.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 12, 345, "base"
    data = serialize_message(msg)
    later = wire.decode_joint_state_header(data)
    stamp = later.header.stamp
    assert (stamp.sec, stamp.nanosec, later.header.frame_id) == (12, 345, "base")
    assert later.view().name == ("a", "b") and later.view().position == (1.0, 2.0)
    # a body cut short: the header reads, the body raises when asked
    cut = wire.decode_joint_state_header(data[:40])
    with pytest.raises(wire.WireError):
        cut.view()


def test_clock_and_seconds():
    from rosgraph_msgs.msg import Clock

    for t, expected in ((0.0, (0, 0)), (1.5, (1, 500_000_000)), (2.000000001, (2, 1)),
                        (-0.25, (-1, 750_000_000)), (123456.9999999999, (123457, 0))):
        assert wire.split_seconds(t) == expected, t
        back = deserialize_message(wire.encode_clock(*expected), Clock)
        assert (back.clock.sec, back.clock.nanosec) == expected


VALID = {
    "joint_state": (wire.decode_joint_state,
                    serialize_message(JointState(name=["a", "bb"], position=[1.0, 2.0],
                                                 velocity=[3.0], effort=[]))),
    "odometry": (wire.decode_odometry, serialize_message(Odometry(child_frame_id="base"))),
    "twist": (wire.decode_twist, serialize_message(Twist())),
    "twist_stamped": (wire.decode_twist_stamped, serialize_message(TwistStamped())),
    "float64_multi_array": (wire.decode_float64_multi_array, serialize_message(
        Float64MultiArray(data=[1.0, 2.0], layout=MultiArrayLayout(
            dim=[MultiArrayDimension(label="x")])))),
    "sliding_mode_state": (wire.decode_sliding_mode_state,
                           serialize_message(_sliding_mode_state(random.Random(7)))),
}


@pytest.mark.parametrize("kind", VALID)
def test_every_truncation_raises_wire_error(kind):
    decode, data = VALID[kind]
    decoded = []
    for n in range(len(data) + 1):
        try:
            decode(data[:n])
            decoded.append(n)
        except wire.WireError:
            pass
    # Only the serializer's trailing padding (to a multiple of 8) may be cut off.
    assert decoded == list(range(decoded[0], len(data) + 1)) and len(data) - decoded[0] < 8


@pytest.mark.parametrize("kind", VALID)
def test_corrupted_bytes_decode_or_raise_wire_error(kind):
    decode, data = VALID[kind]
    rng = random.Random(kind)
    for _ in range(300):
        b = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(4, len(b))] = rng.randrange(256)
        try:
            decode(bytes(b))
        except wire.WireError:
            pass


def test_other_encapsulations_are_left_to_rclpy():
    data = serialize_message(Twist())
    with pytest.raises(wire.UnsupportedEncodingError):
        wire.decode_twist(b"\x00\x00\x00\x00" + data[4:])   # CDR big endian
    with pytest.raises(wire.UnsupportedEncodingError):
        wire.decode_twist(b"\x00\x07\x00\x00" + data[4:])   # XCDR2 little endian
    with pytest.raises(wire.WireError) as info:
        wire.decode_twist(b"\x7f\x01\x00\x00" + data[4:])
    assert not isinstance(info.value, wire.UnsupportedEncodingError)
