"""Realtime accounting: stamped answers are matched exactly, late ones count as missed."""

from __future__ import annotations

import pytest

from mm_sim_bridge.latency import HISTORY, CommandLatency

A, B = "/cmd_vel", "/effort"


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
    assert text.endswith("missed periods 0 of 20")


def test_late_stamped_answers_are_missed_periods_with_their_true_latency():
    acc = CommandLatency([A])
    for k in range(20):
        acc.published((0, k), k * 1e-3)
        if k >= 2:
            acc.answered(A, (0, k - 2), k * 1e-3 + 1e-4)   # answers the state of 2 periods ago
        acc.period_end()
    assert acc.missed[A] == 20
    assert acc.latencies[A] == pytest.approx([2.1e-3] * 18)


def test_unknown_repeated_and_rejected_stamps_are_not_answers():
    acc = CommandLatency([A])
    acc.answered(A, (0, 0), 0.0)   # nothing published yet
    acc.published((5, 0), 1.0)
    acc.answered(A, (4, 0), 1.1)   # not a state of this run
    acc.answered("/other", None, 1.1)
    acc.period_end()
    assert acc.missed[A] == 1 and acc.latencies[A] == []
    acc.published((5, 1), 2.0)
    acc.answered(A, (5, 1), 2.5)
    acc.answered(A, (5, 1), 2.6)   # a repeat
    acc.period_end()
    assert acc.missed[A] == 1 and acc.latencies[A] == pytest.approx([0.5])
    for k in range(HISTORY + 5):
        acc.published((6, k), 3.0 + k)
    acc.answered(A, (6, 0), 10.0)   # older than the kept history
    assert acc.latencies[A] == pytest.approx([0.5])
    assert "no answers" in CommandLatency([B]).summary()
