"""When the sim steps (no rclpy): paused or running, the periods asked for by ``~/step``
while paused, and the run's wall and CPU time from its first step."""

from __future__ import annotations

import time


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
    """Wall and CPU seconds since the run's first step (restarted while paused at step 0)."""

    def __init__(self) -> None:
        self.restart()

    def restart(self) -> None:
        self.wall0, self.cpu0 = time.monotonic(), time.process_time()

    def wall(self) -> float:
        return time.monotonic() - self.wall0

    def cpu_per_step(self, steps: int) -> float:
        return (time.process_time() - self.cpu0) / max(steps, 1)
