"""Property tests: every platform law gives finite commands within the limits for any finite
error and reference, including xe = 0 exactly."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_platform_controller.laws import LAWS, make_law

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
maybe_zero = st.one_of(st.just(0.0), st.just(-0.0), st.floats(-1e-12, 1e-12), finite)


@st.composite
def law_and_limits(draw):
    name = draw(st.sampled_from(list(LAWS)))
    limits = {"v_max": draw(st.floats(0.0, 100.0)), "omega_max": draw(st.floats(0.0, 1000.0)),
              "a_max": draw(st.sampled_from([0.0, 0.5, 10.0])),
              "alpha_max": draw(st.sampled_from([0.0, 1.0, 50.0])),
              "lat_accel_max": draw(st.sampled_from([0.0, 0.1, 3.0]))}
    return make_law(name, limits), limits


@settings(max_examples=500, deadline=None)
@given(law_and_limits(), maybe_zero, finite, st.floats(-np.pi, np.pi), finite, finite, finite,
       st.floats(0.0, 0.1))
def test_every_platform_law_is_finite_and_within_limits(ll, xe, ye, the, v_r, w_r, v_dot, dt):
    law, lim = ll
    for _ in range(2):
        out = law.compute(xe, ye, the, v_r, w_r, v_dot, dt)
        v, w = float(out.v), float(out.omega)
        assert np.isfinite(v) and np.isfinite(w)
        assert abs(v) <= lim["v_max"] and abs(w) <= lim["omega_max"] + 1e-12
        if lim["lat_accel_max"] > 0:
            assert abs(v * w) <= lim["lat_accel_max"] * (1 + 1e-9) + 1e-12
        assert all(np.all(np.isfinite(s)) for s in out.s)
