"""Helpers shared by the command-line tools (argument parsing, CSV output).

Every tool builds its parser with :class:`ArgumentParser`: help shows the defaults, and a bad
argument ends in one line on stderr and exit code 2 (no usage dump, no traceback). The
``type=`` helpers below check a value where it is parsed, so the message names the option.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml


class ArgumentParser(argparse.ArgumentParser):
    """argparse with defaults in ``--help`` and a one-line error (exit 2)."""

    def __init__(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("formatter_class", argparse.ArgumentDefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:   # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())}\n")


def fail(prog: str, message: str) -> int:
    """Report a user error found after parsing in one line; returns exit code 2."""
    print(f"{prog}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2


def finite_float(text: str) -> float:
    """A finite float (``nan``/``inf`` rejected)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return v


def positive_float(text: str) -> float:
    v = finite_float(text)
    if v <= 0.0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return v


def nonnegative_float(text: str) -> float:
    v = finite_float(text)
    if v < 0.0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return v


def _integer(text: str, lo: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < lo:
        raise argparse.ArgumentTypeError(f"{text} must be {'> 0' if lo == 1 else '>= 0'}")
    return v


def positive_int(text: str) -> int:
    return _integer(text, 1)


def nonnegative_int(text: str) -> int:
    return _integer(text, 0)


def output_file(text: str) -> str:
    """A path to write: its directory must exist (a typo is caught before the run)."""
    parent = Path(text).expanduser().resolve().parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"directory {str(parent)!r} does not exist")
    if Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a directory")
    return text


def existing_file(text: str) -> str:
    if not Path(text).exists():
        raise argparse.ArgumentTypeError(f"{text!r} does not exist")
    return text


def law_assignments(items: Sequence[str] | None, law: str, specs: Sequence[Any],
                    what: str = "--param") -> dict[str, Any]:
    """``--param`` values for ``law``: ``NAME=VALUE`` or ``LAW.NAME=VALUE`` (the node's
    parameter name), each checked against the law's specs (one line naming the bad one)."""
    out: dict[str, Any] = {}
    names = {sp.name: sp for sp in specs}
    for name, value in parse_assignments(items).items():
        prefix, _, short = name.rpartition(".")
        if prefix and prefix != law:
            raise ValueError(f"{what} {name}: the law is {law!r}, not {prefix!r}")
        if short not in names:
            raise ValueError(f"{what} {name}: law {law} has no parameter {short!r} (it has "
                             f"{', '.join(names) or 'none'})")
        spec = names[short]
        value = spec.coerce(value)
        err = spec.validate(value, f"{what} {name}")
        if err:
            raise ValueError(err)
        out[short] = value
    return out


def parse_assignments(items: Sequence[str] | None) -> dict[str, Any]:
    """``["K=[1, 2, 3]", "phi=0.1"]`` -> ``{"K": [1.0, 2.0, 3.0], "phi": 0.1}`` (YAML values;
    integers in lists become floats so they match float-array parameters)."""
    out: dict[str, Any] = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"expected NAME=VALUE, got {item!r}")
        name, text = item.split("=", 1)
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ValueError(f"{item!r}: the value is not valid YAML") from None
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
    # Half an inch above the panels for the title (tight_layout alone puts them under it).
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.5 / fig.get_figheight()))
    fig.savefig(path, dpi=90)
    pyplot().close(fig)


def add_run_arguments(ap, duration: float, dt: float, csv_help: str, plot_help: str) -> None:
    """The arguments both offline simulators share."""
    ap.add_argument("--duration", type=positive_float, default=duration,
                    help="simulated time [s]")
    ap.add_argument("--dt", type=positive_float, default=dt, help="integration step [s]")
    ap.add_argument("--param", action="append", metavar="NAME=VALUE",
                    help="law parameter (YAML value; NAME or LAW.NAME), repeatable")
    ap.add_argument("--csv", type=output_file, help=csv_help)
    ap.add_argument("--plot", type=output_file, help=plot_help)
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
