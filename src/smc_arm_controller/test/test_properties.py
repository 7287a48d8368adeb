"""Property tests: for every arm law, any finite state and any valid parameters give a finite
torque within the limits (and NaN-free diagnostics)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_arm_controller.laws import LAWS, make_law

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
vec3 = st.lists(finite, min_size=3, max_size=3).map(np.array)
limit = st.floats(min_value=0.0, max_value=1e4)
gain = st.floats(min_value=0.0, max_value=1e4)
odd = st.sampled_from([1, 3, 5, 7, 9, 11])


@st.composite
def law_and_params(draw):
    name = draw(st.sampled_from(list(LAWS)))
    params = {}
    if name == "ntsm":
        q = draw(st.sampled_from([3, 5, 7]))
        p = draw(st.sampled_from([p for p in (5, 7, 9, 11, 13) if 1 < p / q < 2]))
        params = {"p": p, "q": q, "beta": [draw(st.floats(1e-3, 1e3))] * 3,
                  "K": [draw(gain)] * 3, "Ks": [draw(gain)] * 3,
                  "phi": draw(st.floats(0.0, 10.0))}
    elif name == "linear":
        params = {"reaching": draw(st.sampled_from(["sat", "super_twisting"])),
                  "C": [draw(gain)] * 3, "K": [draw(gain)] * 3, "k1": [draw(gain)] * 3,
                  "k2": [draw(gain)] * 3, "phi": draw(st.floats(0.0, 10.0))}
    elif name == "ctc":
        params = {"kp": [draw(gain)] * 3, "kd": [draw(st.floats(1e-6, 1e4))] * 3}
    elif name == "paper":
        params = {"C": [draw(gain)] * 3}
    limits = [draw(limit) for _ in range(3)]
    return make_law(name, torque_limits=limits, **params), np.array(limits)


@settings(max_examples=400, deadline=None)
@given(law_and_params(), vec3, vec3, vec3, vec3, vec3, st.floats(0.0, 0.1))
def test_every_arm_law_is_finite_and_within_limits(lp, q, dq, q_d, dq_d, ddq_d, dt):
    law, limits = lp
    for _ in range(2):  # twice: stateful laws (super-twisting) too
        out = law.compute(q, dq, q_d, dq_d, ddq_d, dt)
        assert np.all(np.isfinite(out.tau))
        assert np.all(np.abs(out.tau) <= limits)
        assert np.all(np.isfinite(out.s))
