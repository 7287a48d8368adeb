"""The sim's lockstep pacer and command inputs without middleware, on a scripted clock: a
state published again because its answer was slow is answered twice; the answer to the copy
must not be taken for the next state's answer (lockstep would then step with the previous
command, one step behind from then on, and two runs of the same inputs would differ)."""

from __future__ import annotations

import pytest

from mm_sim_bridge import pacing
from mm_sim_bridge.commands import EFFORT, CommandInputs
from mm_sim_bridge.pacing import LockstepPacer

RETRY = 0.01


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def monotonic(self) -> float:
        return self.t


class Controller:
    """Answers every copy of a state it receives with ``value(state)`` after ``delay(copy)``,
    in order (one thread: an answer never overtakes an earlier one); a copy it ``loses`` is
    never answered. Delivers through ``spin_once``, as an executor would."""

    def __init__(self, clock: Clock, inputs: CommandInputs, values: dict[int, float],
                 delays: list[float], lost: frozenset[int] = frozenset()) -> None:
        self.clock, self.inputs, self.values = clock, inputs, values
        self.delays, self.lost = list(delays), lost
        self.state = -1
        self.copies = 0                       # copies of states published, in all
        self.events: list[tuple[float, float]] = []

    def publish(self) -> None:                # the sim's publish_state
        copy = self.copies
        self.copies += 1
        if copy not in self.lost:
            delay = self.delays[copy] if copy < len(self.delays) else 0.001
            after = self.events[-1][0] + 1e-4 if self.events else 0.0
            self.events.append((max(self.clock.t + delay, after), self.values[self.state]))

    def spin_once(self, timeout_sec: float) -> None:
        if self.events and self.events[0][0] <= self.clock.t + timeout_sec:
            t, value = self.events.pop(0)
            self.clock.t = max(self.clock.t, t)
            self.inputs.on_effort((value,))
        else:
            self.clock.t += timeout_sec


class Node:
    def get_logger(self):
        class Log:
            def warning(self, text: str) -> None:
                raise AssertionError(text)
        return Log()


@pytest.fixture
def loop(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(pacing, "time", clock)

    def build(values, delays, lost=frozenset()):
        inputs = CommandInputs(lambda: None, 1, lambda: {"effort_limit": 1e3,
                                                         "command_timeout": 10.0},
                               clock.monotonic, lambda: 0.0)
        ctrl = Controller(clock, inputs, values, delays, lost)
        pacer = LockstepPacer(Node(), inputs, [EFFORT], ctrl.publish, lambda: True)

        def step(state: int) -> float:
            """Publish ``state``, wait for its answer; the command lockstep steps with."""
            ctrl.state = state
            before = inputs.arrivals()
            ctrl.publish()
            pacer.wait_for_answers(ctrl, before, 1.0, RETRY, 0.0)
            return inputs.commands[EFFORT].value[0]
        return step, ctrl, pacer, clock
    return build


def test_the_answer_to_a_copy_of_a_slow_state_is_not_the_next_states_answer(loop):
    # State 0's answer takes 25 ms: the pacer publishes it again at 20 ms; the controller
    # answers both copies, the second after the first.
    step, ctrl, pacer, _ = loop({0: 1.0, 1: 2.0, 2: 3.0}, delays=[0.025])
    assert step(0) == 1.0 and (pacer.retries, pacer.absorbed) == (1, 1)
    assert step(1) == 2.0          # not 1.0, the answer to state 0's copy
    assert step(2) == 3.0 and pacer.retries == 1


def test_slow_answers_on_consecutive_states_each_step_with_their_own(loop):
    step, ctrl, pacer, _ = loop({0: 1.0, 1: 2.0, 2: 3.0, 3: 4.0},
                                delays=[0.025, 0.001, 0.035, 0.001, 0.001, 0.001])
    assert [step(k) for k in range(4)] == [1.0, 2.0, 3.0, 4.0]
    assert (pacer.retries, pacer.absorbed) == (2, 2)   # one copy of each slow state


def test_a_lost_answer_to_a_copy_costs_one_retry_interval_and_nothing_else(loop):
    # As the first case, but the copy's answer is lost; state 1's command equals state 0's
    # (a robot holding still, or a saturated command).
    step, ctrl, pacer, clock = loop({0: 1.0, 1: 1.0, 2: 2.0}, delays=[0.025],
                                    lost=frozenset({1}))
    assert step(0) == 1.0 and (pacer.retries, pacer.absorbed) == (1, 0)
    assert clock.t == pytest.approx(0.025 + RETRY, abs=2e-3)   # waited for the copy's
    assert step(1) == 1.0 and step(2) == 2.0 and pacer.retries == 1


def test_without_retries_nothing_is_waited_for(loop):
    step, ctrl, pacer, clock = loop({k: 1.0 for k in range(5)}, delays=[0.001] * 5)
    assert [step(k) for k in range(5)] == [1.0] * 5
    assert (pacer.retries, pacer.absorbed) == (0, 0)
    assert clock.t == pytest.approx(0.005, abs=1e-3)
