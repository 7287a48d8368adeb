"""The robustness study: its statistics, its draws, the mismatch hooks of the offline
simulators, and a small-N run of the installed ``study`` command."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from harness import executable
from mm_analysis import conditions, study, summary
from smc_arm_controller.laws import make_law as make_arm
from smc_arm_controller.model import TABLE1
from smc_arm_controller.reference import Setpoint
from smc_arm_controller.rollout import gaussian_sensor
from smc_arm_controller.rollout import simulate as simulate_arm
from smc_platform_controller.laws import make_law as make_platform
from smc_platform_controller.reference import make_reference
from smc_platform_controller.rollout import PlatformMismatch
from smc_platform_controller.rollout import simulate as simulate_platform


def test_mean_ci_brackets_the_mean_and_shrinks_with_n():
    rng = np.random.default_rng(0)
    small = summary.mean_ci(rng.normal(2.0, 1.0, 10))
    large = summary.mean_ci(rng.normal(2.0, 1.0, 1000))
    for m, lo, hi in (small, large):
        assert lo < m < hi
    assert large[2] - large[1] < 0.3 * (small[2] - small[1])
    assert large[1] < 2.0 < large[2]
    assert summary.mean_ci([3.0, 3.0]) == (3.0, 3.0, 3.0)
    assert all(np.isnan(summary.mean_ci([float("nan")])))


def test_draws_are_reproducible_per_seed_and_span_the_documented_ranges():
    a = conditions.draws("arm", "payload", 50, seed=7)
    assert a == conditions.draws("arm", "payload", 50, seed=7)
    assert a != conditions.draws("arm", "payload", 50, seed=8)
    payloads = [d["payload"] for d in a]
    m3 = TABLE1.m[2]
    assert 0.0 <= min(payloads) < 0.2 * m3 and 0.8 * m3 < max(payloads) <= m3
    scales = [d["inertia_scale"] for d in conditions.draws("arm", "inertia", 50, seed=7)]
    assert 0.7 <= min(scales) < 0.8 and 1.2 < max(scales) <= 1.3
    combined = conditions.draws("arm", "all", 3, seed=7)[0]
    assert {"payload", "inertia_scale", "viscous", "coulomb", "disturbance",
            "noise"} <= set(combined)
    assert conditions.draws("robot", "nominal", 2, seed=1) == [{}, {}]


def test_arm_sensor_noise_reaches_the_law_but_the_run_records_the_true_error():
    law = make_arm("ctc")
    exact = simulate_arm(law, Setpoint([0.5, 0.5, 0.5]), duration=0.5, dt=1e-3)
    noisy = simulate_arm(make_arm("ctc"), Setpoint([0.5, 0.5, 0.5]), duration=0.5, dt=1e-3,
                         measure=gaussian_sensor(1e-2, 1e-1, seed=3))
    np.testing.assert_allclose(noisy.e, noisy.q - noisy.q_d)
    assert np.abs(noisy.tau - exact.tau).max() > 1.0      # the law saw the noise
    again = simulate_arm(make_arm("ctc"), Setpoint([0.5, 0.5, 0.5]), duration=0.5, dt=1e-3,
                         measure=gaussian_sensor(1e-2, 1e-1, seed=3))
    np.testing.assert_array_equal(again.tau, noisy.tau)   # seeded


def test_platform_mismatch_slip_push_and_noise():
    ref = make_reference("line", 0.0, 0.0, 0.0)
    e0 = np.zeros((2, 3))
    # From zero error on a line the law sends the feed-forward v_r; the robot losing half of
    # it falls behind (the feedback only partly makes up for it).
    free = simulate_platform(make_platform("kanayama"), ref, e0, duration=1.0)
    slip = PlatformMismatch(slip=np.array([[0.0, 0.0], [0.5, 0.0]]))
    slipped = simulate_platform(make_platform("kanayama"), ref, e0, duration=1.0,
                                mismatch=slip)
    assert slipped.x[-1, 0] == pytest.approx(free.x[-1, 0])
    assert slipped.x[-1, 1] < free.x[-1, 1] - 0.05        # the slipping robot falls behind
    push = PlatformMismatch(push_time=np.array([0.5, np.inf]),
                            push=np.array([[0.0, 0.3, 0.0], [0.0, 0.3, 0.0]]))
    pushed = simulate_platform(make_platform("kanayama"), ref, e0, duration=1.0,
                               mismatch=push)
    k = int(0.5 / 1e-3) + 1
    assert pushed.y[k, 0] == pytest.approx(0.3, abs=1e-3) and pushed.y[k, 1] == 0.0
    noisy = simulate_platform(make_platform("kanayama"), ref, e0, duration=0.2,
                              mismatch=PlatformMismatch(noise_std=(0.01, 0.01, 0.01), seed=1))
    assert np.abs(noisy.omega - free.omega[: noisy.omega.shape[0]]).max() > 1e-3


def test_small_study_produces_the_table_and_the_improved_laws_beat_the_paper(tmp_path):
    out = tmp_path / "study"
    r = subprocess.run([sys.executable, str(executable("mm_analysis", "study")), "--n", "1",
                        "--conditions", "nominal", "payload", "--duration", "4",
                        "--jobs", "2", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "study [" in r.stderr and "8/8" not in r.stdout   # the progress bar is on stderr
    md = (out / "study.md").read_text()
    assert md in r.stdout
    for suite in ("arm", "platform", "robot"):
        assert f"## {suite}" in md
        assert (out / f"study_{suite}.png").stat().st_size > 10_000
        for law in study.LAWS[suite]:
            assert re.search(rf"^\| nominal \| {re.escape(law)} \|", md, re.M), law
    result = json.loads((out / "study.json").read_text())
    for suite in ("arm", "platform", "robot"):
        nominal = result["suites"][suite]["summary"]["nominal"]
        paper = nominal[study.PAPER[suite]]
        for law in study.IMPROVED[suite]:
            better = nominal[law]
            assert better["diverged"] == 0
            # On the robot the base's RMSE is mostly the 1 m start-up transient at the wheels'
            # acceleration limit, the same for every law: better, not by much.
            margin = 1.0 if suite == "robot" else 0.9
            assert better["rmse"][0] < margin * paper["rmse"][0], (suite, law)
            if suite != "robot":
                # The improved laws converge where the paper's never do, and chatter less.
                assert better["converged"] == 1 and paper["converged"] == 0, (suite, law)
            if suite == "robot":
                assert better["rmse_arm"][0] < 0.5 * paper["rmse_arm"][0]
    # The platform paper law's sgn(the) switches at the control rate; the SMC's does not.
    pf = result["suites"]["platform"]["summary"]["nominal"]
    assert pf["smc"]["chattering"][0] < 0.01 * pf["paper"]["chattering"][0]
    # Payload: every law ran on the same draw.
    d = result["suites"]["arm"]["draws"]["payload"]
    assert len(d) == 1 and 0.0 <= d[0]["payload"] <= TABLE1.m[2]


def test_the_ray_backend_gives_the_process_pools_table(tmp_path):
    """The same seed on a local Ray instance and on the process pool: the same trials and
    the same summary, bit for bit, on the arm (RK4), the platform (a batch) and the robot
    (PyBullet) suites; as from the command line (`study --backend ray`)."""
    args = (["arm", "platform", "robot"], 2, 7, 1.0, ["nominal", "payload"])
    pool = study.run_study(*args, jobs=2, progress=False)
    out = tmp_path / "ray"
    r = subprocess.run([sys.executable, str(executable("mm_analysis", "study")), "--n", "2",
                        "--seed", "7", "--duration", "1", "--conditions", "nominal", "payload",
                        "--backend", "ray", "--jobs", "2", "--no-plots", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    on_ray = json.loads((out / "study.json").read_text())
    expected = json.loads(json.dumps(pool, default=float))
    assert on_ray["suites"] == expected["suites"]
    assert len(on_ray["suites"]["robot"]["trials"]["payload"]["smc+ntsm"]) == 2


def test_study_rejects_bad_arguments():
    exe = str(executable("mm_analysis", "study"))
    r = subprocess.run([sys.executable, exe, "--address", "auto"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "--address is for --backend ray" in r.stderr
    for bad in (["--n", "0"], ["--conditions", "meteor"]):
        r = subprocess.run([sys.executable, exe, *bad], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2 and "study:" in r.stderr


def test_the_robot_suites_signal_conditions_span_their_ranges_beside_the_rest():
    """odom_rate U(20, 100) Hz from the wheels, encoders 2^10 to 2^14 counts, delay U(1, 5)
    ms, real_signals the demo's set; none of them in "all"."""
    from mm_sim_bridge.signals import REAL_SIGNALS

    rates = [d["signals"]["odom_rate"] for d in conditions.draws("robot", "odom_rate", 50, 3)]
    assert 20.0 <= min(rates) < 30.0 and 90.0 < max(rates) <= 100.0
    ticks = {d["signals"]["encoder_ticks"] for d in conditions.draws("robot", "encoders", 50, 3)}
    assert ticks == {1024, 2048, 4096, 8192, 16384}
    delays = [d["signals"]["command_delay"] for d in conditions.draws("robot", "delay", 50, 3)]
    assert 1e-3 <= min(delays) < 1.5e-3 and 4.5e-3 < max(delays) <= 5e-3
    assert conditions.draws("robot", "real_signals", 1, 3)[0] == {"signals": REAL_SIGNALS}
    assert "signals" not in conditions.draws("robot", "all", 1, 3)[0]


def test_the_robot_trials_laws_answer_at_their_inputs_rates_on_what_they_carry():
    """Odometry at 20 Hz, joint states at 500 Hz: in 1 s the platform law runs 20 times, the
    arm law 500; on 4096 counts (differenced velocities, no observer: the laws themselves)
    the arm law's torques chatter at 16x the exact signals' over 2 s (measured 336 against
    21.6 kN m/s: bound 5x) and the arm never stays within 1e-2 rad."""
    from mm_analysis.trials import RobotTrial, robot_trial

    trial = RobotTrial("smc+ntsm", {"signals": {"odom_source": "wheels", "odom_rate": 20.0,
                                                "joint_state_rate": 500.0}}, 1e-3)
    calls = {"platform": 0, "arm": 0}

    def counted(name, compute):
        def call(*args, **kwargs):
            calls[name] += 1
            return compute(*args, **kwargs)
        return call
    trial.pf_law.compute = counted("platform", trial.pf_law.compute)
    trial.arm_law.compute = counted("arm", trial.arm_law.compute)
    try:
        for k in range(1000):
            trial.step(k * 1e-3)
    finally:
        trial.world.close()
    assert calls == {"platform": 20, "arm": 500}
    exact = robot_trial("smc+ntsm", {}, 2.0, 1e-3)
    counts = robot_trial("smc+ntsm", {"signals": {"encoder_ticks": 4096}}, 2.0, 1e-3)
    assert counts["chattering"] > 5 * exact["chattering"], (counts, exact)
    assert np.isnan(counts["t_conv"]) and exact["t_conv"] < 1.0
