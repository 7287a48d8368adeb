"""Network partitions and stalls during the paper scenario, as #28's field report measured
them: the sim on one host, both controllers on the other (two network namespaces, one veth,
default Fast DDS over UDP), realtime at 250 Hz, the link down for ``--down`` seconds at
``--at`` seconds into the motion, or (``--stall``) the sim stopped (SIGSTOP) for that long;
prints each run's largest tilt of the base and whether it tipped over, with the defaults or
(``--defaults before``) with those before #28 (efforts held 0.5 s, no stability limits, no
blend back to the arm's reference).

    sudo .venv/bin/python scripts/partition_runs.py --at 0.2 0.4 0.6 3.0 --runs 10
    sudo .venv/bin/python scripts/partition_runs.py --stall --down 0.4 --at 0.2 3.0

Needs root (network namespaces) and iproute2/iptables, as the two-host tests do.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from netns import TwoHosts, available

from mm_bringup import scenario
from mm_bringup.procs import ProcessGroup, executable, write_params_file

TILT = re.compile(r"maximum tilt of the base ([0-9.]+) rad at t = ([0-9.]+) s")


#: The parameters before #28 (``--defaults before``), per node.
BEFORE = {"platform": {"stability.enabled": False}, "arm": {"rejoin.gap": 0.0},
          "sim": {"effort_timeout": 0.5}}


#: ``--record``: what the robot's host receives and sends.
RECORDED = ["/odom", "/joint_states", "/cmd_vel", "/effort_controller/commands",
            "/arm_controller/state", "/platform_controller/state"]


def one_run(hosts: TwoHosts, workdir: Path, at: float, down: float, before: bool,
            duration: float, stall: bool, record: bool = False) -> tuple[float, float, bool]:
    group = ProcessGroup(workdir)
    if record:
        group.start_command(hosts.command("robot", [
            str(executable("mm_bag", "record")), "-o", str(workdir / "bag"), *RECORDED]),
            "record", hosts.env())

    def node(host: str, pkg: str, exe: str, params: dict, label: str):
        pfile = write_params_file(workdir / f"{label}.yaml", params)
        cmd = [str(executable(pkg, exe)), "--ros-args", "--params-file", str(pfile)]
        return group.start_command(hosts.command(host, cmd), label, hosts.env())

    extra = BEFORE if before else {"platform": {}, "arm": {}, "sim": {}}
    try:
        node("base", "smc_platform_controller", "platform_controller",
             scenario.platform_params(**extra["platform"]), "platform")
        node("base", "smc_arm_controller", "arm_controller",
             scenario.arm_params(**extra["arm"]), "arm")
        sim = node("robot", "mm_sim_bridge", "sim", scenario.sim_params(
            duration, mode="realtime", control_substeps=4, **extra["sim"]), "sim")
        deadline = time.monotonic() + 60.0
        while "loop closed" not in sim.output():
            if time.monotonic() > deadline or not sim.alive():
                raise RuntimeError(sim.output()[-2000:])
            time.sleep(0.01)
        time.sleep(at)
        if stall:
            sim.signal(signal.SIGSTOP)
            time.sleep(down)
            sim.signal(signal.SIGCONT)
        else:
            hosts.link(False)
            time.sleep(down)
            hosts.link(True)
        sim.wait(120)
    finally:
        group.stop_all()
    out = sim.output()
    m = TILT.search(out)
    return (float(m.group(1)) if m else float("nan"), float(m.group(2)) if m else float("nan"),
            "tip-over" in out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--at", type=float, nargs="+", default=[0.2, 0.4, 0.6, 3.0])
    ap.add_argument("--down", type=float, default=2.0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--duration", type=float, default=7.0)
    ap.add_argument("--defaults", choices=["now", "before", "both"], default="now")
    ap.add_argument("--stall", action="store_true", help="stop the sim instead of the link")
    ap.add_argument("--keep", type=Path, help="keep each run's parameters and logs here")
    ap.add_argument("--record", action="store_true", help="record a bag of each run on the "
                    "robot's host (into --keep)")
    args = ap.parse_args()
    why = available()
    if why:
        print(f"partition_runs: {why}", file=sys.stderr)
        return 2
    modes = {"now": [False], "before": [True], "both": [True, False]}[args.defaults]
    what = "sim stopped" if args.stall else "link down"
    hosts = TwoHosts(os.getpid())
    try:
        with TemporaryDirectory() as scratch:
            tmp = args.keep or scratch
            for at in args.at:
                for before in modes:
                    rows = [one_run(hosts, Path(tmp) / f"{at}-{before}-{k}", at, args.down,
                                    before, max(args.duration, at + args.down + 4.0),
                                    args.stall, args.record) for k in range(args.runs)]
                    tips = sum(r[2] for r in rows)
                    tilts = " ".join(f"{r[0]:.3f}@{r[1]:.2f}" for r in rows)
                    print(f"{what} {args.down} s at {at} s, defaults "
                          f"{'before' if before else 'now'}: tipped {tips}/{len(rows)}, "
                          f"largest tilt [rad@s] {tilts} (max {max(r[0] for r in rows):.3f})",
                          flush=True)
    finally:
        hosts.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
