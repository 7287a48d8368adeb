"""``ros2 run mm_analysis study``: a Monte Carlo robustness study of every law.

Three suites, each a set of conditions (model mismatch and disturbances) with ``N`` random
draws per condition; every law of a suite runs on the *same* draws (seeded per condition and
trial), so the laws are compared pairwise on identical plants:

* ``arm``: the analytic arm (RK4, 1 kHz control, the paper's reference and initial state,
  :mod:`smc_arm_controller.offline`) under payload on link 3 (0 to +100 % of m3), inertia
  scale (+-30 %), joint friction, a constant external torque and sensor noise.
* ``platform``: the unicycle kinematics (a batch of N robots at once,
  :mod:`smc_platform_controller.offline`) from the paper's initial error or random ones,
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
import math
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mm_tools.cli import ArgumentParser, nonnegative_int, positive_float, positive_int

from smc_core import metrics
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

ARM_TOL = 1e-3        # rad: convergence threshold of max_j |e_j| (the paper's scale)
PLATFORM_TOL = 1e-2   # m and rad
ROBOT_ARM_TOL = 1e-2  # rad (PyBullet's contacts and the moving base shake the arm)
#: The kinematic platform suite compares the laws on a unicycle, not on the robot: it keeps
#: the wider bounds its tables in docs/study were computed with.
KINEMATIC_LIMITS = {"v_max": 2.0, "omega_max": 4.0, "lat_accel_max": 0.0}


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


# -- conditions ----------------------------------------------------------------------------------
Draw = Callable[[np.random.Generator], dict[str, Any]]


def _u(rng: np.random.Generator, lo: float, hi: float, n: int | None = None):
    return rng.uniform(lo, hi, n) if n else float(rng.uniform(lo, hi))


def _arm_draws() -> dict[str, Draw]:
    from smc_arm_controller.model import TABLE1

    m3 = TABLE1.m[2]
    parts: dict[str, Draw] = {
        "payload": lambda r: {"payload": _u(r, 0.0, m3)},
        "inertia": lambda r: {"inertia_scale": _u(r, 0.7, 1.3)},
        "friction": lambda r: {"viscous": _u(r, 0.0, 2.0, 3).tolist(),
                               "coulomb": _u(r, 0.0, 2.0, 3).tolist()},
        "disturbance": lambda r: {"disturbance": _u(r, -10.0, 10.0, 3).tolist()},
        "noise": lambda r: {"noise": [1e-3, 1e-2], "noise_seed": int(r.integers(2**31))},
    }
    return {"nominal": lambda r: {}, **parts, "all": _combined(parts)}


def _platform_draws() -> dict[str, Draw]:
    parts: dict[str, Draw] = {
        "initial_error": lambda r: {"e0": [_u(r, -1.0, 1.0), _u(r, -1.0, 1.0),
                                           _u(r, -math.pi / 2, math.pi / 2)]},
        "slip": lambda r: {"slip": _u(r, 0.0, 0.3, 2).tolist()},
        "push": lambda r: {"push_time": _u(r, 2.0, 4.0),
                           "push": [_u(r, -0.3, 0.3), _u(r, -0.3, 0.3), _u(r, -0.5, 0.5)]},
        "noise": lambda r: {"noise": [5e-3, 5e-3, 1e-2], "noise_seed": int(r.integers(2**31))},
    }
    return {"nominal": lambda r: {}, **parts, "all": _combined(parts)}


def _robot_draws() -> dict[str, Draw]:
    from smc_arm_controller.model import TABLE1

    parts: dict[str, Draw] = {
        "payload": lambda r: {"payload": _u(r, 0.0, TABLE1.m[2])},
        "friction": lambda r: {"joint_viscous": _u(r, 0.0, 2.0)},
        "wheel_slip": lambda r: {"wheel_friction": _u(r, 0.4, 0.8)},
        "push": lambda r: {"push_time": _u(r, 1.5, 3.0), "push_force": _u(r, 1000.0, 2000.0),
                           "push_angle": _u(r, -math.pi, math.pi)},
        "noise": lambda r: {"noise": [1e-3, 1e-2, 2e-3, 5e-3],
                            "noise_seed": int(r.integers(2**31))},
    }
    return {"nominal": lambda r: {}, **parts, "all": _combined(parts)}


def _combined(parts: dict[str, Draw]) -> Draw:
    def draw(rng: np.random.Generator) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for d in parts.values():
            out.update(d(rng))
        return out
    return draw


CONDITIONS: dict[str, Callable[[], dict[str, Draw]]] = {
    "arm": _arm_draws, "platform": _platform_draws, "robot": _robot_draws}


def draws(suite: str, condition: str, n: int, seed: int) -> list[dict[str, Any]]:
    """The ``n`` draws of a condition: the same for every law and every run with ``seed``."""
    names = list(CONDITIONS[suite]())
    fn = CONDITIONS[suite]()[condition]
    return [fn(np.random.default_rng([seed, list(CONDITIONS).index(suite),
                                      names.index(condition), k])) for k in range(n)]


# -- trials --------------------------------------------------------------------------------------
def arm_trial(law: str, draw: dict[str, Any], duration: float, dt: float) -> dict[str, float]:
    """One run of the analytic arm; metrics of the true error and the commanded torque."""
    from smc_arm_controller.laws import make_law
    from smc_arm_controller.offline import Plant, gaussian_sensor, simulate
    from smc_arm_controller.reference import PaperReference

    plant = Plant(**{k: v for k, v in draw.items() if k not in ("noise", "noise_seed")})
    measure = (gaussian_sensor(*draw["noise"], seed=draw["noise_seed"])
               if "noise" in draw else None)
    try:
        run = simulate(make_law(law), PaperReference(), plant, duration=duration, dt=dt,
                       control_dt=1e-3, measure=measure)
    except FloatingPointError:
        return {"diverged": 1.0}
    return {"diverged": 0.0,
            "rmse": float(metrics.rms_norm(*run.e.T)),
            "t_conv": metrics.time_to_below(run.t, run.e, ARM_TOL),
            "peak": float(np.abs(run.tau).max()),
            "effort": float(metrics.effort(run.t, run.tau).sum()) / 1e6,
            "chattering": float(metrics.total_variation_rate(run.t, run.tau).sum()) / 1e3}


def platform_batch(law: str, batch: list[dict[str, Any]], duration: float, dt: float
                   ) -> list[dict[str, float]]:
    """All the draws of a condition as one vectorised batch of robots."""
    from smc_platform_controller.laws import make_law
    from smc_platform_controller.offline import PAPER_INITIAL_ERROR, PlatformMismatch, simulate
    from smc_platform_controller.reference import make_reference
    from smc_platform_controller.simulate import batch_metrics

    e0 = np.array([d.get("e0", PAPER_INITIAL_ERROR) for d in batch], dtype=float)
    slip = np.array([d.get("slip", [0.0, 0.0]) for d in batch], dtype=float)
    push_t = np.array([d.get("push_time", np.inf) for d in batch], dtype=float)
    push = np.array([d.get("push", [0.0, 0.0, 0.0]) for d in batch], dtype=float)
    noise = tuple(batch[0].get("noise", (0.0, 0.0, 0.0)))
    mismatch = PlatformMismatch(slip=slip, push_time=push_t, push=push, noise_std=noise,
                                seed=int(batch[0].get("noise_seed", 0)))
    run = simulate(make_law(law, KINEMATIC_LIMITS), make_reference("circle", 0.0, 0.0, 0.0), e0,
                   duration=duration, dt=dt, mismatch=mismatch)
    m = batch_metrics(run, PLATFORM_TOL, PLATFORM_TOL)
    columns = {"rmse": "rmse_pos", "rmse_th": "rmse_the", "t_conv": "t_conv",
               "peak": "peak_omega", "effort": "effort", "chattering": "omega_tv"}
    return [{"diverged": 0.0, **{k: float(m[src][j]) for k, src in columns.items()}}
            for j in range(len(batch))]


def robot_trial(pair: str, draw: dict[str, Any], duration: float, dt: float
                ) -> dict[str, float]:
    """One run of the PyBullet robot with both laws called in-process every ``dt``."""
    import pybullet as pb

    from mm_sim_bridge.world import World, WorldConfig
    from smc_arm_controller.laws import make_law as make_arm
    from smc_arm_controller.offline import PAPER_Q0
    from smc_arm_controller.reference import PaperReference
    from smc_platform_controller.kinematics import kanayama_error, reference_from_error
    from smc_platform_controller.laws import make_law as make_platform
    from smc_platform_controller.offline import PAPER_INITIAL_ERROR
    from smc_platform_controller.reference import make_reference

    pf_name, arm_name = pair.split("+")
    world = World(WorldConfig(dt=dt, payload=draw.get("payload", 0.0), initial_arm=PAPER_Q0,
                              joint_damping=draw.get("joint_viscous", 0.0),
                              joint_coulomb=0.0,
                              wheel_friction=draw.get("wheel_friction", 1.5)))
    try:
        pf_law, arm_law = make_platform(pf_name), make_arm(arm_name)   # the robot's limits
        arm_ref = PaperReference()
        x, y, th = world.state().pose
        pf_ref = make_reference("circle", *map(float, reference_from_error(
            x, y, th, *PAPER_INITIAL_ERROR)))
        rng = np.random.default_rng(draw.get("noise_seed", 0))
        sq, sdq, sp, sth = draw.get("noise", (0.0, 0.0, 0.0, 0.0))
        noisy = any((sq, sdq, sp, sth))
        t_push = draw.get("push_time", math.inf)
        force = draw.get("push_force", 0.0) * np.array(
            [math.cos(draw.get("push_angle", 0.0)), math.sin(draw.get("push_angle", 0.0)), 0.0])
        n = round(duration / dt)
        t = np.arange(n) * dt
        e_arm, e_pf, tau, omega = (np.zeros((n, 3)), np.zeros((n, 2)), np.zeros((n, 3)),
                                   np.zeros(n))
        for k in range(n):
            st = world.state()
            q, dq = st.q[2:], st.dq[2:]
            x, y, th = st.pose
            q_d, dq_d, ddq_d = arm_ref.sample(t[k])
            x_r, y_r, th_r, v_r, w_r, v_dot = pf_ref.sample(t[k])
            error = kanayama_error(x_r, y_r, th_r, x, y, th)   # the true one, recorded
            if noisy:
                q_m = q + sq * rng.standard_normal(3)
                dq_m = dq + sdq * rng.standard_normal(3)
                x_m, y_m = x + sp * rng.standard_normal(), y + sp * rng.standard_normal()
                th_m = th + sth * rng.standard_normal()
                measured = kanayama_error(x_r, y_r, th_r, x_m, y_m, th_m)
            else:
                q_m, dq_m, measured = q, dq, error
            a = arm_law.compute(q_m, dq_m, q_d, dq_d, ddq_d, dt)
            p = pf_law.compute(*measured, v_r, w_r, v_dot, dt)
            e_arm[k], e_pf[k], tau[k], omega[k] = q - q_d, error[:2], a.tau, float(p.omega)
            world.set_wheels(float(p.v), float(p.omega))
            if t_push <= t[k] < t_push + 0.1:
                pb.applyExternalForce(world.robot, -1, force.tolist(), [0.0, 0.0, 0.0],
                                      pb.LINK_FRAME, physicsClientId=world.client)
            world.step(a.tau)
            if not world.is_finite():
                return {"diverged": 1.0}
    finally:
        world.close()
    return {"diverged": 0.0,
            "rmse": float(metrics.rms_norm(*e_pf.T)),
            "rmse_arm": float(metrics.rms_norm(*e_arm.T)),
            "t_conv": metrics.time_to_below(t, e_arm, ROBOT_ARM_TOL),
            "peak": float(np.abs(tau).max()),
            "chattering": float(metrics.total_variation_rate(t, tau).sum()) / 1e3,
            "chattering_w": float(metrics.total_variation_rate(t, omega))}


# -- statistics ----------------------------------------------------------------------------------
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


# -- running -------------------------------------------------------------------------------------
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
              progress: bool = True) -> dict[str, Any]:
    """Every (suite, condition, law) on the same ``n`` draws; returns trials and summaries."""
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

    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [(job, pool.submit(_run, job, duration, dt_arm)) for job in work]
            for job, fut in futures:
                collect(job, fut.result())
    else:
        for job in work:
            collect(job, _run(job, duration, dt_arm))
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
    ap.add_argument("--jobs", type=positive_int, default=1, help="worker processes")
    ap.add_argument("--out", default="runs/study", help="output directory")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    known = {c for s in args.suites for c in CONDITIONS[s]()}
    unknown = set(args.conditions or ()) - known
    if unknown:
        ap.error(f"unknown condition(s) {sorted(unknown)}; known: {sorted(known)}")
    result = run_study(args.suites, args.n, args.seed, args.duration, args.conditions,
                       args.jobs)
    print(report(result, Path(args.out), plots=not args.no_plots))
    print(f"study: wrote {args.out}/study.md, study.json"
          + ("" if args.no_plots else " and the plots"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
