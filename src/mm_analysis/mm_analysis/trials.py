"""One trial of each suite: the analytic arm, a vectorised batch of unicycle platforms, the
PyBullet robot with both laws in-process; each returns its metrics (or ``diverged``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smc_core import metrics

ARM_TOL = 1e-3        # rad: convergence threshold of max_j |e_j| (the paper's scale)
PLATFORM_TOL = 1e-2   # m and rad
ROBOT_ARM_TOL = 1e-2  # rad (PyBullet's contacts and the moving base shake the arm)

#: The kinematic platform suite compares the laws on a unicycle, not on the robot: it keeps
#: the wider bounds its tables in docs/study were computed with.
KINEMATIC_LIMITS = {"v_max": 2.0, "omega_max": 4.0, "lat_accel_max": 0.0}


def arm_trial(law: str, draw: dict[str, Any], duration: float, dt: float) -> dict[str, float]:
    """One run of the analytic arm; metrics of the true error and the commanded torque."""
    from smc_arm_controller.laws import make_law
    from smc_arm_controller.reference import PaperReference
    from smc_arm_controller.rollout import BaseProfile, Plant, gaussian_sensor, simulate

    base = BaseProfile(*draw["base"]) if "base" in draw else None
    plant = Plant(**{k: v for k, v in draw.items() if k not in ("noise", "noise_seed", "base")},
                  base=base)
    measure = (gaussian_sensor(*draw["noise"], seed=draw["noise_seed"])
               if "noise" in draw else None)
    try:
        run = simulate(make_law(law), PaperReference(), plant, duration=duration, dt=dt,
                       control_dt=1e-3, measure=measure)
    except FloatingPointError:
        return {"diverged": 1.0}
    return {"diverged": 0.0,
            "rmse": float(metrics.rms_norm(*run.e.T)),
            "t_conv": metrics.time_to_below(run.t, run.e, ARM_TOL),
            "peak": float(np.abs(run.tau).max()),
            "effort": float(metrics.effort(run.t, run.tau).sum()) / 1e6,
            "chattering": float(metrics.total_variation_rate(run.t, run.tau).sum()) / 1e3}


def platform_batch(law: str, batch: list[dict[str, Any]], duration: float, dt: float
                   ) -> list[dict[str, float]]:
    """All the draws of a condition as one vectorised batch of robots."""
    from smc_platform_controller.laws import make_law
    from smc_platform_controller.reference import make_reference
    from smc_platform_controller.rollout import PAPER_INITIAL_ERROR, PlatformMismatch, simulate
    from smc_platform_controller.simulate import batch_metrics

    e0 = np.array([d.get("e0", PAPER_INITIAL_ERROR) for d in batch], dtype=float)
    slip = np.array([d.get("slip", [0.0, 0.0]) for d in batch], dtype=float)
    push_t = np.array([d.get("push_time", np.inf) for d in batch], dtype=float)
    push = np.array([d.get("push", [0.0, 0.0, 0.0]) for d in batch], dtype=float)
    noise = tuple(batch[0].get("noise", (0.0, 0.0, 0.0)))
    mismatch = PlatformMismatch(slip=slip, push_time=push_t, push=push, noise_std=noise,
                                seed=int(batch[0].get("noise_seed", 0)))
    run = simulate(make_law(law, KINEMATIC_LIMITS), make_reference("circle", 0.0, 0.0, 0.0), e0,
                   duration=duration, dt=dt, mismatch=mismatch)
    m = batch_metrics(run, PLATFORM_TOL, PLATFORM_TOL)
    columns = {"rmse": "rmse_pos", "rmse_th": "rmse_the", "t_conv": "t_conv",
               "peak": "peak_omega", "effort": "effort", "chattering": "omega_tv"}
    return [{"diverged": 0.0, **{k: float(m[src][j]) for k, src in columns.items()}}
            for j in range(len(batch))]


class RobotTrial:
    """The PyBullet robot with both laws called in-process every ``dt`` (no nodes, no DDS):
    the paper's references and initial state, the draw's plant, measurement noise and push.
    With the draw's ``signals`` (:class:`~mm_sim_bridge.signals.SignalConfig` fields: a
    real robot's, docs/signals.md) each law answers its input at the input's rate, on what
    it carries (odometry from the wheels, encoders' positions and differenced velocities), its
    command acting after the delay; the laws themselves, without the arm controller's
    observer or its model of the drive."""

    def __init__(self, pair: str, draw: dict[str, Any], dt: float) -> None:
        from mm_sim_bridge.world import World, WorldConfig
        from smc_arm_controller.laws import make_law as make_arm
        from smc_arm_controller.reference import PaperReference
        from smc_arm_controller.rollout import PAPER_Q0
        from smc_platform_controller.kinematics import reference_from_error
        from smc_platform_controller.laws import make_law as make_platform
        from smc_platform_controller.reference import make_reference
        from smc_platform_controller.rollout import PAPER_INITIAL_ERROR

        pf_name, arm_name = pair.split("+")
        self.dt = dt
        self.world = World(WorldConfig(
            dt=dt, payload=draw.get("payload", 0.0), initial_arm=PAPER_Q0,
            joint_damping=draw.get("joint_viscous", 0.0), joint_coulomb=0.0,
            wheel_friction=draw.get("wheel_friction", 1.5)))
        self.pf_law, self.arm_law = make_platform(pf_name), make_arm(arm_name)   # the robot's
        self.arm_ref = PaperReference()                                           # limits
        x, y, th = self.world.state().pose
        self.pf_ref = make_reference("circle", *map(float, reference_from_error(
            x, y, th, *PAPER_INITIAL_ERROR)))
        self.rng = np.random.default_rng(draw.get("noise_seed", 0))
        self.noise = draw.get("noise", (0.0, 0.0, 0.0, 0.0))
        self.t_push = draw.get("push_time", math.inf)
        angle = draw.get("push_angle", 0.0)
        self.force = draw.get("push_force", 0.0) * np.array([math.cos(angle), math.sin(angle),
                                                             0.0])
        self.signals = self._signals(draw.get("signals"))

    def _signals(self, fields: dict[str, Any] | None):
        """The draw's signals and the laws' commands through its delay (None: ideal)."""
        if not fields:
            return None
        from mm_sim_bridge.signals import DelayLine, SignalConfig
        from mm_sim_bridge.world_signals import world_signals

        config = SignalConfig(period=self.dt, **fields)
        self.lines = {k: DelayLine(config.command_delay) for k in ("arm", "platform")}
        self._last: dict[str, float | None] = {"arm": None, "platform": None}
        return world_signals(self.world, config, self.rng)

    def _measured(self, q, dq, pose, ref) -> tuple[Any, Any, Any]:
        """What the laws see: the state with the draw's noise (the true error without)."""
        from smc_platform_controller.kinematics import kanayama_error

        sq, sdq, sp, sth = self.noise
        if not any((sq, sdq, sp, sth)):
            return q, dq, None
        r = self.rng
        q_m = q + sq * r.standard_normal(3)
        dq_m = dq + sdq * r.standard_normal(3)
        x, y, th = pose
        x_m, y_m = x + sp * r.standard_normal(), y + sp * r.standard_normal()
        return q_m, dq_m, kanayama_error(*ref, x_m, y_m, th + sth * r.standard_normal())

    def step(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
        """One control period at ``t``: (arm error, platform xe/ye, torque, omega), or None
        when the physics diverged."""
        import pybullet as pb

        from smc_platform_controller.kinematics import kanayama_error

        world = self.world
        st = world.state()
        q, dq = st.q[2:], st.dq[2:]
        q_d, dq_d, ddq_d = self.arm_ref.sample(t)
        x_r, y_r, th_r, v_r, w_r, v_dot = self.pf_ref.sample(t)
        error = kanayama_error(x_r, y_r, th_r, *st.pose)   # the true one, recorded
        if self.signals is None:
            q_m, dq_m, measured = self._measured(q, dq, st.pose, (x_r, y_r, th_r))
            tau = self.arm_law.compute(q_m, dq_m, q_d, dq_d, ddq_d, self.dt).tau
            p = self.pf_law.compute(*(error if measured is None else measured), v_r, w_r,
                                    v_dot, self.dt)
            v, omega = float(p.v), float(p.omega)
        else:
            tau, (v, omega) = self._on_signals(t, (q_d, dq_d, ddq_d), (x_r, y_r, th_r, v_r,
                                                                        w_r, v_dot))
        world.set_wheels(v, omega)
        if self.t_push <= t < self.t_push + 0.1:
            pb.applyExternalForce(world.robot, -1, self.force.tolist(), [0.0, 0.0, 0.0],
                                  pb.LINK_FRAME, physicsClientId=world.client)
        world.step(tau)
        if not world.is_finite():
            return None
        return q - q_d, error[:2], tau, omega

    def _on_signals(self, t: float, arm_ref: tuple, pf_ref: tuple
                    ) -> tuple[np.ndarray, tuple[float, float]]:
        """Each law on its input where one goes out (its period the time since its last),
        the commands in effect at ``t`` after the delay; before the first, rest."""
        from mm_sim_bridge.world_signals import outgoing
        from smc_core.functions import yaw_from_quaternion
        from smc_platform_controller.kinematics import kanayama_error

        out = outgoing(self.world, self.signals)
        if out.joints is not None:
            tau = self.arm_law.compute(out.joints[0][2:], out.joints[1][2:], *arm_ref,
                                       self._period("arm", t)).tau
            self.lines["arm"].push(t, tau)
        if out.odom is not None:
            (x, y, _), quat = out.odom[0], out.odom[1]
            x_r, y_r, th_r, v_r, w_r, v_dot = pf_ref
            e = kanayama_error(x_r, y_r, th_r, x, y, yaw_from_quaternion(*quat))
            p = self.pf_law.compute(*e, v_r, w_r, v_dot, self._period("platform", t))
            self.lines["platform"].push(t, (float(p.v), float(p.omega)))
        arm, pf = self.lines["arm"].at(t), self.lines["platform"].at(t)
        return (np.zeros(3) if arm is None else arm[1]), ((0.0, 0.0) if pf is None else pf[1])

    def _period(self, law: str, t: float) -> float:
        """The time since the law's last input (one control period at the first)."""
        last, self._last[law] = self._last[law], t
        return self.dt if last is None else t - last


def robot_trial(pair: str, draw: dict[str, Any], duration: float, dt: float
                ) -> dict[str, float]:
    """One run of :class:`RobotTrial`; metrics of the true errors and the commands."""
    trial = RobotTrial(pair, draw, dt)
    n = round(duration / dt)
    t = np.arange(n) * dt
    e_arm, e_pf, tau, omega = np.zeros((n, 3)), np.zeros((n, 2)), np.zeros((n, 3)), np.zeros(n)
    try:
        for k in range(n):
            out = trial.step(t[k])
            if out is None:
                return {"diverged": 1.0}
            e_arm[k], e_pf[k], tau[k], omega[k] = out
    finally:
        trial.world.close()
    return {"diverged": 0.0,
            "rmse": float(metrics.rms_norm(*e_pf.T)),
            "rmse_arm": float(metrics.rms_norm(*e_arm.T)),
            "t_conv": metrics.time_to_below(t, e_arm, ROBOT_ARM_TOL),
            "peak": float(np.abs(tau).max()),
            "chattering": float(metrics.total_variation_rate(t, tau).sum()) / 1e3,
            "chattering_w": float(metrics.total_variation_rate(t, omega))}
