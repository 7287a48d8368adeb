"""Controller node logic in-process (no DDS): defaults, time resets, the watchdog's output,
parameters at start and at run time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist, TwistStamped
from inprocess import TestableNode, joint_state_view, odom_view
from std_msgs.msg import Float64MultiArray

from mm_interfaces.msg import SlidingModeState
from smc_arm_controller.model import ArmModel
from smc_arm_controller.node import ArmControllerNode
from smc_platform_controller.node import PlatformControllerNode
from smc_ros.node_params import unknown_overrides

JOINTS = ["arm_joint_1", "arm_joint_2", "arm_joint_3"]
PF_STATE, ARM_STATE = "/platform_controller/state", "/arm_controller/state"
ARM_CMD = "/effort_controller/commands"


def twists(n: TestableNode) -> list[tuple[float, float]]:
    return [(m.linear.x, m.angular.z) for m in n.decoded("/cmd_vel", Twist)]


def efforts(n: TestableNode) -> np.ndarray:
    return np.array([m.data for m in n.decoded(ARM_CMD, Float64MultiArray)])


# -- defaults: hold what the robot is doing until given a reference (issue item 2) ----------
def test_platform_defaults_hold_the_first_pose_seen(make_node):
    n = make_node(PlatformControllerNode)
    pose = (3.0, -2.0, 0.7)
    for k in range(5):
        n.node._on_odom(odom_view(10.0 + 0.01 * k, *pose))
    assert twists(n) == [(0.0, 0.0)] * 5
    st = n.decoded(PF_STATE, SlidingModeState)[-1]
    np.testing.assert_allclose(st.reference, pose, atol=1e-12)
    assert st.status == SlidingModeState.STATUS_OK
    # Pushed back 0.2 m along its heading: it drives forward to the held pose, no faster than
    # the default limit.
    back = (pose[0] - 0.2 * math.cos(0.7), pose[1] - 0.2 * math.sin(0.7), 0.7)
    n.node._on_odom(odom_view(10.1, *back))
    v, w = twists(n)[-1]
    assert 0.0 < v <= 1.5 and abs(w) < 1e-9


def test_arm_defaults_hold_the_first_joint_positions_seen(make_node):
    n = make_node(ArmControllerNode)
    q0 = np.array([0.3, -0.6, 1.1])
    for k in range(5):
        n.node._on_state(joint_state_view(4.0 + 0.001 * k, JOINTS, q0, [0.0, 0.0, 0.0]))
    st = n.decoded(ARM_STATE, SlidingModeState)[-1]
    np.testing.assert_allclose(st.reference, q0, atol=1e-12)
    # At rest on its reference the law asks for exactly the gravity torque.
    np.testing.assert_allclose(efforts(n)[-1], ArmModel().g(q0), atol=1e-9)


def test_paper_platform_limits_are_the_default_robots():
    from smc_platform_controller.laws import LIMIT_SPECS

    d = {s.name: s.default for s in LIMIT_SPECS}
    assert (d["v_max"], d["omega_max"], d["lat_accel_max"]) == (1.5, 3.0, 3.0)


# -- one time base: a stamp going back (to zero included) is a reset (item 3) ---------------
def test_platform_reset_to_stamp_zero_restarts_the_reference_with_one_warning(make_node):
    n = make_node(PlatformControllerNode, **{"reference.type": "circle",
                                         "initial_error": [1.0, 0.0, 1.0]})
    for k in range(3):
        n.node._on_odom(odom_view(4.0 + 0.001 * k, 0.5 * k, 0.0, 0.0))
    n.node._on_odom(odom_view(0.0, 0.0, 0.0, 0.0))   # a simulator reset: t = 0
    n.node._on_odom(odom_view(0.001, 0.0, 0.0, 0.0))
    assert n.log.count("went backwards", "warning") == 1
    st = n.decoded(PF_STATE, SlidingModeState)
    # The reference restarted at the pose after the reset, offset by the initial error.
    np.testing.assert_allclose(st[-2].error, [1.0, 0.0, 1.0], atol=1e-12)
    assert st[-2].header.stamp.sec == 0 and st[-2].header.stamp.nanosec == 0


def test_arm_reset_to_stamp_zero_restarts_the_paper_reference(make_node):
    n = make_node(ArmControllerNode, **{"reference.type": "paper"})
    q = [1.0, 0.9, 0.4]
    for k in range(3):
        n.node._on_state(joint_state_view(3.0 + 0.001 * k, JOINTS, q, [0, 0, 0]))
    n.node._on_state(joint_state_view(0.0, JOINTS, q, [0, 0, 0]))
    st = n.decoded(ARM_STATE, SlidingModeState)[-1]
    np.testing.assert_allclose(st.reference, [0.0, 1.0, 0.0], atol=1e-12)   # q_d(0)
    assert n.log.count("went backwards") == 1
    assert not any(st.saturated)


def test_a_simulators_first_stamps_zero_then_dt_are_no_reset(make_node):
    n = make_node(ArmControllerNode, **{"reference.type": "paper"})
    for t in (0.0, 0.0, 0.001, 0.002):   # the first state may be published twice at start
        n.node._on_state(joint_state_view(t, JOINTS, [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]))
    assert n.log.count("went backwards") == 0
    st = n.decoded(ARM_STATE, SlidingModeState)[-1]
    np.testing.assert_allclose(st.reference, [math.sin(0.002), math.cos(0.002),
                                              0.002 * math.cos(0.002)], atol=1e-12)


def test_unstamped_inputs_are_named_once(make_node):
    n = make_node(PlatformControllerNode)
    for _ in range(120):
        n.node._on_odom(odom_view(0.0, 1.0, 2.0, 0.0))
    assert n.log.count("stamped 0") == 1
    assert twists(n)[-1] == (0.0, 0.0)


# -- the watchdog's output: the input's clock, rate-limited lines (item 4) -------------------
def test_watchdog_states_carry_the_inputs_clock_and_frame_never_a_states_stamp(make_node):
    """The safe output is stamped on the state inputs' clock: the last state's time advanced
    by the steady time since it came. Never that state's own stamp: a lockstep sim takes the
    first command stamped as a state for its answer (#39: after a lost answer, a safe output
    stamped as the state was taken for it)."""
    n = make_node(PlatformControllerNode, state_timeout=0.25, stamped=True)
    for k in range(6):   # a paused simulator stepped by hand: one state every 0.4 s
        n.node._on_odom(odom_view(2.5 + 0.001 * k, 0.0, 0.0, 0.0))
        n.watchdog(0.4)
    states = n.decoded(PF_STATE, SlidingModeState)
    trips = [s for s in states if s.status == SlidingModeState.STATUS_WATCHDOG]
    sent = n.decoded("/cmd_vel", TwistStamped)
    commands = [c for c, s in zip(sent, states, strict=True)
                if s.status == SlidingModeState.STATUS_WATCHDOG]
    # Tripped from 0.25 s after each state: the ticks at 0.26, 0.28, ..., 0.40 s send the
    # safe output, framed as that state and stamped that much after it.
    assert len(trips) == 6 * 8
    for k, (s, c) in enumerate(zip(trips, commands, strict=True)):
        assert s.header.frame_id == "odom"
        age = 0.26 + 0.02 * (k % 8)
        for stamp in (s.header.stamp, c.header.stamp):
            t = stamp.sec + stamp.nanosec * 1e-9
            assert abs(t - (2.5 + 0.001 * (k // 8) + age)) < 1e-6
    assert n.log.count("watchdog tripped") == 1 and n.log.count("control resumed") == 1
    assert (sent[-1].twist.linear.x, sent[-1].twist.angular.z) == (0.0, 0.0)


def test_a_controller_held_up_takes_the_waiting_state_before_its_watchdog_judges(make_node):
    """The node itself stopped for 0.4 s (a debugger, the scheduler) while a lockstep sim
    waits for its answer: the late watchdog tick does not send the safe output ahead of the
    answer to the state that queued up meanwhile; a tick on time after a stale input does."""
    n = make_node(PlatformControllerNode, state_timeout=0.25)
    n.node._on_odom(odom_view(1.0, 0.0, 0.0, 0.0))
    n.watchdog(0.1)
    n.stall(0.4)
    n.node._on_watchdog_timer()            # late: the state behind it is not yet taken
    n.node._on_odom(odom_view(1.001, 0.0, 0.0, 0.0))
    n.watchdog(0.2)
    statuses = [s.status for s in n.decoded(PF_STATE, SlidingModeState)]
    assert statuses == [SlidingModeState.STATUS_OK] * 2
    n.stall(0.4)
    n.node._on_watchdog_timer()            # late: skipped ...
    n.stall(0.4)
    n.node._on_watchdog_timer()            # ... late again: a node always late still trips
    statuses = [s.status for s in n.decoded(PF_STATE, SlidingModeState)]
    assert statuses[2:] == [SlidingModeState.STATUS_WATCHDOG]
    assert twists(n)[-1] == (0.0, 0.0)


# -- runtime joints checked against the latest JointState (item 6) --------------------------
def test_runtime_joints_change_is_checked_against_the_latest_joint_state(make_node):
    n = make_node(ArmControllerNode)
    names = ["wheel_l", *JOINTS, "wheel_r"]
    n.node._on_state(joint_state_view(1.0, names, [0, 0.1, 0.2, 0.3, 0], [0] * 5))
    res = n.set(joints=["a", "b", "c"])
    assert not res.successful
    assert "['a', 'b', 'c'] not in the latest JointState" in res.reason
    assert n.node.params["joints"] == JOINTS
    res = n.set(joints=["arm_joint_2", "arm_joint_1", "arm_joint_3"])
    assert res.successful, res.reason
    n.node._on_state(joint_state_view(1.001, names, [0, 0.1, 0.2, 0.3, 0], [0] * 5))
    st = n.decoded(ARM_STATE, SlidingModeState)[-1]
    assert st.status == SlidingModeState.STATUS_OK
    np.testing.assert_allclose(st.feedback, [0.2, 0.1, 0.3])


# -- parameters at start (item 7) -----------------------------------------------------------
def test_an_int_for_a_double_is_taken_as_that_double(make_node):
    n = make_node(PlatformControllerNode, **{"limits.v_max": 1})
    assert n.node.params["limits.v_max"] == 1.0
    assert isinstance(n.node.get_parameter("limits.v_max").value, float)
    a = make_node(ArmControllerNode, torque_limits=[1, 2, 3])
    assert a.node.params["torque_limits"] == [1.0, 2.0, 3.0]


def test_a_law_gain_is_checked_once_and_reaches_the_law_as_set(make_node, monkeypatch):
    """A gain's way: its spec (the law's SPECS) -> the binder, which checks it once -> the
    law's group of read-only values -> the law's configure. At start and at run time."""
    from smc_core.params import ParamSpec, ParamValues

    calls: list[tuple[str, object]] = []
    validate = ParamSpec.validate

    def counted(spec, value, label=None):
        if spec.name == "K":
            calls.append((label or spec.name, value))
        return validate(spec, value, label)

    monkeypatch.setattr(ParamSpec, "validate", counted)
    n = make_node(ArmControllerNode, **{"ntsm.K": [30.0]})
    assert calls == [("ntsm.K", [30.0])]   # at start: the override, once (defaults are valid)
    law = n.node.law
    assert isinstance(law.params, ParamValues) and law.params.K == [30.0]
    np.testing.assert_array_equal(law.K, [30.0] * 3)
    calls.clear()
    assert n.set(**{"ntsm.K": [40.0, 41.0, 42.0]}).successful
    assert calls == [("ntsm.K", [40.0, 41.0, 42.0])]
    np.testing.assert_array_equal(n.node.law.K, [40.0, 41.0, 42.0])
    with pytest.raises(AttributeError, match="read-only"):
        n.node.law.params.K = [1.0]
    calls.clear()
    assert not n.set(**{"ntsm.K": [-1.0]}).successful
    assert n.node.law.params.K == [40.0, 41.0, 42.0]
    assert calls == [("ntsm.K", [-1.0])]


@pytest.mark.parametrize(("cls", "params", "text"), [
    (PlatformControllerNode, {"limits.v_max": -1.0}, "limits.v_max = -1.0 is below its minimum 0"),
    (PlatformControllerNode, {"reference.type": "spiral"}, "reference.type = 'spiral' is not one"),
    (PlatformControllerNode, {"initial_error": [1.0, 2.0]}, "initial_error needs 3 elements"),
    (ArmControllerNode, {"torque_limits": [1.0, 2.0]}, "torque_limits has 2 values for 3 joints"),
    (ArmControllerNode, {"ntsm.phi": "wide"}, "ntsm.phi must be float, got str 'wide'"),
    (ArmControllerNode, {"law": "ntsm", "linear.K": [1.0, 2.0]},   # an inactive law's gain
     "linear.K has 2 values for 3 joints (give 1 or 3)"),
])
def test_an_invalid_start_up_value_names_the_parameter_and_its_constraint(cls, params, text):
    with pytest.raises(ValueError, match="invalid parameter") as exc:
        TestableNode(cls, params)
    assert text in str(exc.value) and "\n" not in str(exc.value)


def test_unknown_parameters_are_named_with_the_nearest_valid_one(make_node):
    n = make_node(PlatformControllerNode, **{"limits.vmax": 1.0, "lawz": "smc",
                                             "use_sim_time": True})
    lines = unknown_overrides(n.node)
    assert lines == ["unknown parameter 'lawz' ignored; did you mean 'law'?",
                     "unknown parameter 'limits.vmax' ignored; did you mean 'limits.v_max'?"]


def test_an_inactive_laws_gain_of_the_wrong_length_is_refused_when_set(make_node):
    n = make_node(ArmControllerNode, law="ntsm")
    result = n.set(**{"ctc.kp": [1.0, 2.0]})
    assert not result.successful and "ctc.kp has 2 values for 3 joints" in result.reason
    assert n.set(**{"ctc.kp": [1.0, 2.0, 3.0]}).successful


@pytest.mark.parametrize(("cls", "topic"), [(PlatformControllerNode, "/odom"),
                                            (ArmControllerNode, "/joint_states")])
def test_no_state_input_at_all_is_one_warning_naming_the_topic(make_node, cls, topic):
    """A wrong remap or a driver not started: after 5 s without a state the node says that
    nobody publishes on its input topic (it had waited silently), once."""
    n = make_node(cls)
    n.watchdog(4.9)
    assert n.log.count("no state input") == 0
    n.watchdog(0.2)
    n.watchdog(10.0)
    assert n.log.count(f"no state input after 5 s: no publisher on {topic}: check the topic "
                       "name and the remappings", "warning") == 1


def test_publishers_whose_messages_never_arrive_are_one_warning_naming_the_cases(make_node):
    """Matched publishers but no message after 5 s: a QoS or type mismatch (logged above it),
    or a node restarted after a crash that Fast DDS's shared memory leaves unserved."""
    n = make_node(PlatformControllerNode)
    n.node.count_publishers = lambda topic: 1   # (no middleware in-process: the graph's answer)
    n.watchdog(5.1)
    n.watchdog(10.0)
    assert n.log.count("no state input after 5 s: 1 publisher(s) on /odom but no message "
                       "arrived (see the QoS and type lines above, if any; a node restarted "
                       "after a crash can match its publishers and get nothing over Fast "
                       "DDS's shared memory until they restart too: docs/safety.md); nothing "
                       "is commanded until it comes", "warning") == 1


def test_an_integer_for_a_float_parameter_is_taken_at_run_time_as_at_start(make_node):
    """``ros2 param set /platform_controller limits.v_max 1`` sends an integer: taken as 1.0,
    as ``-p limits.v_max:=1`` is at start-up; so is an integer array for a float list. An
    integer stays refused where it is out of range, and text stays refused everywhere."""
    from smc_platform_controller.node import PlatformControllerNode

    pf = make_node(PlatformControllerNode, **{"limits.v_max": 1})   # start-up: 1.0
    assert pf.node.params.limits.v_max == 1.0
    assert pf.set(**{"limits.v_max": 2}).successful
    value = pf.node.get_parameter("limits.v_max")
    assert value.value == 2.0 and isinstance(value.value, float)
    assert pf.node.params.limits.v_max == 2.0
    assert not pf.set(**{"limits.v_max": -1}).successful          # its range still holds
    arm = make_node(ArmControllerNode)
    assert arm.set(**{"ntsm.K": [40, 41, 42]}).successful
    assert arm.node.get_parameter("ntsm.K").value == [40.0, 41.0, 42.0]
    assert not arm.set(**{"ntsm.K": "fast"}).successful
