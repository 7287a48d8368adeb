"""The study's conditions: for each suite, the random draws of model mismatch and
disturbance, seeded per condition and trial, so that every law runs on the same plants."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

Draw = Callable[[np.random.Generator], dict[str, Any]]


def _u(rng: np.random.Generator, lo: float, hi: float, n: int | None = None):
    return rng.uniform(lo, hi, n) if n else float(rng.uniform(lo, hi))


def _arm_draws() -> dict[str, Draw]:
    from smc_arm_controller.model import TABLE1

    m3 = TABLE1.m[2]
    parts: dict[str, Draw] = {
        "payload": lambda r: {"payload": _u(r, 0.0, m3)},
        "inertia": lambda r: {"inertia_scale": _u(r, 0.7, 1.3)},
        "friction": lambda r: {"viscous": _u(r, 0.0, 2.0, 3).tolist(),
                               "coulomb": _u(r, 0.0, 2.0, 3).tolist()},
        "disturbance": lambda r: {"disturbance": _u(r, -10.0, 10.0, 3).tolist()},
        "noise": lambda r: {"noise": [1e-3, 1e-2], "noise_seed": int(r.integers(2**31))},
    }
    # The arm on a base that moves (v, omega, their rates; the coupling acts on the plant and
    # the model-based laws feed it forward): beside the others, not in "all".
    moving = {"moving_base": lambda r: {"base": [_u(r, 0.0, 1.5), _u(r, -2.0, 2.0),
                                                 _u(r, -0.3, 0.3), _u(r, -0.5, 0.5)]}}
    return {"nominal": lambda r: {}, **parts, "all": _combined(parts), **moving}


def _platform_draws() -> dict[str, Draw]:
    parts: dict[str, Draw] = {
        "initial_error": lambda r: {"e0": [_u(r, -1.0, 1.0), _u(r, -1.0, 1.0),
                                           _u(r, -math.pi / 2, math.pi / 2)]},
        "slip": lambda r: {"slip": _u(r, 0.0, 0.3, 2).tolist()},
        "push": lambda r: {"push_time": _u(r, 2.0, 4.0),
                           "push": [_u(r, -0.3, 0.3), _u(r, -0.3, 0.3), _u(r, -0.5, 0.5)]},
        "noise": lambda r: {"noise": [5e-3, 5e-3, 1e-2], "noise_seed": int(r.integers(2**31))},
    }
    return {"nominal": lambda r: {}, **parts, "all": _combined(parts)}


def _robot_draws() -> dict[str, Draw]:
    from smc_arm_controller.model import TABLE1

    parts: dict[str, Draw] = {
        "payload": lambda r: {"payload": _u(r, 0.0, TABLE1.m[2])},
        "friction": lambda r: {"joint_viscous": _u(r, 0.0, 2.0)},
        "wheel_slip": lambda r: {"wheel_friction": _u(r, 0.4, 0.8)},
        "push": lambda r: {"push_time": _u(r, 1.5, 3.0), "push_force": _u(r, 1000.0, 2000.0),
                           "push_angle": _u(r, -math.pi, math.pi)},
        "noise": lambda r: {"noise": [1e-3, 1e-2, 2e-3, 5e-3],
                            "noise_seed": int(r.integers(2**31))},
    }
    # A real robot's signals (docs/signals.md), beside the others, not in "all": odometry
    # from the wheels at U(20, 100) Hz, encoders of 2^10 to 2^14 counts per revolution (at
    # every period), a command delay U(1, 5) ms, and the realistic set of all three with
    # joint states at 500 Hz (demo --signals real).
    from mm_sim_bridge.signals import REAL_SIGNALS

    signals: dict[str, Draw] = {
        "odom_rate": lambda r: {"signals": {"odom_source": "wheels",
                                            "odom_rate": _u(r, 20.0, 100.0)}},
        "encoders": lambda r: {"signals": {"encoder_ticks": int(2 ** r.integers(10, 15))}},
        "delay": lambda r: {"signals": {"command_delay": _u(r, 1e-3, 5e-3)}},
        "real_signals": lambda r: {"signals": dict(REAL_SIGNALS)},
    }
    return {"nominal": lambda r: {}, **parts, "all": _combined(parts), **signals}


def _combined(parts: dict[str, Draw]) -> Draw:
    def draw(rng: np.random.Generator) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for d in parts.values():
            out.update(d(rng))
        return out
    return draw

CONDITIONS: dict[str, Callable[[], dict[str, Draw]]] = {
    "arm": _arm_draws, "platform": _platform_draws, "robot": _robot_draws}


def draws(suite: str, condition: str, n: int, seed: int) -> list[dict[str, Any]]:
    """The ``n`` draws of a condition: the same for every law and every run with ``seed``."""
    names = list(CONDITIONS[suite]())
    fn = CONDITIONS[suite]()[condition]
    return [fn(np.random.default_rng([seed, list(CONDITIONS).index(suite),
                                      names.index(condition), k])) for k in range(n)]
