"""A rollout of a platform law on the unicycle kinematics: the closed loop offline (no DDS, no
rclpy; the ``simulate`` executable, :mod:`smc_platform_controller.simulate`, is its command
line).

Vectorised: a batch of initial errors runs at once (one robot per row), which the grid tests
and the robustness study use.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from smc_core.functions import wrap_angle
from smc_platform_controller.kinematics import integrate_pose, kanayama_error, pose_from_error
from smc_platform_controller.laws import PlatformLaw
from smc_platform_controller.reference import PlatformReference, sample_many

#: The paper's initial error is garbled ("[10 1 0]"); this is the suite's reading of it.
PAPER_INITIAL_ERROR = (1.0, 0.0, 1.0)


@dataclass
class PlatformMismatch:
    """What the kinematic law does not know, per robot of the batch (one row each).

    ``slip``: the fractions of ``v`` and ``omega`` lost at the wheels (0 = none);
    ``push_time``/``push``: at that time the robot's pose jumps by ``(dx, dy, dth)`` (a push);
    ``noise_std``: standard deviations of the measured ``x, y, theta`` (white, ``seed``).
    """

    slip: np.ndarray | None = None
    push_time: np.ndarray | None = None
    push: np.ndarray | None = None
    noise_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    @property
    def noisy(self) -> bool:
        return any(self.noise_std)

    def measured(self, x, y, th):
        if not self.noisy:
            return x, y, th
        sx, sy, st = self.noise_std
        n = np.shape(x)
        return (x + sx * self.rng.standard_normal(n), y + sy * self.rng.standard_normal(n),
                wrap_angle(th + st * self.rng.standard_normal(n)))

    def actual(self, v, omega):
        if self.slip is None:
            return v, omega
        return v * (1.0 - self.slip[:, 0]), omega * (1.0 - self.slip[:, 1])

    def pushed(self, x, y, th, t0: float, t1: float):
        if self.push_time is None or self.push is None:
            return x, y, th
        now = (self.push_time > t0) & (self.push_time <= t1)
        return (x + now * self.push[:, 0], y + now * self.push[:, 1],
                wrap_angle(th + now * self.push[:, 2]))


@dataclass
class PlatformRun:
    """Arrays of shape (steps,) for the reference and (steps, batch) for the robots."""

    t: np.ndarray
    ref: np.ndarray        # (steps, 6): x_r, y_r, th_r, v_r, omega_r, v_r'
    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    xe: np.ndarray
    ye: np.ndarray
    the: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    singular: np.ndarray
    saturated: np.ndarray


def simulate(law: PlatformLaw, reference: PlatformReference, initial_error=PAPER_INITIAL_ERROR,
             duration: float = 10.0, dt: float = 1e-3,
             mismatch: PlatformMismatch | None = None) -> PlatformRun:
    """Track ``reference`` from robots placed at ``initial_error`` (shape (3,) or (N, 3)); with
    ``mismatch`` the law sees noisy poses and the robots slip and get pushed (the run records
    the true poses and errors)."""
    mismatch = mismatch or PlatformMismatch()   # none: every hook passes through
    e0 = np.atleast_2d(np.asarray(initial_error, dtype=float))
    n = round(duration / dt)
    t = np.arange(n + 1) * dt
    ref = sample_many(reference, t)
    x, y, th = pose_from_error(ref[0, 0], ref[0, 1], ref[0, 2], e0[:, 0], e0[:, 1], e0[:, 2])
    shape = (n + 1, e0.shape[0])
    out = {k: np.zeros(shape) for k in ("x", "y", "th", "xe", "ye", "the", "v", "omega")}
    flags = {k: np.zeros(shape, dtype=bool) for k in ("singular", "saturated")}
    law.reset()
    for k in range(n + 1):
        x_r, y_r, th_r, v_r, w_r, v_r_dot = ref[k]
        xe, ye, the = kanayama_error(x_r, y_r, th_r, x, y, th)
        seen = (kanayama_error(x_r, y_r, th_r, *mismatch.measured(x, y, th))
                if mismatch.noisy else (xe, ye, the))
        cmd = law.compute(*seen, v_r, w_r, v_r_dot, dt)
        for name, val in (("x", x), ("y", y), ("th", th), ("xe", xe), ("ye", ye),
                          ("the", the), ("v", cmd.v), ("omega", cmd.omega)):
            out[name][k] = val
        flags["singular"][k] = cmd.singular
        flags["saturated"][k] = cmd.sat_v | cmd.sat_omega
        x, y, th = integrate_pose(x, y, th, *mismatch.actual(cmd.v, cmd.omega), dt)
        x, y, th = mismatch.pushed(x, y, th, t[k], t[k] + dt)
    return PlatformRun(t=t, ref=ref, **out, **flags)


def convergence_time(run: PlatformRun, pos_tol: float = 1e-3, ang_tol: float = 1e-3
                     ) -> np.ndarray:
    """Per robot: first time after which |xe|, |ye| < pos_tol and |the| < ang_tol for good
    (nan if not converged by the end)."""
    ok = (np.abs(run.xe) < pos_tol) & (np.abs(run.ye) < pos_tol) & (np.abs(run.the) < ang_tol)
    bad_rows = ~ok
    out = np.full(ok.shape[1], np.nan)
    for j in range(ok.shape[1]):
        idx = np.nonzero(bad_rows[:, j])[0]
        if idx.size == 0:
            out[j] = run.t[0]
        elif idx[-1] < run.t.size - 1:
            out[j] = run.t[idx[-1] + 1]
    return out
