"""``ros2 run mm_sim_bridge report runs/NAME.mcap [--out DIR] [--json]``: analyse a run.

Decodes the bag (any rosbag2 MCAP with the suite's topics; a file cut short by a crash is read
chunk by chunk), prints a table per controller from its ``~/state`` messages and writes PNG
plots: the paper's Figures 4-5 (x_r vs x, y_r vs y), 6-8 (each joint desired vs achieved), the
XY path, errors, sliding variables and commands.

Metrics (per axis; computed from the steps with status OK, time from the state stamps):
``rmse``, ``iae``, ``ise``, ``t_conv`` (first time after which |e| stays below the threshold:
1e-3 rad for the arm, 1e-2 for the platform), ``max_after_conv`` (max |e| after t_conv),
``effort`` (integral of u^2), ``chattering`` (total variation of u per second),
``saturated_fraction`` (share of steps at a limit).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smc_core import metrics

ARM_STATE, PLATFORM_STATE = "/arm_controller/state", "/platform_controller/state"
THRESHOLDS = {"arm": 1e-3, "platform": 1e-2}
STATUS_OK = 0


def read_messages(path: str | Path, topics: Sequence[str] | None = None
                  ) -> dict[str, list[tuple[int, Any]]]:
    """``{topic: [(log_time_ns, decoded message), ...]}`` decoded with mcap_ros2."""
    from mcap.reader import NonSeekingReader, make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[tuple[int, Any]]] = {}
    with open(path, "rb") as fh:
        try:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            items = list(reader.iter_decoded_messages(topics=topics))
        except Exception:
            fh.seek(0)
            reader = NonSeekingReader(fh, decoder_factories=[DecoderFactory()])
            items = []
            try:   # file order (log-time order would read to the end before yielding)
                for item in reader.iter_decoded_messages(topics=topics, log_time_order=False):
                    items.append(item)
            except Exception:   # a truncated tail ends the readable part
                pass
            items.sort(key=lambda item: item[2].log_time)
    for _schema, channel, message, decoded in items:
        out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _stamp(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def state_arrays(states: list[Any]) -> dict[str, np.ndarray] | None:
    """Arrays of the OK steps of a controller's SlidingModeState stream."""
    ok = [m for m in states if m.status == STATUS_OK]
    if not ok:
        return None
    return {
        "t": np.array([_stamp(m) for m in ok]),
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
    after = (metrics.max_after(t, e, t_conv) if math.isfinite(t_conv)
             else np.full(e.shape[1], np.nan))
    per_axis = {name: {"rmse": float(metrics.rmse(t, e)[i]), "iae": float(metrics.iae(t, e)[i]),
                       "ise": float(metrics.ise(t, e)[i]),
                       "max_after_conv": float(after[i]),
                       "final_abs": float(abs(e[-1, i]))}
                for i, name in enumerate(a["axes"])}
    per_output = {name: {"effort": float(metrics.effort(t, u)[i]),
                         "chattering": float(metrics.total_variation_rate(t, u)[i]),
                         "peak_abs": float(np.abs(u[:, i]).max()),
                         "saturated_fraction": float(metrics.fraction_true(t, a["saturated"])[i])}
                  for i, name in enumerate(a["outputs"])}
    return {"law": a["law"], "steps": int(t.size), "duration": float(t[-1] - t[0]),
            "threshold": threshold, "t_conv": t_conv, "axes": per_axis, "outputs": per_output,
            "steps_not_ok": a["not_ok"]}


def analyse(path: str | Path) -> tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]]:
    msgs = read_messages(path)
    result: dict[str, Any] = {"bag": str(path),
                              "message_counts": {k: len(v) for k, v in sorted(msgs.items())}}
    arrays: dict[str, dict[str, np.ndarray]] = {}
    for key, topic in (("arm", ARM_STATE), ("platform", PLATFORM_STATE)):
        a = state_arrays([m for _, m in msgs.get(topic, [])])
        if a is not None:
            arrays[key] = a
            result[key] = controller_metrics(a, THRESHOLDS[key])
    return result, arrays


def format_tables(result: dict[str, Any]) -> str:
    from smc_core.cli import markdown_rows

    out = []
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
    return "\n\n".join(out)


def write_plots(arrays: dict[str, dict[str, np.ndarray]], out_dir: str | Path) -> list[Path]:
    """PNG plots, drawn by the same functions as the offline simulators' plots."""
    from smc_arm_controller.offline import ArmRun
    from smc_arm_controller.simulate import plot_run as plot_arm
    from smc_platform_controller.offline import PlatformRun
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
    return written


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="report", description=__doc__.split("\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--out", help="directory for the PNG plots (default: next to the bag)")
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON only")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    if not Path(args.bag).is_file():
        print(f"report: no such bag {args.bag}", file=sys.stderr)
        return 2
    result, arrays = analyse(args.bag)
    plots = [] if args.no_plots else write_plots(
        arrays, args.out or Path(args.bag).with_suffix(""))
    result["plots"] = [str(p) for p in plots]
    if args.json:
        print(json.dumps(_json_safe(result), indent=2))
    else:
        print(format_tables(result))
        print("\nmessages per topic: " + ", ".join(f"{k} {v}"
                                                  for k, v in result["message_counts"].items()))
        for p in plots:
            print(f"plot: {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
