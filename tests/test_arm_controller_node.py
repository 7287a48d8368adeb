"""arm_controller as a process over real DDS: its commands equal the core's for the same state."""

from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from mm_interfaces.msg import SlidingModeState
from smc_arm_controller.laws import make_law
from smc_arm_controller.reference import PaperReference

JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
CMD = "/effort_controller/commands"


def joint_state(t: float, names, q, dq) -> JointState:
    m = JointState(name=list(names), position=[float(v) for v in q],
                   velocity=[float(v) for v in dq], effort=[0.0] * len(names))
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    return m


@pytest.fixture
def arm(procs, probe):
    def start(**params):
        # A long state_timeout: a slow exchange must not let a watchdog command in first.
        proc = procs.start("smc_arm_controller", "arm_controller",
                           params={"state_timeout": 60.0, "reference.type": "paper",
                                   **params})
        cmds = probe.subscribe(CMD, Float64MultiArray)
        states = probe.subscribe("/arm_controller/state", SlidingModeState)
        pub = probe.publisher("/joint_states", JointState)
        probe.wait_for_subscribers("/joint_states", timeout=30.0)
        probe.wait_for_publishers(CMD, timeout=30.0)
        probe.wait_for_publishers("/arm_controller/state", timeout=30.0)
        probe.wait_for_output_match(proc, [CMD, "/arm_controller/state"])
        return proc, pub, cmds, states
    return start


def exchange(probe, pub, cmds, msg, timeout=10.0):
    n = len(cmds)
    pub.publish(msg)
    probe.wait_for_messages(CMD, n + 1, timeout)
    return np.array(cmds[n].data)


@pytest.mark.parametrize("law", ["ntsm", "paper", "ctc"])
def test_command_equals_core_for_same_state(arm, probe, law):
    proc, pub, cmds, states = arm(law=law)
    rng = np.random.default_rng(3)
    ref = PaperReference()
    core = make_law(law)
    t0 = 100.0
    # Extra joints (wheels) and a shuffled order are handled by name.
    names = ["wheel_left", "arm_joint_3", "arm_joint_1", "wheel_right", "arm_joint_2"]
    for k, t in enumerate([t0, t0 + 0.25, t0 + 1.0]):
        q, dq = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        order = [JOINTS.index(n) if n in JOINTS else None for n in names]
        pos = [q[i] if i is not None else 9.0 for i in order]
        vel = [dq[i] if i is not None else -9.0 for i in order]
        got = exchange(probe, pub, cmds, joint_state(t, names, pos, vel))
        expected = core.compute(q, dq, *ref.sample(t - t0)).tau
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
        probe.wait_for_messages("/arm_controller/state", k + 1)
    st = states[-1]
    assert st.law == law and list(st.axis_names) == JOINTS
    assert st.status == SlidingModeState.STATUS_OK
    np.testing.assert_allclose(st.output, got)
    assert st.header.stamp.sec == int(t0 + 1.0)
    assert proc.alive()


def test_invalid_state_gets_safe_effort_and_parameters_are_validated(arm, probe):
    proc, pub, cmds, states = arm(law="ntsm", safe_effort="gravity")
    from smc_arm_controller.model import ArmModel

    q = np.array([0.1, 0.5, -0.2])
    exchange(probe, pub, cmds, joint_state(1.0, JOINTS, q, [0, 0, 0]))
    # NaN position: the gravity torque of the last valid state, flagged in ~/state.
    got = exchange(probe, pub, cmds, joint_state(1.001, JOINTS, [np.nan, 0, 0], [0, 0, 0]))
    np.testing.assert_allclose(got, ArmModel().g(q), atol=1e-12)
    probe.wait_until(lambda: any(s.status == SlidingModeState.STATUS_INVALID_INPUT
                                 for s in states), 10.0, "invalid-input state")
    # Missing joint.
    got = exchange(probe, pub, cmds, joint_state(1.002, JOINTS[:2], [0, 0], [0, 0]))
    np.testing.assert_allclose(got, ArmModel().g(q), atol=1e-12)

    res = probe.set_parameters("/arm_controller", {"ntsm.p": 4})
    assert not res[0].successful and "odd" in res[0].reason
    res = probe.set_parameters("/arm_controller", {"ntsm.p": 7})
    assert not res[0].successful and "1 < p/q < 2" in res[0].reason
    res = probe.set_parameters("/arm_controller", {"law": "fuzzy"})
    assert not res[0].successful
    res = probe.set_parameters("/arm_controller", {"ntsm.K": [80.0, 80.0, 80.0]})
    assert res[0].successful
    assert probe.get_parameters("/arm_controller", ["ntsm.K"])[0] == [80.0, 80.0, 80.0]
    q2, dq2 = np.array([0.3, -0.2, 0.1]), np.array([0.2, 0.1, 0.0])
    got = exchange(probe, pub, cmds, joint_state(1.5, JOINTS, q2, dq2))
    expected = make_law("ntsm", K=[80.0] * 3).compute(q2, dq2, *PaperReference().sample(0.5)).tau
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert proc.alive()


def test_undecodable_bytes_get_the_safe_effort(arm, probe):
    from rclpy.serialization import serialize_message

    from smc_arm_controller.model import ArmModel

    proc, pub, cmds, states = arm(law="ntsm", safe_effort="gravity")
    q = np.array([0.4, -0.3, 0.2])
    exchange(probe, pub, cmds, joint_state(1.0, JOINTS, q, [0, 0, 0]))
    valid = serialize_message(joint_state(1.1, JOINTS, q, [0, 0, 0]))
    for garbage in (valid[:-30], valid[:4] + b"\xff" * (len(valid) - 4), b"\x01"):
        got = exchange(probe, pub, cmds, garbage)
        np.testing.assert_allclose(got, ArmModel().g(q), atol=1e-12)
        probe.wait_until(lambda: states[-1].status == SlidingModeState.STATUS_INVALID_INPUT,
                         10.0, "an invalid-input state")
        assert "JointState" in states[-1].message
    # and a valid message after them is controlled again
    got = exchange(probe, pub, cmds, joint_state(1.2, JOINTS, q, [0, 0, 0]))
    assert not np.allclose(got, ArmModel().g(q))
    assert proc.alive()


def test_joint_trajectory_replaces_the_reference(arm, probe):
    _proc, pub, cmds, states = arm(law="ctc")
    q0 = np.array([0.0, 0.0, 0.0])
    exchange(probe, pub, cmds, joint_state(10.0, JOINTS, q0, [0, 0, 0]))
    traj = JointTrajectory(joint_names=["arm_joint_2", "arm_joint_1", "arm_joint_3"])
    pt = JointTrajectoryPoint(positions=[0.4, 0.2, -0.6])
    pt.time_from_start.sec = 2
    traj.points = [pt]
    traj.header.stamp.sec = 10
    tpub = probe.publisher("/arm_controller/joint_trajectory", JointTrajectory)
    probe.wait_for_subscribers("/arm_controller/joint_trajectory")
    tpub.publish(traj)
    # After the trajectory's end the desired position is its last point (in joints order).
    probe.wait_until(lambda: (exchange(probe, pub, cmds, joint_state(13.0, JOINTS, q0, q0))
                              is not None and
                              np.allclose(states[-1].reference, [0.2, 0.4, -0.6])),
                     10.0, "trajectory reference in ~/state")
    np.testing.assert_allclose(states[-1].error, [-0.2, -0.4, 0.6])


def test_watchdog_sends_gravity_compensation_and_resumes(arm, probe):
    from smc_arm_controller.model import ArmModel

    _, pub, cmds, states = arm(law="ntsm", state_timeout=0.2, safe_effort="gravity")
    q = np.array([0.2, 0.6, -0.3])
    exchange(probe, pub, cmds, joint_state(1.0, JOINTS, q, [0, 0, 0]))
    probe.wait_until(lambda: any(s.status == SlidingModeState.STATUS_WATCHDOG for s in states),
                     10.0, "watchdog state")
    np.testing.assert_allclose(cmds[-1].data, ArmModel().g(q), atol=1e-12)
    n = len(cmds)
    pub.publish(joint_state(1.1, JOINTS, q, [0, 0, 0]))
    expected = make_law("ntsm").compute(q, np.zeros(3), *PaperReference().sample(0.1)).tau
    # Watchdog commands may still arrive before the answer; the answer must come.
    probe.wait_until(lambda: any(np.allclose(c.data, expected, rtol=1e-9) for c in cmds[n:]),
                     10.0, "the control law's answer after the watchdog")


def test_runtime_gain_change_keeps_the_integrator_and_takes_effect_next_step(arm, probe):
    proc, pub, cmds, states = arm(law="linear", **{"reference.type": "setpoint",
                                                   "reference.setpoint": [0.2, 0.4, -0.1]})
    core = make_law("linear")
    q, dq = np.array([0.5, 0.1, 0.3]), np.array([0.1, -0.2, 0.0])
    q_d = np.array([0.2, 0.4, -0.1])
    msgs = [joint_state(5.0 + 1e-3 * k, JOINTS, q, dq) for k in range(40)]
    secs = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs]
    got, expected = [], []
    for k, msg in enumerate(msgs):
        if k == 20:
            res = probe.set_parameters("/arm_controller", {"linear.k1": [40.0, 40.0, 40.0]})
            assert res[0].successful, res[0].reason
            new = make_law("linear", k1=[40.0, 40.0, 40.0])
            new.continue_from(core)
            core = new
        got.append(exchange(probe, pub, cmds, msg))
        dt = secs[k] - secs[k - 1] if k else 1e-3
        expected.append(core.compute(q, dq, q_d, np.zeros(3), np.zeros(3), dt).tau)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    assert not np.allclose(got[20], got[19])   # the new gain acts at the next step
    assert np.any(core.w != 0)                 # ... with 20 steps of integrator carried over
    assert proc.alive()


def test_time_going_backwards_restarts_the_reference_and_the_law(arm, probe):
    """A sim reset or a bag replay: the stamps jump back, the controller restarts its
    reference time and its law state (the super-twisting integrator) and says so."""
    proc, pub, cmds, states = arm(law="linear")
    ref = PaperReference()
    q, dq = np.array([0.3, 0.2, 0.1]), np.array([0.1, 0.0, -0.1])
    for k in range(20):
        exchange(probe, pub, cmds, joint_state(100.0 + 1e-3 * k, JOINTS, q, dq))
    got = exchange(probe, pub, cmds, joint_state(1.0, JOINTS, q, dq))
    fresh = make_law("linear").compute(q, dq, *ref.sample(0.0), 1e-3).tau
    np.testing.assert_allclose(got, fresh, rtol=1e-9, atol=1e-9)
    probe.wait_until(lambda: "input time went backwards (100.019 -> 1.000 s)" in proc.output(),
                     10.0, "the warning")
    later = exchange(probe, pub, cmds, joint_state(1.5, JOINTS, q, dq))
    law = make_law("linear")
    law.compute(q, dq, *ref.sample(0.0), 1e-3)
    np.testing.assert_allclose(later, law.compute(q, dq, *ref.sample(0.5), 0.5).tau,
                               rtol=1e-9, atol=1e-9)


def test_a_first_stamp_zero_is_time_zero_not_a_reset(arm, probe):
    """A simulator's first state is stamped t = 0 (one time base: zero is a time like any
    other, not "unset"); t = 1 ms, 2 ms follow without a restart or a warning."""
    proc, pub, cmds, states = arm(law="ctc")
    ref = PaperReference()
    q, dq = np.array([0.3, 0.2, 0.1]), np.zeros(3)
    for t in (0.0, 0.001, 0.002):
        got = exchange(probe, pub, cmds, joint_state(t, JOINTS, q, dq))
    np.testing.assert_allclose(got, make_law("ctc").compute(q, dq, *ref.sample(0.002)).tau,
                               rtol=1e-9, atol=1e-9)
    assert "went backwards" not in proc.output()
