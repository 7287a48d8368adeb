"""The tool in the world, from a bag: the ``ee`` section of the report and its plot (no rclpy).

The arm controller's ``~/state`` carries, while its reference is in task space, the tool's
target and measured pose in the odom frame and their error (``task_*`` fields). The metrics
are those of the controllers' sections, per task axis (``x``, ``y``, ``z`` [m], and ``rx``,
``ry``, ``rz`` [rad] where the orientation is tracked), over the steps whose control status
is OK and whose task error is known; ``t_conv`` is the time after which the tool's distance
to its target stays below 5 mm (and, with the orientation, its angle below 0.01 rad).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smc_core import metrics

#: ``t_conv``'s bounds: position [m], orientation [rad].
THRESHOLD, ORIENTATION_THRESHOLD = 5e-3, 1e-2
STATUS_OK = 0


def ee_arrays(states: list[Any], t0: float = 0.0) -> dict[str, Any] | None:
    """Arrays of the steps with a task-space error, time from ``t0`` (None: the run tracked
    joints only, or its bag predates the task fields)."""
    rows = [m for m in states if m.status == STATUS_OK and len(getattr(m, "task_error", ()))
            and all(map(math.isfinite, m.task_error))]
    if not rows:
        return None
    return {
        "t": np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in rows]) - t0,
        "axes": list(rows[0].task_names), "frame": rows[0].task_frame,
        "reference": np.array([list(m.task_reference) for m in rows]),
        "feedback": np.array([list(m.task_feedback) for m in rows]),
        "error": np.array([list(m.task_error) for m in rows]),
        "status": np.array([m.task_status for m in rows]),
    }


def converged_time(a: dict[str, Any]) -> float:
    """When the tool's distance to the target (and its angle) stays below the thresholds."""
    e = a["error"]
    scaled = np.linalg.norm(e[:, :3], axis=1) / THRESHOLD
    if e.shape[1] > 3:
        scaled = np.maximum(scaled, np.linalg.norm(e[:, 3:], axis=1) / ORIENTATION_THRESHOLD)
    return metrics.time_to_below(a["t"], scaled, 1.0)


def ee_metrics(a: dict[str, Any]) -> dict[str, Any]:
    t, e = a["t"], a["error"]
    t_conv = converged_time(a)
    axes = metrics.error_table(t, e, t_conv, a["axes"])
    statuses = {int(s): int((a["status"] == s).sum()) for s in np.unique(a["status"])}
    return {"frame": a["frame"], "steps": int(t.size), "duration": float(t[-1] - t[0]),
            "threshold": THRESHOLD, "orientation_threshold": ORIENTATION_THRESHOLD,
            "t_conv": t_conv, "final_distance": float(np.linalg.norm(e[-1, :3])),
            "axes": axes, "task_status_steps": statuses}


def plot_ee(a: dict[str, Any], path: str, title: str, base_xy: np.ndarray | None = None
            ) -> None:
    """The tool's path against its target in the odom frame seen from above (with the base's
    path, ``base_xy``, where known), and the tool's distance to the target over time (log
    scale, the 5 mm line)."""
    from mm_tools.cli import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.5))
    ref, fb = a["reference"], a["feedback"]
    ax[0].plot(ref[:, 0], ref[:, 1], "r--", label="target")
    ax[0].plot(fb[:, 0], fb[:, 1], "b", lw=1.0, label="tool")
    ax[0].plot(fb[0, 0], fb[0, 1], "bo", ms=4)
    if base_xy is not None:
        ax[0].plot(base_xy[:, 0], base_xy[:, 1], color="0.6", lw=1.0, label="base")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set_xlabel(f"x [m] ({a['frame']})")
    ax[0].set_ylabel(f"y [m] ({a['frame']})")
    ax[0].set_title("the tool in the world, top view")
    dist = np.linalg.norm(a["error"][:, :3], axis=1)
    ax[1].semilogy(a["t"], np.maximum(dist, 1e-9), "b", label="|p - p_target| [m]")
    if a["error"].shape[1] > 3:
        ax[1].semilogy(a["t"], np.maximum(np.linalg.norm(a["error"][:, 3:], axis=1), 1e-9),
                       "g", label="orientation error [rad]")
    ax[1].axhline(THRESHOLD, color="k", ls=":", label="5 mm")
    ax[1].set_xlabel("t [s]")
    ax[1].set_title("the tool's error")
    for x in ax:
        x.grid(True)
        x.legend(fontsize=8)
    save_figure(fig, path, title)
