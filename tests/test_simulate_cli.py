"""The offline simulators as installed console scripts (what `ros2 run <pkg> simulate` runs)."""

import csv
import subprocess

import numpy as np

from harness import executable
from smc_arm_controller.rollout import PAPER_Q0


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


def test_arm_simulate_runs_a_7_dof_arm_from_its_urdf_with_a_plant_of_its_own(tmp_path):
    """The iiwa by Pinocchio (forward dynamics for the plant): the controller's model is the
    installed URDF, the plant's a copy carrying 1 kg more at the flange (--plant-urdf). Every
    law that takes 7 joints runs, the paper law is refused; ``linear`` (super-twisting)
    rejects the payload (ntsm with its default gains leaves 0.08 rad on the light joint 6,
    ctc 0.15 rad: measured, printed)."""
    from mm_bringup.scenario import IIWA_CENTRE, IIWA_INITIAL_ERROR
    from mm_description.robots import IIWA_ROBOT, urdf_path
    from mm_sim_bridge.description import with_point_mass

    urdf = urdf_path(IIWA_ROBOT)
    plant = tmp_path / "plant.urdf"
    plant.write_text(with_point_mass(urdf.read_text(), IIWA_ROBOT.payload_link, 1.0))
    r = run("smc_arm_controller", "--urdf", str(urdf), "--joints", *IIWA_ROBOT.arm_joints,
            "--plant-urdf", str(plant), "--setpoint", *map(str, IIWA_CENTRE),
            "--q0", *(str(c + IIWA_INITIAL_ERROR) for c in IIWA_CENTRE), "--duration", "3",
            "--dt", "1e-3", "--law", "linear", "--compare", "--csv", str(tmp_path / "a.csv"))
    assert r.returncode == 0, r.stderr
    assert "law paper: not for this arm (law paper is the 3-DOF arm's" in r.stdout
    rows = {line.split("|")[1].strip(): line.split("|")[2:-1]
            for line in r.stdout.splitlines() if line.startswith("| ") and "law" not in line}
    print(r.stdout)
    assert {"ntsm", "linear", "ctc"} <= set(rows)
    data = list(csv.reader(open(tmp_path / "a.csv")))
    header, values = data[0], np.array(data[1:], dtype=float)
    t = values[:, header.index("t")]
    e = values[:, [header.index(f"e_{j}") for j in range(1, 8)]]
    np.testing.assert_allclose(np.abs(e[0]), IIWA_INITIAL_ERROR, atol=1e-12)
    late = np.abs(e[t >= 2.0]).max(axis=0)
    print(f"linear, 7-DOF offline, 1 kg unmodelled: max |e| after 2 s per joint {late}")
    assert late.max() < 1e-2
