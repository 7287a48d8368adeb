"""#40 item 2: the controllers on a real robot's signals (REAL: odometry from the wheels at
50 Hz, joint states at 500 Hz, 4096 counts per revolution, commands acting 2 ms late) told
what its drivers do (``scenario.real_arm_params``: the joint observer knowing the counts,
V1-V4, and the base driver's ramps, B1-B4), in-process lockstep, stamped as the demo runs.
The arm's error is taken against the ground truth (/ground_truth/joint_states): what the
controller reports is its estimate's, which a count hides. The bounds are the issue's,
against the ideal signals' figures (paper: 0.604 s, final 7.87e-5 rad, chattering 7763 /s;
iiwa: 0.370 s, 3.41e-5 rad, 11740 /s; the tool: 5 mm by 2.26 s, 2500 /s)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from inprocess import closed_loop
from sensor_msgs.msg import JointState

from mm_analysis.ee import ee_arrays, ee_metrics
from mm_analysis.report import true_error
from mm_bringup import scenario
from mm_interfaces.msg import SlidingModeState
from smc_core import metrics

ARM, PLATFORM, TRUTH = ("/arm_controller/state", "/platform_controller/state",
                        "/ground_truth/joint_states")



def _chattering(states: list, duration: float) -> float:
    u = np.array([s.output for s in states if s.status == SlidingModeState.STATUS_OK])
    return float(np.abs(np.diff(u, axis=0)).sum() / duration)


def _real_run(robot: str, task: str, duration: float, start: float = 0.0) -> dict:
    """One run on REAL with the controllers told of the drivers; ``start`` perturbs the
    platform's initial error [m] (the margin rule)."""
    pf_params, arm_params, sim_params = scenario.ROBOTS[robot]
    error = list(scenario.PLATFORM_INITIAL_ERROR)
    error[0] += start
    pf = pf_params(initial_error=error)
    if task == "ee":
        arm, sim = scenario.ee_arm_params(robot), scenario.ee_sim_params(robot, duration)
    else:
        arm, sim = arm_params(), sim_params(duration)
    pf, arm, sim = scenario.stamped(pf, {**arm, **scenario.real_arm_params()},
                                    {**sim, **scenario.REAL_SIM})
    describe = ("platform",) if robot == "paper" and task != "ee" else ("platform", "arm")
    with closed_loop(sim, pf, arm, duration, keep=(ARM, PLATFORM, TRUTH),
                     describe=describe) as (s, _, _, loop):
        arm_states = loop.decoded(ARM, SlidingModeState)
        pf_states = [m for m in loop.decoded(PLATFORM, SlidingModeState)
                     if m.status == SlidingModeState.STATUS_OK]
        t_pf = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                         for m in pf_states])
        out = {"truth": true_error(arm_states, loop.decoded(TRUTH, JointState)),
               "chattering": _chattering(arm_states, duration),
               "platform": metrics.time_to_below(t_pf, [m.error for m in pf_states], 1e-2),
               "platform_chattering": _chattering(pf_states, duration),
               "tilt": s.node.world.max_tilt[0]}
        ee = ee_arrays(arm_states)
        if ee is not None:
            out["ee"] = ee_metrics(ee)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("start", [0.0, 1e-9])
def test_the_paper_scenario_on_real_signals_as_on_ideal(start):
    """Measured: against the truth within 1e-3 rad from 0.596 s (bound 2 x 0.604), final
    1.37e-4 rad (5 x 7.87e-5), chattering 6635 /s (3 x 7763), the platform within 0.01 from
    4.08 s in the odom frame (ideal 4.019; its chattering 1.9 /s against 1.8), the base's
    largest tilt 0.0063 rad (0.05). The start perturbed by 1e-9 m the same."""
    f = _real_run("paper", "joints", 5.0, start)
    g = f["truth"]
    assert g["samples"] >= 2500 and g["t_conv"] <= 2 * 0.604, g
    assert g["final_abs"] <= 5 * 7.87e-5 and f["chattering"] <= 3 * 7763, f
    assert f["platform"] < 4.5 and f["platform_chattering"] <= 3 * 1.8, f
    assert f["tilt"] < 0.05, f


@pytest.mark.slow
def test_the_iiwa_on_real_signals_as_on_ideal():
    """Measured: within 1e-3 rad from 0.370 s (ideal 0.370), final 9.95e-5 rad (ideal
    3.41e-5: bound 5x), chattering 9078 /s (ideal 11740: 3x), the platform within 0.01 from
    3.52 s."""
    f = _real_run("iiwa", "joints", 5.0)
    g = f["truth"]
    assert g["t_conv"] <= 2 * 0.370 and g["final_abs"] <= 5 * 3.41e-5, g
    assert f["chattering"] <= 3 * 11740 and math.isfinite(f["platform"]), f
    assert f["tilt"] < 0.05, f


@pytest.mark.slow
def test_the_tool_in_the_world_on_real_signals():
    """--task ee: the tool within 5 mm of its target in the odom frame from 2.370 s (bound
    3 s; ideal 2.26 s), chattering 5311 /s (ideal 2500: 3x)."""
    f = _real_run("paper", "ee", 8.0)
    assert f["ee"]["t_conv"] <= 3.0, f["ee"]
    assert f["chattering"] <= 3 * 2500, f
