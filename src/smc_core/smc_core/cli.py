"""Helpers shared by the offline command-line tools (argument parsing, CSV output)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml


def parse_assignments(items: Sequence[str] | None) -> dict[str, Any]:
    """``["K=[1, 2, 3]", "phi=0.1"]`` -> ``{"K": [1.0, 2.0, 3.0], "phi": 0.1}`` (YAML values;
    integers in lists become floats so they match float-array parameters)."""
    out: dict[str, Any] = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"expected NAME=VALUE, got {item!r}")
        name, text = item.split("=", 1)
        value = yaml.safe_load(text)
        if isinstance(value, list):
            value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                     for v in value]
        out[name.strip()] = value
    return out


def pyplot():
    """matplotlib's pyplot on the non-interactive Agg backend (headless machines)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, title: str) -> None:
    """Title, lay out, write the PNG and free the figure."""
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)


def add_run_arguments(ap, duration: float, dt: float, csv_help: str, plot_help: str) -> None:
    """The arguments both offline simulators share."""
    ap.add_argument("--duration", type=float, default=duration, help="simulated time [s]")
    ap.add_argument("--dt", type=float, default=dt, help="integration step [s]")
    ap.add_argument("--param", action="append", metavar="NAME=VALUE",
                    help="law parameter (YAML value), repeatable")
    ap.add_argument("--csv", help=csv_help)
    ap.add_argument("--plot", help=plot_help)
    ap.add_argument("--compare", action="store_true",
                    help="print a markdown table of every law on this scenario")


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write equal-length columns (1-D arrays, or 2-D arrays expanded as ``name_1..n``)."""
    names: list[str] = []
    data: list[np.ndarray] = []
    for name, col in columns.items():
        col = np.asarray(col)
        if col.ndim == 1:
            names.append(name)
            data.append(col)
        else:
            for j in range(col.shape[1]):
                names.append(f"{name}_{j + 1}")
                data.append(col[:, j])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in zip(*data, strict=True):
            w.writerow([f"{float(v):.9g}" for v in row])
    return path


def markdown_rows(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A markdown table; floats printed with 4 significant digits."""
    def fmt(v: Any) -> str:
        if isinstance(v, float | np.floating):
            return "n/a" if not np.isfinite(v) else f"{float(v):.4g}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)
