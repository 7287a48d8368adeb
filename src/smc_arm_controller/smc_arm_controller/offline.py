"""Offline closed-loop simulation of the analytic arm model (no DDS, no rclpy).

The plant is eq. (13) plus the model-mismatch options (payload on link 3, scaled inertias,
viscous/Coulomb friction, a constant external torque); the controller runs with zero-order
hold at ``control_dt`` and the plant is integrated by classic RK4 at ``dt``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from smc_arm_controller.laws import ArmLaw
from smc_arm_controller.model import TABLE1, ArmModel, ArmParams
from smc_arm_controller.reference import Reference

#: Initial state of section 3.3.
PAPER_Q0 = (1.0, 0.9, 0.4)


@dataclass
class Plant:
    """The simulated arm: its true parameters and the mismatch the controller does not know."""

    params: ArmParams = TABLE1
    payload: float = 0.0
    inertia_scale: float = 1.0
    viscous: np.ndarray = field(default_factory=lambda: np.zeros(3))
    coulomb: np.ndarray = field(default_factory=lambda: np.zeros(3))
    disturbance: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.model = ArmModel(self.params.with_payload(self.payload)
                              .with_inertia_scale(self.inertia_scale))
        self.viscous = np.broadcast_to(np.asarray(self.viscous, dtype=float), (3,))
        self.coulomb = np.broadcast_to(np.asarray(self.coulomb, dtype=float), (3,))
        self.disturbance = np.broadcast_to(np.asarray(self.disturbance, dtype=float), (3,))

    def accel(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        friction = self.viscous * dq + self.coulomb * np.tanh(dq / 1e-3)
        return self.model.forward_dynamics(q, dq, tau - friction + self.disturbance)


@dataclass
class ArmRun:
    """Sampled closed-loop run (one row per control step)."""

    t: np.ndarray
    q_d: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    e: np.ndarray
    s: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray


#: A sensor model: ``(q, dq) -> (q, dq)`` as the controller measures them.
Measure = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def gaussian_sensor(q_std: float, dq_std: float, seed: int) -> Measure:
    """Additive white Gaussian measurement noise (the same sequence for the same seed)."""
    rng = np.random.default_rng(seed)

    def measure(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q + q_std * rng.standard_normal(3), dq + dq_std * rng.standard_normal(3)
    return measure


def simulate(law: ArmLaw, reference: Reference, plant: Plant | None = None,
             q0=PAPER_Q0, dq0=(0.0, 0.0, 0.0), duration: float = 5.0, dt: float = 1e-4,
             control_dt: float | None = None, measure: Measure | None = None) -> ArmRun:
    """Run ``law`` against ``plant`` tracking ``reference`` for ``duration`` seconds; the law
    sees the state through ``measure`` (exact when None). The run records the true state."""
    plant = plant or Plant()
    control_dt = dt if control_dt is None else control_dt
    sub = max(1, round(control_dt / dt))
    n = round(duration / (dt * sub))
    q, dq = np.array(q0, dtype=float), np.array(dq0, dtype=float)
    rows = {k: np.zeros((n + 1, 3)) for k in ("q_d", "q", "dq", "e", "s", "tau")}
    sat_rows = np.zeros((n + 1, 3), dtype=bool)
    t_arr = np.arange(n + 1) * dt * sub
    law.reset()

    def f(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.concatenate([x[3:], plant.accel(x[:3], x[3:], tau)])

    x = np.concatenate([q, dq])
    for k in range(n + 1):
        t = t_arr[k]
        q_d, dq_d, ddq_d = reference.sample(t)
        q_m, dq_m = (x[:3], x[3:]) if measure is None else measure(x[:3], x[3:])
        out = law.compute(q_m, dq_m, q_d, dq_d, ddq_d, dt * sub)
        rows["q_d"][k], rows["q"][k], rows["dq"][k] = q_d, x[:3], x[3:]
        rows["e"][k], rows["s"][k], rows["tau"][k] = x[:3] - q_d, out.s, out.tau
        sat_rows[k] = out.saturated
        if k == n:
            break
        for _ in range(sub):
            k1 = f(x, out.tau)
            k2 = f(x + 0.5 * dt * k1, out.tau)
            k3 = f(x + 0.5 * dt * k2, out.tau)
            k4 = f(x + dt * k3, out.tau)
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"arm state diverged at t = {t:.4f} s")
    return ArmRun(t=t_arr, saturated=sat_rows, **rows)
