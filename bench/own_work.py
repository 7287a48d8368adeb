"""The controllers' own work per control step, without the middleware and without a sampler:
the paper scenario closed in lockstep in one process (``tests/inprocess.py``: the nodes as
built by ``ros2 run``, their inputs fed as the serialized bytes the sim writes, their outputs
captured), each controller's handling of its inputs timed: decode, law, encode and the node's
glue, as in the loop over DDS where nobody reads ``~/state``. What stays of a controller's
step once the executor and publishing are taken away. And the sim's codec (``sim_codec``):
its two commands decoded and taken, its two states encoded.

    python bench/own_work.py [STEPS] [ROBOT]   # ROBOT: paper (default) or iiwa

On the iiwa (7-DOF) the platform controller bounds the base's motion by the arm's torque
limits too (eq. S8: ``stability.arm_joints`` the iiwa's): the step #37 asks at most 100 us
(median) of.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def measure(steps: int = 3000, warmup: int = 200, robot: str = "paper"
            ) -> dict[str, tuple[float, float]]:
    """Per controller: the mean and the median [us] of its work per step, over ``steps``
    steps after ``warmup``; and the sim's codec: ``sim_codec`` (its two commands decoded and
    taken, its two states encoded), the work any sim does per step beside its physics."""
    from inprocess import InProcessLoop, TestableNode
    from std_msgs.msg import String

    from mm_bringup import scenario
    from mm_sim_bridge.sim_node import SimNode
    from smc_arm_controller.node import ArmControllerNode
    from smc_platform_controller.node import PlatformControllerNode
    from smc_ros import wire

    encoding = [0.0]

    def timed(encode):
        def run(*args):
            t0 = time.perf_counter()
            data = encode(*args)
            encoding[0] += time.perf_counter() - t0
            return data
        return run

    total = steps + warmup
    names = {"platform_controller": PlatformControllerNode, "arm_controller": ArmControllerNode}
    make_pf, make_arm, make_sim = scenario.ROBOTS[robot]   # S8 on the robot's arm joints
    pf, arm, sim_params = scenario.stamped(   # as the demo runs them
        make_pf(), make_arm(), make_sim(total * 1e-3 + 1.0))
    params = {"platform_controller": pf, "arm_controller": arm}
    sim = TestableNode(SimNode, sim_params)
    nodes = {n: TestableNode(cls, params[n]) for n, cls in names.items()}
    encoders = wire.encode_joint_state, wire.encode_odometry   # the sim's two states
    wire.encode_joint_state, wire.encode_odometry = map(timed, encoders)
    try:
        for t in nodes.values():
            t.node.state_wanted = lambda: False   # no reader of ~/state, as in the bench loop
        nodes["platform_controller"].feed("/robot_description",
                                          String(data=sim.node.world.urdf))
        loop = InProcessLoop(sim, *nodes.values())
        by_node = {id(t): n for n, t in nodes.items()}
        by_node[id(sim)] = "sim_codec"
        spent = {n: np.zeros(total) for n in (*nodes, "sim_codec")}
        for k in range(total):
            encoding[0] = 0.0
            sim.node.publish_state()
            spent["sim_codec"][k] = encoding[0]
            for src, dst, wanted in loop.routes:
                name = by_node.get(id(dst))
                for topic in [t for t in src.out if t in wanted]:
                    for msg in src.out[topic]:
                        t0 = time.perf_counter()
                        dst.feed(topic, msg)
                        if name is not None:
                            spent[name][k] += time.perf_counter() - t0
            for t in (sim, *nodes.values()):
                t.out.clear()
                t.now += 1e-3
            if sim.node.advance() is not None:
                raise RuntimeError(f"the in-process loop failed at step {k}")
        return {n: (float(np.mean(s[warmup:])) * 1e6, float(np.median(s[warmup:])) * 1e6)
                for n, s in spent.items()}
    finally:
        for t in (sim, *nodes.values()):
            t.close()
        wire.encode_joint_state, wire.encode_odometry = encoders


def main() -> int:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    robot = sys.argv[2] if len(sys.argv) > 2 else "paper"
    for name, (mean, median) in measure(steps, robot=robot).items():
        print(f"{name} {mean:.1f} {median:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
