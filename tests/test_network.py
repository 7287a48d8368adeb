"""The robot and the base station on two hosts (network namespaces joined by one veth link):
the sim on ``robot``, both controllers and a recorder of their ``~/state`` on ``base``, with
2 % packet loss each way or a 2 s partition."""

from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest
from netns import TwoHosts

from harness import ProcessGroup, executable, write_params_file
from mm_analysis.report import read_messages
from mm_bringup import scenario

pytestmark = [pytest.mark.netns, pytest.mark.slow]

#: A networked realtime loop at 250 Hz (1 ms physics, 4 steps per period): rclpy processes on
#: two cores do not answer every period at 1 kHz even on one host (see the README).
REALTIME_250HZ = {"control_substeps": 4}

LOG_TIME = re.compile(r"^\[\w+\] \[(\d+\.\d+)\] \[sim\]: (.*)$", re.MULTILINE)


@pytest.fixture
def hosts():
    h = TwoHosts(os.getpid())
    try:
        yield h
    finally:
        h.close()


class Run:
    """Processes started inside the two hosts."""

    def __init__(self, hosts: TwoHosts, workdir: Path):
        self.hosts, self.workdir = hosts, workdir
        self.group = ProcessGroup(workdir)

    def node(self, host: str, pkg: str, exe: str, params: dict, label: str):
        pfile = write_params_file(self.workdir / f"{label}.yaml", params)
        cmd = [str(executable(pkg, exe)), "--ros-args", "--params-file", str(pfile)]
        return self.group.start_command(self.hosts.command(host, cmd), label, self.hosts.env())

    def recorder(self, host: str, bag: Path, topics: list[str]):
        cmd = [str(executable("mm_bag", "record")), "-o", str(bag), *topics]
        return self.group.start_command(self.hosts.command(host, cmd), "record",
                                        self.hosts.env())

    def stop(self) -> None:
        self.group.stop_all()


def _states(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """Stamps and errors of the OK states, one per stamp."""
    by_stamp = {}
    for _, m in read_messages(bag, [topic]).get(topic, []):
        if m.status == 0:
            by_stamp[m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec] = list(m.error)
    t = np.array(sorted(by_stamp))
    return t, np.array([by_stamp[k] for k in t])


def _loop(hosts, tmp_path, mode: str, duration: float, sim_extra: dict, pf_extra: dict,
          arm_extra: dict):
    run = Run(hosts, tmp_path)
    bag = tmp_path / "states"
    try:
        rec = run.recorder("base", bag, ["/arm_controller/state", "/platform_controller/state"])
        pf = run.node("base", "smc_platform_controller", "platform_controller",
                      scenario.platform_params(**pf_extra), "platform")
        arm = run.node("base", "smc_arm_controller", "arm_controller",
                       scenario.arm_params(**arm_extra), "arm")
        sim = run.node("robot", "mm_sim_bridge", "sim",
                       scenario.sim_params(duration, mode=mode, **sim_extra), "sim")
        assert sim.wait(240) == 0, sim.output()
    finally:
        run.stop()
    return sim, pf, arm, rec, bag


def test_lockstep_over_a_lossy_link(hosts, tmp_path):
    hosts.loss(0.02)
    sim, pf, arm, _, bag = _loop(hosts, tmp_path, "lockstep", 5.0, {}, {}, {})
    assert hosts.dropped() > 100   # the loss was real
    steps = 5000
    t_pf, _ = _states(bag, "/platform_controller/state")
    t_arm, e_arm = _states(bag, "/arm_controller/state")
    # Each controller computed on (nearly) every state the sim stepped on.
    assert len(t_pf) >= 0.95 * steps and len(t_arm) >= 0.95 * steps, (len(t_pf), len(t_arm))
    out = sim.output()
    assert "(0 lockstep timeouts" in out, out
    after = t_arm >= 4.0   # converged by then (3.5 s on one host)
    assert np.abs(e_arm[after]).max() < 1e-2, np.abs(e_arm[after]).max(axis=0)


def test_realtime_over_a_lossy_link_converges(hosts, tmp_path):
    hosts.loss(0.02)
    sim, pf, arm, _, bag = _loop(hosts, tmp_path, "realtime", 6.0, REALTIME_250HZ, {}, {})
    t_pf, e_pf = _states(bag, "/platform_controller/state")
    t_arm, e_arm = _states(bag, "/arm_controller/state")
    # Both controllers computed on most of the 1500 states (250 Hz for 6 s): 2 % are lost
    # on the link, and on a loaded machine a controller late for a 4 ms period has its state
    # replaced by the next (latest wins): 1345-1464 in ten-run loops here.
    assert min(len(t_pf), len(t_arm)) >= 0.85 * 1500, (len(t_pf), len(t_arm), sim.output())
    last = t_arm >= 5.0
    assert np.abs(e_arm[last]).max() < 2e-2, np.abs(e_arm[last]).max(axis=0)
    assert np.abs(e_pf[t_pf >= 5.5]).max() < 0.05, np.abs(e_pf[t_pf >= 5.5]).max(axis=0)
    assert "after 0 periods" in sim.output(), sim.output()   # closed from the first period


def _log_times(text: str, needle: str) -> list[float]:
    return [float(t) for t, line in LOG_TIME.findall(text) if needle in line]


def test_a_partition_brakes_within_command_timeout_and_no_old_command_comes_back(hosts,
                                                                              tmp_path):
    run = Run(hosts, tmp_path)
    bag = tmp_path / "robot_side"
    try:
        run.recorder("robot", bag, ["/cmd_vel"])
        run.node("base", "smc_platform_controller", "platform_controller",
                 scenario.platform_params(stamped=True), "platform")
        run.node("base", "smc_arm_controller", "arm_controller",
                 {"law": "ntsm"}, "arm")   # holds the arm where it is
        sim = run.node("robot", "mm_sim_bridge", "sim", scenario.sim_params(
            9.0, mode="realtime", cmd_vel_stamped=True, **REALTIME_250HZ), "sim")
        deadline = time.monotonic() + 60.0
        while "loop closed" not in sim.output():
            assert time.monotonic() < deadline and sim.alive(), sim.output()
            time.sleep(0.05)
        time.sleep(3.0)              # driving its circle
        t_down = time.time()
        hosts.link(False)
        time.sleep(2.0)
        t_up = time.time()
        hosts.link(True)
        assert sim.wait(60) == 0, sim.output()
    finally:
        run.stop()
    out = sim.output()
    timeout = 0.5
    braked = [t for t in _log_times(out, "/cmd_vel: last command") if t > t_down]
    idle = [t for t in _log_times(out, "/effort_controller/commands: last command")
            if t > t_down]
    assert braked and idle, out
    assert braked[0] - t_down <= timeout + 0.05 and idle[0] - t_down <= timeout + 0.05, (
        braked[0] - t_down, idle[0] - t_down)
    resumed = [t for t in _log_times(out, "/cmd_vel: commands resumed") if t > t_up]
    assert resumed and resumed[0] - t_up < 1.0, (resumed, t_up)
    # No burst of old commands after link-up: the sim takes its commands best effort (no
    # repair traffic), and a stamped command answering a state older than command_timeout is
    # rejected, never applied. What still arrives old is what the controllers sent during
    # the partition (their watchdog's zero commands, stamped on the states' clock when
    # sent) and what the link's queue held: a handful, against 77-79 replayed with reliable
    # readers.
    m = re.search(r"(\d+) stale commands rejected,", out)
    assert m and int(m.group(1)) <= 3, out
    # The recorder beside the sim (a reliable reader) took the commands: after link-up
    # every one applied was fresh, by the sim's own count above.
    assert read_messages(bag, ["/cmd_vel"])["/cmd_vel"]
    assert math.isfinite(t_down)


def test_a_partition_in_the_initial_turn_leaves_the_robot_level(hosts, tmp_path):
    """#28's field case, once: the paper scenario realtime at 250 Hz over the two hosts, the
    link down 2 s at 0.2 s into the motion. With the old defaults this tipped the robot over
    in 3 of 3 runs (0.20-0.22 rad at 0.55-0.65 s); with the defaults, 0 of 30 (largest tilt
    0.049 rad; `scripts/partition_runs.py` runs the whole table)."""
    from partition_runs import one_run

    tilt, _, tipped = one_run(hosts, tmp_path, at=0.2, down=2.0, before=False, duration=4.5,
                              stall=False)
    assert not tipped and tilt < 0.1, tilt
