"""The base's motion and what it does to the arm (no rclpy): eqs. (C1)-(C6) of docs/laws.md.

The arm rides a base that moves in the plane: body twist ``(vx, vy, omega)`` of
``base_link`` in its own frame (as ``nav_msgs/Odometry`` carries it; a differential drive has
``vy = 0``) and the time derivative of those components ``(ax, ay, alpha)``. The base's pitch
and roll are ignored (a planar base). The arm's dynamics on it are

    R(q) q'' + M_ab(q) a_b + h(q, q', v_b) + g(q) = tau                         (C1)

so a model-based law that adds the *coupling torque*

    tau_c(q, q', v_b, a_b) = M_ab(q) a_b + h(q, q', v_b) - h(q, q', 0)          (C2)

to its fixed-base torque cancels the base's effect on the arm (feed-forward). ``tau_c`` does
not depend on ``q''``. Per link k of mass m, centroid p (relative to ``base_link``, velocity
p'), angular velocity w relative to the base and centroidal inertia I (all in base axes), the
base's frame accelerating at a_O (C3), turning at Omega = omega z with Omega' = alpha z adds

    F_k = m (a_O + alpha z x p + Omega x (Omega x p) + 2 Omega x p')               (C4)
    N_k = I (alpha z + Omega x w) + Omega x I Omega + Omega x I w + w x I Omega   (C5)

to what the link needs on a fixed base, and ``tau_c = sum_k Jv_k^T F_k + Jw_k^T N_k`` with
the link's Jacobians (C6). Two implementations: :meth:`ArmModel.coupling
<smc_arm_controller.model.ArmModel.coupling>` (the paper's arm in closed form, eqs. C3-C6)
and :meth:`PinocchioModel.coupling <smc_arm_controller.dynamics.PinocchioModel.coupling>`
(any URDF: RNEA on the arm with a planar root joint).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BaseMotion:
    """The base's planar motion, in ``base_link``'s frame: twist and its derivative."""

    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    alpha: float = 0.0

    @property
    def still(self) -> bool:
        return not any((self.vx, self.vy, self.omega, self.ax, self.ay, self.alpha))

    def origin_acceleration(self) -> tuple[float, float]:
        """The acceleration of ``base_link``'s origin in the world, in the base frame:
        ``a_O = (ax - omega vy, ay + omega vx, 0)`` (C3; x and y, plain floats)."""
        return self.ax - self.omega * self.vy, self.ay + self.omega * self.vx


STILL = BaseMotion()
