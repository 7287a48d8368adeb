"""Every command-line tool answers a bad argument with one line on stderr and exit code 2,
never a traceback; ``--help`` shows the defaults."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mm_description.robots import IIWA_ROBOT, urdf_path

SIM_P = "smc_platform_controller.simulate"
SIM_A = "smc_arm_controller.simulate"

CASES = [
    (SIM_P, ["--dt", "0"], "--dt: 0 must be > 0"),
    (SIM_P, ["--duration", "-1"], "--duration: -1 must be > 0"),
    (SIM_P, ["--limit", "nosuch=1"], "--limit nosuch: no such limit"),
    (SIM_P, ["--limit", "v_max=-1"], "--limit v_max = -1.0 is below its minimum 0"),
    (SIM_P, ["--initial-error", "nan", "0", "0"], "'nan' is not finite"),
    (SIM_P, ["--param", "ntsm.p=4"], "the law is 'smc', not 'ntsm'"),
    (SIM_P, ["--plot", "/missing/dir/x.png"], "directory '/missing/dir' does not exist"),
    (SIM_A, ["--payload", "-5"], "--payload: -5 must be >= 0"),
    (SIM_A, ["--torque-limits", "-1", "-1", "-1"], "--torque-limits: -1 must be >= 0"),
    (SIM_A, ["--control-dt", "0"], "--control-dt: 0 must be > 0"),
    (SIM_A, ["--q0", "nan", "0", "0"], "'nan' is not finite"),
    (SIM_A, ["--param", "ntsm.p=4"], "p must be an odd positive integer, got 4"),
    (SIM_A, ["--param", "nosuch=1"], "law ntsm has no parameter 'nosuch'"),
    (SIM_A, ["--disturbance", "1", "2"], "disturbance takes one value or 3, got 2"),
    (SIM_A, ["--q0", "0", "0"], "q0 and dq0 take 3 values (the plant's joints), got 2"),
    (SIM_A, ["--urdf", "{iiwa}"], "--urdf needs --joints"),
    (SIM_A, ["--joints", "a"], "--joints needs --urdf"),
    (SIM_A, ["--urdf", "/no/such.urdf", "--joints", "a"], "'/no/such.urdf' does not exist"),
    (SIM_A, ["--urdf", "{iiwa}", "--joints", "elbow"], "joints not in the URDF: elbow"),
    (SIM_A, ["--urdf", "{iiwa}", "--joints", *IIWA_ROBOT.arm_joints, "--law", "paper"],
     "law paper is the 3-DOF arm's"),
    (SIM_A, ["--urdf", "{iiwa}", "--joints", *IIWA_ROBOT.arm_joints, "--payload", "1"],
     "payload and inertia_scale change the paper arm's Table 1 model"),
    (SIM_A, ["--urdf", "{iiwa}", "--joints", *IIWA_ROBOT.arm_joints, "--reference", "paper"],
     "--reference paper is the paper arm's (3 joints)"),
    (SIM_A, ["--law", "fuzzy"], "invalid choice: 'fuzzy'"),
    ("mm_bringup.demo", ["--duration", "0"], "--duration: 0 must be > 0"),
    ("mm_bringup.demo", ["--duration", "-1"], "--duration: -1 must be > 0"),
    ("mm_bringup.demo", ["--name", "a/b"], "no file name"),
    ("mm_bringup.demo", ["--robot", "nosuch"], "invalid choice: 'nosuch'"),
    ("mm_bringup.demo", ["--out", "/proc/x"], "cannot write the run to /proc/x/demo-"),
    ("mm_bag.record", ["-o", "x.mcap", "--flush-period", "0"], "must be > 0"),
    ("mm_bag.record", [], "the following arguments are required: -o/--output"),
    ("mm_bag.record", ["-o", "x", "/odom", "not a topic"], "'not a topic' is no topic name"),
    ("mm_bag.play", ["/no/such.mcap"], "'/no/such.mcap' does not exist"),
    ("mm_bag.play", ["{text}", "--rate", "0"], "--rate: 0 must be > 0"),
    ("mm_analysis.report", ["/no/such.mcap"], "'/no/such.mcap' does not exist"),
    ("mm_analysis.study", ["--n", "0"], "--n: 0 must be > 0"),
    ("mm_analysis.study", ["--conditions", "nosuch"], "unknown condition(s) ['nosuch']"),
    ("mm_analysis.study", ["--jobs", "two"], "'two' is not an integer"),
]


def test_every_cli_rejects_bad_arguments_in_one_line(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a bag\n")
    runs = []
    for module, args, expected in CASES:
        args = [a.replace("{text}", str(text)).replace("{iiwa}", str(urdf_path(IIWA_ROBOT)))
                for a in args]
        runs.append((subprocess.Popen([sys.executable, "-m", module, *args], cwd=tmp_path,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True), module, args, expected))
    for proc, module, args, expected in runs:
        out, err = proc.communicate(timeout=120)
        lines = err.strip().splitlines()
        assert proc.returncode == 2, (module, args, proc.returncode, out, err)
        assert len(lines) == 1 and expected in lines[0], (module, args, err)
        assert "Traceback" not in out + err, (module, args)


@pytest.mark.parametrize("module", [SIM_P, SIM_A, "mm_bringup.demo", "mm_bag.record",
                                    "mm_bag.play", "mm_analysis.report",
                                    "mm_analysis.study"])
def test_help_shows_the_defaults(module):
    r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert "(default:" in r.stdout
