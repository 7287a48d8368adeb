"""The offline simulators as installed console scripts (what `ros2 run <pkg> simulate` runs)."""

import csv
import subprocess

import numpy as np

from harness import executable
from smc_arm_controller.offline import PAPER_Q0


def run(pkg: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(executable(pkg, "simulate")), *args], capture_output=True,
                          text=True, timeout=300)


def test_arm_simulate_writes_csv_and_plot(tmp_path):
    r = run("smc_arm_controller", "--law", "paper", "--duration", "0.5", "--dt", "1e-3",
            "--csv", str(tmp_path / "a.csv"), "--plot", str(tmp_path / "a.png"))
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(open(tmp_path / "a.csv")))
    header = rows[0]
    for name in ("t", "q_d_1", "q_3", "qdot_2", "e_1", "s_3", "tau_1"):
        assert name in header
    assert len(rows) == 1 + 501
    first = dict(zip(header, map(float, rows[1]), strict=True))
    assert (first["q_1"], first["q_2"], first["q_3"]) == PAPER_Q0   # the default start
    assert (tmp_path / "a.png").stat().st_size > 10_000
    assert "| paper |" in r.stdout


def test_platform_simulate_writes_csv_and_plot(tmp_path):
    r = run("smc_platform_controller", "--law", "paper", "--duration", "1", "--dt", "1e-3",
            "--initial-error", "1", "0", "1", "--csv", str(tmp_path / "p.csv"), "--plot",
            str(tmp_path / "p.png"))
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(open(tmp_path / "p.csv")))
    assert rows[0] == ["t", "x_r", "y_r", "th_r", "x", "y", "th", "xe", "ye", "the", "v",
                       "omega"]
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(data[0, 7:10], [1.0, 0.0, 1.0], atol=1e-12)
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_invalid_parameters_exit_2_with_a_message():
    r = run("smc_arm_controller", "--law", "ntsm", "--duration", "0.1", "--param", "p=4")
    assert r.returncode == 2 and "odd" in r.stderr
    r = run("smc_platform_controller", "--law", "smc", "--duration", "0.1", "--limit",
            "v_max=-1")
    assert r.returncode == 2 and "v_max" in r.stderr
