"""``ros2 run mm_bag play runs/NAME [--rate R] [--topics ...]``: replay a bag.

Republishes the recorded serialized messages (no re-encoding) of a bag directory or a bare
``.mcap`` file (one cut short by a crash up to the damage, with a warning) with their original
spacing, ``/clock`` included, so controllers can run against recorded data (start them with
``use_sim_time:=true``). The spacing is the receive times (``--pace receive``) or the bag's
sim time (``--pace clock``), scaled by ``--rate``. ``--wait-subscribers TOPIC[=N]`` waits
for the subscribers it names (exit 1 after ``--wait-timeout``: nothing is played to nobody);
``--delay`` waits a little longer (as ``ros2 bag play --delay``) so that the subscribers' side
of the discovery completes too. At the end it waits until every matched reader has
acknowledged what it was sent. SIGINT stops it (exit 130).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

import rclpy
from mm_tools.cli import ArgumentParser, existing_file, fail, nonnegative_float, positive_float
from rclpy.executors import ExternalShutdownException

from mm_bag.reader import NotABagError, read_bag
from mm_bag.record import import_type
from smc_ros.qos import RELIABLE_PUB
from smc_ros.run import init_ros, make_executor
from smc_ros.topics import FLUSH_TIMEOUT, flush_publishers


def clock_times(contents) -> list[int]:
    """Each message's place on the bag's sim time: the latest ``/clock`` at or before it in
    log-time order (the first ``/clock`` for the messages before it) [ns]."""
    clocks = [m for m in contents.messages if m.topic == "/clock"]
    if not clocks:
        raise ValueError("--pace clock: the bag has no /clock messages")
    decode = wire_clock_decoder()
    current = decode(clocks[0].data)
    out = []
    for m in contents.messages:
        if m.topic == "/clock":
            current = decode(m.data)
        out.append(current)
    return out


def wire_clock_decoder():
    """``rosgraph_msgs/Clock`` bytes -> ns (plain CDR: 4 bytes encapsulation, sec, nanosec)."""
    import struct

    def decode(data: bytes) -> int:
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        return sec * 1_000_000_000 + nanosec
    return decode


def parse_waits(items: Sequence[str] | None) -> dict[str, int]:
    """``["/joint_states", "/odom=2"]`` -> ``{"/joint_states": 1, "/odom": 2}``."""
    out: dict[str, int] = {}
    for item in items or ():
        topic, _, n = item.partition("=")
        try:
            count = int(n) if n else 1
        except ValueError:
            raise ValueError(f"--wait-subscribers {item}: the count must be an integer") from None
        if not topic.startswith("/") or count < 1:
            raise ValueError(f"--wait-subscribers {item}: expected /TOPIC or /TOPIC=N (N >= 1)")
        out[topic] = count
    return out


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="play", description=__doc__.split("\n")[0])
    ap.add_argument("bag", type=existing_file,
                    help="a bag directory (metadata.yaml and .mcap files) or a .mcap file")
    ap.add_argument("--rate", type=positive_float, default=1.0, help="playback speed factor")
    ap.add_argument("--topics", nargs="+", help="replay only these topics")
    ap.add_argument("--pace", choices=["receive", "clock"], default="receive",
                    help="spacing of the messages: their receive times (log time) or the "
                    "bag's /clock (sim time: a run recorded slower or faster than real time "
                    "plays at its own sim rate)")
    ap.add_argument("--wait-subscribers", nargs="+", metavar="TOPIC[=N]",
                    help="before playing, wait until each TOPIC has N matched subscribers "
                    "(default 1); without it, wait up to 2 s for one subscriber per topic")
    ap.add_argument("--wait-timeout", type=positive_float, default=30.0,
                    help="seconds --wait-subscribers waits; then exit 1 naming the missing")
    ap.add_argument("--delay", type=nonnegative_float, default=0.0,
                    help="seconds to sleep (spinning) after the subscribers matched")
    return ap


def wait_for_subscribers(executor, pubs: dict, need: dict[str, int], timeout: float,
                         stop) -> dict[str, int]:
    """Spin until every topic of ``need`` has its subscribers (or ``timeout``, or a stop);
    returns the topics still short, with what they need."""
    deadline = time.monotonic() + timeout

    def short() -> dict[str, int]:
        return {t: n for t, n in need.items() if pubs[t].get_subscription_count() < n}

    while short() and time.monotonic() < deadline and not stop.requested:
        executor.spin_once(timeout_sec=0.01)
    return short()


def publish_paced(executor, pubs: dict, messages: list, times: list[int], rate: float,
                  stop) -> bool:
    """Publish ``messages`` spaced by ``times`` [ns] at ``rate``; False when stopped."""
    if not messages:
        return True
    t0_bag, t0_wall = times[0], time.monotonic()
    for m, t_ns in zip(messages, times, strict=True):
        target = t0_wall + (t_ns - t0_bag) * 1e-9 / rate
        while (now := time.monotonic()) < target and not stop.requested:
            executor.spin_once(timeout_sec=min(target - now, 0.005))
        if stop.requested:
            return False
        pubs[m.topic].publish(m.data)
    return True


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    args = build_parser().parse_args(argv[:len(argv) - len(ros_args)])
    try:
        waits = parse_waits(args.wait_subscribers)
        contents = read_bag(args.bag, args.topics)
        times = (clock_times(contents) if args.pace == "clock"
                 else [m.log_ns for m in contents.messages])
    except (NotABagError, ValueError) as exc:
        return fail("play", str(exc))
    for line in contents.warnings:
        print(f"play: warning: {line}", file=sys.stderr, flush=True)
    unknown = sorted(set(waits) - set(contents.types))
    if unknown:
        return fail("play", f"--wait-subscribers names topics the bag does not replay: "
                            f"{', '.join(unknown)}")
    stop = init_ros(["play", *ros_args])
    node = rclpy.create_node("player")
    executor = make_executor()
    executor.add_node(node)
    code = 0
    try:
        pubs = {t: node.create_publisher(import_type(ty), t, RELIABLE_PUB)
                for t, ty in contents.types.items()}
        missing = wait_for_subscribers(executor, pubs, waits or {t: 1 for t in pubs},
                                       args.wait_timeout if waits else 2.0, stop)
        if missing and waits:
            print(f"play: error: after {args.wait_timeout:g} s still waiting for subscribers: "
                  + ", ".join(f"{t} ({pubs[t].get_subscription_count()} of {n})"
                              for t, n in missing.items()), file=sys.stderr, flush=True)
            return 1
        if missing:
            print(f"play: no subscriber yet on {', '.join(missing)}; playing anyway", flush=True)
        settle = time.monotonic() + args.delay
        while time.monotonic() < settle and not stop.requested:
            executor.spin_once(timeout_sec=0.01)
        pace = "sim time (/clock)" if args.pace == "clock" else "receive time"
        print(f"play: {len(contents.messages)} messages on {len(pubs)} topics at rate "
              f"{args.rate}, paced by {pace}", flush=True)
        if not publish_paced(executor, pubs, contents.messages, times, args.rate, stop):
            code = 130
        # Every matched reader acknowledges what it got before the publishers go away.
        flush_publishers(node, timeout=FLUSH_TIMEOUT)
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
