"""Where the arm controller's model comes from (no rclpy).

``table1``: the paper's arm in closed form, there from the start. ``pinocchio``: the arm of a
URDF, built for the ``joints`` named, from the ``robot_description`` parameter at start or,
when that is empty, from the first message on ``/robot_description``. A URDF that differs
from the one the model was built from is refused: the law's model must stay the robot's, so
the control stops (safe output) until the node is restarted.

The arm's kinematics (a task-space reference) always come from a URDF: the parameter, or
the first ``/robot_description`` message, for either model (:meth:`ModelSource.kinematics`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from smc_arm_controller.dynamics import DynamicsModel, ModelError, PinocchioModel, effort_limits
from smc_arm_controller.kinematics import ArmKinematics
from smc_arm_controller.laws import DEFAULT_TORQUE_LIMITS, per_joint
from smc_arm_controller.model import GRAVITY, TABLE1, ArmModel


class ModelSource:
    """The model (``None`` until a URDF arrives) and, while there is none or it was refused,
    why (:attr:`error`)."""

    def __init__(self, kind: str, urdf: str, joints: Sequence[str], gravity: float = GRAVITY,
                 base_link: str = "base_link") -> None:
        self.kind, self.gravity, self.base_link = kind, gravity, base_link
        self.urdf = ""
        #: The robot's URDF, for the kinematics ("" until known).
        self.description = urdf
        self._kinematics: dict[str, ArmKinematics] = {}
        self.error = ""
        self.model: DynamicsModel | None = None
        if kind == "table1":
            self.model = ArmModel(replace(TABLE1, gravity=gravity))
            return
        if urdf:
            try:
                self._build(urdf, joints)
            except ModelError as exc:
                raise ValueError(f"robot_description: {exc}") from None
        else:
            self.error = "waiting for the robot's URDF on /robot_description"
            # Pinocchio imported now, with the node, not when the URDF comes (0.1-0.2 s here
            # that held up the answers to the states arriving then).
            import pinocchio  # noqa: F401

    @property
    def waiting(self) -> bool:
        """A pinocchio model with no URDF yet."""
        return self.kind == "pinocchio" and not self.urdf

    @property
    def wants_description(self) -> bool:
        """No URDF known yet: the node subscribes /robot_description (the pinocchio model
        needs it; table1 only for a task-space reference's kinematics)."""
        return not self.description

    def kinematics(self, joints: Sequence[str], tool_frame: str) -> ArmKinematics:
        """The arm's kinematics from the URDF (built once per tool frame); ``ValueError``
        saying why there are none."""
        if not self.description:
            raise ValueError("no URDF yet for the arm's kinematics (the robot_description "
                             "parameter or /robot_description)")
        if tool_frame not in self._kinematics:
            try:
                self._kinematics[tool_frame] = ArmKinematics(
                    self.description, list(joints), tool_frame, self.base_link)
            except ModelError as exc:
                raise ValueError(f"kinematics: {exc}") from None
        return self._kinematics[tool_frame]

    def _build(self, urdf: str, joints: Sequence[str]) -> None:
        self.model = PinocchioModel(urdf, list(joints), self.gravity, self.base_link)
        self.urdf = self.description = urdf

    def take(self, urdf: str, joints: Sequence[str]) -> bool:
        """A URDF from /robot_description: True when it built the model now. The same URDF
        again changes nothing; another one is refused (:attr:`error` says so, the model is
        gone); one that does not build raises ``ValueError``."""
        if self.urdf:
            if urdf != self.urdf:
                self.error = ("/robot_description changed at run time; restart the node to "
                              "control the new robot")
                self.model = None
            return False
        if self.kind == "table1":
            self.description = self.description or urdf
            return False
        try:
            self._build(urdf, joints)
        except ModelError as exc:
            raise ValueError(str(exc)) from None
        self.error = ""
        return True

    def forget(self, reason: str) -> None:
        """The model built from a URDF is unusable (the law refused it): none, ``reason``."""
        self.model, self.urdf, self.error = None, "", reason
        self.description, self._kinematics = "", {}

    def torque_limits(self, given: Sequence[float], joints: Sequence[str]) -> np.ndarray:
        """``given`` (one per joint or one for all) or, where empty, the URDF's efforts
        (table1: the paper arm's)."""
        if given:
            return per_joint("torque_limits", given, len(joints))
        if self.kind == "table1":
            return np.array(DEFAULT_TORQUE_LIMITS)
        try:
            return effort_limits(self.urdf, list(joints))
        except ModelError as exc:
            raise ValueError(f"torque_limits is empty and {exc}: set torque_limits") from None
