"""Platform laws: eq. (12) exactly, the xe = 0 singularity, and convergence on a grid."""

import itertools
import math

import numpy as np
import pytest

from smc_core.metrics import total_variation_rate
from smc_platform_controller.laws import LAWS, make_law
from smc_platform_controller.reference import FigureEight, make_reference, sample_many
from smc_platform_controller.rollout import convergence_time, simulate

#: The bounds these law tests were written for: the unicycle of the paper's study, not the
#: simulated robot whose tighter bounds are the nodes' defaults.
WIDE = {"v_max": 2.0, "omega_max": 4.0, "lat_accel_max": 0.0}


def wide(name, limits=None, **params):
    """``make_law`` with :data:`WIDE` under the given limits."""
    return make_law(name, {**WIDE, **(limits or {})}, **params)


GRID = np.array(list(itertools.product([-2.0, -1.0, 0.0, 1.0, 2.0], [-2.0, -1.0, 0.0, 1.0, 2.0],
                                       [-3.0, -1.5, 0.0, 1.5, 3.0])))


@pytest.mark.parametrize("seed", range(20))
def test_paper_law_equals_eq12_where_defined(seed):
    rng = np.random.default_rng(seed)
    xe, ye, the = rng.uniform(0.1, 2) * rng.choice([-1, 1]), rng.uniform(-2, 2), rng.uniform(-3, 3)
    v_r, omega_r = rng.uniform(0.2, 1.5), rng.uniform(-1, 1)
    law = wide("paper", {"v_max": 100.0, "omega_max": 1000.0})
    out = law.compute(xe, ye, the, v_r, omega_r)
    v = v_r * math.cos(the) + 8.0 * xe + (ye / xe) * v_r * math.sin(the)
    omega = omega_r + 8.0 * math.copysign(1.0, the)
    assert float(out.v) == pytest.approx(v, rel=1e-12)
    assert float(out.omega) == pytest.approx(omega, rel=1e-12)
    assert not out.singular


@pytest.mark.parametrize("ye,the", [(1.0, 0.5), (-2.0, -3.0), (0.0, 0.0), (1e-3, 1.0)])
def test_paper_law_flagged_finite_and_bounded_at_xe_zero(ye, the):
    law = wide("paper")
    out = law.compute(0.0, ye, the, 1.0, 1.0)
    assert bool(out.singular)
    assert math.isfinite(float(out.v)) and math.isfinite(float(out.omega))
    assert abs(float(out.v)) <= law.limits["v_max"]
    assert abs(float(out.omega)) <= law.limits["omega_max"]
    # The undefined ye/xe term is left out; the rest of eq. (12) is kept.
    assert float(out.v_raw) == pytest.approx(math.cos(the))


def test_paper_law_near_zero_xe_is_saturated_not_infinite():
    out = wide("paper").compute(1e-7, 1.0, 1.0, 1.0, 1.0)
    assert float(out.v) == 2.0 and bool(out.sat_v) and not bool(out.singular)


@pytest.mark.parametrize("reference", ["circle", "line", "figure_eight"])
@pytest.mark.parametrize("law", ["smc", "kanayama"])
def test_improved_laws_converge_from_every_grid_error_within_8s(reference, law):
    run = simulate(wide(law), make_reference(reference, 0.0, -1.0, 0.0), GRID,
                   duration=8.0, dt=1e-3)
    t_conv = convergence_time(run)
    assert not np.isnan(t_conv).any(), GRID[np.isnan(t_conv)]
    assert t_conv.max() < 8.0
    assert np.all(np.abs(run.v) <= 2.0) and np.all(np.abs(run.omega) <= 4.0)
    assert np.all(np.isfinite(run.v)) and np.all(np.isfinite(run.omega))


def test_paper_law_does_not_converge_on_the_grid():
    run = simulate(wide("paper"), make_reference("circle", 0.0, -1.0, 0.0), GRID,
                   duration=8.0, dt=1e-3)
    assert np.isnan(convergence_time(run)).all()


@pytest.mark.parametrize("e0", [(1.0, 0.0, 1.0), (-0.5, 1.0, -0.5), (2.0, -2.0, 3.0)])
def test_smc_chatters_at_least_10x_less_than_paper(e0):
    ref = make_reference("circle", 0.0, -1.0, 0.0)
    tv = {}
    for law in ("paper", "smc"):
        run = simulate(wide(law), ref, e0, duration=10.0, dt=1e-3)
        tv[law] = float(total_variation_rate(run.t, run.omega[:, 0]))
    assert tv["smc"] * 10.0 <= tv["paper"]


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_saturates_and_reports(name):
    law = wide(name, {"v_max": 0.5, "omega_max": 0.5})
    out = law.compute(np.array([2.0, -2.0]), np.array([2.0, 1.0]), np.array([1.0, -3.0]),
                      1.0, 1.0)
    assert np.all(np.abs(out.v) <= 0.5) and np.all(np.abs(out.omega) <= 0.5)
    assert np.all(out.sat_v | out.sat_omega)


def test_acceleration_limits():
    law = wide("kanayama", {"a_max": 1.0, "alpha_max": 2.0})
    law.compute(0.0, 0.0, 0.0, 0.0, 0.0, dt=0.01)
    out = law.compute(2.0, 1.0, 1.0, 1.0, 1.0, dt=0.01)
    assert abs(float(out.v)) == pytest.approx(0.01) and bool(out.sat_v)
    assert abs(float(out.omega)) == pytest.approx(0.02) and bool(out.sat_omega)


def test_a_parameter_change_continues_within_the_rate_limits():
    limits = {"a_max": 2.0, "alpha_max": 5.0, "v_max": 10.0, "omega_max": 20.0}
    old = wide("kanayama", limits)
    for _ in range(200):   # settle at the commanded speed
        prev = old.compute(0.5, 0.2, 0.1, 1.0, 1.0, dt=0.01)
    new = wide("smc", limits, Q1=5.0)
    new.continue_from(old)
    out = new.compute(0.5, 0.2, 0.1, 1.0, 1.0, dt=0.01)
    assert abs(float(out.v - prev.v)) <= 0.02 + 1e-12
    assert abs(float(out.omega - prev.omega)) <= 0.05 + 1e-12
    assert float(out.v_raw) != pytest.approx(float(prev.v), abs=0.1)   # a real jump asked
    fresh = wide("smc", limits, Q1=5.0).compute(0.5, 0.2, 0.1, 1.0, 1.0, dt=0.01)
    assert abs(float(fresh.v - prev.v)) > 0.02   # what happened without continue_from


def test_a_lowered_speed_limit_holds_at_once_despite_the_rate_limit():
    old = wide("kanayama", {"a_max": 1.0})
    for _ in range(300):
        old.compute(1.0, 0.0, 0.0, 1.5, 0.0, dt=0.01)
    new = wide("kanayama", {"a_max": 1.0, "v_max": 0.2})
    new.continue_from(old)
    out = new.compute(1.0, 0.0, 0.0, 1.5, 0.0, dt=0.01)
    assert float(out.v) == pytest.approx(0.2) and bool(out.sat_v)


def test_lateral_acceleration_limit():
    law = wide("kanayama", {"lat_accel_max": 2.0})
    out = law.compute(0.5, 2.0, 1.0, 1.0, 1.0)
    assert abs(float(out.v) * float(out.omega)) <= 2.0 + 1e-12 and bool(out.sat_omega)
    free = wide("kanayama").compute(0.5, 2.0, 1.0, 1.0, 1.0)
    assert abs(float(free.v) * float(free.omega)) > 2.0


def test_invalid_parameters_rejected():
    with pytest.raises(ValueError, match="k1"):
        wide("paper", k1=-1.0)
    with pytest.raises(ValueError, match="no parameter"):
        wide("smc", k1=1.0)
    with pytest.raises(ValueError, match="v_max"):
        wide("smc", {"v_max": float("nan")})


def test_figure_eight_feed_forward_is_consistent():
    ref = FigureEight(a=2.0, w=0.5)
    t = np.linspace(0.0, 12.0, 12001)
    s = sample_many(ref, t)
    dt = t[1] - t[0]
    vx, vy = np.gradient(s[:, 0], dt), np.gradient(s[:, 1], dt)
    np.testing.assert_allclose(np.hypot(vx, vy)[5:-5], s[5:-5, 3], atol=1e-4)
    dth = np.gradient(np.unwrap(s[:, 2]), dt)
    np.testing.assert_allclose(dth[5:-5], s[5:-5, 4], atol=1e-3)
    np.testing.assert_allclose(np.gradient(s[:, 3], dt)[5:-5], s[5:-5, 5], atol=1e-3)
    assert s[0, 2] == pytest.approx(math.pi / 4)
