"""Running an rclpy node as an executable: init, fastest executor, clean shutdown.

SIGINT and SIGTERM both end the spin cleanly (rclpy's signal handlers), after which the node
gets a chance to publish a last safe command through ``on_shutdown``.
"""

from __future__ import annotations

import atexit
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from smc_ros.node_params import unknown_overrides

#: References and trajectories (sporadic; each one matters): reliable, keep last 10
#: (ros2_controllers' default).
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: Per-step inputs (a controller's state input): the latest sample wins. Best effort matches
#: reliable and best-effort (sensor-data) publishers alike and never waits for a repair: over
#: a lossy link one lost sample would otherwise hold back every later one until the writer's
#: next heartbeat, and a reconnect would deliver a burst of old samples. Depth 1: never a
#: backlog (ros2_controllers' realtime buffers do the same).
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                    history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: The sim's command inputs: best effort as :data:`LATEST` (a lost command is replaced by the
#: next one, never repaired late), but ten kept, so that in lockstep the first command after
#: a state (its answer) is not overwritten by a later one before the sim takes it.
COMMANDS_IN = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: Per-step outputs (states, diagnostics): reliable with a deep history, so a reliable reader
#: that falls behind for a while (a recorder, a plotting tool) still gets every sample.
RELIABLE_PUB = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: A command older than this is worth nothing [s]: it is dropped from the writer's history.
#: Twice the sim's default command_timeout: a recorder that falls that far behind on a
#: loaded machine still takes every command (at 0.5 s one demo run in ten under heavy load
#: lost 53 /cmd_vel samples).
COMMAND_LIFESPAN = 1.0

#: Commands (``/cmd_vel``, efforts): as :data:`RELIABLE_PUB` (a recorder still takes every
#: one), but each sample expires after :data:`COMMAND_LIFESPAN`, so a reliable reader (a
#: robot's own controller) that reconnects after a partition never gets old commands.
COMMAND_PUB = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE,
                         lifespan=Duration(seconds=COMMAND_LIFESPAN))


#: ``/robot_description`` (robot_state_publisher's QoS): reliable, transient local, the
#: latest kept for a subscriber that comes later.
DESCRIPTION = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: ``MM_SMC_EXECUTOR=single`` forces rclpy's SingleThreadedExecutor.
EXECUTOR_ENV = "MM_SMC_EXECUTOR"


def destroyed_on_failure(init: Callable[..., None]) -> Callable[..., None]:
    """For a node's ``__init__``: should it raise (an invalid parameter, a robot that does
    not build), the parts made so far are destroyed before the exception goes on. Left to the
    garbage collector, a half-built node is destroyed at some later moment, after its
    context may be shut down, and Fast DDS's participant teardown can then wait forever for
    its listener (seen once: a test process spinning in ``DomainParticipant::set_listener``)."""
    import functools

    @functools.wraps(init)
    def wrapper(self, *args: Any, **kwargs: Any) -> None:
        try:
            init(self, *args, **kwargs)
        except BaseException:
            try:
                Node.destroy_node(self)
            except Exception:   # the rcl node itself was never made: nothing to destroy
                pass
            raise
    return wrapper


def make_executor(context=None):
    """The fastest executor the installed rclpy has (for ``context``, default the global one):
    ``rclpy.experimental.EventsExecutor`` (rclpy >= 7.1, Jazzy), else the
    SingleThreadedExecutor.

    Every loop of the suite calls ``spin_once(timeout)`` and checks a :class:`StopFlag`
    between calls: the EventsExecutor's ``spin()`` (rclpy 7.1) busy-loops and ignores
    SIGINT/SIGTERM, its ``spin_once`` does neither. The SingleThreadedExecutor rebuilds its
    wait set on every call; ``make bench`` prints what a message in and out of a node costs
    with each.
    """
    import os

    if os.environ.get(EXECUTOR_ENV, "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:
            pass
    return SingleThreadedExecutor(context=context)


def stamp_seconds(stamp) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


#: Seconds a stopping process waits at most for its readers' acknowledgements (all
#: publishers together): long enough for a live recorder that is behind to take everything.
FLUSH_TIMEOUT = 10.0


def flush_publishers(node: Node, timeout: float = FLUSH_TIMEOUT) -> None:
    """Wait until every reliable reader has acknowledged what ``node`` published, so nothing
    a stopping process sent (its final safe command, the end of a run a recorder is still
    taking) is lost with it. Returns as soon as all is acknowledged; ``timeout`` bounds the
    whole wait for a reader that never will (one whose process was killed stays matched
    until its lease runs out)."""
    import time

    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    for pub in list(node.publishers):
        left = deadline - time.monotonic()
        if left <= 0.0:
            break
        try:
            pub.wait_for_all_acked(Duration(seconds=left))
        except Exception:
            pass


def create_matched_publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile,
                             **kwargs: Any):
    """A publisher that logs each change of its matched subscriber count
    (``/joint_states: 2 subscriber(s)``): an operator sees the consumers (a simulator, a
    robot's controller, a recorder) connect and go, and a supervisor knows a message
    published now reaches them (a reader can see a writer before that writer has matched
    it; the first messages would then be lost to it)."""
    pub = None

    def matched(status) -> None:
        node.get_logger().info(f"{pub.topic_name if pub else topic}: "
                               f"{status.current_count} subscriber(s)")

    pub = node.create_publisher(msg_type, topic, qos,
                                event_callbacks=PublisherEventCallbacks(matched=matched),
                                **kwargs)
    return pub


def ros_type_name(msg_type: type) -> str:
    """``pkg/msg/Type`` of an rclpy message class (as the graph names it)."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def input_events(node: Node, topic: str, msg_type: type,
                 fix: str = "") -> SubscriptionEventCallbacks:
    """Event callbacks that say, in one warning each, when a publisher on ``topic`` cannot be
    matched: an incompatible QoS (the policy named) or another message type (``fix`` says
    what to change)."""
    from rclpy.qos import qos_policy_name_from_kind

    topic = node.resolve_topic_name(topic)   # as remapped
    type_name = ros_type_name(msg_type)

    def qos(status) -> None:
        policy = qos_policy_name_from_kind(status.last_policy_kind)
        node.get_logger().warning(
            f"{topic}: a publisher's QoS is incompatible with this subscription ({policy}; "
            f"{status.total_count} so far): nothing from it arrives. Make them compatible, "
            f"e.g. with the parameter qos_overrides.{topic}.subscription.{policy.lower()}")

    def wrong_type(status) -> None:
        node.get_logger().warning(
            f"{topic}: a publisher offers another message type than {type_name} "
            f"({status.total_count} so far): nothing from it arrives"
            + (f"; {fix}" if fix else ""))

    return SubscriptionEventCallbacks(incompatible_qos=qos, incompatible_type=wrong_type)


def create_wire_subscription(node: Node, msg_type: type, topic: str,
                             decode: Callable[[bytes], Any], callback: Callable[[Any], None],
                             qos: QoSProfile, on_error: Callable[[str], None],
                             on_repeat: Callable[[], bool] | None = None, fix: str = ""):
    """Subscribe to ``topic`` as serialized bytes and hand ``callback`` the
    :mod:`smc_core.wire` view ``decode`` makes of them (the per-step path: no rclpy message
    conversion). Another encapsulation than plain CDR LE goes through rclpy's deserializer
    to the same view; bytes that are no valid ``msg_type`` go to ``on_error`` with the
    reason. With ``on_repeat``, a message identical to the previous one (a simulator
    publishing the same state again because the answer was lost) goes there first; it is
    processed as usual unless ``on_repeat()`` returns True (it answered).
    The QoS can be overridden by parameters (``qos_overrides.<topic>.subscription.*``);
    an unmatched publisher (QoS or type) is reported by :func:`input_events`."""
    from rclpy.qos_overriding_options import QoSOverridingOptions
    from rclpy.serialization import deserialize_message

    from smc_core.wire import UnsupportedEncodingError, WireError, view_of

    last = [b""]

    def take(data: bytes) -> None:
        if on_repeat is not None:
            if data == last[0] and on_repeat():
                return
            last[0] = data
        try:
            view = decode(data)
        except UnsupportedEncodingError:
            try:
                view = view_of(deserialize_message(data, msg_type))
            except Exception as exc:
                on_error(f"undecodable {msg_type.__name__} ({len(data)} bytes): {exc}")
                return
        except WireError as exc:
            on_error(f"malformed {msg_type.__name__} ({len(data)} bytes): {exc}")
            return
        callback(view)

    sub = node.create_subscription(
        msg_type, topic, take, qos, raw=True,
        event_callbacks=input_events(node, topic, msg_type, fix),
        qos_overriding_options=QoSOverridingOptions.with_default_policies())
    watch_publisher_types(node, sub.topic_name, msg_type, fix)
    return sub


def watch_publisher_types(node: Node, topic: str, msg_type: type, fix: str = "",
                          period: float = 1.0) -> None:
    """Once a second, look in the graph for publishers of ``topic`` with another message
    type (DDS matches nothing between them, and Fast DDS raises no event for it): one
    warning per such publisher, naming it, its type and ``fix``."""
    type_name = ros_type_name(msg_type)
    seen: set[tuple[str, str]] = set()

    def check() -> None:
        for info in node.get_publishers_info_by_topic(topic):
            key = (f"{info.node_namespace.rstrip('/')}/{info.node_name}", info.topic_type)
            if info.topic_type != type_name and key not in seen:
                seen.add(key)
                node.get_logger().warning(
                    f"{topic}: {key[0]} publishes {info.topic_type}, this node subscribes "
                    f"{type_name}: nothing from it arrives" + (f"; {fix}" if fix else ""))

    node.create_timer(period, check)


class PublishCounter:
    """Publish and count per topic (nodes print the counts at exit, to check recordings)."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}
        self._names: dict[Any, str] = {}

    def publish(self, pub, msg) -> None:
        pub.publish(msg)
        name = self._names.get(pub)
        if name is None:   # Publisher.topic_name calls into rcl: look it up once
            name = self._names[pub] = pub.topic_name
        self.counts[name] = self.counts.get(name, 0) + 1


class StopFlag:
    """SIGINT/SIGTERM set a flag instead of raising in the middle of a callback (rclpy's own
    handler turns SIGINT into KeyboardInterrupt at an arbitrary point, e.g. between a publish
    and its bookkeeping). Spin loops poll :attr:`requested`."""

    #: A signal this long after the first one means the graceful stop is stuck: the process
    #: then ends with the signal's default action (as a supervisor escalating SIGINT ->
    #: SIGTERM expects). Repeats within this time are part of the same stop.
    FORCE_AFTER = 2.0

    def __init__(self) -> None:
        self.requested = False
        self._first: float | None = None
        signal.signal(signal.SIGINT, self._set)
        signal.signal(signal.SIGTERM, self._set)
        atexit.register(self.finish)   # atexit runs before Python drops the signal handlers

    def _set(self, signum, frame) -> None:
        import os
        import time

        now = time.monotonic()
        if self._first is not None and now - self._first > self.FORCE_AFTER:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if self._first is None:
            self._first = now
        self.requested = True

    def finish(self) -> None:
        """The graceful stop is done: ignore SIGINT from here on (registered for the
        interpreter's exit, so every process with a StopFlag gets it). Python's exit puts
        back the default actions before it tears down the modules (DDS, PyBullet: tens of ms),
        so a repeated SIGINT then (a second Ctrl-C, a supervisor repeating its stop request)
        would kill a process that stopped cleanly, with -2 instead of its exit code. SIGTERM
        keeps its default action: a supervisor's escalation still ends a stuck exit."""
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def init_ros(argv: list[str] | None = None) -> StopFlag:
    """``rclpy.init`` without rclpy's signal handlers, plus a :class:`StopFlag`."""
    rclpy.init(args=sys.argv if argv is None else argv,
               signal_handler_options=SignalHandlerOptions.NO)
    return StopFlag()


def spin_until_stopped(executor, stop: StopFlag, period: float = 0.1) -> None:
    while not stop.requested and rclpy.ok():
        executor.spin_once(timeout_sec=period)


def params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths among the ``--ros-args`` of ``argv``."""
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]


def check_params_files(argv: Sequence[str]) -> str | None:
    """Why a ``--params-file`` of ``argv`` cannot be used (missing, unreadable, not a YAML
    map), or ``None``: said in one line before rclpy reports it with a traceback."""
    import yaml

    for path in params_files(argv):
        try:
            with open(path) as fh:
                data = yaml.safe_load(fh)
        except OSError as exc:
            return f"--params-file {path}: {exc.strerror or exc}"
        except yaml.YAMLError as exc:
            return f"--params-file {path}: not valid YAML ({str(exc).splitlines()[0]})"
        if not isinstance(data, dict):
            return f"--params-file {path}: expected a map of node names, got {type(data).__name__}"
    return None


def params_file_warnings(node: Node, argv: Sequence[str]) -> list[str]:
    """A line for each ``--params-file`` with no section for this node (a misspelt node name:
    every parameter in it would be silently ignored), naming the nearest section."""
    import difflib
    import fnmatch

    import yaml

    names = {node.get_name(), node.get_fully_qualified_name(),
             node.get_fully_qualified_name().lstrip("/")}
    lines = []
    for path in params_files(argv):
        with open(path) as fh:
            sections = [str(k) for k in (yaml.safe_load(fh) or {})]
        if any(k in names or ("*" in k and any(fnmatch.fnmatch(n, k.replace("**", "*"))
                                               for n in names)) for k in sections):
            continue
        near = difflib.get_close_matches(node.get_name(), [k.lstrip("/") for k in sections],
                                         n=1, cutoff=0.5)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        lines.append(f"--params-file {path} has no section for node '{node.get_name()}' "
                     f"(sections: {', '.join(sections) or 'none'}): its parameters are "
                     f"ignored{hint}")
    return lines


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


def run_node(factory: Callable[[], Node], argv: list[str] | None = None,
             executor_factory: Callable[[], object] = make_executor,
             spin: Callable[[Node, object, StopFlag], int] | None = None) -> int:
    """Create the node with ``factory`` and spin it until SIGINT/SIGTERM; returns an exit code.

    ``spin(node, executor, stop)`` replaces the default loop (the simulator drives its own);
    its return value is the exit code. On the way out the node may publish a last safe command
    (``on_shutdown``). Bad start-up input gets one line on stderr and exit code 2: a missing
    or unreadable ``--params-file``, arguments rclpy cannot parse, an invalid parameter
    (``ValueError`` from the factory). Unknown parameters get a warning each.
    """
    args = list(sys.argv if argv is None else argv)
    err = check_params_files(args)
    if err:
        print(f"[FATAL] {err}", file=sys.stderr)
        return 2
    try:
        stop = init_ros(args)
    except Exception as exc:   # rcl's argument parser: RCLError, with a long context dump
        print(f"[FATAL] cannot start ROS with these arguments: {_one_line(exc)}",
              file=sys.stderr)
        return 2
    node = None
    executor = None
    code = 0
    try:
        node = factory()
        for line in unknown_overrides(node) + params_file_warnings(node, args):
            node.get_logger().warning(line)
        executor = executor_factory()
        executor.add_node(node)
        if spin is None:
            spin_until_stopped(executor, stop)
        else:
            code = spin(node, executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f"[FATAL] {exc}", file=sys.stderr)
        code = 2
    except RCLError as exc:   # e.g. a params file rcl cannot load for this node
        print(f"[FATAL] {_one_line(exc)}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            on_shutdown = getattr(node, "on_shutdown", None)
            if on_shutdown is not None and rclpy.ok():
                on_shutdown()
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)   # before the node it serves goes away
            node.destroy_node()
        rclpy.try_shutdown()
    return code
