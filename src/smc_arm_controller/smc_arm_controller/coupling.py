"""The base's motion and what it does to the arm (no rclpy): eqs. (C1)-(C6) of docs/laws.md.

The arm rides a base that moves in the plane: body twist ``(vx, vy, omega)`` of
``base_link`` in its own frame (as ``nav_msgs/Odometry`` carries it; a differential drive has
``vy = 0``) and the time derivative of those components ``(ax, ay, alpha)``. The base's pitch
and roll are ignored (a planar base). The arm's dynamics on it are

    R(q) q'' + M_ab(q) a_b + h(q, q', v_b) + g(q) = tau                         (C1)

so a model-based law that adds the *coupling torque*

    tau_c(q, q', v_b, a_b) = M_ab(q) a_b + h(q, q', v_b) - h(q, q', 0)          (C2)

to its fixed-base torque cancels the base's effect on the arm (feed-forward). ``tau_c`` does
not depend on ``q''``. Two implementations: :meth:`ArmModel.coupling
<smc_arm_controller.model.ArmModel.coupling>` (the paper's arm in closed form, eqs. C3-C6)
and :meth:`PinocchioModel.coupling <smc_arm_controller.dynamics.PinocchioModel.coupling>`
(any URDF: RNEA on the arm with a planar root joint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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

    def is_finite(self) -> bool:
        return all(map(math.isfinite, (self.vx, self.vy, self.omega, self.ax, self.ay,
                                       self.alpha)))

    def origin_acceleration(self) -> np.ndarray:
        """The acceleration of ``base_link``'s origin in the world, in the base frame:
        ``a_O = (ax - omega vy, ay + omega vx, 0)`` (C3)."""
        return np.array([self.ax - self.omega * self.vy, self.ay + self.omega * self.vx, 0.0])


STILL = BaseMotion()


def link_loads(motion: BaseMotion, p: np.ndarray, dp: np.ndarray, w_rel: np.ndarray,
               mass: float, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The force and moment (about its centroid) that the base's motion asks of one link in
    addition to its fixed-base dynamics (C4, C5), all in the base frame: ``p``, ``dp`` the
    centroid's position and velocity relative to the base, ``w_rel`` the link's angular
    velocity relative to the base, ``inertia`` its centroidal inertia in base axes.

    F = m (a_O + alpha z x p + Omega x (Omega x p) + 2 Omega x p')                 (C4)
    N = I (alpha z + Omega x w) + Omega x I Omega + Omega x I w + w x I Omega     (C5)

    with ``Omega = omega z``: the base's frame accelerates, turns and carries the link."""
    Om = np.array([0.0, 0.0, motion.omega])
    dOm = np.array([0.0, 0.0, motion.alpha])
    force = mass * (motion.origin_acceleration() + np.cross(dOm, p)
                    + np.cross(Om, np.cross(Om, p)) + 2.0 * np.cross(Om, dp))
    I_Om, I_w = inertia @ Om, inertia @ w_rel
    moment = (inertia @ (dOm + np.cross(Om, w_rel)) + np.cross(Om, I_Om) + np.cross(Om, I_w)
              + np.cross(w_rel, I_Om))
    return force, moment
