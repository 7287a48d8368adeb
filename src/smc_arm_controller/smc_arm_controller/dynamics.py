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

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from smc_arm_controller.model import GRAVITY


class DynamicsModel(Protocol):
    n: int

    def R(self, q: np.ndarray) -> np.ndarray: ...
    def g(self, q: np.ndarray) -> np.ndarray: ...
    def velocity_terms(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...
    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray: ...
    def forward_dynamics(self, q, qd, tau) -> np.ndarray: ...


class ModelError(ValueError):
    """A URDF the model cannot be built from (unparsable, joints missing or not movable)."""


def urdf_joint_limits(urdf: str, joints: Sequence[str]) -> dict[str, dict[str, float]]:
    """The ``<limit>`` attributes (``effort``, ``velocity``, ``lower``, ``upper``) of the
    named joints, where the URDF gives them."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ModelError(f"the URDF does not parse: {exc}") from None
    out: dict[str, dict[str, float]] = {}
    for j in root.iter("joint"):
        name = j.get("name")
        limit = j.find("limit")
        if name in joints and limit is not None:
            out[name] = {k: float(v) for k, v in limit.attrib.items()
                         if k in ("effort", "velocity", "lower", "upper")}
    return out


def effort_limits(urdf: str, joints: Sequence[str]) -> np.ndarray:
    """The joints' ``<limit effort>`` [N m] from the URDF, in ``joints`` order; ModelError
    naming the joints without one."""
    limits = urdf_joint_limits(urdf, joints)
    missing = [j for j in joints if "effort" not in limits.get(j, {})]
    if missing:
        raise ModelError(f"the URDF gives no <limit effort> for {missing}")
    return np.array([limits[j]["effort"] for j in joints])


class PinocchioModel:
    """The dynamics of the arm joints ``joints`` of ``urdf`` (URDF text), by Pinocchio.

    Joint vectors are in ``joints`` order; a continuous joint's angle is mapped to
    Pinocchio's ``(cos, sin)`` configuration here.
    """

    def __init__(self, urdf: str, joints: Sequence[str], gravity: float = GRAVITY) -> None:
        import pinocchio as pin

        self._pin = pin
        self.joints = tuple(joints)
        if len(set(self.joints)) != len(self.joints):
            raise ModelError(f"joints are not unique: {list(self.joints)}")
        try:
            full = pin.buildModelFromXML(urdf)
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
        lock = [full.getJointId(n) for n in names[1:] if n not in self.joints]
        model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        model.gravity.linear = np.array([0.0, 0.0, -gravity])
        self.model, self.data = model, model.createData()
        self.n = len(self.joints)
        if model.nv != self.n:   # cannot happen after the checks above; never silently
            raise ModelError(f"the reduced model has {model.nv} velocities for {self.n} joints")
        ids = [model.getJointId(j) for j in self.joints]
        self._iq = [model.joints[i].idx_q for i in ids]
        self._unit = [model.joints[i].nq == 2 for i in ids]   # continuous: (cos, sin)
        # Columns in joints order from Pinocchio's velocity order and back.
        self._order = np.array([model.joints[i].idx_v for i in ids])

    # -- conversions --------------------------------------------------------------------------
    def configuration(self, q) -> np.ndarray:
        out = self._pin.neutral(self.model)
        for k, (iq, unit) in enumerate(zip(self._iq, self._unit, strict=True)):
            if unit:
                out[iq], out[iq + 1] = np.cos(q[k]), np.sin(q[k])
            else:
                out[iq] = q[k]
        return out

    def _velocity(self, v) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self._order] = np.asarray(v, dtype=float)
        return out

    def _joint_order(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x)[self._order]

    # -- the interface -----------------------------------------------------------------------
    def R(self, q) -> np.ndarray:
        """Joint-space inertia matrix (CRBA, symmetrised)."""
        M = self._pin.crba(self.model, self.data, self.configuration(q))
        M = np.triu(M) + np.triu(M, 1).T
        return M[np.ix_(self._order, self._order)]

    def g(self, q) -> np.ndarray:
        return self._joint_order(self._pin.computeGeneralizedGravity(
            self.model, self.data, self.configuration(q)))

    def velocity_terms(self, q, qd) -> np.ndarray:
        """``C(q, q') q'``: the nonlinear effects less gravity."""
        qc, v = self.configuration(q), self._velocity(qd)
        h = self._pin.nonLinearEffects(self.model, self.data, qc, v)
        return self._joint_order(h) - self.g(q)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """``tau = R(q) q'' + C(q, q') q' + g(q)`` (RNEA)."""
        return self._joint_order(self._pin.rnea(self.model, self.data, self.configuration(q),
                                                self._velocity(qd), self._velocity(qdd)))

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """``q'' = R^-1 (tau - C q' - g)`` (ABA)."""
        return self._joint_order(self._pin.aba(self.model, self.data, self.configuration(q),
                                               self._velocity(qd), self._velocity(tau)))
