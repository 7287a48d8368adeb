"""The bounded return to the reference after a gap (eqs. R1-R2)."""

import math

import numpy as np
import pytest

from smc_arm_controller.reference import REFERENCES
from smc_arm_controller.rejoin import F2_MAX, G2_MAX, Rejoin, blend_duration


def _paper():
    return REFERENCES["paper"](np.zeros(3), {})


def test_the_bounds_constants_are_the_polynomials_extremes():
    s = np.linspace(0.0, 1.0, 200001)
    assert np.abs(-60 * s + 180 * s**2 - 120 * s**3).max() == pytest.approx(G2_MAX, rel=1e-9)
    assert F2_MAX == pytest.approx(np.abs(-36 * s + 96 * s**2 - 60 * s**3).max(), rel=1e-9)


def _blend(h0, v0, acceleration, t0=2.0, dt=1e-3):
    """Samples of the blend after a gap at ``t0`` on the paper reference: t and the
    tracked reference (q, dq, ddq), and the reference itself."""
    ref, r = _paper(), Rejoin(gap=0.1, acceleration=acceleration)
    d0 = ref.sample(t0)
    q, dq = d0[0] + h0, d0[1] + v0
    out = [r.apply(t0, 2.0, q, dq, d0)]
    ts = [t0]
    t = t0
    while r.active:
        t += dt
        ts.append(t)
        out.append(r.apply(t, dt, q, dq, ref.sample(t)))
    return np.array(ts), [np.array([o[k] for o in out]) for k in range(3)], ref, r


@pytest.mark.parametrize("h0, v0", [
    ([0.8, -0.3, 1.5], [0.0, 0.0, 0.0]),
    ([0.0, 0.0, 0.0], [-1.0, 0.5, 2.0]),
    ([-0.5, 0.2, 0.9], [1.0, 0.0, -2.5]),
])
def test_the_blend_starts_at_the_arm_and_rejoins_the_reference_within_its_acceleration(h0, v0):
    h0, v0 = np.array(h0), np.array(v0)
    t, (q_r, dq_r, ddq_r), ref, r = _blend(h0, v0, acceleration=2.0)
    d0 = ref.sample(t[0])
    # R1 at the start: the error the law sees is zero, in position and velocity
    np.testing.assert_allclose(q_r[0], d0[0] + h0, atol=1e-15)
    np.testing.assert_allclose(dq_r[0], d0[1] + v0, atol=1e-15)
    # ... and the offset's acceleration is within the bound (R2), which is nearly reached
    offset_acc = ddq_r - np.array([ref.sample(tk)[2] for tk in t])
    peak = np.abs(offset_acc).max()
    assert peak <= 2.0 + 1e-9 and peak > 0.6 * 2.0
    # velocity and position continuous: differences match the derivatives
    np.testing.assert_allclose(np.diff(q_r, axis=0) / 1e-3, 0.5 * (dq_r[1:] + dq_r[:-1]),
                               atol=2e-3)
    # done at T: the reference itself again, continuously
    assert t[-1] - t[0] == pytest.approx(r.T, abs=1.1e-3)
    after = ref.sample(t[-1])
    np.testing.assert_allclose(q_r[-1], after[0], atol=1e-12)
    np.testing.assert_allclose(q_r[-2], ref.sample(t[-2])[0], atol=1e-8)


def test_the_duration_grows_with_the_offset_and_shrinks_with_the_acceleration():
    T1 = blend_duration(np.array([0.5]), np.zeros(1), 2.0)
    assert T1 == pytest.approx(np.sqrt(G2_MAX * 0.5 / 2.0), rel=1e-12)
    assert blend_duration(np.array([2.0]), np.zeros(1), 2.0) == pytest.approx(2.0 * T1)
    assert blend_duration(np.array([0.5]), np.zeros(1), 8.0) == pytest.approx(0.5 * T1)
    # one duration for all joints: the largest
    assert blend_duration(np.array([0.5, 2.0, 0.0]), np.zeros(3), 2.0) == pytest.approx(2 * T1)
    assert blend_duration(np.zeros(2), np.zeros(2), 2.0) == 0.0


def test_no_gap_no_blend_and_a_new_reference_cancels_it():
    ref, r = _paper(), Rejoin(gap=0.1, acceleration=2.0)
    q = np.array([1.0, 1.0, 1.0])
    for k in range(50):   # 1 ms steps, far from the reference: tracked as it is
        d = ref.sample(k * 1e-3)
        assert r.apply(k * 1e-3, 1e-3, q, q, d) is d
    assert r.count == 0
    out = r.apply(0.3, 0.25, q, q, ref.sample(0.3))
    assert r.active and r.message(0.3).startswith("rejoining the reference (0.00 of")
    np.testing.assert_allclose(out[0], q, atol=1e-15)
    r.cancel()
    d = ref.sample(0.301)
    assert r.apply(0.301, 1e-3, q, q, d) is d and not r.active
    never = Rejoin(gap=0.0, acceleration=2.0)
    d = ref.sample(5.0)
    assert never.apply(5.0, 10.0, q, q, d) is d and never.count == 0


def test_a_finite_state_however_far_gives_a_finite_blend_without_overflow():
    """A fuzzed state (1e300 rad, 1e300 rad/s) far from the reference: a long blend, its
    reference finite, no floating-point overflow (numpy warned of one on each of two lines).
    And where ``-b + sqrt(b^2 + 4 a c)`` cancels (a = G2 1e-9, b = F2 1e3) the root is exact:
    that form's residual was 0.017 of c = 2, two digits kept of sixteen."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        T = blend_duration(np.array([1e300, 0.1]), np.array([0.0, 1e300]), 2.0)
        assert math.isfinite(T) and T > 1e100
        r = Rejoin(gap=0.05, acceleration=2.0)
        desired = (np.zeros(2), np.zeros(2), np.zeros(2))
        r.start(0.0, np.array([1e300, 0.1]), np.array([0.0, 1e300]), desired)
        out = r.apply(1.0, 0.001, np.zeros(2), np.zeros(2), desired)
        assert all(np.all(np.isfinite(v)) for v in out)
    # where -b + sqrt(b^2 + 4 a c) cancels: the root to 1e-12 relative
    a, b = G2_MAX * 1e-9, F2_MAX * 1e3
    x = 1.0 / blend_duration(np.array([1e-9]), np.array([1e3]), 2.0)
    assert abs(a * x * x + b * x - 2.0) < 1e-12 * 2.0
