"""Differential inverse kinematics of the arm on its moving base (no rclpy): eqs. T1-T6 of
:mod:`smc_arm_controller.task`, one control step at a time.

:class:`DifferentialIK` integrates the joint reference from a start configuration. Each
:meth:`~DifferentialIK.step` takes the target, the base's pose and motion (or ``None``: the
reference decelerates to a hold within its acceleration limits, never a jump) and returns the
joint reference with a task status. Damped least squares (T4): near a singular configuration
or beyond reach the damping ``lambda`` bounds the joint speeds and the reference settles on
the nearest point it can reach; the target coming back inside reach is resumed by the same
law, so smoothly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smc_arm_controller.coupling import STILL, BaseMotion
from smc_arm_controller.kinematics import ArmKinematics
from smc_arm_controller.task import (
    TASK_APPROACHING,
    TASK_NO_BASE_POSE,
    TASK_NO_TARGET,
    TASK_OUT_OF_REACH,
    TASK_SINGULAR,
    TASK_TRACKING,
    BasePose,
    TargetSample,
    log_rotation,
)
from smc_core.functions import rate_limit


@dataclass(frozen=True)
class IKSettings:
    """The IK's gains and limits (``task.*`` parameters); vectors per joint."""

    gain: float                  # K of (T3) [1/s]
    damping: float               # lambda of (T4) [m]
    rest_gain: float             # k_r of (T4) [1/s]
    v_max: np.ndarray            # (T5) [rad/s]
    a_max: np.ndarray            # (T5) [rad/s^2]
    lower: np.ndarray            # position limits (T5)
    upper: np.ndarray
    approach_speed: float        # |K e_p| cap [m/s] (T3): a far target approached gently
    approach_rate: float         # |K e_o| cap [rad/s]
    tolerance: float             # position error [m] within which the tool is on target
    orientation_tolerance: float  # [rad]
    orientation: bool            # track the orientation (arms of six joints or more)


def _capped(v: np.ndarray, limit: float) -> np.ndarray:
    n = math.sqrt(v @ v)
    return v * (limit / n) if n > limit else v


@dataclass(frozen=True)
class IKStep:
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    status: int
    error: np.ndarray            # the reference's own task error (target less p(q_d)) [T3]
    sigma_min: float             # the smallest singular value of the Jacobian used


class DifferentialIK:
    def __init__(self, kin: ArmKinematics, q0: np.ndarray, settings: IKSettings,
                 rest: np.ndarray | None = None) -> None:
        self.kin, self.s = kin, settings
        self.q = np.clip(np.asarray(q0, dtype=float), settings.lower, settings.upper)
        self.dq = np.zeros(kin.n)
        self.rest = self.q.copy() if rest is None else np.asarray(rest, dtype=float)
        self._rows = slice(0, 6 if settings.orientation else 3)
        self._bounded = bool(np.isfinite(settings.lower).any() or np.isfinite(settings.upper).any())
        self._inv_v_max, self._two_a = 1.0 / settings.v_max, 2.0 * settings.a_max
        #: Below this smallest singular value the damping acts and the status says singular.
        self._eps = 2.0 * settings.damping

    def _task_velocity(self, target: TargetSample, base: BasePose, motion: BaseMotion,
                       p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(x', e)`` of (T1)-(T3) in base_link's axes."""
        Et = base.rotation.T
        p_star = Et @ (target.p - base.position)                          # (T1)
        om = motion.omega
        v_star = Et @ target.v - np.array([motion.vx - om * p_star[1],
                                           motion.vy + om * p_star[0], 0.0])   # (T2)
        e = p_star - p                                                    # (T3)
        v_fb = _capped(self.s.gain * e, self.s.approach_speed)
        if not self.s.orientation or target.R is None:
            return v_star + v_fb, e
        e_o = log_rotation(Et @ target.R @ R.T)
        w_star = Et @ (target.w if target.w is not None else np.zeros(3))
        w_star[2] -= om                                                   # (T2)
        w_fb = _capped(self.s.gain * e_o, self.s.approach_rate)
        return np.concatenate((v_star + v_fb, w_star + w_fb)), np.concatenate((e, e_o))

    def _solve(self, J: np.ndarray, xdot: np.ndarray) -> tuple[np.ndarray, float]:
        """(T4) by the eigen-decomposition ``J J^T = U S^2 U^T``, and the smallest singular
        value ``sigma_min`` of ``J``. The damping acts only near a singular configuration:
        ``lambda^2 = lambda_0^2 (1 - (sigma_min / eps)^2)`` for ``sigma_min < eps = 2
        lambda_0``, else 0, so away from one the tool reaches its target exactly; the rest
        pose's pull is projected on the null space of ``J`` (``I - J^+ J``; the columns of
        ``J^T U`` are ``sigma_i v_i``, so a vanishing ``sigma`` adds nothing), which never
        moves the tool."""
        S2, U = np.linalg.eigh(J @ J.T)
        S2 = np.maximum(S2, 0.0)
        sigma_min = float(np.sqrt(S2[0]))
        lam0, eps = self.s.damping, self._eps
        lam2 = lam0 * lam0 * (1.0 - (sigma_min / eps) ** 2) if sigma_min < eps else 0.0
        JtU = J.T @ U
        dq = JtU @ ((U.T @ xdot) / (S2 + lam2))
        if J.shape[1] > J.shape[0] and self.s.rest_gain > 0.0:
            z = self.s.rest_gain * (self.rest - self.q)
            dq += z - JtU @ ((JtU.T @ z) / np.maximum(S2, 1e-18))
        return dq, sigma_min

    def _limit(self, dq: np.ndarray, dt: float) -> tuple[np.ndarray, bool]:
        """(T5): speed (one scale), acceleration, braking before a position limit; and
        whether a position limit bound the step."""
        s = self.s
        scale = float((np.abs(dq) * self._inv_v_max).max())
        if scale > 1.0:
            dq = dq / scale
        dq, _ = rate_limit(dq, self.dq, s.a_max * dt)
        if not self._bounded:
            return dq, False
        v_hi = np.sqrt(self._two_a * np.maximum(s.upper - self.q, 0.0))
        v_lo = -np.sqrt(self._two_a * np.maximum(self.q - s.lower, 0.0))
        limited = np.minimum(np.maximum(dq, v_lo), v_hi)
        return limited, bool((limited != dq).any())

    def _advance(self, dq: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(T6)."""
        ddq = (dq - self.dq) / dt
        self.q = np.clip(self.q + dq * dt, self.s.lower, self.s.upper)
        self.dq = dq
        return self.q.copy(), ddq

    def hold(self, dt: float, status: int) -> IKStep:
        """No target or no base pose: the reference decelerates to a stop (T5, T6)."""
        dq, _ = self._limit(np.zeros_like(self.dq), dt)
        q, ddq = self._advance(dq, dt)
        return IKStep(q, dq.copy(), ddq, status, np.zeros(0), float("nan"))

    def step(self, dt: float, target: TargetSample | None, base: BasePose | None,
             motion: BaseMotion | None = None) -> IKStep:
        """One step of (T1)-(T6): the joint reference at the end of ``dt``."""
        if base is None:
            return self.hold(dt, TASK_NO_BASE_POSE)
        if target is None:
            return self.hold(dt, TASK_NO_TARGET)
        p, R, J = self.kin.pose_and_jacobian(self.q)
        xdot, e = self._task_velocity(target, base, motion or STILL, p, R)
        dq, sigma_min = self._solve(J[self._rows], xdot)
        dq, at_limit = self._limit(dq, dt)
        q, ddq = self._advance(dq, dt)
        return IKStep(q, dq.copy(), ddq, self._status(e, sigma_min, at_limit), e, sigma_min)

    def _status(self, e: np.ndarray, sigma_min: float, at_limit: bool) -> int:
        singular = sigma_min < self._eps
        ep, eo = e[:3], e[3:]
        on_target = math.sqrt(ep @ ep) <= self.s.tolerance and (
            eo.size == 0 or math.sqrt(eo @ eo) <= self.s.orientation_tolerance)
        if on_target:
            return TASK_SINGULAR if singular else TASK_TRACKING
        return TASK_OUT_OF_REACH if singular or at_limit else TASK_APPROACHING
