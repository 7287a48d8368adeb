"""The arm controller's inputs as plain data (no rclpy): the arm's joints picked by name from
a JointState, and a JointTrajectory's points turned into a reference.

The node converts the messages to plain sequences (``name``, ``position``, ``velocity``; each
point's ``time_from_start`` in seconds, positions and velocities) and calls these.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from smc_arm_controller.reference import JointTrajectory

#: A JointTrajectory point: time from start [s], positions, velocities (may be empty).
Point = tuple[float, Sequence[float], Sequence[float]]


class JointPicker:
    """The controlled ``joints`` out of a JointState's arrays, by name (the index list is
    cached for a repeated name order, as drivers send it)."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = list(joints)
        self._names: tuple[str, ...] = ()
        self._idx: list[int] | None = None

    def _indices(self, names: tuple[str, ...]) -> list[int] | None:
        if self._idx is None or self._names != names:
            lookup = {n: i for i, n in enumerate(names)}
            idx = [lookup.get(j) for j in self.joints]
            self._names = names
            self._idx = None if None in idx or len(lookup) != len(names) else idx
        return self._idx

    def pick(self, names: tuple[str, ...], position: Sequence[float],
             velocity: Sequence[float]) -> tuple[np.ndarray, np.ndarray] | str:
        """``(q, q')`` of the joints, or why the state is unusable."""
        idx = self._indices(names)
        if idx is None:
            missing = [j for j in self.joints if j not in names]
            if missing:
                return f"JointState lacks joint(s) {missing}"
            return "JointState has duplicated joint names"
        if len(position) != len(names) or len(velocity) != len(names):
            return (f"JointState has {len(names)} names but {len(position)} positions and "
                    f"{len(velocity)} velocities")
        q = [position[i] for i in idx]
        dq = [velocity[i] for i in idx]
        if not all(map(math.isfinite, q + dq)):
            return f"JointState has non-finite values q={q} dq={dq}"
        return np.array(q), np.array(dq)


def not_in_latest(joints: Sequence[str], latest: Sequence[str] | None) -> str | None:
    """Why a runtime change of ``joints`` is refused: a joint the latest JointState lacks
    (every later state would be invalid). ``None`` when all are there, or before any state."""
    if latest is None:
        return None
    missing = [j for j in joints if j not in latest]
    if missing:
        return (f"joints = {list(joints)}: {missing} not in the latest JointState (joints "
                f"{list(latest)})")
    return None


def trajectory_from_points(joint_names: Sequence[str], points: Sequence[Point],
                           joints: Sequence[str], q_now: np.ndarray | None
                           ) -> JointTrajectory:
    """The reference of a JointTrajectory, reordered to ``joints``; velocities used when every
    point has them. A first point later than 0 starts from ``q_now`` (where the arm is, as
    joint_trajectory_controller does). ``ValueError`` for a malformed trajectory."""
    lookup = {n: i for i, n in enumerate(joint_names)}
    if any(j not in lookup for j in joints) or len(lookup) != len(joint_names):
        raise ValueError(f"joint_names {list(joint_names)} must contain each of "
                         f"{list(joints)} once")
    idx = [lookup[j] for j in joints]
    with_vel = all(len(v) == len(joint_names) for _, _, v in points)
    times, pos, vel = [], [], []
    for t, p, v in points:
        if len(p) != len(joint_names):
            raise ValueError("every point needs one position per joint")
        times.append(t)
        pos.append([p[i] for i in idx])
        if with_vel:
            vel.append([v[i] for i in idx])
    if times[0] > 0.0 and q_now is not None:
        times.insert(0, 0.0)
        pos.insert(0, q_now.tolist())
        if with_vel:
            vel.insert(0, [0.0] * len(joints))
    return JointTrajectory(times, pos, vel if with_vel else None)
