"""#37 "Done when": the vendor-style robot (tests/vendor_robot.py) closed in lockstep, 10 s,
only its wheel and arm joints named: the platform on a circle (smc, v_max 1, omega_max 1.5),
the arm holding its zero pose (pinocchio, ntsm).

The three processes over DDS give the in-process loop's run bit for bit (the first test: the
sim's states, both controllers' commands, every step of a second, the URDF reaching both
controllers over the wire); the 10-s runs are then run in-process, where the same run costs
no process starts and no middleware."""

from __future__ import annotations

import math

import numpy as np
import pytest
import vendor_robot as vr
from geometry_msgs.msg import TwistStamped
from inprocess import closed_loop
from loop import BIG, by_stamp, ok, run_loop
from sensor_msgs.msg import JointState
from sim_helpers import t_of

from mm_interfaces.msg import SlidingModeState

pytestmark = pytest.mark.slow

#: What the DDS run and the in-process run must agree on, every step: the sim's states, the
#: base commands, the efforts.
STREAMS = {"/joint_states": JointState, "/cmd_vel": TwistStamped,
           "/effort_controller/commands": JointState}


def streams(messages: dict) -> dict:
    """Each stream by stamp: joint positions and velocities, the base command, the efforts."""
    def values(topic: str, m) -> tuple:
        if topic == "/cmd_vel":
            return (m.twist.linear.x, m.twist.angular.z)
        if topic == "/joint_states":
            return by_stamp([m])[round(t_of(m), 6)]
        return tuple(m.effort)

    out = {}
    for topic, msgs in messages.items():
        seen: dict[float, tuple] = {}
        for m in msgs:
            seen.setdefault(round(t_of(m), 6), values(topic, m))
        out[topic] = seen
    return out


def in_process(urdf, rate: float, duration: float, start: float = 0.0,
               with_streams: bool = True) -> tuple[dict, dict]:
    """The run in-process: its figures (the base's largest tilt, the platform's final max
    |e| and when it came within 0.05 for good, the arm's max |e| after 2 s, each arm joint's
    saturated share) and its streams (:func:`streams`; ``with_streams`` false: none, not
    kept nor decoded, 30000 messages fewer in a 10-s run)."""
    topics = ("/arm_controller/state", "/platform_controller/state",
              *(STREAMS if with_streams else ()))
    pf_params, arm_params, sim_params = vr.circle_params(urdf, rate, duration, start)
    with closed_loop(sim_params, pf_params, arm_params, duration, keep=topics,
                     describe=("platform", "arm")) as (sim, _, _, loop):
        tilt = sim.node.world.max_tilt[0]
        kept = {t: loop.decoded(t, STREAMS.get(t, SlidingModeState)) for t in topics}
    arm_ok, pf_ok = ok(kept["/arm_controller/state"]), ok(kept["/platform_controller/state"])
    late = [s for s in arm_ok if t_of(s) >= 2.0]
    sat = np.array([s.saturated for s in arm_ok], dtype=float).mean(axis=0)
    converged = next((t_of(s) for s in pf_ok if max(abs(e) for e in s.error) < 0.05
                      and all(max(abs(e) for e in r.error) < 0.05 for r in pf_ok
                              if t_of(r) >= t_of(s))), math.inf)
    figures = {"tilt": tilt, "platform_final": max(abs(e) for e in pf_ok[-1].error),
               "platform_converged": converged,
               "arm_after_2s": max((max(abs(e) for e in s.error) for s in late),
                                   default=math.nan),
               "saturated": dict(zip(vr.ARM, sat.round(4).tolist(), strict=True))}
    print(figures)
    return figures, streams({t: kept[t] for t in STREAMS if t in kept})


def test_over_dds_the_vendor_robots_loop_is_the_in_process_loop_bit_for_bit(procs, probe,
                                                                            vendor):
    """The sim and both controllers as processes (the URDF to both over /robot_description,
    the wheels' speeds to the platform's S9 in /joint_states) for 1 s at rate 1: every state,
    base command and effort the in-process loop's, bit for bit."""
    duration = 1.0
    got = {t: probe.subscribe(t, m, qos=BIG) for t, m in STREAMS.items()
           if t != "/joint_states"}   # (run_loop records the states)
    *_, got["/joint_states"] = run_loop(procs, probe, duration, recorded=tuple(got),
                                        params=vr.circle_params(vendor, 1.0, duration))
    probe.wait_until(lambda: all(m and t_of(m[-1]) >= duration - 1e-3 for m in got.values()),
                     30.0, "the last step's messages")
    dds = streams(got)
    _, local = in_process(vendor, 1.0, duration)
    for topic, seen in local.items():
        assert len(seen) == 1000, topic   # every step (the final state, t = 1, comes after)
        parted = [t for t in sorted(seen) if dds[topic].get(t) != seen[t]]
        assert not parted, (topic, parted[:3], dds[topic].get(parted[0]), seen[parted[0]])


@pytest.mark.parametrize(("rate", "start"), [(0.5, 0.0), (0.5, 1e-9), (1.0, 0.0)])
def test_the_vendor_robot_drives_its_circle_with_its_arm_held(vendor, rate, start):
    """(a) the circle v_r = omega_r = 0.5 (also with the start perturbed by 1e-9 m: the
    margin rule) and (b) the paper's v_r = omega_r = 1 from the initial error (0.3, 0, 0.3).
    Nothing of the driver named, the arm on its defaults (its feed-forward from odometry).
    Measured: largest tilt 0.0036 / 0.0039 rad, the arm's max |e| after 2 s 3.3e-3 / 9.5e-4
    rad, the shoulder pan saturated 1.6 % / 0.4 % of the steps (the others never), the
    platform's max |e| at the end 0.0057 / 0.021 (within 0.05 for good from 5.66 s /
    3.63 s); the perturbed start 3.3e-3 rad, 1.6 %, 0.0058."""
    f, _ = in_process(vendor, rate, 10.0, start, with_streams=False)
    assert f["tilt"] < 0.05
    assert f["arm_after_2s"] < 1e-2
    assert max(f["saturated"].values()) < 0.05
    assert f["platform_final"] < 0.05
    assert f["platform_converged"] < 8.0
