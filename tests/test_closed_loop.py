"""sim + platform_controller + arm_controller as three processes, lockstep over DDS; where
only the physics is judged, the same run in-process (tests/loop.in_process, the DDS run's
bits: the determinism test checks it)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from loop import (
    BIG,
    by_stamp,
    held_up,
    in_process,
    paper_params,
    run_loop,
    start_controllers,
)
from sim_helpers import t_of

from mm_bringup import scenario
from mm_interfaces.msg import SlidingModeState


@pytest.mark.slow
def test_closed_loop_tracks_the_paper_references():
    """The paper scenario for 5 s, in-process: the DDS run is the same run bit for bit
    (:func:`test_lockstep_runs_are_deterministic`; the demo's runs are DDS runs of 2 and 8 s,
    tests/test_bag.py, tests/test_demo_ee.py)."""
    duration = 5.0
    arm_states, pf_states, _ = in_process(duration, wanted=("arm", "platform"))
    arm_last, pf_last = arm_states[-1], pf_states[-1]
    assert arm_last.status == SlidingModeState.STATUS_OK == pf_last.status
    e_arm = np.abs(np.array(arm_last.error))
    xe, ye, the = np.abs(np.array(pf_last.error))
    tail = [s for s in arm_states if t_of(s) >= duration - 1.0]
    e_tail = np.abs(np.array([s.error for s in tail])).max(axis=0)
    pf_tail = np.abs(np.array([s.error for s in pf_states if t_of(s) >= duration - 1.0]))
    print(f"arm |e| final {e_arm}, last second max {e_tail}; platform final "
          f"{(xe, ye, the)}, last second max {pf_tail.max(axis=0)}")
    # Bounds (README, "Closed loop in the simulator"): the NTSM has converged (offline: below
    # 1e-3 rad by 0.6 s) and holds every joint within 2e-3 rad over the last second despite
    # the base's motion; the platform, slowed by its 1.5 m/s / 3 rad/s / 3 m/s^2 limits, is
    # still converging (offline: about 4 s) and ends within 5 mm and 0.01 rad, shrinking.
    assert e_tail.max() < 2e-3
    assert max(xe, ye) < 5e-3 and the < 1e-2
    assert max(xe, ye, the) < pf_tail[: len(pf_tail) // 2].max()


#: The arm alone on a base that holds still (lockstep, 5 s, #23's measurements): time to
#: max |e| < 1e-3 rad and the final max |e|.
HOLDING = {"ntsm": (0.60, 7.9e-5), "linear": (0.71, 2.8e-5), "ctc": (0.83, 5.2e-5)}


@pytest.mark.slow
@pytest.mark.parametrize("law", list(HOLDING))
def test_on_the_moving_base_each_model_based_law_tracks_as_on_a_still_one(law):
    """The base on the paper's circle from its initial error: with the coupling feed-forward
    (the default, from /odom) each law reaches max |e| < 1e-3 within 1.2x of its
    base-holding time and ends within 2x of its base-holding error (measured: ntsm 0.604 s /
    7.9e-5, linear 0.441 s / 3.3e-5, ctc 0.686 s / 5.4e-5; without it 2.10 s, 2.17 s,
    never). In-process: the DDS run is the same run (the determinism test below)."""
    arm_states, _, _ = in_process(5.0, arm_law=law, wanted=("arm",))
    t = np.array([t_of(s) for s in arm_states])
    e = np.array([np.abs(s.error).max() for s in arm_states])
    above = np.flatnonzero(e >= 1e-3)
    t_conv = t[above[-1] + 1] if above.size else t[0]
    print(f"{law} on the moving base: t(max |e| < 1e-3) {t_conv:.3f} s, final {e[-1]:.3g}")
    assert t_conv <= 1.2 * HOLDING[law][0] and e[-1] <= 2.0 * HOLDING[law][1]
    assert {s.message for s in arm_states if t_of(s) > 0.0} == {""}   # fed forward throughout


@pytest.mark.slow
def test_lockstep_runs_are_deterministic(procs, probe, tmp_path):
    """Two runs of the same inputs give the same run bit for bit, and the in-process loop's
    (tests/loop.in_process: the physics tests that need no middleware run there), although
    the second publishes a state again whenever its answers take over 3 ms (the controllers
    answer those twice), and stops the sim and then the arm controller for 0.4 s each:
    longer than the controllers' state_timeout, so their watchdogs send safe outputs the sim
    must not take for answers. The controllers are the same processes in both runs (each run
    a sim of its own): they start over on its clock going back, as fresh ones would."""
    from harness import ProcessGroup

    controllers = start_controllers(procs, *paper_params()[:2])

    def stalls(sim, arm, joints, pf):   # both within the first 0.1 s of the run's 1 s
        held_up(probe, sim, 0.4)
        probe.spin(0.02)
        held_up(probe, arm, 0.4)

    runs, counts, outputs, logs = [], [], [], []
    for k, (retry, during) in enumerate(((0.01, None), (0.003, stalls))):
        group = ProcessGroup(tmp_path / f"run{k}")
        try:
            sim, arm, pf, joints = run_loop(group, probe, 1.0, during=during,
                                            sim_params={"lockstep_retry": retry},
                                            controllers=controllers)
            runs.append(by_stamp(list(joints)))
            outputs.append([{round(t_of(m), 6): (tuple(m.feedback), tuple(m.output))
                             for m in reversed(states)} for states in (arm, pf)])
            logs.append(sim.output())
            counts.append(re.search(r"\((.*)\) in [0-9.]+ s wall", sim.output()).group(1))
        finally:
            group.stop_all(at_once=True)
        probe.unsubscribe_all()
    a, b = runs
    _, _, local = in_process(1.0)   # the same run without processes or middleware
    assert len(local) == 1000 and all(a[t] == local[t] for t in local)
    print(f"lockstep: {counts}; first differing stamps: "
          f"{[t for t in sorted(a) if a[t] != b.get(t)][:5]}")
    if a != b:   # what each controller saw and answered first where the runs part
        for name, x, y in zip(("arm", "platform"), *outputs, strict=True):
            t = next((t for t in sorted(x) if x[t] != y.get(t)), None)
            print(f"{name}: first differing input/output at {t}: "
                  f"{x.get(t)} != {y.get(t)}; at 0: {x.get(0.0)} / {y.get(0.0)}")
        print("\n".join(logs))
    assert len(a) == 1001 and a.keys() == b.keys()
    assert a == b   # bit-identical positions and velocities at every step
    # The second run was held up: the step the sim stopped in and the next one are slow.
    assert int(re.search(r"(\d+) steps over", counts[1]).group(1)) >= 2, counts[1]


def test_lockstep_runs_with_the_stability_limits_are_deterministic(procs, probe, tmp_path):
    """stability.enabled: the envelope follows the joint state older than each odometry, so
    two runs (the same controllers, a sim each) are the same run bit for bit while the limits
    bind (the start from rest is a ramp inside the margins)."""
    from harness import ProcessGroup

    limits = {"stability.enabled": True}
    controllers = start_controllers(procs, *paper_params(platform=limits)[:2])
    runs, limited = [], []
    for k in range(2):
        group = ProcessGroup(tmp_path / f"run{k}")
        pf_states = probe.subscribe("/platform_controller/state", SlidingModeState, qos=BIG)
        try:
            *_, joints = run_loop(group, probe, 0.5, platform=limits,
                                  controllers=controllers)
            runs.append(by_stamp(list(joints)))
            limited.append(sum(1 for m in pf_states if m.status == 0 and m.saturated[0]
                               and abs(m.output[0]) < 1.49))
        finally:
            group.stop_all(at_once=True)
        probe.unsubscribe_all()
    a, b = runs
    assert len(a) == 501 and a == b
    assert limited[0] == limited[1] > 50


def iiwa_params(law: str, duration: float) -> tuple[dict, dict, dict]:
    """The worked example's (platform, arm, sim) parameters: sim robot iiwa, arm_controller on
    a Pinocchio model of the sim's URDF (from /robot_description), lockstep; the commands
    stamped for the DDS run that is compared bit for bit."""
    return scenario.stamped(scenario.platform_params(), scenario.iiwa_arm_params(law),
                            scenario.iiwa_sim_params(duration))


def test_over_dds_the_7_dof_loop_is_the_in_process_loop_bit_for_bit(procs, probe):
    """The worked example as three processes (the arm's Pinocchio model from the sim's
    /robot_description over DDS) for 0.5 s: every joint state the in-process loop's, bit for
    bit, so the 7-DOF tracking below is judged in-process."""
    duration = 0.5
    *_, joints = run_loop(procs, probe, duration, params=iiwa_params("ntsm", duration))
    dds = by_stamp(list(joints))
    *_, local = in_process(duration, params=iiwa_params("ntsm", duration))
    assert len(local) == 500 and len(dds) == 501
    parted = [t for t in sorted(local) if dds.get(t) != local[t]]
    assert not parted, (parted[:3], dds.get(parted[0]), local[parted[0]])


@pytest.mark.slow
@pytest.mark.parametrize(("law", "duration"), [("ntsm", 5.0), ("linear", 3.0)])
def test_a_7_dof_arm_on_the_base_tracks_its_sinusoids(law, duration):
    """In-process (the DDS run is the same run: the test above)."""
    arm_states, pf_states, _ = in_process(duration, params=iiwa_params(law, duration),
                                          wanted=("arm", "platform"))
    assert len(arm_states[-1].error) == 7
    e = np.abs(np.array([s.error for s in arm_states if t_of(s) >= 2.0]))
    print(f"{law}: 7-DOF arm max |e| after 2 s per joint {e.max(axis=0)}")
    assert e.max() < 1e-2   # every joint, from 0.3 rad at the start, while the base drives
    pf = np.abs(np.array([s.error for s in pf_states]))
    first, last = pf[0], pf[-1]
    assert np.linalg.norm(last[:2]) < 0.2 * np.linalg.norm(first[:2]) + 1e-3
    if duration >= 5.0:   # converged, as the paper robot's base (5 mm, 0.01 rad at 5 s)
        assert max(last[:2]) < 5e-3 and last[2] < 1e-2
