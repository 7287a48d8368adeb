"""When the sim steps (no rclpy): paused or running, the periods asked for by ``~/step``
while paused, and the run's wall and CPU time from its first step."""

from __future__ import annotations

import time
from collections.abc import Callable


class StepGate:
    """``~/pause`` and ``~/step``: while paused, one control period per step request."""

    def __init__(self, paused: bool) -> None:
        self.paused = paused
        self.requests = 0

    def pause(self, on: bool) -> str:
        self.paused = on
        return "paused" if on else "running"

    def request_step(self) -> tuple[bool, str]:
        if not self.paused:
            return False, "not paused: ~/step only works while paused"
        self.requests += 1
        return True, "one control period queued"

    def take(self) -> bool:
        """May the next period run now (running, or a step was asked for)? Takes a request."""
        if self.requests:
            self.requests -= 1
            return True
        return not self.paused


class RunTimer:
    """Wall and CPU seconds since the run's first step (restarted while paused at step 0),
    and how much of that wall time the sim was paused (not stepping: no overrun, no part of
    the real-time factor)."""

    def __init__(self) -> None:
        self.restart()

    def restart(self) -> None:
        self.wall0, self.cpu0 = time.monotonic(), time.process_time()
        self.paused = 0.0

    def wait_paused(self, spin: Callable[[], None], first: bool) -> None:
        """One wait while paused (``spin``): paused time, or before the ``first`` step the
        run's start moved (the real-time factor counts from the first step)."""
        t0 = time.monotonic()
        spin()
        if first:
            self.restart()
        else:
            self.paused += time.monotonic() - t0

    def wall(self) -> float:
        return time.monotonic() - self.wall0

    def running(self) -> float:
        """Wall seconds spent running (or stepped by ``~/step``), the pauses left out."""
        return max(self.wall() - self.paused, 1e-9)

    def cpu_per_step(self, steps: int) -> float:
        return (time.process_time() - self.cpu0) / max(steps, 1)
