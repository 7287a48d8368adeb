"""``ros2 run mm_analysis study``: a Monte Carlo robustness study of every law.

Three suites, each a set of conditions (model mismatch and disturbances) with ``N`` random
draws per condition; every law of a suite runs on the *same* draws (seeded per condition and
trial), so the laws are compared pairwise on identical plants:

* ``arm``: the analytic arm (RK4, 1 kHz control, the paper's reference and initial state,
  :mod:`smc_arm_controller.rollout`) under payload on link 3 (0 to +100 % of m3), inertia
  scale (+-30 %), joint friction, a constant external torque and sensor noise.
* ``platform``: the unicycle kinematics (a batch of N robots at once,
  :mod:`smc_platform_controller.rollout`) from the paper's initial error or random ones,
  with wheel slip, pushes and pose noise.
* ``robot``: the PyBullet mobile manipulator (no DDS: the laws are called in-process at
  1 kHz with the simulator node's robot, :mod:`mm_sim_bridge.world`) with payload, joint
  friction, low wheel friction, a push on the base and sensor noise; each platform law is
  paired with an arm law.

Output: a markdown table (mean and 95 % bootstrap confidence interval of the mean for each
metric; convergence time as the median of the runs that converged and how many did) on
stdout and in ``OUT/study.md``, every trial's metrics in ``OUT/study.json``, and plots
``OUT/study_<suite>.png`` (error distributions, peak command and chattering per condition).
A progress bar goes to stderr.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mm_tools.cli import ArgumentParser, fail, nonnegative_int, positive_float, positive_int

from mm_analysis.backends import BACKENDS, BackendError, run_all
from mm_analysis.conditions import CONDITIONS, draws
from mm_analysis.summary import METRICS, markdown, summarize
from mm_analysis.trials import arm_trial, platform_batch, robot_trial
from smc_core.law import by_role


def _suite_laws() -> tuple[dict[str, tuple[str, ...]], dict[str, str],
                           dict[str, tuple[str, ...]]]:
    """Every law of each suite from the controllers' registries, by role: the paper's first,
    then the improved ones, then the baseline; the robot pairs a platform law with an arm
    law of the same role (every improved with every improved)."""
    from smc_arm_controller.laws import LAWS as ARM
    from smc_platform_controller.laws import LAWS as PLATFORM

    roles = ("paper", "improved", "baseline")
    laws: dict[str, tuple[str, ...]] = {}
    for suite, registry in (("arm", ARM), ("platform", PLATFORM)):
        laws[suite] = tuple(n for role in roles for n in by_role(registry, role))
    laws["robot"] = tuple(f"{p}+{a}" for role in roles for p in by_role(PLATFORM, role)
                          for a in by_role(ARM, role))
    paper = {s: laws[s][0] for s in laws}
    improved = {"arm": by_role(ARM, "improved"), "platform": by_role(PLATFORM, "improved"),
                "robot": tuple(f"{p}+{a}" for p in by_role(PLATFORM, "improved")
                               for a in by_role(ARM, "improved"))}
    return laws, paper, improved

#: The laws of each suite, the paper's law and the improved ones.
LAWS, PAPER, IMPROVED = _suite_laws()


@dataclass
class Job:
    suite: str
    condition: str
    law: str
    index: int | None          # trial index; None: the whole batch (platform)
    draws: list[dict[str, Any]]


def _run(job: Job, duration: float, dt_arm: float) -> list[dict[str, float]]:
    if job.suite == "platform":
        return platform_batch(job.law, job.draws, duration, 1e-3)
    if job.suite == "arm":
        return [arm_trial(job.law, job.draws[0], duration, dt_arm)]
    return [robot_trial(job.law, job.draws[0], duration, 1e-3)]


class Progress:
    """``study [#####.....] 12/40 arm/payload/ntsm`` on stderr (every 10 % when not a tty)."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.tty = stream.isatty()
        self.t0 = time.monotonic()
        self._last_decile = -1

    def update(self, what: str) -> None:
        self.done += 1
        frac = self.done / self.total
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        line = (f"study [{bar}] {self.done}/{self.total} {what} "
                f"({time.monotonic() - self.t0:.0f} s)")
        if self.tty:
            self.stream.write("\r" + line.ljust(100))
            if self.done == self.total:
                self.stream.write("\n")
        elif int(frac * 10) != self._last_decile or self.done == self.total:
            self._last_decile = int(frac * 10)
            self.stream.write(line + "\n")
        self.stream.flush()


def run_study(suites: Sequence[str], n: int, seed: int, duration: float,
              conditions: Sequence[str] | None = None, jobs: int = 1, dt_arm: float = 1e-3,
              progress: bool = True, backend: str = "pool", address: str | None = None
              ) -> dict[str, Any]:
    """Every (suite, condition, law) on the same ``n`` draws; returns trials and summaries.
    ``backend``/``jobs``/``address``: where the trials run (:mod:`mm_analysis.backends`;
    the same table on each)."""
    work: list[Job] = []
    for suite in suites:
        for cond in CONDITIONS[suite]():
            if conditions and cond not in conditions:
                continue
            ds = draws(suite, cond, n, seed)
            for law in LAWS[suite]:
                if suite == "platform":
                    work.append(Job(suite, cond, law, None, ds))
                else:
                    work.extend(Job(suite, cond, law, k, [d]) for k, d in enumerate(ds))
    bar = Progress(len(work)) if progress else None
    results: dict[tuple[str, str, str], list[dict[str, float]]] = {}

    def collect(job: Job, res: list[dict[str, float]]) -> None:
        results.setdefault((job.suite, job.condition, job.law), []).extend(
            [{"trial": (job.index or 0) + i, **r} for i, r in enumerate(res)])
        if bar:
            bar.update(f"{job.suite}/{job.condition}/{job.law}")

    for job, res in run_all(_run, work, (duration, dt_arm), backend, jobs, address):
        collect(job, res)
    out: dict[str, Any] = {"n": n, "seed": seed, "duration": duration, "suites": {}}
    for suite in suites:
        summary: dict[str, dict[str, Any]] = {}
        trials: dict[str, dict[str, Any]] = {}
        for (s, cond, law), res in results.items():
            if s != suite:
                continue
            res.sort(key=lambda r: r["trial"])
            summary.setdefault(cond, {})[law] = summarize(res, suite)
            trials.setdefault(cond, {})[law] = res
        out["suites"][suite] = {"summary": summary, "trials": trials,
                                "draws": {c: draws(suite, c, n, seed) for c in summary}}
    return out


def plot(result: dict[str, Any], suite: str, path: Path) -> None:
    """Error distributions (box plots), peak command and chattering per condition and law."""
    from mm_tools.cli import pyplot, save_figure

    plt = pyplot()
    data = result["suites"][suite]["trials"]
    conds = list(data)
    laws = list(LAWS[suite])
    peak_label = next(m.label for m in METRICS[suite] if m.key == "peak")
    chat_label = next(m.label for m in METRICS[suite] if m.key == "chattering")
    fig, axes = plt.subplots(3, 1, figsize=(11, 10))
    width = 0.8 / len(laws)
    for i, law in enumerate(laws):
        pos = np.arange(len(conds)) + (i - (len(laws) - 1) / 2) * width
        vals = [[t["rmse"] for t in data[c].get(law, []) if not t.get("diverged")] or [np.nan]
                for c in conds]
        axes[0].boxplot(vals, positions=pos, widths=width * 0.9, patch_artist=True,
                        boxprops={"facecolor": f"C{i}"}, medianprops={"color": "k"},
                        showfliers=True)
        for ax, key in ((axes[1], "peak"), (axes[2], "chattering")):
            means = [np.nanmean([t[key] for t in data[c].get(law, []) if not t.get("diverged")]
                                or [np.nan]) for c in conds]
            ax.bar(pos, means, width * 0.9, color=f"C{i}", label=law)
    axes[0].set_yscale("log")
    axes[0].set_ylabel(next(m.label for m in METRICS[suite] if m.key == "rmse"))
    axes[1].set_ylabel(peak_label)
    axes[2].set_ylabel(chat_label)
    axes[2].set_yscale("log")
    axes[1].legend(ncol=len(laws), fontsize=8)
    for ax in axes:
        ax.set_xticks(np.arange(len(conds)))
        ax.set_xticklabels(conds)
        ax.grid(True, axis="y", alpha=0.3)
    save_figure(fig, path, f"study: {suite} (N = {result['n']} per condition, "
                f"seed {result['seed']})")


def report(result: dict[str, Any], out_dir: Path, plots: bool = True) -> str:
    """Write study.md, study.json and the plots; returns the markdown."""
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = [f"# Robustness study: N = {result['n']} per condition, seed {result['seed']}, "
             f"{result['duration']:g} s per run\n",
             "Mean [95 % bootstrap CI of the mean] over the runs that did not diverge; "
             "convergence time: median of the runs that converged (converged/N).\n"]
    for suite, data in result["suites"].items():
        parts.append(f"\n## {suite}\n\n{markdown(data['summary'], suite)}\n")
        if plots:
            plot(result, suite, out_dir / f"study_{suite}.png")
    text = "\n".join(parts)
    (out_dir / "study.md").write_text(text)
    (out_dir / "study.json").write_text(json.dumps(result, indent=1, default=float))
    return text


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in argv:
        argv = argv[:argv.index("--ros-args")]
    ap = ArgumentParser(prog="study", description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=positive_int, default=20, help="trials per condition")
    ap.add_argument("--seed", type=nonnegative_int, default=1, help="seed of the draws")
    ap.add_argument("--suites", nargs="+", choices=list(CONDITIONS), default=list(CONDITIONS))
    ap.add_argument("--conditions", nargs="+", help="only these conditions (default: all)")
    ap.add_argument("--duration", type=positive_float, default=5.0,
                    help="simulated seconds per run")
    ap.add_argument("--jobs", type=positive_int, default=1,
                    help="worker processes (pool), CPUs of the local Ray instance (ray)")
    ap.add_argument("--backend", choices=BACKENDS, default="pool",
                    help="where the trials run: a local process pool, or Ray (a local "
                         "instance, or the cluster at --address); the same table either way")
    ap.add_argument("--address", help="--backend ray: the cluster (e.g. HEAD:6379, auto, "
                                      "ray://HEAD:10001)")
    ap.add_argument("--out", default="runs/study", help="output directory")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    known = {c for s in args.suites for c in CONDITIONS[s]()}
    unknown = set(args.conditions or ()) - known
    if unknown:
        ap.error(f"unknown condition(s) {sorted(unknown)}; known: {sorted(known)}")
    if args.address and args.backend != "ray":
        ap.error("--address is for --backend ray")
    try:
        result = run_study(args.suites, args.n, args.seed, args.duration, args.conditions,
                           args.jobs, backend=args.backend, address=args.address)
    except BackendError as exc:
        return fail("study", str(exc))
    print(report(result, Path(args.out), plots=not args.no_plots))
    print(f"study: wrote {args.out}/study.md, study.json"
          + ("" if args.no_plots else " and the plots"), flush=True)
    return 0
if __name__ == "__main__":
    sys.exit(main())
