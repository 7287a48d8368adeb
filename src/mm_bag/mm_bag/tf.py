"""``/tf`` and ``/tf_static`` for a bag, derived from its ``/robot_description``,
``/joint_states`` and ``/odom`` as robot_state_publisher and a base driver would publish them
(#38), so the ecosystem's 3D viewers (Foxglove, Lichtblick) show the robot move:

* ``/tf_static``: every fixed joint's transform, one message, at the URDF's first arrival;
* ``/tf``: per joint state, every movable joint's ``parent -> child`` transform at its
  position; per odometry, ``odom -> base_link`` (its header's frames) at its pose.

The transforms are stamped on the bag's log clock (the log time of the message they come
from): a viewer plays a bag on its log time and looks transforms up by their stamp, so the two
must be one clock (the joint states keep their own sim-time stamps). Written with the
``tf2_msgs/msg/TFMessage`` schema whether or not tf2_msgs is installed (its definition is one
line over geometry_msgs, which is; the CDR is encoded here).

``ros2 run mm_bag tf RUN [--urdf FILE]`` adds them to a bag recorded without them (the recorder
writes them as it records); ``--urdf`` where the bag has no ``/robot_description`` (it is
added too).
"""

from __future__ import annotations

import os
import struct
import sys
from collections.abc import Sequence
from pathlib import Path

from mm_tools.cli import ArgumentParser, existing_file, fail

from mm_bag.writer import BagWriter, QosOffer, TopicInfo
from mm_description.tf_tree import Frame, TfTree
from smc_ros import wire

TF, TF_STATIC, DESCRIPTION = "/tf", "/tf_static", "/robot_description"
JOINT_STATES, ODOM = "/joint_states", "/odom"
TF_TYPE = "tf2_msgs/msg/TFMessage"
#: Its type hash in Jazzy (REP 2011's RIHS01 of its type description; the channels carry it, as
#: rosbag2's do; a test recomputes it with rosbags).
TF_TYPE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
#: ``/tf_static`` as robot_state_publisher offers it (a late reader gets it).
STATIC_OFFER = QosOffer(depth=1, durability="transient_local")


def encode_tf(frames: Sequence[Frame], stamp_ns: int) -> bytes:
    """A ``tf2_msgs/msg/TFMessage`` (CDR, little endian) of ``frames``, each stamped
    ``stamp_ns``."""
    buf = bytearray(b"\x00\x01\x00\x00")
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)

    def pad(n: int) -> None:
        buf.extend(b"\x00" * (-(len(buf) - 4) % n))

    def u32(fmt: str, v: int) -> None:
        pad(4)
        buf.extend(struct.pack(fmt, v))

    def string(s: str) -> None:
        data = s.encode() + b"\x00"
        u32("<I", len(data))
        buf.extend(data)

    u32("<I", len(frames))
    for f in frames:
        u32("<i", sec)
        u32("<I", nanosec)
        string(f.parent)
        string(f.child)
        pad(8)
        buf.extend(struct.pack("<7d", *f.translation, *f.rotation))
    return bytes(buf)


class TfDeriver:
    """Turns a bag's messages into its transforms: :meth:`take` each message (topic, CDR bytes,
    log time) and write what it returns."""

    def __init__(self, urdf: str | None = None) -> None:
        self.tree: TfTree | None = None
        self.before_description = 0     # joint states that came before the URDF
        if urdf is not None:
            self.tree = TfTree(urdf)

    def take(self, topic: str, data: bytes, log_ns: int) -> list[tuple[str, bytes]]:
        from rclpy.serialization import deserialize_message

        from smc_ros.topics import decode_view  # straight from the CDR (every message)

        if topic == DESCRIPTION and self.tree is None:
            from std_msgs.msg import String

            self.tree = TfTree(deserialize_message(data, String).data)
            return [(TF_STATIC, encode_tf(self.tree.fixed(), log_ns))]
        if topic == JOINT_STATES:
            if self.tree is None:
                self.before_description += 1
                return []
            from sensor_msgs.msg import JointState

            js = decode_view(data, wire.decode_joint_state, JointState)
            frames = self.tree.moving(dict(zip(js.name, js.position, strict=False)))
            return [(TF, encode_tf(frames, log_ns))] if frames else []
        if topic == ODOM:
            from nav_msgs.msg import Odometry

            o = decode_view(data, wire.decode_odometry, Odometry)
            child, t, r = o.child_frame_id or "base_link", tuple(o.position), tuple(o.orientation)
            if self.tree is not None:   # odom -> the root where base_link hangs below it
                child, (t, r) = self.tree.root_pose(child, (t, r))
            frame = Frame(o.header.frame_id or "odom", child, t, r)
            return [(TF, encode_tf([frame], log_ns))]
        return []

    def static(self, log_ns: int) -> list[tuple[str, bytes]]:
        """``/tf_static`` now (a URDF given up front)."""
        return [] if self.tree is None else [(TF_STATIC, encode_tf(self.tree.fixed(), log_ns))]


def add_topics(writer: BagWriter) -> None:
    """The channels of the derived topics."""
    writer.add_topic(TopicInfo(TF, TF_TYPE, [QosOffer(depth=100)], TF_TYPE_HASH))
    writer.add_topic(TopicInfo(TF_STATIC, TF_TYPE, [STATIC_OFFER], TF_TYPE_HASH))


def rewrite_with_tf(bag: Path, urdf: str | None) -> dict[str, int]:
    """The bag again with its transforms (and ``urdf`` as /robot_description if given),
    replacing it; returns the counts of the added topics."""
    from mm_bag.reader import bag_files, read_bag

    contents = read_bag(bag)
    for w in contents.warnings:
        print(f"tf: {w}", file=sys.stderr)
    if urdf is None and DESCRIPTION not in contents.types:
        raise ValueError(f"{bag} has no {DESCRIPTION}: give the robot's URDF with --urdf")
    kept = [m for m in contents.messages if m.topic not in (TF, TF_STATIC)]
    files = bag_files(bag)
    bare = bag.suffix == ".mcap"
    tmp = bag.parent / f".{bag.name}.tf-tmp"
    writer = BagWriter(tmp.with_suffix(".mcap") if bare else tmp / bag.name, overwrite=True)
    for topic, type_name in contents.types.items():
        if topic not in (TF, TF_STATIC):
            writer.add_topic(TopicInfo(topic, type_name,
                                       metadata=contents.channel_metadata.get(topic)))
    add_topics(writer)
    if urdf is not None and DESCRIPTION not in contents.types:
        from rclpy.serialization import serialize_message
        from std_msgs.msg import String

        writer.add_topic(TopicInfo(DESCRIPTION, "std_msgs/msg/String", [STATIC_OFFER]))
        if kept:
            writer.write(DESCRIPTION, serialize_message(String(data=urdf)), kept[0].log_ns)
    deriver = TfDeriver(urdf)
    counts = {TF: 0, TF_STATIC: 0}
    for k, m in enumerate(kept):   # each transform logged and sent as the message it comes from
        derived = deriver.static(m.log_ns) if k == 0 else []
        for topic, data in derived + deriver.take(m.topic, m.data, m.log_ns):
            writer.write(topic, data, m.log_ns, m.publish_ns)
            counts[topic] += 1
        writer.write(m.topic, m.data, m.log_ns, m.publish_ns)
    writer.close()
    if bare:
        os.replace(writer.path, bag)
        return counts
    for stale in files:
        stale.unlink()
    for new in (tmp / bag.name).iterdir():
        os.replace(new, bag / new.name)
    (tmp / bag.name).rmdir()
    tmp.rmdir()
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    ap = ArgumentParser(prog="tf", description=__doc__.split("\n")[0].strip("`"))
    ap.add_argument("bag", help="a bag directory or .mcap file")
    ap.add_argument("--urdf", type=existing_file, default=None,
                    help="the robot's URDF, where the bag has no /robot_description")
    args = ap.parse_args(argv)
    urdf = Path(args.urdf).read_text() if args.urdf else None
    try:
        counts = rewrite_with_tf(Path(args.bag), urdf)
    except (ValueError, OSError) as exc:
        return fail("tf", str(exc))
    print(f"tf: {args.bag}: added {counts[TF]} /tf and {counts[TF_STATIC]} /tf_static "
          "messages")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
