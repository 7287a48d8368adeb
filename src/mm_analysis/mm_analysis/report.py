"""``ros2 run mm_analysis report runs/NAME [--out DIR] [--json]``: analyse a run.

Decodes the bag (a rosbag2 bag directory or a bare MCAP file with the suite's topics; a file
cut short by a crash is read up to the damage, with a warning naming how much that was),
prints a table per controller from its ``~/state`` messages and writes PNG
plots: the paper's Figures 4-5 (x_r vs x, y_r vs y), 6-8 (each joint desired vs achieved), the
XY path, errors, sliding variables and commands; with a task-space reference the tool's path
against its target in the odom frame and its error (:mod:`mm_analysis.ee`, the ``ee`` section).

One time base in every section (and the plots): seconds from ``t0``, the earliest stamp of
the controllers' states and the odometry in the bag (0 for a run recorded from its start;
a bag recorded from a running system starts at its sim or ROS time), said in the header.

Metrics (per axis; computed from the steps with status OK, time from the state stamps):
``rmse``, ``iae``, ``ise``, ``t_conv`` (first time after which |e| stays below the threshold:
1e-3 rad for the arm, 1e-2 for the platform), ``max_after_conv`` (max |e| after t_conv),
``effort`` (integral of u^2), ``chattering`` (total variation of u per second),
``saturated_fraction`` (share of steps at a limit). With ``/odom`` in the bag: the base's
largest tilt (``base``: ``max_tilt`` [rad], ``t_max_tilt`` [s]; from ``/ground_truth/odom``
where the bag has it: odometry from the wheels is planar) and, with both, how far the odom
frame drifted from the ground truth (``base.drift``: ``final_m``, ``max_m``, ``final_rad``,
``max_rad`` at their common stamps). With ``/ground_truth/joint_states`` (beside quantised or
noisy joint states) the arm's error against the truth, the reference less the true position
at the state's stamp (``arm.truth``: ``t_conv``, ``max_after_conv``, ``final_abs``): what the
controller reports is its estimate's error, which an encoder's count hides.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mm_tools.cli import ArgumentParser, existing_file, fail

from mm_analysis.ee import ee_arrays, ee_metrics, plot_ee
from mm_bag.reader import NotABagError
from smc_core import metrics

ARM_STATE, PLATFORM_STATE = "/arm_controller/state", "/platform_controller/state"
ODOM, TRUTH = "/odom", "/ground_truth/odom"
JOINT_TRUTH = "/ground_truth/joint_states"
THRESHOLDS = {"arm": 1e-3, "platform": 1e-2}
STATUS_OK = 0


#: What the report decodes, and with the 3D page (decoding is most of their time: the bag's
#: /tf, twice as many messages as the joint states, is counted, not decoded).
REPORT_TOPICS = (ARM_STATE, PLATFORM_STATE, ODOM, TRUTH, JOINT_TRUTH)
VIEW_TOPICS = (*REPORT_TOPICS, "/joint_states", "/robot_description")


def read_messages(path: str | Path, topics: Sequence[str] | None = None,
                  warnings: list[str] | None = None, counts: dict[str, int] | None = None
                  ) -> dict[str, list[tuple[int, Any]]]:
    """``{topic: [(log_time_ns, decoded message), ...]}`` of a bag directory or ``.mcap``
    file (decoded with mcap_ros2) for ``topics`` (default: all); what a crash left is read up
    to the damage, with a line in ``warnings``; ``counts`` gets every topic's message count.
    Raises :class:`~mm_bag.reader.NotABagError`."""
    from mm_bag.reader import decoder, read_bag

    contents = read_bag(path)
    if warnings is not None:
        warnings.extend(contents.warnings)
    wanted = set(contents.types if topics is None else topics) & set(contents.types)
    decoders = {t: decoder(contents, t) for t in wanted}
    out: dict[str, list[tuple[int, Any]]] = {}
    for m in contents.messages:
        if counts is not None:
            counts[m.topic] = counts.get(m.topic, 0) + 1
        if m.topic in wanted:
            out.setdefault(m.topic, []).append((m.log_ns, decoders[m.topic](m.data)))
    return out


def _stamp(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def time_origin(msgs: dict[str, list[tuple[int, Any]]]) -> float:
    """``t0``, the report's time base: the earliest header stamp of the controllers' states
    and the odometry among a bag's decoded messages (each topic in time order); 0 without
    any."""
    firsts = [min(_stamp(m) for _, m in msgs[t][:50])
              for t in (ARM_STATE, PLATFORM_STATE, ODOM) if msgs.get(t)]
    return min(firsts) if firsts else 0.0


def state_arrays(states: list[Any], t0: float = 0.0) -> dict[str, np.ndarray] | None:
    """Arrays of the OK steps of a controller's SlidingModeState stream, time from ``t0``."""
    ok = [m for m in states if m.status == STATUS_OK]
    if not ok:
        return None
    return {
        "t": np.array([_stamp(m) for m in ok]) - t0,
        "reference": np.array([list(m.reference) for m in ok]),
        "feedback": np.array([list(m.feedback) for m in ok]),
        "error": np.array([list(m.error) for m in ok]),
        "sliding": np.array([list(m.sliding_variable) for m in ok]),
        "output": np.array([list(m.output) for m in ok]),
        "saturated": np.array([list(m.saturated) for m in ok], dtype=bool),
        "axes": list(ok[0].axis_names), "outputs": list(ok[0].output_names),
        "law": ok[0].law,
        "not_ok": {int(s): sum(1 for m in states if m.status == s)
                   for s in {m.status for m in states} if s != STATUS_OK},
    }


def controller_metrics(a: dict[str, Any], threshold: float) -> dict[str, Any]:
    t, e, u = a["t"], a["error"], a["output"]
    t_conv = metrics.time_to_below(t, e, threshold)
    per_axis = metrics.error_table(t, e, t_conv, a["axes"])
    per_output = {name: {"effort": float(metrics.effort(t, u)[i]),
                         "chattering": float(metrics.total_variation_rate(t, u)[i]),
                         "peak_abs": float(np.abs(u[:, i]).max()),
                         "saturated_fraction": float(metrics.fraction_true(t, a["saturated"])[i])}
                  for i, name in enumerate(a["outputs"])}
    return {"law": a["law"], "steps": int(t.size), "duration": float(t[-1] - t[0]),
            "threshold": threshold, "t_conv": t_conv, "axes": per_axis, "outputs": per_output,
            "steps_not_ok": a["not_ok"]}


def analyse(path: str | Path, msgs: dict[str, list[tuple[int, Any]]] | None = None,
            topics: Sequence[str] = REPORT_TOPICS
            ) -> tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]]:
    """Metrics and arrays per controller; ``result["warnings"]`` names damaged files;
    ``msgs`` gets the decoded messages of ``topics`` (:data:`VIEW_TOPICS` for the 3D page)."""
    warnings: list[str] = []
    counts: dict[str, int] = {}
    read = read_messages(path, topics, warnings, counts)
    if msgs is not None:
        msgs.update(read)
    msgs = read
    result: dict[str, Any] = {"bag": str(path), "warnings": warnings,
                              "message_counts": dict(sorted(counts.items()))}
    arrays: dict[str, dict[str, np.ndarray]] = {}
    streams = {t: [m for _, m in msgs.get(t, [])] for t in REPORT_TOPICS}
    t0 = result["t0"] = time_origin(msgs)
    for key, topic in (("arm", ARM_STATE), ("platform", PLATFORM_STATE)):
        a = state_arrays(streams[topic], t0)
        if a is not None:
            arrays[key] = a
            result[key] = controller_metrics(a, THRESHOLDS[key])
    truth = true_error(streams[ARM_STATE], streams[JOINT_TRUTH], t0)
    if truth is not None and "arm" in result:
        result["arm"]["truth"] = truth
    tilt = base_tilt(streams[TRUTH] or streams[ODOM], t0)
    if tilt is not None:
        result["base"] = {**tilt, "tilt_from": TRUTH if streams[TRUTH] else ODOM}
        drift = odom_drift(streams[ODOM], streams[TRUTH])
        if drift is not None:
            result["base"]["drift"] = drift
    ee = ee_arrays(streams[ARM_STATE], t0)
    if ee is not None:
        arrays["ee"] = ee
        result["ee"] = ee_metrics(ee)
    return result, arrays


def true_error(states: list[Any], truths: list[Any], t0: float = 0.0
               ) -> dict[str, Any] | None:
    """The arm's error against the ground truth: each OK state's reference less the true
    positions of its axes at its stamp; None without both (or no common stamp)."""
    if not truths:
        return None
    truth = {_stamp(m): m for m in truths}
    t, e = [], []
    for m in states:
        j = truth.get(_stamp(m)) if m.status == STATUS_OK else None
        if j is None:
            continue
        where = {n: i for i, n in enumerate(j.name)}
        if not all(n in where for n in m.axis_names):
            continue
        t.append(_stamp(m) - t0)
        e.append([r - j.position[where[n]] for r, n in zip(m.reference, m.axis_names,
                                                             strict=True)])
    if not t:
        return None
    ta, ea = np.array(t), np.array(e)
    t_conv = metrics.time_to_below(ta, ea, THRESHOLDS["arm"])
    after = (float(metrics.max_after(ta, ea, t_conv).max()) if math.isfinite(t_conv)
             else math.nan)   # as the per-axis tables (metrics.error_table)
    return {"t_conv": t_conv, "max_after_conv": after,
            "final_abs": float(np.abs(ea[-1]).max()), "samples": int(ta.size)}


def base_tilt(odoms: list[Any], t0: float = 0.0) -> dict[str, float] | None:
    """The base's largest tilt from upright (roll and pitch together: the angle between its z
    axis and the vertical, from /odom's orientation) and when (from ``t0``); None without
    odometry."""
    if not odoms:
        return None
    q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                   m.pose.pose.orientation.z, m.pose.pose.orientation.w] for m in odoms])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    tilt = np.arccos(np.clip(1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2), -1.0, 1.0))
    i = int(np.argmax(tilt))
    return {"max_tilt": float(tilt[i]), "t_max_tilt": _stamp(odoms[i]) - t0,
            "samples": len(odoms)}


def _planar(m: Any) -> tuple[float, float, float]:
    from smc_core.functions import yaw_from_quaternion

    p, q = m.pose.pose.position, m.pose.pose.orientation
    return p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)


def odom_drift(odoms: list[Any], truths: list[Any]) -> dict[str, float] | None:
    """How far the odometry's pose is from the ground truth's at their common stamps: the
    distance [m] and the heading difference [rad], at the last and the largest; None without
    both."""
    truth = {_stamp(m): m for m in truths}
    pairs = [(_planar(m), _planar(truth[_stamp(m)])) for m in odoms if _stamp(m) in truth]
    if not pairs:
        return None
    dist = [math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in pairs]
    head = [abs(math.remainder(a[2] - b[2], 2.0 * math.pi)) for a, b in pairs]
    return {"final_m": dist[-1], "max_m": max(dist), "final_rad": head[-1],
            "max_rad": max(head), "samples": len(pairs)}


def format_tables(result: dict[str, Any]) -> str:
    from mm_tools.cli import markdown_rows

    out = [f"times in s from t0 = {result.get('t0', 0.0):.3f} s, the bag's first stamp "
           "(states and odometry)"]
    for key in ("platform", "arm"):
        if key not in result:
            out.append(f"{key}: no {key} controller states in the bag")
            continue
        r = result[key]
        out.append(f"### {key} controller: law '{r['law']}', {r['steps']} steps over "
                   f"{r['duration']:.3f} s, time to |e| < {r['threshold']:g}: "
                   f"{r['t_conv']:.3f} s" + (f"; steps not OK: {r['steps_not_ok']}"
                                              if r["steps_not_ok"] else ""))
        out.append(markdown_rows(
            ["axis", "RMSE", "IAE", "ISE", "max |e| after conv.", "final |e|"],
            [[n, v["rmse"], v["iae"], v["ise"], v["max_after_conv"], v["final_abs"]]
             for n, v in r["axes"].items()]))
        out.append(markdown_rows(
            ["command", "effort (int u^2 dt)", "chattering (TV/s)", "peak |u|",
             "time at saturation"],
            [[n, v["effort"], v["chattering"], v["peak_abs"], v["saturated_fraction"]]
             for n, v in r["outputs"].items()]))
        if "truth" in r:
            g = r["truth"]
            out.append(f"against the ground truth ({JOINT_TRUTH}): time to |e| < "
                       f"{r['threshold']:g}: {g['t_conv']:.3f} s, max |e| after it "
                       f"{g['max_after_conv']:.2e}, final {g['final_abs']:.2e} "
                       f"({g['samples']} states)")
    if "base" in result:
        b = result["base"]
        out.append(f"the base's largest tilt: {b['max_tilt']:.4f} rad at t = "
                   f"{b['t_max_tilt']:.3f} s (from {b.get('tilt_from', ODOM)})")
        if "drift" in b:
            d = b["drift"]
            out.append(f"the odom frame's drift from the ground truth: final {d['final_m']:.4f}"
                       f" m, {d['final_rad']:.4f} rad (largest {d['max_m']:.4f} m, "
                       f"{d['max_rad']:.4f} rad; {d['samples']} samples)")
    if "ee" in result:
        r = result["ee"]
        out.append(f"### the tool in the world ({r['frame']}): {r['steps']} steps, time to "
                   f"|p - p_target| < {r['threshold'] * 1e3:g} mm: {r['t_conv']:.3f} s, "
                   f"final {r['final_distance']:.2e} m")
        out.append(markdown_rows(
            ["axis", "RMSE", "IAE", "ISE", "max |e| after conv.", "final |e|"],
            [[n, v["rmse"], v["iae"], v["ise"], v["max_after_conv"], v["final_abs"]]
             for n, v in r["axes"].items()]))
    return "\n\n".join(out)


def write_plots(arrays: dict[str, dict[str, np.ndarray]], out_dir: str | Path) -> list[Path]:
    """PNG plots, drawn by the same functions as the offline simulators' plots."""
    from smc_arm_controller.rollout import ArmRun
    from smc_arm_controller.simulate import plot_run as plot_arm
    from smc_platform_controller.rollout import PlatformRun
    from smc_platform_controller.simulate import plot_run as plot_platform

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if "platform" in arrays:
        a = arrays["platform"]
        n = a["t"].size
        col = lambda x: np.asarray(x, dtype=float).reshape(n, 1)  # noqa: E731
        ref = np.zeros((n, 6))
        ref[:, :3] = a["reference"]
        run = PlatformRun(t=a["t"], ref=ref, x=col(a["feedback"][:, 0]),
                          y=col(a["feedback"][:, 1]), th=col(a["feedback"][:, 2]),
                          xe=col(a["error"][:, 0]), ye=col(a["error"][:, 1]),
                          the=col(a["error"][:, 2]), v=col(a["output"][:, 0]),
                          omega=col(a["output"][:, 1]), singular=np.zeros((n, 1), bool),
                          saturated=a["saturated"].any(axis=1).reshape(n, 1))
        path = out / "platform.png"
        plot_platform(run, str(path), f"platform law '{a['law']}' (from the bag)")
        written.append(path)
    if "arm" in arrays:
        a = arrays["arm"]
        run = ArmRun(t=a["t"], q_d=a["reference"], q=a["feedback"],
                     dq=np.full_like(a["feedback"], np.nan), e=a["error"], s=a["sliding"],
                     tau=a["output"], saturated=a["saturated"])
        path = out / "arm.png"
        plot_arm(run, str(path), f"arm law '{a['law']}' (from the bag)")
        written.append(path)
    if "ee" in arrays:
        path = out / "ee.png"
        base = arrays["platform"]["feedback"][:, :2] if "platform" in arrays else None
        plot_ee(arrays["ee"], str(path), "the tool in the world (from the bag)", base)
        written.append(path)
    return written


def default_plot_dir(bag: str | Path) -> Path:
    """Plots go into a bag directory, or beside a ``.mcap`` file (``NAME/``)."""
    p = Path(bag)
    return p if p.is_dir() else p.with_suffix("")


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def main(argv: Sequence[str] | None = None) -> int:
    ap = ArgumentParser(prog="report", description=__doc__.split("\n")[0])
    ap.add_argument("bag", type=existing_file,
                    help="a bag directory (metadata.yaml and .mcap files) or a .mcap file")
    ap.add_argument("--out", help="directory for the PNG plots (default: next to the bag)")
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON only")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--html", action="store_true",
                    help="also write view.html: the run in 3D, one file that opens from "
                         "file:// (next to the plots)")
    args = ap.parse_args(argv)
    msgs: dict[str, list[tuple[int, Any]]] = {}
    try:
        result, arrays = analyse(args.bag, msgs, VIEW_TOPICS if args.html else REPORT_TOPICS)
    except NotABagError as exc:
        return fail("report", f"{exc}")
    for line in result["warnings"]:
        print(f"report: warning: {line}", file=sys.stderr)
    if not arrays:
        print(f"report: {args.bag} holds no controller states (topics: "
              f"{', '.join(result['message_counts']) or 'none'})", file=sys.stderr)
        return 1
    plots = [] if args.no_plots else write_plots(
        arrays, args.out or default_plot_dir(args.bag))
    result["plots"] = [str(p) for p in plots]
    if args.html:
        from mm_analysis.view import write_view

        out = Path(args.out or default_plot_dir(args.bag))
        out.mkdir(parents=True, exist_ok=True)
        try:
            result["view"] = str(write_view(msgs, out, Path(args.bag).name))
        except ValueError as exc:
            return fail("report", f"--html: {exc}")
    if args.json:
        print(json.dumps(_json_safe(result), indent=2))
    else:
        print(format_tables(result))
        print("\nmessages per topic: " + ", ".join(f"{k} {v}"
                                                  for k, v in result["message_counts"].items()))
        for p in plots:
            print(f"plot: {p}")
        if "view" in result:
            print(f"view: {result['view']} (the run in 3D: open it in a browser; "
                  "#t=SECONDS for a time)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
