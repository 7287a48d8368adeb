"""The wire format of the suite's per-step messages: CDR encoding and decoding in pure Python.

Why: rclpy converts every message between its C and Python forms field by field, which is
most of what a Python node spends per message here (an ``Odometry`` carries two 36-element
covariances that become numpy arrays). So the per-step topics (``/joint_states``, ``/odom``,
``/cmd_vel``, the effort commands and the controllers' ``~/state``) are read or written
here, straight from and to the bytes; ``make bench`` measures what that saves.

Format: the ROS 2 default, plain CDR (XCDR1) little endian: a 4-byte encapsulation header
``00 01 00 00``, then the fields in declaration order, each primitive aligned to its size
(8 at most) counted from the end of that header; a string is a uint32 length including the
terminating NUL, the bytes and the NUL; a sequence is a uint32 count and its elements.
``tests/test_wire.py`` checks every function here against ``rclpy.serialization`` on random
messages.

Decoding returns light views with the message's own field names for what the nodes read
(``msg.header.stamp.sec``, ``msg.name``, ``msg.position``...). Anything this module does not
read (another encapsulation, e.g. big endian or XCDR2 from another middleware) raises
:class:`UnsupportedEncodingError`, and the caller then falls back to rclpy's deserializer and
:func:`view_of` its message: the fast path is never a different answer. Bytes that are not a
valid message raise :class:`WireError`.

No rclpy import: the one rclpy-free module of `smc_ros` (the plumbing's byte level), so the
simulator's and the tools' cores read the same bytes with rclpy hidden.
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Sequence
from typing import Any

#: Encapsulation header of plain CDR little endian (the only one written and fast-read).
CDR_LE = b"\x00\x01\x00\x00"
_PAYLOAD = 4   # alignment counts from the end of the encapsulation header

_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_D3 = struct.Struct("<3d")
_D4 = struct.Struct("<4d")
_D6 = struct.Struct("<6d")
_ZERO_COV = bytes(36 * 8)
_PAD = bytes(8)
_U8 = [bytes((n,)) for n in range(256)]
#: A float64 sequence's layout by (n, offset % 8): the whole of it, and its head (count, pads).
_DOUBLES: dict[tuple[int, int], tuple[struct.Struct, struct.Struct]] = {}
#: numpy's name of a float64 in this machine's byte order, where that is CDR's (little endian).
_NATIVE_F8 = "<f8" if sys.byteorder == "little" else None


class WireError(ValueError):
    """The bytes are not a valid message of the expected type."""


class UnsupportedEncodingError(WireError):
    """A valid encapsulation this module does not read (decode with rclpy instead)."""


# -- views --------------------------------------------------------------------------------------
class Time:
    __slots__ = ("nanosec", "sec")

    def __init__(self, sec: int = 0, nanosec: int = 0) -> None:
        self.sec, self.nanosec = sec, nanosec


class Header:
    __slots__ = ("frame_id", "stamp")

    def __init__(self, stamp: Time | None = None, frame_id: str = "") -> None:
        self.stamp = Time() if stamp is None else stamp
        self.frame_id = frame_id


class JointStateView:
    """sensor_msgs/JointState (``name`` a tuple, shared by messages with the same names)."""

    __slots__ = ("effort", "header", "name", "position", "velocity")

    def __init__(self, header: Header, name: Sequence[str], position: Sequence[float],
                 velocity: Sequence[float], effort: Sequence[float]) -> None:
        self.header, self.name = header, name
        self.position, self.velocity, self.effort = position, velocity, effort


class LaterJointState:
    """sensor_msgs/JointState with only its header read (:func:`decode_joint_state_header`):
    :meth:`view` decodes the rest when it is needed (an input kept for later, most of whose
    samples are never read)."""

    __slots__ = ("_buf", "header")

    def __init__(self, header: Header, buf: bytes) -> None:
        self.header, self._buf = header, buf

    def view(self) -> JointStateView:
        """The whole message (:class:`WireError` when its body is malformed)."""
        return decode_joint_state(self._buf)


class OdometryView:
    """nav_msgs/Odometry without the covariances: ``position`` (x, y, z), ``orientation``
    (x, y, z, w), ``linear`` and ``angular`` of the twist."""

    __slots__ = ("angular", "child_frame_id", "header", "linear", "orientation", "position")

    def __init__(self, header: Header, child_frame_id: str, position: Sequence[float],
                 orientation: Sequence[float], linear: Sequence[float],
                 angular: Sequence[float]) -> None:
        self.header, self.child_frame_id = header, child_frame_id
        self.position, self.orientation = position, orientation
        self.linear, self.angular = linear, angular


class TwistView:
    """geometry_msgs/Twist, or TwistStamped (``header`` not None)."""

    __slots__ = ("angular", "header", "linear")

    def __init__(self, header: Header | None, linear: Sequence[float],
                 angular: Sequence[float]) -> None:
        self.header, self.linear, self.angular = header, linear, angular


#: mm_interfaces/SlidingModeState's fields as its .msg declares them, in order: the layout
#: :func:`decode_sliding_mode_state` reads (a bag whose schema declares other fields is read
#: by a decoder of that schema instead: mm_bag.reader).
SLIDING_MODE_STATE_FIELDS = (
    ("std_msgs/Header", "header"), ("string", "law"), ("string[]", "axis_names"),
    ("float64[]", "reference"), ("float64[]", "feedback"), ("float64[]", "error"),
    ("float64[]", "error_dot"), ("string[]", "sliding_names"), ("float64[]", "sliding_variable"),
    ("string[]", "output_names"), ("float64[]", "output"), ("float64[]", "output_raw"),
    ("bool[]", "saturated"), ("uint8", "status"), ("string", "message"),
    ("string", "task_frame"), ("string[]", "task_names"), ("float64[]", "task_reference"),
    ("float64[]", "task_feedback"), ("float64[]", "task_error"), ("uint8", "task_status"))


class SlidingModeStateView:
    """mm_interfaces/SlidingModeState, every field by its name (numbers as tuples, names and
    flags as lists: rclpy's types but for its ``array('d')``)."""

    __slots__ = tuple(name for _, name in SLIDING_MODE_STATE_FIELDS)


# -- reading ------------------------------------------------------------------------------------
def _start(buf: bytes) -> None:
    if len(buf) < 4:
        raise WireError(f"{len(buf)} bytes: shorter than the encapsulation header")
    if buf[:4] != CDR_LE:
        if buf[0] == 0 and buf[1] <= 0x0B:   # CDR_BE, PL_CDR_*, CDR2_* ... (XTypes ids)
            raise UnsupportedEncodingError(f"encapsulation {buf[:2].hex()} (not plain CDR LE)")
        raise WireError(f"unknown encapsulation header {buf[:4].hex()}")


def _align(off: int, n: int) -> int:
    return off + (-(off - _PAYLOAD)) % n


def _count(buf: bytes, off: int, item: int) -> tuple[int, int]:
    """A sequence or string length at ``off`` (aligned), checked against the bytes left."""
    off = _align(off, 4)
    if off + 4 > len(buf):
        raise WireError("message truncated")
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if n * item > len(buf) - off:
        raise WireError(f"length {n} runs past the end of the message")
    return n, off


def _string(buf: bytes, off: int) -> tuple[str, int]:
    n, off = _count(buf, off, 1)
    if n == 0:   # not valid CDR (the NUL is counted), read as empty like most readers do
        return "", off
    if buf[off + n - 1] != 0:
        raise WireError("string without its terminating NUL")
    try:
        return buf[off:off + n - 1].decode(), off + n
    except UnicodeDecodeError as exc:
        raise WireError(f"string is not UTF-8: {exc}") from None


def _strings(buf: bytes, off: int) -> tuple[list[str], int]:
    n, off = _count(buf, off, 4)
    out = []
    for _ in range(n):
        s, off = _string(buf, off)
        out.append(s)
    return out, off


#: The name lists decoded last, by offset and bytes, newest first: a JointState stream repeats
#: its names in every message, so they are compared (one memcmp) instead of decoded again.
#: A few streams at once (a process that reads the joint states and a stamped effort command,
#: or several robots) each keep theirs.
_last_names: list[tuple[int, bytes, tuple[str, ...], int]] = []
NAME_STREAMS = 4


def _names(buf: bytes, off: int) -> tuple[tuple[str, ...], int]:
    cache = _last_names
    for k, (at, raw, names, end) in enumerate(cache):
        if at == off and buf.startswith(raw, off):
            if k:
                cache.insert(0, cache.pop(k))
            return names, end
    decoded, end = _strings(buf, off)
    cache.insert(0, (off, bytes(buf[off:end]), tuple(decoded), end))
    del cache[NAME_STREAMS:]
    return cache[0][2], end


def _doubles(buf: bytes, off: int) -> tuple[tuple[float, ...], int]:
    n, off = _count(buf, off, 8)
    if n == 0:
        return (), off
    off = _align(off, 8)
    if off + 8 * n > len(buf):
        raise WireError("message truncated")
    return struct.unpack_from(f"<{n}d", buf, off), off + 8 * n


def _fixed(s: struct.Struct, buf: bytes, off: int) -> tuple[tuple, int]:
    off = _align(off, 8)
    if off + s.size > len(buf):
        raise WireError("message truncated")
    return s.unpack_from(buf, off), off + s.size


def _header(buf: bytes, off: int) -> tuple[Header, int]:
    if off + 8 > len(buf):
        raise WireError("message truncated")
    sec, nanosec = _TIME.unpack_from(buf, off)
    frame_id, off = _string(buf, off + 8)
    return Header(Time(sec, nanosec), frame_id), off


def decode_joint_state(buf: bytes) -> JointStateView:
    _start(buf)
    header, off = _header(buf, _PAYLOAD)
    name, off = _names(buf, off)
    position, off = _doubles(buf, off)
    velocity, off = _doubles(buf, off)
    effort, off = _doubles(buf, off)
    return JointStateView(header, name, position, velocity, effort)


def decode_joint_state_header(buf: bytes) -> LaterJointState:
    """A JointState's header now, its body at :meth:`LaterJointState.view`."""
    _start(buf)
    header, _ = _header(buf, _PAYLOAD)
    return LaterJointState(header, bytes(buf))


def decode_odometry(buf: bytes) -> OdometryView:
    _start(buf)
    header, off = _header(buf, _PAYLOAD)
    child, off = _string(buf, off)
    pose, off = _fixed(_D3, buf, off)
    orientation, off = _fixed(_D4, buf, off)
    off += 36 * 8
    twist, off = _fixed(_D6, buf, off)
    if off + 36 * 8 > len(buf):
        raise WireError("message truncated")
    return OdometryView(header, child, pose, orientation, twist[:3], twist[3:])


def decode_twist(buf: bytes) -> TwistView:
    _start(buf)
    (values, _) = _fixed(_D6, buf, _PAYLOAD)
    return TwistView(None, values[:3], values[3:])


def decode_twist_stamped(buf: bytes) -> TwistView:
    _start(buf)
    header, off = _header(buf, _PAYLOAD)
    values, _ = _fixed(_D6, buf, off)
    return TwistView(header, values[:3], values[3:])


def decode_float64_multi_array(buf: bytes) -> tuple[float, ...]:
    """std_msgs/Float64MultiArray: its ``data`` (the layout is read past)."""
    _start(buf)
    n, off = _count(buf, _PAYLOAD, 12)
    for _ in range(n):   # MultiArrayDimension: string label, uint32 size, uint32 stride
        _, off = _string(buf, off)
        off = _align(off, 4) + 8
    off = _align(off, 4) + 4   # data_offset
    data, _ = _doubles(buf, off)
    return data


def _u8(buf: bytes, off: int) -> tuple[int, int]:
    if off >= len(buf):
        raise WireError("message truncated")
    return buf[off], off + 1


def _bools(buf: bytes, off: int) -> tuple[list[bool], int]:
    n, off = _count(buf, off, 1)
    return [b != 0 for b in buf[off:off + n]], off + n


#: How each field of :data:`SLIDING_MODE_STATE_FIELDS` is read, by its type.
_STATE_READERS = tuple((name, {"std_msgs/Header": _header, "string": _string,
                               "string[]": _strings, "float64[]": _doubles, "bool[]": _bools,
                               "uint8": _u8}[kind])
                       for kind, name in SLIDING_MODE_STATE_FIELDS)


def decode_sliding_mode_state(buf: bytes) -> SlidingModeStateView:
    """A controller's ``~/state`` (:data:`SLIDING_MODE_STATE_FIELDS`; what the tests and the
    bag tools read by the thousand: rclpy's deserializer took 64 us a message here, the
    bags' mcap_ros2 decoder 33 us)."""
    _start(buf)
    v = SlidingModeStateView()
    off = _PAYLOAD
    for name, read in _STATE_READERS:
        value, off = read(buf, off)
        setattr(v, name, value)
    return v


# -- views of rclpy messages (the fallback path) ----------------------------------------------
def view_of(msg: Any) -> Any:
    """The view of a deserialized rclpy message of one of the decoded types (duck-typed on its
    fields; no rclpy import)."""
    if hasattr(msg, "child_frame_id") and hasattr(msg, "pose"):
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        return OdometryView(_header_of(msg.header), msg.child_frame_id, (p.x, p.y, p.z),
                            (o.x, o.y, o.z, o.w), (lin.x, lin.y, lin.z), (ang.x, ang.y, ang.z))
    if hasattr(msg, "name") and hasattr(msg, "position"):
        return JointStateView(_header_of(msg.header), tuple(msg.name), tuple(msg.position),
                              tuple(msg.velocity), tuple(msg.effort))
    if hasattr(msg, "twist"):
        tw = msg.twist
        return TwistView(_header_of(msg.header), (tw.linear.x, tw.linear.y, tw.linear.z),
                         (tw.angular.x, tw.angular.y, tw.angular.z))
    if hasattr(msg, "linear") and hasattr(msg, "angular"):
        lin, ang = msg.linear, msg.angular
        return TwistView(None, (lin.x, lin.y, lin.z), (ang.x, ang.y, ang.z))
    if hasattr(msg, "data") and hasattr(msg, "layout"):
        return tuple(float(x) for x in msg.data)
    raise TypeError(f"no view for {type(msg).__name__}")


def _header_of(h: Any) -> Header:
    return Header(Time(h.stamp.sec, h.stamp.nanosec), h.frame_id)


# -- writing ------------------------------------------------------------------------------------
_STRINGS: dict[tuple[tuple[str, ...], int], bytes] = {}


class _Writer:
    """Appends CDR fields; ``pos`` is the offset from the start of the message."""

    __slots__ = ("parts", "pos")

    def __init__(self) -> None:
        self.parts: list[bytes] = [CDR_LE]
        self.pos = _PAYLOAD

    def _pad(self, n: int) -> None:
        k = (-(self.pos - _PAYLOAD)) % n
        if k:
            self.parts.append(_PAD[:k])
            self.pos += k

    def raw(self, b: bytes, align: int) -> None:
        self._pad(align)
        self.parts.append(b)
        self.pos += len(b)

    def u32(self, n: int) -> None:
        self.raw(_U32.pack(n), 4)

    def time(self, sec: int, nanosec: int) -> None:
        self.raw(_TIME.pack(sec, nanosec), 4)

    def string(self, s: str) -> None:
        b = s.encode()
        self.u32(len(b) + 1)
        self.parts.append(b + b"\x00")
        self.pos += len(b) + 1

    def strings(self, items: Sequence[str]) -> None:
        """A string sequence; its bytes (which depend only on the items and on the offset
        modulo 4) are kept, as name lists repeat in every message of a stream."""
        key = (tuple(items), self.pos & 3)
        chunk = _STRINGS.get(key)
        if chunk is None:
            w = _Writer()
            w.parts, w.pos = [], self.pos
            w.u32(len(items))
            for s in items:
                w.string(s)
            chunk = b"".join(w.parts)
            if len(_STRINGS) >= 256:
                _STRINGS.clear()
            _STRINGS[key] = chunk
        self.parts.append(chunk)
        self.pos += len(chunk)

    def doubles(self, values: Sequence[float]) -> None:
        """A float64 sequence: the padding to its count, the count, the padding to its
        values and the values (a sequence's layout depends only on its length and the
        offset modulo 8; several a message, every step). A numpy float64 array's own bytes
        are the values' (little endian here); anything else is packed."""
        n = len(values)
        key = (n, (self.pos - _PAYLOAD) & 7)
        layout = _DOUBLES.get(key)
        if layout is None:
            k1 = -key[1] & 3
            k2 = -(key[1] + k1 + 4) & 7 if n else 0
            if len(_DOUBLES) >= 256:
                _DOUBLES.clear()
            layout = _DOUBLES[key] = (struct.Struct(f"<{k1}xI{k2}x{n}d"),
                                      struct.Struct(f"<{k1}xI{k2}x"))
        dtype = getattr(values, "dtype", None)
        if dtype is not None and dtype.str == _NATIVE_F8 and values.ndim == 1:
            head = layout[1]
            self.parts += (head.pack(n), values.tobytes())
            self.pos += head.size + 8 * n
        else:
            self.parts.append(layout[0].pack(n, *values))
            self.pos += layout[0].size

    def bools(self, values: Sequence[bool]) -> None:
        self.u32(len(values))
        self.parts.append(bytes(map(bool, values)))
        self.pos += len(values)

    def u8(self, n: int) -> None:
        self.parts.append(_U8[n])
        self.pos += 1

    def header(self, sec: int, nanosec: int, frame_id: str) -> None:
        self.time(sec, nanosec)
        self.string(frame_id)

    def bytes(self) -> bytes:
        return b"".join(self.parts)


def split_seconds(t: float) -> tuple[int, int]:
    """Float seconds as ``builtin_interfaces/Time`` fields ``(sec, nanosec)``."""
    return divmod(int(round(t * 1e9)), 1_000_000_000)


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return CDR_LE + _TIME.pack(sec, nanosec)


def encode_joint_state(sec: int, nanosec: int, frame_id: str, name: Sequence[str],
                       position: Sequence[float], velocity: Sequence[float],
                       effort: Sequence[float]) -> bytes:
    w = _Writer()
    w.header(sec, nanosec, frame_id)
    w.strings(name)
    w.doubles(position)
    w.doubles(velocity)
    w.doubles(effort)
    return w.bytes()


def encode_odometry(sec: int, nanosec: int, frame_id: str, child_frame_id: str,
                    position: Sequence[float], orientation: Sequence[float],
                    linear: Sequence[float], angular: Sequence[float]) -> bytes:
    """nav_msgs/Odometry with zero covariances."""
    w = _Writer()
    w.header(sec, nanosec, frame_id)
    w.string(child_frame_id)
    w.raw(_D3.pack(*position) + _D4.pack(*orientation) + _ZERO_COV, 8)
    w.raw(_D6.pack(*linear, *angular) + _ZERO_COV, 8)
    return w.bytes()


def encode_twist(linear_x: float, angular_z: float) -> bytes:
    """geometry_msgs/Twist with only ``linear.x`` and ``angular.z`` set (a planar base)."""
    return CDR_LE + _D6.pack(linear_x, 0.0, 0.0, 0.0, 0.0, angular_z)


#: A TwistStamped's bytes after its stamp up to its twist (the frame, its padding), by frame:
#: a controller sends every command in the same frame.
_TWIST_FRAMES: dict[str, bytes] = {}


def encode_twist_stamped(sec: int, nanosec: int, frame_id: str, linear_x: float,
                         angular_z: float) -> bytes:
    middle = _TWIST_FRAMES.get(frame_id)
    if middle is None:
        w = _Writer()
        w.parts, w.pos = [], _PAYLOAD + 8   # after the encapsulation and the stamp
        w.string(frame_id)
        w._pad(8)
        if len(_TWIST_FRAMES) >= 64:
            _TWIST_FRAMES.clear()
        middle = _TWIST_FRAMES[frame_id] = b"".join(w.parts)
    return b"".join((CDR_LE, _TIME.pack(sec, nanosec), middle,
                     _D6.pack(linear_x, 0.0, 0.0, 0.0, 0.0, angular_z)))


def encode_float64_multi_array(data: Sequence[float]) -> bytes:
    """std_msgs/Float64MultiArray with an empty layout (what a forward command controller
    reads)."""
    w = _Writer()
    w.u32(0)   # layout.dim: empty
    w.u32(0)   # layout.data_offset
    w.doubles(data)
    return w.bytes()


def encode_sliding_mode_state(
        sec: int, nanosec: int, frame_id: str, *, law: str, axis_names: Sequence[str],
        reference: Sequence[float], feedback: Sequence[float], error: Sequence[float],
        error_dot: Sequence[float], sliding_names: Sequence[str],
        sliding_variable: Sequence[float], output_names: Sequence[str],
        output: Sequence[float], output_raw: Sequence[float], saturated: Sequence[bool],
        status: int = 0, message: str = "", task_frame: str = "",
        task_names: Sequence[str] = (), task_reference: Sequence[float] = (),
        task_feedback: Sequence[float] = (), task_error: Sequence[float] = (),
        task_status: int = 0) -> bytes:
    """mm_interfaces/SlidingModeState, a controller's ``~/state`` every step (built as a
    message it cost 40-65 us here, twice a step). The keywords are the message's fields;
    the numbers may be numpy arrays."""
    w = _Writer()
    w.header(sec, nanosec, frame_id)
    w.string(law)
    w.strings(axis_names)
    for values in (reference, feedback, error, error_dot):
        w.doubles(values)
    w.strings(sliding_names)
    w.doubles(sliding_variable)
    w.strings(output_names)
    w.doubles(output)
    w.doubles(output_raw)
    w.bools(saturated)
    w.u8(status)
    w.string(message)
    w.string(task_frame)
    w.strings(task_names)
    for values in (task_reference, task_feedback, task_error):
        w.doubles(values)
    w.u8(task_status)
    return w.bytes()
