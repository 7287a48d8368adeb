"""The arm on the moving base, closed in the simulator (in-process lockstep, the PyBullet
robot): the coupling feed-forward against the fixed-base model, on the paper's arm and the
7-DOF iiwa (#23's checks)."""

from __future__ import annotations

import numpy as np
import pytest
from inprocess import closed_loop

from mm_bringup import scenario
from mm_interfaces.msg import SlidingModeState

STATE = "/arm_controller/state"


def states_of_run(arm_params: dict, duration: float, robot: str = "paper",
                  withhold: tuple[str, ...] = (), stability: bool = True
                  ) -> list[SlidingModeState]:
    """Sim, platform (the paper's circle) and arm in lockstep for ``duration``: every
    ``~/state`` of the arm. ``withhold``: topics that never reach the arm; ``stability``:
    the platform's stability limits (off: the law's own limits only, the hardest path)."""
    sim_params = scenario.iiwa_sim_params if robot == "iiwa" else scenario.sim_params
    # the platform's stability margins from the sim's URDF, as /robot_description gives
    # them (without it the platform keeps to its 1 m/s^2 fallback: a gentler path)
    describe = (("platform",) if stability else ()) + (("arm",) if robot == "iiwa" else ())
    with closed_loop(sim_params(duration),
                     scenario.platform_params(**{"stability.enabled": stability}), arm_params,
                     duration, keep=(STATE,), describe=describe,
                     withhold=withhold) as (_, _, _, loop):
        return loop.decoded(STATE, SlidingModeState)


def run(arm_params: dict, duration: float, robot: str = "paper", stability: bool = True
        ) -> tuple[np.ndarray, ...]:
    """:func:`states_of_run`'s OK states: their times, max |e| and commands."""
    ok = [s for s in states_of_run(arm_params, duration, robot, stability=stability)
          if s.status == SlidingModeState.STATUS_OK]
    t = np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in ok])
    return t, np.array([np.abs(s.error).max() for s in ok]), np.array([s.output for s in ok])


def test_the_feedforward_alone_holds_the_arm_while_the_base_drives():
    """ctc with its feedback gains at (nearly) zero: only the model acts. The base drives the
    paper's circle from its initial error (hard turns at 2-3 rad/s). With the coupling the
    joints stay within 0.029 rad of the pose in 3 s (measured); without it the arm is flung
    6.6 rad away."""
    hold = {"law": "ctc", "reference.type": "setpoint", "reference.setpoint": [1.0, 0.9, 0.4],
            "ctc.kp": [0.0], "ctc.kd": [1e-6]}
    _, with_ff, _ = run(hold, 3.0)
    _, without, _ = run({**hold, "base_motion.source": "off"}, 3.0)
    print(f"hold: max |q - q0| with the feed-forward {with_ff.max():.3g}, without "
          f"{without.max():.3g} rad")
    bound = 0.1
    assert with_ff.max() < bound and without.max() > 10 * bound


@pytest.mark.parametrize("law", ["ntsm", "linear", "ctc"])
def test_the_iiwa_on_its_circle_tracks_at_least_5x_closer_with_the_feedforward(law):
    """The base on its hardest path (the platform's law with its own limits only: turns of
    2-3 rad/s, omega stepping). Measured over 3 s (max |e| from 2 s on): ntsm 4.9e-5 vs
    2.1e-3, linear 2.4e-5 vs 2.3e-4, ctc 3.1e-4 vs 3.0e-2 rad. On the gentler path of the
    stability limits (the turn rate's change bounded) the fixed-base arm errs less: ntsm
    1.1e-4 vs 2.0e-3, linear 2.3e-4 vs 6.0e-4 (the driver's acceleration limits engaging
    leave a short blip the feed-forward, from odometry differences, meets a step late), ctc
    3.9e-4 vs 2.9e-2."""
    t, on, _ = run(scenario.iiwa_arm_params(law), 3.0, "iiwa", stability=False)
    t_off, off, _ = run(scenario.iiwa_arm_params(law, **{"base_motion.source": "off"}), 3.0,
                        "iiwa", stability=False)
    late_on, late_off = on[t >= 2.0].max(), off[t_off >= 2.0].max()
    print(f"iiwa {law}: max |e| after 2 s {late_on:.3g} with, {late_off:.3g} without")
    assert late_off > 5 * late_on


def test_without_odometry_the_arm_is_the_fixed_base_arm_bit_for_bit():
    """The fallback is today's controller: base_motion odom with no /odom reaching the arm
    commands exactly what base_motion off commands."""
    params = scenario.arm_params("ntsm")
    _, _, off = run({**params, "base_motion.source": "off"}, 0.3)
    states = states_of_run(params, 0.3, withhold=("/odom",))   # the arm's /odom never arrives
    fallback = np.array([s.output for s in states if s.status == SlidingModeState.STATUS_OK])
    assert {s.message for s in states} == {"fixed-base model: no /odom yet"}
    assert fallback.shape == off.shape and np.array_equal(fallback, off)
