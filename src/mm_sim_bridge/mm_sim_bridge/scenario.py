"""The paper's scenario on the simulated robot: the parameters given to each node by the demo
and the closed-loop tests (one definition).

The platform controller's limits fit the simulated robot (``urdf.BODY``): with the arm's high
centre of mass it tips above about 5 m/s^2 of lateral acceleration and its wheels slip above
about 2 m/s^2, so the commands are held to ``|v| <= 1.5 m/s``, ``|omega| <= 3 rad/s`` and
``|v omega| <= 3 m/s^2``. The paper's own gains (k2 = 8) then saturate at 3 rad/s.
"""

from __future__ import annotations

from typing import Any

#: The paper's platform initial error (as read in NOTES.md), the reference circle
#: v_r = omega_r = 1 starting at the robot's pose offset by it.
PLATFORM_INITIAL_ERROR = [1.0, 0.0, 1.0]

ROBOT_LIMITS: dict[str, float] = {"limits.v_max": 1.5, "limits.omega_max": 3.0,
                                  "limits.lat_accel_max": 3.0}


def platform_params(law: str = "smc", **extra: Any) -> dict[str, Any]:
    return {"law": law, "initial_error": PLATFORM_INITIAL_ERROR, "reference.type": "circle",
            **ROBOT_LIMITS, **extra}


def arm_params(law: str = "ntsm", **extra: Any) -> dict[str, Any]:
    return {"law": law, "reference.type": "paper", **extra}


def sim_params(duration: float = 5.0, **extra: Any) -> dict[str, Any]:
    return {"mode": "lockstep", "duration": duration, "initial_arm": [1.0, 0.9, 0.4], **extra}
