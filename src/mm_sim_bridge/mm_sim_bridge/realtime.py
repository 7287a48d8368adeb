"""Realtime mode (no rclpy): the wall-clock pacing, and the accounting of which state each
command answers, how late, and which control periods stepped without the answer to their own
state.

Pacing (:func:`deadline`): the sim publishes the state of a period and steps at the period's
end with the newest commands. When the sim itself overruns (the period's end has passed by
the time its state is out: a slow physics step, a stall), it does not catch up by running the
next periods short, which would leave the controllers less than a period to answer: it drops
the lost time (the deadline becomes a full period from now) and counts the overrun. Sim time
then lags wall time by the dropped total, which the real-time factor shows.

A command with a stamp (TwistStamped: the platform controller copies its input's stamp)
names the state it was computed from, so its latency is exact: the wall time from that
state's publication to the command's arrival. A command without one (Twist, the effort
Float64MultiArray) is taken as the answer to the latest state if it is the first to arrive
since that state's publication; a late answer to the previous state is then indistinguishable
from a prompt one, so for such topics the figures are a best case (publish the platform
command stamped for exact figures).

A period counts as missed for a topic when the sim steps (end of the period) and the topic's
latest accepted command does not answer the state published at the start of that period.
Periods are counted once the loop has closed (every topic has answered once): before that the
controllers are still discovering the sim, which says nothing about their speed; those
periods are reported apart.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable

import numpy as np

Stamp = tuple[int, int]

#: Publication times are kept for this many recent states (stamped answers older than that
#: are not matched).
HISTORY = 256


def deadline(target: float, now: float, period: float) -> tuple[float, float]:
    """The end of the current period, its state published at ``now``, on a schedule whose end
    was ``target``; returns ``(deadline, dropped)``: ``target`` and 0 on schedule, else a full
    ``period`` from now and the time dropped."""
    if now < target:
        return target, 0.0
    return now + period, now + period - target


class CommandLatency:
    def __init__(self, topics: Iterable[str]) -> None:
        self.topics = list(topics)
        self._published: dict[Stamp, float] = {}
        self._order: deque[Stamp] = deque()
        self.current: Stamp | None = None
        self._t_current = 0.0
        self.origin: dict[str, Stamp | None] = {t: None for t in self.topics}
        self.latencies: dict[str, list[float]] = {t: [] for t in self.topics}
        self.missed: dict[str, int] = {t: 0 for t in self.topics}
        self.stamped: dict[str, bool] = {t: False for t in self.topics}
        self.periods = 0
        self.periods_before_closed = 0

    def published(self, stamp: Stamp, now: float) -> None:
        """A state with ``stamp`` went out at wall time ``now``."""
        if stamp not in self._published:
            self._order.append(stamp)
            if len(self._order) > HISTORY:
                self._published.pop(self._order.popleft(), None)
        self._published[stamp] = now
        self.current, self._t_current = stamp, now

    def on_answer(self, topic: str, header) -> None:
        """A valid command with ``header`` (a wire ``Header`` or None) arrived just now."""
        stamp = None if header is None else (header.stamp.sec, header.stamp.nanosec)
        self.answered(topic, stamp, time.monotonic())

    def answered(self, topic: str, stamp: Stamp | None, now: float) -> None:
        """A valid command arrived on ``topic`` at ``now``; ``stamp`` is its header stamp, or
        None for an unstamped message."""
        if topic not in self.origin or self.current is None:
            return
        if stamp is None:
            if self.origin[topic] == self.current:
                return   # not the first since the latest publication
            origin, t_pub = self.current, self._t_current
        else:
            self.stamped[topic] = True
            t_pub = self._published.get(stamp)
            if t_pub is None or stamp == self.origin[topic]:
                return   # not a state of this run (or too old), or a repeat
            origin = stamp
        self.origin[topic] = origin
        self.latencies[topic].append(now - t_pub)

    def period_end(self) -> None:
        """The sim steps now: count the topics whose command does not answer this period's
        state."""
        if any(o is None for o in self.origin.values()):
            self.periods_before_closed += 1
            return
        self.periods += 1
        for t in self.topics:
            if self.origin[t] != self.current:
                self.missed[t] += 1

    def summary(self) -> str:
        parts = []
        for t in self.topics:
            lat = np.array(self.latencies[t]) * 1e6
            how = "matched by stamp" if self.stamped[t] else "unstamped: first after each state"
            figures = (f"p50 {np.percentile(lat, 50):.0f} p99 {np.percentile(lat, 99):.0f} max "
                       f"{lat.max():.0f}" if lat.size else "no answers")
            parts.append(f"{t} ({how}) {figures}, missed {self.missed[t]} of {self.periods}")
        total = sum(self.missed.values())
        return (f"command latency us {'; '.join(parts)}; missed periods {total} of "
                f"{self.periods * len(self.topics)} (counted from the first answer on every "
                f"topic, after {self.periods_before_closed} periods)")
