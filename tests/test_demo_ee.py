"""``demo --task ee`` over DDS (the paper robot, lockstep, 8 s): the tool tracks its target in
the world while the base converges, and the report's ``ee`` section and plot from the bag."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from harness import ProcessGroup
from mm_analysis.ee import ee_arrays
from mm_analysis.report import ARM_STATE, read_messages


def test_demo_task_ee_the_arm_absorbs_the_bases_error(tmp_path):
    """The base starts from the paper's initial error; the tool's target is fixed to the
    base's reference path. Measured over DDS: the tool within 5 mm of its target from 2.26 s
    on, at most 0.14 mm after 3 s, 8.2e-5 m at the end, while the platform itself converges
    only at 3.94 s (with the stability limits; 4.6-4.8 s without)."""
    group = ProcessGroup(tmp_path / "proc")
    proc = group.start("mm_bringup", "demo", ros_args=False,
                       args=["--task", "ee", "--out", str(tmp_path), "--name", "ee"])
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
    assert ee["duration"] > 7.9 and ee["frame"] == "odom"
    assert ee["t_conv"] <= 3.0 - 0.3, ee
    assert platform["t_conv"] > 3.0 + 0.4, platform
    assert ee["final_distance"] < 1e-3 / 5
    a = ee_arrays([m for _, m in read_messages(bag, [ARM_STATE])[ARM_STATE]])
    late = a["t"] >= 3.0
    assert np.linalg.norm(a["error"][late, :3], axis=1).max() < 5e-3 / 3
