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

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.model import GRAVITY


class DynamicsModel(Protocol):
    n: int
    no_coupling: str   # why coupling() is not available ("" when it is)

    def R(self, q: np.ndarray) -> np.ndarray: ...
    def g(self, q: np.ndarray) -> np.ndarray: ...
    def velocity_terms(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...
    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray: ...
    def forward_dynamics(self, q, qd, tau) -> np.ndarray: ...
    def coupling(self, q, qd, base: BaseMotion) -> np.ndarray: ...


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


class Chain:
    """A reduced Pinocchio model of the arm joints (every other joint locked at zero), with
    the conversions between joint vectors in the arm's order and Pinocchio's. ``nb`` base
    velocities (3 for a planar root: x, y, yaw; 0 for a fixed base) come first."""

    def __init__(self, pin, full, joints: Sequence[str], gravity: float, nb: int) -> None:
        names = list(full.names)
        first = 2 if nb else 1   # the universe, and a planar root: never locked
        lock = [full.getJointId(n) for n in names[first:] if n not in joints]
        model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        model.gravity.linear = np.array([0.0, 0.0, -gravity])
        if model.nv != len(joints) + nb:   # cannot happen after the checks; never silently
            raise ModelError(f"the reduced model has {model.nv} velocities for "
                             f"{len(joints)} joints")
        self.pin, self.model, self.data, self.nb = pin, model, model.createData(), nb
        ids = [model.getJointId(j) for j in joints]
        iq = np.array([model.joints[i].idx_q for i in ids], dtype=int)
        unit = np.array([model.joints[i].nq == 2 for i in ids], dtype=bool)  # (cos, sin)
        self._neutral = pin.neutral(model)
        self._plain, self._plain_q = np.nonzero(~unit)[0], iq[~unit]
        self._unit, self._unit_q = np.nonzero(unit)[0], iq[unit]
        self.order = np.array([model.joints[i].idx_v for i in ids])

    def configuration(self, q) -> np.ndarray:
        """Pinocchio's configuration of joint angles ``q`` (a planar base at the origin: the
        arm's dynamics do not depend on where the base stands)."""
        q = np.asarray(q, dtype=float)
        out = self._neutral.copy()
        out[self._plain_q] = q[self._plain]
        if self._unit.size:
            angles = q[self._unit]
            out[self._unit_q], out[self._unit_q + 1] = np.cos(angles), np.sin(angles)
        return out

    def velocity(self, v, base: np.ndarray | None = None) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self.order] = np.asarray(v, dtype=float)
        if base is not None:
            out[:self.nb] = base
        return out

    def rnea(self, q, qd, qdd, v_base=None, a_base=None) -> np.ndarray:
        """The arm joints' torques (RNEA), the base moving as ``v_base``, ``a_base``."""
        tau = self.pin.rnea(self.model, self.data, self.configuration(q),
                            self.velocity(qd, v_base), self.velocity(qdd, a_base))
        return tau[self.order]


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
            # (vx, vy, omega) of base_link -> the root link's: the columns are the images of
            # the unit twists (a constant map: base_link is fixed to the root).
            cols = [X.act(pin.Motion(np.array([e[0], e[1], 0.0]), np.array([0.0, 0.0, e[2]])))
                    for e in np.eye(3)]
            self._to_root = np.array([[m.linear[0], m.linear[1], m.angular[2]]
                                      for m in cols]).T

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


def base_placement(pin, model, base_link: str):
    """``base_link``'s placement in the root link's frame: where the odometry's twist is given,
    against where the planar joint moves the tree. ``base_link`` must be fixed to the root and
    differ from it by a translation and a yaw (the base is planar)."""
    if not model.existFrame(base_link):
        raise ModelError(f"base_link {base_link!r} is not a link of the URDF")
    frame = model.frames[model.getFrameId(base_link)]
    if frame.parentJoint != 1:
        raise ModelError(f"base_link {base_link!r} moves relative to the URDF's root link")
    if abs(frame.placement.rotation[2, 2] - 1.0) > 1e-9:
        raise ModelError(f"base_link {base_link!r} is tilted against the root link: the "
                         "planar base model needs its z axis vertical")
    return pin.SE3(frame.placement)
