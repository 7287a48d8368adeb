"""The controller nodes' publishing side and their polled inputs (a mixin of
:class:`~smc_ros.controller_node.SlidingModeControllerNode`): the command (kept for a
repeat), ``~/state`` only while read, outputs counted for the exit line."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.qos_overriding_options import QoSOverridingOptions

from mm_interfaces.msg import SlidingModeState
from smc_ros import wire
from smc_ros.qos import RELIABLE_PUB
from smc_ros.topics import PolledSubscription, PublishCounter, create_matched_publisher


class ControllerOutputs:
    """Needs ``self.cmd_pub`` (the subclass's command publisher) and
    ``self.publish_state_enabled``; call :meth:`init_outputs` first in ``__init__``."""

    def init_outputs(self) -> None:
        self._counter = PublishCounter()
        self._answer: bytes | None = None   # the last computed command (see on_repeat)
        self.polled_inputs: list[PolledSubscription] = []
        self.state_pub = self.create_output_publisher(SlidingModeState, "~/state")

    def create_output_publisher(self, msg_type: type, topic: str, qos=RELIABLE_PUB):
        """A reliable output publisher (deep history; commands: :data:`COMMAND_PUB`, whose
        samples expire) that logs each change of its matched subscriber count
        (:func:`create_matched_publisher`); its QoS can be overridden by parameters."""
        return create_matched_publisher(
            self, msg_type, topic, qos,
            qos_overriding_options=QoSOverridingOptions.with_default_policies())

    def create_polled_input(self, *args: Any, **kwargs: Any) -> PolledSubscription:
        """An input the node takes when it needs it (:class:`PolledSubscription`, arguments of
        :func:`create_wire_subscription`): it costs no wake-up and no dispatch of its own."""
        polled = PolledSubscription(self, *args, **kwargs)
        self.polled_inputs.append(polled)
        return polled

    def release_polled_inputs(self) -> None:
        for polled in self.polled_inputs:
            polled.release()

    def publish(self, pub, msg) -> None:
        """Publish and count (the counts are printed at exit, to check recordings)."""
        self._counter.publish(pub, msg)

    def answer(self, msg: bytes) -> None:
        """Publish the command computed from a state input, and keep it for a repeat."""
        self._answer = msg
        self._counter.publish(self.cmd_pub, msg)

    def publish_state(self, header: wire.Header, build: Callable[[], dict[str, Any]]
                      ) -> None:
        """``~/state`` with the input's stamp and frame and the fields ``build()`` gives
        (:func:`wire.encode_sliding_mode_state`'s keywords), written straight to the wire,
        when enabled and a reader is matched (:meth:`state_wanted`)."""
        if not self.state_wanted():
            return
        self._counter.publish(self.state_pub, wire.encode_sliding_mode_state(
            header.stamp.sec, header.stamp.nanosec, header.frame_id, **build()))

    def state_wanted(self) -> bool:
        """The publisher's own matched count is what the middleware delivers to: a reader gets
        what it would if every step published; a step nobody reads skips building and
        publishing the message (20-30 us here)."""
        return self.publish_state_enabled and self.state_pub.get_subscription_count() > 0
