"""The paper scenario (or another robot's, by its parameters) closed over DDS in lockstep (sim,
platform_controller, arm_controller as three processes) and in-process, shared by the
closed-loop tests and the lockstep stress test."""

from __future__ import annotations

import signal
from collections.abc import Sequence

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sim_helpers import resume, t_of, trigger

from mm_bringup import scenario
from mm_bringup.demo import matched_subscribers
from mm_interfaces.msg import SlidingModeState

BIG = QoSProfile(depth=50000, reliability=ReliabilityPolicy.RELIABLE,
                 history=HistoryPolicy.KEEP_LAST)


def ok(states) -> list:
    """The controller states computed on a state input (not safe outputs)."""
    return [s for s in states if s.status == SlidingModeState.STATUS_OK]


def last_ok(states):
    """The latest OK state received, or None."""
    return next((s for s in reversed(states) if s.status == SlidingModeState.STATUS_OK), None)


def paper_params(duration: float = 0.0, platform_law: str = "smc", arm_law: str = "ntsm",
                 sim: dict | None = None, platform: dict | None = None,
                 arm: dict | None = None) -> tuple[dict, dict, dict]:
    """The paper scenario's (platform, arm, sim) parameters, the commands stamped (as the demo
    runs them); ``sim``, ``platform``, ``arm``: more parameters of each."""
    return scenario.stamped(scenario.platform_params(platform_law, **(platform or {})),
                            scenario.arm_params(arm_law, **(arm or {})),
                            scenario.sim_params(duration, **(sim or {})))


def start_controllers(procs, pf_params: dict, arm_params: dict) -> tuple:
    """The platform and arm controller processes, started in ``procs``."""
    return (procs.start("smc_platform_controller", "platform_controller", params=pf_params),
            procs.start("smc_arm_controller", "arm_controller", params=arm_params))


def run_loop(procs, probe, duration: float, platform_law: str = "smc", arm_law: str = "ntsm",
             sim_params: dict | None = None, during=None, platform: dict | None = None,
             arm: dict | None = None, controllers: tuple | None = None,
             params: tuple | None = None, recorded: Sequence[str] = ()):
    """The three processes in lockstep for ``duration``, their commands stamped (as the
    demo's); ``during(sim, arm, joints, pf)`` runs while they do; ``platform``, ``arm``: more
    parameters of the controllers. ``controllers``: the ``(platform, arm)`` processes of an
    earlier run of the same parameters, kept (the sim restarts; the controllers start over on
    its clock going back, as a fresh start would), else both are started in ``procs``.
    ``params``: the three nodes' parameters (:func:`paper_params`' order) instead of the
    paper scenario's; ``recorded``: the command topics this probe subscribed to already,
    their writers then matched to it too before the run starts (it records every step)."""
    rig = KeptLoop(procs, probe, duration, platform_law, arm_law, sim_params, platform, arm,
                   controllers, params, recorded, kept=False)
    return rig.run(during)


class KeptLoop:
    """:func:`run_loop`'s processes; with ``kept``, the sim is kept after the run
    (``on_duration: pause``) and :meth:`run` runs again on the same three processes: the sim
    reset (``~/reset``), the probe's lists emptied (its readers stay matched)."""

    def __init__(self, procs, probe, duration: float, platform_law: str = "smc",
                 arm_law: str = "ntsm", sim_params: dict | None = None,
                 platform: dict | None = None, arm: dict | None = None,
                 controllers: tuple | None = None, params: tuple | None = None,
                 recorded: Sequence[str] = (), kept: bool = True) -> None:
        self.probe, self.duration, self.kept, self.runs = probe, duration, kept, 0
        self.arm_states = probe.subscribe("/arm_controller/state", SlidingModeState, qos=BIG)
        self.pf_states = probe.subscribe("/platform_controller/state", SlidingModeState,
                                         qos=BIG)
        self.joints = probe.subscribe("/joint_states", JointState, qos=BIG)
        pf_params, arm_params, sim_params = params or paper_params(
            duration, platform_law, arm_law, sim_params, platform, arm)
        sim_params = {**sim_params, "start_paused": True,
                      **({"on_duration": "pause"} if kept else {})}
        self.pf, self.arm = controllers or start_controllers(procs, pf_params, arm_params)
        probe.wait_for_publishers("/cmd_vel", timeout=30.0)
        probe.wait_for_publishers("/effort_controller/commands", timeout=30.0)
        self.sim = procs.start("mm_sim_bridge", "sim", params=sim_params)
        self._matched(pf_params, arm_params, sim_params, recorded)

    def _matched(self, pf_params: dict, arm_params: dict, sim_params: dict,
                 recorded: Sequence[str]) -> None:
        """Until this probe sees the sim's publishers and the sim's /joint_states writer has
        matched this probe and the arm controller, so the probe records every step."""
        probe, sim, pf, arm = self.probe, self.sim, self.pf, self.arm
        probe.wait_for_publishers("/joint_states", timeout=30.0)
        probe.wait_for_subscribers("/cmd_vel", timeout=30.0)
        readers = 3 if pf_params.get("stability.enabled", True) else 2
        probe.wait_until(lambda: matched_subscribers(sim.output()).get("/joint_states", 0)
                         >= readers, 30.0, "the sim's /joint_states matched to its readers")
        if readers == 3:
            probe.wait_until(lambda: "stability: the robot's margins" in pf.output(), 30.0,
                             "the platform controller's margins from the sim's URDF")
        # Every writer matched the arm controller's base-motion inputs (the demo's
        # connections), and a model from the URDF built before the first state (the demo's
        # wait too).
        from mm_bringup.demo import URDF_TAKEN, connections

        if arm_params.get("model") == "pinocchio":
            probe.wait_until(lambda: URDF_TAKEN in arm.output(), 30.0, "the arm's URDF model")

        _, writers = connections(pf_params, arm_params, sim_params)
        wanted = [(p, t, writers[w][t] - (t not in recorded))   # this probe: the recorder's
                  for p, w, t in ((sim, "sim", "/odom"), (pf, "platform", "/cmd_vel"),
                                  (sim, "sim", "/cmd_vel_out"),
                                  (arm, "arm", "/effort_controller/commands"))
                  if t in writers[w]]
        probe.wait_until(lambda: all(matched_subscribers(p.output()).get(t, 0) >= n
                                     for p, t, n in wanted), 30.0,
                         "the base-motion inputs and the recorded commands matched")

    def run(self, during=None, sim_set: dict | None = None):
        """One run (after the first, on the kept processes: the sim reset, ``sim_set``
        parameters set on it); returns :func:`run_loop`'s ``(sim, arm OK states, platform OK
        states, joint states)``, the sim's output of this run in :attr:`output`."""
        probe, sim = self.probe, self.sim
        if self.runs:
            for box in (self.arm_states, self.pf_states, self.joints):
                box.clear()
            assert trigger(probe, "/sim/reset").success
        if sim_set:
            results = probe.set_parameters("/sim", sim_set)
            assert all(r.successful for r in results), [r.reason for r in results]
        self._start = len(sim.output())
        resume(probe)
        if during is not None:
            during(sim, self.arm, self.joints, self.pf)
        probe.wait_until(self.ended, 240.0, "the end of the run")
        if self.kept:
            assert sim.alive(), sim.output()
        else:
            rc = sim.wait(timeout=5.0)
            assert rc == 0, sim.output()
        self.runs += 1
        self.output = sim.output()[self._start:]
        self._finished()
        return sim, ok(self.arm_states), ok(self.pf_states), self.joints

    def ended(self) -> bool:
        """Has the run begun by :meth:`run` ended (the sim's line of its end, or its exit)?"""
        return not self.sim.alive() or (
            self.kept and "reached after" in self.sim.output()[self._start:])

    def _finished(self) -> None:
        arm_states, pf_states, duration = self.arm_states, self.pf_states, self.duration
        self.probe.wait_until(lambda: all(s is not None and t_of(s) >= duration - 1e-6
                                          for s in (last_ok(pf_states), last_ok(arm_states))),
                              30.0, "final controller states")
        assert "(0 lockstep timeouts," in self.output
        assert " 0 on a command of another state)" in self.output   # each step on its answer
        # After the sim stopped, both controllers' watchdogs trip (stale state input).
        self.probe.wait_until(lambda: any(s.status == SlidingModeState.STATUS_WATCHDOG
                                          for s in pf_states + arm_states), 10.0,
                              "watchdog states")


def by_stamp(joints) -> dict[float, tuple]:
    out: dict[float, tuple] = {}
    for m in joints:
        out.setdefault(round(t_of(m), 6), (tuple(m.position), tuple(m.velocity)))
    return out


def held_up(probe, proc, seconds: float) -> None:
    """Stop ``proc`` (SIGSTOP: the scheduler, a debugger) for ``seconds`` of wall time, the
    probe spinning meanwhile."""
    proc.signal(signal.SIGSTOP)
    try:
        probe.spin(seconds)
    finally:
        proc.signal(signal.SIGCONT)


def in_process(duration: float, platform_law: str = "smc", arm_law: str = "ntsm",
               sim_params: dict | None = None, platform: dict | None = None,
               arm: dict | None = None, params: tuple | None = None,
               wanted: tuple[str, ...] = ("arm", "platform", "joints")
               ) -> tuple[list, list, dict[float, tuple]]:
    """:func:`run_loop`'s run without processes or middleware (the nodes closed in lockstep
    in this process, :func:`inprocess.closed_loop`): the OK states of the arm and platform
    controllers, and the sim's states by stamp (up to the last step's, before the final
    state). ``params``: the three nodes' parameters instead of the paper scenario's, as
    :func:`run_loop`'s; an arm on ``model: pinocchio`` gets the sim's URDF too, and its model
    from it is checked. The DDS run gives the same run bit for bit (test_closed_loop's
    determinism tests check it), so a test of the physics alone runs here. ``wanted``: the
    streams to return (the others come back empty: not kept, not decoded; decoding is a good
    part of a run's cost, 50-100 us a message)."""
    from inprocess import closed_loop

    pf_params, arm_params, sim_params = params or paper_params(
        duration, platform_law, arm_law, sim_params, platform, arm)
    urdf_model = arm_params.get("model") == "pinocchio"
    streams = {"arm": ("/arm_controller/state", SlidingModeState),
               "platform": ("/platform_controller/state", SlidingModeState),
               "joints": ("/joint_states", JointState)}
    types = dict(streams[w] for w in wanted)
    with closed_loop(sim_params, pf_params, arm_params, duration, keep=tuple(types),
                     describe=("platform", "arm") if urdf_model else ("platform",)) as (
            _, _, a, loop):
        if urdf_model:
            taken = f"model pinocchio: {len(arm_params['joints'])} joints, the URDF from " \
                    "/robot_description"
            assert any(taken in line for _, line in a.log.lines), a.log.lines
        kept = {t: loop.decoded(t, types[t]) for t in types}
    arm_ok, pf_ok, joints = (kept.get(streams[w][0], []) for w in ("arm", "platform", "joints"))
    return ok(arm_ok), ok(pf_ok), by_stamp(joints)
