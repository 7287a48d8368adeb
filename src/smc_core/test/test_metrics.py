"""The suite's one RMSE convention: per axis, and of the error norm (root-sum-square)."""

from __future__ import annotations

import numpy as np

from smc_core import metrics


def test_rmse_per_axis_and_of_the_norm():
    t = np.linspace(0.0, 1.0, 4)
    e = np.array([[3.0, 4.0], [0.0, 0.0], [3.0, 4.0], [0.0, 0.0]])
    np.testing.assert_allclose(metrics.rmse(t, e), [np.sqrt(4.5), np.sqrt(8.0)])
    # |e_k| = 5, 0, 5, 0: RMS 5/sqrt(2), the root-sum-square of the per-axis values.
    assert metrics.rms_norm(*e.T) == np.sqrt(12.5)
    assert metrics.rms_norm(e[:, 0]) == metrics.rmse(t, e)[0]


def test_rms_norm_keeps_a_batch_axis():
    rng = np.random.default_rng(0)
    xe, ye = rng.normal(size=(50, 7)), rng.normal(size=(50, 7))
    got = metrics.rms_norm(xe, ye)
    assert got.shape == (7,)
    np.testing.assert_allclose(got, np.sqrt(np.mean(xe**2 + ye**2, axis=0)), rtol=1e-14)
