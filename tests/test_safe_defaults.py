"""The nodes as a new user meets them, over real DDS: started with no parameters they keep
the robot still and upright; bad start-up input gets one line and exit 2; unknown parameters
are named; remapped topics are honoured by the sim's checks; a sim reset and a paused sim
stepped by hand keep one clock per topic."""

from __future__ import annotations

import math
import subprocess
import time

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sim_helpers import t_of, trigger
from std_msgs.msg import Float64MultiArray

from harness import executable
from mm_bringup import scenario
from mm_interfaces.msg import SlidingModeState
from smc_ros.topics import stamp_seconds

BIG = QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE,
                 history=HistoryPolicy.KEEP_LAST)
PF = ("smc_platform_controller", "platform_controller")
ARM = ("smc_arm_controller", "arm_controller")
SIM = ("mm_sim_bridge", "sim")


def _params_file(tmp_path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_bad_start_up_input_is_one_line_and_exit_2(tmp_path):
    bad_type = _params_file(tmp_path, "bad_type.yaml",
                            "platform_controller:\n  ros__parameters:\n    limits.v_max: fast\n")
    cases = [
        (PF, ["-p", "limits.v_max:=-1.0"], "limits.v_max = -1.0 is below its minimum 0"),
        (PF, ["-p", "law:=foo"], "law = 'foo' is not one of"),
        (PF, ["--params-file", str(tmp_path / "missing.yaml")], "missing.yaml: No such file"),
        (PF, ["--params-file", bad_type], "limits.v_max must be float, got str 'fast'"),
        (PF, ["--no-such-ros-flag"], "cannot start ROS with these arguments"),
        (ARM, ["-p", "torque_limits:=[1.0, -2.0, 3.0]"], "torque_limits = -2.0 is below"),
        (ARM, ["-p", "decimation:=0"], "decimation = 0 is below its minimum 1"),
        (SIM, ["-p", "duration:=-1.0"], "duration = -1.0 is below its minimum 0"),
        (SIM, ["-p", "lockstep_topics:=[/nope]"], "'/nope' is no command topic"),
        (SIM, ["-p", "urdf_file:=/no/robot.urdf"], "urdf_file '/no/robot.urdf' cannot be read"),
        (SIM, ["-p", "robot_description:=<robot", "-p", "left_wheel_joints:=[l]", "-p",
               "right_wheel_joints:=[r]", "-p", "arm_joints:=[a]"], "the URDF does not load"),
    ]
    runs = [(subprocess.Popen([str(executable(*exe)), "--ros-args", *args],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), text)
            for exe, args, text in cases]
    for (proc, text), (exe, args, _) in zip(runs, cases, strict=True):
        out, err = proc.communicate(timeout=60)
        lines = err.strip().splitlines()
        assert proc.returncode == 2, (exe, args, proc.returncode, out, err)
        assert len(lines) == 1 and text in lines[0], (exe, args, err)
        assert "Traceback" not in out + err


def test_an_int_for_a_double_starts_and_unknown_parameters_are_named(procs, probe, tmp_path):
    misspelt = _params_file(tmp_path, "misspelt.yaml",
                            "platfrom_controller:\n  ros__parameters:\n    law: paper\n")
    proc = procs.start(*PF, ros_args=False, args=[
        "--ros-args", "-p", "limits.v_max:=1", "-p", "limits.vmax:=1.0",
        "--params-file", misspelt])
    probe.wait_until(lambda: "rename its section 'platfrom_controller' to "
                     "'platform_controller'" in proc.output(), 30.0, "the params-file warning")
    out = proc.output()
    assert "unknown parameter 'limits.vmax' ignored; did you mean 'limits.v_max'?" in out
    assert "has no section for node 'platform_controller'" in out
    assert proc.alive() and "Traceback" not in out
    assert probe.get_parameters("/platform_controller", ["limits.v_max"])[0] == 1.0


def _answer_every_state(probe, cmd_topic: str, effort_topic: str) -> None:
    """Answer each /joint_states with a command on both topics (a lockstep controller)."""
    cmd = probe.publisher(cmd_topic, Twist)
    eff = probe.publisher(effort_topic, Float64MultiArray)

    def answer(_msg) -> None:
        tw = Twist()
        tw.linear.x = 0.5
        cmd.publish(tw)
        eff.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))

    probe.node.create_subscription(JointState, "/joint_states", answer, 10)


def test_the_sims_checks_follow_its_remapped_command_topics(procs, probe):
    odoms = probe.subscribe("/odom", Odometry, qos=BIG)
    _answer_every_state(probe, "/robot/cmd_vel", "/robot/effort")
    t0 = time.monotonic()
    sim = procs.start(*SIM, params={
        "duration": 1.0, "startup_timeout": 30.0, "arm_idle": "hold",
        "lockstep_topics": ["/robot/cmd_vel", "/effort_controller/commands"]},
        remap={"/cmd_vel": "/robot/cmd_vel", "/effort_controller/commands": "/robot/effort"})
    probe.wait_until(lambda: not sim.alive(), 60.0, "the sim to run its 1 s")
    assert sim.wait(5) == 0, sim.output()
    out = sim.output()
    assert "awaiting ['/robot/cmd_vel', '/robot/effort']" in out
    assert "no publisher" not in out and "lockstep: no answer" not in out, out
    # publish_tf is on by default: where tf2_msgs is missing (the PyPI wheels) one line says so
    import importlib.util

    from mm_sim_bridge.state_publisher import TF_OFF
    assert out.count(TF_OFF) == (importlib.util.find_spec("tf2_msgs") is None)
    assert time.monotonic() - t0 < 25.0
    # The commands on the remapped topic drove the base (0.5 m/s, after the wheel ramp).
    assert odoms[-1].pose.pose.position.x > 0.2


def _controller_states(probe):
    return (probe.subscribe("/platform_controller/state", SlidingModeState, qos=BIG),
            probe.subscribe("/arm_controller/state", SlidingModeState, qos=BIG))


def test_a_sim_reset_restarts_both_controllers_on_the_sims_clock(procs, probe):
    pf_states, arm_states = _controller_states(probe)
    joints = probe.subscribe("/joint_states", JointState, qos=BIG)
    pf = procs.start(*PF, params=scenario.platform_params())
    arm = procs.start(*ARM, params=scenario.arm_params())
    procs.start(*SIM, params=scenario.sim_params(0.0))
    probe.wait_until(lambda: joints and t_of(joints[-1]) > 0.5, 60.0, "0.5 s of sim time")
    n_pf, n_arm = len(pf_states), len(arm_states)
    assert trigger(probe, "/sim/reset").success
    def after(states, n):   # the states since the reset (the probe may still be taking
        return [s for s in states[n:] if t_of(s) < 0.25]   # earlier ones: wait for these)

    probe.wait_until(lambda: all(after(s, n) and t_of(after(s, n)[-1]) > 0.2
                                 for s, n in ((arm_states, n_arm), (pf_states, n_pf))),
                     60.0, "0.2 s after the reset")
    after_arm, after_pf = after(arm_states, n_arm), after(pf_states, n_pf)
    t_first = t_of(after_arm[0])   # the first state after the reset (t = 0 or one step on)
    assert t_first <= 0.0011
    for s in after_arm:   # q_d = (sin t, cos t, t cos t) from there again, never at 1.8e9 s
        assert s.status == SlidingModeState.STATUS_OK, s.message
        t = t_of(s) - t_first
        np.testing.assert_allclose(s.reference, [math.sin(t), math.cos(t), t * math.cos(t)],
                                   atol=1e-9)
    for s in after_pf:
        assert s.status == SlidingModeState.STATUS_OK, s.message
        assert max(abs(v) for v in s.reference[:2]) < 5.0
    for proc in (pf, arm):
        assert proc.output().count("input time went backwards") == 1, proc.output()


def test_a_paused_sim_stepped_by_hand_keeps_one_clock_per_topic(procs, probe):
    pf_states, arm_states = _controller_states(probe)
    pf = procs.start(*PF)
    arm = procs.start(*ARM)
    procs.start(*SIM, params={"start_paused": True})
    probe.wait_for_publishers("/platform_controller/state")
    probe.wait_for_publishers("/arm_controller/state")
    probe.wait_for_output_match(pf, ["/platform_controller/state"])
    probe.wait_for_output_match(arm, ["/arm_controller/state"])
    for _ in range(6):   # slower than state_timeout (0.25 s): each step trips the watchdog
        assert trigger(probe, "/sim/step").success
        probe.spin(0.4)
    probe.wait_until(lambda: any(s.status == SlidingModeState.STATUS_WATCHDOG
                                 for s in arm_states), 10.0, "a watchdog state")
    for states, frame in ((pf_states, "odom"), (arm_states, "")):
        assert states
        for s in states:   # sim time, never wall time: at most 6 steps of 1 ms, a watchdog
            # state's stamp the last state's advanced by the time since it came (< 0.5 s)
            limit = 0.01 if s.status == SlidingModeState.STATUS_OK else 0.6
            assert stamp_seconds(s.header.stamp) < limit, (s.status, s.header.stamp)
            assert s.header.frame_id == frame
    for proc in (pf, arm):
        assert proc.output().count("watchdog tripped") == 1, proc.output()
        assert proc.output().count("control resumed") <= 1


def test_no_parameters_at_all_as_processes_close_the_loop_and_hold_still(procs, probe):
    """The three nodes started as `ros2 run` starts them, no parameters: they find each
    other over DDS and the loop closes, the robot held still (60 s of the same loop run
    in-process: tests/test_sim_inprocess.py)."""
    odoms = probe.subscribe("/odom", Odometry, qos=BIG)
    joints = probe.subscribe("/joint_states", JointState, qos=BIG)
    pf, arm = procs.start(*PF), procs.start(*ARM)
    sim = procs.start(*SIM)
    probe.wait_until(lambda: joints and t_of(joints[-1]) >= 3.0, 60.0, "3 s of sim time")
    assert sim.alive(), sim.output()
    assert "lockstep: no answer" not in sim.output()
    pos = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for m in odoms])
    assert np.abs(pos - pos[0]).max() < 0.01
    arm_q = np.array([[m.position[list(m.name).index(j)] for j in
                       ("arm_joint_1", "arm_joint_2", "arm_joint_3")] for m in joints])
    assert np.abs(arm_q).max() < 1e-2   # the sim's default arm is upright, held from the start
    # (A lockstep stall longer than state_timeout, on a loaded machine, trips a controller's
    # watchdog for a moment: the safe output, then control resumed. That is the product's
    # behaviour, not a failure; the robot held still either way.)
    for proc in (pf, arm):
        assert proc.alive(), proc.output()
