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

from smc_arm_controller.coupling import BaseMotion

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
    #: Why :meth:`coupling` is not available: it always is.
    no_coupling: str = field(default="", init=False)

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
    def links(self, q) -> list[tuple[Vec, tuple[Vec, Vec, Vec], tuple[Vec, Vec, Vec], Vec]]:
        """Per link: its centroid in ``base_link``, the columns of its translational and
        rotational Jacobians and the link frame's x, y, z axes, from the arm's geometry (C6):
        joint 1 turns about z through :attr:`mount`, joints 2 and 3 about the link x axis
        ``x1 = (c1, s1, 0)``; link 2's axis ``u2 = (s1 s2, -c1 s2, c2)``, link 3's ``u23``
        likewise with ``q2 + q3``. Plain floats: the control rate's arithmetic."""
        p = self.params
        q1, q2, q3 = float(q[0]), float(q[1]), float(q[2])
        c1, s1 = math.cos(q1), math.sin(q1)
        c2, s2 = math.cos(q2), math.sin(q2)
        c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
        z, x1, zero = (0.0, 0.0, 1.0), (c1, s1, 0.0), (0.0, 0.0, 0.0)
        u2, u23 = (s1 * s2, -c1 * s2, c2), (s1 * s23, -c1 * s23, c23)
        o1 = tuple(float(v) for v in self.mount)
        o2 = (o1[0], o1[1], o1[2] + p.L[0])
        o3 = _add(o2, _scale(p.L[1], u2))
        c_1 = (o1[0], o1[1], o1[2] + p.r[0])
        c_2 = _add(o2, _scale(p.r[1], u2))
        c_3 = _add(o3, _scale(p.r[2], u23))
        y2, y23 = _cross(u2, x1), _cross(u23, x1)   # the link frames' y axes: z x x = y
        return [
            (c_1, (zero, zero, zero), (z, zero, zero), (x1, _cross(z, x1), z)),
            (c_2, (_cross(z, _sub(c_2, o1)), _cross(x1, _sub(c_2, o2)), zero),
             (z, x1, zero), (x1, y2, u2)),
            (c_3, (_cross(z, _sub(c_3, o1)), _cross(x1, _sub(c_3, o2)),
                   _cross(x1, _sub(c_3, o3))), (z, x1, x1), (x1, y23, u23)),
        ]

    def coupling(self, q: np.ndarray, qd: np.ndarray, base: BaseMotion) -> np.ndarray:
        """The coupling torque ``tau_c`` (C2) of the base's motion on the arm, in closed
        form: ``sum_k Jv_k^T F_k + Jw_k^T N_k`` over the links (C4, C5, C6)."""
        if base.still:
            return np.zeros(3)
        p = self.params
        d = (float(qd[0]), float(qd[1]), float(qd[2]))
        w, al = base.omega, base.alpha
        aO = base.origin_acceleration()
        tau = [0.0, 0.0, 0.0]
        for k, (c, Jv, Jw, axes) in enumerate(self.links(q)):
            dp = _combine(Jv, d)
            wr = _combine(Jw, d)
            # F (C4): its z component is 0, so only x and y of Jv's columns count.
            fx = p.m[k] * (aO[0] - al * c[1] - w * w * c[0] - 2.0 * w * dp[1])
            fy = p.m[k] * (aO[1] + al * c[0] - w * w * c[1] + 2.0 * w * dp[0])
            inertia = (p.Ix[k], p.Iy[k], p.Iz[k])
            Om, dOm = (0.0, 0.0, w), (0.0, 0.0, al)
            I_Om, I_w = _inertia(axes, inertia, Om), _inertia(axes, inertia, wr)
            n = _add(_add(_inertia(axes, inertia, _add(dOm, _cross(Om, wr))),
                          _cross(Om, I_Om)), _add(_cross(Om, I_w), _cross(wr, I_Om)))
            for j in range(3):
                tau[j] += (Jv[j][0] * fx + Jv[j][1] * fy + Jw[j][0] * n[0] + Jw[j][1] * n[1]
                           + Jw[j][2] * n[2])
        return np.array(tau)


Vec = tuple[float, float, float]


def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale(k: float, a: Vec) -> Vec:
    return (k * a[0], k * a[1], k * a[2])


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _combine(columns: tuple[Vec, Vec, Vec], d: Vec) -> Vec:
    """``J d`` for the Jacobian's three columns."""
    a, b, c = columns
    return (a[0] * d[0] + b[0] * d[1] + c[0] * d[2], a[1] * d[0] + b[1] * d[1] + c[1] * d[2],
            a[2] * d[0] + b[2] * d[1] + c[2] * d[2])


def _inertia(axes: tuple[Vec, Vec, Vec], diag: Vec, v: Vec) -> Vec:
    """``R diag(Ix, Iy, Iz) R^T v`` for the link frame's axes (the columns of ``R``)."""
    x, y, z = axes
    kx = diag[0] * (x[0] * v[0] + x[1] * v[1] + x[2] * v[2])
    ky = diag[1] * (y[0] * v[0] + y[1] * v[1] + y[2] * v[2])
    kz = diag[2] * (z[0] * v[0] + z[1] * v[1] + z[2] * v[2])
    return (kx * x[0] + ky * y[0] + kz * z[0], kx * x[1] + ky * y[1] + kz * z[1],
            kx * x[2] + ky * y[2] + kz * z[2])


def xi(qd: np.ndarray) -> np.ndarray:
    """Velocity products ``xi = [q1'^2, q1'q2', q1'q3', q2'^2, q2'q3', q3'^2]`` (eq. 13)."""
    a, b, c = qd
    return np.array([a * a, a * b, a * c, b * b, b * c, c * c])
