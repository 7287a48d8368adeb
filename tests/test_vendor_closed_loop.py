"""#37 "Done when": the vendor-style robot (tests/vendor_robot.py) closed over DDS in
lockstep, 10 s, only its wheel and arm joints named: the platform on a circle (smc,
v_max 1, omega_max 1.5), the arm holding its zero pose (pinocchio, ntsm)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import vendor_robot as vr
from loop import BIG, ok
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from sim_helpers import resume, t_of

from mm_bringup import scenario
from mm_bringup.demo import matched_subscribers
from mm_interfaces.msg import SlidingModeState

pytestmark = pytest.mark.slow


def run_vendor(procs, probe, prefix, v_r: float, omega_r: float, duration: float = 10.0,
               platform: dict | None = None, arm: dict | None = None, start: float = 0.0
               ) -> dict:
    """The run's figures: the base's largest tilt, the platform's final max |e|, the arm's
    max |e| after 2 s, each arm joint's saturated share."""
    urdf = vr.install(prefix)
    env = {"AMENT_PREFIX_PATH": f"{prefix}{os.pathsep}{os.environ.get('AMENT_PREFIX_PATH', '')}"}
    arm_states = probe.subscribe("/arm_controller/state", SlidingModeState, qos=BIG)
    pf_states = probe.subscribe("/platform_controller/state", SlidingModeState, qos=BIG)
    probe.subscribe("/joint_states", JointState, qos=QoSProfile(depth=10))
    pf_params, arm_params, sim_params = scenario.stamped(
        vr.platform_params(**{"law": "smc", "reference.type": "circle",
                              "reference.v_r": v_r, "reference.omega_r": omega_r,
                              "initial_error": [0.3, 0.0, 0.3],
                              "stability.arm_joints": list(vr.ARM), **(platform or {})}),
        vr.arm_params(**{"reference.type": "hold", **(arm or {})}),
        vr.sim_params(urdf, mode="lockstep", duration=duration, start_paused=True,
                      initial_pose=[start, 0.0, 0.0]))
    pf = procs.start("smc_platform_controller", "platform_controller", params=pf_params,
                     env=env)
    arm = procs.start("smc_arm_controller", "arm_controller", params=arm_params, env=env)
    probe.wait_for_publishers("/cmd_vel", timeout=30.0)
    probe.wait_for_publishers("/effort_controller/commands", timeout=30.0)
    sim = procs.start("mm_sim_bridge", "sim", params=sim_params, env=env)
    probe.wait_for_publishers("/joint_states", timeout=30.0)
    probe.wait_until(lambda: matched_subscribers(sim.output()).get("/joint_states", 0) >= 3,
                     30.0, "the sim's /joint_states matched to its readers")
    probe.wait_until(lambda: "stability: the base's motion kept within" in pf.output(), 30.0,
                     "the platform controller's arm-torque bound")
    resume(probe)
    probe.wait_until(lambda: not sim.alive(), 400.0, "the end of the run")
    assert sim.wait(timeout=5.0) == 0, sim.output()
    probe.wait_until(lambda: any(t_of(s) >= duration - 1e-6 for s in ok(arm_states)), 30.0,
                     "final arm state")
    out = sim.output()
    tilt = float(out.split("maximum tilt of the base ")[1].split(" rad")[0])
    arm_ok = ok(arm_states)
    late = [s for s in arm_ok if t_of(s) >= 2.0]
    sat = np.array([s.saturated for s in arm_ok], dtype=float).mean(axis=0)
    pf_ok = ok(pf_states)
    final = max(abs(e) for e in pf_ok[-1].error)
    converged = next((t_of(s) for s in pf_ok if max(abs(e) for e in s.error) < 0.05
                      and all(max(abs(e) for e in r.error) < 0.05 for r in pf_ok
                              if t_of(r) >= t_of(s))), math.inf)
    figures = {"tilt": tilt, "platform_final": final, "platform_converged": converged,
               "arm_after_2s": max(max(abs(e) for e in s.error) for s in late),
               "saturated": dict(zip(vr.ARM, sat.round(4).tolist(), strict=True)),
               "arm_log": arm.output()[-2000:], "pf_log": pf.output()[-2000:]}
    print({k: v for k, v in figures.items() if not k.endswith("_log")})
    return figures


@pytest.mark.parametrize(("rate", "start"), [(0.5, 0.0), (0.5, 1e-9), (1.0, 0.0)])
def test_the_vendor_robot_drives_its_circle_with_its_arm_held(procs, probe, tmp_path, rate,
                                                              start):
    """(a) the circle v_r = omega_r = 0.5 (also with the start perturbed by 1e-9 m: the
    margin rule) and (b) the paper's v_r = omega_r = 1 from the initial error (0.3, 0, 0.3).
    Nothing of the driver named, the arm on its defaults (its feed-forward from odometry).
    Measured: largest tilt 0.0036 / 0.0039 rad, the arm's max |e| after 2 s 3.3e-3 / 9.5e-4
    rad, the shoulder pan saturated 1.6 % / 0.4 % of the steps (the others never), the
    platform's max |e| at the end 0.0057 / 0.021 (within 0.05 for good from 5.66 s /
    3.63 s); the perturbed start 3.3e-3 rad, 1.6 %, 0.0058."""
    f = run_vendor(procs, probe, tmp_path, rate, rate, start=start)
    assert f["tilt"] < 0.05
    assert f["arm_after_2s"] < 1e-2
    assert max(f["saturated"].values()) < 0.05
    assert f["platform_final"] < 0.05
    assert f["platform_converged"] < 8.0
