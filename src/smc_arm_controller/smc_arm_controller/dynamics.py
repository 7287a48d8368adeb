"""Arm dynamics models: one interface, two implementations (no rclpy).

The laws see an arm only through :class:`DynamicsModel`: ``n`` joints, the inertia matrix
``R(q)``, the velocity terms ``C(q, q') q'`` (``M(q) xi`` of eq. 13 for the paper's arm),
the gravity torques ``g(q)``, and the inverse and forward dynamics of
``R(q) q'' + C(q, q') q' + g(q) = tau``.

* :class:`~smc_arm_controller.model.ArmModel`: the paper's arm in closed form from Table 1
  (exact, the fastest; the default).
* :class:`PinocchioModel`: any arm of a URDF, given the names of its joints, computed by
  Pinocchio's recursive algorithms (RNEA, CRBA, ABA). The model is the chain of those joints
  on a fixed base: every other joint of the tree (wheels, a torso, grippers) is locked at its
  reference configuration (zero), and the base does not move. That is the model every arm
  law here is written for (the paper's too): the base's motion reaches the arm as a
  disturbance, which the sliding mode rejects; the wheels' angles do not change the arm's
  dynamics at all.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.model import GRAVITY
from smc_core.pin_chain import (
    Chain,
    ModelError,
    base_placement,
    effort_limits,
    moved,
    planar_map,
    related_joints,
    urdf_joint_limits,
)

__all__ = ["Chain", "DynamicsModel", "ModelError", "PinocchioModel", "base_placement",
           "effort_limits", "urdf_joint_limits"]


class DynamicsModel(Protocol):
    n: int
    no_coupling: str   # why coupling() is not available ("" when it is)

    def R(self, q: np.ndarray) -> np.ndarray: ...
    def g(self, q: np.ndarray) -> np.ndarray: ...
    def velocity_terms(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...
    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray: ...
    def forward_dynamics(self, q, qd, tau) -> np.ndarray: ...
    def coupling(self, q, qd, base: BaseMotion) -> np.ndarray: ...


class PinocchioModel:
    """The dynamics of the arm joints ``joints`` of ``urdf`` (URDF text), by Pinocchio.

    Joint vectors are in ``joints`` order; a continuous joint's angle is mapped to
    Pinocchio's ``(cos, sin)`` configuration here. Two chains of the same joints: on a fixed
    base (every term of the fixed-base interface) and, for :meth:`coupling`, on a planar root
    joint that moves the URDF's root link (built when ``base_link`` is in the URDF; else
    :attr:`no_coupling` says why not).
    """

    def __init__(self, urdf: str, joints: Sequence[str], gravity: float = GRAVITY,
                 base_link: str = "base_link") -> None:
        import pinocchio as pin

        self._pin = pin
        self.joints = tuple(joints)
        if len(set(self.joints)) != len(self.joints):
            raise ModelError(f"joints are not unique: {list(self.joints)}")
        try:
            full = pin.buildModelFromXML(urdf)
            planar = pin.buildModelFromXML(urdf, pin.JointModelPlanar())
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"the URDF does not load: {str(exc).strip()}") from None
        names = list(full.names)
        missing = [j for j in self.joints if j not in names]
        if missing:
            raise ModelError(f"joints not in the URDF: {', '.join(missing)}")
        for j in self.joints:
            if full.joints[full.getJointId(j)].nv != 1:
                raise ModelError(f"joint {j} is not a revolute, continuous or prismatic "
                                 "joint (one degree of freedom)")
        self._full, self._planar_full, self._gravity = full, planar, gravity
        #: The other joints that move the arm's links or ride on them (a torso below, fingers
        #: above; not the wheels): locked where measured (:meth:`lock`), zero until then.
        self.others = related_joints(full, self.joints)
        self.locked: dict[str, float] = {}
        self._fixed = Chain(pin, full, self.joints, gravity, 0)
        self.model, self.data = self._fixed.model, self._fixed.data
        self.n = len(self.joints)
        self._planar: Chain | None = None
        self._to_root = np.eye(3)
        #: Why :meth:`coupling` is not available ("" when it is).
        self.no_coupling = ""
        try:
            chain = Chain(pin, planar, self.joints, gravity, 3)
            X = base_placement(pin, chain.model, base_link)
            self._planar = chain
        except ModelError as exc:
            self.no_coupling = str(exc)
        else:
            self._to_root = planar_map(pin, X)

    def lock(self, positions: Mapping[str, float], tolerance: float = 1e-4) -> bool:
        """The other joints (:attr:`others`) at their measured ``positions``: the chains are
        rebuilt when one moved more than ``tolerance`` [rad or m]; whether they were."""
        now = {n: float(positions[n]) for n in self.others if n in positions}
        if not moved(now, self.locked, tolerance):
            return False
        pin = self._pin
        self._fixed = Chain(pin, self._full, self.joints, self._gravity, 0, now)
        self.model, self.data = self._fixed.model, self._fixed.data
        if self._planar is not None:
            self._planar = Chain(pin, self._planar_full, self.joints, self._gravity, 3, now)
        self.locked = now
        return True

    # -- the interface -----------------------------------------------------------------------
    def configuration(self, q) -> np.ndarray:
        return self._fixed.configuration(q)

    def R(self, q) -> np.ndarray:
        """Joint-space inertia matrix (CRBA, symmetrised)."""
        M = self._pin.crba(self.model, self.data, self.configuration(q))
        M = np.triu(M) + np.triu(M, 1).T
        order = self._fixed.order
        return M[np.ix_(order, order)]

    def g(self, q) -> np.ndarray:
        return self._pin.computeGeneralizedGravity(
            self.model, self.data, self.configuration(q))[self._fixed.order]

    def velocity_terms(self, q, qd) -> np.ndarray:
        """``C(q, q') q'``: the nonlinear effects less gravity."""
        f = self._fixed
        h = self._pin.nonLinearEffects(self.model, self.data, f.configuration(q), f.velocity(qd))
        return h[f.order] - self.g(q)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """``tau = R(q) q'' + C(q, q') q' + g(q)`` (RNEA)."""
        return self._fixed.rnea(q, qd, qdd)

    def _planar_base(self, base: BaseMotion) -> tuple[np.ndarray, np.ndarray]:
        """The planar root joint's velocity and acceleration (x, y, yaw in the root link's
        frame) for ``base`` (given in ``base_link``): a constant linear map, :attr:`_to_root`."""
        if self._planar is None:
            raise ModelError(f"no moving-base model: {self.no_coupling}")
        A = self._to_root
        return (A @ np.array([base.vx, base.vy, base.omega]),
                A @ np.array([base.ax, base.ay, base.alpha]))

    def inverse_dynamics_on_base(self, q, qd, qdd, base: BaseMotion) -> np.ndarray:
        """The arm's torques ``R q'' + M_ab a_b + h(q, q', v_b) + g`` (C1) on the planar base
        moving as ``base`` (its twist and acceleration given in ``base_link``, moved to the
        root link's frame here). ``ModelError`` where the coupling is not available."""
        v_root, a_root = self._planar_base(base)
        return self._planar.rnea(q, qd, qdd, v_root, a_root)

    def coupling(self, q, qd, base: BaseMotion) -> np.ndarray:
        """The coupling torque ``tau_c`` (C2): RNEA of the arm on the moving base less RNEA
        with the base still, both at zero joint acceleration (``tau_c`` does not depend on
        it) and in one configuration."""
        if base.still:
            return np.zeros(self.n)
        v_root, a_root = self._planar_base(base)
        chain, pin = self._planar, self._pin
        qc, zero = chain.configuration(q), np.zeros(chain.model.nv)
        v = chain.velocity(qd)
        still = pin.rnea(chain.model, chain.data, qc, v, zero)[chain.order]
        v[:3], zero[:3] = v_root, a_root
        return pin.rnea(chain.model, chain.data, qc, v, zero)[chain.order] - still

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """``q'' = R^-1 (tau - C q' - g)`` (ABA)."""
        f = self._fixed
        return self._pin.aba(self.model, self.data, f.configuration(q), f.velocity(qd),
                             f.velocity(tau))[f.order]
