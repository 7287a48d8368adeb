"""The sim's services: ``~/reset`` (a new run at t = 0), ``~/pause`` and ``~/step``."""

from __future__ import annotations

from typing import Any

from std_srvs.srv import SetBool, Trigger

#: The sim's answer while a run is held at its end (``on_duration: pause``).
ENDED = "the run reached its duration (on_duration: pause): ~/reset starts the next"


def serve(node: Any) -> None:
    """Create the three services of the sim ``node`` (a :class:`~.sim_node.SimNode`)."""
    node.create_service(Trigger, "~/reset", lambda req, res: on_reset(node, res))
    node.create_service(SetBool, "~/pause", lambda req, res: on_pause(node, req, res))
    node.create_service(Trigger, "~/step", lambda req, res: on_step(node, res))


def on_reset(node: Any, res: Any) -> Any:
    """``~/reset``: the world at t = 0 and a new run: its steps, counts and timer start over
    (a reset on divergence, within a run, keeps the run's)."""
    node.reset_world()
    node.steps, node.ended = 0, False
    node.lockstep.restart()
    node.inputs.restart_counts()
    node.timer.restart()
    res.success, res.message = True, "world reset to the initial state (t = 0)"
    return res


def pause(node: Any, on: bool) -> str:
    """``~/pause``: the gate set, and one line when that changed it, with the world's time."""
    was = node.gate.paused
    message = node.gate.pause(on)
    if was != node.gate.paused:
        node.get_logger().info(f"sim: {'resumed' if was else 'paused'} at t = "
                               f"{node.world.t:.3f} s (~/pause)")
    return message


def on_pause(node: Any, req: Any, res: Any) -> Any:
    res.success, res.message = True, pause(node, bool(req.data))
    if node.ended and not req.data:
        res.message += f"; {ENDED}"
    return res


def on_step(node: Any, res: Any) -> Any:
    if node.ended:
        res.success, res.message = False, ENDED
    else:
        res.success, res.message = node.gate.request_step()
    return res
