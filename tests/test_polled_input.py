"""A polled input over real DDS: the executor never dispatches it, ``take`` runs what came
through the wire decode, in arrival order, each sample once; released, the node destroys it
with its own subscriptions."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.exceptions import InvalidHandle
from sensor_msgs.msg import JointState

from smc_ros import wire
from smc_ros.qos import BASE_MOTION_IN, RELIABLE_PUB
from smc_ros.run import make_executor
from smc_ros.topics import PolledSubscription


def test_the_executor_leaves_it_and_take_runs_the_samples_in_order(probe):
    node = rclpy.create_node("polled_reader", context=probe.context)
    got: list[float] = []
    errors: list[str] = []
    polled = PolledSubscription(node, JointState, "/polled_test", wire.decode_joint_state,
                                lambda m: got.append(m.position[0]), BASE_MOTION_IN,
                                errors.append)
    executor = make_executor(probe.context)
    executor.add_node(node)
    pub = probe.node.create_publisher(JointState, "/polled_test", RELIABLE_PUB)
    try:
        assert polled.detached and polled.sub not in node.subscriptions
        probe.wait_until(lambda: pub.get_subscription_count() == 1, 30.0, "the match")

        def send(values) -> None:
            for k in values:
                pub.publish(wire.encode_joint_state(1, k, "", ["j"], [float(k)], [0.0], [0.0]))

        send(range(3))
        for _ in range(50):   # what the executor would run, it does not
            executor.spin_once(timeout_sec=0.01)
        assert got == []
        probe.wait_until(lambda: polled.take() >= 0 and len(got) == 3, 10.0, "three samples")
        assert got == [0.0, 1.0, 2.0] and errors == []
        assert polled.take() == 0   # each sample once
        send(range(3, 8))
        probe.wait_until(lambda: polled.take() >= 0 and got[-1] == 7.0, 10.0, "the last")
        assert got == [float(k) for k in range(8)]
        polled.release()   # as a controller node does before it is destroyed
        assert not polled.detached and polled.sub in node.subscriptions
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        probe.node.destroy_publisher(pub)
    with pytest.raises(InvalidHandle):   # destroyed with the node's own subscriptions
        with polled.sub.handle:
            pass
