"""The sim's lockstep pacer and command inputs without middleware, on a scripted clock: a
state published again because its answer was slow is answered twice; the answer to the copy
must not be taken for the next state's answer (lockstep would then step with the previous
command, one step behind from then on, and two runs of the same inputs would differ); nor a
controller's watchdog output, sent while the sim itself was held up."""

from __future__ import annotations

import pytest

from mm_sim_bridge import pacing
from mm_sim_bridge.commands import EFFORT, CommandInputs
from mm_sim_bridge.pacing import LockstepPacer
from smc_ros import wire

RETRY = 0.006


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
        self.stamped = inputs.stamped[EFFORT]   # each command stamped as the state it answers
        self.state = -1
        self.copies = 0                       # copies of states published, in all
        self.events: list[tuple[float, float]] = []
        self.spins = 0
        self.then: list[tuple[float, float]] = []   # sent after the next answer
        #: Nanoseconds a safe output's stamp adds to the state's: the controllers stamp it
        #: with the state's time advanced by its age (smc_ros' unanswered_header).
        self.safe_ns = 250_000_000

    def publish(self) -> None:                # the sim's publish_state
        copy = self.copies
        self.copies += 1
        if copy not in self.lost:
            delay = self.delays[copy] if copy < len(self.delays) else 0.001
            after = self.events[-1][0] + 1e-4 if self.events else 0.0
            self.events.append((max(self.clock.t + delay, after), self.values[self.state],
                                self.state, 0))
        for after, value in self.then:
            self.send(after, value)
        self.then = []

    def send(self, after: float, value: float) -> None:
        """A command not answering a state (a watchdog's safe output, stamped with the last
        state's time plus :attr:`safe_ns`), ``after`` from now."""
        self.events.append((self.clock.t + after, value, self.state, self.safe_ns))
        self.events.sort(key=lambda e: e[0])

    def spin_once(self, timeout_sec: float) -> None:
        self.spins += 1
        if self.events and self.events[0][0] <= self.clock.t + timeout_sec:
            t, value, state, ns = self.events.pop(0)
            self.clock.t = max(self.clock.t, t)
            header = wire.Header(wire.Time(state, ns)) if self.stamped else None
            self.inputs.on_effort((value,), header)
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

    def build(values, delays, lost=frozenset(), stamped=False):
        inputs = CommandInputs(lambda: None, ["j"], lambda: {"effort_limit": 1e3,
                                                           "command_timeout": 10.0},
                               clock.monotonic, lambda: 0.0)
        inputs.stamped[EFFORT] = stamped
        ctrl = Controller(clock, inputs, values, delays, lost)
        pacer = LockstepPacer(Node(), inputs, [EFFORT], ctrl.publish, lambda: True)

        def step(state: int, held_before: float = 0.0, held_after: float = 0.0) -> float:
            """Publish ``state``, wait for its answer; the command lockstep steps with. The
            sim is held up (it does not spin) ``held_before`` before it publishes and
            ``held_after`` after."""
            ctrl.state = state
            clock.t += held_before
            before = pacer.open(ctrl, float(state))
            ctrl.publish()
            clock.t += held_after
            pacer.wait_for_answers(ctrl, before, 1.0, RETRY, 0.0)
            value = inputs.commands[EFFORT].value[0]
            pacer.close()
            return value
        return step, ctrl, pacer, clock, inputs
    return build


def test_the_answer_to_a_copy_of_a_slow_state_is_not_the_next_states_answer(loop):
    # State 0's answer takes 15 ms: the pacer publishes it again after 6 ms; the controller
    # answers both copies, the second after the first.
    step, ctrl, pacer, _, inputs = loop({0: 1.0, 1: 2.0, 2: 3.0}, delays=[0.015])
    assert step(0) == 1.0 and (pacer.retries, pacer.absorbed) == (1, 1)
    assert inputs.not_applied == 1   # the answer to the copy: state 0 was answered already
    assert step(1) == 2.0          # not 1.0, the answer to state 0's copy
    assert step(2) == 3.0 and pacer.retries == 1


def test_slow_answers_on_consecutive_states_each_step_with_their_own(loop):
    step, ctrl, pacer, _, _ = loop({0: 1.0, 1: 2.0, 2: 3.0, 3: 4.0},
                                delays=[0.015, 0.001, 0.017, 0.001, 0.001, 0.001])
    assert [step(k) for k in range(4)] == [1.0, 2.0, 3.0, 4.0]
    assert (pacer.retries, pacer.absorbed) == (2, 2)   # one copy of each slow state
    assert pacer.slow_steps == 0 and ctrl.copies == 4 + 2


def test_a_lost_answer_to_a_copy_costs_one_retry_interval_and_nothing_else(loop):
    # As the first case, but the copy's answer is lost; state 1's command equals state 0's
    # (a robot holding still, or a saturated command).
    step, ctrl, pacer, clock, _ = loop({0: 1.0, 1: 1.0, 2: 2.0}, delays=[0.015],
                                    lost=frozenset({1}))
    assert step(0) == 1.0 and (pacer.retries, pacer.absorbed) == (1, 0)
    assert clock.t == pytest.approx(0.015 + RETRY, abs=2e-3)   # waited for the copy's
    assert step(1) == 1.0 and step(2) == 2.0 and pacer.retries == 1


def test_without_retries_nothing_is_waited_for(loop):
    step, ctrl, pacer, clock, _ = loop({k: 1.0 for k in range(5)}, delays=[0.001] * 5)
    assert [step(k) for k in range(5)] == [1.0] * 5
    assert (pacer.retries, pacer.absorbed) == (0, 0)
    assert clock.t == pytest.approx(0.005, abs=1e-3)


def test_a_watchdog_output_sent_while_the_sim_was_held_up_after_publishing_is_not_applied(loop):
    # The sim stops for 0.4 s right after state 1 went out: the controller answered it at
    # 1 ms, then its watchdog sent the safe output (0.0) at 0.25 s; both wait in the queue.
    step, ctrl, pacer, _, inputs = loop({0: 1.0, 1: 2.0, 2: 3.0}, delays=[0.001] * 3)
    assert step(0) == 1.0
    ctrl.then = [(0.25, 0.0)]
    assert step(1, held_after=0.4) == 2.0           # the answer, not the later safe output
    # The slow step: the safe output is taken before state 2 goes out, not as its answer.
    assert step(2) == 3.0 and not ctrl.events
    # State 1 went out twice, and so does state 2: its step counts from state 1's first copy.
    assert pacer.retries == 0 and pacer.slow_steps == 2 and ctrl.copies == 5


def test_a_watchdog_output_sent_while_the_sim_was_held_up_before_publishing_is_taken_first(
        loop):
    step, ctrl, pacer, _, inputs = loop({0: 1.0, 1: 2.0}, delays=[0.001] * 2)
    assert step(0) == 1.0
    for k in range(5):                              # tripped from 0.25 s, every 20 ms
        ctrl.send(0.26 + 0.02 * k, 0.0)
    assert step(1, held_before=0.4) == 2.0
    assert (pacer.slow_steps, inputs.not_applied, pacer.retries) == (1, 0, 0)


def test_a_watchdog_output_ahead_of_the_answer_is_not_applied(loop):
    # The sim stops right after state 1 went out, before the controller took it: its
    # watchdog sends the safe output (0.0) at 0.25 s, and it answers once the sim resumes.
    step, ctrl, pacer, _, inputs = loop({0: 1.0, 1: 2.0, 2: 3.0},
                                        delays=[0.001, 0.41, 0.001, 0.001])
    assert step(0) == 1.0
    ctrl.then = [(0.25, 0.0)]
    # The safe output is the first command after state 1; the step was slow: the state goes
    # out again and the answer (to the first copy or to the second: the same) is applied.
    assert step(1, held_after=0.4) == 2.0
    assert step(2) == 3.0 and not ctrl.events
    assert inputs.not_applied == 0 and ctrl.copies == 5


def test_a_step_on_time_costs_no_extra_spin(loop):
    step, ctrl, pacer, _, _ = loop({k: float(k) for k in range(4)}, delays=[0.001] * 4)
    assert [step(k) for k in range(4)] == [0.0, 1.0, 2.0, 3.0]
    assert ctrl.spins == 4 and pacer.slow_steps == 0


def test_in_lockstep_the_first_command_after_a_state_is_its_answer():
    inputs = CommandInputs(lambda: None, ["j"], lambda: {"effort_limit": 1e3}, lambda: 0.0,
                           lambda: 0.0)
    inputs.open_window([EFFORT])
    inputs.on_effort((2.0,))          # the answer
    inputs.on_effort((0.0,))          # a watchdog's safe output taken in the same wait
    assert inputs[EFFORT].value == [2.0] and inputs.not_applied == 1
    inputs.close_window()
    inputs.on_effort((5.0,))          # between steps (and in realtime): the latest wins
    assert inputs[EFFORT].value == [5.0] and inputs[EFFORT].arrivals == 3


def test_an_answer_to_a_copy_later_than_lockstep_retry_is_taken_before_the_next_state(loop):
    # State 0's answer comes at 11 ms (after its copy at 10 ms); the copy's answer at 22 ms,
    # later than the 6 ms the pacer waits for it: the next state takes it first.
    step, ctrl, pacer, clock, _ = loop({0: 1.0, 1: 2.0, 2: 3.0}, delays=[0.011, 0.012])
    assert step(0) == 1.0 and (pacer.retries, pacer.absorbed) == (1, 0)
    assert clock.t < 0.02 and pacer.slow_steps == 0
    assert step(1) == 2.0 and step(2) == 3.0


@pytest.mark.parametrize("stamped", [False, True])
def test_an_answer_to_a_copy_held_up_past_the_next_state_is_set_aside_when_stamped(
        loop, stamped):
    # The cause of #39's parted run: state 0's answer comes at 11 ms (after its copy at 6 ms);
    # the controller is held up and answers the copy at 40 ms, after state 1 went out (at
    # about 22 ms, past the wait for the copies' answers and the quiet before a state), and
    # ahead of state 1's answer. Unstamped, nothing tells the two apart: state 1 steps with
    # state 0's command. Stamped, the copy's answer is stamped as state 0: set aside.
    step, ctrl, pacer, clock, inputs = loop({0: 1.0, 1: 2.0, 2: 3.0},
                                            delays=[0.011, 0.034], stamped=stamped)
    assert step(0) == 1.0 and pacer.retries == 1 and clock.t < 0.03
    if not stamped:
        assert step(1) == 1.0
        return
    assert step(1) == 2.0 and step(2) == 3.0
    # the copy's answer, and those to state 1's copies (it waited 18 ms for its answer)
    assert inputs.other_state == 1 + pacer.retries - 1 and pacer.absorbed == 0


def test_stamped_watchdog_outputs_around_a_held_up_sim_are_set_aside(loop):
    # Held up before state 1 went out (the safe outputs, stamped as state 0, wait in the
    # queue) and after (another after the answer, stamped as state 1): every state steps
    # with its own answer, no state is sent twice, nothing queued is taken first.
    step, ctrl, pacer, _, inputs = loop({0: 1.0, 1: 2.0, 2: 3.0}, delays=[0.001] * 3,
                                        stamped=True)
    assert step(0) == 1.0
    for k in range(5):
        ctrl.send(0.26 + 0.02 * k, 0.0)
    ctrl.then = [(0.25, 0.0)]
    assert step(1, held_before=0.4, held_after=0.4) == 2.0
    assert step(2) == 3.0 and not ctrl.events
    # The five before state 1, and the one after its answer (stamped as state 1, taken in
    # state 2's wait): set aside.
    assert ctrl.copies == 3 and pacer.retries == 0 and inputs.other_state == 6
    assert inputs.not_applied == 0 and pacer.absorbed == 0


@pytest.mark.parametrize("safe_ns", [0, 250_000_000])
def test_a_lost_answer_then_a_watchdog_output_stamped_as_the_state_was_taken_for_it(
        loop, safe_ns):
    # #39's parted runs: state 0's answer is lost (sent before the sim's command reader had
    # matched the controller's writer); the sim is held up for 0.4 s right after publishing,
    # and meanwhile the controller's watchdog trips and sends its safe output (0.0) at 0.25 s.
    # Stamped as the state (the watchdog's stamp before the fix), the safe output was the
    # first command stamped as state 0: taken for its answer, the step ran on it. Stamped with
    # the state's time advanced by its age, it is set aside; the copy's answer is taken.
    step, ctrl, pacer, _, inputs = loop({0: 1.0, 1: 2.0}, delays=[0.001] * 3,
                                        lost=frozenset({0}), stamped=True)
    ctrl.safe_ns = safe_ns
    ctrl.then = [(0.25, 0.0)]
    if safe_ns == 0:
        assert step(0, held_after=0.4) == 0.0 and pacer.retries == 0
        return
    assert step(0, held_after=0.4) == 1.0 and step(1) == 2.0
    assert pacer.retries == 1 and inputs.other_state == 1 and inputs.not_applied == 0


def test_a_step_on_a_command_of_another_state_is_counted_and_logged(monkeypatch):
    # A stamped answer rejected (non-finite) still answers the state, and leaves the command
    # before in place: the step runs on it, and says so.
    lines: list[str] = []

    class Logging:
        def get_logger(self):
            class Log:
                def warning(self, text: str) -> None:
                    lines.append(text)
            return Log()

    inputs = CommandInputs(Logging().get_logger, ["j"],
                           lambda: {"effort_limit": 1e3, "command_timeout": 10.0},
                           lambda: 0.0, lambda: 0.0)
    inputs.stamped[EFFORT] = True
    pacer = LockstepPacer(Logging(), inputs, [EFFORT], lambda: None, lambda: True)
    for k, value in enumerate((1.0, float("nan"), 3.0)):
        pacer.open(None, float(k))
        inputs.on_effort((value,), wire.Header(wire.Time(k, 0)))
        pacer.close()
        assert inputs[EFFORT].value == [3.0 if k == 2 else 1.0]
    assert inputs.mismatched == 1
    assert [t for t in lines if t.startswith("lockstep:")] == [
        "lockstep: the step of the state stamped (1, 0) applies commands stamped "
        "{'/effort_controller/commands': (0, 0)} (mismatch #1)"]


def test_a_state_awaits_only_the_answers_to_the_inputs_it_carries(monkeypatch):
    """Odometry at 50 Hz, joint states every period: a state without odometry awaits the
    arm's answer only (the platform answers its odometry, at its rate); no timeout, no wait
    for /cmd_vel. A state with both awaits both."""
    from mm_sim_bridge.commands import CMD_VEL

    clock = Clock()
    monkeypatch.setattr(pacing, "time", clock)
    inputs = CommandInputs(lambda: None, ["j"], lambda: {"effort_limit": 1e3,
                                                       "command_timeout": 10.0},
                           clock.monotonic, lambda: 0.0)
    ctrl = Controller(clock, inputs, {k: float(k) for k in range(3)}, [0.001] * 3)
    pacer = LockstepPacer(Node(), inputs, [CMD_VEL, EFFORT], ctrl.publish, lambda: True)
    for state in range(3):   # the Node's logger fails the test on a timeout warning
        ctrl.state = state
        before = pacer.open(ctrl, float(state), due=[EFFORT])
        ctrl.publish()
        pacer.wait_for_answers(ctrl, before, 1.0, RETRY, 0.0)
        pacer.close()
        assert inputs.commands[EFFORT].value[0] == state
    assert (pacer.timeouts, pacer.retries) == (0, 0) and clock.t < 0.01
    ctrl.state = 3
    ctrl.values[3] = 3.0
    before = pacer.open(ctrl, 3.0, due=[CMD_VEL, EFFORT])   # no /cmd_vel answer comes
    ctrl.publish()
    with pytest.raises(AssertionError, match=r"no answer on \['/cmd_vel'\]"):
        pacer.wait_for_answers(ctrl, before, 0.05, RETRY, 0.0)


def test_between_its_states_a_stamped_topic_takes_only_its_last_states_answers():
    """Joint states every other step: at a step that awaits no effort, a safe output (its
    stamp the last state's plus its age) arriving is set aside, not applied; a copy's answer
    (the last state's stamp) is taken. Realtime (no hold) takes whatever comes."""
    for hold, applied in ((True, 1.0), (False, 9.0)):
        inputs = CommandInputs(lambda: None, ["j"], lambda: {"effort_limit": 1e3,
                                                           "command_timeout": 10.0},
                               lambda: 0.0, lambda: 0.0)
        inputs.stamped[EFFORT] = True
        state = (0, 2_000_000)
        inputs.open_window([EFFORT], state)
        inputs.on_effort((1.0,), wire.Header(wire.Time(*state)))
        inputs.close_window([EFFORT], state, hold=[EFFORT] if hold else [])
        inputs.open_window([], (0, 3_000_000))   # the next step: no joint state, none due
        inputs.on_effort((1.0,), wire.Header(wire.Time(*state)))            # a copy's answer
        inputs.on_effort((9.0,), wire.Header(wire.Time(0, 252_000_000)))   # a safe output
        assert inputs.commands[EFFORT].value == [applied]
        assert inputs.other_state == (1 if hold else 0)



def test_a_stamped_topic_given_up_takes_what_comes_and_resumes(monkeypatch):
    """Lockstep gave up on the efforts (a controller stopped answering: timeout): at the
    steps after, its commands, stamped as newer states, are taken (it resumes and is awaited
    again), not set aside as answers to another state."""
    clock = Clock()
    monkeypatch.setattr(pacing, "time", clock)
    inputs = CommandInputs(lambda: None, ["j"], lambda: {"effort_limit": 1e3,
                                                       "command_timeout": 10.0},
                           clock.monotonic, lambda: 0.0)
    inputs.stamped[EFFORT] = True

    class Quiet(Node):
        def get_logger(self):
            class Log:
                def warning(self, text: str) -> None:
                    pass
            return Log()

    ctrl = Controller(clock, inputs, {0: 1.0}, [0.001], lost=frozenset({0}))
    pacer = LockstepPacer(Quiet(), inputs, [EFFORT], ctrl.publish, lambda: True)
    ctrl.state = 0
    before = pacer.open(ctrl, 0.0)
    ctrl.publish()
    pacer.wait_for_answers(ctrl, before, 0.02, 1.0, 0.0)   # no answer: given up
    pacer.close()
    assert pacer.timeouts == 1 and pacer.awaited == []
    pacer.open(ctrl, 0.001)
    inputs.on_effort((5.0,), wire.Header(wire.Time(0, 1_000_000)))   # the controller is back
    pacer.close()
    assert inputs.commands[EFFORT].value == [5.0] and pacer.awaited == [EFFORT]
    assert inputs.other_state == 0
