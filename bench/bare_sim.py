"""The sim's middleware traffic alone, as a floor for its own CPU per step: one process that
does per control step exactly what the lockstep sim does over DDS and nothing else: it writes
a ``/joint_states`` and an ``/odom`` (the paper robot's, as bytes, the sim's QoS) and waits
until both do-nothing controllers (``echo_controllers.py``) have answered, on
``/cmd_vel`` and ``/effort_controller/commands`` (the sim's command QoS). No physics, no
Python between the messages. Two ways of waiting: the suite's executor (rclpy's
EventsExecutor, dispatching the answers to callbacks, as the sim) and a dedicated rcl wait
set with the answers taken by hand (the cheapest wait rclpy offers). A third run,
``physics``, waits in the executor and steps the paper robot in PyBullet (and reads its
state) at every step too: the traffic and the physics, and nothing else. (PyBullet's step
costs about three times as much here between two waits as in a tight loop, caches cold:
part 2 of ``make bench`` times the tight loop.)

``bare_sim.py STEPS`` prints one line per way: ``<way> <CPU us per step> <wall us per step>``.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from sensor_msgs.msg import JointState

from mm_description.robots import PAPER_ROBOT
from smc_ros import wire
from smc_ros.qos import COMMANDS_IN, RELIABLE_PUB
from smc_ros.run import make_executor

#: The joint states' names, as the sim publishes them: the wheels, then the arm.
JOINTS = [*PAPER_ROBOT.wheel_joints, *PAPER_ROBOT.arm_joints]


def _state_bytes(k: int) -> tuple[bytes, bytes]:
    sec, nanosec = wire.split_seconds(k * 1e-3)
    zeros = [0.0] * len(JOINTS)
    return (wire.encode_joint_state(sec, nanosec, "", JOINTS, zeros, zeros, zeros),
            wire.encode_odometry(sec, nanosec, "odom", "base_link", (0.0, 0.0, 0.1),
                                 (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))


def run(steps: int, way: str) -> tuple[float, float]:
    """CPU and wall seconds per step over ``steps`` steps after a warm-up."""
    node = rclpy.create_node(f"bare_sim_{way}")
    js = node.create_publisher(JointState, "/joint_states", RELIABLE_PUB)
    odom = node.create_publisher(Odometry, "/odom", RELIABLE_PUB)
    got = [0, 0]

    def on(i: int):
        def callback(_data: bytes) -> None:
            got[i] += 1
        return callback

    subs = [node.create_subscription(TwistStamped, "/cmd_vel", on(0), COMMANDS_IN, raw=True),
            node.create_subscription(JointState, "/effort_controller/commands", on(1),
                                     COMMANDS_IN, raw=True)]   # stamped, as the suite's
    executor = make_executor()
    executor.add_node(node)
    deadline = time.monotonic() + 30.0
    while (js.get_subscription_count() < 1 or odom.get_subscription_count() < 1
           or any(node.count_publishers(s.topic_name) < 1 for s in subs)):
        if time.monotonic() > deadline:
            raise SystemExit("bare_sim: the do-nothing controllers did not match in 30 s "
                             "(start bench/echo_controllers.py platform and arm first)")
        executor.spin_once(timeout_sec=0.05)
    if way == "waitset":
        executor.remove_node(node)   # the subscriptions are taken by hand from here on
        wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, node.context.handle)
        types = [s.msg_type for s in subs]

        def wait(timeout: float) -> None:
            wait_set.clear_entities()
            for s in subs:
                with s.handle:
                    wait_set.add_subscription(s.handle)
            wait_set.wait(int(timeout * 1e9))
            for i, s in enumerate(subs):
                with s.handle:
                    while s.handle.take_message(types[i], True) is not None:
                        got[i] += 1
    else:
        def wait(timeout: float) -> None:
            executor.spin_once(timeout_sec=timeout)

    messages = [_state_bytes(k) for k in range(100)]
    physics = (paper_world(), np.zeros(len(PAPER_ROBOT.arm_joints))) if way == "physics" else None

    def step(k: int) -> None:
        if physics is not None:
            world, tau = physics
            world.step(tau)
            world.state()
        before = list(got)
        a, b = messages[k % len(messages)]
        js.publish(a)
        odom.publish(b)
        end = time.monotonic() + 1.0
        while (got[0] == before[0] or got[1] == before[1]) and time.monotonic() < end:
            wait(0.01)

    for k in range(min(200, steps)):
        step(k)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    for k in range(steps):
        step(k)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    executor.shutdown()
    node.destroy_node()
    if physics is not None:
        physics[0].close()
    return cpu / steps, wall / steps


def paper_world():
    """The paper robot in PyBullet as the paper scenario's sim has it (its arm pose,
    frictionless joints): ``make bench``'s physics, here and in part 2."""
    from mm_sim_bridge.world import World, WorldConfig
    from smc_arm_controller.rollout import PAPER_Q0

    return World(WorldConfig(initial_arm=PAPER_Q0, joint_damping=0.0, joint_coulomb=0.0))


def main() -> int:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    rclpy.init()
    try:
        for way in ("executor", "waitset", "physics"):
            cpu, wall = run(steps, way)
            print(f"{way} {cpu * 1e6:.0f} {wall * 1e6:.0f}", flush=True)
    finally:
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
