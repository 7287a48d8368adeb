"""An rclpy node for supervising and probing the suite's processes: it publishes, collects
messages, waits for publishers, subscribers, services and first messages with deadlines
(never fixed sleeps), calls services (again when a reply is lost) and sets or gets remote
parameters. The demo runs its steps on it; the integration tests use the same one.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any


def wait_until(predicate: Callable[[], bool], timeout: float, spin: Callable[[float], None],
               what: str = "condition") -> None:
    """Spin until ``predicate()`` holds; raise ``TimeoutError`` naming ``what`` at the deadline."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:.1f} s waiting for {what}")
        spin(0.02)


class Probe:
    """An rclpy node with its own context (so several can live in one process)."""

    def __init__(self, name: str = "test_probe"):
        import rclpy

        from smc_ros.run import make_executor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list[Any]] = {}
        self._publishers: dict[str, Any] = {}
        self._subscriptions: dict[str, Any] = {}

    # -- plumbing --------------------------------------------------------------------------
    def spin(self, duration: float = 0.02) -> None:
        end = time.monotonic() + duration
        while True:
            remaining = end - time.monotonic()
            self.executor.spin_once(timeout_sec=max(0.0, min(remaining, 0.01)))
            if remaining <= 0:
                break

    def wait_until(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        wait_until(predicate, timeout, self.spin, what)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)

    # -- topics ----------------------------------------------------------------------------
    def subscribe(self, topic: str, msg_type: type, *, raw: bool = False,
                  qos: Any = None) -> list[Any]:
        """Collect every message on ``topic`` into the returned list (also ``received[topic]``)."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        box = self.received.setdefault(topic, [])
        profile = qos or QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self._subscriptions[topic] = self.node.create_subscription(msg_type, topic, box.append,
                                                                   profile, raw=raw)
        return box

    def unsubscribe_all(self) -> None:
        """Drop every subscription and what it received (the next run starts afresh)."""
        self.received.clear()
        for sub in list(self.node.subscriptions):
            self.node.destroy_subscription(sub)
        self._subscriptions.clear()

    def publisher(self, topic: str, msg_type: type, qos: Any = None) -> Any:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        if topic not in self._publishers:
            profile = qos or QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            self._publishers[topic] = self.node.create_publisher(msg_type, topic, profile)
        return self._publishers[topic]

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 20.0) -> None:
        """Until ``count`` publishers exist; when this probe subscribes to ``topic``, until its
        own reader has *matched* them (else the first messages can be missed)."""
        sub = self._subscriptions.get(topic)
        if sub is not None:
            self.wait_until(lambda: sub.get_publisher_count() >= count, timeout,
                            f"{count} matched publisher(s) on {topic}")
        else:
            self.wait_until(lambda: self.node.count_publishers(topic) >= count, timeout,
                            f"{count} publisher(s) on {topic}")

    def wait_for_output_match(self, proc, topics: list[str], timeout: float = 30.0) -> None:
        """Until the controller process ``proc`` logs that each of its output ``topics`` has
        matched this probe's reader (the writer's side of the match, which the probe cannot
        see: without it the first outputs may go to nobody)."""
        self.wait_until(lambda: all(f"{t}: 1 subscriber(s)" in proc.output() for t in topics),
                        timeout, f"{topics} matched by the process under test")

    def wait_for_subscribers(self, topic: str, count: int = 1, timeout: float = 20.0) -> None:
        """Until ``count`` subscribers exist; when this probe publishes on ``topic``, until its
        own writer has *matched* them (the graph shows a subscriber before the match is
        complete, and a message published in between is lost)."""
        pub = self._publishers.get(topic)
        if pub is not None:
            self.wait_until(lambda: pub.get_subscription_count() >= count, timeout,
                            f"{count} matched subscriber(s) on {topic}")
        else:
            self.wait_until(lambda: self.node.count_subscribers(topic) >= count, timeout,
                            f"{count} subscriber(s) on {topic}")

    def wait_for_messages(self, topic: str, count: int = 1, timeout: float = 20.0) -> list[Any]:
        box = self.received[topic]
        self.wait_until(lambda: len(box) >= count, timeout, f"{count} message(s) on {topic}")
        return box

    def wait_for_service(self, srv_type: type, name: str, timeout: float = 20.0) -> Any:
        client = self.node.create_client(srv_type, name)
        self.wait_until(client.service_is_ready, timeout, f"service {name}")
        return client

    def call(self, client: Any, request: Any, timeout: float = 20.0,
             resend: float | None = None) -> Any:
        """Call and wait for the reply. With ``resend`` (idempotent services only), the
        request goes out again every ``resend`` seconds without a reply: rmw drops a reply
        the server sends before it has matched this client's reply reader, which a loaded
        machine makes likelier (the demo resends ``~/pause`` for the same reason)."""
        end = time.monotonic() + timeout
        future = client.call_async(request)
        while True:
            wait = timeout if resend is None else resend
            try:
                self.wait_until(future.done, max(0.0, min(wait, end - time.monotonic())),
                                f"reply from {client.srv_name}")
                return future.result()
            except TimeoutError:
                if resend is None or time.monotonic() >= end:
                    raise
                future = client.call_async(request)

    # -- parameters ------------------------------------------------------------------------
    def set_parameters(self, node: str, values: Mapping[str, Any], timeout: float = 20.0):
        """Set parameters of a remote node through its ``set_parameters`` service; returns the
        list of ``SetParametersResult`` (one per value)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.wait_for_service(SetParameters, f"{node}/set_parameters", timeout)
        req = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(client, req, timeout).results

    def get_parameters(self, node: str, names: Iterable[str], timeout: float = 20.0) -> list:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        client = self.wait_for_service(GetParameters, f"{node}/get_parameters", timeout)
        res = self.call(client, GetParameters.Request(names=list(names)), timeout,
                        resend=2.0)   # a read: asked again if the reply is lost
        return [parameter_value_to_python(v) for v in res.values]
