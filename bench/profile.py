"""``make profile``: where the lockstep loop's time goes, per process and per part of a step.

Runs the paper scenario in lockstep (sim, platform_controller, arm_controller as processes
over DDS, 1 kHz) twice under py-spy (sampling, attached to the running processes): once
writing a flame graph of each process (``<out>/<process>.svg``), once its collapsed stacks
(``<out>/<process>.txt``), from which it prints each process's CPU per control step split into
the parts of a step: the executor (waiting, taking, dispatching), the wire codec (decode,
encode), the law (and the models it calls), ``~/state`` (the diagnostics message),
publishing, the physics (PyBullet), and the rest. ``--echo`` profiles the loop against the
do-nothing controllers of ``echo_controllers.py`` instead (the floor's own costs).

    make profile                      # or: python bench/profile.py --out build/profile
"""

from __future__ import annotations

import argparse
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from run_all import _cpu_seconds, start_controllers

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(120, 200)))

#: The parts of a step, each recognised by the innermost frame of a sample that matches one
#: of its patterns (``function (file)`` as py-spy names frames).
PARTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("physics", (r"pybullet", r"\(mm_sim_bridge/(world|body|wheels|state)\.py")),
    ("~/state", (r"publish_state \(smc_ros/outputs", r"(?<![A-Za-z])_state \(smc_arm_controller",
                 r"SlidingModeState", r"_safe_state", r"^floats ", r"^bools ")),
    ("publish", (r"publish \(rclpy/publisher",)),
    ("encode", (r"encode_\w+ \(smc_ros/wire", r"_Writer")),
    ("decode", (r"decode_\w+ \(smc_ros/wire", r"\(smc_ros/wire")),
    ("executor", (r"spin_until_stopped", r"wait_for_answers \(mm_sim_bridge/pacing",
                  r"\(rclpy/")),
    ("law", (r"\(smc_arm_controller/(laws|dynamics|model|coupling|base_input|reference|"
             r"rejoin|task|diff_ik|kinematics|task_reference)\.py",
             r"\(smc_platform_controller/(laws|motion_limits|stability|reference|"
             r"kinematics)\.py", r"\(smc_core/", r"pinocchio")),
    ("node", (r"\((smc_arm_controller|smc_platform_controller|smc_ros|mm_sim_bridge)/",)),
)

#: The order the parts are printed in.
ORDER = ("executor", "decode", "law", "node", "encode", "publish", "~/state", "physics",
         "other")


#: Frames whose whole subtree is one part (the wire helpers they call are theirs, not the
#: per-step codec's): ``~/state`` is written straight to the wire.
WHOLE: tuple[tuple[str, str], ...] = (("~/state", r"encode_sliding_mode_state \(smc_ros/wire"),)


def part_of(stack: list[str]) -> str:
    for name, pattern in WHOLE:
        if any(re.search(pattern, frame) for frame in stack):
            return name
    for frame in reversed(stack):
        for name, patterns in PARTS:
            if any(re.search(p, frame) for p in patterns):
                return name
    return "other"


def breakdown(collapsed: Path) -> Counter:
    """Samples per part of a step from py-spy's raw (collapsed) output."""
    counts: Counter = Counter()
    for line in collapsed.read_text().splitlines():
        stack, _, n = line.rpartition(" ")
        if stack and n.isdigit():
            counts[part_of(stack.split(";"))] += int(n)
    return counts


def spy(pid: int, out: Path, fmt: str) -> subprocess.Popen:
    """py-spy sampling ``pid`` until it is stopped with SIGINT (then it writes ``out``)."""
    return subprocess.Popen(
        ["py-spy", "record", "--pid", str(pid), "--rate", "500", "--nonblocking",
         "--format", fmt, "--output", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


#: The sim's start-up line, printed once its world is built, just before its first step.
SIM_READY = re.compile(r"sim: lockstep, dt ")


def profiled_run(out: Path, fmt: str, duration: float, echo: bool, warmup: float = 3.0
                 ) -> tuple[dict, str]:
    """One lockstep run with every process sampled from the sim's start-up line to its end
    (not for a fixed wall time: on a loaded machine the start-up alone can take seconds);
    CPU seconds per process during it."""
    from mm_bringup import scenario
    from mm_bringup.probe import wait_until
    from mm_bringup.procs import ProcessGroup

    ext = "svg" if fmt == "flamegraph" else "txt"
    with tempfile.TemporaryDirectory() as tmp:
        g = ProcessGroup(Path(tmp))
        procs = start_controllers(g, echo)
        time.sleep(warmup)   # discovery before the run (a benchmark's warm-up)
        procs["sim"] = g.start("mm_sim_bridge", "sim",
                               params={**scenario.sim_params(duration),
                                                **scenario.STAMPED[2]})
        wait_until(lambda: bool(SIM_READY.search(procs["sim"].output()))
                   or not procs["sim"].alive(), 120.0, time.sleep, "the sim's start-up line")
        cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
        spies = [spy(p.pid, out / f"{n}.{ext}", fmt) for n, p in procs.items()]
        procs["sim"].wait(600)
        cpu = {n: _cpu_seconds(p.pid) - cpu0[n] for n, p in procs.items() if p.alive()}
        sim_out = procs["sim"].output()
        for s in spies:
            s.send_signal(signal.SIGINT)
        for s in spies:
            if s.wait(60) != 0:
                raise RuntimeError(f"py-spy: exit {s.returncode}: {s.stderr.read()[-500:]}")
        g.stop_all()
    return cpu, sim_out


def per_step(out: Path, cpu: dict, sim_out: str, duration: float
             ) -> tuple[int, str, dict[str, tuple[float, dict[str, float], int]]]:
    """Steps, real-time factor and, per process, its CPU per step [us] with that split into
    the parts of a step [us] and the samples behind it, from a ``raw`` run in ``out``."""
    steps = re.search(r"after (\d+) steps", sim_out)
    n = int(steps.group(1)) if steps else round(duration * 1e3)
    m = re.search(r"CPU (\d+) us per step", sim_out)
    rtf = re.search(r"real-time factor ([0-9.]+)", sim_out)
    result = {}
    for name in sorted(p.stem for p in out.glob("*.txt")):
        counts = breakdown(out / f"{name}.txt")
        total = sum(counts.values()) or 1
        us = int(m.group(1)) if name == "sim" and m else cpu.get(name, 0.0) / n * 1e6
        result[name] = (us, {k: us * counts[k] / total for k in ORDER if counts[k]}, total)
    return n, rtf.group(1) if rtf else "?", result


def format_parts(us: float, parts: dict[str, float]) -> str:
    return f"{us:.0f} us CPU per step = " + ", ".join(f"{k} {v:.0f}" for k, v in parts.items())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("build/profile"))
    ap.add_argument("--duration", type=float, default=8.0, help="sim seconds per run")
    ap.add_argument("--echo", action="store_true", help="against do-nothing controllers")
    ap.add_argument("--warmup", type=float, default=3.0, help="wall seconds of discovery "
                    "before each run")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    profiled_run(args.out, "flamegraph", args.duration, args.echo, args.warmup)
    cpu, sim_out = profiled_run(args.out, "raw", args.duration, args.echo, args.warmup)
    n, rtf, procs = per_step(args.out, cpu, sim_out, args.duration)
    print(f"profile: lockstep, {n} steps, real-time factor {rtf}; "
          f"flame graphs and collapsed stacks in {args.out}/")
    for name, (us, parts, total) in procs.items():
        print(f"  {name}: {format_parts(us, parts)} (us; {total} samples)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
