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
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from mm_description.robots import RobotSpec
from mm_sim_bridge.commands import CMD_VEL, EFFORT, Command, CommandInputs, lockstep_keys
from mm_sim_bridge.pacing import LockstepPacer, RealtimePacer, finish_line
from mm_sim_bridge.realtime import CommandLatency
from mm_sim_bridge.robot_config import robot_from_params, urdf_directory
from mm_sim_bridge.signals import Outgoing, RobotSignals, SignalConfig
from mm_sim_bridge.sim_inputs import subscribe_commands
from mm_sim_bridge.sim_params import HELD_PREFIX, SIM_SPECS, check_values, initial_positions
from mm_sim_bridge.sim_services import ENDED, serve
from mm_sim_bridge.state_publisher import StatePublisher
from mm_sim_bridge.stepping import RunTimer, StepGate
from mm_sim_bridge.world import World, WorldConfig
from mm_sim_bridge.world_signals import outgoing, world_signals
from smc_core.params import NodeValues, ParamGroup
from smc_ros import wire
from smc_ros.node_params import ParameterBinder
from smc_ros.run import ContextWatch, StopFlag, destroyed_on_failure, run_node
from smc_ros.topics import PublishCounter, flush_publishers

EXIT_DIVERGED = 3
__all__ = ["CMD_VEL", "EFFORT", "EXIT_DIVERGED", "Command", "SimNode", "main"]


def _declare_held(node: Node, positions: dict[str, float]) -> None:
    """``initial_positions.<joint>`` declared (read-only) for every held joint, with the
    position it is held at: ``ros2 param get`` shows them."""
    for name, q in positions.items():
        node.declare_parameter(f"{HELD_PREFIX}{name}", q, ParameterDescriptor(
            description=f"the position [m or rad] the sim holds {name} at", read_only=True))


def _log_notes(node: Node, notes: list[tuple[str, str]]) -> None:
    for level, line in notes:   # one call site per severity (rclpy's rule)
        if level == "warning":
            node.get_logger().warning(line)
        else:
            node.get_logger().info(line)


class SimNode(Node):
    @destroyed_on_failure
    def __init__(self, **kwargs: Any):
        super().__init__("sim", **kwargs)
        self.binder = ParameterBinder(self, [ParamGroup("", SIM_SPECS)], self._validate)
        p = self.binder.values
        robot, urdf = robot_from_params(p)   # the robot parameters are read-only
        self.robot: RobotSpec = robot
        self.world = World(WorldConfig.from_params(
            p, robot=robot, urdf=urdf, urdf_dir=urdf_directory(p),
            initial_positions=initial_positions(getattr(self, "_parameter_overrides", {}))))
        _declare_held(self, self.world.held_positions)
        _log_notes(self, self.world.notes)
        self.arm_joints = list(robot.arm_joints)
        self.rng = np.random.default_rng(p.seed)
        self._realtime = p.mode == "realtime"   # read-only parameter
        self.steps = 0
        #: The run reached ``duration`` and is held there until ``~/reset`` (on_duration pause).
        self.ended = False
        self.gate = StepGate(bool(p.start_paused))
        self.timer = RunTimer()   # the run's wall and CPU time
        self.stop: StopFlag | None = None
        self._rcl_ok = ContextWatch(context=self.context)
        self._counter = PublishCounter()
        self.inputs = CommandInputs(self.get_logger, self.arm_joints, lambda: self.p,
                                    self.command_clock, lambda: self.world.t)
        self.signals = signals_of(self.world, p, self.rng)
        self.inputs.set_delay(self.signals.config.command_delay)
        self.lockstep = LockstepPacer(self, self.inputs, self._lockstep_keys(
            p.lockstep_topics), self.publish_state, self.running)
        # Realtime mode: state publication -> arrival of the command answering it.
        self.latency = CommandLatency(self.lockstep.topics)
        if self._realtime:
            self.inputs.on_arrival = self.latency.on_answer
        self.pacer = RealtimePacer(p.dt * p.control_substeps)
        self.outputs = StatePublisher(self, self._counter, self.world.urdf, p.publish_tf,
                                      self.world.body.base_frame, self.signals.config,
                                      p.publish_limited_velocity)
        #: How the signals differ from the ideal ones (the start-up line; "" when ideal).
        self.signal_line = _signal_line(self.signals)
        _log_notes(self, [("info", self.signal_line)] if self.signal_line else [])
        subscribe_commands(self, self.inputs, p.cmd_vel_stamped, p.effort_stamped)
        serve(self)
        self.get_logger().info(f"sim: {p.mode}, dt {p.dt} s x {p.control_substeps}, awaiting "
                               + ("nothing" if self._realtime else self.lockstep.awaiting()))

    # -- parameters -----------------------------------------------------------------------------
    def _validate(self, values: NodeValues, previous: NodeValues | None) -> None:
        check_values(values, lambda v: robot_from_params(v)[0].arm_joints, self._lockstep_keys)

    def _lockstep_keys(self, topics: Sequence[str]) -> list[str]:
        return lockstep_keys(topics, self.resolve_topic_name)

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

    # -- services -------------------------------------------------------------------------------
    def reset_world(self) -> None:
        self.world.reset()
        self.inputs.clear()
        self.signals.reset()
        self.get_logger().info("reset: initial state restored, sim time 0")

    # -- outputs --------------------------------------------------------------------------------
    def publish_state(self) -> None:
        s, out = self.world.state(), outgoing(self.world, self.signals)
        if self._realtime:
            self.latency.published(wire.split_seconds(s.t), time.monotonic())
        self.outputs.publish(out, s.joint_names, s.effort.tolist(), self.p.publish_tf)
        self.outputs.limited_velocity(self.inputs[CMD_VEL])

    # -- stepping -------------------------------------------------------------------------------
    def apply_commands(self) -> None:
        """The commands' policy (:meth:`CommandInputs.current`): fresh ones applied, a
        stale velocity brakes, a stale effort idles the arm (``arm_idle``)."""
        wheels, tau = self.inputs.current(self.command_clock(), self.p.command_timeout,
                                          self.p.effort_timeout)
        if wheels is not None:
            self.world.set_wheels(*wheels)
        else:
            self.world.brake()
        if tau is not None:
            self.world.release_hold()
        else:
            tau = self.world.idle_torque(self.p.arm_idle)
        self.world.step(tau, self.p.control_substeps)
        self.steps += 1

    def wait_for_answers(self, executor, before: dict[str, int]) -> None:
        """The first state waits up to ``startup_timeout`` (the controllers may still be
        discovering the sim, across a network that takes a while), every later one
        ``lockstep_timeout``."""
        limit = (self.p.lockstep_timeout if self.steps
                 else max(self.p.startup_timeout, self.p.lockstep_timeout))
        self.lockstep.wait_for_answers(executor, before, limit, self.p.lockstep_retry,
                                       self.world.t)

    def close_the_loop(self, executor) -> None:
        """Realtime start: the first state goes out (again and again) until every awaited
        topic has answered it, so no period runs open-loop while the controllers are still
        discovering the sim."""
        before = self.lockstep.open(executor, self.world.t)
        self.publish_state()
        self.wait_for_answers(executor, before)
        self.lockstep.close(hold=False)   # from here on every command applied as it comes
        self.get_logger().info(f"realtime: loop closed on "
                               f"{self.lockstep.names(self.lockstep.awaited)}; stepping at "
                               "wall-clock rate")

    def running(self) -> bool:
        return not (self.stop is not None and self.stop.requested) and self._rcl_ok.ok()

    def run(self, executor, stop: StopFlag | None = None) -> int:
        self.stop = stop
        lockstep = self.p.mode == "lockstep"
        if self.gate.paused:
            self.get_logger().info("start_paused: stepping starts on ~/pause false or ~/step, "
                                   "without waiting for the controllers")
        else:
            self.lockstep.wait_for_publishers(executor, self.p.startup_timeout)
            if not lockstep and self.running():
                self.close_the_loop(executor)
        self.pacer.restart(self.world.t)
        timer = self.timer
        timer.restart()
        duration = self.p.duration
        while self.running():
            # Services and parameters are served while waiting for the commands (lockstep) or
            # for the next period (realtime); this extra pass keeps them served when every
            # period overruns (every 50 steps: an idle spin_once is not free).
            if self.steps % 50 == 0:
                executor.spin_once(timeout_sec=0.0)
            if self.ended or not self.gate.take():
                timer.wait_paused(lambda: executor.spin_once(timeout_sec=0.01), self.steps == 0)
                self.pacer.restart(self.world.t)
                continue
            before = (self.lockstep.open(executor, self.world.t, due(outgoing(
                self.world, self.signals))) if lockstep else {})
            self.publish_state()
            if duration > 0.0 and self.world.t >= duration - 1e-9:
                self.get_logger().info(finish_line(
                    self.steps, self.lockstep, self.inputs, duration, timer))
                if self.p.on_duration == "exit":
                    return 0
                self.ended = True   # held, paused, until ~/reset (on_duration: pause)
                self.gate.pause(True)
                self.get_logger().info(f"sim: {ENDED}")
                continue
            if lockstep:
                self.wait_for_answers(executor, before)
                self.lockstep.close()
            else:
                self.pacer.wait(executor, self.world.t, self.p.real_time_factor,
                                self.running)
                self.latency.period_end()
            code = self.advance()
            if code is not None:
                return code
            if self.world.t == 0.0:   # reset on divergence
                self.pacer.restart(self.world.t)
        return 0

    def advance(self) -> int | None:
        """One control period: apply the commands, step, check the physics. A fault (a
        non-finite or exploding state, a tip-over) is logged, the base braked, and then
        ``on_divergence``: the world reset (returns None) or :data:`EXIT_DIVERGED`."""
        self.apply_commands()
        fault = self.world.fault(self.p.tip_angle)
        if fault is None:
            return None
        self.world.brake()
        action = "resetting the world" if self.p.on_divergence == "reset" else "stopping"
        self.get_logger().error(f"{fault} at t = {self.world.t:.4f} s: base braked, {action} "
                                f"(on_divergence: {self.p.on_divergence})")
        if self.p.on_divergence == "reset":
            self.reset_world()
            return None
        return EXIT_DIVERGED

    def destroy_node(self) -> None:
        flush_publishers(self)
        for line in _exit_lines(self):
            print(f"sim: {line}", flush=True)
        self.world.close()
        super().destroy_node()


def due(out: Outgoing) -> list[str]:
    """The command topics that answer the state ``out``: the platform's where odometry goes
    out, the arm's where joint states do."""
    return ([CMD_VEL] if out.odom is not None else []) + (
        [EFFORT] if out.joints is not None else [])


def signals_of(world: World, p: NodeValues, rng: np.random.Generator) -> RobotSignals:
    """The robot's signals (:mod:`mm_sim_bridge.signals`) from the sim's parameters."""
    return world_signals(world, SignalConfig.of(p.dt * p.control_substeps, p), rng)


def _signal_line(signals: RobotSignals) -> str:
    """The start-up line saying how the signals differ from the ideal ones ("" if not)."""
    c = signals.config
    if c.ideal:
        return ""

    def rate(sampler) -> str:
        return "every period" if sampler.n == 1 else (
            f"{sampler.rate:g} Hz" + ("" if sampler.exact else f" (asked {sampler.asked:g})"))
    return (f"sim: signals /odom from the {c.odom_source.replace('_', ' ')} at "
            f"{rate(signals.odom_sampler)}, /joint_states at {rate(signals.joint_sampler)}, "
            f"encoders {c.encoder_ticks or 'exact'}"
            f"{' ticks/rev' if c.encoder_ticks else ''}, command delay "
            f"{c.command_delay * 1e3:g} ms, odometry noise {c.odom_noise:g}, joint noise "
            f"{c.joint_noise:g}")


def _exit_lines(node: SimNode) -> list[str]:
    """What the sim prints at exit: what it published, the base's largest tilt, and in
    realtime mode the latency and pacing summaries."""
    tilt, at = node.world.max_tilt
    lines = [f"published {node._counter.counts}",
             f"maximum tilt of the base {tilt:.4f} rad at t = {at:.3f} s (tip_angle "
             f"{node.p.tip_angle})"]
    if node.p.mode == "realtime" and node.latency.periods:
        lines += [node.latency.summary(), node.pacer.summary()]
    return lines


def main(argv: list[str] | None = None) -> int:
    return run_node(SimNode, argv, spin=lambda node, executor, stop: node.run(executor, stop))


if __name__ == "__main__":
    raise SystemExit(main())
