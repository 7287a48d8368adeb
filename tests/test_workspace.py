"""Foundation: the workspace builds, its messages work, and two processes talk over Fast DDS."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["mm_interfaces", "mm_tools", "smc_core", "smc_ros", "smc_arm_controller",
            "smc_platform_controller", "mm_description", "mm_sim_bridge", "mm_bag", "mm_analysis",
            "mm_bringup"]


def test_dds_is_isolated_for_this_session(ros_domain_id: int) -> None:
    assert 1 <= ros_domain_id <= 200
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_colcon_discovers_and_installed_every_package() -> None:
    from ament_index_python.packages import get_package_share_directory

    colcon = Path(sys.executable).with_name("colcon")
    out = subprocess.run([str(colcon if colcon.exists() else "colcon"), "list", "--base-paths",
                          str(ROOT / "src"), "--names-only"], capture_output=True, text=True,
                         check=True).stdout.split()
    assert sorted(out) == sorted(PACKAGES)
    for pkg in PACKAGES:
        share = Path(get_package_share_directory(pkg))
        assert (share / "package.xml").is_file(), pkg
    for pkg, exes in {"smc_arm_controller": ["arm_controller", "simulate"],
                      "smc_platform_controller": ["platform_controller", "simulate"]}.items():
        from harness import executable
        for exe in exes:
            assert os.access(executable(pkg, exe), os.X_OK)


def test_messages_serialize_round_trip() -> None:
    from rclpy.serialization import deserialize_message, serialize_message

    from mm_interfaces.msg import PlatformReference, SlidingModeState

    state = SlidingModeState(
        law="ntsm", axis_names=["j1", "j2", "j3"], reference=[0.1, 0.2, 0.3],
        feedback=[1.0, 0.9, 0.4], error=[0.9, 0.7, 0.1], error_dot=[0.0, -1.0, 2.5],
        sliding_names=["s1", "s2", "s3"], sliding_variable=[0.5, -0.5, 1e-9],
        output_names=["j1", "j2", "j3"], output=[10.0, -20.0, 30.0],
        output_raw=[10.0, -25.0, 30.0], saturated=[False, True, False],
        status=SlidingModeState.STATUS_SINGULAR, message="xe = 0")
    state.header.stamp.sec = 12
    state.header.stamp.nanosec = 345
    back = deserialize_message(serialize_message(state), SlidingModeState)
    assert back == state
    assert list(back.saturated) == [False, True, False]
    assert back.header.stamp.nanosec == 345
    assert SlidingModeState.STATUS_WATCHDOG == 2

    ref = PlatformReference(x=1.5, y=-2.0, theta=3.0, v=1.0, omega=-0.5, v_dot=0.25)
    ref.header.frame_id = "odom"
    back_ref = deserialize_message(serialize_message(ref), PlatformReference)
    assert (back_ref.x, back_ref.y, back_ref.theta, back_ref.v, back_ref.omega, back_ref.v_dot) \
        == (1.5, -2.0, 3.0, 1.0, -0.5, 0.25)
    assert back_ref.header.frame_id == "odom"


def test_message_crosses_processes_over_fast_dds(procs, probe) -> None:
    from mm_interfaces.msg import SlidingModeState

    probe.subscribe("/harness_chatter", SlidingModeState)
    talker = procs.start_command([sys.executable, str(Path(__file__).parent / "helpers" /
                                                      "talker.py")], "talker")
    probe.wait_for_publishers("/harness_chatter", timeout=20.0)
    msgs = probe.wait_for_messages("/harness_chatter", count=5, timeout=20.0)
    assert msgs[0].law == "talker"
    counts = [m.error[0] for m in msgs]
    assert counts == sorted(counts) and len(set(counts)) == len(counts)
    assert talker.alive()
    rc = talker.stop()
    assert rc == 0, talker.output()
    assert not talker.alive()


def test_stop_escalates_to_sigterm_when_sigint_is_ignored(procs) -> None:
    code = ("import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "print('up', flush=True); time.sleep(60)")
    p = procs.start_command([sys.executable, "-c", code], "stubborn")
    from harness import wait_until
    wait_until(lambda: "up" in p.output(), 20.0, lambda d: __import__("time").sleep(d), "start")
    rc = p.stop(timeout=1.0)
    assert rc == -signal.SIGTERM


def test_second_setup_run_reinstalls_nothing() -> None:
    out = subprocess.run(["bash", str(ROOT / "scripts" / "setup.sh")], capture_output=True,
                         text=True, check=True, cwd=ROOT).stdout
    assert "requirements up to date" in out
    assert "build up to date" in out
    assert "installing" not in out and "colcon build" not in out


def test_a_build_as_the_setup_runs_it_prints_no_warning(tmp_path) -> None:
    """#41 item 9: colcon's build of a package, as scripts/setup.sh runs it (the venv's
    environment, PYTHONDONTWRITEBYTECODE unset), says nothing but progress: no warning about
    the venv's prefix in AMENT_PREFIX_PATH, no "had stderr output"."""
    colcon = Path(sys.executable).with_name("colcon")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    out = subprocess.run(
        [str(colcon if colcon.exists() else "colcon"), "--log-base", str(tmp_path / "log"),
         "build", "--base-paths", str(ROOT / "src" / "mm_tools"), "--build-base",
         str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
         "--event-handlers", "console_cohesion-", "summary+", "status-"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "Summary: 1 package finished" in text
    assert "WARNING" not in text and "stderr output" not in text, text
