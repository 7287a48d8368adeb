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
from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from mm_tools.cli import ArgumentParser, fail, positive_float

from mm_bag.record import DESCRIPTION_TAKEN, SUITE_TOPICS
from mm_bringup import scenario
from mm_bringup.probe import Probe
from mm_bringup.procs import NodeProcess, ProcessGroup, executable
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


#: The arm controller's log line once it has the robot's URDF from /robot_description.
URDF_TAKEN = "URDF from /robot_description"
#: The platform controller's, once its stability margins come from it.
MARGINS_TAKEN = "stability: the robot's margins from /robot_description"


def connections(pf: dict[str, Any], arm: dict[str, Any], sim: dict[str, Any]
                ) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
    """:data:`READY_SUBSCRIBERS` and :data:`WRITER_MATCHES` with the readers these
    parameters add: the arm controller's /odom (``base_motion.source`` odom, its default) and
    /cmd_vel (source cmd_vel), the platform's /joint_states (its stability limiter's arm
    pose), the recorder's ground truth beside real signals and /cmd_vel_out with the sim's
    publish_limited_velocity (and the arm's model of the drive)."""
    from mm_sim_bridge.signals import SignalConfig

    source = arm.get("base_motion.source", "odom")
    more = {"/odom": source == "odom", "/cmd_vel": source == "cmd_vel",
            "/joint_states": bool(pf.get("stability.enabled", True))}
    ready = {t: n + int(more.get(t, False)) for t, n in READY_SUBSCRIBERS.items()}
    writers = {w: {t: n + int(more.get(t, False)) for t, n in topics.items()}
               for w, topics in WRITER_MATCHES.items()}
    if sim.get("publish_limited_velocity", False):   # the recorder, and the arm's drive
        writers["sim"]["/cmd_vel_out"] = 1 + int(
            float(arm.get("base_motion.drive_acceleration", 0.0)) > 0.0)
    signals = SignalConfig.of(1.0, sim)
    for topic, shown in (("/ground_truth/odom", signals.odom_truth),
                         ("/ground_truth/joint_states", signals.joint_truth)):
        if shown:
            writers["sim"][topic] = 1
    return ready, writers


def matched_subscribers(output: str) -> dict[str, int]:
    """Each topic's latest logged count of matched subscribers in a node's output."""
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"\]: (/\S+): (\d+) subscriber\(s\)", output)}


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="demo", description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=positive_float, default=None,
                    help="sim seconds (default: 5, with --task ee 8)")
    ap.add_argument("--platform-law", choices=list(PLATFORM_LAWS), default="smc")
    ap.add_argument("--arm-law", choices=list(ARM_LAWS), default="ntsm")
    ap.add_argument("--base-motion", choices=["odom", "cmd_vel", "off"], default=None,
                    help="where the arm controller takes the base's motion from for its "
                         "coupling feed-forward (default: its own default); off: the arm on "
                         "a fixed-base model")
    ap.add_argument("--robot", choices=list(scenario.ROBOTS), default="paper",
                    help="paper: the paper's 3-DOF arm on its base; iiwa: a KUKA LBR iiwa 7 "
                         "on the same base (the arm controller's model from the URDF the sim "
                         "publishes, sinusoids for the 7 joints)")
    ap.add_argument("--task", choices=["joints", "ee"], default="joints",
                    help="joints: the arm tracks joint sinusoids; ee: its tool tracks a target "
                         "in the odom frame fixed to the base's reference path (the arm "
                         "absorbs the base's error)")
    ap.add_argument("--signals", choices=["ideal", "real"], default="ideal",
                    help="ideal: ground-truth odometry and exact joint states every period; "
                         "real: odometry from the wheels at 50 Hz, joint states at 500 Hz, "
                         "4096 encoder ticks per revolution, 2 ms command delay "
                         "(docs/signals.md)")
    ap.add_argument("--out", default="runs", help="directory for the bag, plots and logs")
    ap.add_argument("--name", type=run_name, help="run name (default: demo-<date>-<time>)")
    ap.add_argument("--live", action="store_true",
                    help="serve the run to Foxglove or Lichtblick while it lasts (ros2 run "
                         "mm_bringup live: ws://127.0.0.1:8765)")
    ap.add_argument("--startup-timeout", type=positive_float, default=60.0,
                    help="wall seconds for every process to start and see the others")
    return ap


def parse_args(argv: Sequence[str] | None):
    args = build_parser().parse_args(argv)
    if args.duration is None:
        args.duration = 8.0 if args.task == "ee" else 5.0
    return args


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


class Interrupts:
    """Ctrl-C as a flag, not an exception raised wherever the interpreter happens to be
    (inside an rclpy call that turns it into a pybind11 error, or inside the stop, which it
    would cut short with the recorder still running): the probe's spin raises
    ``KeyboardInterrupt`` at a safe point; once stopping, a second Ctrl-C is one line and
    the stop goes on, every process stopped and the bag closed."""

    def __init__(self) -> None:
        self.count = 0
        self.stopping = False
        signal.signal(signal.SIGINT, self._on_sigint)

    def _on_sigint(self, signum, frame) -> None:
        self.count += 1
        if self.stopping:
            print("\ndemo: still stopping: every process is stopped and the bag closed "
                  "first", file=sys.stderr, flush=True)

    def guard(self, spin: Callable[..., None]) -> Callable[..., None]:
        def spin_checked(*args, **kwargs) -> None:
            spin(*args, **kwargs)
            if self.count and not self.stopping:
                raise KeyboardInterrupt
        return spin_checked


class StartUpError(RuntimeError):
    """A step before the run did not complete in time (its text says which)."""


def node_params(args) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """The parameters of (platform_controller, arm_controller, sim) the arguments ask for."""
    pf_params, arm_params, sim_params = scenario.ROBOTS[args.robot]
    base = {} if args.base_motion is None else {
        "base_motion.source": args.base_motion,   # the platform's commands are stamped
        "base_motion.cmd_vel_stamped": True}
    real = getattr(args, "signals", "ideal") == "real"
    signals = scenario.REAL_SIM if real else {}
    if real:   # the arm told of the drivers, as a user would for a robot's
        base = {**scenario.real_arm_params(), **base}
    if args.task == "ee":
        return scenario.stamped(
            pf_params(args.platform_law),
            {**scenario.ee_arm_params(args.robot, args.arm_law), **base},
            scenario.ee_sim_params(args.robot, args.duration, start_paused=True, **signals))
    return scenario.stamped(pf_params(args.platform_law), {**arm_params(args.arm_law), **base},
                            sim_params(args.duration, start_paused=True, **signals))


def start_processes(group: ProcessGroup, args) -> dict[str, NodeProcess]:
    """Step 1: the recorder, both controllers and the sim (paused), as ``ros2 run`` would."""
    recorder = group.start("mm_bag", "record", ros_args=False,
                           args=["-o", str(group.workdir.parent), *SUITE_TOPICS])
    pf, arm, sim = node_params(args)
    live = {"live": group.start("mm_bringup", "live")} if args.live else {}
    return {**live, "record": recorder,
            "platform": group.start("smc_platform_controller", "platform_controller",
                                    params=pf),
            "arm": group.start("smc_arm_controller", "arm_controller",
                               params=arm),
            "sim": group.start("mm_sim_bridge", "sim", params=sim)}


def wait_until_connected(probe: Probe, procs: dict[str, NodeProcess], timeout: float,
                         urdf_needed: bool = False,
                         expected: tuple[dict[str, int], dict[str, dict[str, int]]] = (
                             READY_SUBSCRIBERS, WRITER_MATCHES)) -> None:
    """Step 2: every topic has its readers (the graph), the recorder has matched every
    publisher, and every writer has matched its readers (its own log): only then does a run
    lose none of its first messages; the recorder has the URDF too (the /tf it derives from
    every joint state needs it). ``urdf_needed``: and the arm controller has the URDF
    (its kinematics for the tool in the world). And the platform controller has its
    stability margins (before them it limits to the fallback: a run would hang on when the
    URDF came)."""
    deadline = time.monotonic() + timeout

    def wait(done: Callable[[], bool], what: Callable[[], str]) -> None:
        try:
            probe.wait_until(lambda: done() or any(not p.alive() for p in procs.values()),
                             max(0.0, deadline - time.monotonic()), "start-up")
        except TimeoutError:
            raise StartUpError(what()) from None
        dead = [name for name, p in procs.items() if not p.alive()]
        if dead:
            raise StartUpError(f"start-up failed (exited: {dead})")

    node = probe.node
    ready, writers = expected
    wait(lambda: all(node.count_subscribers(t) >= n for t, n in ready.items()),
         lambda: "start-up failed (subscribers: "
                 f"{ {t: node.count_subscribers(t) for t in ready} })")
    recorder = procs["record"]
    wait(lambda: all(f"record: matched {t} " in recorder.output() for t in ready),
         lambda: "the recorder never matched every publisher")
    # (matched is not received: /robot_description's one message can come after the match,
    # and a joint state before it would get no /tf in the bag)
    wait(lambda: DESCRIPTION_TAKEN in recorder.output(),
         lambda: "the recorder never got the URDF on /robot_description")
    wait(lambda: all(matched_subscribers(procs[w].output()).get(t, 0) >= n
                     for w, topics in writers.items() for t, n in topics.items()),
         lambda: "not every writer matched its readers: "
                 + str({w: matched_subscribers(procs[w].output()) for w in writers}))
    if urdf_needed:
        wait(lambda: URDF_TAKEN in procs["arm"].output(),
             lambda: "the arm controller never got the URDF on /robot_description")
    wait(lambda: MARGINS_TAKEN in procs["platform"].output(),
         lambda: "the platform controller never got its margins from /robot_description")


def resume_sim(probe: Probe, sim: NodeProcess, sim_t: list[float], timeout: float) -> None:
    """Step 3: ``~/pause false``, asked again when the reply is lost (rmw drops a reply sent
    before the server matched this client's reader); the sim stepping (``/clock`` moving)
    is an answer too."""
    from std_srvs.srv import SetBool

    try:
        client = probe.wait_for_service(SetBool, "/sim/pause", timeout)
    except TimeoutError:
        raise StartUpError("the sim's ~/pause service never appeared") from None
    deadline = time.monotonic() + timeout
    while sim_t[0] <= 0.0:
        future = client.call_async(SetBool.Request(data=False))
        again = min(time.monotonic() + 2.0, deadline)
        while not future.done() and sim_t[0] <= 0.0 and time.monotonic() < again:
            probe.spin(0.05)
        if future.done():
            return
        if time.monotonic() >= deadline or not sim.alive():
            raise StartUpError("the sim did not resume (~/pause false unanswered)")


#: The progress line's period [s]: on a terminal, rewritten in place; otherwise (a log file, a
#: pipe) a line of its own this often, so that no line grows thousands of characters long.
PROGRESS_PERIOD = {True: 0.5, False: 5.0}


def follow(probe: Probe, sim: NodeProcess, sim_t: list[float], duration: float) -> None:
    """Step 4: a progress line until the sim ends its run."""
    t_start, last_print = time.monotonic(), 0.0
    tty = sys.stdout.isatty()
    start, end = ("\r", "") if tty else ("", "\n")
    while sim.alive():
        probe.spin(0.05)
        now = time.monotonic()
        if now - last_print > PROGRESS_PERIOD[tty]:
            wall = now - t_start
            rtf = sim_t[0] / wall if wall > 0 else 0.0
            print(f"{start}  sim t = {sim_t[0]:6.2f} s / {duration:.2f} s   "
                  f"(real-time factor {rtf:.2f})", end=end, flush=True)
            last_print = now
    print(f"{start}  sim t = {duration:6.2f} s / {duration:.2f} s   done in "
          f"{time.monotonic() - t_start:.1f} s wall", flush=True)


def stuck_teardown(output: str) -> bool:
    """A node that published and flushed everything (its exit line, ``NAME: published
    {...}``), then had its middleware teardown outlive ``smc_ros.run.TEARDOWN_LIMIT``
    (faulthandler's ``Timeout (`` and the stacks after that line; exit 1). Seen about once
    in 40 demo runs: an arm controller's node destruction spinning in Fast DDS after the sim
    had exited. Its messages are all delivered (the bag is checked against its counts), so
    the run stands, with a warning."""
    i = output.rfind(": published {")
    return i >= 0 and "Timeout (" in output[i:]


def stop_all(group: ProcessGroup) -> list[str]:
    """Step 5: publishers first, all at once (a controller stopped after the other would send
    watchdog commands meanwhile), the recorder last: it drains, then finishes the file.
    Returns what failed (the sim's own exit code is judged by :func:`main`)."""
    failed = []
    for p in group.processes[1:]:
        if p.alive():
            p.signal(signal.SIGINT)
    for p in group.processes[1:][::-1]:
        rc = p.stop() if p.alive() else p.popen.wait(5.0)
        if rc == 1 and stuck_teardown(p.output()):
            print(f"demo: warning: {p.log_path.stem}: its middleware teardown hung after it "
                  "had published and flushed everything; it ended itself (exit 1, the stacks "
                  f"in {p.log_path})", flush=True)
        elif rc != 0 and p.log_path.stem.split("_")[0] != "sim":
            failed.append(f"{p.log_path.stem} (exit {rc})")
    rc = group.processes[0].stop() if group.processes else 0
    if rc != 0:
        failed.append(f"record (exit {rc})")
    return failed


def report(group: ProcessGroup, bag: Path) -> list[str]:
    """Step 6: what each node published and the recorder wrote, the bag checked against
    it, and the report with its plots. Returns what failed (a recording that lost data)."""
    from mm_analysis.report import VIEW_TOPICS, analyse, format_tables, write_plots
    from mm_analysis.view import write_view

    for p in group.processes:
        for line in p.output().splitlines():
            if (("published" in line and ":" in line) or line.startswith("record: wrote")
                    or line.startswith("sim: maximum tilt")):
                print(f"  {line.strip()}")
    lost = (missing_from_bag(group.processes[0].output(),
                             [p.output() for p in group.processes[1:]])
            if group.processes else {})
    failed = ["recording incomplete: " + ", ".join(
        f"{t} {got} of {sent}" for t, (got, sent) in lost.items())] if lost else []
    if (bag / f"{bag.name}_0.mcap").exists():
        msgs: dict = {}
        result, arrays = analyse(bag, msgs, VIEW_TOPICS)
        plots = write_plots(arrays, bag)
        try:
            view = f"view:  {write_view(msgs, bag, bag.name)} (the run in 3D: open it in a browser)"
        except ValueError as exc:
            view = f"view:  none ({exc})"
        print()
        print(format_tables(result))
        print(f"\nbag:   {bag}")
        for p in plots:
            print(f"plot:  {p}")
        print(f"logs:  {group.workdir}")
        print(view)
        print(f"look:  open {bag} in Foxglove or Lichtblick with the layout "
              "share/mm_bringup/layouts/mm_smc.json: the robot in 3D beside its references "
              "(the bag has /tf, /robot_description, ~/markers); live beside a run: ros2 run "
              "mm_bringup live (or demo --live), then a Foxglove WebSocket connection to "
              "ws://127.0.0.1:8765")
    return failed


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    _isolate_dds()
    from rclpy.executors import ExternalShutdownException
    from rosgraph_msgs.msg import Clock

    from smc_ros.topics import stamp_seconds

    name = args.name or datetime.now().strftime("demo-%Y%m%d-%H%M%S")
    bag = Path(args.out) / name   # a rosbag2 bag directory; plots and logs go in beside it
    try:
        group = ProcessGroup(bag / "logs")
    except OSError as exc:
        return fail("demo", f"cannot write the run to {bag}: {exc.strerror or exc}")
    print(f"demo: {name}: robot {args.robot}, task {args.task}, platform law "
          f"'{args.platform_law}', arm law '{args.arm_law}', {args.duration} s of sim time "
          "(ROS_DOMAIN_ID "
          f"{os.environ['ROS_DOMAIN_ID']})", flush=True)
    executable("mm_sim_bridge", "sim")   # fail early if the workspace is not built
    probe = Probe("demo")
    interrupts = Interrupts()
    probe.spin = interrupts.guard(probe.spin)
    sim_t = [0.0]
    probe.node.create_subscription(Clock, "/clock", lambda m: sim_t.__setitem__(
        0, stamp_seconds(m.clock)), 10)
    failed: list[str] = []
    interrupted = False
    wall0 = time.monotonic()
    try:
        procs = start_processes(group, args)
        wait_until_connected(probe, procs, args.startup_timeout,
                             args.task == "ee" or args.robot != "paper",
                             connections(*node_params(args)))
        resume_sim(probe, procs["sim"], sim_t, args.startup_timeout)
        follow(probe, procs["sim"], sim_t, args.duration)
        if procs["sim"].wait(5.0) != 0:
            failed.append(f"sim (exit {procs['sim'].popen.returncode})")
    except StartUpError as exc:
        print(f"\ndemo: {exc}", file=sys.stderr)
        failed.append("start-up")
    except (KeyboardInterrupt, ExternalShutdownException):
        # The processes run in sessions of their own (a terminal's Ctrl-C reaches only this
        # one): they are stopped below as on a normal end; the report covers what was
        # recorded.
        print(f"\ndemo: interrupted at sim t = {sim_t[0]:.2f} s: stopping", flush=True)
        interrupted = True
    finally:
        interrupts.stopping = True
        failed += stop_all(group)
        probe.close()
    interrupted = interrupted or interrupts.count > 0
    failed += report(group, bag)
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
