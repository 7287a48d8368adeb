"""``ros2 run smc_platform_controller simulate``: offline closed-loop run of a platform law.

Example::

    simulate --law paper --duration 10 --dt 1e-3 --initial-error 1 0 1 --csv out.csv --plot out.png
    simulate --compare      # the README table: every law from three initial errors
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
from mm_tools.cli import (
    ArgumentParser,
    add_run_arguments,
    fail,
    finite_float,
    law_assignments,
    markdown_rows,
    parse_assignments,
    pyplot,
    save_figure,
    write_csv,
)

from smc_core import metrics
from smc_platform_controller.laws import LAWS, LIMIT_SPECS, make_law
from smc_platform_controller.reference import make_reference
from smc_platform_controller.rollout import (
    PAPER_INITIAL_ERROR,
    PlatformRun,
    convergence_time,
    simulate,
)

COMPARE_ERRORS = (PAPER_INITIAL_ERROR, (-0.5, 1.0, -0.5), (2.0, -2.0, 3.0))


def batch_metrics(run: PlatformRun, pos_tol: float = 1e-3, ang_tol: float = 1e-3
                  ) -> dict[str, np.ndarray]:
    """Per robot of the batch: convergence time (|xe|, |ye| < pos_tol, |the| < ang_tol), RMSE
    of the position error and of the heading error, peak |v|, |omega|, total variation of
    omega per second, effort (integral of v^2 + omega^2) and singular steps."""
    return {
        "t_conv": convergence_time(run, pos_tol, ang_tol),
        "rmse_pos": metrics.rms_norm(run.xe, run.ye),
        "rmse_the": metrics.rms_norm(run.the),
        "peak_v": np.abs(run.v).max(axis=0),
        "peak_omega": np.abs(run.omega).max(axis=0),
        "omega_tv": metrics.total_variation_rate(run.t, run.omega),
        "effort": metrics.effort(run.t, run.v) + metrics.effort(run.t, run.omega),
        "singular_steps": run.singular.sum(axis=0),
    }


def run_metrics(run: PlatformRun) -> dict[str, float]:
    """:func:`batch_metrics` of robot 0 (without the effort), as plain numbers."""
    m = batch_metrics(run)
    return {"t_conv": float(m["t_conv"][0]), "rmse_pos": float(m["rmse_pos"][0]),
            "rmse_the": float(m["rmse_the"][0]), "peak_v": float(m["peak_v"][0]),
            "peak_omega": float(m["peak_omega"][0]), "omega_tv": float(m["omega_tv"][0]),
            "singular_steps": int(m["singular_steps"][0])}


def plot_run(run: PlatformRun, path: str, title: str) -> None:
    """The paper's Figures 4-5 (x_r vs x and y_r vs y over time), the XY path, the errors."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    ax[0, 0].plot(run.t, run.ref[:, 0], "r--", label="x_r")
    ax[0, 0].plot(run.t, run.x[:, 0], "b", label="x")
    ax[0, 0].set_title("Fig. 4: x tracking")
    ax[0, 1].plot(run.t, run.ref[:, 1], "r--", label="y_r")
    ax[0, 1].plot(run.t, run.y[:, 0], "b", label="y")
    ax[0, 1].set_title("Fig. 5: y tracking")
    ax[1, 0].plot(run.ref[:, 0], run.ref[:, 1], "r--", label="reference")
    ax[1, 0].plot(run.x[:, 0], run.y[:, 0], "b", label="robot")
    ax[1, 0].set_aspect("equal", adjustable="datalim")
    ax[1, 0].set_title("XY path")
    ax[1, 1].plot(run.t, run.xe[:, 0], label="xe")
    ax[1, 1].plot(run.t, run.ye[:, 0], label="ye")
    ax[1, 1].plot(run.t, run.the[:, 0], label="the")
    ax[1, 1].set_title("Kanayama error")
    for a in ax.flat:
        a.grid(True)
        a.legend(fontsize=8)
    for a in (ax[0, 0], ax[0, 1], ax[1, 1]):
        a.set_xlabel("t [s]")
    save_figure(fig, path, title)


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="simulate", description=__doc__.split("\n")[0])
    ap.add_argument("--law", choices=list(LAWS), default="smc")
    ap.add_argument("--reference", choices=["circle", "line", "figure_eight"], default="circle")
    ap.add_argument("--v-r", type=finite_float, default=1.0, help="reference speed [m/s]")
    ap.add_argument("--omega-r", type=finite_float, default=1.0,
                    help="reference turn rate [rad/s]")
    add_run_arguments(ap, 10.0, 1e-3, "write t, x_r, y_r, th_r, x, y, th, xe, ye, the, v, "
                      "omega", "write a PNG like the paper's Figures 4-5")
    ap.add_argument("--initial-error", type=finite_float, nargs=3,
                    default=list(PAPER_INITIAL_ERROR), metavar=("XE", "YE", "THE"),
                    help="initial Kanayama error [m, m, rad]")
    ap.add_argument("--limit", action="append", metavar="NAME=VALUE",
                    help="command limit (default: the node's): "
                    + ", ".join(f"{s.name}={s.default:g}" for s in LIMIT_SPECS))
    return ap


def parse_limits(items) -> dict:
    """``--limit`` values (``NAME`` or ``limits.NAME``), each checked against its spec."""
    specs = {s.name: s for s in LIMIT_SPECS}
    out = {}
    for name, value in parse_assignments(items).items():
        short = name.removeprefix("limits.")
        if short not in specs:
            raise ValueError(f"--limit {name}: no such limit (one of {', '.join(specs)})")
        value = specs[short].coerce(value)
        err = specs[short].validate(value, f"--limit {name}")
        if err:
            raise ValueError(err)
        out[short] = value
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        params = law_assignments(args.param, args.law, LAWS[args.law].SPECS)
        limits = parse_limits(args.limit)
        ref = make_reference(args.reference, 0.0, -1.0, 0.0, v_r=args.v_r, omega_r=args.omega_r)
        cases = ([(law, e) for e in COMPARE_ERRORS for law in LAWS] if args.compare
                 else [(args.law, tuple(args.initial_error))])
        rows = []
        for name, e0 in cases:
            law = make_law(name, limits, **(params if name == args.law else {}))
            run = simulate(law, ref, e0, duration=args.duration, dt=args.dt)
            m = run_metrics(run)
            rows.append([name, " ".join(f"{v:g}" for v in e0), m["t_conv"], m["rmse_pos"],
                         m["rmse_the"], m["peak_v"], m["peak_omega"], m["omega_tv"],
                         m["singular_steps"]])
            if not args.compare and args.csv:
                write_csv(args.csv, {
                    "t": run.t, "x_r": run.ref[:, 0], "y_r": run.ref[:, 1],
                    "th_r": run.ref[:, 2], "x": run.x[:, 0], "y": run.y[:, 0],
                    "th": run.th[:, 0], "xe": run.xe[:, 0], "ye": run.ye[:, 0],
                    "the": run.the[:, 0], "v": run.v[:, 0], "omega": run.omega[:, 0]})
                print(f"wrote {args.csv}")
            if not args.compare and args.plot:
                plot_run(run, args.plot, f"platform law '{name}', {args.reference}, "
                         f"initial error {list(e0)}")
                print(f"wrote {args.plot}")
    except (ValueError, OSError) as exc:
        return fail("simulate", str(exc))
    print(markdown_rows(["law", "initial error", "t_conv [s]", "RMSE pos [m]", "RMSE the [rad]",
                         "peak v [m/s]", "peak omega [rad/s]", "omega TV [rad/s^2]",
                         "singular steps"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
