"""``demo --task ee`` (the paper robot, lockstep, 8 s by default): the tool tracks its target
in the world while the base converges. The demo's default run with its own parameters
in-process (the figures, from the report's own functions), and the demo itself over DDS for
3 s (the tool has reached its target by then, the base not): the report's ``ee`` section and
plot from its bag, and its states bit for bit the in-process run's, so the figures are the
demo's."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from inprocess import closed_loop
from sim_helpers import t_of

from harness import ProcessGroup
from mm_analysis.ee import ee_arrays, ee_metrics
from mm_analysis.report import (
    ARM_STATE,
    PLATFORM_STATE,
    THRESHOLDS,
    controller_metrics,
    read_messages,
    state_arrays,
)
from mm_bringup.demo import node_params, parse_args
from mm_interfaces.msg import SlidingModeState

#: The demo's run over DDS [s].
DDS_DURATION = 3.0


@pytest.fixture(scope="module")
def default_run() -> dict[str, list]:
    """``demo --task ee``'s run in-process: the arm's and the platform's states."""
    args = parse_args(["--task", "ee"])
    pf, arm, sim = node_params(args)
    with closed_loop(sim, pf, arm, args.duration, keep=(ARM_STATE, PLATFORM_STATE),
                     describe=("platform", "arm")) as (_, _, _, loop):
        return {t: loop.decoded(t, SlidingModeState) for t in (ARM_STATE, PLATFORM_STATE)}


def ok_by_stamp(states) -> dict[float, tuple]:
    """Each OK state's feedback, output and task error by stamp (as exact text: the task
    error is nan before the kinematics have the base's pose)."""
    return {round(t_of(m), 6): tuple(map(repr, (*m.feedback, *m.output, *m.task_error)))
            for m in states if m.status == SlidingModeState.STATUS_OK}


@pytest.mark.slow
def test_demo_task_ee_the_arm_absorbs_the_bases_error(default_run):
    """The base starts from the paper's initial error; the tool's target is fixed to the
    base's reference path. Measured: the tool within 5 mm of its target from 2.26 s on, at
    most 0.14 mm after 3 s, 8.2e-5 m at the end, while the platform itself converges only at
    3.94 s (with the stability limits; 4.6-4.8 s without)."""
    a = ee_arrays(default_run[ARM_STATE])
    ee = ee_metrics(a)
    platform = controller_metrics(state_arrays(default_run[PLATFORM_STATE]),
                                  THRESHOLDS["platform"])
    print(f"tool: {ee['t_conv']:.3f} s, final {ee['final_distance']:.3e} m; "
          f"platform: {platform['t_conv']:.3f} s")
    assert ee["frame"] == "odom" and ee["duration"] > 7.9 and a["axes"] == ["x", "y", "z"]
    assert ee["t_conv"] <= 3.0 - 0.3, ee
    assert platform["t_conv"] > 3.0 + 0.4, platform
    assert ee["final_distance"] < 1e-3 / 5
    late = a["t"] >= 3.0
    assert np.linalg.norm(a["error"][late, :3], axis=1).max() < 5e-3 / 3


def test_the_demo_reports_the_tool_in_the_world_and_is_the_in_process_run(tmp_path,
                                                                           default_run):
    group = ProcessGroup(tmp_path / "proc")
    proc = group.start("mm_bringup", "demo", ros_args=False,
                       args=["--task", "ee", "--duration", str(DDS_DURATION),
                             "--out", str(tmp_path), "--name", "ee"])
    try:
        rc = proc.wait(timeout=300)
    finally:
        group.stop_all()
    text = proc.output()
    assert rc == 0, text
    assert "task ee" in text and "### the tool in the world (odom)" in text
    bag = tmp_path / "ee"
    assert (bag / "ee.png").stat().st_size > 20_000
    out = subprocess.run([sys.executable, "-m", "mm_analysis.report", str(bag), "--json",
                          "--no-plots"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    ee, platform = r["ee"], r["platform"]
    assert set(ee["axes"]) == {"x", "y", "z"} and ee["threshold"] == 5e-3
    assert set(ee["axes"]["x"]) == set(r["arm"]["axes"]["arm_joint_1"])
    assert ee["duration"] > DDS_DURATION - 0.1 and ee["frame"] == "odom"
    assert ee["t_conv"] <= DDS_DURATION - 0.3, ee
    assert platform["t_conv"] is None, platform   # not within 1e-2 yet (JSON has no nan)
    msgs = read_messages(bag, [ARM_STATE, PLATFORM_STATE])
    for topic in (ARM_STATE, PLATFORM_STATE):
        dds = ok_by_stamp(m for _, m in msgs[topic])
        here = {t: v for t, v in ok_by_stamp(default_run[topic]).items() if t <= DDS_DURATION}
        # every step's state from 0 to DDS_DURATION (the last, the sim's final state's)
        assert len(dds) == len(here) == round(DDS_DURATION / 1e-3) + 1, (topic, len(dds))
        first = next((t for t in sorted(here) if here[t] != dds.get(t)), None)
        assert first is None, f"{topic}: the demo's states part from the in-process run's " \
                              f"at t = {first}"
