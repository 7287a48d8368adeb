"""Arm laws: the paper's law term by term, convergence and robustness of the improved laws."""

import math

import numpy as np
import pytest
from arm_printed import printed

from smc_arm_controller.laws import ETA_PLUS_PAPER, LAWS, make_law
from smc_arm_controller.model import ArmModel
from smc_arm_controller.reference import PaperReference
from smc_arm_controller.rollout import Plant, simulate
from smc_core import metrics
from smc_core.functions import sig, switching

RNG = np.random.default_rng(11)


@pytest.mark.parametrize("seed", range(25))
def test_paper_law_matches_eqs_31_to_38_term_by_term(seed):
    rng = np.random.default_rng(seed)
    q, dq = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
    q_d, dq_d, ddq_d = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
    out = make_law("paper").compute(q, dq, q_d, dq_d, ddq_d)
    R, _, g = printed(q)
    C = np.diag([15.0, 15.0, 15.0])
    e, de = q - q_d, dq - dq_d
    s = de + C @ e                                                        # (33)
    xi_v = [dq[0]**2, dq[0]*dq[1], dq[0]*dq[2], dq[1]**2, dq[1]*dq[2], dq[2]**2]
    eta_p = np.array(ETA_PLUS_PAPER).reshape(3, 6)                       # (37)
    eta = np.zeros((3, 6))
    for i in range(3):
        for j in range(6):
            if xi_v[j] * s[i] < 0:
                eta[i, j] = eta_p[i, j]                                   # (34): gamma+
            elif xi_v[j] * s[i] > 0:
                eta[i, j] = -eta_p[i, j]                                  # (38): gamma- = -gamma+
    tau = g + R @ (ddq_d - C @ de + eta @ np.array(xi_v))                 # (31)
    np.testing.assert_allclose(out.s, s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.tau_raw, tau, rtol=1e-10, atol=1e-10)


def test_paper_law_stalls_where_the_improved_laws_converge():
    run = simulate(make_law("paper"), PaperReference(), duration=2.0, dt=1e-3)
    assert np.abs(run.e[-1]).max() > 0.05  # the weakness named in docs/paper.md


def _max_error_after(run, t_from):
    return float(np.abs(run.e[run.t >= t_from]).max())


@pytest.mark.parametrize("law,params", [
    ("ntsm", {}),
    ("linear", {}),
    ("linear", {"reaching": "sat"}),
])
def test_improved_laws_converge_within_2s_nominal(law, params):
    run = simulate(make_law(law, **params), PaperReference(), duration=3.0, dt=1e-3)
    assert np.all(np.isfinite(run.tau))
    assert _max_error_after(run, 2.0) < 1e-3
    assert metrics.time_to_below(run.t, run.e, 1e-3) < 2.0


@pytest.mark.parametrize("law,params", [("ntsm", {}), ("linear", {}),
                                        ("linear", {"reaching": "sat"})])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_improved_laws_robust_to_payload_and_disturbance(law, params, sign):
    plant = Plant(payload=2.0, disturbance=sign * 2.0)
    run = simulate(make_law(law, **params), PaperReference(), plant, duration=5.0, dt=1e-3)
    assert _max_error_after(run, 2.0) < 1e-2


def test_ntsm_reaches_surface_in_finite_time_and_is_nan_free_through_zero_velocity_error():
    law = make_law("ntsm")
    run = simulate(law, PaperReference(), duration=3.0, dt=1e-3)
    assert np.all(np.isfinite(run.s)) and np.all(np.isfinite(run.tau))
    # Reached in finite time: from t_reach on, every |s_i| stays inside the boundary layer.
    t_reach = metrics.time_to_below(run.t, run.s, law.phi * 1.0001)
    assert t_reach < 0.5
    # The error then reaches 1e-3 soon after (finite-time convergence on the surface).
    assert metrics.time_to_below(run.t, run.e, 1e-3) < t_reach + 1.0
    # The run went through e' = 0 crossings on every joint.
    e_dot = run.dq - np.array([PaperReference().sample(t)[1] for t in run.t])
    assert all(np.any(np.diff(np.sign(e_dot[:, j])) != 0) for j in range(3))
    # Exactly e' = 0 (rest, on the reference) gives finite output and s = e.
    out = law.compute(np.array([0.1, 0.2, 0.3]), np.zeros(3), np.zeros(3), np.zeros(3),
                      np.zeros(3))
    np.testing.assert_allclose(out.s, [0.1, 0.2, 0.3])
    assert np.all(np.isfinite(out.tau)) and np.all(out.tau != 0)


def _ntsm_by_arrays(law, e: np.ndarray, e_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NTSM's surface and reaching acceleration as the class docstring writes them, on
    arrays (the shared ``sig`` and ``switching`` on their array paths)."""
    s = e + sig(e_dot, law.pq) / law.beta
    return s, (-law.beta / law.pq * sig(e_dot, 2.0 - law.pq) - law.K * switching(s, law.phi)
               - law.Ks * s)


@pytest.mark.parametrize("params", [{}, {"phi": 0.0}, {"p": 7, "q": 5, "phi": 0.3},
                                    {"beta": [5.0, 10.0, 20.0], "K": [30.0, 60.0, 90.0]}])
def test_ntsm_step_in_floats_is_the_array_formula_bit_for_bit(params):
    """The control rate computes NTSM joint by joint in plain floats (its two powers on
    arrays): the same bits as the formulas on arrays, on any CPU, for errors from 1e-14 to
    1e3, exact zeros (either sign) and beyond what a power holds (inf)."""
    law = make_law("ntsm", **params)
    rng = np.random.default_rng(3)
    with np.errstate(over="ignore"):
        for _ in range(2000):
            e, e_dot = (rng.normal(0.0, 1.0, 3) * 10.0 ** rng.integers(-14, 4, 3)
                        for _ in range(2))
            e_dot[rng.random(3) < 0.2] = 0.0
            e[rng.random(3) < 0.1] = -0.0
            s, dde = law.reaching(e, e_dot)
            s_a, dde_a = _ntsm_by_arrays(law, e, e_dot)
            assert np.array(s).tobytes() == s_a.tobytes()
            assert np.array(dde).tobytes() == dde_a.tobytes()
        # One value for every joint broadcasts, as on arrays (a reference of one value).
        q, dq = rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3)
        one, each = (make_law("ntsm", **params).compute(q, dq, [0.2] * k, [0.1] * k, [0.5] * k)
                     for k in (1, 3))
        assert one.tau.tobytes() == each.tau.tobytes() and one.s.tobytes() == each.s.tobytes()
        huge = np.array([1e200, -1e250, 0.0])
        assert np.array(law.reaching(huge, huge)[1]).tobytes() == \
            _ntsm_by_arrays(law, huge, huge)[1].tobytes()


def test_ntsm_rejects_invalid_exponents():
    with pytest.raises(ValueError, match="odd"):
        make_law("ntsm", p=4)
    with pytest.raises(ValueError, match="1 < p/q < 2"):
        make_law("ntsm", p=7, q=3)
    with pytest.raises(ValueError, match="no parameter"):
        make_law("ntsm", gamma=1.0)
    with pytest.raises(ValueError, match="unknown arm law"):
        make_law("fuzzy")


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_clamps_torque_and_reports_it(name):
    law = make_law(name, torque_limits=[5.0, 5.0, 5.0])
    out = law.compute(np.array([2.0, 1.5, -1.0]), np.array([3.0, -2.0, 1.0]), np.zeros(3),
                      np.zeros(3), np.zeros(3))
    assert np.all(np.abs(out.tau) <= 5.0)
    assert out.saturated.any()
    np.testing.assert_array_equal(out.saturated, np.abs(out.tau_raw) > 5.0)


def test_ctc_baseline_converges():
    run = simulate(make_law("ctc"), PaperReference(), duration=2.0, dt=1e-3)
    assert _max_error_after(run, 1.5) < 1e-3


def test_super_twisting_state_resets():
    law = make_law("linear")
    law.compute(np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), dt=0.01)
    assert np.any(law.w != 0)
    law.reset()
    assert np.all(law.w == 0)


def test_a_gain_change_keeps_the_super_twisting_integrator():
    old = make_law("linear")
    args = (np.array([0.5, -0.3, 0.2]), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    for _ in range(50):
        before = old.compute(*args, dt=1e-3)
    new = make_law("linear", k1=[31.0, 31.0, 31.0])
    new.continue_from(old)
    np.testing.assert_array_equal(new.w, old.w)
    after = new.compute(*args, dt=1e-3)
    # The carried integrator is in the torque: it differs from a fresh law's by R(q) w.
    fresh = make_law("linear", k1=[31.0, 31.0, 31.0]).compute(*args, dt=1e-3)
    np.testing.assert_allclose(after.tau - fresh.tau, old.model.R(args[0]) @ old.w, atol=1e-9)
    # ... and the step at the change is the k1 change's alone, well below a fresh start's.
    assert np.abs(after.tau - before.tau).max() < 0.5 * np.abs(fresh.tau - before.tau).max()
    # Another law starts with its own (empty) state.
    ntsm = make_law("ntsm")
    ntsm.continue_from(old)


def test_model_mismatch_changes_the_plant_not_the_controller():
    plant = Plant(payload=2.0, inertia_scale=1.3)
    q = np.array([0.0, 0.5, 0.5])
    assert plant.model.R(q)[1, 1] > ArmModel().R(q)[1, 1]
    assert math.isclose(make_law("ntsm").model.R(q)[1, 1], ArmModel().R(q)[1, 1])


@pytest.mark.slow
def test_on_a_moving_base_the_feedforward_gives_each_model_based_law_its_fixed_base_run():
    """The base on the paper's circle (v = omega = 1) and accelerating (offline plant with the
    coupling of eq. C2), 3 s: without the feed-forward ctc does not converge (1e-2 rad) and
    ntsm ends near 1e-3; with it each ends as on a fixed base (measured: within 20 %), and
    the paper's law, which takes no feed-forward, is the same run either way."""
    from smc_arm_controller.laws import make_law
    from smc_arm_controller.reference import PaperReference
    from smc_arm_controller.rollout import BaseProfile, Plant, simulate

    moving = Plant(base=BaseProfile(v=1.0, omega=1.0, a=0.2, alpha=0.1))

    def final(name: str, plant: Plant, ff: bool = True, duration: float = 3.0) -> float:
        run = simulate(make_law(name), PaperReference(), plant, duration=duration, dt=1e-3,
                       feedforward=ff)
        return float(np.abs(run.e[-1]).max())

    for name in ("ntsm", "ctc"):
        on, off, fixed = final(name, moving), final(name, moving, False), final(name, Plant())
        print(name, on, off, fixed)
        assert on < 2.0 * fixed and off > 10.0 * on, name
    assert final("ctc", moving, False) > 1e-3
    assert final("paper", moving, True, 0.5) == final("paper", moving, False, 0.5)
