"""Joint friction (no rclpy): one definition for the simulator's plant and the arm's model.

    tau_f = D q' + F tanh(q' / v_s)                                                    (F1)

viscous damping ``D`` [N m s/rad] and Coulomb friction ``F`` [N m] smoothed over ``v_s`` =
:data:`COULOMB_VELOCITY` (a pure ``F sgn(q')`` would chatter at rest), per joint; a URDF's
``<dynamics damping friction>`` gives ``D`` and ``F``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

#: The velocity [rad/s] over which Coulomb friction is smoothed (F1).
COULOMB_VELOCITY = 0.05


def joint_friction(qd, damping, coulomb) -> np.ndarray:
    """(F1) the friction torque at the joint velocities ``qd`` (``damping`` and ``coulomb``
    per joint or one for all): it opposes the motion."""
    qd = np.asarray(qd, dtype=float)
    return np.asarray(damping) * qd + np.asarray(coulomb) * np.tanh(qd / COULOMB_VELOCITY)


def urdf_friction(urdf: str | ET.Element, joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """The ``<dynamics damping friction>`` of ``joints`` in ``urdf`` (text or parsed; zero
    where not given): ``(damping, coulomb)``."""
    root = urdf if isinstance(urdf, ET.Element) else ET.fromstring(urdf)
    found = {j.get("name"): j.find("dynamics") for j in root.iter("joint")}

    def value(name: str, key: str) -> float:
        element = found.get(name)
        return 0.0 if element is None else float(element.get(key) or 0.0)

    return (np.array([value(j, "damping") for j in joints]),
            np.array([value(j, "friction") for j in joints]))


__all__ = ["COULOMB_VELOCITY", "joint_friction", "urdf_friction"]
