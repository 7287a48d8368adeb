"""A rollout of an arm law on a simulated arm: the closed loop offline (no DDS, no rclpy; the
``simulate`` executable, :mod:`smc_arm_controller.simulate`, is its command line).

The plant is eq. (13) of the paper's arm (Table 1, with the model-mismatch options: payload on
link 3, scaled inertias) or any :class:`~smc_arm_controller.dynamics.DynamicsModel` (another
arm from its URDF, by Pinocchio's forward dynamics), plus viscous/Coulomb friction and a
constant external torque; the controller runs with zero-order hold at ``control_dt`` and the
plant is integrated by classic RK4 at ``dt``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.dynamics import DynamicsModel
from smc_arm_controller.laws import ArmLaw
from smc_arm_controller.model import TABLE1, ArmModel, ArmParams
from smc_arm_controller.reference import Reference

#: Initial state of section 3.3.
PAPER_Q0 = (1.0, 0.9, 0.4)


@dataclass(frozen=True)
class BaseProfile:
    """The base's prescribed motion under the arm: ``v(t) = v + a t`` forward and
    ``omega(t) = omega + alpha t`` about z (a circle: ``a = alpha = 0``; a line:
    ``omega = alpha = 0``)."""

    v: float = 0.0
    omega: float = 0.0
    a: float = 0.0
    alpha: float = 0.0

    def at(self, t: float) -> BaseMotion:
        return BaseMotion(vx=self.v + self.a * t, omega=self.omega + self.alpha * t,
                          ax=self.a, alpha=self.alpha)


@dataclass
class Plant:
    """The simulated arm: its true dynamics and the mismatch the controller does not know.

    ``dynamics`` None: the paper's arm with ``params``, ``payload`` and ``inertia_scale``;
    otherwise that model is the plant (another arm: its mismatch is a URDF of its own).
    Friction and disturbance take one value for every joint or one per joint. ``base``: the
    arm rides a base moving so (its coupling torque, eq. C2, acts on the plant)."""

    params: ArmParams = TABLE1
    payload: float = 0.0
    inertia_scale: float = 1.0
    viscous: np.ndarray = field(default_factory=lambda: np.zeros(1))
    coulomb: np.ndarray = field(default_factory=lambda: np.zeros(1))
    disturbance: np.ndarray = field(default_factory=lambda: np.zeros(1))
    dynamics: DynamicsModel | None = None
    base: BaseProfile | None = None

    def __post_init__(self) -> None:
        if self.dynamics is None:
            self.model: DynamicsModel = ArmModel(self.params.with_payload(self.payload)
                                                 .with_inertia_scale(self.inertia_scale))
        elif self.payload or self.inertia_scale != 1.0:
            raise ValueError("payload and inertia_scale change the paper arm's Table 1 model; "
                             "for another arm, give the plant a URDF of its own")
        else:
            self.model = self.dynamics
        n = self.model.n
        for name in ("viscous", "coulomb", "disturbance"):
            value = np.asarray(getattr(self, name), dtype=float).ravel()
            if value.size not in (1, n):
                raise ValueError(f"{name} takes one value or {n}, got {value.size}")
            setattr(self, name, np.broadcast_to(value, (n,)))

    def accel(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, t: float = 0.0
              ) -> np.ndarray:
        """``q''`` from (C1): the fixed-base dynamics with the base's coupling torque on the
        other side."""
        friction = self.viscous * dq + self.coulomb * np.tanh(dq / 1e-3)
        tau = tau - friction + self.disturbance
        if self.base is not None:
            tau = tau - self.model.coupling(q, dq, self.base.at(t))
        return self.model.forward_dynamics(q, dq, tau)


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
        return (q + q_std * rng.standard_normal(q.shape),
                dq + dq_std * rng.standard_normal(dq.shape))
    return measure


def simulate(law: ArmLaw, reference: Reference, plant: Plant | None = None,
             q0=PAPER_Q0, dq0=None, duration: float = 5.0, dt: float = 1e-4,
             control_dt: float | None = None, measure: Measure | None = None,
             feedforward: bool = True) -> ArmRun:
    """Run ``law`` against ``plant`` tracking ``reference`` for ``duration`` seconds; the law
    sees the state through ``measure`` (exact when None) and, on a moving base with
    ``feedforward``, the base's motion (its coupling feed-forward). The run records the true
    state."""
    plant = plant or Plant()
    nj = plant.model.n
    control_dt = dt if control_dt is None else control_dt
    sub = max(1, round(control_dt / dt))
    n = round(duration / (dt * sub))
    q = np.array(q0, dtype=float)
    dq = np.zeros(nj) if dq0 is None else np.array(dq0, dtype=float)
    if q.shape != (nj,) or dq.shape != (nj,):
        raise ValueError(f"q0 and dq0 take {nj} values (the plant's joints), got "
                         f"{q.size} and {dq.size}")
    rows = {k: np.zeros((n + 1, nj)) for k in ("q_d", "q", "dq", "e", "s", "tau")}
    sat_rows = np.zeros((n + 1, nj), dtype=bool)
    t_arr = np.arange(n + 1) * dt * sub
    law.reset()

    def f(x: np.ndarray, tau: np.ndarray, t: float) -> np.ndarray:
        return np.concatenate([x[nj:], plant.accel(x[:nj], x[nj:], tau, t)])

    x = np.concatenate([q, dq])
    for k in range(n + 1):
        t = t_arr[k]
        q_d, dq_d, ddq_d = reference.sample(t)
        q_m, dq_m = (x[:nj], x[nj:]) if measure is None else measure(x[:nj], x[nj:])
        base = plant.base.at(t) if plant.base is not None and feedforward else None
        out = law.compute(q_m, dq_m, q_d, dq_d, ddq_d, dt * sub, base=base)
        rows["q_d"][k], rows["q"][k], rows["dq"][k] = q_d, x[:nj], x[nj:]
        rows["e"][k], rows["s"][k], rows["tau"][k] = x[:nj] - q_d, out.s, out.tau
        sat_rows[k] = out.saturated
        if k == n:
            break
        for i in range(sub):
            ti = t + i * dt
            k1 = f(x, out.tau, ti)
            k2 = f(x + 0.5 * dt * k1, out.tau, ti + 0.5 * dt)
            k3 = f(x + 0.5 * dt * k2, out.tau, ti + 0.5 * dt)
            k4 = f(x + dt * k3, out.tau, ti + dt)
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"arm state diverged at t = {t:.4f} s")
    return ArmRun(t=t_arr, saturated=sat_rows, **rows)
