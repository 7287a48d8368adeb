"""The QoS profiles of the suite's topics, one definition each (why each is what it is:
``docs/network.md``)."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: References and trajectories (sporadic; each one matters): reliable, keep last 10
#: (ros2_controllers' default).
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: Per-step inputs (a controller's state input): the latest sample wins. Best effort matches
#: reliable and best-effort (sensor-data) publishers alike and never waits for a repair: over
#: a lossy link one lost sample would otherwise hold back every later one until the writer's
#: next heartbeat, and a reconnect would deliver a burst of old samples. Depth 1: never a
#: backlog (ros2_controllers' realtime buffers do the same).
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                    history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: The sim's command inputs: best effort as :data:`LATEST` (a lost command is replaced by the
#: next one, never repaired late), but a thousand kept, so that in lockstep the first command
#: after a state (its answer) is not overwritten by later ones before the sim takes it: a sim
#: held up gets a watchdog output from each controller every 20 ms once its state_timeout has
#: passed (with ten kept, a stall of more than about 0.45 s would push the answer out).
COMMANDS_IN = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: An input taken now and then by polling (:class:`smc_ros.topics.PolledSubscription`): best
#: effort as :data:`LATEST`, a thousand kept, so that the samples between two takes are all
#: there, even when the node was held up while a lockstep sim sent its state again every
#: few ms (a copy each time): the step before's is never pushed out.
POLLED_IN = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                       history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: The arm controller's base-motion input (``/odom`` or ``/cmd_vel`` beside its joint
#: states): as :data:`POLLED_IN`, a thousand kept. A state uses the newest sample older than
#: itself (the step before's); while the node is held up (descheduled, stopped) its samples
#: wait in the middleware's history, and a lockstep sim sends the current state again and
#: again meanwhile: ten kept, the copies pushed the step before's sample out and the state was
#: answered with an older base motion (a lockstep run parted from its twin).
BASE_MOTION_IN = POLLED_IN

#: Per-step outputs (states, diagnostics): reliable with a deep history, so a reliable reader
#: that falls behind for a while (a recorder, a plotting tool) still gets every sample.
RELIABLE_PUB = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

#: A command older than this is worth nothing [s]: it is dropped from the writer's history.
#: Twice the sim's default command_timeout: a recorder that falls that far behind on a
#: loaded machine still takes every command (at 0.5 s one demo run in ten under heavy load
#: lost 53 /cmd_vel samples).
COMMAND_LIFESPAN = 1.0

#: Commands (``/cmd_vel``, efforts): as :data:`RELIABLE_PUB` (a recorder still takes every
#: one), but each sample expires after :data:`COMMAND_LIFESPAN`, so a reliable reader (a
#: robot's own controller) that reconnects after a partition never gets old commands.
COMMAND_PUB = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE,
                         lifespan=Duration(seconds=COMMAND_LIFESPAN))

#: ``/robot_description`` (robot_state_publisher's QoS): reliable, transient local, the
#: latest kept for a subscriber that comes later.
DESCRIPTION = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
