"""The paper's scenario on the simulated robot: the parameters given to each node by the demo
and the closed-loop tests (one definition).

The nodes' defaults hold the robot still (reference ``hold``); this scenario asks for the
paper's trajectories. The platform controller's default limits already fit the simulated
robot (see ``smc_platform_controller.laws.LIMIT_SPECS``). The arm joints of the paper's model
are frictionless, so the simulator's joint damping and friction are switched off here.
"""

from __future__ import annotations

from typing import Any

from smc_arm_controller.offline import PAPER_Q0
from smc_platform_controller.offline import PAPER_INITIAL_ERROR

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
