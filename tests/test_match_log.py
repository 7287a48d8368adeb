"""The matched-subscriber lines (#41 item 9): a CLI tool that comes and goes (``ros2 topic
echo``) must not add INFO lines to the node's log; the consumers connecting at start are
still named (supervisors wait for them)."""

from __future__ import annotations

from inprocess import LogRecorder
from std_msgs.msg import String

from smc_ros.qos import RELIABLE_PUB
from smc_ros.topics import MatchLog, create_matched_publisher


def test_only_a_new_highest_count_is_an_info_line():
    log = MatchLog()
    # the sim's readers at start, a CLI tool joining and leaving twice, a reader lost
    levels = [log.level(n) for n in (1, 2, 3, 4, 3, 4, 3, 2)]
    assert levels == ["info"] * 4 + ["debug"] * 4
    assert log.highest == 4


def test_a_reader_coming_and_going_is_named_once(probe):
    from harness import Probe

    log = LogRecorder()
    probe.node.get_logger = lambda: log
    create_matched_publisher(probe.node, String, "/match_log_test", RELIABLE_PUB)
    tool = Probe("cli_tool")
    try:
        for k in range(3):   # ros2 topic echo, three times
            tool.subscribe("/match_log_test", String)
            probe.wait_until(lambda n=k: log.count("subscriber(s)") >= 2 * n + 1, 20.0,
                             "the reader matched")
            tool.unsubscribe_all()
            probe.wait_until(lambda n=k: log.count("subscriber(s)") >= 2 * n + 2, 20.0,
                             "the reader gone")
    finally:
        tool.close()
    assert [t for lv, t in log.lines if lv == "info"] == ["/match_log_test: 1 subscriber(s)"]
    assert log.count("/match_log_test: 0 subscriber(s)", "debug") == 3
