"""Base class of the two controller nodes: everything that is not the law's own conversion.

It declares the parameters (:class:`~smc_ros.node_params.ParameterBinder`), keeps the
reference time (:class:`~smc_core.timing.StepClock`), runs the stale-input watchdog on the
steady clock (so it also fires when a simulator and its ``/clock`` die), publishes ``~/state``
(mm_interfaces/SlidingModeState) and routes every failure to the subclass's safe output.

The per-step inputs and commands are read and written as bytes through :mod:`smc_ros.wire`
(headers here are its ``Header`` views or rclpy Headers alike: only ``stamp.sec``,
``stamp.nanosec`` and ``frame_id`` are read); ``~/state`` is an ordinary message.
"""

from __future__ import annotations

import re
import time
from collections.abc import Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from mm_interfaces.msg import SlidingModeState
from smc_core.params import NodeValues, ParamGroup, ParamSpec
from smc_core.timing import LogThrottle, StepClock, Watchdog
from smc_ros import wire
from smc_ros.markers import MarkerOutput
from smc_ros.node_params import ParameterBinder
from smc_ros.outputs import ControllerOutputs
from smc_ros.qos import LATEST
from smc_ros.topics import (
    SilentInput,
    create_wire_subscription,
    flush_publishers,
    stamp_seconds,
)

#: Parameters every controller node has.
COMMON_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("state_timeout", 0.25, "state input older than this [s, steady clock] trips the "
              "watchdog (safe output until fresh input arrives)", lo=1e-3, hi=3600.0),
    ParamSpec("publish_state", True, "publish ~/state (SlidingModeState) every step "
              "(built only while a reader is matched)"),
    ParamSpec("time_source", "stamp", "time of a state input: its header stamp (a stamp "
              "going back, to 0 included, is a reset) or the node clock at arrival (for "
              "drivers that do not stamp; sim time with use_sim_time)",
              choices=("stamp", "clock"), read_only=True),
)

COMMON = ParamGroup("", COMMON_SPECS)

WATCHDOG_PERIOD = 0.02
#: At most one "watchdog tripped" and one "control resumed" line per this many seconds.
WATCHDOG_LOG_PERIOD = 5.0
#: Seconds without any state input before :class:`SilentInput` says why.
SILENT_AFTER = 5.0
#: This many zero stamps in a row: the state input is taken to carry no stamps (warned once).
UNSTAMPED_AFTER = 50


class SlidingModeControllerNode(ControllerOutputs, Node):
    """Subclasses implement ``validate_parameters(values, previous) -> prepared`` (raising
    ``ValueError``), ``install_parameters(values, previous, prepared)`` and
    ``send_safe(reason, status, header)``, and call :meth:`bind_parameters` at the end of
    their own construction."""

    def __init__(self, name: str, **kwargs: Any):
        super().__init__(name, **kwargs)
        self._last_header = wire.Header(wire.Time(0, 0))
        self._last_input_at: float | None = None   # steady time the latest state came
        self._zero_stamps = 0
        self.step_clock = StepClock()
        self._throttle = LogThrottle(1.0)   # bad-input lines
        self._watchdog_log = LogThrottle(WATCHDOG_LOG_PERIOD)
        self.watchdog = Watchdog(COMMON_SPECS[0].default, WATCHDOG_PERIOD)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.publish_state_enabled = True
        self._time_source = "stamp"
        self._silence: SilentInput | None = None
        self.init_outputs()
        self.markers = MarkerOutput(self)   # what the controller aims at, for 3D viewers
        self.create_timer(WATCHDOG_PERIOD, self._on_watchdog_timer, clock=self._steady)

    def on_repeat(self) -> bool:
        """The same state input again (a simulator republishing a state whose answer was
        lost): the same command again, not a second step of the law at the same time.
        False when there is no answer to repeat (the input was rejected): process it."""
        if self._answer is None:
            return False
        self._feed_watchdog()
        self._counter.publish(self.cmd_pub, self._answer)
        return True

    def _feed_watchdog(self) -> None:
        if self.watchdog.feed(self.steady_now()):
            line = self._watchdog_log.line("watchdog-resumed", self.steady_now(),
                                           "fresh state input: control resumed")
            if line is not None:
                self.get_logger().info(line)

    def destroy_node(self) -> None:
        self.release_polled_inputs()   # destroyed with the node's own
        flush_publishers(self)
        print(f"{self.get_name()}: published {self._counter.counts}", flush=True)
        super().destroy_node()

    # -- parameters -------------------------------------------------------------------------
    def start_up_value(self, name: str, default: Any) -> Any:
        """A parameter's start-up override before the parameters are bound (a node that
        needs one to build what checks the others: the arm's model)."""
        override = getattr(self, "_parameter_overrides", {}).get(name)
        return default if override is None else override.value

    def bind_parameters(self, groups: Sequence[ParamGroup]) -> None:
        """Declare the node's groups after the common parameters, validate the start-up
        values and install them (raises ``ValueError`` naming every invalid one)."""
        self.binder = ParameterBinder(self, [COMMON, *groups], self.validate_parameters,
                                      self._install)

    def _install(self, values: NodeValues, previous: NodeValues | None,
                 prepared: Any) -> None:
        self.watchdog.timeout = float(values.state_timeout)
        self.publish_state_enabled = bool(values.publish_state)
        self._time_source = values.time_source
        self.install_parameters(values, previous, prepared)

    def validate_parameters(self, values: NodeValues, previous: NodeValues | None) -> Any:
        """What a change needs (the candidate law), built without installing it; raises
        ``ValueError`` with the reason to reject it. ``previous`` is None at start-up."""
        raise NotImplementedError

    def install_parameters(self, values: NodeValues, previous: NodeValues | None,
                           prepared: Any) -> None:
        raise NotImplementedError

    @property
    def params(self) -> NodeValues:
        return self.binder.values

    # -- time -------------------------------------------------------------------------------
    @staticmethod
    def steady_now() -> float:
        """Steady time [s]: CLOCK_MONOTONIC, the clock of rcl's steady time (read directly:
        an rclpy ``Clock.now()`` is much slower)."""
        return time.monotonic()

    def unanswered_header(self) -> wire.Header:
        """The header of an output that answers no state input (the watchdog's, an
        undecodable input's, the last one on the way out): the latest state's frame, stamped
        with that state's time advanced by the steady time since it came (at least 1 ns):
        the inputs' clock now, as far as this node can tell; zero before any input.

        Never the stamp of the state itself: a lockstep simulator takes the first command
        stamped as a state for its answer, and when the answer was lost (sent before the
        sim's reader had matched this writer) a safe output stamped as that state, sent while
        the sim was held up, was taken for it (#39, the parted runs)."""
        last = self._last_header
        if self._last_input_at is None:
            return last
        age = max(1, round((self.steady_now() - self._last_input_at) * 1e9))
        ns = last.stamp.sec * 1_000_000_000 + last.stamp.nanosec + age
        return wire.Header(wire.Time(*divmod(ns, 1_000_000_000)), last.frame_id)

    def input_time(self, header: wire.Header) -> float:
        """The time of a state input: its stamp (``time_source: stamp``, zero included, as a
        simulator's first state after start or reset is stamped 0) or the node clock at
        arrival (``time_source: clock``; sim time with ``use_sim_time``)."""
        if self._time_source == "clock":
            return self.get_clock().now().nanoseconds * 1e-9
        t = stamp_seconds(header.stamp)
        if t == 0.0:
            self._zero_stamps += 1
            if self._zero_stamps == UNSTAMPED_AFTER:
                self.get_logger().warning(
                    f"{UNSTAMPED_AFTER} state inputs in a row are stamped 0: the reference "
                    "time does not advance (references hold still); stamp the state messages "
                    "or set time_source: clock")
        else:
            self._zero_stamps = 0
        return t

    def accept_input(self, header: wire.Header) -> tuple[float, float]:
        """Feed the watchdog and advance the step clock; returns ``(t, dt)``. A time older
        than the previous one (a simulator reset, a bag replayed again) restarts the reference
        time and calls :meth:`on_time_reset`, with one warning."""
        self._feed_watchdog()
        self._last_header, self._last_input_at = header, self.steady_now()
        stamp = self.input_time(header)
        previous = self.step_clock.last
        t, dt, backwards = self.step_clock.advance(stamp)
        if backwards:
            self.get_logger().warning(
                f"input time went backwards ({previous:.3f} -> {stamp:.3f} s): reference "
                "time and law state reset", throttle_duration_sec=1.0)
            self.on_time_reset()
        return t, dt

    def on_time_reset(self) -> None:
        """Hook: forget integrator states and streamed references."""

    # -- safety -----------------------------------------------------------------------------
    def send_safe(self, reason: str, status: int, header: wire.Header) -> None:
        raise NotImplementedError

    def reject_input(self, reason: str, header: wire.Header, kind: str = "") -> None:
        """Log (one line per ``kind`` per second) and send the safe output."""
        key = kind or re.sub(r"\[.*?\]|\(.*?\)|[-+]?\d[\d.e+-]*|nan|inf", "#", reason)
        line = self._throttle.line(key, self.steady_now(),
                                   f"input rejected: {reason}; safe output sent")
        if line is not None:
            self.get_logger().warning(line)
        self._answer = None
        self.send_safe(reason, SlidingModeState.STATUS_INVALID_INPUT, header)

    def subscribe_state(self, msg_type: type, topic: str, decode, callback) -> None:
        """The state input, read as bytes (:func:`create_wire_subscription`: latest wins, a
        repeated state gets its answer again), watched for silence (:class:`SilentInput`)."""
        sub = create_wire_subscription(self, msg_type, topic, decode, callback, LATEST,
                                       self.on_undecodable, on_repeat=self.on_repeat)
        self._silence = SilentInput(self, sub.topic_name, SILENT_AFTER)

    def _on_watchdog_timer(self) -> None:
        if self.watchdog.last_arrival is None and self._silence is not None:
            self._silence.check(self.steady_now())
        was_tripped = self.watchdog.tripped
        age = self.watchdog.check(self.steady_now())
        if age is None:
            return
        reason = f"state input stale for {age:.3f} s (state_timeout {self.watchdog.timeout} s)"
        if not was_tripped:
            # Rate-limited, with its resumption: a simulator stepped by hand while paused
            # trips and resumes the watchdog at every step.
            line = self._watchdog_log.line("watchdog-tripped", self.steady_now(),
                                       f"watchdog tripped: {reason}; safe output sent")
            if line is not None:
                self.get_logger().warning(line)
        # The answer is kept: the same state sent again after a pause (a lockstep sim held
        # up) gets the same command, not a second step of the law at the same time.
        self.send_safe(reason, SlidingModeState.STATUS_WATCHDOG, self.unanswered_header())

    def on_undecodable(self, reason: str) -> None:
        """Bytes on the state topic that are no valid message: safe output."""
        self.reject_input(reason, self.unanswered_header(), kind="undecodable")

def floats(values) -> list[float]:
    """A numpy array or a sequence of numbers as a message's ``float64[]``."""
    return [float(v) for v in values]


def bools(values) -> list[bool]:
    return [bool(v) for v in values]
