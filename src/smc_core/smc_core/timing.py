"""Controller bookkeeping of time, shared by both controller nodes (pure Python).

:class:`StepClock` turns input stamps into reference time and control period and detects
time going backwards (a simulator reset or a bag replay), after which the controller resets.
:class:`Watchdog` tells when the state input is stale by a monotonic clock.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class StepClock:
    """Reference time ``t = stamp - t0`` from the first stamp after a (re)start."""

    t0: float | None = None
    last: float | None = None

    def restart(self) -> None:
        self.t0 = None
        self.last = None

    def advance(self, stamp: float) -> tuple[float, float, bool]:
        """Accept a new input stamp; returns ``(t, dt, went_backwards)``.

        ``dt`` is 0 for the first stamp after a restart. When ``stamp`` is older than the
        previous one the clock restarts at ``stamp`` and ``went_backwards`` is true.
        """
        backwards = self.last is not None and stamp < self.last
        if backwards:
            self.restart()
        dt = 0.0 if self.last is None else stamp - self.last
        if self.t0 is None:
            self.t0 = stamp
        self.last = stamp
        return stamp - self.t0, dt, backwards


@dataclass
class Watchdog:
    """Stale-input detector on a monotonic clock (seconds), checked every ``period``.

    A check that comes more than two periods after the previous one does not judge: the node
    itself was held up (descheduled, stopped in a debugger, a long callback), and the inputs
    that arrived meanwhile are still queued behind the check; the next check judges. (A
    lockstep simulator waits for the controllers: a controller stopped for a while would
    otherwise send its safe output, then its answer to the state that was waiting.) Two
    late checks in a row judge, so a node that is always late still trips."""

    timeout: float
    period: float
    last_arrival: float | None = None
    tripped: bool = False
    last_check: float | None = None
    skipped: bool = False

    def feed(self, now: float) -> bool:
        """Record a valid input; returns True if this ends a tripped period."""
        self.last_arrival = now
        was = self.tripped
        self.tripped = False
        return was

    def check(self, now: float) -> float | None:
        """Age of the input if it is stale (and the watchdog trips), else None. Nothing is
        stale before the first input."""
        late = self.last_check is not None and now - self.last_check > 2.0 * self.period
        self.last_check = now
        if late and not self.skipped:
            self.skipped = True
            return None
        self.skipped = False
        if self.last_arrival is None:
            return None
        age = now - self.last_arrival
        if age > self.timeout:
            self.tripped = True
            return age
        return None


class LogThrottle:
    """At most one log line per ``key`` per ``period`` seconds (monotonic clock), so each kind
    of bad input gets its own rate-limited line; returns how many were suppressed."""

    def __init__(self, period: float = 1.0):
        self.period = period
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def allow(self, key: str, now: float) -> int | None:
        """``None`` to suppress, else the number of lines suppressed since the last one."""
        last = self._last.get(key)
        if last is not None and now - last < self.period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        self._last[key] = now
        return self._suppressed.pop(key, 0)

    def line(self, key: str, now: float, text: str) -> str | None:
        """``text`` (with a count of suppressed repeats) if a line for ``key`` may go out now,
        else ``None``."""
        suppressed = self.allow(key, now)
        if suppressed is None:
            return None
        return text + (f" ({suppressed} more suppressed)" if suppressed else "")
