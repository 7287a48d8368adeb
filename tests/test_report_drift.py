"""#40 item 3: beside odometry from the wheels the report takes the base's tilt from the
ground truth (wheel odometry is planar) and says how far the odom frame drifted from it;
beside encoders' joint states, the arm's error against the true joint positions."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from mm_analysis.report import analyse, format_tables
from mm_bag.writer import BagWriter, QosOffer, TopicInfo
from mm_interfaces.msg import SlidingModeState


def _odom(t: float, x: float, y: float, yaw: float, tilt: float = 0.0) -> bytes:
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(round(t * 1e9), 1_000_000_000)
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    # the tilt about x, then the yaw: q = q_yaw q_roll
    cr, sr, cy, sy = (math.cos(tilt / 2), math.sin(tilt / 2), math.cos(yaw / 2),
                      math.sin(yaw / 2))
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = cy * sr, sy * sr, sy * cr, cy * cr
    return serialize_message(m)


def test_the_drift_at_common_stamps_and_the_tilt_from_the_ground_truth(tmp_path: Path):
    bag = tmp_path / "real.mcap"
    w = BagWriter(bag)
    for topic in ("/odom", "/ground_truth/odom"):
        w.add_topic(TopicInfo(topic, "nav_msgs/msg/Odometry", [QosOffer()]))
    for k in range(51):   # 1 s at 50 Hz: the odometry runs ahead 1 cm/s and turns 0.02 rad/s
        t = 0.02 * k
        w.write("/odom", _odom(t, 0.5 * t + 0.01 * t, 0.0, 0.02 * t), round(t * 1e9))
        w.write("/ground_truth/odom", _odom(t, 0.5 * t, 0.0, 0.0, 0.03 if k == 20 else 0.0),
                round(t * 1e9) + 1)
    w.close()
    result, _ = analyse(bag)
    base = result["base"]
    assert base["tilt_from"] == "/ground_truth/odom"
    assert base["max_tilt"] == pytest.approx(0.03) and base["t_max_tilt"] == pytest.approx(0.4)
    d = base["drift"]
    assert d["samples"] == 51 and d["final_m"] == pytest.approx(0.01)
    assert d["final_rad"] == pytest.approx(0.02) and d["max_m"] == pytest.approx(0.01)
    assert ("the odom frame's drift from the ground truth: final 0.0100 m, 0.0200 rad"
            in format_tables(result))


def test_demo_signals_real_gives_the_sim_the_real_signals_and_tells_the_arm():
    from mm_bringup import scenario
    from mm_bringup.demo import node_params, parse_args

    told = scenario.real_arm_params()
    assert told["base_motion.drive_acceleration"] == pytest.approx(2.0)   # 20 rad/s^2 x 0.1 m
    for task in ("joints", "ee"):
        _, arm, sim = node_params(parse_args(["--signals", "real", "--task", task]))
        assert {k: sim[k] for k in scenario.REAL_SIGNALS} == scenario.REAL_SIGNALS
        assert {k: arm[k] for k in told} == told
        _, arm_ideal, ideal = node_params(parse_args(["--task", task]))
        assert not set(scenario.REAL_SIGNALS) & set(ideal)
        assert not set(told) & set(arm_ideal)


def _stamped(msg, t: float):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return msg


def test_the_arms_error_against_the_ground_truth(tmp_path: Path):
    """The controller reports 0 error (its estimate on the reference) while the truth is
    2e-3 rad off until 0.5 s, then 4e-4: against the truth it converges at 0.5 s, final
    4e-4; states without a true sample at their stamp are left out."""
    bag = tmp_path / "real.mcap"
    w = BagWriter(bag)
    w.add_topic(TopicInfo("/arm_controller/state", "mm_interfaces/msg/SlidingModeState",
                          [QosOffer()]))
    w.add_topic(TopicInfo("/ground_truth/joint_states", "sensor_msgs/msg/JointState",
                          [QosOffer()]))
    for k in range(101):
        t = 0.01 * k
        ref = [0.1 * t, -0.2]
        s = _stamped(SlidingModeState(law="ntsm", axis_names=["j1", "j2"], reference=ref,
                                      feedback=ref, error=[0.0, 0.0], output=[0.0, 0.0],
                                      output_names=["j1", "j2"], saturated=[False, False]), t)
        w.write("/arm_controller/state", serialize_message(s), round(t * 1e9))
        if k % 10 == 5:
            continue   # no truth at this stamp
        off = 2e-3 if t < 0.5 - 1e-9 else 4e-4
        j = _stamped(JointState(name=["wheel", "j2", "j1"], position=[7.0, ref[1], ref[0] - off]),
                     t)
        w.write("/ground_truth/joint_states", serialize_message(j), round(t * 1e9) + 1)
    w.close()
    result, _ = analyse(bag)
    g = result["arm"]["truth"]
    assert g["samples"] == 91 and g["t_conv"] == pytest.approx(0.5)
    assert g["final_abs"] == pytest.approx(4e-4) and g["max_after_conv"] == pytest.approx(4e-4)
    assert "against the ground truth (/ground_truth/joint_states): time to |e| < 0.001: " \
        "0.500 s" in format_tables(result)
