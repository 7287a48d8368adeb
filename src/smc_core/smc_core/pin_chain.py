"""Pinocchio chains of a URDF's arm joints (no rclpy; Pinocchio passed in): the one
definition both controllers use. The arm controller's dynamics
(:mod:`smc_arm_controller.dynamics`) and the platform controller's arm-torque bounds
(:mod:`smc_platform_controller.arm_load`, S8) build their models from these.

- :class:`Chain`: a reduced model of the arm joints (every other joint locked at a reference
  configuration), optionally on a planar root joint that moves the URDF's root link;
- :func:`base_placement`, :func:`planar_map`: ``base_link`` in the root's frame, and the
  map of a base twist given in ``base_link`` to the planar joint's;
- :func:`urdf_joint_limits`, :func:`effort_limits`: the URDF's ``<limit>`` attributes;
- :func:`related_joints`, :func:`moved`: the other joints whose positions change the arm's
  dynamics (a torso below it, fingers on it), and whether they moved since the chain was
  built (it is rebuilt with them where measured).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import numpy as np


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

    def __init__(self, pin, full, joints: Sequence[str], gravity: float, nb: int,
                 locked: Mapping[str, float] | None = None) -> None:
        """``locked``: the positions the other joints are locked at (zero where not
        given)."""
        names = list(full.names)
        first = 2 if nb else 1   # the universe, and a planar root: never locked
        lock = [full.getJointId(n) for n in names[first:] if n not in joints]
        reference = pin.neutral(full)
        for name, value in (locked or {}).items():
            if name in names[first:] and name not in joints:
                j = full.joints[full.getJointId(name)]
                if j.nq == 2:
                    reference[j.idx_q], reference[j.idx_q + 1] = np.cos(value), np.sin(value)
                elif j.nq == 1:
                    reference[j.idx_q] = value
        model = pin.buildReducedModel(full, lock, reference) if lock else full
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


def planar_map(pin, X) -> np.ndarray:
    """The constant map of a twist ``(vx, vy, omega)`` of ``base_link`` (placed at ``X`` in
    the root link) to the planar root joint's: its columns the images of the unit twists."""
    cols = [X.act(pin.Motion(np.array([e[0], e[1], 0.0]), np.array([0.0, 0.0, e[2]])))
            for e in np.eye(3)]
    return np.array([[m.linear[0], m.linear[1], m.angular[2]] for m in cols]).T


def related_joints(model, joints: Sequence[str], first: int = 1) -> tuple[str, ...]:
    """The movable joints of ``model`` (from index ``first``: 2 past a planar root) other
    than ``joints`` that are ancestors or descendants of one of them: their positions change
    the arm's dynamics (a torso, fingers); a head beside the arm or the wheels do not."""
    names = list(model.names)
    arm = {model.getJointId(j) for j in joints}

    def chain(i: int) -> set[int]:
        out = set()
        while i > 0:
            out.add(i)
            i = model.parents[i]
        return out

    ancestors = set().union(*(chain(i) for i in arm))
    return tuple(names[i] for i in range(first, len(names))
                 if i not in arm and model.joints[i].nq > 0
                 and (i in ancestors or chain(i) & arm))


def moved(now: Mapping[str, float], locked: Mapping[str, float], tolerance: float) -> bool:
    """Whether a joint of ``now`` or ``locked`` (zero where absent) moved more than
    ``tolerance`` [rad or m] between them."""
    return any(abs(now.get(n, 0.0) - locked.get(n, 0.0)) > tolerance for n in {*now, *locked})
