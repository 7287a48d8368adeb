"""The arm model built from Table 1 against every printed coefficient of eqs. (18)-(30)."""

import math

import numpy as np
import pytest
from arm_printed import printed

from smc_arm_controller.model import TABLE1, ArmModel, xi

RNG = np.random.default_rng(7)
QS = [RNG.uniform(-math.pi, math.pi, 3) for _ in range(50)]


@pytest.mark.parametrize("q", QS)
def test_model_equals_printed_coefficients(q):
    model = ArmModel(TABLE1)
    R, M, g = printed(q)
    np.testing.assert_allclose(model.R(q), R, atol=1e-12)
    np.testing.assert_allclose(model.M(q), M, atol=1e-12)
    np.testing.assert_allclose(model.g(q), g, atol=1e-12)


def test_printed_m25_is_a_typo():
    q = np.array([0.0, 0.3, 1.0])
    assert ArmModel().M(q)[1, 4] == pytest.approx(-0.4 * math.sin(1.0))
    assert ArmModel().M(q)[1, 4] != pytest.approx(-0.2 * math.sin(1.0))


def test_model_constants_come_from_table1_not_from_the_print():
    heavier = ArmModel(TABLE1.with_payload(1.0))
    q = np.array([0.0, 0.5, 0.5])
    assert heavier.R(q)[2, 2] > ArmModel().R(q)[2, 2]
    # Payload at the tip of link 3: r33 grows by m L3^2, g3 by m g L3 s23.
    assert heavier.R(q)[2, 2] - 0.2 == pytest.approx(1.0 * 0.3**2)
    assert heavier.g(q)[2] - ArmModel().g(q)[2] == pytest.approx(-1.0 * 9.8 * 0.3 * math.sin(1.0))


@pytest.mark.parametrize("q", QS[:20])
def test_R_symmetric_positive_definite(q):
    R = ArmModel().R(q)
    np.testing.assert_allclose(R, R.T)
    assert np.linalg.eigvalsh(R).min() > 0.05


@pytest.mark.parametrize("q", QS[:20])
def test_dRdt_minus_2C_is_skew_symmetric(q):
    model = ArmModel()
    qd = RNG.normal(size=3)
    dRdt = np.einsum("kij,k->ij", model.dR(q), qd)
    N = dRdt - 2.0 * model.C(q, qd)
    np.testing.assert_allclose(N, -N.T, atol=1e-12)
    assert np.abs(N).max() > 1e-6 or abs(math.sin(q[2])) < 1e-3  # not trivially zero
    # C q' reproduces M xi (eq. 15/17).
    np.testing.assert_allclose(model.C(q, qd) @ qd, model.M(q) @ xi(qd), atol=1e-12)


def test_dR_matches_finite_differences():
    model = ArmModel()
    q = np.array([0.3, -0.7, 1.1])
    h = 1e-6
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = h
        fd = (model.R(q + dq) - model.R(q - dq)) / (2 * h)
        np.testing.assert_allclose(model.dR(q)[k], fd, atol=1e-8)


def test_forward_dynamics_inverts_eq13():
    model = ArmModel()
    q, qd, tau = np.array([0.2, 0.4, -0.3]), np.array([1.0, -0.5, 2.0]), np.array([3.0, -1, 4])
    qdd = model.forward_dynamics(q, qd, tau)
    np.testing.assert_allclose(model.R(q) @ qdd + model.M(q) @ xi(qd) + model.g(q), tau)


@pytest.mark.parametrize("params", [TABLE1, TABLE1.with_payload(3.0).with_inertia_scale(1.3)])
def test_scalar_control_path_equals_the_matrix_model(params):
    """inverse_dynamics/forward_dynamics (scalar arithmetic, the control-rate path) agree with
    R, M xi and g (the reference built from the Christoffel symbols) on random states."""
    model = ArmModel(params)
    rng = np.random.default_rng(11)
    for _ in range(200):
        q, qd, qdd = (rng.uniform(-4, 4, 3) for _ in range(3))
        ref = model.R(q) @ qdd + model.M(q) @ xi(qd) + model.g(q)
        np.testing.assert_allclose(model.inverse_dynamics(q, qd, qdd), ref, rtol=1e-12,
                                   atol=1e-10)
        np.testing.assert_allclose(model.forward_dynamics(q, qd, ref), qdd, rtol=1e-9,
                                   atol=1e-9)
        np.testing.assert_allclose(model.C(q, qd) @ qd, model.M(q) @ xi(qd), atol=1e-10)


def test_energy_is_conserved_without_torque():
    """Free motion (tau = 0): kinetic + potential energy stays constant (validates M and g)."""
    from smc_arm_controller.laws import ArmLaw
    from smc_arm_controller.reference import Setpoint
    from smc_arm_controller.rollout import simulate

    class Zero(ArmLaw):
        name = "zero"

        def raw(self, q, dq, e, e_dot, ddq_d, dt):
            return np.zeros(3), np.zeros(3)

    model = ArmModel()
    run = simulate(Zero(model, [1e9] * 3), Setpoint([0, 0, 0]), q0=(0.0, 0.3, 0.2),
                   dq0=(1.0, 0.0, 0.5), duration=1.0, dt=1e-4, control_dt=1e-3)
    p = TABLE1

    def energy(q, dq):
        V = p.gravity * (p.m[1] * p.r[1] * math.cos(q[1])
                         + p.m[2] * (p.L[1] * math.cos(q[1]) + p.r[2] * math.cos(q[1] + q[2])))
        return 0.5 * dq @ model.R(q) @ dq + V

    E = [energy(q, dq) for q, dq in zip(run.q, run.dq, strict=True)]
    assert max(E) - min(E) < 1e-6 * max(1.0, abs(E[0]))
