"""``ros2 run`` on the wheel path (#41 item 7): the setup's stand-in for ros2cli runs and
lists the workspace's executables, as the docs' commands are written."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from mm_tools import ros2_shim

ROOT = Path(__file__).resolve().parents[1]


def ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=60)


def test_the_setup_puts_ros2_on_the_workspaces_path():
    found = subprocess.run(["bash", "-c", "command -v ros2"], capture_output=True, text=True)
    assert found.returncode == 0, "no ros2 after source scripts/env.sh"
    if (ROOT / ".venv" / ".mode").read_text().strip() == "wheels":
        assert found.stdout.strip() == str(ROOT / ".venv" / "bin" / "ros2")


def test_ros2_pkg_executables_and_run_work_as_the_docs_write_them():
    out = ros2("pkg", "executables", "mm_bringup")
    assert out.returncode == 0, out.stderr
    assert "mm_bringup demo" in out.stdout.splitlines()
    listed = ros2("pkg", "list").stdout.split()
    assert {"smc_platform_controller", "smc_arm_controller", "mm_sim_bridge"} <= set(listed)
    run = ros2("run", "mm_bringup", "demo", "--help")
    assert run.returncode == 0 and "usage: demo" in run.stdout, run.stderr
    # an argument error reaches the executable and its exit code comes back
    bad = ros2("run", "mm_bringup", "demo", "--duration", "-1")
    assert bad.returncode == 2 and "demo: error" in bad.stderr


def test_unknown_packages_executables_and_verbs_are_one_line_each(tmp_path):
    env = {"AMENT_PREFIX_PATH": os.environ["AMENT_PREFIX_PATH"]}
    assert ros2_shim.main(["run", "no_such_pkg", "x"], env) == 1
    assert ros2_shim.main(["run", "mm_bringup", "no_such_exe"], env) == 1
    assert ros2_shim.main(["pkg", "executables", "no_such_pkg"], env) == 1
    if (ROOT / ".venv" / ".mode").read_text().strip() == "wheels":
        out = ros2("topic", "list")
        assert out.returncode == 2 and "install ros2cli" in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


def test_the_lookup_follows_the_ament_index_first_prefix_first(tmp_path):
    for name, exe in (("a", "tool"), ("b", "tool")):
        prefix = tmp_path / name
        (prefix / "share/ament_index/resource_index/packages").mkdir(parents=True)
        (prefix / "share/ament_index/resource_index/packages/pkg").touch()
        (prefix / "lib/pkg").mkdir(parents=True)
        (prefix / "lib/pkg" / exe).write_text("#!/bin/sh\n")
        (prefix / "lib/pkg" / exe).chmod(0o755)
        (prefix / "lib/pkg/data.txt").write_text("not executable")
    env = {"AMENT_PREFIX_PATH": f"{tmp_path / 'b'}:{tmp_path / 'a'}"}
    assert ros2_shim.packages(env) == {"pkg": tmp_path / "b"}
    assert ros2_shim.executables("pkg", tmp_path / "b") == ["tool"]
