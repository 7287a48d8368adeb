"""``ros2 run smc_arm_controller simulate``: offline closed-loop run of an arm law.

Example::

    simulate --law paper --duration 5 --dt 1e-4 --csv out.csv --plot out.png
    simulate --law ntsm --payload 2 --disturbance 2 --param "K=[80, 80, 80]"
    simulate --compare          # the README table: every law on the paper scenario
    simulate --urdf robot.urdf --joints j1 j2 j3 j4 j5 j6 j7 --setpoint 0 0.5 0 -1 0 0.6 0 \\
        --q0 0.3 0.8 0.3 -0.7 0.3 0.9 0.3      # another arm, by Pinocchio
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from mm_tools.cli import (
    ArgumentParser,
    add_run_arguments,
    existing_file,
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

from smc_arm_controller.dynamics import PinocchioModel, effort_limits
from smc_arm_controller.laws import DEFAULT_TORQUE_LIMITS, LAWS, make_law, per_joint
from smc_arm_controller.model import ArmModel
from smc_arm_controller.reference import PaperReference, Reference, Setpoint, Sine
from smc_arm_controller.rollout import PAPER_Q0, ArmRun, BaseProfile, Plant, simulate
from smc_core import metrics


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
    axes[2, 1].tick_params(labelbottom=True)   # its own time axis, above a taller left column
    save_figure(fig, path, title)


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="simulate", description=__doc__.split("\n")[0])
    ap.add_argument("--law", choices=list(LAWS), default="ntsm")
    add_run_arguments(ap, 5.0, 1e-4, "write t, q_d, q, q', e, s, tau per step",
                      "write a PNG like the paper's Figures 6-8")
    ap.add_argument("--control-dt", type=positive_float, default=None,
                    help="control period [s] (zero-order hold; default: --dt)")
    ap.add_argument("--urdf", type=existing_file, default=None,
                    help="another arm: its URDF file (Pinocchio's model for the law and "
                         "the plant); default: the paper's arm (Table 1)")
    ap.add_argument("--joints", nargs="+", default=None,
                    help="the arm joints of --urdf, in order (required with it)")
    ap.add_argument("--plant-urdf", type=existing_file, default=None,
                    help="with --urdf: the plant's own URDF (model mismatch); default: --urdf")
    ap.add_argument("--reference", choices=["paper", "sine", "setpoint"], default=None,
                    help="the joint reference (default: paper; with --urdf: sine)")
    ap.add_argument("--setpoint", type=finite_float, nargs="+", default=[0.0],
                    help="setpoint, or the sinusoids' centre [rad]: one value or one per "
                         "joint")
    ap.add_argument("--amplitude", type=finite_float, nargs="+", default=[0.2],
                    help="sinusoids' amplitude [rad]: one value or one per joint")
    ap.add_argument("--frequency", type=nonnegative_float, nargs="+", default=[0.2],
                    help="sinusoids' frequency [Hz]: one value or one per joint")
    ap.add_argument("--q0", type=finite_float, nargs="+", default=None,
                    help="initial joint positions [rad] (default: the paper's q(0); with "
                         "--urdf: the reference's start)")
    ap.add_argument("--payload", type=nonnegative_float, default=0.0,
                    help="unmodelled mass at link 3 tip [kg] (the paper's arm)")
    ap.add_argument("--inertia-scale", type=positive_float, default=1.0,
                    help="the plant's inertias and masses times this (the paper's arm)")
    ap.add_argument("--viscous", type=nonnegative_float, default=0.0,
                    help="viscous friction [N m s/rad]")
    ap.add_argument("--coulomb", type=nonnegative_float, default=0.0,
                    help="Coulomb friction [N m]")
    ap.add_argument("--disturbance", type=finite_float, nargs="+", default=[0.0],
                    help="constant external torque [N m] (one value or one per joint)")
    ap.add_argument("--base-v", type=finite_float, default=None, metavar="V",
                    help="the arm rides a base moving forward at V [m/s] (with --base-omega: "
                         "on a circle); default: a fixed base")
    ap.add_argument("--base-omega", type=finite_float, default=0.0, metavar="W",
                    help="the base's turn rate [rad/s] (with --base-v)")
    ap.add_argument("--base-accel", type=finite_float, nargs=2, default=(0.0, 0.0),
                    metavar=("A", "ALPHA"),
                    help="the base's accelerations: dv/dt [m/s^2] and domega/dt [rad/s^2]")
    ap.add_argument("--no-feedforward", action="store_true",
                    help="on a moving base: the laws do not add the base's coupling torque "
                         "(they reject it as a disturbance)")
    ap.add_argument("--torque-limits", type=nonnegative_float, nargs="+", default=None,
                    help="per-joint |tau| limits [N m], one value or one per joint (default: "
                         f"the paper arm's {list(DEFAULT_TORQUE_LIMITS)}; with --urdf: its "
                         "<limit effort>)")
    return ap


def _arm(args, ap: ArgumentParser):
    """The law's model, the plant's model, the torque limits and the reference kind."""
    if args.urdf is None:
        for flag in ("joints", "plant_urdf"):
            if getattr(args, flag) is not None:
                ap.error(f"--{flag.replace('_', '-')} needs --urdf")
        limits = DEFAULT_TORQUE_LIMITS if args.torque_limits is None else args.torque_limits
        return ArmModel(), None, limits, args.reference or "paper"
    if args.joints is None:
        ap.error("--urdf needs --joints: the arm joints to control, in order")
    model = PinocchioModel(Path(args.urdf).read_text(), args.joints)
    plant = (model if args.plant_urdf is None
             else PinocchioModel(Path(args.plant_urdf).read_text(), args.joints))
    limits = (effort_limits(Path(args.urdf).read_text(), args.joints)
              if args.torque_limits is None else args.torque_limits)
    return model, plant, limits, args.reference or "sine"


def _reference(kind: str, args, n: int) -> Reference:
    if kind == "paper":
        if n != 3:
            raise ValueError("--reference paper is the paper arm's (3 joints); use sine or "
                             "setpoint")
        return PaperReference()
    setpoint = per_joint("--setpoint", args.setpoint, n)
    if kind == "setpoint":
        return Setpoint(setpoint)
    return Sine(setpoint, per_joint("--amplitude", args.amplitude, n),
                per_joint("--frequency", args.frequency, n))


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        model, dynamics, limits, kind = _arm(args, ap)
        reference = _reference(kind, args, model.n)
        q0 = (args.q0 if args.q0 is not None
              else PAPER_Q0 if args.urdf is None else reference.sample(0.0)[0])
        params = law_assignments(args.param, args.law, LAWS[args.law].SPECS)
        base = (None if args.base_v is None
                else BaseProfile(args.base_v, args.base_omega, *args.base_accel))
        plant = Plant(payload=args.payload, inertia_scale=args.inertia_scale,
                      viscous=args.viscous, coulomb=args.coulomb,
                      disturbance=args.disturbance, dynamics=dynamics, base=base)
        laws = list(LAWS) if args.compare else [args.law]
        rows = []
        for name in laws:
            try:
                law = make_law(name, model, torque_limits=limits,
                               **(params if name == args.law else {}))
            except ValueError as exc:
                if name == args.law:
                    raise
                print(f"law {name}: not for this arm ({exc})")
                continue
            run = simulate(law, reference, plant, q0=q0, duration=args.duration,
                           dt=args.dt, control_dt=args.control_dt,
                           feedforward=not args.no_feedforward)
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
