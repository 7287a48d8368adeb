"""The arm's kinematics on its base, from the robot's URDF (no rclpy): the tool frame's pose
and Jacobian in ``base_link``'s frame, and the joints' limits.

The chain is the one the dynamics use (:class:`~smc_arm_controller.dynamics.Chain`: the arm
joints, every other joint of the tree locked at zero, the root fixed), so the kinematics and
the Pinocchio dynamics of a URDF are one model. The tool frame is any link (or frame) of the
URDF that the arm joints move; by default the last arm joint's child link, followed down
fixed joints while each link has exactly one fixed child (the paper robot's ``arm_tip``).

    p(q), R(q):       the tool's position and orientation in base_link            (K1)
    J(q) = [Jv; Jw]:  v_tool = Jv q', w_tool = Jw q' in base_link's axes, at the
                      tool's origin (Pinocchio's LOCAL_WORLD_ALIGNED, rotated)     (K2)
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from smc_arm_controller.dynamics import Chain, ModelError, urdf_joint_limits
from smc_arm_controller.model import GRAVITY


@dataclass(frozen=True)
class JointLimits:
    """Per joint, in the arm's order: positions (``-inf``/``inf`` where the URDF gives none:
    continuous joints) and speeds [rad/s or m/s] (``inf`` where none)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray


def default_tool_frame(urdf: str, last_joint: str) -> str:
    """The last arm joint's child link, followed down fixed joints while the link has exactly
    one fixed child (a tool tip, a flange)."""
    root = ET.fromstring(urdf)
    children: dict[str, list[tuple[str, str]]] = {}
    link = ""
    for j in root.iter("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(parent.get("link", ""), []).append(
            (j.get("type", ""), child.get("link", "")))
        if j.get("name") == last_joint:
            link = child.get("link", "")
    while True:
        below = children.get(link, [])
        if len(below) != 1 or below[0][0] != "fixed":
            return link
        link = below[0][1]


def joint_limits(urdf: str, joints: Sequence[str]) -> JointLimits:
    """The URDF's ``<limit lower upper velocity>`` of the joints (continuous joints have no
    position limits; a revolute joint without ``lower``/``upper`` none either)."""
    given = urdf_joint_limits(urdf, joints)
    types = {j.get("name"): j.get("type") for j in ET.fromstring(urdf).iter("joint")}
    lo, hi, vel = [], [], []
    for name in joints:
        lim = given.get(name, {})
        bounded = types.get(name) != "continuous" and "lower" in lim and "upper" in lim
        lo.append(lim["lower"] if bounded else -math.inf)
        hi.append(lim["upper"] if bounded else math.inf)
        vel.append(lim["velocity"] if lim.get("velocity", 0.0) > 0.0 else math.inf)
    return JointLimits(np.array(lo), np.array(hi), np.array(vel))


class ArmKinematics:
    """Forward kinematics (K1) and Jacobian (K2) of ``tool_frame`` in ``base_link`` for the
    arm joints ``joints`` of ``urdf``. ``ModelError`` for a frame the URDF lacks, one the
    joints do not move, or a ``base_link`` that is not fixed to the URDF's root."""

    def __init__(self, urdf: str, joints: Sequence[str], tool_frame: str = "",
                 base_link: str = "base_link") -> None:
        import pinocchio as pin

        self._pin = pin
        try:
            full = pin.buildModelFromXML(urdf)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"the URDF does not load: {str(exc).strip()}") from None
        missing = [j for j in joints if not full.existJointName(j)]
        if missing:
            raise ModelError(f"joints not in the URDF: {', '.join(missing)}")
        self.chain = Chain(pin, full, list(joints), GRAVITY, 0)
        model = self.chain.model
        self.tool_frame = tool_frame or default_tool_frame(urdf, joints[-1])
        for name in (self.tool_frame, base_link):
            if not model.existFrame(name):
                raise ModelError(f"{name!r} is not a link or frame of the URDF")
        self.base_link = base_link
        self._fid = model.getFrameId(self.tool_frame)
        base = model.frames[model.getFrameId(base_link)]
        if base.parentJoint != 0:
            raise ModelError(f"base_link {base_link!r} moves relative to the URDF's root link")
        self._moved = self._moving_joints()
        if not self._moved:
            raise ModelError(f"the arm joints do not move the tool frame {self.tool_frame!r}")
        # root -> base_link, constant: the tool's pose in base_link is base^-1 * tool.
        self._base_inv = pin.SE3(base.placement).inverse()
        self._Rb_T = self._base_inv.rotation
        self.n = len(joints)
        self.limits = joint_limits(urdf, joints)

    def _moving_joints(self) -> bool:
        """Whether any arm joint is on the tool frame's path to the root."""
        model = self.chain.model
        j = model.frames[self._fid].parentJoint
        while j > 0:
            if model.joints[j].idx_v in set(self.chain.order.tolist()):
                return True
            j = model.parents[j]
        return False

    def _update(self, q: np.ndarray, jacobian: bool) -> None:
        pin, c = self._pin, self.chain
        qc = c.configuration(q)
        if jacobian:
            pin.computeJointJacobians(c.model, c.data, qc)
        else:
            pin.forwardKinematics(c.model, c.data, qc)
        pin.updateFramePlacement(c.model, c.data, self._fid)

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p, R)`` of the tool in base_link (K1)."""
        self._update(q, False)
        M = self._base_inv * self.chain.data.oMf[self._fid]
        return M.translation.copy(), M.rotation.copy()

    def pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, R, J)`` with ``J`` the 6 x n Jacobian (K2), linear rows first."""
        self._update(q, True)
        pin, c = self._pin, self.chain
        M = self._base_inv * c.data.oMf[self._fid]
        J6 = pin.getFrameJacobian(c.model, c.data, self._fid,
                                  pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, c.order]
        Rb = self._Rb_T
        J = np.empty_like(J6)
        J[:3], J[3:] = Rb @ J6[:3], Rb @ J6[3:]
        return M.translation.copy(), M.rotation.copy(), J
