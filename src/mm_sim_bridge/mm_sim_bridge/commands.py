"""The sim's command inputs: the latest valid ``/cmd_vel`` and effort command, each checked
(finite, the right length, within the effort limit, a stamped one not stale) and stamped with
the time it arrived; a rejected one is logged (one line per kind per second) and still counts
as an answer for lockstep.

In lockstep the answer to a state is the first command of each topic after the state went out
(:meth:`CommandInputs.open_window`): later ones before the step (a controller's watchdog output
sent while the sim was held up, the answers to a state sent again) are counted, not applied. On
a stamped topic (TwistStamped, JointState efforts) the answer is the first command stamped as
that state: a command stamped otherwise (a watchdog's safe output, stamped after the last state its
controller had; a late answer to an earlier state's copy) answers another state and is counted,
not applied, nor taken for the answer. That match is exact: with both topics stamped a lockstep
run is the same run under any stall, resend or late answer."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

from mm_sim_bridge.signals import DelayLine
from smc_core.timing import LogThrottle
from smc_ros import wire

CMD_VEL, EFFORT = "/cmd_vel", "/effort_controller/commands"


class Command:
    """Latest valid command of one topic, with the time it arrived at."""

    def __init__(self) -> None:
        self.value: Sequence[float] | None = None
        self.t_received = -math.inf
        self.arrivals = 0
        self.timed_out_logged = False
        #: Lockstep: the arrival count when the state went out (None: no answer awaited).
        self.window: int | None = None
        #: Lockstep, a stamped topic: the stamp ``(sec, nanosec)`` of the state awaiting its
        #: answer (None: any stamp).
        self.window_stamp: tuple[int, int] | None = None
        #: The stamp ``(sec, nanosec)`` of the command held (None: unstamped or none).
        self.stamp: tuple[int, int] | None = None
        #: ``command_delay``: the commands on their way to taking effect (D1).
        self.line = DelayLine(0.0)
        #: Commands taken (a new one each time) and the sim time the latest was taken at.
        self.taken, self.t_sim = 0, -math.inf

    def effective(self, t: float) -> tuple[Sequence[float] | None, float]:
        """The command in effect at ``t`` and its arrival time: the latest, or with a
        delay the newest that arrived at least that long before."""
        if self.line.delay <= 0.0:
            return self.value, self.t_received
        got = self.line.at(t)
        return (None, -math.inf) if got is None else (got[1], got[0])

    def clear(self) -> None:
        self.value, self.t_received, self.stamp = None, -math.inf, None
        self.line.clear()


def lockstep_keys(topics: Sequence[str], resolve: Callable[[str], str]) -> list[str]:
    """``lockstep_topics`` as command keys (:data:`CMD_VEL`, :data:`EFFORT`): each entry is a
    command topic's default name or its name after remapping (``resolve``: the node's topic
    name resolution); ``ValueError`` for anything else."""
    resolved = {resolve(k): k for k in (CMD_VEL, EFFORT)}
    keys = []
    for t in topics:
        key = t if t in (CMD_VEL, EFFORT) else resolved.get(resolve(t))
        if key is None:
            names = sorted({CMD_VEL, EFFORT, *resolved})
            raise ValueError(f"lockstep_topics = {list(topics)}: {t!r} is no command topic "
                             f"of the sim (one of {', '.join(names)})")
        keys.append(key)
    return keys


class CommandInputs:
    """Both command topics, for the arm joints ``arm_joints`` (the effort command's order).
    ``clock()`` is the clock of ``command_timeout`` (sim time in lockstep, the steady clock in
    realtime), ``sim_time()`` the world's time; ``on_arrival`` sees every answer (the realtime
    latency accounting); ``names`` maps each topic to the name it is subscribed under
    (remappings); ``stamped`` says which topics carry the stamp of the state they answer."""

    def __init__(self, logger, arm_joints: Sequence[str], params: Callable[[], dict],
                 clock: Callable[[], float], sim_time: Callable[[], float],
                 on_arrival: Callable[[str, wire.Header | None], None] | None = None) -> None:
        self.commands = {CMD_VEL: Command(), EFFORT: Command()}
        self.names = {CMD_VEL: CMD_VEL, EFFORT: EFFORT}
        self.stamped = {CMD_VEL: False, EFFORT: False}
        self.arm_joints = list(arm_joints)
        self._n_arm = len(self.arm_joints)
        self._logger, self._params = logger, params
        self._clock, self._sim_time, self.on_arrival = clock, sim_time, on_arrival
        self._throttle = LogThrottle(1.0)
        self.restart_counts()
        #: Called with a topic when it delivers after having been given up (lockstep).
        self.on_resumed: Callable[[str], None] = lambda topic: None

    def restart_counts(self) -> None:
        """The counts of a run at zero (start-up, a new run)."""
        self.stale = 0           # stamped commands rejected as stale
        self.not_applied = 0     # lockstep: commands after a state's answer, before the step
        self.other_state = 0     # lockstep, stamped: commands stamped as another state
        self.mismatched = 0      # lockstep, stamped: steps on a command of another state

    def __getitem__(self, topic: str) -> Command:
        return self.commands[topic]

    def arrivals(self) -> dict[str, int]:
        return {t: c.arrivals for t, c in self.commands.items()}

    def clear(self) -> None:
        for c in self.commands.values():
            c.clear()

    def open_window(self, topics: Sequence[str],
                    stamp: tuple[int, int] | None = None) -> dict[str, int]:
        """A state (stamped ``stamp``) goes out: the next command of each of ``topics`` is its
        answer, on a stamped topic the next one stamped ``stamp``. Returns the arrival
        counts."""
        for t in topics:
            cmd = self.commands[t]
            cmd.window = cmd.arrivals
            cmd.window_stamp = stamp if self.stamped[t] else None
        return self.arrivals()

    def exact(self, topics: Sequence[str]) -> bool:
        """Every one of ``topics`` is stamped: answers are matched to states by their stamps."""
        return all(self.stamped[t] for t in topics)

    def close_window(self, stamped: Sequence[str] = (),
                     stamp: tuple[int, int] | None = None, hold: Sequence[str] = ()) -> None:
        """The step is taken: commands are applied as they come until the next state. The
        command of each of ``stamped`` is its answer to the state stamped ``stamp``; one that
        is not (a rejected answer left the one before in place) is counted and logged.
        ``hold`` (lockstep, the topics still awaited): each of them, if stamped, takes until
        its next state only commands stamped as the last state it answered (a copy's
        answer); others are set aside (a watchdog's output arriving at a step that awaits
        nothing from it: a controller answering at its input's rate, slower than the
        steps). A topic given up (timed out) takes what comes, so that it can resume."""
        other = {self.names[t]: self.commands[t].stamp for t in stamped
                 if stamp is not None and self.commands[t].stamp != stamp}
        if other:
            self.mismatched += 1
            self._logger().warning(f"lockstep: the step of the state stamped {stamp} applies "
                                   f"commands stamped {other} (mismatch #{self.mismatched})")
        for topic, c in self.commands.items():
            c.window = None
            if topic not in hold:
                c.window_stamp = None

    def log_kind(self, key: str, text: str) -> None:
        """One warning per kind of bad input per second."""
        line = self._throttle.line(key, time.monotonic(), text)
        if line is not None:
            self._logger().warning(line)

    def accept(self, topic: str, value: Sequence[float] | None, reason: str = "",
               kind: str = "", header: wire.Header | None = None) -> None:
        cmd = self.commands[topic]
        if (cmd.window_stamp is not None and header is not None
                and (header.stamp.sec, header.stamp.nanosec) != cmd.window_stamp):
            self.other_state += 1   # answers another state: neither applied nor the answer
            return
        cmd.arrivals += 1   # an answer for lockstep even when rejected
        if cmd.window is not None and cmd.arrivals - cmd.window > 1:
            self.not_applied += 1   # this state was answered already
            return
        if value is None:
            self.log_kind(f"{topic}:{kind}", f"{self.names[topic]} command rejected: {reason}")
            return
        if self.on_arrival is not None:
            self.on_arrival(topic, header)
        if header is not None and topic == CMD_VEL and self._is_stale(header):
            return
        cmd.value, cmd.t_received = value, self._clock()
        cmd.taken, cmd.t_sim = cmd.taken + 1, self._sim_time()
        if cmd.line.delay > 0.0:
            cmd.line.push(cmd.t_received, value)
        cmd.stamp = None if header is None else (header.stamp.sec, header.stamp.nanosec)
        if cmd.timed_out_logged:
            self._logger().info(f"{self.names[topic]}: commands resumed")
            cmd.timed_out_logged = False
        self.on_resumed(topic)

    def current(self, t: float, timeout: float, effort_timeout: float
                ) -> tuple[tuple[float, float] | None, Sequence[float] | None]:
        """What one control period applies at time ``t`` (:meth:`clock`): the wheels'
        ``(v, omega)`` while the latest velocity command is at most ``timeout`` old
        (``command_timeout``) and the arm's efforts while the latest effort command is at most
        ``effort_timeout`` old; ``None`` once a command is older (the base brakes, the arm
        idles), with one warning per topic until commands resume."""
        limits = {CMD_VEL: timeout, EFFORT: effort_timeout}
        applied: dict[str, Sequence[float] | None] = {}
        for topic, cmd in self.commands.items():
            limit = limits[topic]
            value, received = cmd.effective(t)
            fresh = value is not None and t - received <= limit
            # (with a delay, a command on its way is no timeout)
            if (value is not None and not fresh and not cmd.timed_out_logged
                    and t - cmd.t_received > limit):
                name = "command_timeout" if topic == CMD_VEL else "effort_timeout"
                self._logger().warning(
                    f"{self.names[topic]}: last command {t - received:.3f} s old "
                    f"(> {name} {limit} s): "
                    f"{'braking' if topic == CMD_VEL else 'arm idle'}")
                cmd.timed_out_logged = True
            applied[topic] = value if fresh else None
        vel = applied[CMD_VEL]
        return (None if vel is None else (float(vel[0]), float(vel[1]))), applied[EFFORT]

    def set_delay(self, delay: float) -> None:
        """``command_delay`` (D1): each command takes effect this long after it arrived."""
        for cmd in self.commands.values():
            cmd.line = DelayLine(delay)

    def undecodable(self, topic: str) -> Callable[[str], None]:
        return lambda reason: self.accept(topic, None, reason, "undecodable")

    def _is_stale(self, header: wire.Header) -> bool:
        """A stamped command answering a state more than ``command_timeout`` (sim seconds)
        older than the newest one published: rejected and counted (a reconnect must not
        replay old commands)."""
        stamp = header.stamp.sec + header.stamp.nanosec * 1e-9
        now = self._sim_time()
        if stamp <= 0.0 or now - stamp <= self._params()["command_timeout"]:
            return False
        self.stale += 1
        self.log_kind("stale", f"{self.names[CMD_VEL]}: a command answering the state of "
                               f"t = {stamp:.3f} s arrived at t = {now:.3f} s: stale, rejected")
        return True

    def on_cmd_vel(self, msg: wire.TwistView) -> None:
        v = (msg.linear[0], msg.angular[2])
        if not (math.isfinite(v[0]) and math.isfinite(v[1])):
            self.accept(CMD_VEL, None, f"non-finite v/omega {list(v)}", "nonfinite",
                        msg.header)
            return
        self.accept(CMD_VEL, v, header=msg.header)

    def on_effort_state(self, msg: wire.JointStateView) -> None:
        """A JointState effort command (``effort_stamped``): the efforts by joint name, every
        arm joint once, in any order."""
        names, effort, header = msg.name, msg.effort, msg.header
        if len(effort) != len(names):
            self.accept(EFFORT, None, f"{len(names)} names but {len(effort)} efforts",
                        "length", header)
            return
        index = {n: i for i, n in enumerate(names)}
        unknown = [n for n in names if n not in self.arm_joints]
        missing = [j for j in self.arm_joints if j not in index]
        if unknown or missing or len(index) != len(names):
            self.accept(EFFORT, None, f"the efforts name {list(names)}: "
                        + (f"not arm joints {unknown}; " if unknown else "")
                        + (f"missing {missing}; " if missing else "")
                        + f"expected each of {self.arm_joints} once", "names", header)
            return
        self.on_effort(tuple(effort[index[j]] for j in self.arm_joints), header)

    def on_effort(self, data: tuple[float, ...], header: wire.Header | None = None) -> None:
        p = self._params()
        if len(data) != self._n_arm:
            self.accept(EFFORT, None, f"expected {self._n_arm} efforts, got "
                                      f"{len(data)}", "length", header)
            return
        if not all(map(math.isfinite, data)):
            self.accept(EFFORT, None, f"non-finite efforts {list(data)}", "nonfinite", header)
            return
        limit = p["effort_limit"]
        if not all(-limit <= x <= limit for x in data):
            self.log_kind(f"{EFFORT}:clamped", f"{self.names[EFFORT]}: efforts "
                                                 f"{list(data)} clamped to +-{limit} N m")
            data = tuple(min(max(x, -limit), limit) for x in data)
        self.accept(EFFORT, list(data), header=header)
