"""Lockstep determinism under stress: runs of the paper scenario, each with random stalls
(SIGSTOP of the sim or a controller, for up to 0.4 s: longer than the controllers'
state_timeout, so their watchdogs send safe outputs), states sent again every 1-3 ms while an
answer is late, two busy loops beside them, are the plain run bit for bit (the in-process
loop's, which a plain DDS run is: tests/test_closed_loop.py)."""

from __future__ import annotations

import random
import re
import signal
import subprocess
import time
from collections.abc import Callable

import pytest
from loop import KeptLoop, by_stamp, in_process
from sim_helpers import t_of

#: Stressed runs compared with the plain one.
RUNS = 20
#: Each run's simulated time [s]: every stall holds the lockstep up, and the last begins
#: within WITHIN of running time, so all fall inside a run this long (at any speed up to
#: real time). The processes are kept from run to run, so a run's wall time is its steps and
#: its stalls: 0.5 s instead of 1 s took the test from 56 to 45 s here.
DURATION = 0.5
#: Stalls per run, each of one process, starting within this many seconds of wall time after
#: the run starts, lasting up to MAX_STALL.
STALLS, WITHIN, MAX_STALL = 3, 0.4, 0.4


def stall_plan(seed: int) -> tuple[float, list[tuple[str, float, float]]]:
    """The retry period and the stalls ``(process, start, length)`` of run ``seed``."""
    rng = random.Random(seed)
    retry = rng.choice((0.001, 0.002, 0.003))
    stalls = sorted(((rng.choice(("sim", "arm", "platform")), rng.uniform(0.0, WITHIN),
                      rng.uniform(0.01, MAX_STALL)) for _ in range(STALLS)),
                    key=lambda s: s[1])
    return retry, stalls


def stalled(probe, plan: list[tuple[str, float, float]], landed: list[bool],
            ended: Callable[[], bool]):
    """The stalls of ``plan`` while the run goes on; ``landed`` gets, per stall, whether the
    run was still going when it ended (``not ended()``: a stall after the run's end would
    test nothing)."""
    def during(sim, arm, joints, pf) -> None:
        procs = {"sim": sim, "arm": arm, "platform": pf}
        t0 = time.monotonic()
        for name, start, length in plan:
            probe.spin(max(0.0, t0 + start - time.monotonic()))
            proc = procs[name]
            proc.signal(signal.SIGSTOP)
            try:
                probe.spin(length)
            finally:
                proc.signal(signal.SIGCONT)
            landed.append(not ended())
    return during


def inputs_outputs(arm: list, pf: list) -> dict[str, dict[float, tuple]]:
    """Each controller's input (feedback) and output by stamp, from its OK states."""
    return {name: {round(t_of(m), 6): (tuple(m.feedback), tuple(m.output)) for m in states}
            for name, states in (("arm", arm), ("pf", pf))}


@pytest.fixture
def busy_loops():
    loops = [subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) for _ in range(2)]
    try:
        yield
    finally:
        for p in loops:
            p.kill()
            p.wait()


@pytest.mark.slow
@pytest.mark.serial
def test_lockstep_runs_are_the_same_run_under_random_stalls(probe, procs, busy_loops):
    """The three processes are started once and kept: each run after the first resets the
    sim (``~/reset``; it holds at each run's end, ``on_duration: pause``), and the
    controllers start over on its clock going back, as a fresh start would
    (test_sim_inprocess.py checks both in-process)."""
    # The first run's retry period is the sim's start-up parameter, every later one is set
    # on the kept sim before its run.
    retries = {seed: stall_plan(seed)[0] for seed in range(1, RUNS + 1)}
    rig = KeptLoop(procs, probe, DURATION, sim_params={"lockstep_retry": retries[1],
                                                       "lockstep_timeout": 10.0})

    def one_run(k: int, during) -> tuple[dict, dict, str, list[str]]:
        # Stalls of one process may follow each other: the sim waits for them.
        _, arm, pf, joints = rig.run(during, None if k == 1 else {"lockstep_retry": retries[k]})
        counts = re.search(r"\((.*)\) in [0-9.]+ s wall", rig.output).group(1)
        seen = inputs_outputs(arm, pf)
        notes = [line for line in rig.output.splitlines() if "lockstep:" in line]
        return by_stamp(list(joints)), seen, counts, notes

    # The plain run: the in-process loop's (the DDS run's bits, tests/test_closed_loop.py), up
    # to the last step's state; each DDS run has the final state too.
    arm_ok, pf_ok, plain = in_process(DURATION)
    plain_seen = inputs_outputs(arm_ok, pf_ok)
    assert len(plain) == round(DURATION / 1e-3)
    parted = []
    for seed in range(1, RUNS + 1):
        retry, plan = stall_plan(seed)
        landed: list[bool] = []
        run, seen, counts, notes = one_run(seed, stalled(probe, plan, landed, rig.ended))
        assert landed == [True] * STALLS, f"run {seed}: a stall came after the run's end"
        assert len(run) == len(plain) + 1, f"run {seed}: {len(run)} states"
        first = next((t for t in sorted(plain) if plain[t] != run.get(t)), None)
        shown = [(n, round(s, 3), round(d, 3)) for n, s, d in plan]
        print(f"run {seed}: retry {retry}, stalls {shown}: {counts}; "
              f"{'identical' if first is None else f'parted at t = {first}'}")
        if first is not None:
            parted.append((seed, first))
            print("\n".join(f"  sim: {line}" for line in notes))
            for name, a in plain_seen.items():   # where each controller's input/output parts
                b = seen[name]
                t = next((t for t in sorted(a) if a[t] != b.get(t)), None)
                print(f"  {name}: first differing input/output at {t}: {a.get(t)} != "
                      f"{b.get(t)}")
    assert not parted, f"runs parted from the plain run (seed, first differing stamp): {parted}"
