"""The study's statistics: each suite's metrics, the mean with its bootstrap confidence
interval, and the markdown table."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mm_analysis.trials import ARM_TOL, PLATFORM_TOL, ROBOT_ARM_TOL


@dataclass(frozen=True)
class Metric:
    key: str
    label: str
    fmt: str = "{:.3g}"

METRICS: dict[str, tuple[Metric, ...]] = {
    "arm": (Metric("rmse", "RMSE [rad]"), Metric("t_conv", f"t < {ARM_TOL:g} rad [s]"),
            Metric("peak", "peak abs(tau) [N m]"), Metric("effort", "effort [kN^2 m^2 s]"),
            Metric("chattering", "chattering [kN m/s]")),
    "platform": (Metric("rmse", "position RMSE [m]"), Metric("rmse_th", "heading RMSE [rad]"),
                 Metric("t_conv", f"t < {PLATFORM_TOL:g} [s]"),
                 Metric("peak", "peak abs(omega) [rad/s]"),
                 Metric("effort", "effort [m^2/s + rad^2/s]"),
                 Metric("chattering", "chattering omega [rad/s^2]")),
    "robot": (Metric("rmse", "base RMSE [m]"), Metric("rmse_arm", "arm RMSE [rad]"),
              Metric("t_conv", f"arm t < {ROBOT_ARM_TOL:g} rad [s]"),
              Metric("peak", "peak abs(tau) [N m]"),
              Metric("chattering", "chattering tau [kN m/s]"),
              Metric("chattering_w", "chattering omega [rad/s^2]")),
}


def mean_ci(values: Sequence[float], seed: int = 0, resamples: int = 2000
            ) -> tuple[float, float, float]:
    """Mean and 95 % percentile-bootstrap confidence interval of the mean (nan if empty)."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    if v.size == 1 or np.ptp(v) == 0.0:
        m = float(v.mean())
        return m, m, m
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, (resamples, v.size))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(v.mean()), float(lo), float(hi)


def summarize(trials: list[dict[str, float]], suite: str) -> dict[str, Any]:
    """Per metric ``(mean, lo, hi)``; ``t_conv`` as the median of the converged runs."""
    ok = [t for t in trials if not t.get("diverged")]
    out: dict[str, Any] = {"n": len(trials), "diverged": len(trials) - len(ok)}
    for m in METRICS[suite]:
        values = [t[m.key] for t in ok]
        if m.key == "t_conv":
            conv = [v for v in values if math.isfinite(v)]
            out["converged"] = len(conv)
            out["t_conv"] = float(np.median(conv)) if conv else math.nan
        else:
            out[m.key] = mean_ci(values)
    return out


def _cell(value: Any, fmt: str) -> str:
    if isinstance(value, tuple):
        m, lo, hi = value
        if not math.isfinite(m):
            return "-"
        if lo == hi:
            return fmt.format(m)
        return f"{fmt.format(m)} [{fmt.format(lo)}, {fmt.format(hi)}]"
    return "-" if not math.isfinite(value) else fmt.format(value)


def markdown(summary: dict[str, dict[str, dict[str, Any]]], suite: str) -> str:
    cols = METRICS[suite]
    head = ["condition", "law", *[m.label for m in cols]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for cond, per_law in summary.items():
        for law, s in per_law.items():
            cells = []
            for m in cols:
                if m.key == "t_conv":
                    c = _cell(s["t_conv"], "{:.2f}")
                    cells.append(f"{c} ({s['converged']}/{s['n']})")
                else:
                    cells.append(_cell(s[m.key], m.fmt))
            name = law + (f" ({s['diverged']} diverged)" if s["diverged"] else "")
            lines.append("| " + " | ".join([cond, name, *cells]) + " |")
    return "\n".join(lines)
