"""``ros2 run mm_sim_bridge play runs/NAME.mcap [--rate R] [--topics ...]``: replay a bag.

Republishes the recorded serialized messages (no re-encoding) with their original spacing
(log time, scaled by ``--rate``), ``/clock`` included, so controllers can run against recorded
data (start them with ``use_sim_time:=true``). Before starting it waits up to
``--wait-subscribers`` seconds for a subscriber on every replayed topic, then ``--delay``
seconds more (as ``ros2 bag play --delay``) so that the subscribers' side of the discovery
completes too: without it the first messages can arrive late, in a burst.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from mm_sim_bridge.record import import_type
from smc_core.node_runtime import RELIABLE_PUB


def read_raw(path: str, topics: Sequence[str] | None):
    """``(channels {topic: schema name}, [(log_ns, topic, bytes)])`` in log-time order."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        schemas = summary.schemas if summary else {}
        channels = {c.topic: schemas[c.schema_id].name
                    for c in (summary.channels.values() if summary else [])
                    if topics is None or c.topic in topics}
        msgs = [(m.log_time, ch.topic, m.data)
                for _s, ch, m in reader.iter_messages(topics=list(channels), log_time_order=True)]
    return channels, msgs


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    ap = argparse.ArgumentParser(prog="play", description=__doc__.split("\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    ap.add_argument("--topics", nargs="+", help="replay only these topics")
    ap.add_argument("--wait-subscribers", type=float, default=2.0,
                    help="seconds to wait for subscribers before starting")
    ap.add_argument("--delay", type=float, default=0.0,
                    help="seconds to sleep (spinning) after the subscribers matched")
    args = ap.parse_args(argv[:len(argv) - len(ros_args)])
    if args.rate <= 0 or args.delay < 0 or args.wait_subscribers < 0:
        print("play: --rate must be positive, --delay and --wait-subscribers not negative",
              file=sys.stderr)
        return 2
    try:
        channels, msgs = read_raw(args.bag, args.topics)
    except (OSError, ValueError) as exc:
        print(f"play: cannot read {args.bag}: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=["play", *ros_args])
    node = rclpy.create_node("player")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        pubs = {t: node.create_publisher(import_type(ty), t, RELIABLE_PUB)
                for t, ty in channels.items()}
        deadline = time.monotonic() + args.wait_subscribers
        while time.monotonic() < deadline and not all(p.get_subscription_count() > 0
                                                      for p in pubs.values()):
            executor.spin_once(timeout_sec=0.01)
        missing = [t for t, p in pubs.items() if p.get_subscription_count() == 0]
        if missing:
            print(f"play: no subscriber yet on {', '.join(missing)}; playing anyway", flush=True)
        settle = time.monotonic() + args.delay
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.01)
        print(f"play: {len(msgs)} messages on {len(pubs)} topics at rate {args.rate}",
              flush=True)
        if msgs:
            t0_bag, t0_wall = msgs[0][0], time.monotonic()
            for log_ns, topic, data in msgs:
                target = t0_wall + (log_ns - t0_bag) * 1e-9 / args.rate
                while (now := time.monotonic()) < target:
                    executor.spin_once(timeout_sec=min(target - now, 0.005))
                pubs[topic].publish(data)
        # Let reliable deliveries complete before the publishers go away.
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
