"""``ros2 run mm_bringup demo``: the paper's scenario, closed over DDS, recorded and reported.

Starts the recorder, ``platform_controller``, ``arm_controller`` and ``sim`` (lockstep) as
separate processes, waits until every process sees the others, runs ``--duration`` seconds
of sim time showing progress, stops everything cleanly, then prints the report and the paths
of the bag and the plots. Exit code 1 if any process failed or the bag does not hold every
message the nodes say they published (per topic, both counts printed); 130 on Ctrl-C.
"""

from __future__ import annotations

import ast
import os
import random
import re
import signal
import sys
import time
from argparse import ArgumentTypeError
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

from mm_tools.cli import ArgumentParser, positive_float

from mm_bag.record import SUITE_TOPICS
from mm_bringup import scenario
from mm_bringup.procs import ProcessGroup, executable
from smc_arm_controller.laws import LAWS as ARM_LAWS
from smc_platform_controller.laws import LAWS as PLATFORM_LAWS

#: (topic, subscribers needed) before the sim may start: controllers and recorder matched.
READY_SUBSCRIBERS = {"/joint_states": 2, "/odom": 2, "/clock": 1, "/cmd_vel": 2,
                     "/effort_controller/commands": 2, "/arm_controller/state": 1,
                     "/platform_controller/state": 1}
#: The same seen from each writer (its logged match count), by publishing process: a reader
#: can match a writer before the writer has matched it, and the writer's first messages are
#: then lost to it. /clock also reaches this supervisor's own subscription.
WRITER_MATCHES = {"sim": {"/clock": 2, "/joint_states": 2, "/odom": 2},
                  "platform": {"/cmd_vel": 2, "/platform_controller/state": 1},
                  "arm": {"/effort_controller/commands": 2, "/arm_controller/state": 1}}


def matched_subscribers(output: str) -> dict[str, int]:
    """Each topic's latest logged count of matched subscribers in a node's output."""
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"\]: (/\S+): (\d+) subscriber\(s\)", output)}


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="demo", description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=positive_float, default=5.0, help="sim seconds")
    ap.add_argument("--platform-law", choices=list(PLATFORM_LAWS), default="smc")
    ap.add_argument("--arm-law", choices=list(ARM_LAWS), default="ntsm")
    ap.add_argument("--robot", choices=list(scenario.ROBOTS), default="paper",
                    help="paper: the paper's 3-DOF arm on its base; iiwa: a KUKA LBR iiwa 7 "
                         "on the same base (the arm controller's model from the URDF the sim "
                         "publishes, sinusoids for the 7 joints)")
    ap.add_argument("--out", default="runs", help="directory for the bag, plots and logs")
    ap.add_argument("--name", type=run_name, help="run name (default: demo-<date>-<time>)")
    ap.add_argument("--startup-timeout", type=positive_float, default=60.0,
                    help="wall seconds for every process to start and see the others")
    return ap


def published_counts(outputs: Sequence[str]) -> dict[str, int]:
    """Per topic, what the nodes say they published (their ``NAME: published {...}`` lines
    at exit), summed over the nodes."""
    total: dict[str, int] = {}
    for text in outputs:
        for m in re.finditer(r"^\w+: published (\{.*\})$", text, re.MULTILINE):
            for topic, n in ast.literal_eval(m.group(1)).items():
                total[topic] = total.get(topic, 0) + int(n)
    return total


def missing_from_bag(recorder_output: str, node_outputs: Sequence[str]
                     ) -> dict[str, tuple[int, int]]:
    """``{topic: (recorded, published)}`` for every recorded topic whose count in the bag
    differs from what the nodes published (a recorder that never wrote its summary line
    counts as having recorded nothing)."""
    m = re.search(r"^record: wrote \d+ messages to .*?: (\{.*\})$", recorder_output,
                  re.MULTILINE)
    recorded = ast.literal_eval(m.group(1)) if m else {}
    published = published_counts(node_outputs)
    return {t: (recorded.get(t, 0), n) for t, n in sorted(published.items())
            if t in SUITE_TOPICS and recorded.get(t, 0) != n}


def run_name(text: str) -> str:
    if not text or "/" in text or text in (".", ".."):
        raise ArgumentTypeError(f"{text!r} is no file name (no '/')")
    return text


def _isolate_dds() -> None:
    """Keep the demo's traffic on this host and off the default domain unless told."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(101, 199))


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    _isolate_dds()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import SetBool

    from mm_analysis.report import analyse, format_tables, write_plots
    from smc_ros.topics import stamp_seconds

    name = args.name or datetime.now().strftime("demo-%Y%m%d-%H%M%S")
    out = Path(args.out)
    run_dir = out / name
    bag = run_dir   # a rosbag2 bag directory; the plots and logs go in beside the bag files
    group = ProcessGroup(run_dir / "logs")
    print(f"demo: {name}: robot {args.robot}, platform law '{args.platform_law}', arm law "
          f"'{args.arm_law}', "
          f"{args.duration} s of sim time (ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']})",
          flush=True)
    executable("mm_sim_bridge", "sim")   # fail early if the workspace is not built
    rclpy.init(args=["demo"])
    node = rclpy.create_node("demo")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    sim_t = [0.0]
    node.create_subscription(Clock, "/clock", lambda m: sim_t.__setitem__(
        0, stamp_seconds(m.clock)), 10)
    failed: list[str] = []
    interrupted = False
    wall0 = time.monotonic()
    try:
        recorder = group.start("mm_bag", "record", ros_args=False,
                               args=["-o", str(bag), *SUITE_TOPICS])
        pf_params, arm_params, sim_params = scenario.ROBOTS[args.robot]
        platform = group.start("smc_platform_controller", "platform_controller",
                               params=pf_params(args.platform_law))
        arm = group.start("smc_arm_controller", "arm_controller",
                          params=arm_params(args.arm_law))
        sim = group.start("mm_sim_bridge", "sim",
                          params=sim_params(args.duration, start_paused=True))
        deadline = time.monotonic() + args.startup_timeout
        while any(node.count_subscribers(t) < n for t, n in READY_SUBSCRIBERS.items()):
            executor.spin_once(timeout_sec=0.05)
            dead = [p.log_path.stem for p in (recorder, platform, arm, sim) if not p.alive()]
            if dead or time.monotonic() > deadline:
                missing = {t: node.count_subscribers(t) for t in READY_SUBSCRIBERS}
                raise RuntimeError(f"start-up failed (exited: {dead}; subscribers: {missing})")
        # The recorder's own view: every recorded topic matched to its publisher(s).
        while not all(f"record: matched {t} " in recorder.output() for t in READY_SUBSCRIBERS):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline or not recorder.alive():
                raise RuntimeError("the recorder never matched every publisher")
        writers = {"sim": sim, "platform": platform, "arm": arm}
        while not all(matched_subscribers(writers[w].output()).get(t, 0) >= n
                      for w, topics in WRITER_MATCHES.items() for t, n in topics.items()):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("not every writer matched its readers: " + str(
                    {w: matched_subscribers(writers[w].output()) for w in writers}))
        client = node.create_client(SetBool, "/sim/pause")
        while not client.service_is_ready():
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("the sim's ~/pause service never appeared")
        # The response can be lost (rmw drops it when the server has not yet matched this
        # client's reader): the sim stepping (its /clock moving) is the answer too, and
        # without either the request is sent again.
        while not sim_t[0] > 0.0:
            future = client.call_async(SetBool.Request(data=False))
            again = time.monotonic() + 2.0
            while not future.done() and not sim_t[0] > 0.0 and time.monotonic() < again:
                executor.spin_once(timeout_sec=0.05)
            if future.done() or sim_t[0] > 0.0:
                break
            if time.monotonic() > deadline or not sim.alive():
                raise RuntimeError("the sim did not resume (~/pause false unanswered)")
        t_start, last_print = time.monotonic(), 0.0
        while sim.alive():
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now - last_print > 0.5:
                wall = now - t_start
                rtf = sim_t[0] / wall if wall > 0 else 0.0
                print(f"\r  sim t = {sim_t[0]:6.2f} s / {args.duration:.2f} s   "
                      f"(real-time factor {rtf:.2f})", end="", flush=True)
                last_print = now
        print(f"\r  sim t = {args.duration:6.2f} s / {args.duration:.2f} s   done in "
              f"{time.monotonic() - t_start:.1f} s wall", flush=True)
        if sim.wait(5.0) != 0:
            failed.append(f"sim (exit {sim.popen.returncode})")
    except RuntimeError as exc:
        print(f"\ndemo: {exc}", file=sys.stderr)
        failed.append("start-up")
    except (KeyboardInterrupt, ExternalShutdownException):
        # Ctrl-C reaches every process of the terminal's group: they stop by themselves and
        # are stopped below as on a normal end; the report covers what was recorded.
        print(f"\ndemo: interrupted at sim t = {sim_t[0]:.2f} s: stopping", flush=True)
        interrupted = True
    finally:
        # Publishers first, all at once (a controller stopped after the other would send
        # watchdog commands meanwhile), the recorder last: it drains, then finishes the file.
        for p in group.processes[1:]:
            if p.alive():
                p.signal(signal.SIGINT)
        for p in group.processes[1:][::-1]:
            rc = p.stop() if p.alive() else p.popen.wait(5.0)
            if rc != 0 and p.log_path.stem.split("_")[0] != "sim":
                failed.append(f"{p.log_path.stem} (exit {rc})")
        rc = group.processes[0].stop() if group.processes else 0
        if rc != 0:
            failed.append(f"record (exit {rc})")
        node.destroy_node()
        rclpy.try_shutdown()
    for p in group.processes:
        for line in p.output().splitlines():
            if ("published" in line and ":" in line) or line.startswith("record: wrote"):
                print(f"  {line.strip()}")
    lost = (missing_from_bag(group.processes[0].output(),
                             [p.output() for p in group.processes[1:]])
            if group.processes else {})
    if lost:
        failed.append("recording incomplete: " + ", ".join(
            f"{t} {got} of {sent}" for t, (got, sent) in lost.items()))
    if (bag / f"{bag.name}_0.mcap").exists():
        result, arrays = analyse(bag)
        plots = write_plots(arrays, run_dir)
        print()
        print(format_tables(result))
        print(f"\nbag:   {bag}")
        for p in plots:
            print(f"plot:  {p}")
        print(f"logs:  {group.workdir}")
    print(f"demo: total {time.monotonic() - wall0:.1f} s wall")
    if interrupted:
        print("demo: interrupted (exit 130)", file=sys.stderr)
        return 130
    if failed:
        print(f"demo: FAILED: {', '.join(failed)} (see {group.workdir})", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
