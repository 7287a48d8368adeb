"""Tracking metrics used by the offline simulators, the bag report and the study.

Every function takes a time vector ``t`` (s, increasing) and samples along axis 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def _integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal integral of ``y`` over ``t`` along axis 0."""
    return np.trapezoid(np.asarray(y, dtype=float), np.asarray(t, dtype=float), axis=0)


def rmse(t: np.ndarray | None, e: np.ndarray) -> np.ndarray:
    """Root-mean-square of ``e`` over the run (sample mean), per column (per axis)."""
    e = np.asarray(e, dtype=float)
    return np.sqrt(np.mean(e**2, axis=0))


def rms_norm(*components: np.ndarray) -> np.ndarray:
    """Root-mean-square over the run of the error vector's Euclidean norm,
    ``sqrt(mean_k |e_k|^2)``, which is the root-sum-square of the per-axis :func:`rmse`: the
    one RMSE every summary table of the suite prints (per-axis tables print :func:`rmse`).

    ``components`` are the error's axes, each sampled along axis 0 (any batch shape after
    it); an ``(n, axes)`` array ``e`` is ``rms_norm(*e.T)``."""
    return np.sqrt(sum(rmse(None, c) ** 2 for c in components))


def iae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of ``|e|`` dt, per column."""
    return _integral(t, np.abs(np.asarray(e, dtype=float)))


def ise(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of ``e^2`` dt, per column."""
    return _integral(t, np.asarray(e, dtype=float) ** 2)


def time_to_below(t: np.ndarray, e: np.ndarray, threshold: float) -> float:
    """First time after which ``max_j |e_j|`` stays below ``threshold`` until the end of the run;
    ``nan`` if it never does (or is still above at the last sample)."""
    t = np.asarray(t, dtype=float)
    err = np.abs(np.asarray(e, dtype=float))
    if err.ndim > 1:
        err = err.max(axis=1)
    above = np.nonzero(err >= threshold)[0]
    if above.size == 0:
        return float(t[0])
    last = above[-1]
    if last == t.size - 1:
        return float("nan")
    return float(t[last + 1])


def max_after(t: np.ndarray, e: np.ndarray, t_from: float) -> np.ndarray:
    """``max |e|`` per column over ``t >= t_from`` (nan when no sample is that late)."""
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(e, dtype=float))
    mask = t >= t_from
    if not mask.any():
        return np.full(e.shape[1:] if e.ndim > 1 else (), np.nan)
    return e[mask].max(axis=0)


def error_table(t: np.ndarray, e: np.ndarray, t_conv: float,
                names: Sequence[str]) -> dict[str, dict[str, float]]:
    """Per axis (a column of ``e``, named by ``names``): ``rmse``, ``iae``, ``ise``,
    ``max_after_conv`` (max |e| from ``t_conv`` on; nan when it never converged) and
    ``final_abs``: the reports' per-axis error metrics."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    after = (max_after(t, e, t_conv) if math.isfinite(t_conv)
             else np.full(e.shape[1], np.nan))
    columns = {"rmse": rmse(t, e), "iae": iae(t, e), "ise": ise(t, e),
               "max_after_conv": after, "final_abs": np.abs(e[-1])}
    return {name: {key: float(v[i]) for key, v in columns.items()}
            for i, name in enumerate(names)}


def total_variation_rate(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Chattering measure: total variation ``sum |u_{k+1} - u_k|`` divided by the duration."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    if duration <= 0.0:
        return np.zeros(u.shape[1:] if u.ndim > 1 else ())
    return np.sum(np.abs(np.diff(u, axis=0)), axis=0) / duration


def effort(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Control effort: integral of ``u^2`` dt (trapezoidal), per column."""
    return ise(t, u)


def fraction_true(t: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Fraction of the samples where ``flags`` is true (time at saturation), per column."""
    return np.mean(np.asarray(flags, dtype=float), axis=0)
