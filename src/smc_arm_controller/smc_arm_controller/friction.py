"""The arm's joint friction in its model (no rclpy), #40 item 5: every model-based law's
inverse dynamics gains the joints' friction (eq. F1, :mod:`smc_core.friction`: the same
definition as the simulator's plant), its forward dynamics (the observer's, V1) takes it off
the torque. Its values: the node's ``friction.damping`` and ``friction.coulomb``, plus, with
``friction.from_urdf``, what the URDF declares (``<dynamics damping friction>``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from smc_core.friction import joint_friction


class WithFriction:
    """``model`` with the joints' friction ``damping``, ``coulomb`` (per joint): inverse
    dynamics ``tau + tau_f(q')``, forward dynamics of ``tau - tau_f(q')``; every other term
    is the model's."""

    def __init__(self, model: Any, damping: np.ndarray, coulomb: np.ndarray) -> None:
        self._model = model
        self.damping, self.coulomb = np.asarray(damping, float), np.asarray(coulomb, float)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)

    def friction(self, qd) -> np.ndarray:
        return joint_friction(qd, self.damping, self.coulomb)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        return self._model.inverse_dynamics(q, qd, qdd) + self.friction(qd)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        return self._model.forward_dynamics(q, qd, np.asarray(tau, float) - self.friction(qd))


def with_friction(model: Any, damping: np.ndarray, coulomb: np.ndarray) -> Any:
    """``model`` itself where there is no friction, else :class:`WithFriction`."""
    if not (np.any(damping) or np.any(coulomb)):
        return model
    return WithFriction(model, damping, coulomb)


__all__ = ["WithFriction", "with_friction"]
