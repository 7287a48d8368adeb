"""Parameters of the ``sim`` node (pure specs; see :mod:`smc_core.params`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from mm_description.robots import ROBOTS
from smc_core.params import ParamSpec

SIM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("robot", "paper", "the simulated robot, by name: paper (the paper's 3-DOF arm "
              "on a differential-drive base) or iiwa (a KUKA LBR iiwa 7 on the same base); "
              "ignored when urdf_file or robot_description gives a robot of your own",
              choices=tuple(ROBOTS), read_only=True),
    ParamSpec("urdf_file", "", "path of a URDF file: simulate this robot instead of a shipped "
              "one (with base_link, left_wheel_joints, right_wheel_joints, arm_joints naming "
              "its parts); empty: none", read_only=True),
    ParamSpec("robot_description", "", "URDF text of a robot of your own (as ros2_control "
              "takes it), instead of urdf_file; empty: none", read_only=True),
    ParamSpec("base_link", "", "own URDF: the base link, its root link or a link fixed to it "
              "(odom gives its pose); empty: the root link", read_only=True),
    ParamSpec("left_wheel_joints", [], "own URDF: the driven wheel joints of the left side "
              "(one: differential drive; two or more: skid steer), velocity motors",
              min_length=0, item=str, read_only=True),
    ParamSpec("right_wheel_joints", [], "own URDF: the driven wheel joints of the right side",
              min_length=0, item=str, read_only=True),
    ParamSpec("caster_links", [], "own URDF: passive caster links, made frictionless",
              min_length=0, item=str, read_only=True),
    ParamSpec("payload_link", "", "own URDF: the link the payload parameter's point mass "
              "attaches to", read_only=True),
    ParamSpec("mode", "lockstep", "lockstep: step k+1 only after every expected command "
              "answered state k; realtime: step at wall-clock rate", choices=("lockstep",
                                                                               "realtime"),
              read_only=True),
    ParamSpec("dt", 0.001, "physics time step [s]", lo=1e-5, hi=0.05, read_only=True),
    ParamSpec("gravity", 9.8, "the gravitational acceleration [m/s^2] of the simulated site "
              "(give the arm controller's model the same)", lo=0.0, hi=100.0, read_only=True),
    ParamSpec("control_substeps", 1, "physics steps per control period (state published and "
              "command applied once per period)", lo=1, hi=1000, read_only=True),
    ParamSpec("real_time_factor", 1.0, "realtime mode: sim seconds per wall second",
              lo=0.01, hi=100.0),
    ParamSpec("gui", False, "open the PyBullet GUI (needs a display)", read_only=True),
    ParamSpec("duration", 0.0, "stop by itself after this much sim time [s]; 0 = run until "
              "stopped", lo=0.0, hi=1e6, read_only=True),
    ParamSpec("on_duration", "exit", "once duration has run (its last state published, the "
              "run's line logged): exit, or pause, serving ~/reset to start the next run on "
              "the same process (then ~/pause false; the run counts start over)",
              choices=("exit", "pause"), read_only=True),
    ParamSpec("initial_pose", [0.0, 0.0, 0.0], "initial base_link pose x [m], y [m], yaw "
              "[rad] in odom", lo=-1e4, hi=1e4, length=3, read_only=True),
    ParamSpec("initial_arm", [], "initial arm configuration [rad], one per arm joint in the "
              "order of arm_joints; empty: all zero (the paper's arm upright)", lo=-100.0,
              hi=100.0, min_length=0, item=float, read_only=True),
    ParamSpec("payload", 0.0, "point mass [kg] at the robot's payload link (the paper "
              "robot: the tip of link 3), unknown to the controllers", lo=0.0, hi=100.0,
              read_only=True),
    ParamSpec("wheel_friction", 1.5, "friction coefficient of the wheels", lo=0.0,
              hi=10.0, read_only=True),
    ParamSpec("joint_damping", 0.5, "viscous damping of the arm joints [N m s/rad] (an idle "
              "arm settles; 0 for the paper's frictionless model)", lo=0.0, hi=1e3,
              read_only=True),
    ParamSpec("joint_coulomb", 0.1, "Coulomb friction of the arm joints [N m] (smoothed over "
              "0.05 rad/s)", lo=0.0, hi=1e3, read_only=True),
    ParamSpec("wheel_torque_limit", 50.0, "wheel motor torque limit [N m]", lo=0.0, hi=1e4,
              read_only=True),
    ParamSpec("wheel_accel_limit", 20.0, "wheel motor acceleration limit [rad/s^2] (20: 2 m/s^2, "
              "below the wheels' slip limit)",
              lo=1e-3, hi=1e5, read_only=True),
    ParamSpec("brake_accel_limit", 10.0, "wheel deceleration limit [rad/s^2] when braking "
              "without a command (timeout, fault): 1 m/s^2; at 2 m/s^2 an emergency stop with "
              "the arm leaning forward pitches the default robot by 0.12 rad",
              lo=1e-3, hi=1e5, read_only=True),
    ParamSpec("effort_limit", 500.0, "arm commands are clamped to +-this [N m] (the actuators' "
              "limit)", lo=0.0, hi=1e15),
    ParamSpec("max_wheel_speed", 100.0, "wheel speed commands are clamped to +-this [rad/s]",
              lo=0.0, hi=1e6),
    ParamSpec("fixed_base", False, "weld the platform to the world (arm-only experiments)",
              read_only=True),
    ParamSpec("seed", 0, "seed of the sensor-noise generator", lo=0, hi=2**31 - 1,
              read_only=True),
    ParamSpec("joint_noise", 0.0, "std of Gaussian noise on published joint positions [rad]",
              lo=0.0, hi=1.0, read_only=True),
    ParamSpec("odom_source", "ground_truth", "what /odom carries: ground_truth (the base's "
              "pose and twist as simulated) or wheels (integrated from the driven wheels' "
              "encoders with the URDF's radius and separation, as diff_drive_controller does: "
              "slip becomes drift; the ground truth then on /ground_truth/odom)",
              choices=("ground_truth", "wheels"), read_only=True),
    ParamSpec("odom_rate", 0.0, "rate [Hz] of /odom (a base driver's: diff_drive_controller "
              "publishes at 50 Hz); 0 = every control period. A sample every n periods, n the "
              "nearest whole number", lo=0.0, hi=1e5, read_only=True),
    ParamSpec("joint_state_rate", 0.0, "rate [Hz] of /joint_states (an arm driver's); 0 = "
              "every control period", lo=0.0, hi=1e5, read_only=True),
    ParamSpec("encoder_ticks", 0, "encoder counts per revolution of every revolute joint "
              "(wheels, arm): positions quantised, velocities differenced from them between "
              "samples; 0 = exact", lo=0, hi=2**30, read_only=True),
    ParamSpec("command_delay", 0.0, "time [s, the command clock] from a command's arrival to "
              "its effect (a driver's latency)", lo=0.0, hi=10.0, read_only=True),
    ParamSpec("odom_noise", 0.0, "std of Gaussian noise on the odometry's twist (v [m/s], "
              "omega [rad/s])", lo=0.0, hi=10.0, read_only=True),
    ParamSpec("arm_joints", [], "the arm joints (torque mode) in the order of the effort "
              "command and /joint_states: own URDF, required; a shipped robot, a permutation "
              "of its arm joints; empty: the shipped robot's own order", min_length=0, item=str,
              read_only=True),
    ParamSpec("cmd_vel_stamped", False, "subscribe /cmd_vel as TwistStamped instead of Twist "
              "(lockstep: its answer to a state is the command stamped as that state)",
              read_only=True),
    ParamSpec("effort_stamped", False, "subscribe the effort command as sensor_msgs/JointState "
              "(efforts by joint name, stamped as the state they answer) instead of "
              "Float64MultiArray in arm_joints order", read_only=True),
    ParamSpec("command_timeout", 0.5, "a velocity command older than this [s: sim time in "
              "lockstep, wall time in realtime] is replaced by braking (as ros2_control's "
              "cmd_vel_timeout)", lo=1e-3, hi=1e4),
    ParamSpec("effort_timeout", 0.05, "an effort command older than this [s, same clock] is "
              "replaced by arm_idle: a torque is not safe to hold on a moving arm (held 0.5 s "
              "it tips the default robot over; torque-controlled arms' drivers stop within "
              "milliseconds of a lost command)", lo=1e-3, hi=1e4),
    ParamSpec("arm_idle", "hold", "arm torque without a fresh effort command: hold (a stiff "
              "PD hold where the arm is when its commands stop, the initial configuration "
              "before any) or zero (as ros2_controllers' effort controllers)",
              choices=("hold", "zero")),
    ParamSpec("lockstep_topics", ["/cmd_vel", "/effort_controller/commands"], "command "
              "topics lockstep waits for, by their default or their remapped names (a topic "
              "that times out is not waited for again until it delivers)", min_length=0,
              read_only=True),
    ParamSpec("lockstep_retry", 0.01, "wall time [s] after which lockstep publishes the same "
              "state again while an answer is missing (a lost sample over a lossy link); "
              "each later copy waits twice as long, up to 0.1 s",
              lo=1e-3, hi=10.0),
    ParamSpec("lockstep_timeout", 1.0, "wall time [s] lockstep waits for commands before "
              "stepping anyway (counted and logged)", lo=1e-3, hi=600.0),
    ParamSpec("startup_timeout", 30.0, "wall time [s] to wait for a publisher on every "
              "lockstep_topics command (both modes; realtime then also waits for their first "
              "answers) before the first step", lo=0.0, hi=3600.0, read_only=True),
    ParamSpec("tip_angle", 0.2, "a tilt of the base (roll and pitch together) beyond this "
              "[rad] is a tip-over: one error line, the base braked, then on_divergence (the "
              "default robot, arm at the paper's q(0), tips statically at 0.21 rad of forward "
              "pitch and 0.45 rad of roll)", lo=0.01, hi=3.2),
    ParamSpec("on_divergence", "stop", "when the physics state becomes non-finite, explodes "
              "or the base tips over: stop the node (exit 3) or reset the world",
              choices=("stop", "reset")),
    ParamSpec("start_paused", False, "start paused (resume with ~/pause false, or ~/step)",
              read_only=True),
    ParamSpec("publish_limited_velocity", False, "publish the velocity command the base's "
              "driver took on /cmd_vel_out (TwistStamped, stamped with the sim time it was "
              "taken at), as diff_drive_controller does with its publish_limited_velocity: the "
              "arm controller's model of the drive reads it", read_only=True),
    ParamSpec("publish_tf", True, "publish odom->base_link on /tf when tf2_msgs is "
              "importable"),
)


def check_values(values: Mapping[str, Any], robot_joints: Callable[[Mapping[str, Any]], Any],
                 lockstep_keys: Callable[[Any], Any]) -> None:
    """What the specs alone cannot check (``ValueError``): ``initial_arm`` has one angle per
    arm joint of the robot (``robot_joints``), ``lockstep_topics`` names command topics."""
    joints = robot_joints(values)
    if values["initial_arm"] and len(values["initial_arm"]) != len(joints):
        raise ValueError(f"initial_arm has {len(values['initial_arm'])} elements for "
                         f"{len(joints)} arm joints")
    lockstep_keys(values["lockstep_topics"])


#: ``initial_positions.<joint>``: a held joint's position (a map in a params file).
HELD_PREFIX = "initial_positions."


def initial_positions(overrides: dict[str, Any]) -> dict[str, float]:
    """``initial_positions.<joint>`` from the start-up overrides (``-p``, a params file's
    map; rclpy ``Parameter`` objects): the held joints' positions, declared by the node once
    the robot is built (ValueError for a value that is no number)."""
    out = {}
    for key, param in overrides.items():
        if key.startswith(HELD_PREFIX):
            value = param.value
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{key} must be a number, got {value!r}")
            out[key[len(HELD_PREFIX):]] = float(value)
    return out
