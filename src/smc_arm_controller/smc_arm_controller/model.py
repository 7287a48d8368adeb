"""The 3-DOF arm of Ge et al. (2008), built from the Table 1 parameters (eqs. 13-30).

Joint 1 turns link 1 about the vertical axis through the mount point; joints 2 and 3 pitch
links 2 and 3 about parallel horizontal axes (the link x axes). At ``q = 0`` the links stand
upright, so gravity vanishes at ``q2 = q3 = 0``. Each link's inertia is diagonal
``diag(Ix, Iy, Iz)`` about its centroid in the link frame (z along the link).

Dynamics (13): ``R(q) q'' + M(q) xi + g(q) = tau`` with
``xi = [q1'^2, q1'q2', q1'q3', q2'^2, q2'q3', q3'^2]``.

This module is the single definition of the arm model in the suite: the controllers, the
offline simulator and the PyBullet URDF generator all read :data:`TABLE1`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from smc_arm_controller.coupling import BaseMotion, link_loads

#: Standard gravity of the suite's models [m/s^2] (the paper's g; the simulator's too).
GRAVITY = 9.8

#: Joint 1's origin in the paper robot's ``base_link`` [m]: on the chassis top, 0.1 m behind
#: the wheel axle (the URDF generator mounts the arm here; the coupling to the base's motion
#: depends on it).
PAPER_MOUNT: tuple[float, float, float] = (-0.1, 0.0, 0.18)

#: Index pairs (j, k), j <= k, of the velocity products in ``xi`` (eq. 13), in order.
XI_PAIRS: tuple[tuple[int, int], ...] = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


@dataclass(frozen=True)
class ArmParams:
    """Masses (kg), lengths and centroid distances (m), centroidal inertias (kg m^2), gravity.

    ``Iz1 = 0.35`` is implied by the constant 0.6 of the printed ``r11`` (eq. 18); link 1's
    other inertias never enter the dynamics (it only turns about its own z axis).
    """

    m: tuple[float, float, float] = (13.0, 10.0, 5.0)
    L: tuple[float, float, float] = (0.5, 0.4, 0.3)
    r: tuple[float, float, float] = (0.35, 0.2, 0.1)
    Ix: tuple[float, float, float] = (0.35, 0.3, 0.15)
    Iy: tuple[float, float, float] = (0.35, 0.3, 0.15)
    Iz: tuple[float, float, float] = (0.35, 0.15, 0.10)
    gravity: float = GRAVITY

    def with_payload(self, mass: float) -> ArmParams:
        """A point payload ``mass`` at the tip of link 3 (distance ``L3`` from joint 3), merged
        into link 3: new mass, centroid and centroidal inertias (parallel-axis theorem)."""
        if mass == 0.0:
            return self
        m3, r3, L3 = self.m[2], self.r[2], self.L[2]
        m3n = m3 + mass
        r3n = (m3 * r3 + mass * L3) / m3n
        shift = m3 * (r3n - r3) ** 2 + mass * (L3 - r3n) ** 2
        return replace(
            self,
            m=(self.m[0], self.m[1], m3n),
            r=(self.r[0], self.r[1], r3n),
            Ix=(self.Ix[0], self.Ix[1], self.Ix[2] + shift),
            Iy=(self.Iy[0], self.Iy[1], self.Iy[2] + shift),
        )

    def with_inertia_scale(self, scale: float) -> ArmParams:
        """Every link's centroidal inertias multiplied by ``scale`` (model mismatch)."""
        if scale == 1.0:
            return self
        return replace(self, Ix=tuple(v * scale for v in self.Ix),
                       Iy=tuple(v * scale for v in self.Iy),
                       Iz=tuple(v * scale for v in self.Iz))


#: Table 1 of the paper.
TABLE1 = ArmParams()


@dataclass
class ArmModel:
    """Closed-form dynamics of the arm for a parameter set (default: Table 1).

    All methods take joint vectors of length 3 and return numpy arrays.
    """

    params: ArmParams = field(default_factory=ArmParams)
    #: Joint 1's origin in ``base_link`` (for :meth:`coupling`).
    mount: tuple[float, float, float] = PAPER_MOUNT
    #: Number of joints (the :class:`~smc_arm_controller.dynamics.DynamicsModel` interface).
    n: int = field(default=3, init=False)

    def __post_init__(self) -> None:
        p = self.params
        _m1, m2, m3 = p.m
        _, L2, _ = p.L
        _, r2, r3 = p.r
        # Constant groups of the closed-form expressions (eqs. 18-30 before the numbers).
        self._r11_0 = p.Iz[0] + p.Iz[1] + p.Iz[2]               # 0.6
        self._a2 = p.Iy[1] - p.Iz[1] + m2 * r2**2 + m3 * L2**2   # 1.35 (coefficient of s2^2)
        self._a3 = p.Iy[2] - p.Iz[2] + m3 * r3**2                # 0.1  (of s23^2)
        self._b = 2.0 * m3 * L2 * r3                              # 0.4  (of s2 s23 / c3)
        self._r22_0 = p.Ix[1] + p.Ix[2] + m3 * L2**2 + m2 * r2**2 + m3 * r3**2  # 1.7
        self._r23_0 = p.Ix[2] + m3 * r3**2                        # 0.2
        self._g2 = p.gravity * (m2 * r2 + m3 * L2)                # 39.2
        self._g3 = p.gravity * m3 * r3                            # 4.9

    # -- eq. (14)/(18)-(22): inertia matrix ----------------------------------------------------
    def R(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``R(q)`` (eqs. 18-22); ``r12 = r13 = 0``."""
        _, q2, q3 = q
        s2, s23, c3 = math.sin(q2), math.sin(q2 + q3), math.cos(q3)
        r11 = self._r11_0 + self._a2 * s2 * s2 + self._a3 * s23 * s23 + self._b * s2 * s23
        r22 = self._r22_0 + self._b * c3
        r23 = self._r23_0 + 0.5 * self._b * c3
        return np.array([[r11, 0.0, 0.0], [0.0, r22, r23], [0.0, r23, self._r23_0]])

    def dR(self, q: np.ndarray) -> np.ndarray:
        """Partial derivatives ``dR[k] = dR/dq_k`` (shape 3x3x3)."""
        _, q2, q3 = q
        s2, c2 = math.sin(q2), math.cos(q2)
        s23, c23 = math.sin(q2 + q3), math.cos(q2 + q3)
        s3 = math.sin(q3)
        d = np.zeros((3, 3, 3))
        d[1, 0, 0] = (2.0 * self._a2 * s2 * c2 + 2.0 * self._a3 * s23 * c23
                      + self._b * (c2 * s23 + s2 * c23))
        d[2, 0, 0] = 2.0 * self._a3 * s23 * c23 + self._b * s2 * c23
        d[2, 1, 1] = -self._b * s3
        d[2, 1, 2] = d[2, 2, 1] = -0.5 * self._b * s3
        return d

    def christoffel(self, q: np.ndarray) -> np.ndarray:
        """``Gamma[i, j, k] = 1/2 (dR_ij/dq_k + dR_ik/dq_j - dR_jk/dq_i)`` (eq. 17)."""
        d = self.dR(q)  # d[k, i, j] = dR_ij / dq_k
        dk = np.transpose(d, (1, 2, 0))   # [i, j, k] = dR_ij/dq_k
        dj = np.transpose(d, (1, 0, 2))   # [i, j, k] = dR_ik/dq_j
        di = d                            # [i, j, k] = dR_jk/dq_i
        return 0.5 * (dk + dj - di)

    # -- eq. (15)/(17)/(23)-(28): velocity terms -------------------------------------------------
    def M(self, q: np.ndarray) -> np.ndarray:
        """The 3x6 matrix ``M(q)`` multiplying ``xi`` (eq. 17): ``m_i(jj) = Gamma_ijj`` and
        ``m_i(jk) = Gamma_ijk + Gamma_ikj`` for ``j < k``."""
        G = self.christoffel(q)
        cols = [G[:, j, k] if j == k else G[:, j, k] + G[:, k, j] for j, k in XI_PAIRS]
        return np.stack(cols, axis=1)

    def C(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis/centripetal matrix ``C_ij = sum_k Gamma_ijk q'_k``, so ``C q' = M xi`` and
        ``dR/dt - 2C`` is skew-symmetric."""
        return np.einsum("ijk,k->ij", self.christoffel(q), np.asarray(qd, dtype=float))

    def velocity_terms(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``M(q) xi`` (eq. 13), the velocity terms ``C(q, q') q'``."""
        return self.M(q) @ xi(qd)

    def g(self, q: np.ndarray) -> np.ndarray:
        """Gravity torques ``g(q) = dV/dq`` (eqs. 29-30), links upright at ``q = 0``."""
        _, q2, q3 = q
        s23 = math.sin(q2 + q3)
        return np.array([0.0, -self._g2 * math.sin(q2) - self._g3 * s23, -self._g3 * s23])

    # -- the control-rate path: the same terms in scalar arithmetic ---------------------------
    def _terms(self, q, qd) -> tuple[float, float, float, float, float, float, float, float]:
        """``r11, r22, r23, r33`` and ``h + g`` (``h = M(q) xi = C(q, q') q'``) as floats.

        ``h`` written out from the four non-zero derivatives of ``R`` (see :meth:`dR`):
        ``h1 = q1'(A q2' + B q3')``, ``h2 = -A q1'^2/2 - b s3 (q2' q3' + q3'^2/2)``,
        ``h3 = -B q1'^2/2 + b s3 q2'^2/2`` with ``A = dr11/dq2``, ``B = dr11/dq3``,
        ``b s3 = -dr22/dq3``. :meth:`M` and :meth:`C` stay the reference (and the tests
        check that the two agree).
        """
        q2, q3 = float(q[1]), float(q[2])
        a, b, c = float(qd[0]), float(qd[1]), float(qd[2])
        s2, c2 = math.sin(q2), math.cos(q2)
        s23, c23 = math.sin(q2 + q3), math.cos(q2 + q3)
        c3, s3 = math.cos(q3), math.sin(q3)
        r11 = self._r11_0 + self._a2 * s2 * s2 + self._a3 * s23 * s23 + self._b * s2 * s23
        r22 = self._r22_0 + self._b * c3
        r23 = self._r23_0 + 0.5 * self._b * c3
        B = 2.0 * self._a3 * s23 * c23 + self._b * s2 * c23
        A = 2.0 * self._a2 * s2 * c2 + B + self._b * c2 * s23
        bs3 = self._b * s3
        h1 = a * (A * b + B * c)
        h2 = -0.5 * A * a * a - bs3 * (b * c + 0.5 * c * c) - self._g2 * s2 - self._g3 * s23
        h3 = -0.5 * B * a * a + 0.5 * bs3 * b * b - self._g3 * s23
        return r11, r22, r23, self._r23_0, h1, h2, h3, 0.0

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """``tau = R(q) q'' + M(q) xi + g(q)`` (eq. 13) at the cost of a few scalar operations
        (what every law evaluates once per control step)."""
        r11, r22, r23, r33, h1, h2, h3, _ = self._terms(q, qd)
        u1, u2, u3 = float(qdd[0]), float(qdd[1]), float(qdd[2])
        return np.array([r11 * u1 + h1, r22 * u2 + r23 * u3 + h2, r23 * u2 + r33 * u3 + h3])

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations ``q'' = R^-1 (tau - M xi - g)`` from eq. (13); ``R`` is block
        diagonal (``r12 = r13 = 0``), so a scalar and a 2x2 solve."""
        r11, r22, r23, r33, h1, h2, h3, _ = self._terms(q, qd)
        b1, b2, b3 = float(tau[0]) - h1, float(tau[1]) - h2, float(tau[2]) - h3
        det = r22 * r33 - r23 * r23
        return np.array([b1 / r11, (r33 * b2 - r23 * b3) / det, (r22 * b3 - r23 * b2) / det])


    # -- eqs. (C1)-(C6): the base's motion -----------------------------------------------------
    def links(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]]:
        """Per link: centroid position in ``base_link``, its translational and rotational
        Jacobians (3x3) and its rotation, from the arm's geometry (C6): joint 1 turns about z
        through :attr:`mount`, joints 2 and 3 about the link x axis ``x1 = (c1, s1, 0)``;
        link 2's axis ``u2 = (s1 s2, -c1 s2, c2)``, link 3's ``u23`` likewise with
        ``q2 + q3``."""
        p = self.params
        q1, q2, q3 = (float(v) for v in q)
        c1, s1 = math.cos(q1), math.sin(q1)
        z = np.array([0.0, 0.0, 1.0])
        x1 = np.array([c1, s1, 0.0])
        u2 = np.array([s1 * math.sin(q2), -c1 * math.sin(q2), math.cos(q2)])
        u23 = np.array([s1 * math.sin(q2 + q3), -c1 * math.sin(q2 + q3), math.cos(q2 + q3)])
        o1 = np.asarray(self.mount, dtype=float)
        o2 = o1 + p.L[0] * z
        o3 = o2 + p.L[1] * u2
        centroids = (o1 + p.r[0] * z, o2 + p.r[1] * u2, o3 + p.r[2] * u23)
        axes = ((z, None, None), (z, x1, None), (z, x1, x1))
        origins = (o1, o2, o3)
        out = []
        for k, c in enumerate(centroids):
            Jv, Jw = np.zeros((3, 3)), np.zeros((3, 3))
            for j, a in enumerate(axes[k]):
                if a is not None:
                    Jv[:, j] = np.cross(a, c - origins[j])
                    Jw[:, j] = a
            pitch = (0.0, q2, q2 + q3)[k]
            Rz = np.array([[c1, -s1, 0.0], [s1, c1, 0.0], [0.0, 0.0, 1.0]])
            cp, sp = math.cos(pitch), math.sin(pitch)
            Rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
            out.append((c, Jv, Jw, Rz @ Rx))
        return out

    def coupling(self, q: np.ndarray, qd: np.ndarray, base: BaseMotion) -> np.ndarray:
        """The coupling torque ``tau_c`` (C2) of the base's motion on the arm, in closed
        form: ``sum_k Jv_k^T F_k + Jw_k^T N_k`` over the links (C4, C5, C6)."""
        if base.still:
            return np.zeros(3)
        p, dq = self.params, np.asarray(qd, dtype=float)
        tau = np.zeros(3)
        for k, (c, Jv, Jw, Rk) in enumerate(self.links(q)):
            inertia = Rk @ np.diag([p.Ix[k], p.Iy[k], p.Iz[k]]) @ Rk.T
            force, moment = link_loads(base, c, Jv @ dq, Jw @ dq, p.m[k], inertia)
            tau += Jv.T @ force + Jw.T @ moment
        return tau


def xi(qd: np.ndarray) -> np.ndarray:
    """Velocity products ``xi = [q1'^2, q1'q2', q1'q3', q2'^2, q2'q3', q3'^2]`` (eq. 13)."""
    a, b, c = qd
    return np.array([a * a, a * b, a * c, b * b, b * c, c * c])
