"""The paper's scenario on the simulated robot: the parameters given to each node by the demo
and the closed-loop tests (one definition).

The nodes' defaults hold the robot still (reference ``hold``); this scenario asks for the
paper's trajectories. The platform controller's default limits already fit the simulated
robot (see ``smc_platform_controller.laws.LIMIT_SPECS``). The arm joints of the paper's model
are frictionless, so the simulator's joint damping and friction are switched off here.
"""

from __future__ import annotations

from typing import Any

from smc_arm_controller.rollout import PAPER_Q0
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
ROBOTS = {
    "paper": (platform_params, arm_params, sim_params),
    "iiwa": (platform_params, iiwa_arm_params, iiwa_sim_params),
}
