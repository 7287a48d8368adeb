"""The shared sliding-mode functions: their definitions, and that the float fast path a node
takes gives exactly what the array path (offline batches) gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smc_core import functions as f

SPECIAL = [0.0, -0.0, 1e-300, -1e-300, 0.5, -0.5, 1.0, -1.0, 3.0, -7.5, math.pi, -math.pi,
           3 * math.pi, -3 * math.pi, 1e6, -1e6]
RANDOM = list(np.random.default_rng(4).uniform(-20, 20, 300))
VALUES = SPECIAL + RANDOM


def test_definitions():
    assert f.sgn(0.0) == 0.0 and f.sgn(-2.0) == -1.0 and f.sgn(3.0) == 1.0
    assert f.sat(0.3) == 0.3 and f.sat(5.0) == 1.0 and f.sat(-5.0) == -1.0
    assert f.switching(0.02, 0.05) == pytest.approx(0.4) and f.switching(0.02, 0.0) == 1.0
    assert f.switching(1e-300, 1e-320) == 1.0   # |s|/phi overflows to inf: saturated, finite
    assert f.sig(-8.0, 1 / 3) == pytest.approx(-2.0) and f.sig(0.0, 0.5) == 0.0
    assert f.wrap_angle(math.pi) == math.pi and f.wrap_angle(-math.pi) == math.pi
    assert f.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert f.clamp(float("nan"), 2.0) == (0.0, True)
    assert f.clamp(3.0, 2.0) == (2.0, True) and f.clamp(-1.0, 2.0) == (-1.0, False)
    assert f.rate_limit(1.0, 0.0, 0.1) == (0.1, True)


@pytest.mark.parametrize("name", ["sgn", "sat", "sin", "cos", "atan", "wrap_angle"])
def test_float_path_equals_array_path(name):
    fn = getattr(f, name)
    arr = np.asarray(fn(np.array(VALUES)))
    for x, expected in zip(VALUES, arr, strict=True):
        got = fn(float(x))
        assert isinstance(got, float)
        assert got == pytest.approx(float(expected), abs=1e-15), (name, x)


def test_float_path_of_the_two_argument_functions():
    for phi in (0.0, 0.05, 2.0):
        arr = f.switching(np.array(VALUES), phi)
        for x, e in zip(VALUES, arr, strict=True):
            assert f.switching(float(x), phi) == float(e)
    for limit in (0.5, 2, 100.0):
        arr, flags = f.clamp(np.array([*VALUES, math.inf, math.nan]), limit)
        for x, e, fl in zip([*VALUES, math.inf, math.nan], arr, flags, strict=True):
            assert f.clamp(float(x), limit) == (float(e), bool(fl))
    prev = np.random.default_rng(1).uniform(-5, 5, len(VALUES))
    arr, flags = f.rate_limit(np.array(VALUES), prev, 0.3)
    for x, p, e, fl in zip(VALUES, prev, arr, flags, strict=True):
        assert f.rate_limit(float(x), float(p), 0.3) == (float(e), bool(fl))


def test_param_groups_check_once_and_give_read_only_typed_values():
    import pytest

    from smc_core.params import NodeValues, ParamGroup, ParamSpec, ParamValues

    g = ParamGroup("ntsm", (ParamSpec("K", [30.0], "gain", lo=0.0, min_length=1),
                            ParamSpec("p", 5, "exponent")))
    assert g.declared() == [("ntsm.K", g.specs[0]), ("ntsm.p", g.specs[1])]
    v = g.validated({"K": [2.0]})
    assert isinstance(v, ParamValues) and v.K == [2.0] and v.p == 5 and dict(v) == {
        "K": [2.0], "p": 5}
    with pytest.raises(ValueError, match=r"K = -1\.0 is below its minimum 0"):
        g.validated({"K": [-1.0]})
    with pytest.raises(ValueError, match="ntsm has no parameter"):
        g.validated({"q": 1})
    with pytest.raises(AttributeError, match="read-only"):
        v.K = [1.0]
    root = ParamGroup("", (ParamSpec("law", "ntsm", "law"),))
    node = NodeValues([root, g], {"law": "ntsm", "ntsm.K": [3.0], "ntsm.p": 5})
    assert node.law == "ntsm" and node["ntsm.K"] == [3.0] and node.group("ntsm").K == [3.0]
    assert node.ntsm == ParamValues({"K": [3.0], "p": 5})
