"""``sim``: the PyBullet mobile manipulator as a ROS 2 node that closes the loop over DDS.

Publishes ``/clock``, ``/odom`` (base_link in odom, twist in the body frame),
``/joint_states`` (wheels and arm: position, velocity, effort) and ``/tf`` (when tf2_msgs is
importable); subscribes ``/cmd_vel`` (Twist or TwistStamped) and
``/effort_controller/commands`` (Float64MultiArray in ``arm_joints`` order). Services
``~/reset`` (std_srvs/Trigger), ``~/pause`` (std_srvs/SetBool) and ``~/step``
(std_srvs/Trigger, one control period while paused).

In ``lockstep`` mode the node publishes the state for step k, waits until every expected
command topic has delivered a message received after that publication (or
``lockstep_timeout`` passes: counted, logged, and that topic is no longer waited for until it
delivers again), then steps: the same inputs give the same run at any machine speed.

The node holds the parameters, the services and the loop; its parts are the world
(:mod:`mm_sim_bridge.world`), the command inputs (:mod:`mm_sim_bridge.commands`), the state
outputs (:mod:`mm_sim_bridge.state_publisher`) and the pacers (:mod:`mm_sim_bridge.pacing`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from mm_description.robots import RobotSpec
from mm_sim_bridge.commands import CMD_VEL, EFFORT, Command, CommandInputs
from mm_sim_bridge.pacing import SLOW_STEP, LockstepPacer, RealtimePacer
from mm_sim_bridge.realtime import CommandLatency
from mm_sim_bridge.robot_config import robot_from_params
from mm_sim_bridge.sim_params import SIM_SPECS
from mm_sim_bridge.state_publisher import StatePublisher
from mm_sim_bridge.world import World, WorldConfig
from smc_core.params import NodeValues, ParamGroup
from smc_ros import wire
from smc_ros.node_params import ParameterBinder
from smc_ros.qos import COMMANDS_IN, DESCRIPTION
from smc_ros.run import StopFlag, destroyed_on_failure, run_node
from smc_ros.topics import PublishCounter, create_wire_subscription, flush_publishers

EXIT_DIVERGED = 3
__all__ = ["CMD_VEL", "EFFORT", "EXIT_DIVERGED", "Command", "SimNode", "main"]


class SimNode(Node):
    @destroyed_on_failure
    def __init__(self, **kwargs: Any):
        super().__init__("sim", **kwargs)
        self.binder = ParameterBinder(self, [ParamGroup("", SIM_SPECS)], self._validate)
        p = self.binder.values
        robot, urdf = robot_from_params(p)   # the robot parameters are read-only
        self.robot: RobotSpec = robot
        self.world = World(WorldConfig.from_params(p, robot=robot, urdf=urdf))
        self.arm_joints = list(robot.arm_joints)
        # The robot's URDF for the controllers (model pinocchio), RViz, Foxglove: latched.
        self.description_pub = self.create_publisher(String, "/robot_description",
                                                     DESCRIPTION)
        self.description_pub.publish(String(data=self.world.urdf))
        self.rng = np.random.default_rng(p["seed"])
        self._realtime = p["mode"] == "realtime"   # read-only parameter
        self._hold_q: np.ndarray | None = self.world.arm_positions()
        self.steps = 0
        self.paused = bool(p["start_paused"])
        self._step_requests = 0
        self.stop: StopFlag | None = None
        self._counter = PublishCounter()
        self.inputs = CommandInputs(
            self.get_logger, len(self.arm_joints), lambda: self.p, self.command_clock,
            lambda: self.world.t, self._answered)
        self.lockstep = LockstepPacer(self, self.inputs, self._lockstep_keys(
            p["lockstep_topics"]), self.publish_state, self.running)
        # Realtime mode: state publication -> arrival of the command answering it.
        self.latency = CommandLatency(self.lockstep.topics)
        self.pacer = RealtimePacer(p["dt"] * p["control_substeps"])
        self.outputs = StatePublisher(self, self._counter)
        stamped = p["cmd_vel_stamped"]
        subs = {
            CMD_VEL: create_wire_subscription(
                self, TwistStamped if stamped else Twist, CMD_VEL,
                wire.decode_twist_stamped if stamped else wire.decode_twist,
                self.inputs.on_cmd_vel, COMMANDS_IN, self.inputs.undecodable(CMD_VEL),
                fix="set the sim's cmd_vel_stamped parameter to match the publisher (true "
                    "for geometry_msgs/msg/TwistStamped)"),
            EFFORT: create_wire_subscription(
                self, Float64MultiArray, EFFORT, wire.decode_float64_multi_array,
                self.inputs.on_effort, COMMANDS_IN, self.inputs.undecodable(EFFORT)),
        }
        #: The command topics' names as subscribed (remappings applied), for checks and logs.
        self.inputs.names = {key: sub.topic_name for key, sub in subs.items()}
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        awaited = self.lockstep.names(self.lockstep.awaited)
        self.get_logger().info(
            f"sim: {p['mode']}, dt {p['dt']} s x {p['control_substeps']}, awaiting "
            f"{awaited if p['mode'] == 'lockstep' else 'nothing'}")

    @property
    def commands(self) -> dict[str, Command]:
        return self.inputs.commands

    # -- parameters -----------------------------------------------------------------------------
    def _validate(self, values: NodeValues, previous: NodeValues | None) -> None:
        joints = robot_from_params(values)[0].arm_joints
        if values["initial_arm"] and len(values["initial_arm"]) != len(joints):
            raise ValueError(f"initial_arm has {len(values['initial_arm'])} elements for "
                             f"{len(joints)} arm joints")
        self._lockstep_keys(values["lockstep_topics"])

    def _lockstep_keys(self, topics: Sequence[str]) -> list[str]:
        """``lockstep_topics`` as keys of :attr:`commands`: each entry is a command topic's
        default name or its name after remapping."""
        resolved = {self.resolve_topic_name(k): k for k in (CMD_VEL, EFFORT)}
        keys = []
        for t in topics:
            key = t if t in (CMD_VEL, EFFORT) else resolved.get(self.resolve_topic_name(t))
            if key is None:
                names = sorted({CMD_VEL, EFFORT, *resolved})
                raise ValueError(f"lockstep_topics = {list(topics)}: {t!r} is no command topic "
                                 f"of the sim (one of {', '.join(names)})")
            keys.append(key)
        return keys

    @property
    def p(self) -> NodeValues:
        return self.binder.values

    # -- command inputs -------------------------------------------------------------------------
    def command_clock(self) -> float:
        """The clock of ``command_timeout``: sim time in lockstep (the loop waits for the
        commands: a slow machine is no fault), the steady clock in realtime (as on a robot:
        a lost link brakes the base within ``command_timeout`` of wall time, whatever the
        sim's speed)."""
        return time.monotonic() if self._realtime else self.world.t

    def _answered(self, topic: str, header: wire.Header | None) -> None:
        if self._realtime:
            self.latency.answered(
                topic, None if header is None else (header.stamp.sec, header.stamp.nanosec),
                time.monotonic())

    # -- services -------------------------------------------------------------------------------
    def _on_reset(self, req, res):
        self.reset_world()
        res.success, res.message = True, "world reset to the initial state (t = 0)"
        return res

    def reset_world(self) -> None:
        self.world.reset()
        self._hold_q = self.world.arm_positions()
        self.inputs.clear()
        self.get_logger().info("reset: initial state restored, sim time 0")

    def _on_pause(self, req, res):
        self.paused = bool(req.data)
        res.success, res.message = True, "paused" if self.paused else "running"
        return res

    def _on_step(self, req, res):
        if not self.paused:
            res.success, res.message = False, "not paused: ~/step only works while paused"
        else:
            self._step_requests += 1
            res.success, res.message = True, "one control period queued"
        return res

    # -- outputs --------------------------------------------------------------------------------
    def publish_state(self) -> None:
        s = self.world.state()
        if self._realtime:
            self.latency.published(wire.split_seconds(s.t), time.monotonic())
        q = s.q
        if self.p["joint_noise"] > 0.0:
            q = q + self.rng.normal(0.0, self.p["joint_noise"], q.shape)
        self.outputs.publish(s, q, self.p["publish_tf"])

    # -- stepping -------------------------------------------------------------------------------
    def apply_commands(self) -> None:
        t, timeout = self.command_clock(), self.p["command_timeout"]
        vel, eff = self.commands[CMD_VEL], self.commands[EFFORT]
        for topic, cmd in ((CMD_VEL, vel), (EFFORT, eff)):
            if cmd.value is not None and not cmd.fresh(t, timeout) and not cmd.timed_out_logged:
                self.get_logger().warning(
                    f"{self.inputs.names[topic]}: last command {t - cmd.t_received:.3f} s old "
                    f"(> command_timeout {timeout} s): "
                    f"{'braking' if topic == CMD_VEL else 'arm idle'}")
                cmd.timed_out_logged = True
        if vel.fresh(t, timeout):
            self.world.set_wheels(float(vel.value[0]), float(vel.value[1]))
        else:
            self.world.brake()
        if eff.fresh(t, timeout):
            tau = eff.value
            self._hold_q = None
        elif self.p["arm_idle"] == "hold":
            if self._hold_q is None:   # hold where the arm is when its commands stop
                self._hold_q = self.world.arm_positions()
            tau = self.world.hold_torque(self._hold_q)
        else:
            tau = np.zeros(len(self.robot.arm_joints))
        self.world.step(tau, self.p["control_substeps"])
        self.steps += 1

    def wait_for_answers(self, executor, before: dict[str, int]) -> None:
        """The first state waits up to ``startup_timeout`` (the controllers may still be
        discovering the sim, across a network that takes a while), every later one
        ``lockstep_timeout``."""
        limit = (self.p["lockstep_timeout"] if self.steps
                 else max(self.p["startup_timeout"], self.p["lockstep_timeout"]))
        self.lockstep.wait_for_answers(executor, before, limit, self.p["lockstep_retry"],
                                       self.world.t)

    def close_the_loop(self, executor) -> None:
        """Realtime start: the first state goes out (again and again) until every awaited
        topic has answered it, so no period runs open-loop while the controllers are still
        discovering the sim."""
        before = self.lockstep.open(executor)
        self.publish_state()
        self.wait_for_answers(executor, before)
        self.lockstep.close()   # from here on every command is applied as it comes
        self.get_logger().info(f"realtime: loop closed on "
                               f"{self.lockstep.names(self.lockstep.awaited)}; stepping at "
                               "wall-clock rate")

    def running(self) -> bool:
        return rclpy.ok() and not (self.stop is not None and self.stop.requested)

    def run(self, executor, stop: StopFlag | None = None) -> int:
        self.stop = stop
        lockstep = self.p["mode"] == "lockstep"
        if self.paused:
            self.get_logger().info("start_paused: stepping starts on ~/pause false or ~/step, "
                                   "without waiting for the controllers")
        else:
            self.lockstep.wait_for_publishers(executor, self.p["startup_timeout"])
            if not lockstep and self.running():
                self.close_the_loop(executor)
        self.pacer.restart(self.world.t)
        wall_start, cpu_start = time.monotonic(), time.process_time()
        duration = self.p["duration"]
        while self.running():
            # Services and parameters are served while waiting for the commands (lockstep) or
            # for the next period (realtime); this extra pass keeps them served when every
            # period overruns (every 50 steps: an idle spin_once is not free).
            if self.steps % 50 == 0:
                executor.spin_once(timeout_sec=0.0)
            if self.paused and self._step_requests == 0:
                executor.spin_once(timeout_sec=0.01)
                self.pacer.restart(self.world.t)
                if self.steps == 0:   # the real-time factor counts from the first step
                    wall_start, cpu_start = time.monotonic(), time.process_time()
                continue
            if self._step_requests:
                self._step_requests -= 1
            before = self.lockstep.open(executor) if lockstep else {}
            self.publish_state()
            if duration > 0.0 and self.world.t >= duration - 1e-9:
                self._log_finish(duration, time.monotonic() - wall_start,
                                 (time.process_time() - cpu_start) / max(self.steps, 1))
                return 0
            if lockstep:
                self.wait_for_answers(executor, before)
                self.lockstep.close()
            else:
                self.pacer.wait(executor, self.world.t, self.p["real_time_factor"],
                                self.running)
                self.latency.period_end()
            code = self.advance()
            if code is not None:
                return code
            if self.world.t == 0.0:   # reset on divergence
                self.pacer.restart(self.world.t)
        return 0

    def _log_finish(self, duration: float, wall: float, cpu_per_step: float) -> None:
        self.get_logger().info(
            f"duration {duration} s reached after {self.steps} steps "
            f"({self.lockstep.timeouts} lockstep timeouts, {self.lockstep.retries} states sent "
            f"again, {self.lockstep.absorbed} answers to them taken, "
            f"{self.inputs.stale} stale commands rejected, {self.inputs.not_applied} commands "
            f"after an answer not applied, {self.lockstep.slow_steps} steps over "
            f"{SLOW_STEP * 1e3:g} ms) in {wall:.2f} s wall: "
            f"real-time factor {self.world.t / wall:.3f}, CPU {cpu_per_step * 1e6:.0f} us per "
            "step")

    def advance(self) -> int | None:
        """One control period: apply the commands, step, check the physics. A fault (a
        non-finite or exploding state, a tip-over) is logged, the base braked, and then
        ``on_divergence``: the world reset (returns None) or :data:`EXIT_DIVERGED`."""
        self.apply_commands()
        fault = self.physics_fault()
        if fault is None:
            return None
        self.world.brake()
        action = "resetting the world" if self.p["on_divergence"] == "reset" else "stopping"
        self.get_logger().error(f"{fault} at t = {self.world.t:.4f} s: base braked, {action} "
                                f"(on_divergence: {self.p['on_divergence']})")
        if self.p["on_divergence"] == "reset":
            self.reset_world()
            return None
        return EXIT_DIVERGED

    def physics_fault(self) -> str | None:
        if not self.world.is_finite():
            return "physics state non-finite or exploding"
        tilt = self.world.tilt()
        if tilt > self.p["tip_angle"]:
            return (f"tip-over: the base is tilted {tilt:.3f} rad (> tip_angle "
                    f"{self.p['tip_angle']})")
        return None

    def destroy_node(self) -> None:
        flush_publishers(self)
        print(f"sim: published {self._counter.counts}", flush=True)
        if self.p["mode"] == "realtime" and self.latency.periods:
            print(f"sim: {self.latency.summary()}", flush=True)
            print(f"sim: {self.pacer.overruns} overruns (the sim itself later than a period "
                  f"end; {self.pacer.dropped * 1e3:.1f} ms of wall time dropped, not caught "
                  "up)", flush=True)
        self.world.close()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(SimNode, argv, spin=lambda node, executor, stop: node.run(executor, stop))


if __name__ == "__main__":
    raise SystemExit(main())
