"""``ros2 run mm_bag record -o runs/NAME [topics...]``: record a rosbag2 bag (MCAP).

Raw (serialized CDR) subscriptions, no re-encoding; reliable QoS with a deep history so
nothing is lost at the suite's rates. SIGINT or SIGTERM finishes the file (summary written);
chunks are flushed every ``--flush-period`` seconds, so after a SIGKILL everything up to the
last flush still reads back. A topic named but not (yet) published is picked up as soon as a
publisher appears (its type comes from the graph).

Disk space: with less than ``--min-free`` MiB free on the output's file system, or when the
first write fails (a full disk), it exits with status 2 before recording anything. When free
space falls below ``--min-free`` during the run it finishes the file (summary written) and
exits with status 1; a write error mid-run (the disk filled anyway) stops it the same way,
with the error and the number of messages that could not be written. Never silently.

``/tf`` and ``/tf_static`` (in the default set) are not subscribed to but derived as the
recorder records, from ``/robot_description``, ``/joint_states`` and ``/odom`` (recorded with
them): every link's transform, stamped on the bag's log clock (:mod:`mm_bag.tf`), so a bag
replays in 3D in Foxglove or Lichtblick with or without tf2_msgs installed.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Sequence
from typing import Any

import rclpy
from mm_tools.cli import ArgumentParser, fail, nonnegative_float, positive_float
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mm_bag import tf
from mm_bag.writer import BagWriter, QosOffer, TopicInfo
from smc_ros.run import init_ros

#: Every topic of the suite with its type (recorded by default).
SUITE_TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/odom": "nav_msgs/msg/Odometry",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",   # beside odometry from the wheels
    "/joint_states": "sensor_msgs/msg/JointState",
    "/ground_truth/joint_states": "sensor_msgs/msg/JointState",   # beside encoders, noise
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/cmd_vel_out": "geometry_msgs/msg/TwistStamped",   # the driver's, when it publishes it
    "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
    "/arm_controller/state": "mm_interfaces/msg/SlidingModeState",
    "/platform_controller/state": "mm_interfaces/msg/SlidingModeState",
    "/arm_controller/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/platform_controller/reference": "mm_interfaces/msg/PlatformReference",
    "/platform_controller/markers": "visualization_msgs/msg/MarkerArray",
    "/arm_controller/markers": "visualization_msgs/msg/MarkerArray",
    tf.DESCRIPTION: "std_msgs/msg/String",
    tf.TF: tf.TF_TYPE,
    tf.TF_STATIC: tf.TF_TYPE,
}

#: The recorder's line once it has the URDF (the /tf of every joint state after it is derived):
#: a supervisor that records /tf (demo) starts the run after it.
DESCRIPTION_TAKEN = "record: /robot_description received"

#: Topics latched by convention (robot_state_publisher's, the sim's): subscribed transient
#: local before any publisher is known (:func:`record_qos`).
LATCHED = frozenset({tf.DESCRIPTION})

#: Seconds the recorder lets messages gather after each pass, so that one executor wake-up and
#: one :meth:`Recorder.drain` take many (a lockstep step's nine messages come a few at a time,
#: and every wake-up cost one rclpy wait set over all subscriptions). With the transforms read
#: straight from the CDR (:mod:`mm_bag.tf`), the recorder of a ``demo --task ee`` run (8000
#: steps, 72191 messages) took 3.8-5.3 CPU seconds, 16.1 before. A recorder is no control
#: loop: what it writes is only this much later; the queues (RECORD_QOS.depth) hold far more.
GATHER = 0.005

RECORD_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


def record_qos(offers: list, latched: bool = False) -> QoSProfile:
    """The subscription's QoS for publishers offering ``offers`` (rclpy QoS profiles), as
    rosbag2 adapts it: transient local when every publisher is (a latched topic, as
    /robot_description: its message published before the recorder started arrives too),
    best effort when every publisher is (a reliable reader matches no best-effort writer);
    otherwise :data:`RECORD_QOS` (reliable, volatile). With no offer yet, a topic latched by
    convention (``latched``) is subscribed transient local: volatile, it would miss the one
    message its publisher sent before the two matched."""
    if offers:
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
    best_effort = bool(offers) and all(
        q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offers)
    return QoSProfile(
        depth=RECORD_QOS.depth, history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def import_type(type_name: str):
    """The Python class of ``pkg/msg/Type``."""
    import importlib

    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _offer(info) -> QosOffer:
    q = info.qos_profile
    return QosOffer(history=q.history.name.lower(), depth=q.depth,
                    reliability=q.reliability.name.lower(),
                    durability=q.durability.name.lower(),
                    deadline_ns=q.deadline.nanoseconds, lifespan_ns=q.lifespan.nanoseconds,
                    liveliness=q.liveliness.name.lower(),
                    lease_ns=q.liveliness_lease_duration.nanoseconds,
                    avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions)


MIB = 1024 * 1024


def free_mib(path) -> float:
    """Free space [MiB] on the file system holding ``path`` (its directory)."""
    from pathlib import Path

    return shutil.disk_usage(Path(path).resolve().parent).free / MIB


class Recorder(Node):
    def __init__(self, writer: BagWriter, topics: dict[str, str | None], flush_period: float,
                 min_free: float = 0.0, context=None):
        super().__init__("recorder", context=context)
        self.writer = writer
        #: /tf and /tf_static asked for: derived from the URDF, joint states and odometry,
        #: which are recorded with them.
        self.tf: tf.TfDeriver | None = None
        if tf.TF in topics or tf.TF_STATIC in topics:
            self.tf = tf.TfDeriver()
            topics = {t: v for t, v in topics.items() if t not in (tf.TF, tf.TF_STATIC)}
            for t in (tf.DESCRIPTION, tf.JOINT_STATES, tf.ODOM):
                topics.setdefault(t, None)
        self.min_free = min_free
        self.failure: str | None = None     # why recording stopped early, if it did
        self.lost = 0                       # messages received after the failure
        self.wanted = dict(topics)          # topic -> type (None: learn from the graph)
        self.subscribed: set[str] = set()
        self.subscriptions_by_topic: dict[str, Any] = {}
        self.types: dict[str, str] = {}
        self.matched: dict[str, int] = {}
        self.received = 0
        self._try_subscribe()
        self.create_timer(0.2, self._try_subscribe)
        self.create_timer(0.05, self._report_matches)
        self.create_timer(flush_period, self._flush)

    def _try_subscribe(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        for topic, type_name in self.wanted.items():
            if topic in self.subscribed:
                continue
            known = graph.get(topic)
            if type_name is None:
                if not known:
                    continue
                type_name = known[0]
            elif known and type_name not in known:
                # e.g. /cmd_vel published as TwistStamped: record what is published.
                type_name = known[0]
            try:
                msg_type = import_type(type_name)
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().error(f"cannot record {topic}: type {type_name}: {exc}")
                self.subscribed.add(topic)
                continue
            offers = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
            self.types[topic] = type_name
            qos = record_qos(offers, latched=topic in LATCHED)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                msg_type, topic, lambda data, info, t=topic: self._on_message(t, data, info),
                qos, raw=True)
            self.subscribed.add(topic)
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def _channel(self, topic: str) -> None:
        """Register ``topic``'s channel at its first message, when its publishers are known:
        their QoS and type hash go into the bag (a subscription made before any publisher
        existed would otherwise record a default QoS and no hash)."""
        infos = self.get_publishers_info_by_topic(topic)
        offers = [_offer(i) for i in infos]
        type_hash = str(infos[0].topic_type_hash) if infos else ""
        self.writer.add_topic(TopicInfo(topic, self.types[topic], offers or [QosOffer()],
                                        type_hash))

    def drain(self) -> int:
        """Take every message already delivered to the subscriptions, in one pass per topic
        (much cheaper than one executor wake-up per message); returns how many."""
        n = 0
        for topic, sub in self.subscriptions_by_topic.items():
            while True:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, True)
                if taken is None:
                    break
                self._on_message(topic, taken[0], taken[1])
                n += 1
        return n

    def _report_matches(self) -> None:
        """Print each increase of a subscription's matched publishers: a supervisor (demo)
        starts the data flow only once the recorder is matched, so nothing is lost."""
        for topic, sub in self.subscriptions_by_topic.items():
            n = sub.get_publisher_count()
            if n > self.matched.get(topic, 0):
                print(f"record: matched {topic} ({n} publisher(s))", flush=True)
            self.matched[topic] = n

    def _fail(self, why: str) -> None:
        if self.failure is None:
            self.failure = why
            self.get_logger().error(f"record: {why}: stopping")

    def _flush(self) -> None:
        if self.failure is not None:
            return
        try:
            self.writer.flush()
        except OSError as exc:
            self._fail(f"writing {self.writer.path} failed: {exc}")
            return
        if self.min_free > 0.0:
            free = free_mib(self.writer.path)
            if free < self.min_free:
                self._fail(f"free space on {self.writer.path.parent} fell to {free:.0f} MiB "
                           f"(< --min-free {self.min_free:g} MiB); finishing the file")

    def _on_message(self, topic: str, data: bytes, info: dict[str, int]) -> None:
        self.received += 1
        if self.failure is not None:
            self.lost += 1
            return
        try:
            if topic not in self.writer.topics:
                self._channel(topic)
            received = info.get("received_timestamp") or time.time_ns()
            sent = info.get("source_timestamp") or received
            self.writer.write(topic, data, received, sent)
            if self.tf is not None:
                self._derive(topic, data, received, sent)
        except OSError as exc:
            self.lost += 1
            self._fail(f"writing {self.writer.path} failed: {exc}")


    def _derive(self, topic: str, data: bytes, received: int, sent: int) -> None:
        """/tf and /tf_static from a recorded message (a URDF that does not parse: one error,
        no transforms; the inputs are recorded all the same and ``mm_bag tf`` can add them)."""
        try:
            derived = self.tf.take(topic, data, received)
        except Exception as exc:
            self.get_logger().error(f"record: no /tf from {topic}: {exc!r}; recording the "
                                    "rest (mm_bag tf adds the transforms later)")
            self.tf = None
            return
        if derived and tf.TF not in self.writer.topics:
            tf.add_topics(self.writer)
        if derived and topic == tf.DESCRIPTION:
            print(f"{DESCRIPTION_TAKEN}: /tf derived from the joint states from here on",
                  flush=True)
        for name, payload in derived:   # logged as received, sent when their source was
            self.writer.write(name, payload, received, sent)


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="record", description=__doc__.split("\n")[0])
    ap.add_argument("topics", nargs="*", help="topics to record (default: the suite's)")
    ap.add_argument("-o", "--output", required=True,
                    help="bag directory (NAME/ with NAME_0.mcap and metadata.yaml, as ros2 bag "
                    "record writes it), or a single file if it ends in .mcap")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing bag")
    ap.add_argument("--flush-period", type=positive_float, default=0.5,
                    help="seconds between chunk flushes (bounds loss on SIGKILL)")
    ap.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    ap.add_argument("--min-free", type=nonnegative_float, default=64.0, metavar="MIB",
                    help="refuse to start with less free space than this [MiB]; stop "
                         "(finishing the file) when free space falls below it (0: off)")
    ap.add_argument("--drain-timeout", type=nonnegative_float, default=5.0,
                    help="on SIGINT/SIGTERM, seconds at most to take already-delivered "
                         "messages before finishing the file")
    return ap


def not_topic_names(topics: Sequence[str]) -> str:
    """Why ``topics`` cannot be recorded ("" when every one is a valid ROS topic name):
    checked before the bag is created, so a typo is no empty bag and exit 0."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    for t in topics:
        try:
            validate_topic_name(t)
        except InvalidTopicNameException as exc:
            reason = str(exc).splitlines()[0].removeprefix("Invalid topic name: ")
            return f"{t!r} is no topic name: {reason}"
    return ""


def too_little_space(output: str, min_free: float) -> str:
    """Why recording to ``output`` is refused at start (less than ``min_free`` MiB free), or
    ""; a directory that does not exist yet is the writer's to create (or to say why not)."""
    if min_free <= 0.0:
        return ""
    try:
        free = free_mib(output)
    except OSError:
        return ""
    return f"only {free:.0f} MiB free (< --min-free {min_free:g} MiB)" if free < min_free else ""


def drain_delivered(executor, node: Recorder, timeout: float) -> None:
    """After a stop: take what was already delivered to this process, until nothing came for
    0.3 s or ``timeout`` passed (stopping loses nothing)."""
    deadline = time.monotonic() + timeout
    last = (node.received, time.monotonic())
    while (node.failure is None and time.monotonic() < deadline
           and time.monotonic() - last[1] < 0.3):
        executor.spin_once(timeout_sec=0.05)
        node.drain()
        if node.received != last[0]:
            last = (node.received, time.monotonic())


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    args = build_parser().parse_args(argv[:len(argv) - len(ros_args)])
    bad = not_topic_names(args.topics or ())
    if bad:
        return fail("record", bad)
    short = too_little_space(args.output, args.min_free)
    if short:
        print(f"record: cannot write {args.output}: {short}", file=sys.stderr)
        return 2
    try:
        writer = BagWriter(args.output, overwrite=args.overwrite, compression=args.compression)
    except (OSError, FileExistsError) as exc:
        print(f"record: cannot write {args.output}: {exc}", file=sys.stderr)
        return 2
    # Types come from the graph once a publisher appears (a guess made earlier would miss
    # /cmd_vel published as TwistStamped, say).
    topics = dict.fromkeys(args.topics or SUITE_TOPICS)
    # On SIGINT/SIGTERM keep taking the messages already delivered to this process (drain)
    # before the file is finished, so stopping loses nothing.
    stop = init_ros(["record", *ros_args])
    node = None
    status = 0
    try:
        node = Recorder(writer, topics, args.flush_period, args.min_free)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.requested and node.failure is None:
            executor.spin_once(timeout_sec=0.1)
            node.drain()
            time.sleep(GATHER)
        drain_delivered(executor, node, args.drain_timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            writer.close()
        except OSError as exc:
            status = 1
            print(f"record: could not finish {writer.path}: {exc}; the chunks flushed before "
                  "still read back", file=sys.stderr, flush=True)
        counts = {t.name: t.count for t in writer.topics.values()}
        print(f"record: wrote {sum(counts.values())} messages to {writer.bag_path}: {counts}",
              flush=True)
        if node is not None and node.tf is not None and node.tf.before_description:
            print(f"record: {node.tf.before_description} joint state(s) came before "
                  "/robot_description: no /tf for them", flush=True)
        silent = [t for t in args.topics or () if not counts.get(t)]
        if silent:   # asked for by name, and nothing came
            print(f"record: no message on {', '.join(silent)}", flush=True)
        if node is not None:
            if node.failure is not None:
                status = 1
                print(f"record: stopped early: {node.failure}; {node.lost} message(s) "
                      "received after that were not written", file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
