"""The paper's scenario on the simulated robot: the parameters given to each node by the demo
and the closed-loop tests (one definition).

The nodes' defaults hold the robot still (reference ``hold``); this scenario asks for the
paper's trajectories. The platform controller's default limits already fit the simulated
robot (see ``smc_platform_controller.laws.LIMIT_SPECS``). The arm joints of the paper's model
are frictionless, so the simulator's joint damping and friction are switched off here.
"""

from __future__ import annotations

import math
from typing import Any

from mm_description.robots import IIWA_ROBOT
from mm_sim_bridge.signals import REAL_SIGNALS
from smc_arm_controller.rollout import PAPER_Q0
from smc_platform_controller.kinematics import reference_from_error
from smc_platform_controller.rollout import PAPER_INITIAL_ERROR

#: The paper's platform initial error: the reference circle v_r = omega_r = 1 starts at the
#: robot's pose offset by it.
PLATFORM_INITIAL_ERROR = list(PAPER_INITIAL_ERROR)


def platform_params(law: str = "smc", **extra: Any) -> dict[str, Any]:
    return {"law": law, "initial_error": PLATFORM_INITIAL_ERROR, "reference.type": "circle",
            **extra}


def arm_params(law: str = "ntsm", **extra: Any) -> dict[str, Any]:
    return {"law": law, "reference.type": "paper", **extra}


def sim_params(duration: float = 5.0, **extra: Any) -> dict[str, Any]:
    return {"mode": "lockstep", "duration": duration, "initial_arm": list(PAPER_Q0),
            "joint_damping": 0.0, "joint_coulomb": 0.0, **extra}


#: The parameters of (platform_controller, arm_controller, sim) by which every command carries
#: the stamp of the state it answers (TwistStamped, as Jazzy's diff_drive_controller takes it;
#: the efforts as a JointState by joint name), so the lockstep sim matches each answer to its
#: state exactly: a run is the same run under any stall, resend or late answer. The demo runs
#: so; the nodes' defaults stay the ros2_controllers' unstamped Twist and effort array.
STAMPED = ({"stamped": True}, {"stamped": True},
           {"cmd_vel_stamped": True, "effort_stamped": True})


def real_arm_params() -> dict[str, Any]:
    """The arm controller told what :data:`REAL_SIGNALS`' drivers do, as a user configures it
    for a robot's: the joints' encoders and latency for its observer (V1-V4), the base
    driver's wheel acceleration (the sim's ``wheel_accel_limit`` at the default wheels' rim)
    and latency for its model of the drive (B1-B4, on the sim's /cmd_vel_out: :data:`REAL_SIM`)."""
    from mm_sim_bridge.sim_params import SIM_SPECS
    from smc_core.functions import GEOMETRY

    wheel_accel = next(s.default for s in SIM_SPECS if s.name == "wheel_accel_limit")
    return {"velocity.estimate": "observer", "velocity.delay": REAL_SIGNALS["command_delay"],
            "velocity.encoder_ticks": REAL_SIGNALS["encoder_ticks"],
            "base_motion.drive_acceleration": wheel_accel * GEOMETRY.rw,
            "base_motion.drive_delay": REAL_SIGNALS["command_delay"]}


#: The sim's parameters on a real robot's signals: :data:`REAL_SIGNALS`, and its driver
#: publishing the commands it took on /cmd_vel_out (diff_drive_controller's
#: ``publish_limited_velocity``), which the arm's model of the drive reads.
REAL_SIM: dict[str, Any] = {**REAL_SIGNALS, "publish_limited_velocity": True}


def stamped(platform: dict[str, Any], arm: dict[str, Any], sim: dict[str, Any]
            ) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """The three nodes' parameters with :data:`STAMPED` on top."""
    pf_s, arm_s, sim_s = STAMPED
    return {**platform, **pf_s}, {**arm, **arm_s}, {**sim, **sim_s}


# -- the worked example: the KUKA LBR iiwa 7 on the same platform -----------------------------
#: The 7-DOF arm's reference: sinusoids of 0.2 rad at 0.2 Hz about a bent pose well inside
#: the joint limits (away from the stretched-out singularity).
IIWA_CENTRE = [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]
#: The arm starts this far [rad] from its reference on every joint.
IIWA_INITIAL_ERROR = 0.3


def iiwa_arm_params(law: str = "ntsm", **extra: Any) -> dict[str, Any]:
    from mm_description.robots import IIWA_ROBOT

    return {"model": "pinocchio", "joints": list(IIWA_ROBOT.arm_joints), "law": law,
            "reference.type": "sine", "reference.setpoint": IIWA_CENTRE,
            "reference.amplitude": [0.2], "reference.frequency": [0.2], **extra}


def iiwa_sim_params(duration: float = 5.0, **extra: Any) -> dict[str, Any]:
    """The iiwa's joints frictionless, as its model is (the simulator's default damping of
    0.5 N m s/rad is, on the light wrist joints, hundreds of rad/s^2 per rad/s that the
    model does not know)."""
    return {"robot": "iiwa", "mode": "lockstep", "duration": duration,
            "initial_arm": [c + IIWA_INITIAL_ERROR for c in IIWA_CENTRE],
            "joint_damping": 0.0, "joint_coulomb": 0.0, **extra}


#: Per robot: the parameters of (platform_controller, arm_controller, sim).
def iiwa_platform_params(law: str = "smc", **extra: Any) -> dict[str, Any]:
    """The platform keeps the base's motion within what the iiwa's joints bear (S8)."""
    return platform_params(law, **{"stability.arm_joints": list(IIWA_ROBOT.arm_joints),
                                    **extra})


ROBOTS = {
    "paper": (platform_params, arm_params, sim_params),
    "iiwa": (iiwa_platform_params, iiwa_arm_params, iiwa_sim_params),
}


# -- the tool in the world (--task ee) ---------------------------------------------------------
#: The height [m] of base_link's origin above the floor in odom (the wheels' axle: their
#: radius).
BASE_HEIGHT = 0.1
#: Where the tool's target is on the base's reference path, in base_link [m].
PAPER_TOOL = (-0.2, -0.3, 0.5)
#: The target's vertical sine on its circle: amplitude [m], frequency [Hz].
EE_WAVE = (0.05, 0.25)
#: The iiwa's tool target on the path: its tool at this pose (the worked example's centre
#: pose turned to the rear right), also the rest pose of its redundant motion.
IIWA_TOOL_POSE = [-2.0, 0.3, 0.0, -1.6, 0.0, 0.6, 0.0]
#: The joint reference's limits in the scenario (the node's defaults are 2 rad/s and
#: 20 rad/s^2): the arm turning against the base's initial hard turns needs more.
EE_LIMITS = {"task.max_velocity": [4.0], "task.max_acceleration": [40.0]}


def ee_circle(tool_in_base, yaw_in_base: float | None = None) -> dict[str, Any]:
    """``task.*`` of a target fixed to the platform's reference path (the circle the platform
    controller's scenario drives, ``v_r = omega_r = 1`` from the paper's initial error): the
    point ``tool_in_base`` of base_link's frame at the reference pose, so a circle about the
    path's centre, turning with it; a vertical sine on top. ``yaw_in_base`` (full pose): the
    tool's yaw against the reference heading (the roll and pitch given with it)."""
    x0, y0, th0 = (float(v) for v in reference_from_error(0.0, 0.0, 0.0, *PAPER_INITIAL_ERROR))
    cx, cy = x0 - math.sin(th0), y0 + math.cos(th0)       # v_r / omega_r = 1 m
    dx, dy, dz = (float(v) for v in tool_in_base)
    px = x0 + math.cos(th0) * dx - math.sin(th0) * dy
    py = y0 + math.sin(th0) * dx + math.cos(th0) * dy
    out = {"reference.type": "ee_circle", "task.center": [cx, cy, BASE_HEIGHT + dz],
           "task.radius": math.hypot(px - cx, py - cy),
           "task.phase": math.atan2(py - cy, px - cx), "task.rate": 1.0,
           "task.z_amplitude": EE_WAVE[0], "task.z_frequency": EE_WAVE[1]}
    return out


def ee_arm_params(robot: str, law: str = "ntsm") -> dict[str, Any]:
    """The arm controller's parameters of ``--task ee`` for ``robot``: its tool on a target
    fixed to the platform's reference path (the URDF from /robot_description)."""
    from mm_description.robots import ROBOTS as SPECS
    from mm_description.robots import share_directory
    from smc_arm_controller.kinematics import ArmKinematics

    spec = SPECS[robot]
    kin = ArmKinematics((share_directory() / "urdf" / spec.urdf).read_text(),
                        list(spec.arm_joints))
    if robot == "paper":
        return {**arm_params(law), **ee_circle(PAPER_TOOL), **EE_LIMITS}
    import pinocchio as pin

    p, R = kin.pose(IIWA_TOOL_POSE)
    th0 = float(reference_from_error(0.0, 0.0, 0.0, *PAPER_INITIAL_ERROR)[2])
    rpy = pin.rpy.matrixToRpy(pin.rpy.rpyToMatrix(0.0, 0.0, th0) @ R)
    return {**iiwa_arm_params(law), **ee_circle(p), **EE_LIMITS,
            "task.orientation": [float(a) for a in rpy], "task.rest_pose": list(IIWA_TOOL_POSE)}


def ee_sim_params(robot: str, duration: float = 8.0, **extra: Any) -> dict[str, Any]:
    """The sim's parameters of ``--task ee``: the iiwa starts 0.3 rad off its tool pose on
    every joint (the paper's arm at its q(0), as in the joint scenario)."""
    if robot == "paper":
        return sim_params(duration, **extra)
    return iiwa_sim_params(duration, **{
        "initial_arm": [c + IIWA_INITIAL_ERROR for c in IIWA_TOOL_POSE], **extra})
