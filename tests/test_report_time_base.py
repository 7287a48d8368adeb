"""#41 item 3: the report has one time base, said in its header: on a bag recorded from a
running system (stamps from 130 s) the convergence time and the largest tilt are both seconds
from the bag's first stamp."""

from __future__ import annotations

import math
from pathlib import Path

from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from mm_analysis.report import analyse, format_tables
from mm_bag.writer import BagWriter, QosOffer, TopicInfo
from mm_interfaces.msg import SlidingModeState

T0, DT, STEPS = 130.0, 0.01, 1000      # 10 s of a run that started long before the recording


def _stamped(msg, t: float):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return msg


def write_bag(path: Path) -> None:
    w = BagWriter(path)
    w.add_topic(TopicInfo("/platform_controller/state", "mm_interfaces/msg/SlidingModeState",
                          [QosOffer()]))
    w.add_topic(TopicInfo("/odom", "nav_msgs/msg/Odometry", [QosOffer()]))
    for k in range(STEPS):
        t = T0 + k * DT
        e = 0.1 * math.exp(-(k * DT))    # below 0.01 from ln(10) = 2.303 s on
        state = _stamped(SlidingModeState(
            law="smc", axis_names=["x", "y", "theta"], reference=[0.0] * 3,
            feedback=[0.0] * 3, error=[e, 0.0, 0.0], sliding_variable=[0.0] * 3,
            output_names=["v", "omega"], output=[0.0, 0.0], saturated=[False, False],
            status=SlidingModeState.STATUS_OK), t)
        odom = _stamped(Odometry(), t)
        tilt = 0.01 if k == 610 else 0.0    # the largest tilt at 6.1 s
        odom.pose.pose.orientation.x = math.sin(tilt / 2.0)
        odom.pose.pose.orientation.w = math.cos(tilt / 2.0)
        ns = round(t * 1e9)
        w.write("/odom", serialize_message(odom), ns)
        w.write("/platform_controller/state", serialize_message(state), ns + 1000)
    w.close()


def test_every_time_of_the_report_counts_from_the_bags_first_stamp(tmp_path):
    bag = tmp_path / "running.mcap"
    write_bag(bag)
    result, arrays = analyse(bag)
    assert result["t0"] == T0
    assert abs(result["platform"]["t_conv"] - 2.31) < 1e-6    # not 132.31
    assert abs(result["base"]["t_max_tilt"] - 6.1) < 1e-6
    assert abs(result["platform"]["duration"] - (STEPS - 1) * DT) < 1e-6
    assert arrays["platform"]["t"][0] == 0.0                  # the plots too
    text = format_tables(result)
    assert text.splitlines()[0].startswith("times in s from t0 = 130.000 s")
    assert "time to |e| < 0.01: 2.310 s" in text and "at t = 6.100 s" in text
