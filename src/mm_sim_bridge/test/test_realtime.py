"""Realtime mode: the pacing drops lost time instead of running short periods; stamped
answers are matched exactly, late ones count as missed."""

from __future__ import annotations

import pytest

from mm_sim_bridge.realtime import HISTORY, CommandLatency, deadline

A, B = "/cmd_vel", "/effort"


def test_deadline_on_schedule_and_after_an_overrun():
    assert deadline(10.0, 9.9996, 1e-3) == (10.0, 0.0)
    end, dropped = deadline(10.0, 10.0042, 1e-3)   # the sim's state went out 4.2 ms late
    assert end == pytest.approx(10.0052) and dropped == pytest.approx(0.0052)
    # a schedule that follows it: every later period is a full one again
    period, target, now = 1e-3, 10.0, 10.0042
    ends = []
    for _ in range(3):
        target, _ = deadline(target, now, period)
        ends.append(target)
        now, target = target + 3e-4, target + period   # step and publish take 0.3 ms
    assert [e - s for e, s in zip(ends[1:], ends[:-1], strict=True)] == pytest.approx(
        [period, period])


def test_prompt_stamped_and_unstamped_answers():
    acc = CommandLatency([A, B])
    for k in range(10):
        t = k * 1e-3
        acc.published((0, k), t)
        acc.answered(A, (0, k), t + 4e-4)
        acc.answered(B, None, t + 6e-4)
        acc.answered(B, None, t + 7e-4)   # a second one in the same period: not an answer
        acc.period_end()
    assert acc.missed == {A: 0, B: 0} and acc.periods == 10
    assert acc.latencies[A] == pytest.approx([4e-4] * 10)
    assert acc.latencies[B] == pytest.approx([6e-4] * 10)
    text = acc.summary()
    assert "/cmd_vel (matched by stamp) p50 400 p99 400 max 400, missed 0 of 10" in text
    assert "/effort (unstamped: first after each state) p50 600" in text
    assert text.endswith("missed periods 0 of 20 (counted from the first answer on every "
                         "topic, after 0 periods)")


def test_late_stamped_answers_are_missed_periods_with_their_true_latency():
    acc = CommandLatency([A])
    for k in range(20):
        acc.published((0, k), k * 1e-3)
        if k >= 2:
            acc.answered(A, (0, k - 2), k * 1e-3 + 1e-4)   # answers the state of 2 periods ago
        acc.period_end()
    assert (acc.periods_before_closed, acc.periods, acc.missed[A]) == (2, 18, 18)
    assert acc.latencies[A] == pytest.approx([2.1e-3] * 18)


def test_periods_count_from_the_first_answer_on_every_topic():
    acc = CommandLatency([A, B])
    for k in range(10):
        acc.published((0, k), k * 1e-3)
        if k >= 3:
            acc.answered(A, (0, k), k * 1e-3 + 1e-4)
        if k >= 6 and k != 8:
            acc.answered(B, None, k * 1e-3 + 2e-4)
        acc.period_end()
    assert acc.periods_before_closed == 6 and acc.periods == 4
    assert acc.missed == {A: 0, B: 1}
    assert acc.summary().endswith("missed periods 1 of 8 (counted from the first answer on "
                                  "every topic, after 6 periods)")


def test_unknown_repeated_and_rejected_stamps_are_not_answers():
    acc = CommandLatency([A])
    acc.answered(A, (0, 0), 0.0)   # nothing published yet
    acc.published((5, 0), 1.0)
    acc.answered(A, (4, 0), 1.1)   # not a state of this run
    acc.answered("/other", None, 1.1)
    acc.period_end()
    assert acc.periods_before_closed == 1 and acc.latencies[A] == []
    acc.published((5, 1), 2.0)
    acc.answered(A, (5, 1), 2.5)
    acc.answered(A, (5, 1), 2.6)   # a repeat
    acc.period_end()
    acc.published((5, 2), 3.0)
    acc.answered(A, (5, 1), 3.1)   # the same again, late: not a new answer
    acc.period_end()
    assert acc.missed[A] == 1 and acc.periods == 2
    assert acc.latencies[A] == pytest.approx([0.5])
    for k in range(HISTORY + 5):
        acc.published((6, k), 3.0 + k)
    acc.answered(A, (6, 0), 10.0)   # older than the kept history
    assert acc.latencies[A] == pytest.approx([0.5])
    assert "no answers" in CommandLatency([B]).summary()
