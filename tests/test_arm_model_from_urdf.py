"""arm_controller with its model from a URDF (model: pinocchio), in-process: from the
parameter or the /robot_description topic, the paper's arm and a 7-DOF one, and every bad
input named."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from inprocess import TestableNode, joint_state_view
from std_msgs.msg import Float64MultiArray, String

from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT
from mm_interfaces.msg import SlidingModeState
from smc_arm_controller.laws import make_law
from smc_arm_controller.node import ArmControllerNode
from smc_arm_controller.reference import PaperReference

CMD, STATE = "/effort_controller/commands", "/arm_controller/state"
JOINTS = list(PAPER_ROBOT.arm_joints)
IIWA_JOINTS = list(IIWA_ROBOT.arm_joints)


@pytest.fixture
def make(make_node):
    return functools.partial(make_node, ArmControllerNode)


def efforts(n: TestableNode) -> list[np.ndarray]:
    return [np.array(m.data) for m in n.decoded(CMD, Float64MultiArray)]


def step(n: TestableNode, t: float, names, q, dq) -> np.ndarray:
    n.node._on_state(joint_state_view(t, names, q, dq))
    return efforts(n)[-1]


def test_the_paper_arm_from_its_urdf_commands_what_table1_does(make, paper_urdf):
    by_urdf = make(model="pinocchio", robot_description=paper_urdf,
                   **{"reference.type": "paper"})
    by_table = make(**{"reference.type": "paper"})
    rng = np.random.default_rng(4)
    for k in range(5):
        q, dq = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        a = step(by_urdf, 1.0 + 0.01 * k, JOINTS, q, dq)
        b = step(by_table, 1.0 + 0.01 * k, JOINTS, q, dq)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    assert by_urdf.decoded(STATE, SlidingModeState)[-1].status == SlidingModeState.STATUS_OK


def test_the_model_comes_from_the_topic_when_the_parameter_is_empty(make, paper_urdf):
    n = make(model="pinocchio", **{"reference.type": "paper"})
    got = step(n, 1.0, JOINTS, [0.1, 0.2, 0.3], [0.0] * 3)
    np.testing.assert_array_equal(got, [0.0, 0.0, 0.0])   # no model yet: zero effort
    st = n.decoded(STATE, SlidingModeState)[-1]
    assert st.status == SlidingModeState.STATUS_INVALID_INPUT
    assert "waiting for the robot's URDF on /robot_description" in st.message
    n.feed("/robot_description", String(data=paper_urdf))
    assert n.log.count("model pinocchio: 3 joints, the URDF from /robot_description", "info") == 1
    q, dq = np.array([0.1, 0.2, 0.3]), np.array([0.2, 0.0, -0.1])
    got = step(n, 1.5, JOINTS, q, dq)   # the first state controlled: reference time 0
    expected = make_law("ntsm").compute(q, dq, *PaperReference().sample(0.0)).tau
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    # The same description again changes nothing; another one is refused, safe output.
    n.feed("/robot_description", String(data=paper_urdf))
    step(n, 1.6, JOINTS, q, dq)
    assert n.decoded(STATE, SlidingModeState)[-1].status == SlidingModeState.STATUS_OK
    n.feed("/robot_description", String(data=paper_urdf.replace("mm_smc_robot", "other")))
    assert n.log.count("/robot_description changed at run time", "error") == 1
    got = step(n, 1.7, JOINTS, q, dq)
    np.testing.assert_array_equal(got, [0.0, 0.0, 0.0])
    assert "changed at run time" in n.decoded(STATE, SlidingModeState)[-1].message


def test_an_unusable_description_on_the_topic_is_named_and_waits_for_a_good_one(make,
                                                                                 paper_urdf):
    n = make(model="pinocchio", law="paper")
    n.feed("/robot_description", String(data="<robot name='x'><link"))
    assert n.log.count("/robot_description unusable: the URDF does not load", "error") == 1
    n.feed("/robot_description", String(data=paper_urdf))
    got = step(n, 1.0, JOINTS, [0.1, 0.2, 0.3], [0.0] * 3)
    assert np.any(got != 0.0)


def test_a_7_dof_arm_with_the_urdfs_effort_limits(make, iiwa_urdf):
    n = make(model="pinocchio", robot_description=iiwa_urdf, joints=IIWA_JOINTS, law="ntsm")
    np.testing.assert_array_equal(n.node.law.torque_limits, [300.0] * 7)
    q = np.linspace(-0.5, 0.5, 7)
    first = step(n, 1.0, IIWA_JOINTS, q, np.zeros(7))   # hold: gravity, and no error
    np.testing.assert_allclose(first, n.node.model.g(q), atol=1e-6)
    got = step(n, 1.001, IIWA_JOINTS, q + 0.1, np.zeros(7))
    assert got.shape == (7,) and np.all(np.isfinite(got)) and np.all(np.abs(got) <= 300.0)
    st = n.decoded(STATE, SlidingModeState)[-1]
    assert list(st.sliding_names) == [f"s{i}" for i in range(1, 8)]
    assert n.set(**{"ntsm.K": [10.0, 20.0]}).reason == ("ntsm.K has 2 values for 7 joints "
                                                         "(give 1 or 7)")


@pytest.mark.parametrize(("params", "text"), [
    ({"robot_description": "<robot"}, "robot_description: the URDF does not load"),
    ({"joints": ["arm_joint_1", "nosuch"]}, "robot_description: joints not in the URDF: nosuch"),
    ({"law": "paper", "joints": IIWA_JOINTS, "iiwa": True}, "law paper is the 3-DOF arm's"),
    ({"torque_limits": [100.0, 100.0], "joints": IIWA_JOINTS, "iiwa": True},
     "torque_limits has 2 values for 7 joints"),
    ({"reference.type": "paper", "joints": IIWA_JOINTS, "iiwa": True},
     "reference.type paper is the paper's 3-joint q_d"),
])
def test_bad_model_input_is_one_line_at_start(params, text, paper_urdf, iiwa_urdf):
    params = dict(params)
    urdf = iiwa_urdf if params.pop("iiwa", False) else paper_urdf
    params = {"model": "pinocchio", "robot_description": urdf, **params}
    with pytest.raises(ValueError) as exc:
        TestableNode(ArmControllerNode, params)
    assert text in str(exc.value) and "\n" not in str(exc.value)


def test_table1_is_the_3_joint_arm():
    with pytest.raises(ValueError, match="model table1 is the paper's 3-joint arm"):
        TestableNode(ArmControllerNode, {"joints": IIWA_JOINTS})


def test_over_dds_the_model_comes_from_a_latched_robot_description(procs, probe, paper_urdf):
    """robot_state_publisher's way: /robot_description published once, transient local,
    before the controller starts; the controller (no robot_description parameter) gets it
    and controls."""
    from sensor_msgs.msg import JointState

    from smc_ros.qos import DESCRIPTION

    desc = probe.publisher("/robot_description", String, qos=DESCRIPTION)
    desc.publish(String(data=paper_urdf))
    cmds = probe.subscribe(CMD, Float64MultiArray)
    arm = procs.start("smc_arm_controller", "arm_controller",
                      params={"model": "pinocchio", "safe_effort": "zero"})
    probe.wait_until(lambda: "model pinocchio: 3 joints, the URDF from /robot_description"
                     in arm.output(), 30.0, "the model from the topic")
    pub = probe.publisher("/joint_states", JointState)
    probe.wait_for_subscribers("/joint_states", timeout=30.0)
    probe.wait_for_output_match(arm, [CMD])
    state = JointState(name=JOINTS, position=[0.0, 0.5, 0.3], velocity=[0.0] * 3)
    state.header.stamp.sec = 1

    def controlled() -> bool:
        pub.publish(state)
        probe.spin(0.05)
        return any(abs(c.data[1]) > 1.0 for c in cmds)   # gravity on joint 2, held

    probe.wait_until(controlled, 20.0, "a command from the URDF's model")
    assert arm.alive(), arm.output()
