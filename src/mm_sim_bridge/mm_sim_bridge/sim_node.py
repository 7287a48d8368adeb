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

The per-step messages are written and read as bytes through :mod:`smc_core.wire`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import TransformStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from mm_description.robots import PAPER_ROBOT
from mm_sim_bridge.realtime import CommandLatency, deadline
from mm_sim_bridge.sim_params import SIM_SPECS
from mm_sim_bridge.world import World, WorldConfig
from smc_core import wire
from smc_core.timing import LogThrottle
from smc_ros.node_params import ParameterBinder
from smc_ros.node_runtime import (
    LATEST,
    RELIABLE_PUB,
    PublishCounter,
    StopFlag,
    create_wire_subscription,
    flush_publishers,
    run_node,
)

try:  # tf2_msgs is not in the PyPI wheel set; /tf is published only where it exists.
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the installation
    TFMessage = None

CMD_VEL, EFFORT = "/cmd_vel", "/effort_controller/commands"
EXIT_DIVERGED = 3


class Command:
    """Latest valid command of one topic, with the sim time it arrived at."""

    def __init__(self) -> None:
        self.value: Sequence[float] | None = None
        self.t_received = -math.inf
        self.arrivals = 0
        self.timed_out_logged = False

    def fresh(self, t: float, timeout: float) -> bool:
        return self.value is not None and t - self.t_received <= timeout


class SimNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__("sim", **kwargs)
        self.binder = ParameterBinder(self, [(s.name, s) for s in SIM_SPECS], self._validate)
        p = self.binder.values
        self.world = World(WorldConfig.from_params(p, robot=self.robot))
        self.rng = np.random.default_rng(p["seed"])
        self._arm_order = [p["arm_joints"].index(n) for n in self.robot.arm_joints]
        self.commands = {CMD_VEL: Command(), EFFORT: Command()}
        #: lockstep_topics by their default names (the keys of ``commands``).
        self.lockstep = self._lockstep_keys(p["lockstep_topics"])
        self.awaited = list(self.lockstep)
        self.lockstep_timeouts = 0
        self.retries = 0             # states published again (lockstep_retry)
        self.stale_commands = 0      # stamped commands rejected as stale
        self._hold_q: np.ndarray | None = self.world.arm_positions()
        self.steps = 0
        self.paused = bool(p["start_paused"])
        self._step_requests = 0
        self.stop: StopFlag | None = None
        # Realtime mode: state publication -> arrival of the command answering it.
        self.latency = CommandLatency(self.lockstep)
        self._realtime = p["mode"] == "realtime"   # read-only parameter
        self.overruns, self.dropped = 0, 0.0
        self._counter = PublishCounter()
        self._throttle = LogThrottle(1.0)
        self.clock_pub = self.create_publisher(Clock, "/clock", RELIABLE_PUB)
        self.js_pub = self.create_publisher(JointState, "/joint_states", RELIABLE_PUB)
        self.odom_pub = self.create_publisher(Odometry, "/odom", RELIABLE_PUB)
        self.tf_pub = (self.create_publisher(TFMessage, "/tf", RELIABLE_PUB)
                       if TFMessage is not None else None)
        stamped = p["cmd_vel_stamped"]
        subs = {
            CMD_VEL: create_wire_subscription(
                self, TwistStamped if stamped else Twist, CMD_VEL,
                wire.decode_twist_stamped if stamped else wire.decode_twist, self._on_cmd_vel,
                LATEST, lambda reason: self._accept(CMD_VEL, None, reason, "undecodable"),
                fix="set the sim's cmd_vel_stamped parameter to match the publisher (true "
                    "for geometry_msgs/msg/TwistStamped)"),
            EFFORT: create_wire_subscription(
                self, Float64MultiArray, EFFORT, wire.decode_float64_multi_array,
                self._on_effort, LATEST,
                lambda reason: self._accept(EFFORT, None, reason, "undecodable")),
        }
        #: The command topics' names as subscribed (remappings applied), for checks and logs.
        self.topic_names = {key: sub.topic_name for key, sub in subs.items()}
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.get_logger().info(
            f"sim: {p['mode']}, dt {p['dt']} s x {p['control_substeps']}, awaiting "
            f"{self._names(self.awaited) if p['mode'] == 'lockstep' else 'nothing'}")

    # -- parameters -----------------------------------------------------------------------------
    #: The simulated robot.
    robot = PAPER_ROBOT

    def _validate(self, values: dict[str, Any], previous: dict[str, Any] | None) -> None:
        joints = self.robot.arm_joints
        if sorted(values["arm_joints"]) != sorted(joints):
            raise ValueError(f"arm_joints must be a permutation of {list(joints)}")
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

    def _names(self, keys: Sequence[str]) -> list[str]:
        """Command topics by the names they are subscribed under."""
        names = getattr(self, "topic_names", {})
        return [names.get(k, k) for k in keys]

    @property
    def p(self) -> dict[str, Any]:
        return self.binder.values

    # -- command inputs -------------------------------------------------------------------------
    def _accept(self, topic: str, value: Sequence[float] | None, reason: str = "",
                kind: str = "", header: wire.Header | None = None) -> None:
        cmd = self.commands[topic]
        cmd.arrivals += 1   # an answer for lockstep even when rejected
        if value is None:
            self._log_kind(f"{topic}:{kind}",
                           f"{self.topic_names[topic]} command rejected: {reason}")
            return
        if self._realtime:
            self.latency.answered(
                topic, None if header is None else (header.stamp.sec, header.stamp.nanosec),
                time.monotonic())
        if header is not None and topic == CMD_VEL and self._stale(header):
            return
        cmd.value, cmd.t_received = value, self.command_clock()
        if cmd.timed_out_logged:
            self.get_logger().info(f"{self.topic_names[topic]}: commands resumed")
            cmd.timed_out_logged = False
        if topic not in self.awaited and topic in self.lockstep:
            self.awaited.append(topic)

    def command_clock(self) -> float:
        """The clock of ``command_timeout``: sim time in lockstep (the loop waits for the
        commands: a slow machine is no fault), the steady clock in realtime (as on a robot:
        a lost link brakes the base within ``command_timeout`` of wall time, whatever the
        sim's speed)."""
        return time.monotonic() if self._realtime else self.world.t

    def _stale(self, header: wire.Header) -> bool:
        """A stamped command answering a state more than ``command_timeout`` (sim seconds)
        older than the newest one published: rejected and counted (a reconnect must not
        replay old commands)."""
        stamp = header.stamp.sec + header.stamp.nanosec * 1e-9
        if stamp <= 0.0 or self.world.t - stamp <= self.p["command_timeout"]:
            return False
        self.stale_commands += 1
        self._log_kind("stale", f"{self.topic_names[CMD_VEL]}: a command answering the state "
                                f"of t = {stamp:.3f} s arrived at t = {self.world.t:.3f} s: "
                                "stale, rejected")
        return True

    def _log_kind(self, key: str, text: str) -> None:
        """One warning per kind of bad input per second."""
        line = self._throttle.line(key, time.monotonic(), text)
        if line is not None:
            self.get_logger().warning(line)

    def _on_cmd_vel(self, msg: wire.TwistView) -> None:
        v = (msg.linear[0], msg.angular[2])
        if not (math.isfinite(v[0]) and math.isfinite(v[1])):
            self._accept(CMD_VEL, None, f"non-finite v/omega {list(v)}", "nonfinite")
            return
        self._accept(CMD_VEL, v, header=msg.header)

    def _on_effort(self, data: tuple[float, ...]) -> None:
        if len(data) != len(self._arm_order):
            self._accept(EFFORT, None, f"expected {len(self._arm_order)} efforts "
                                       f"({self.p['arm_joints']}), got {len(data)}", "length")
            return
        if not all(map(math.isfinite, data)):
            self._accept(EFFORT, None, f"non-finite efforts {list(data)}", "nonfinite")
            return
        limit = self.p["effort_limit"]
        if not all(-limit <= x <= limit for x in data):
            self._log_kind(f"{EFFORT}:clamped", f"{self.topic_names[EFFORT]}: efforts "
                                                  f"{list(data)} clamped to +-{limit} N m")
            data = tuple(min(max(x, -limit), limit) for x in data)
        self._accept(EFFORT, [data[i] for i in self._arm_order])

    # -- services -------------------------------------------------------------------------------
    def _on_reset(self, req, res):
        self.reset_world()
        res.success, res.message = True, "world reset to the initial state (t = 0)"
        return res

    def reset_world(self) -> None:
        self.world.reset()
        self._hold_q = self.world.arm_positions()
        for c in self.commands.values():
            c.value, c.t_received = None, -math.inf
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
        sec, nanosec = wire.split_seconds(s.t)
        if self._realtime:
            self.latency.published((sec, nanosec), time.monotonic())
        q = s.q
        if self.p["joint_noise"] > 0.0:
            q = q + self.rng.normal(0.0, self.p["joint_noise"], q.shape)
        self._counter.publish(self.js_pub, wire.encode_joint_state(
            sec, nanosec, "", s.joint_names, q.tolist(), s.dq.tolist(), s.effort.tolist()))
        self._counter.publish(self.odom_pub, wire.encode_odometry(
            sec, nanosec, "odom", "base_link", s.position, s.orientation, s.twist_body[:3],
            s.twist_body[3:]))
        # /clock after the two state messages: the controllers' inputs go out first.
        if self.clock_pub.get_subscription_count() > 0:   # use_sim_time nodes, recorders
            self._counter.publish(self.clock_pub, wire.encode_clock(sec, nanosec))
        if (self.tf_pub is not None and self.p["publish_tf"]
                and self.tf_pub.get_subscription_count() > 0):
            tf = TransformStamped()
            tf.header.stamp.sec, tf.header.stamp.nanosec = sec, nanosec
            tf.header.frame_id = "odom"
            tf.child_frame_id = "base_link"
            tr = tf.transform
            tr.translation.x, tr.translation.y, tr.translation.z = s.position
            r = tr.rotation
            r.x, r.y, r.z, r.w = s.orientation
            self._counter.publish(self.tf_pub, TFMessage(transforms=[tf]))

    # -- stepping -------------------------------------------------------------------------------
    def apply_commands(self) -> None:
        t, timeout = self.command_clock(), self.p["command_timeout"]
        vel, eff = self.commands[CMD_VEL], self.commands[EFFORT]
        for topic, cmd in ((CMD_VEL, vel), (EFFORT, eff)):
            if cmd.value is not None and not cmd.fresh(t, timeout) and not cmd.timed_out_logged:
                self.get_logger().warning(
                    f"{self.topic_names[topic]}: last command {t - cmd.t_received:.3f} s old "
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
            tau = np.zeros(len(self._arm_order))
        self.world.step(tau, self.p["control_substeps"])
        self.steps += 1

    def wait_for_controllers(self, executor) -> None:
        """Lockstep start: until every awaited topic has a publisher (or startup_timeout)."""
        deadline = time.monotonic() + self.p["startup_timeout"]
        while self.running() and time.monotonic() < deadline:
            if all(self.count_publishers(self.topic_names[t]) > 0 for t in self.awaited):
                return
            executor.spin_once(timeout_sec=0.01)
        missing = [self.topic_names[t] for t in self.awaited
                   if self.count_publishers(self.topic_names[t]) == 0]
        if missing:
            self.get_logger().warning(f"no publisher on {missing} after "
                                      f"{self.p['startup_timeout']} s: starting anyway")

    def wait_for_answers(self, executor, before: dict[str, int]) -> None:
        """Until every awaited topic has answered the state just published; the first state
        waits up to ``startup_timeout`` (the controllers may still be discovering the sim,
        across a network that takes a while), every later one ``lockstep_timeout``."""
        limit = (self.p["lockstep_timeout"] if self.steps
                 else max(self.p["startup_timeout"], self.p["lockstep_timeout"]))
        deadline = time.monotonic() + limit
        retry = time.monotonic() + self.p["lockstep_retry"]
        while self.running():
            pending = [t for t in self.awaited if self.commands[t].arrivals <= before[t]]
            if not pending:
                return
            now = time.monotonic()
            if now > deadline:
                self.lockstep_timeouts += 1
                self.get_logger().warning(
                    f"lockstep: no answer on {self._names(pending)} within "
                    f"{limit:g} s "
                    f"at t = {self.world.t:.3f} s (timeout #{self.lockstep_timeouts}); not "
                    "waiting for it until it delivers again")
                for t in pending:
                    self.awaited.remove(t)
                return
            if now > retry:
                # The state or its answer was lost (best effort: a lossy link, or the state
                # went out before the controllers' subscriptions matched): the same state
                # again. A controller answers a repeated state with the same command.
                self.publish_state()
                self.retries += 1
                retry = now + self.p["lockstep_retry"]
            # spin_once returns as soon as it has run a callback: the timeout only bounds how
            # late the deadline and stop checks above come.
            executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - now)))

    def close_the_loop(self, executor) -> None:
        """Realtime start: the first state goes out (again and again) until every awaited
        topic has answered it, so no period runs open-loop while the controllers are still
        discovering the sim."""
        before = {t: c.arrivals for t, c in self.commands.items()}
        self.publish_state()
        self.wait_for_answers(executor, before)
        self.get_logger().info(f"realtime: loop closed on {self._names(self.awaited)}; "
                               "stepping at wall-clock rate")

    def running(self) -> bool:
        return rclpy.ok() and not (self.stop is not None and self.stop.requested)

    def run(self, executor, stop: StopFlag | None = None) -> int:
        self.stop = stop
        lockstep = self.p["mode"] == "lockstep"
        if self.paused:
            self.get_logger().info("start_paused: stepping starts on ~/pause false or ~/step, "
                                   "without waiting for the controllers")
        else:
            self.wait_for_controllers(executor)
            if not lockstep and self.running():
                self.close_the_loop(executor)
        wall0, sim0 = time.monotonic(), self.world.t
        wall_start, cpu_start = wall0, time.process_time()
        period = self.p["dt"] * self.p["control_substeps"]
        duration = self.p["duration"]
        while self.running():
            # Services and parameters are served while waiting for the commands (lockstep) or
            # for the next period (realtime); this extra pass keeps them served when every
            # period overruns (every 50 steps: an idle spin_once is not free).
            if self.steps % 50 == 0:
                executor.spin_once(timeout_sec=0.0)
            if self.paused and self._step_requests == 0:
                executor.spin_once(timeout_sec=0.01)
                wall0, sim0 = time.monotonic(), self.world.t
                if self.steps == 0:   # the real-time factor counts from the first step
                    wall_start, cpu_start = wall0, time.process_time()
                continue
            if self._step_requests:
                self._step_requests -= 1
            before = {t: c.arrivals for t, c in self.commands.items()}
            self.publish_state()
            if duration > 0.0 and self.world.t >= duration - 1e-9:
                wall = time.monotonic() - wall_start
                cpu = (time.process_time() - cpu_start) / max(self.steps, 1)
                self.get_logger().info(
                    f"duration {duration} s reached after {self.steps} steps "
                    f"({self.lockstep_timeouts} lockstep timeouts, {self.retries} states sent "
                    f"again, {self.stale_commands} stale commands rejected) in {wall:.2f} s "
                    "wall: "
                    f"real-time factor {self.world.t / wall:.3f}, CPU {cpu * 1e6:.0f} us per "
                    "step")
                return 0
            if lockstep:
                self.wait_for_answers(executor, before)
            else:
                period_wall = period / self.p["real_time_factor"]
                target, dropped = deadline(
                    wall0 + (self.world.t + period - sim0) / self.p["real_time_factor"],
                    time.monotonic(), period_wall)
                if dropped:   # the sim overran: no short periods to catch up
                    wall0 += dropped
                    self.overruns += 1
                    self.dropped += dropped
                while self.running() and time.monotonic() < target:
                    executor.spin_once(timeout_sec=max(0.0, min(target - time.monotonic(),
                                                                0.001)))
                self.latency.period_end()
            code = self.advance()
            if code is not None:
                return code
            if self.world.t == 0.0:   # reset on divergence
                wall0, sim0 = time.monotonic(), self.world.t
        return 0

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
            print(f"sim: {self.overruns} overruns (the sim itself later than a period end; "
                  f"{self.dropped * 1e3:.1f} ms of wall time dropped, not caught up)",
                  flush=True)
        self.world.close()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(SimNode, argv, spin=lambda node, executor, stop: node.run(executor, stop))


if __name__ == "__main__":
    raise SystemExit(main())
