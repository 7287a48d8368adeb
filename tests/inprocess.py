"""Node logic tested in-process, as ros2_controllers' ``TestableDiffDriveController`` does:
construct a node with parameter overrides in its own rclpy context, feed it decoded inputs,
capture what it would publish (topic -> list of messages) and what it logs, and drive its
steady clock by hand. No middleware, no discovery, no race."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

from smc_ros import wire


def decoder(msg_type: type) -> Callable[[bytes], Any]:
    """How the suite reads ``msg_type``'s bytes: a controller's ``~/state`` with its own
    decoder (every field by its name, 1/10 of rclpy's cost: hundreds of thousands of them a
    run of the suite), anything else with rclpy's deserializer."""
    from mm_interfaces.msg import SlidingModeState

    if msg_type is SlidingModeState:
        return wire.decode_sliding_mode_state
    return lambda data: deserialize_message(data, msg_type)


def decode_all(msgs: Sequence[Any], msg_type: type) -> list[Any]:
    """Captured messages decoded (:func:`decoder`): the bytes (what the nodes publish per
    step) read, messages as they are."""
    decode = decoder(msg_type)
    return [decode(m) if isinstance(m, bytes) else m for m in msgs]


class LogRecorder:
    """Stands in for a node's logger: keeps ``(level, text)`` lines."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def _log(self, level: str):
        def log(text: str, **_kwargs: Any) -> bool:
            self.lines.append((level, str(text)))
            return True
        return log

    def __getattr__(self, level: str):
        if level in ("debug", "info", "warning", "warn", "error", "fatal"):
            return self._log("warning" if level == "warn" else level)
        raise AttributeError(level)

    def count(self, text: str, level: str | None = None) -> int:
        return sum(text in t and (level is None or lv == level) for lv, t in self.lines)


class TestableNode:
    """A node of class ``cls`` built with ``params`` as start-up overrides (as ``-p`` would
    give them); its outputs are captured, its steady clock is :attr:`now`."""

    __test__ = False   # not a pytest test class

    def __init__(self, cls: type, params: dict[str, Any] | None = None):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.log = LogRecorder()
        self.now = 1000.0
        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        try:
            self.node = cls(context=self.context, parameter_overrides=overrides)
        except BaseException:
            rclpy.shutdown(context=self.context)
            raise
        self.node.get_logger = lambda: self.log
        self.node.steady_now = lambda: self.now
        # ~/state as if read (no middleware here, so no matched reader)
        self.node.state_wanted = lambda: self.node.publish_state_enabled
        self.out: dict[str, list[Any]] = defaultdict(list)
        self._pub_names: dict[int, str] = {}
        self._subs: dict[str, Any] = {}
        self.node._counter.publish = self._capture
        inputs = getattr(self.node, "inputs", None)
        if inputs is not None:   # the sim's command inputs keep their own logger reference
            inputs._logger = lambda: self.log

    def _capture(self, pub, msg) -> None:
        name = self._pub_names.get(id(pub))
        if name is None:
            name = self._pub_names[id(pub)] = pub.topic_name
        self.out[name].append(msg)

    def decoded(self, topic: str, msg_type: type) -> list[Any]:
        """The captured messages of ``topic``, decoded (:func:`decode_all`)."""
        return decode_all(self.out[topic], msg_type)

    def last(self, topic: str, msg_type: type) -> Any:
        """The last captured message of ``topic``, decoded (only it: a loop that reads each
        step's command stays linear in its steps)."""
        m = self.out[topic][-1]
        return decoder(msg_type)(m) if isinstance(m, bytes) else m

    def subscriptions(self) -> list[Any]:
        """The node's subscriptions: the executor's and the polled inputs'."""
        polled = [p.sub for p in getattr(self.node, "polled_inputs", [])]
        return [*self.node.subscriptions, *polled]

    def feed(self, topic: str, msg: Any) -> None:
        """Deliver ``msg`` (a message, or bytes on a raw subscription) to the node's
        subscription of ``topic``, as the executor would: a raw (wire) subscription gets the
        serialized bytes and runs its whole decode path."""
        sub = self._subs.get(topic)
        if sub is None:
            subs = [s for s in self.subscriptions() if s.topic_name == topic]
            assert subs, f"{self.node.get_name()} has no subscription of {topic}"
            sub = self._subs[topic] = subs[0]
        if sub.raw and not isinstance(msg, bytes):
            msg = serialize_message(msg)
        sub.callback(msg)

    def watchdog(self, after: float) -> None:
        """Let ``after`` seconds of steady time pass with the watchdog timer running on time
        (every ``WATCHDOG_PERIOD``, the last tick at the end)."""
        from smc_ros.controller_node import WATCHDOG_PERIOD

        end = self.now + after
        while self.now < end - 1e-12:
            self.now = min(self.now + WATCHDOG_PERIOD, end)
            self.node._on_watchdog_timer()

    def stall(self, after: float) -> None:
        """The node itself held up for ``after`` seconds: the timer's next tick comes late."""
        self.now += after

    def set(self, **values: Any):
        """Set parameters at run time (through the node's callbacks); the result."""
        return self.node.set_parameters([Parameter(k, value=v) for k, v in values.items()])[0]

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def odom_view(t: float, x: float, y: float, th: float, frame: str = "odom"):
    from smc_core.functions import quaternion_from_yaw

    sec, nanosec = wire.split_seconds(t)
    return wire.decode_odometry(wire.encode_odometry(
        sec, nanosec, frame, "base_link", (x, y, 0.0), quaternion_from_yaw(th), (0.0,) * 3,
        (0.0,) * 3))


def joint_state_view(t: float, names, q, dq, frame: str = ""):
    sec, nanosec = wire.split_seconds(t)
    return wire.decode_joint_state(wire.encode_joint_state(
        sec, nanosec, frame, list(names), [float(v) for v in q], [float(v) for v in dq],
        [0.0] * len(names)))


class InProcessLoop:
    """The simulator and controllers as :class:`TestableNode` s in one process, closed in
    lockstep without middleware: each period the sim's state messages (bytes) go to every
    node subscribing to them, their commands go back to the sim, and the sim advances. The
    messages of the topics in ``keep`` are kept in :attr:`kept` (all others are dropped after
    each step)."""

    def __init__(self, sim: TestableNode, *controllers: TestableNode,
                 keep: tuple[str, ...] = ()) -> None:
        self.sim, self.controllers = sim, controllers
        self.kept: dict[str, list[Any]] = {topic: [] for topic in keep}
        pairs = ([(sim, c) for c in controllers] + [(c, sim) for c in controllers]
                 + [(a, b) for a in controllers for b in controllers if a is not b])
        self.routes = [(src, dst, {s.topic_name for s in dst.subscriptions()})
                       for src, dst in pairs]
        for c in controllers:   # ~/state built only where kept: as over DDS, where a state
            # nobody reads is not built
            if getattr(c.node, "state_pub", None) is not None and \
                    c.node.state_pub.topic_name not in keep:
                c.node.state_wanted = lambda: False

    def decoded(self, topic: str, msg_type: type) -> list[Any]:
        """The kept messages of ``topic``, decoded (:func:`decode_all`)."""
        return decode_all(self.kept[topic], msg_type)

    def step(self) -> int | None:
        """One period: state out, answers in, one step; the sim's fault code, if any."""
        self.sim.node.publish_state()
        for src, dst, wanted in self.routes:   # every reader of a topic gets its messages
            for topic in [t for t in src.out if t in wanted]:
                for msg in src.out[topic]:
                    dst.feed(topic, msg)
        for node in (self.sim, *self.controllers):
            for topic, kept in self.kept.items():
                kept.extend(node.out.get(topic, ()))
            node.out.clear()
        return self.sim.node.advance()


@contextmanager
def closed_loop(sim: dict[str, Any], platform: dict[str, Any], arm: dict[str, Any],
                duration: float, keep: tuple[str, ...] = (),
                describe: Sequence[str] = ("platform",), withhold: Sequence[str] = ()
                ) -> Iterator[tuple[TestableNode, TestableNode, TestableNode, InProcessLoop]]:
    """The sim and both controllers (nodes of these parameters) closed in lockstep for
    ``duration`` of sim time, the sim's URDF given on /robot_description to those of
    ``describe`` (``platform``: its stability margins; ``arm``: a Pinocchio model),
    ``withhold``: topics that never reach the arm. Yields ``(sim, platform, arm, loop)``
    after the run (``loop.kept``: the messages of ``keep``), then closes the nodes."""
    from std_msgs.msg import String

    from mm_sim_bridge.sim_node import SimNode
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode

    nodes = [TestableNode(SimNode, sim), TestableNode(PlatformControllerNode, platform),
             TestableNode(ArmControllerNode, arm)]
    try:
        s, p, a = nodes
        urdf = String(data=s.node.world.urdf)
        for name, node in (("platform", p), ("arm", a)):
            if name in describe:
                node.feed("/robot_description", urdf)
        loop = InProcessLoop(*nodes, keep=keep)
        for _, dst, wanted in loop.routes:
            if dst is a:
                wanted.difference_update(withhold)
        for _ in range(round(duration / (s.node.p.dt * s.node.p.control_substeps))):
            assert loop.step() is None, s.log.lines
        yield s, p, a, loop
    finally:
        for n in nodes:
            n.close()
