"""Publishers and subscriptions of the suite's nodes: matched-count logging, the per-step
inputs read as bytes (:mod:`smc_ros.wire`), the publisher-type watch, counting and flushing
what was published."""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile


def stamp_seconds(stamp) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9

#: Seconds a stopping process waits at most for its readers' acknowledgements (all
#: publishers together). A reliable reader acknowledges on the writer's heartbeat (every 3 s
#: with Fast DDS's defaults), what has reached it, not what its process has taken: past one
#: heartbeat period, and below ros2 launch's ``sigterm_timeout`` (5 s), so that a reader that
#: never will (one whose process ended, still matched until the writer learns it) does not
#: get the stopping node killed.
FLUSH_TIMEOUT = 4.0

#: The wait goes in slices this long [s], each asking again whether all is acknowledged (seen
#: once in 40 demo runs: an arm controller held for the whole timeout in one wait, after the
#: sim's reader had gone; with slices, none in the 40 runs after).
FLUSH_SLICE = 0.05


def flush_publishers(node: Node, timeout: float = FLUSH_TIMEOUT) -> list[str]:
    """Wait until every reliable reader has acknowledged what ``node`` published, so nothing
    a stopping process sent (its final safe command, the end of a run a recorder is still
    taking) is lost with it. Returns as soon as all is acknowledged; ``timeout`` bounds the
    whole wait. The topics still not acknowledged then are logged in one warning (a reader
    may lack their last messages) and returned."""
    import time

    deadline = time.monotonic() + timeout
    pending = [pub for pub in list(node.publishers) if _has_readers(pub)]
    while pending:
        left = deadline - time.monotonic()
        if left <= 0.0:
            break
        pending = [pub for pub in pending
                   if not _acked(pub, min(FLUSH_SLICE, left / len(pending)))]
    topics = [pub.topic_name for pub in pending]
    if topics:
        node.get_logger().warning(
            f"on the way out: not every reader acknowledged {', '.join(topics)} within "
            f"{timeout:g} s; a reader that stopped meanwhile, or is behind, may lack the "
            "last messages")
    return topics


def _has_readers(pub) -> bool:
    try:
        return pub.get_subscription_count() > 0
    except Exception:   # already destroyed
        return False


def _acked(pub, seconds: float) -> bool:
    try:
        return bool(pub.wait_for_all_acked(Duration(seconds=seconds)))
    except Exception:   # destroyed meanwhile, or a middleware that cannot say: not waited for
        return True


class MatchLog:
    """Which changes of a publisher's matched subscriber count are worth an INFO line: each
    new highest count (``/joint_states: 2 subscriber(s)``): the consumers connecting at start
    (a simulator, a robot's controller, a recorder), what a supervisor waits for; every other
    change (a CLI tool that comes and goes, a reader lost) is DEBUG, so tools looking at a
    running system do not fill every node's log."""

    def __init__(self) -> None:
        self.highest = 0

    def level(self, count: int) -> str:
        if count > self.highest:
            self.highest = count
            return "info"
        return "debug"


def create_matched_publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile,
                             **kwargs: Any):
    """A publisher that logs the changes of its matched subscriber count
    (``/joint_states: 2 subscriber(s)``, :class:`MatchLog`): an operator sees the consumers
    connect and go, and a supervisor knows a message published now reaches them (a reader can
    see a writer before that writer has matched it; the first messages would then be lost
    to it)."""
    pub = None
    log = MatchLog()

    def matched(status) -> None:
        getattr(node.get_logger(), log.level(status.current_count))(
            f"{pub.topic_name if pub else topic}: {status.current_count} subscriber(s)")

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


def decode_view(data: bytes, decode: Callable[[bytes], Any], msg_type: type) -> Any:
    """The :mod:`smc_ros.wire` view of a serialized ``msg_type``: ``decode(data)``, or for an
    encapsulation the codec does not read (big-endian CDR, XCDR2) rclpy's deserializer, to the
    same view. Bytes that are no valid message raise :class:`~smc_ros.wire.WireError` (the
    codec) or rclpy's error."""
    from smc_ros.wire import UnsupportedEncodingError, view_of

    try:
        return decode(data)
    except UnsupportedEncodingError:
        from rclpy.serialization import deserialize_message

        return view_of(deserialize_message(data, msg_type))


def create_wire_subscription(node: Node, msg_type: type, topic: str,
                             decode: Callable[[bytes], Any], callback: Callable[[Any], None],
                             qos: QoSProfile, on_error: Callable[[str], None],
                             on_repeat: Callable[[], bool] | None = None, fix: str = ""):
    """Subscribe to ``topic`` as serialized bytes and hand ``callback`` the
    :mod:`smc_ros.wire` view ``decode`` makes of them (the per-step path: no rclpy message
    conversion). Another encapsulation than plain CDR LE goes through rclpy's deserializer
    to the same view; bytes that are no valid ``msg_type`` go to ``on_error`` with the
    reason. With ``on_repeat``, a message identical to the previous one (a simulator
    publishing the same state again because the answer was lost) goes there first; it is
    processed as usual unless ``on_repeat()`` returns True (it answered).
    The QoS can be overridden by parameters (``qos_overrides.<topic>.subscription.*``);
    an unmatched publisher (QoS or type) is reported by :func:`input_events`."""
    from rclpy.qos_overriding_options import QoSOverridingOptions

    from smc_ros.wire import WireError

    last = [b""]

    def take(data: bytes) -> None:
        if on_repeat is not None:
            if data == last[0] and on_repeat():
                return
            last[0] = data
        try:
            view = decode_view(data, decode, msg_type)
        except WireError as exc:
            on_error(f"malformed {msg_type.__name__} ({len(data)} bytes): {exc}")
            return
        except Exception as exc:   # rclpy's deserializer (another encapsulation)
            on_error(f"undecodable {msg_type.__name__} ({len(data)} bytes): {exc}")
            return
        callback(view)

    sub = node.create_subscription(
        msg_type, topic, take, qos, raw=True,
        event_callbacks=input_events(node, topic, msg_type, fix),
        qos_overriding_options=QoSOverridingOptions.with_default_policies())
    watch_publisher_types(node, sub.topic_name, msg_type, fix)
    return sub


class PolledSubscription:
    """A wire subscription (:func:`create_wire_subscription`, the same arguments) that the
    executor does not dispatch: its samples wait in the middleware's history (its QoS
    depth, :data:`~smc_ros.qos.POLLED_IN`) until :meth:`take` runs them through the same
    decode and callback, oldest first. For an input read now and then at another one's
    arrival (the platform's joint states, at each update of its stability margins): a
    dispatched message costs its process a wake-up and the executor's work, about 75 us
    here, where a take costs a few. Its QoS parameters and its warnings (an incompatible
    QoS or type) are those of any wire subscription. With an rclpy that does not let a
    subscription leave its node's list, it stays dispatched and :meth:`take` finds
    nothing: the same inputs, at the dispatch's cost."""

    def __init__(self, node: Node, *args: Any, **kwargs: Any) -> None:
        self._node = node
        self.sub = create_wire_subscription(node, *args, **kwargs)
        self.detached = False
        subscriptions = getattr(node, "_subscriptions", None)
        entities = getattr(self.sub.callback_group, "entities", None)
        if isinstance(subscriptions, list) and self.sub in subscriptions and isinstance(
                entities, set) and hasattr(node, "_wake_executor"):
            subscriptions.remove(self.sub)   # out of the executor's view
            entities.discard(weakref.ref(self.sub))
            node._wake_executor()
            self.detached = True

    def take(self, limit: int = 100_000) -> int:
        """Run the samples that came since the last take (at most ``limit``); their count."""
        if not self.detached:
            return 0
        handle, msg_type, callback = self.sub.handle, self.sub.msg_type, self.sub.callback
        n = 0
        while n < limit:
            with handle:
                taken = handle.take_message(msg_type, True)
            if taken is None:
                break
            callback(taken[0])
            n += 1
        return n

    def release(self) -> None:
        """Back into the node's list, so that destroying the node destroys it."""
        if self.detached:
            self._node._subscriptions.append(self.sub)
            self.detached = False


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


class SilentInput:
    """One warning when a node's state input has delivered nothing ``after`` seconds from
    its start: no publisher on the topic (a wrong remap, a driver not started), or
    publishers whose messages never arrive. Without it a controller waits silently."""

    def __init__(self, node: Node, topic: str, after: float) -> None:
        self._node, self.topic, self._after = node, topic, after
        self._start: float | None = None   # the first check: the node is running
        self.warned = False

    def check(self, now: float) -> None:
        if self._start is None:
            self._start = now
        if self.warned or now - self._start < self._after:
            return
        n = self._node.count_publishers(self.topic)
        why = (f"no publisher on {self.topic}: check the topic name and the remappings"
               if n == 0 else f"{n} publisher(s) on {self.topic} but no message arrived "
               "(see the QoS and type lines above, if any; a node restarted after a crash "
               "can match its publishers and get nothing over Fast DDS's shared memory "
               "until they restart too: docs/safety.md)")
        self._node.get_logger().warning(f"no state input after {self._after:g} s: {why}; "
                                        "nothing is commanded until it comes")
        self.warned = True
