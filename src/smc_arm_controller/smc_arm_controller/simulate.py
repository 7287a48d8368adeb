"""``ros2 run smc_arm_controller simulate``: offline closed-loop run of an arm law.

Example::

    simulate --law paper --duration 5 --dt 1e-4 --csv out.csv --plot out.png
    simulate --law ntsm --payload 2 --disturbance 2 --param "K=[80, 80, 80]"
    simulate --compare          # the README table: every law on the paper scenario
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from smc_arm_controller.laws import DEFAULT_TORQUE_LIMITS, LAWS, make_law
from smc_arm_controller.offline import PAPER_Q0, ArmRun, Plant, simulate
from smc_arm_controller.reference import PaperReference
from smc_core import metrics
from smc_core.cli import (
    ArgumentParser,
    add_run_arguments,
    fail,
    finite_float,
    law_assignments,
    markdown_rows,
    nonnegative_float,
    positive_float,
    pyplot,
    save_figure,
    write_csv,
)


def run_metrics(run: ArmRun, threshold: float = 1e-3) -> dict[str, float]:
    """RMSE (of the error norm), time to max |e| < threshold, peak |tau|, torque TV per second."""
    return {
        "rmse": float(metrics.rms_norm(*run.e.T)),
        "t_conv": metrics.time_to_below(run.t, run.e, threshold),
        "peak_tau": float(np.abs(run.tau).max()),
        "tau_tv": float(metrics.total_variation_rate(run.t, run.tau).sum()),
        "final_max_e": float(np.abs(run.e[-1]).max()),
    }


def plot_run(run: ArmRun, path: str, title: str) -> None:
    """Figures 6-8 of the paper (desired vs achieved per joint, any number of joints) plus
    errors, sliding variables and torques."""
    plt = pyplot()
    n = run.q.shape[1]
    rows = max(3, n)
    fig, axes = plt.subplots(rows, 2, figsize=(11, 2.7 * rows), sharex=True, squeeze=False)
    for j in range(n):
        ax = axes[j, 0]
        ax.plot(run.t, run.q_d[:, j], "r--", label=f"q{j + 1}_d")
        ax.plot(run.t, run.q[:, j], "b", label=f"q{j + 1}")
        ax.set_ylabel(f"joint {j + 1} [rad]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True)
    for j in range(n, rows):
        axes[j, 0].set_visible(False)
    axes[0, 1].plot(run.t, run.e)
    axes[0, 1].set_ylabel("e = q - q_d [rad]")
    axes[0, 1].legend([f"e{j + 1}" for j in range(n)], fontsize=8, ncol=2)
    axes[1, 1].plot(run.t, run.s)
    axes[1, 1].set_ylabel("sliding variable s")
    axes[2, 1].plot(run.t, run.tau)
    axes[2, 1].set_ylabel("tau [N m]")
    for j in range(3, rows):
        axes[j, 1].set_visible(False)
    for ax in axes[:3, 1]:
        ax.grid(True)
    axes[n - 1, 0].set_xlabel("t [s]")
    axes[2, 1].set_xlabel("t [s]")
    save_figure(fig, path, title)


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="simulate", description=__doc__.split("\n")[0])
    ap.add_argument("--law", choices=list(LAWS), default="ntsm")
    add_run_arguments(ap, 5.0, 1e-4, "write t, q_d, q, q', e, s, tau per step",
                      "write a PNG like the paper's Figures 6-8")
    ap.add_argument("--control-dt", type=positive_float, default=None,
                    help="control period [s] (zero-order hold; default: --dt)")
    ap.add_argument("--q0", type=finite_float, nargs=3, default=list(PAPER_Q0),
                    help="initial joint positions [rad]")
    ap.add_argument("--payload", type=nonnegative_float, default=0.0,
                    help="unmodelled mass at link 3 tip [kg]")
    ap.add_argument("--inertia-scale", type=positive_float, default=1.0,
                    help="the plant's inertias and masses times this (model mismatch)")
    ap.add_argument("--viscous", type=nonnegative_float, default=0.0,
                    help="viscous friction [N m s/rad]")
    ap.add_argument("--coulomb", type=nonnegative_float, default=0.0,
                    help="Coulomb friction [N m]")
    ap.add_argument("--disturbance", type=finite_float, nargs="+", default=[0.0],
                    help="constant external torque [N m] (one value or three)")
    ap.add_argument("--torque-limits", type=nonnegative_float, nargs=3,
                    default=list(DEFAULT_TORQUE_LIMITS), help="per-joint |tau| limits [N m]")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if len(args.disturbance) not in (1, 3):
        ap.error(f"--disturbance takes one value or three, got {len(args.disturbance)}")
    try:
        params = law_assignments(args.param, args.law, LAWS[args.law].SPECS)
        plant = Plant(payload=args.payload, inertia_scale=args.inertia_scale,
                      viscous=args.viscous, coulomb=args.coulomb,
                      disturbance=np.resize(np.asarray(args.disturbance, dtype=float), 3))
        laws = list(LAWS) if args.compare else [args.law]
        rows = []
        for name in laws:
            law = make_law(name, torque_limits=args.torque_limits,
                           **(params if name == args.law else {}))
            run = simulate(law, PaperReference(), plant, q0=args.q0, duration=args.duration,
                           dt=args.dt, control_dt=args.control_dt)
            m = run_metrics(run)
            rows.append([name, m["rmse"], m["t_conv"], m["final_max_e"], m["peak_tau"],
                         m["tau_tv"]])
            if name == args.law and args.csv:
                write_csv(args.csv, {"t": run.t, "q_d": run.q_d, "q": run.q, "qdot": run.dq,
                                     "e": run.e, "s": run.s, "tau": run.tau})
                print(f"wrote {args.csv}")
            if name == args.law and args.plot:
                plot_run(run, args.plot, f"arm law '{name}'")
                print(f"wrote {args.plot}")
    except (ValueError, FloatingPointError, OSError) as exc:
        return fail("simulate", str(exc))
    print(markdown_rows(["law", "RMSE [rad]", "t(|e|<1e-3) [s]", "final max|e| [rad]",
                         "peak |tau| [N m]", "tau TV [N m/s]"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
