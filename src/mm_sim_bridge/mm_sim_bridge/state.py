"""Reading the robot's state from PyBullet: the base_link pose and body twist, the joints, and
the gravity torques of the arm joints (from the loaded links' masses, so for any URDF)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mm_sim_bridge.body import Body
from mm_sim_bridge.quiet import quiet_stderr

with quiet_stderr():
    import pybullet as pb

#: The world's gravitational acceleration [m/s^2] by default (the paper's g = 9.8; the
#: ``gravity`` parameter sets a site's own).
GRAVITY = 9.8


@dataclass
class RobotState:
    t: float
    pose: tuple[float, float, float]              # base_link x, y, yaw in odom
    position: tuple[float, float, float]          # base_link x, y, z
    orientation: tuple[float, float, float, float]
    twist_body: tuple[float, float, float, float, float, float]  # vx vy vz wx wy wz in base_link
    joint_names: tuple[str, ...]
    q: np.ndarray
    dq: np.ndarray
    effort: np.ndarray


class StateReader:
    def __init__(self, body: Body, joint_names: tuple[str, ...], gravity: float = GRAVITY
                 ) -> None:
        self.body, self.joint_names = body, joint_names
        self._g = np.array([0.0, 0.0, -gravity])
        c, r = body.client, body.robot
        self._ids = body.wheel_ids + body.arm_ids + [h.index for h in body.held.values()]
        n = pb.getNumJoints(r, physicsClientId=c)
        info = [pb.getJointInfo(r, j, physicsClientId=c) for j in range(n)]
        #: Per published joint (wheels, arm, held): revolute (True) or prismatic.
        self.revolute = [info[j][2] != pb.JOINT_PRISMATIC for j in self._ids]
        self._axis = {j: info[j][13] for j in body.arm_ids}
        self._prismatic = {j: info[j][2] == pb.JOINT_PRISMATIC for j in body.arm_ids}
        self._mass = [pb.getDynamicsInfo(r, j, physicsClientId=c)[0] for j in range(n)]
        parent = [info[j][16] for j in range(n)]
        # The links moved by each arm joint: its child link and everything below it.
        self._subtree = {j: [k for k in range(n) if self._below(k, j, parent)]
                         for j in body.arm_ids}
        #: Every link the arm joints move (their states are read together, once per call).
        self._moved = sorted({k for ks in self._subtree.values() for k in ks})

    @staticmethod
    def _below(k: int, j: int, parent: list[int]) -> bool:
        while k != -1:
            if k == j:
                return True
            k = parent[k]
        return False

    def read(self, t: float, tau: np.ndarray | None = None
             ) -> RobotState:
        # Plain floats (no numpy) for the per-step part: this runs at every control step.
        b = self.body
        cid = b.client
        com_pos, com_orn = pb.getBasePositionAndOrientation(b.robot, physicsClientId=cid)
        pos, orn = pb.multiplyTransforms(com_pos, com_orn, *b.link_in_com)
        lin, ang = pb.getBaseVelocity(b.robot, physicsClientId=cid)
        # Velocity of the base_link origin: v_com + omega x (p_link - p_com).
        rx, ry, rz = pos[0] - com_pos[0], pos[1] - com_pos[1], pos[2] - com_pos[2]
        vx = lin[0] + ang[1] * rz - ang[2] * ry
        vy = lin[1] + ang[2] * rx - ang[0] * rz
        vz = lin[2] + ang[0] * ry - ang[1] * rx
        r = pb.getMatrixFromQuaternion(orn)   # row-major R (body -> world): body = R^T world
        twist = (r[0] * vx + r[3] * vy + r[6] * vz, r[1] * vx + r[4] * vy + r[7] * vz,
                 r[2] * vx + r[5] * vy + r[8] * vz,
                 r[0] * ang[0] + r[3] * ang[1] + r[6] * ang[2],
                 r[1] * ang[0] + r[4] * ang[1] + r[7] * ang[2],
                 r[2] * ang[0] + r[5] * ang[1] + r[8] * ang[2])
        yaw = pb.getEulerFromQuaternion(orn)[2]
        js = pb.getJointStates(b.robot, self._ids, physicsClientId=cid)
        n_wheels = len(b.wheel_ids)
        arm_effort = tau.tolist() if tau is not None else [0.0] * len(b.arm_ids)
        return RobotState(t=t, pose=(pos[0], pos[1], yaw), position=tuple(pos),
                          orientation=tuple(orn), twist_body=twist,
                          joint_names=self.joint_names, q=np.array([s[0] for s in js]),
                          dq=np.array([s[1] for s in js]),
                          effort=np.array([*(s[3] for s in js[:n_wheels]), *arm_effort,
                                           *(s[3] for s in js[n_wheels + len(arm_effort):])]))

    def arm(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint positions and velocities."""
        b = self.body
        states = pb.getJointStates(b.robot, b.arm_ids, physicsClientId=b.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def gravity_torque(self) -> np.ndarray:
        """The arm joint torques that balance gravity now, base attitude included:
        ``tau_j = -a_j . sum_l (c_l - p_j) x m_l g`` over the links ``l`` joint ``j`` moves
        (``a_j . sum_l m_l g`` for a prismatic joint), with the world gravity ``g``.

        The sums and cross products in plain floats, in numpy's order of operations (the
        same bits as ``np.cross`` and ``sum`` of arrays, at a fraction of their cost: the
        sim's hold holds a 7-joint arm at every step)."""
        b = self.body
        c = b.client
        links = self._moved
        states = dict(zip(links, pb.getLinkStates(b.robot, links, computeForwardKinematics=True,
                                                  physicsClientId=c), strict=True))
        gx, gy, gz = (float(v) for v in self._g)
        tau = np.zeros(len(b.arm_ids))
        for i, j in enumerate(b.arm_ids):
            frame = states[j]
            a_j = np.array(pb.getMatrixFromQuaternion(frame[5])).reshape(3, 3) @ self._axis[j]
            sx = sy = sz = 0.0
            if self._prismatic[j]:   # the weight of what the joint lifts
                for k in self._subtree[j]:
                    m = self._mass[k]
                    sx, sy, sz = sx + m * gx, sy + m * gy, sz + m * gz
            else:   # the moment of that weight about the joint
                px, py, pz = frame[4]
                for k in self._subtree[j]:
                    m, ck = self._mass[k], states[k][0]
                    rx, ry, rz = ck[0] - px, ck[1] - py, ck[2] - pz
                    fx, fy, fz = m * gx, m * gy, m * gz
                    sx, sy, sz = (sx + (ry * fz - rz * fy), sy + (rz * fx - rx * fz),
                                  sz + (rx * fy - ry * fx))
            tau[i] = -a_j @ np.array((sx, sy, sz))
        return tau

    def tilt(self, state: RobotState) -> float:
        """The base's tilt from upright [rad]: the angle between its z axis and the vertical
        (roll and pitch together)."""
        r = pb.getMatrixFromQuaternion(state.orientation)
        return math.acos(max(-1.0, min(1.0, r[8])))
