"""When the sim steps: lockstep (after every awaited command topic has answered the state just
published) or realtime (at the wall-clock end of each control period)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from mm_sim_bridge.commands import CommandInputs
from mm_sim_bridge.realtime import deadline
from mm_sim_bridge.stepping import RunTimer
from smc_ros.wire import split_seconds

#: A step longer than this [s] of wall time (from one state going out to the next: the sim
#: held up on a loaded machine or in a debugger, a controller held up): a controller whose
#: state_timeout is shorter may have sent its watchdog output. (Shorter timeouts would trip
#: on every state sent again after lockstep_retry.)
SLOW_STEP = 0.05
#: After a slow step, the commands that queued up are taken until none came for this long [s].
QUIET = 0.005
#: A state goes out again after a slow wait at most this many times.
MAX_RESENDS = 3
#: While an answer is missing the state goes out again after ``lockstep_retry``, then after
#: twice as long each time, up to this [s]: a controller held up for a while gets a handful of
#: copies, not hundreds (each one a sample in every reader's history: the side inputs keep a
#: thousand, and a state's answer needs the step before's sample still there).
MAX_RETRY_INTERVAL = 0.1


class LockstepPacer:
    """Waits for the answers to each state. A topic that does not answer within
    ``lockstep_timeout`` is counted, logged and no longer waited for until it delivers again;
    a state whose answers are missing after ``lockstep_retry`` is published again (a lost
    sample: a controller answers a repeated state with the same command). A controller that
    was only slow answers every copy; the answers to the copies are taken before the step
    (for up to ``lockstep_retry``; if one is still missing, what comes before the next state
    is taken then), so that none arrives after the next state went out and is taken for its
    answer (the robot would step with the previous command, and every later step one command
    behind).

    The answer to a state is the first command of each topic after it went out
    (:meth:`CommandInputs.open_window`). A command that answers no state comes from a
    controller's watchdog when the sim, or the state on its way, was held up for longer than
    its ``state_timeout``: safe outputs, every watchdog period until the state arrives, ahead
    of the answer. So a slow step (over :data:`SLOW_STEP` of wall time) does not take its
    first commands: once every awaited topic has sent something, what queued up is taken,
    the state goes out again, and the answers to the copy are applied (every controller has
    the state by then, its watchdog fed; an answer to the first copy is the same command).
    Before the next state goes out, what is left is taken, and that state goes out twice as
    well (its step counts from the held state's first copy). A sim held up before a state went
    out (paused, stepped by hand, in a debugger) takes what queued up meanwhile first, then
    sends that state twice.

    All of that is for unstamped commands, matched by arrival alone: an answer to a copy that
    comes after the next state went out (a controller held up just then) is still taken for
    that state's. When every awaited topic is stamped (TwistStamped, JointState efforts), the
    answer to a state is the first command stamped as it (:meth:`CommandInputs.open_window`):
    whatever else comes answers another state and is set aside, so none of the rules above is
    needed, and a run is the same run under any stall, resend or late answer.
    """

    def __init__(self, node, inputs: CommandInputs, topics: Sequence[str],
                 publish_state: Callable[[], None], running: Callable[[], bool]) -> None:
        self._node, self._inputs = node, inputs
        self._publish_state, self._running = publish_state, running
        self.topics = list(topics)      # lockstep_topics by their default names
        self.restart()
        inputs.on_resumed = self._resumed

    def restart(self) -> None:
        """As at start-up: every topic awaited again, the counts at zero (a new run)."""
        self.awaited, self._now = list(self.topics), list(self.topics)   # _now: this state's
        # Counts: timeouts, states published again, answers to those copies taken before the
        # step, steps longer than SLOW_STEP.
        self.timeouts = self.retries = self.absorbed = self.slow_steps = 0
        self._opened_at = time.monotonic()   # the last state out
        # This state: apply the answers to its copy; the next: take what came before it.
        self._send_twice = self._take_first = False
        self._stamp: tuple[int, int] | None = None   # the stamp of the state awaiting answers

    def _resumed(self, topic: str) -> None:
        if topic not in self.awaited and topic in self.topics:
            self.awaited.append(topic)

    def names(self, keys: Sequence[str]) -> list[str]:
        return [self._inputs.names[k] for k in keys]

    def wait_for_publishers(self, executor, timeout: float) -> None:
        """Until every awaited topic has a publisher (or ``timeout``)."""
        wait_for_publishers(self._node, self.names(self.awaited), executor, timeout,
                            self._running)

    @property
    def exact(self) -> bool:
        """Every awaited topic is stamped: answers are matched to their states by stamp."""
        return self._inputs.exact(self.awaited)

    def awaiting(self) -> str:
        """The awaited topics and how their answers are matched to states (start-up line)."""
        names = str(self.names(self.awaited))
        if not self.awaited:
            return names
        if self.exact:
            return names + " (each answer matched to its state by its stamp)"
        return names + (" (unstamped: answers matched by arrival, so an answer held up past "
                        "the next state can be taken for its; stamped commands, "
                        "cmd_vel_stamped and effort_stamped, are matched exactly)")

    def open(self, executor, t: float | None = None, due: Sequence[str] | None = None
             ) -> dict[str, int]:
        """Before the state of time ``t`` goes out: after a slow step (unstamped topics
        awaited), take the commands that queued up meanwhile (they answer no coming state)
        and have the state sent twice. Then await the answer of every awaited topic of
        ``due`` (the command topics whose input goes out with this state; None: all), on a
        stamped one the answer stamped ``t``. Returns the arrival counts."""
        stamp = None if t is None else split_seconds(t)
        self._now = [k for k in self.awaited if due is None or k in due]
        slow = time.monotonic() - self._opened_at > SLOW_STEP
        exact = self._inputs.exact(self._now)
        if not exact and (slow or self._take_first):
            slow = self._take_queued(executor) or slow   # held up while taking: slow too
        if slow:
            self.slow_steps += 1
        self._send_twice, self._take_first = slow and not exact, False
        self._stamp = stamp
        self._opened_at = time.monotonic()
        return self._inputs.open_window(self._now, stamp)

    def _take_queued(self, executor) -> bool:
        """Spin until no command came for :data:`QUIET` seconds, again from the start after
        a hold (a spin that took over :data:`SLOW_STEP`: what came then is taken too);
        True if there was one."""
        arrivals = self._inputs.arrivals
        held_any = False
        while True:
            held = False
            now = last = time.monotonic()
            for _ in range(1000):
                if not self._running():
                    return held_any
                before = arrivals()
                executor.spin_once(timeout_sec=QUIET)
                previous, now = now, time.monotonic()
                held = held or now - previous > SLOW_STEP
                if arrivals() != before:
                    last = now
                elif now - last >= QUIET:
                    break
            held_any = held_any or held
            if not held:
                return held_any

    def close(self, hold: bool = True) -> None:
        """The answers are in (or given up): the step is taken (matched by stamp, each
        awaited topic's command checked to be stamped as the state). With ``hold`` the
        stamps stay until each topic's next state (:meth:`CommandInputs.close_window`);
        realtime closes without."""
        self._inputs.close_window(self._now if self._inputs.exact(self._now) else (),
                                  self._stamp, self.awaited if hold else ())

    def wait_for_answers(self, executor, before: dict[str, int], limit: float, retry: float,
                         sim_time: float) -> None:
        """Until every awaited topic has answered since ``before`` (arrival counts), for up
        to ``limit`` seconds, publishing the state again after ``retry`` seconds, then after
        twice as long each time (up to :data:`MAX_RETRY_INTERVAL`)."""
        end = time.monotonic() + limit
        interval, next_retry = retry, time.monotonic() + retry
        commands = self._inputs.commands
        copies, resends, sent_at = 1, 0, self._opened_at
        exact = self._inputs.exact(self._now)
        while self._running():
            pending = [t for t in self._now if commands[t].arrivals <= before[t]]
            if not exact and not pending and resends < MAX_RESENDS and (
                    self._send_twice or time.monotonic() - sent_at > SLOW_STEP):
                # A slow step: every awaited controller has sent something, maybe a watchdog
                # output before it took the state. What queued up is taken, the state sent
                # again, and the copy's answers are applied.
                if not self._send_twice:
                    self.slow_steps += 1
                self._send_twice, self._take_first = False, True
                self._take_queued(executor)
                sent_at, resends = time.monotonic(), resends + 1
                self._publish_state()
                before = self._inputs.open_window(self._now, self._stamp)
                copies, interval, next_retry = 1, retry, sent_at + retry
                continue
            if not pending:
                if copies > 1 and not exact:
                    self._answers_to_copies(executor, before, copies, retry)
                return
            now = time.monotonic()
            if now >= end:
                self.timeouts += 1
                self._node.get_logger().warning(
                    f"lockstep: no answer on {self.names(pending)} within {limit:g} s at "
                    f"t = {sim_time:.3f} s (timeout #{self.timeouts}); not waiting for it "
                    "until it delivers again")
                for t in pending:
                    self.awaited.remove(t)
                    self._now.remove(t)
                return
            if now > next_retry:
                # The state or its answer was lost (best effort: a lossy link, or the state
                # went out before the controllers' subscriptions matched): the same state
                # again.
                self._publish_state()
                self.retries += 1
                copies += 1
                interval = min(2.0 * interval, max(retry, MAX_RETRY_INTERVAL))
                next_retry = now + interval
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
            if all(commands[t].arrivals - before[t] >= copies for t in self._now):
                break
            executor.spin_once(timeout_sec=min(0.001, max(0.0, end - time.monotonic())))
        else:   # an answer still missing: lost, or late; the next state takes what came first
            self._take_first = True
        self.absorbed += sum(max(0, commands[t].arrivals - before[t] - 1)
                             for t in self._now)


def wait_for_publishers(node, topics: Sequence[str], executor, timeout: float,
                        running: Callable[[], bool]) -> None:
    """Until every one of ``topics`` has a publisher (or ``timeout``: one warning)."""
    end = time.monotonic() + timeout
    while running() and time.monotonic() < end:
        if all(node.count_publishers(t) > 0 for t in topics):
            return
        executor.spin_once(timeout_sec=0.01)
    missing = [t for t in topics if node.count_publishers(t) == 0]
    if missing:
        node.get_logger().warning(f"no publisher on {missing} after {timeout} s: starting "
                                  "anyway")


class RealtimePacer:
    """The wall-clock end of each control period. When the sim itself overruns, the lost
    time is dropped (counted), not caught up with short periods (:func:`deadline`)."""

    def __init__(self, period: float) -> None:
        self.period = period
        self.overruns, self.dropped = 0, 0.0
        self.restart(0.0)

    def summary(self) -> str:
        return (f"{self.overruns} overruns (the sim itself later than a period end; "
                f"{self.dropped * 1e3:.1f} ms of wall time dropped, not caught up)")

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


def finish_line(steps: int, lockstep: LockstepPacer, inputs: CommandInputs, duration: float,
                timer: RunTimer) -> str:
    """The sim's last log line of a run: steps, the lockstep and command counters, speed (the
    real-time factor over the time it ran: the pauses left out, and said)."""
    wall, running = timer.wall(), timer.running()
    paused = f" ({timer.paused:.2f} s of it paused)" if timer.paused > 0.0 else ""
    return (f"duration {duration} s reached after {steps} steps "
            f"({lockstep.timeouts} lockstep timeouts, {lockstep.retries} states sent "
            f"again, {lockstep.absorbed} answers to them taken, "
            f"{inputs.stale} stale commands rejected, {inputs.not_applied} commands "
            f"after an answer not applied, {inputs.other_state} commands for another state "
            f"set aside, {lockstep.slow_steps} steps over "
            f"{SLOW_STEP * 1e3:g} ms, {inputs.mismatched} on a command of another state) "
            f"in {wall:.2f} s wall{paused}: "
            f"real-time factor {duration / running:.3f}, "
            f"CPU {timer.cpu_per_step(steps) * 1e6:.0f} us per step")
