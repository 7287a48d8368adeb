"""``make bench`` still runs: every part of it, with tiny sizes (``--smoke``; its figures mean
nothing, the speed targets are read from a full ``make bench``)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_part_of_the_benchmark_runs():
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "run_all.py"), "--smoke"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    out = r.stdout
    for part in ("1. control-law step time", "2. offline simulators", "3a. DDS floor",
                 "3. closed loop over DDS", "4. realtime mode"):
        assert part in out, part
    assert len(re.findall(r"arm \w+ +median +[0-9.]+ us", out)) == 4
    assert re.search(r"~/state \(arm, 3 joints\) to bytes: as an rclpy message median [0-9.]+ us, "
                     r"written to the wire [0-9.]+ us, ratio [0-9.]+", out)
    assert re.search(r"run 1: real-time factor [0-9.]+;", out)
    assert "no latency line" not in out
    assert re.search(r"1000 Hz, echo: command latency", out)   # the floor at each rate run
    assert re.search(r"   missed periods, suite / floor: 1000 Hz [0-9.]+ \(\d+ vs \d+ missed\)",
                     out), out[-1500:]
    breakdown = out[out.index("5. where a step's time goes"):out.index("6. the loop against")]
    for name in ("arm_controller", "platform_controller", "sim"):   # the floor's: not in smoke
        assert re.search(rf"      {name}: \d+ us CPU per step = executor \d+", breakdown), name
    assert re.search(r"suite / do-nothing controllers: [0-9.]+ \(target >= 0.9\); "
                     r"do-nothing controllers with the suite's inputs / without: [0-9.]+ ", out)
    # The floors under the targets: the do-nothing controllers with the suite's data flow
    # closed the loop, and the sim's traffic alone was measured.
    assert re.search(r"--suite-inputs\): real-time factor [0-9.]+; CPU per step: "
                     r"echo_platform \d+ us, echo_arm \d+ us, sim \d+ us", out)
    assert re.search(r"the sim's traffic alone .*: CPU per step \d+ us waiting in the "
                     r"executor as the sim, \d+ us in a dedicated wait set; with PyBullet "
                     r"stepping the paper robot in the same loop \d+ us", out), out[-1500:]
    for name in ("arm_controller", "platform_controller"):   # 5b: measured in one process
        assert re.search(rf"^   {name}: mean \d+ us, median \d+ us$", out, re.M), name
    assert re.search(r"the most the suite can reach: [0-9.]+ of the floor \(a step of the "
                     r"data flow's loop, \d+ us, \+ the slower controller's own work, \d+ us",
                     out), out[-800:]
    m = re.search(r"with do-nothing controllers: \d+ us \(target <= 250\); its traffic "
                  r"alone (\d+) us, with PyBullet's step in the same loop (\d+) us \(the step "
                  r"alone in a tight loop (\d+) us, part 2\), \+ its codec (\d+) us \(5b.\) = "
                  r"(\d+) us", out)
    assert m, out[-800:]
    assert all(int(v) > 0 for v in m.groups())
    assert re.search(r"^   sim_codec: mean \d+ us, median \d+ us \(its two commands", out, re.M)
    assert re.search(r"missed periods, suite / floor: [0-9.]+ \(\d+ vs \d+ missed\) "
                     r"\(target <= 1.5\)", out), out[-600:]


@pytest.mark.serial
def test_make_profile_writes_flame_graphs_and_the_per_step_breakdown(tmp_path):
    """``make profile``, short: py-spy attached to the three processes of a lockstep run, a
    flame graph and the collapsed stacks of each, and each one's CPU per step split into the
    parts of a step (the parts adding up to the whole). Alone (``serial``): a loaded machine
    starves the samplers (beside three workers and a busy loop the sim got 75 samples, none
    in its physics)."""
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "profile.py"), "--out",
                        str(tmp_path), "--duration", "1.0", "--warmup", "1.5"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    names = ("arm_controller", "platform_controller", "sim")
    for name in names:
        assert (tmp_path / f"{name}.svg").read_text().startswith("<?xml")
        assert (tmp_path / f"{name}.txt").stat().st_size > 1000
    for name in names:
        m = re.search(rf"  {name}: (\d+) us CPU per step = (.*) \(us; (\d+) samples\)",
                      r.stdout)
        assert m, r.stdout
        parts = dict(p.rsplit(" ", 1) for p in m.group(2).split(", "))
        assert "executor" in parts and "publish" in parts
        assert abs(sum(map(int, parts.values())) - int(m.group(1))) <= len(parts)
    assert "physics" in re.search(r"  sim: .*", r.stdout).group(0)


def test_the_profile_counts_the_state_written_to_the_wire_as_state():
    """``make profile``'s parts: a sample inside ``~/state``'s encoder is ``~/state`` (not the
    codec of the inputs and commands), a sample in a decoder is ``decode``."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_profile", ROOT / "bench" / "profile.py")
    bench_profile = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_profile)   # (not ``import profile``: the standard library's)
    part_of = bench_profile.part_of

    assert part_of(["_on_odom (smc_platform_controller/node.py:175)",
                    "publish_state (smc_ros/outputs.py:63)",
                    "encode_sliding_mode_state (smc_ros/wire.py:470)",
                    "doubles (smc_ros/wire.py:355)"]) == "~/state"
    assert part_of(["_on_odom (smc_platform_controller/node.py:175)",
                    "decode_odometry (smc_ros/wire.py:230)",
                    "_header (smc_ros/wire.py:205)"]) == "decode"
