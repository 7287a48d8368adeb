"""What the base's motion demands of the arm (no rclpy): the coupling torques of eqs. C1-C2
(docs/laws.md) as bounds on the platform's commands, eq. S8.

At the arm's measured pose ``q`` (held: ``q' = 0``) the coupling torque of the base moving
at ``(v, omega)`` and accelerating at ``(v', alpha)`` is linear in the four features

    f = (v', alpha, omega^2, v omega):   tau_c = K(q) f                              (S8a)

(the base's acceleration, its yaw acceleration, the spin's centripetal terms, the turn's
lateral acceleration: a base translating steadily demands nothing). The columns of ``K``
come from Pinocchio's RNEA of the arm on a planar root, one unit motion each, less gravity.
Every joint with a ``<limit effort>`` L keeps the arm's gravity torque ``g(q)`` and the
coupling within the limit less a reserve ``r L`` for the arm's own control:

    -(1 - r) L - g  <=  K f  <=  (1 - r) L - g                                      (S8)

and where gravity alone takes more than ``(1 - r) L`` the bound on that side is zero: the
base's motion may ease that joint, not load it more.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from smc_core.pin_chain import (
    Chain,
    ModelError,
    base_placement,
    moved,
    planar_map,
    related_joints,
    urdf_joint_limits,
)
from smc_platform_controller.motion_limits import TorqueBounds

#: The unit motions whose torques give K's columns: (v, omega) and (v', alpha).
_UNIT_ACCEL = ((1.0, 0.0), (0.0, 1.0))


class ArmLoadError(ValueError):
    """The URDF gives no arm on a moving base for these joints (the text says why)."""


class ArmLoad:
    """(S8) for the joints ``arm_joints`` of ``urdf`` on the base ``base_link``."""

    def __init__(self, urdf: str, base_link: str, arm_joints: Sequence[str], reserve: float,
                 gravity: float) -> None:
        import pinocchio as pin

        self._pin, self.gravity, self.reserve = pin, gravity, reserve
        self.joints = tuple(arm_joints)
        try:
            self._planar = pin.buildModelFromXML(urdf, pin.JointModelPlanar())
        except (RuntimeError, ValueError) as exc:
            raise ArmLoadError(f"the URDF does not load: {str(exc).strip()}") from None
        names = list(self._planar.names)
        missing = [j for j in self.joints if j not in names]
        if missing:
            raise ArmLoadError(f"arm joints not in the URDF: {', '.join(missing)}")
        limits = urdf_joint_limits(urdf, self.joints)
        #: The joints without ``<limit effort>``: not bounded.
        self.unlimited = [j for j in self.joints if "effort" not in limits.get(j, {})]
        self.limit = np.array([limits.get(j, {}).get("effort", np.inf) for j in self.joints])
        self._base_link = base_link
        #: The other joints that change the arm's dynamics (a torso, fingers; not the
        #: wheels or a head): locked where measured (:meth:`lock`).
        self.others = related_joints(self._planar, self.joints, first=2)
        self._locked: dict[str, float] = {}
        self._build({})

    def _build(self, locked: Mapping[str, float]) -> None:
        pin = self._pin
        try:
            self.chain = Chain(pin, self._planar, self.joints, self.gravity, 3, locked)
            A = planar_map(pin, base_placement(pin, self.chain.model, self._base_link))
        except ModelError as exc:
            raise ArmLoadError(str(exc)) from None
        self._locked = dict(locked)
        self._A = A
        self._zero = np.zeros(3)

    def lock(self, positions: Mapping[str, float], tolerance: float = 1e-4) -> None:
        """The other joints (:attr:`others`) at their measured ``positions``: the chain is
        rebuilt when one moved more than ``tolerance``."""
        now = {n: float(positions[n]) for n in self.others if n in positions}
        if moved(now, self._locked, tolerance):
            self._build(now)

    def matrix(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """``K(q)`` (S8a; one row per arm joint, columns ``v', alpha, omega^2, v omega``)
        and the gravity torques ``g(q)``."""
        chain, A, zero = self.chain, self._A, np.zeros(len(self.joints))
        g = chain.rnea(q, zero, zero, self._zero, self._zero)
        cols = [chain.rnea(q, zero, zero, self._zero, A @ np.array([a, 0.0, b])) - g
                for a, b in _UNIT_ACCEL]
        spin = chain.rnea(q, zero, zero, A @ np.array([0.0, 0.0, 1.0]), self._zero) - g
        turn = chain.rnea(q, zero, zero, A @ np.array([1.0, 0.0, 1.0]), self._zero) - g - spin
        return np.column_stack([*cols, spin, turn]), g

    def bounds(self, q: Sequence[float]) -> TorqueBounds | None:
        """(S8) at the pose ``q`` (arm joints' order); None when no joint has a limit."""
        K, g = self.matrix(q)
        # a row of zeros never binds (its bounds straddle zero): left out
        keep = np.isfinite(self.limit) & (np.abs(K).max(axis=1) > 1e-9 * self.limit)
        if not keep.any():
            return None
        room = (1.0 - self.reserve) * self.limit[keep]
        lo = np.minimum(-room - g[keep], 0.0)
        hi = np.maximum(room - g[keep], 0.0)
        return TorqueBounds(K[keep], lo, hi, self.limit[keep])
