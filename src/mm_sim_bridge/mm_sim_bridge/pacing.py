"""When the sim steps: lockstep (after every awaited command topic has answered the state just
published) or realtime (at the wall-clock end of each control period)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from mm_sim_bridge.commands import CommandInputs
from mm_sim_bridge.realtime import deadline


class LockstepPacer:
    """Waits for the answers to each state. A topic that does not answer within
    ``lockstep_timeout`` is counted, logged and no longer waited for until it delivers again;
    a state whose answers are missing after ``lockstep_retry`` is published again (a lost
    sample: a controller answers a repeated state with the same command). A controller that
    was only slow answers every copy; the answers to the copies are taken before the step
    (for up to ``lockstep_retry``), so that none arrives after the next state went out and is
    taken for its answer (the robot would step with the previous command, and every later
    step one command behind)."""

    def __init__(self, node, inputs: CommandInputs, topics: Sequence[str],
                 publish_state: Callable[[], None], running: Callable[[], bool]) -> None:
        self._node, self._inputs = node, inputs
        self._publish_state, self._running = publish_state, running
        self.topics = list(topics)      # lockstep_topics by their default names
        self.awaited = list(topics)
        self.timeouts = 0
        self.retries = 0                # states published again
        self.absorbed = 0               # answers to those copies taken before the step
        inputs.on_resumed = self._resumed

    def _resumed(self, topic: str) -> None:
        if topic not in self.awaited and topic in self.topics:
            self.awaited.append(topic)

    def names(self, keys: Sequence[str]) -> list[str]:
        return [self._inputs.names[k] for k in keys]

    def wait_for_publishers(self, executor, timeout: float) -> None:
        """Until every awaited topic has a publisher (or ``timeout``)."""
        node, names = self._node, self._inputs.names
        end = time.monotonic() + timeout
        while self._running() and time.monotonic() < end:
            if all(node.count_publishers(names[t]) > 0 for t in self.awaited):
                return
            executor.spin_once(timeout_sec=0.01)
        missing = [names[t] for t in self.awaited if node.count_publishers(names[t]) == 0]
        if missing:
            node.get_logger().warning(f"no publisher on {missing} after {timeout} s: "
                                      "starting anyway")

    def wait_for_answers(self, executor, before: dict[str, int], limit: float, retry: float,
                         sim_time: float) -> None:
        """Until every awaited topic has answered since ``before`` (arrival counts), for up
        to ``limit`` seconds, publishing the state again every ``retry`` seconds."""
        end = time.monotonic() + limit
        next_retry = time.monotonic() + retry
        commands = self._inputs.commands
        copies = 1
        while self._running():
            pending = [t for t in self.awaited if commands[t].arrivals <= before[t]]
            if not pending:
                if copies > 1:
                    self._answers_to_copies(executor, before, copies, retry)
                return
            now = time.monotonic()
            if now > end:
                self.timeouts += 1
                self._node.get_logger().warning(
                    f"lockstep: no answer on {self.names(pending)} within {limit:g} s at "
                    f"t = {sim_time:.3f} s (timeout #{self.timeouts}); not waiting for it "
                    "until it delivers again")
                for t in pending:
                    self.awaited.remove(t)
                return
            if now > next_retry:
                # The state or its answer was lost (best effort: a lossy link, or the state
                # went out before the controllers' subscriptions matched): the same state
                # again.
                self._publish_state()
                self.retries += 1
                copies += 1
                next_retry = now + retry
            # spin_once returns as soon as it has run a callback: the timeout only bounds how
            # late the deadline and stop checks above come.
            executor.spin_once(timeout_sec=min(0.01, max(0.0, end - now)))


    def _answers_to_copies(self, executor, before: dict[str, int], copies: int,
                           window: float) -> None:
        """After a state went out ``copies`` times: take the answers to the copies (each
        awaited topic answers each copy it gets), for up to ``window`` seconds (a copy or
        its answer may be lost)."""
        commands = self._inputs.commands
        end = time.monotonic() + window
        while self._running() and time.monotonic() < end:
            if all(commands[t].arrivals - before[t] >= copies for t in self.awaited):
                break
            executor.spin_once(timeout_sec=min(0.001, max(0.0, end - time.monotonic())))
        self.absorbed += sum(max(0, commands[t].arrivals - before[t] - 1)
                             for t in self.awaited)


class RealtimePacer:
    """The wall-clock end of each control period. When the sim itself overruns, the lost
    time is dropped (counted), not caught up with short periods (:func:`deadline`)."""

    def __init__(self, period: float) -> None:
        self.period = period
        self.overruns, self.dropped = 0, 0.0
        self.restart(0.0)

    def restart(self, sim_time: float) -> None:
        """Pace from now and ``sim_time`` (the start, a resume, a reset)."""
        self.wall0, self.sim0 = time.monotonic(), sim_time

    def wait(self, executor, sim_time: float, rtf: float, running: Callable[[], bool]) -> None:
        """Spin until the end of the period that started at ``sim_time``."""
        target, dropped = deadline(self.wall0 + (sim_time + self.period - self.sim0) / rtf,
                                   time.monotonic(), self.period / rtf)
        if dropped:
            self.wall0 += dropped
            self.overruns += 1
            self.dropped += dropped
        while running() and time.monotonic() < target:
            executor.spin_once(timeout_sec=max(0.0, min(target - time.monotonic(), 0.001)))
