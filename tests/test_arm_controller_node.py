"""arm_controller's node logic in-process (no DDS): commands equal the core's for the same
state, bad input gets the safe effort, parameters, trajectories, the watchdog, time resets.
Each message goes through the node's own subscription callback (its wire decode path) and the
node's outputs are captured (:class:`inprocess.TestableNode`)."""

from __future__ import annotations

import numpy as np
import pytest
from inprocess import TestableNode
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from mm_interfaces.msg import SlidingModeState
from smc_arm_controller.laws import make_law
from smc_arm_controller.node import ArmControllerNode
from smc_arm_controller.reference import PaperReference

JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
CMD = "/effort_controller/commands"


def joint_state(t: float, names, q, dq) -> JointState:
    m = JointState(name=list(names), position=[float(v) for v in q],
                   velocity=[float(v) for v in dq], effort=[0.0] * len(names))
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    return m


class Arm:
    """An in-process arm_controller: ``send`` a JointState (or bytes), read its outputs."""

    def __init__(self, node: TestableNode) -> None:
        self.n = node

    @property
    def cmds(self) -> list[np.ndarray]:
        return [np.array(m.data) for m in self.n.decoded(CMD, Float64MultiArray)]

    @property
    def states(self) -> list[SlidingModeState]:
        return self.n.decoded("/arm_controller/state", SlidingModeState)

    def send(self, msg) -> np.ndarray:
        before = len(self.n.out[CMD])
        self.n.feed("/joint_states", msg)
        assert len(self.n.out[CMD]) == before + 1, "one command per state"
        return self.cmds[-1]


@pytest.fixture
def arm(make_node):
    # These states come seconds apart: with the default rejoin.gap each would start a blend
    # back to the reference (tested in test_rejoin.py and below), not the law's own command.
    def start(**params) -> Arm:
        return Arm(make_node(ArmControllerNode, **{"reference.type": "paper",
                                                   "rejoin.gap": 0.0, **params}))
    return start


@pytest.mark.parametrize("law", ["ntsm", "paper", "ctc"])
def test_command_equals_core_for_same_state(arm, law):
    a = arm(law=law)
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
        got = a.send(joint_state(t, names, pos, vel))
        expected = core.compute(q, dq, *ref.sample(t - t0)).tau
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
        assert len(a.states) == k + 1
    st = a.states[-1]
    assert st.law == law and list(st.axis_names) == JOINTS
    assert st.status == SlidingModeState.STATUS_OK
    np.testing.assert_allclose(st.output, got)
    assert st.header.stamp.sec == int(t0 + 1.0)


def test_invalid_state_gets_safe_effort_and_parameters_are_validated(arm):
    a = arm(law="ntsm", safe_effort="gravity")
    from smc_arm_controller.model import ArmModel

    q = np.array([0.1, 0.5, -0.2])
    a.send(joint_state(1.0, JOINTS, q, [0, 0, 0]))
    # NaN position: the gravity torque of the last valid state, flagged in ~/state.
    got = a.send(joint_state(1.001, JOINTS, [np.nan, 0, 0], [0, 0, 0]))
    np.testing.assert_allclose(got, ArmModel().g(q), atol=1e-12)
    assert a.states[-1].status == SlidingModeState.STATUS_INVALID_INPUT
    assert a.n.log.count("input rejected", "warning") == 1
    # Missing joint.
    got = a.send(joint_state(1.002, JOINTS[:2], [0, 0], [0, 0]))
    np.testing.assert_allclose(got, ArmModel().g(q), atol=1e-12)

    law = a.n.node.law
    res = a.n.set(**{"ntsm.p": 4})
    assert not res.successful and "odd" in res.reason
    res = a.n.set(**{"ntsm.p": 7})
    assert not res.successful and "1 < p/q < 2" in res.reason
    res = a.n.set(law="fuzzy")
    assert not res.successful
    assert a.n.node.law is law   # rejected changes installed nothing
    res = a.n.set(**{"ntsm.K": [80.0, 80.0, 80.0]})
    assert res.successful
    assert list(a.n.node.get_parameter("ntsm.K").value) == [80.0, 80.0, 80.0]
    assert a.n.node.law is not law
    q2, dq2 = np.array([0.3, -0.2, 0.1]), np.array([0.2, 0.1, 0.0])
    got = a.send(joint_state(1.5, JOINTS, q2, dq2))
    expected = make_law("ntsm", K=[80.0] * 3).compute(q2, dq2, *PaperReference().sample(0.5)).tau
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_undecodable_bytes_get_the_safe_effort(arm):
    from rclpy.serialization import serialize_message

    from smc_arm_controller.model import ArmModel

    a = arm(law="ntsm", safe_effort="gravity")
    q = np.array([0.4, -0.3, 0.2])
    a.send(joint_state(1.0, JOINTS, q, [0, 0, 0]))
    valid = serialize_message(joint_state(1.1, JOINTS, q, [0, 0, 0]))
    for garbage in (valid[:-30], valid[:4] + b"\xff" * (len(valid) - 4), b"\x01"):
        got = a.send(garbage)
        np.testing.assert_allclose(got, ArmModel().g(q), atol=1e-12)
        assert a.states[-1].status == SlidingModeState.STATUS_INVALID_INPUT
        assert "JointState" in a.states[-1].message
    # and a valid message after them is controlled again
    got = a.send(joint_state(1.2, JOINTS, q, [0, 0, 0]))
    assert not np.allclose(got, ArmModel().g(q))


def test_joint_trajectory_replaces_the_reference(arm):
    a = arm(law="ctc")
    q0 = np.array([0.0, 0.0, 0.0])
    a.send(joint_state(10.0, JOINTS, q0, [0, 0, 0]))
    traj = JointTrajectory(joint_names=["arm_joint_2", "arm_joint_1", "arm_joint_3"])
    pt = JointTrajectoryPoint(positions=[0.4, 0.2, -0.6])
    pt.time_from_start.sec = 2
    traj.points = [pt]
    traj.header.stamp.sec = 10
    a.n.feed("/arm_controller/joint_trajectory", traj)
    # After the trajectory's end the desired position is its last point (in joints order).
    a.send(joint_state(13.0, JOINTS, q0, q0))
    np.testing.assert_allclose(a.states[-1].reference, [0.2, 0.4, -0.6])
    np.testing.assert_allclose(a.states[-1].error, [-0.2, -0.4, 0.6])


def test_watchdog_sends_gravity_compensation_and_resumes(arm):
    from smc_arm_controller.model import ArmModel

    a = arm(law="ntsm", state_timeout=0.2, safe_effort="gravity")
    q = np.array([0.2, 0.6, -0.3])
    a.send(joint_state(1.0, JOINTS, q, [0, 0, 0]))
    a.n.watchdog(after=0.15)
    assert a.states[-1].status == SlidingModeState.STATUS_OK   # not stale yet
    a.n.watchdog(after=0.1)
    assert a.states[-1].status == SlidingModeState.STATUS_WATCHDOG
    np.testing.assert_allclose(a.cmds[-1], ArmModel().g(q), atol=1e-12)
    assert a.n.log.count("watchdog tripped", "warning") == 1
    got = a.send(joint_state(1.1, JOINTS, q, [0, 0, 0]))
    expected = make_law("ntsm").compute(q, np.zeros(3), *PaperReference().sample(0.1)).tau
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert a.n.log.count("control resumed", "info") == 1


def test_runtime_gain_change_keeps_the_integrator_and_takes_effect_next_step(arm):
    a = arm(law="linear", **{"reference.type": "setpoint",
                                                   "reference.setpoint": [0.2, 0.4, -0.1]})
    core = make_law("linear")
    q, dq = np.array([0.5, 0.1, 0.3]), np.array([0.1, -0.2, 0.0])
    q_d = np.array([0.2, 0.4, -0.1])
    msgs = [joint_state(5.0 + 1e-3 * k, JOINTS, q, dq) for k in range(40)]
    secs = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs]
    got, expected = [], []
    for k, msg in enumerate(msgs):
        if k == 20:
            res = a.n.set(**{"linear.k1": [40.0, 40.0, 40.0]})
            assert res.successful, res.reason
            new = make_law("linear", k1=[40.0, 40.0, 40.0])
            new.continue_from(core)
            core = new
        got.append(a.send(msg))
        dt = secs[k] - secs[k - 1] if k else 1e-3
        expected.append(core.compute(q, dq, q_d, np.zeros(3), np.zeros(3), dt).tau)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    assert not np.allclose(got[20], got[19])   # the new gain acts at the next step
    assert np.any(core.w != 0)                 # ... with 20 steps of integrator carried over


def test_time_going_backwards_restarts_the_reference_and_the_law(arm):
    """A sim reset or a bag replay: the stamps jump back, the controller restarts its
    reference time and its law state (the super-twisting integrator) and says so."""
    a = arm(law="linear")
    ref = PaperReference()
    q, dq = np.array([0.3, 0.2, 0.1]), np.array([0.1, 0.0, -0.1])
    for k in range(20):
        a.send(joint_state(100.0 + 1e-3 * k, JOINTS, q, dq))
    got = a.send(joint_state(1.0, JOINTS, q, dq))
    fresh = make_law("linear").compute(q, dq, *ref.sample(0.0), 1e-3).tau
    np.testing.assert_allclose(got, fresh, rtol=1e-9, atol=1e-9)
    assert a.n.log.count("input time went backwards (100.019 -> 1.000 s)", "warning") == 1
    later = a.send(joint_state(1.5, JOINTS, q, dq))
    law = make_law("linear")
    law.compute(q, dq, *ref.sample(0.0), 1e-3)
    np.testing.assert_allclose(later, law.compute(q, dq, *ref.sample(0.5), 0.5).tau,
                               rtol=1e-9, atol=1e-9)


def test_a_first_stamp_zero_is_time_zero_not_a_reset(arm):
    """A simulator's first state is stamped t = 0 (one time base: zero is a time like any
    other, not "unset"); t = 1 ms, 2 ms follow without a restart or a warning."""
    a = arm(law="ctc")
    ref = PaperReference()
    q, dq = np.array([0.3, 0.2, 0.1]), np.zeros(3)
    for t in (0.0, 0.001, 0.002):
        got = a.send(joint_state(t, JOINTS, q, dq))
    np.testing.assert_allclose(got, make_law("ctc").compute(q, dq, *ref.sample(0.002)).tau,
                               rtol=1e-9, atol=1e-9)
    assert a.n.log.count("went backwards") == 0
