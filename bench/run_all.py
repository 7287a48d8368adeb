"""``make bench``: the suite's speed figures, each with its baseline measured in the same run.

Not part of ``make test`` (timings belong here, not in tests). Prints:
1. control-law step time (median, p99 us) per law, and the ratio to raw math doing the same
   algebra;
2. offline simulators: simulated seconds per wall second;
3. the closed loop over DDS (sim + both controllers, lockstep, 1 kHz, 5 s, three runs):
   real-time factor, and the ratio to a raw rclpy two-process ping-pong measured here (the
   floor for a Python loop over DDS; with message objects and with serialized bytes, as the
   suite's nodes exchange them); the same loop against controllers that do no work
   (``echo_controllers.py``), once as they are and once taking the suite's second inputs
   too (the suite's data flow without its work); the sim's DDS traffic alone
   (``bare_sim.py``); and one run of the 7-DOF worked example (KUKA iiwa, Pinocchio model);
4. realtime mode at 1 kHz (and 500, 250 Hz): state-to-command latency and missed control
   periods, the suite's and the floor's (do-nothing controllers) at each rate;
5. where a step's time goes: one lockstep run of the suite and one of the floor under
   py-spy (``bench/profile.py``), each process's CPU per step split into executor, decode,
   law, node, encode, publish, ``~/state``, physics; and (5b) each controller's own work
   per step without the middleware and without a sampler (``own_work.py``, in one process);
6. the targets against the floor: the suite's lockstep real-time factor over the floor's
   (and the suite's data flow's over the floor's: what controllers doing no work but taking
   the suite's inputs reach), the sim's own CPU per step with the do-nothing controllers
   (and what its traffic and its physics alone cost), the suite's missed 1 kHz periods over
   the floor's.

``--smoke`` runs every part with tiny sizes (figures meaningless): the test suite's check
that the benchmark still runs.
"""

from __future__ import annotations

import math
import os
import platform
import random
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(120, 200)))

#: ``--smoke``: every size divided by this much (at least one sample, one step).
SMOKE = "--smoke" in sys.argv
SCALE = 0.02 if SMOKE else 1.0


#: Sim seconds of each lockstep and realtime loop run.
LOOP_S, RT_S = (0.2, 0.2) if SMOKE else (5.0, 10.0)


def sized(n: float) -> int:
    return max(1, round(n * SCALE))


def timeit(fn, n: int = 3000) -> tuple[float, float]:
    for _ in range(sized(200)):
        fn()
    n = sized(n)
    ts = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter_ns()
        fn()
        ts[i] = time.perf_counter_ns() - t0
    return float(np.median(ts) / 1e3), float(np.percentile(ts, 99) / 1e3)


def raw_ntsm(q, dq, qd, dqd, ddqd):
    """The NTSM algebra with plain math (Table 1 numbers), no classes or numpy."""
    s2, s23, c3, s3 = math.sin(q[1]), math.sin(q[1] + q[2]), math.cos(q[2]), math.sin(q[2])
    r11 = 0.6 + 1.35 * s2 * s2 + 0.1 * s23 * s23 + 0.4 * s2 * s23
    r22, r23, r33 = 1.7 + 0.4 * c3, 0.2 + 0.2 * c3, 0.2
    m12 = 1.35 * math.sin(2 * q[1]) + 0.1 * math.sin(2 * (q[1] + q[2])) + 0.4 * math.sin(
        2 * q[1] + q[2])
    m13 = 0.1 * math.sin(2 * (q[1] + q[2])) + 0.4 * s2 * math.cos(q[1] + q[2])
    a, b, c = dq
    mxi = (m12 * a * b + m13 * a * c, -m12 / 2 * a * a - 0.4 * s3 * b * c - 0.2 * s3 * c * c,
           -m13 / 2 * a * a + 0.2 * s3 * b * b)
    g = (0.0, -39.2 * s2 - 4.9 * s23, -4.9 * s23)
    acc = []
    for i in range(3):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        sg = math.copysign(abs(de) ** (5 / 3), de)
        s = e + sg / 10.0
        sat = max(-1.0, min(1.0, s / 0.01))
        acc.append(ddqd[i] - 10.0 * 0.6 * math.copysign(abs(de) ** (1 / 3), de) - 60 * sat
                   - 20 * s)
    tau = (r11 * acc[0] + mxi[0] + g[0], r22 * acc[1] + r23 * acc[2] + mxi[1] + g[1],
           r23 * acc[1] + r33 * acc[2] + mxi[2] + g[2])
    return [max(-lim, min(lim, t)) for t, lim in zip(tau, (200.0, 200.0, 100.0), strict=True)]


def raw_smc(xe, ye, the, v_r, w_r):
    u = 2.0 * v_r * ye
    den = 1 + u * u
    s2 = the + math.atan(u)
    w = w_r + 2.0 * v_r / den * v_r * math.sin(the) + 2.0 * s2 + 0.5 * max(-1, min(1, s2 / .05))
    w = max(-4.0, min(4.0, w))
    v = ye * w + v_r * math.cos(the) + xe + 0.5 * max(-1, min(1, xe / 0.05))
    return max(-2.0, min(2.0, v)), w


def raw_ntsm_numpy(q, dq, qd, dqd, ddqd):
    """The same NTSM algebra written the plain numpy way (arrays, matrix products)."""
    s2, s23, c3, s3 = np.sin(q[1]), np.sin(q[1] + q[2]), np.cos(q[2]), np.sin(q[2])
    R = np.array([[0.6 + 1.35 * s2**2 + 0.1 * s23**2 + 0.4 * s2 * s23, 0.0, 0.0],
                  [0.0, 1.7 + 0.4 * c3, 0.2 + 0.2 * c3], [0.0, 0.2 + 0.2 * c3, 0.2]])
    m12 = (1.35 * np.sin(2 * q[1]) + 0.1 * np.sin(2 * (q[1] + q[2]))
           + 0.4 * np.sin(2 * q[1] + q[2]))
    m13 = 0.1 * np.sin(2 * (q[1] + q[2])) + 0.4 * s2 * np.cos(q[1] + q[2])
    M = np.array([[0.0, m12, m13, 0.0, 0.0, 0.0],
                  [-m12 / 2, 0.0, 0.0, 0.0, -0.4 * s3, -0.2 * s3],
                  [-m13 / 2, 0.0, 0.0, 0.2 * s3, 0.0, 0.0]])
    a, b, c = dq
    xi = np.array([a * a, a * b, a * c, b * b, b * c, c * c])
    g = np.array([0.0, -39.2 * s2 - 4.9 * s23, -4.9 * s23])
    e, de = q - qd, dq - dqd
    s = e + np.sign(de) * np.abs(de) ** (5 / 3) / 10.0
    acc = (ddqd - 6.0 * np.sign(de) * np.abs(de) ** (1 / 3) - 60 * np.clip(s / 0.01, -1, 1)
           - 20 * s)
    return np.clip(R @ acc + M @ xi + g, -np.array([200.0, 200.0, 100.0]),
                   np.array([200.0, 200.0, 100.0]))


def raw_smc_numpy(xe, ye, the, v_r, w_r):
    xe, ye, the = np.float64(xe), np.float64(ye), np.float64(the)
    u = 2.0 * v_r * ye
    den = 1 + u * u
    s2 = the + np.arctan(u)
    w = w_r + 2.0 * v_r / den * v_r * np.sin(the) + 2.0 * s2 + 0.5 * np.clip(s2 / .05, -1, 1)
    w = np.clip(w, -4.0, 4.0)
    v = ye * w + v_r * np.cos(the) + xe + 0.5 * np.clip(xe / 0.05, -1, 1)
    return np.clip(v, -2.0, 2.0), w


def bench_feedforward(rng, make_arm) -> None:
    """The law step with the base's coupling feed-forward (eq. C2): the paper's arm (closed
    form) and the 7-DOF iiwa on the paper's base (Pinocchio, planar root)."""
    from mm_description.robots import IIWA_ROBOT, urdf_path
    from smc_arm_controller.coupling import BaseMotion
    from smc_arm_controller.dynamics import PinocchioModel

    base = BaseMotion(vx=1.0, omega=1.0, ax=0.3, alpha=0.5)
    q, dq, qd, dqd, ddqd = (rng.normal(size=3) for _ in range(5))
    for name in ("ntsm", "ctc"):
        law = make_arm(name)
        off = timeit(lambda law=law: law.compute(q, dq, qd, dqd, ddqd, 1e-3))[0]
        med, p99 = timeit(lambda law=law: law.compute(q, dq, qd, dqd, ddqd, 1e-3, base))
        print(f"   arm {name:8s} with the base's coupling (Table 1 closed form) median "
              f"{med:6.1f} us  p99 {p99:6.1f} us  ratio to without {med / off:.2f}")
    iiwa = PinocchioModel(urdf_path(IIWA_ROBOT).read_text(), IIWA_ROBOT.arm_joints)
    q7, dq7, qd7, dqd7, ddqd7 = (rng.normal(size=7) for _ in range(5))
    for name in ("ntsm", "linear", "ctc"):
        law = make_arm(name, iiwa, [300.0])
        off = timeit(lambda law=law: law.compute(q7, dq7, qd7, dqd7, ddqd7, 1e-3))[0]
        med, p99 = timeit(lambda law=law: law.compute(q7, dq7, qd7, dqd7, ddqd7, 1e-3, base))
        print(f"   arm {name:8s} 7-DOF with the base's coupling (Pinocchio, planar root) "
              f"median {med:6.1f} us  p99 {p99:6.1f} us  ratio to without {med / off:.2f}  "
              "(target < 60 us)")


def bench_task(rng, make_arm) -> None:
    """A control step with the task-space reference (the tool in the world, eqs. T1-T6 and
    the tool's measured pose for ~/state) and the law with the base's coupling: the paper's
    arm and the 7-DOF iiwa, the base driving, on a target inside reach."""
    from mm_description.robots import IIWA_ROBOT, PAPER_ROBOT, urdf_path
    from smc_arm_controller.coupling import BaseMotion
    from smc_arm_controller.dynamics import PinocchioModel
    from smc_arm_controller.kinematics import ArmKinematics
    from smc_arm_controller.model import ArmModel
    from smc_arm_controller.task import BasePose
    from smc_arm_controller.task_reference import TASK_SPECS, TaskReference
    from smc_core.params import ParamGroup

    base, motion = BasePose(0.3, -0.2, 0.1, 0.4), BaseMotion(vx=1.0, omega=1.0)
    values = ParamGroup("task", TASK_SPECS).validated({})
    for robot, q0 in ((PAPER_ROBOT, [1.0, 0.9, 0.9]),
                      (IIWA_ROBOT, [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0])):
        urdf, joints = urdf_path(robot).read_text(), list(robot.arm_joints)
        kin = ArmKinematics(urdf, joints)
        model = ArmModel() if robot is PAPER_ROBOT else PinocchioModel(urdf, joints)
        law = make_arm("ntsm", model, [300.0])
        task = TaskReference(kin, values, "ee_hold", np.array(q0))
        q, dq = np.array(q0), np.zeros(len(q0))
        t = [0.0]

        def ref_step(task=task, q=q, t=t):
            t[0] += 1e-3
            return task.sample(t[0], t[0], 1e-3, q, base, motion)[0]

        def full_step(law=law, q=q, dq=dq):
            q_d, dq_d, ddq_d = ref_step()
            return law.compute(q, dq, q_d, dq_d, ddq_d, 1e-3, motion)

        ref = timeit(ref_step)[0]
        med, p99 = timeit(full_step)
        qd = q.copy()
        law_only = timeit(lambda law=law, q=q, dq=dq, qd=qd: law.compute(
            q, dq, qd, dq, dq, 1e-3, motion))[0]
        print(f"   arm ntsm {kin.n}-DOF with the task-space reference ({robot.name}): median "
              f"{med:6.1f} us  p99 {p99:6.1f} us  (the reference {ref:5.1f} us; ratio to the "
              f"law step alone {med / law_only:.2f})" + ("  (target < 150 us)" if kin.n == 7
                                                         else ""))


def bench_laws() -> None:
    from smc_arm_controller.laws import LAWS as ARM
    from smc_arm_controller.laws import make_law as make_arm
    from smc_platform_controller.laws import LAWS as PF
    from smc_platform_controller.laws import make_law as make_pf

    rng = np.random.default_rng(0)
    q, dq, qd, dqd, ddqd = (rng.normal(size=3) for _ in range(5))
    raw = timeit(lambda: raw_ntsm(q, dq, qd, dqd, ddqd))
    raw_np = timeit(lambda: raw_ntsm_numpy(q, dq, qd, dqd, ddqd))
    np.testing.assert_allclose(raw_ntsm(q, dq, qd, dqd, ddqd), raw_ntsm_numpy(q, dq, qd, dqd,
                                                                               ddqd))
    print("\n1. control-law step time (this process, one core)")
    print(f"   raw baselines, arm NTSM algebra: numpy median {raw_np[0]:.1f} us (p99 "
          f"{raw_np[1]:.1f}), plain math median {raw[0]:.1f} us (p99 {raw[1]:.1f})")
    for name in ARM:
        law = make_arm(name)
        med, p99 = timeit(lambda law=law: law.compute(q, dq, qd, dqd, ddqd, 1e-3))
        print(f"   arm {name:8s} median {med:6.1f} us  p99 {p99:6.1f} us  ratio to raw numpy "
              f"{med / raw_np[0]:.2f}, to plain math {med / raw[0]:.1f}  (target <= 30 us)")
    import pybullet_data

    from smc_arm_controller.dynamics import PinocchioModel

    iiwa = PinocchioModel((Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf")
                          .read_text(), [f"lbr_iiwa_joint_{i}" for i in range(1, 8)])
    q7, dq7, qd7, dqd7, ddqd7 = (rng.normal(size=7) for _ in range(5))
    for name in ("ntsm", "linear", "ctc"):
        law = make_arm(name, iiwa, [300.0])
        med, p99 = timeit(lambda law=law: law.compute(q7, dq7, qd7, dqd7, ddqd7, 1e-3))
        print(f"   arm {name:8s} 7-DOF (Pinocchio, KUKA iiwa) median {med:6.1f} us  p99 "
              f"{p99:6.1f} us  (target < 60 us)")
    bench_feedforward(rng, make_arm)
    bench_task(rng, make_arm)
    rawp = timeit(lambda: raw_smc(0.3, -0.2, 0.4, 1.0, 1.0))
    rawp_np = timeit(lambda: raw_smc_numpy(0.3, -0.2, 0.4, 1.0, 1.0))
    print(f"   raw baselines, platform SMC algebra: numpy median {rawp_np[0]:.1f} us, plain "
          f"math median {rawp[0]:.1f} us")
    for name in PF:
        law = make_pf(name)
        med, p99 = timeit(lambda law=law: law.compute(0.3, -0.2, 0.4, 1.0, 1.0, 0.0, 1e-3))
        print(f"   platform {name:8s} median {med:6.1f} us  p99 {p99:6.1f} us  ratio to raw "
              f"numpy {med / rawp_np[0]:.2f}, to plain math {med / rawp[0]:.1f}  "
              "(target <= 10 us)")
    bench_state()


def bench_state() -> None:
    """1, last line: a controller's ``~/state`` (the arm's, 3 joints) as the bytes it
    publishes, built as an rclpy message and serialized, against written straight to the
    wire (what the nodes do)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from mm_interfaces.msg import SlidingModeState
    from smc_ros import wire

    joints, v = ["arm_joint_1", "arm_joint_2", "arm_joint_3"], [0.1, -0.2, 0.3]
    fields = dict(law="ntsm", axis_names=joints, reference=v, feedback=v, error=v,
                  error_dot=v, sliding_names=["s1", "s2", "s3"], sliding_variable=v,
                  output_names=joints, output=v, output_raw=v, saturated=[False] * 3)

    def as_message() -> bytes:
        msg = SlidingModeState(**fields)
        msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 1, 2, ""
        return serialize_message(msg)

    def on_the_wire() -> bytes:
        return wire.encode_sliding_mode_state(1, 2, "", **fields)

    assert deserialize_message(on_the_wire(), SlidingModeState) == deserialize_message(
        as_message(), SlidingModeState)
    msg, raw = timeit(as_message), timeit(on_the_wire)
    print(f"   ~/state (arm, 3 joints) to bytes: as an rclpy message median {msg[0]:.1f} us, "
          f"written to the wire {raw[0]:.1f} us, ratio {msg[0] / raw[0]:.2f}")


def bench_offline() -> float:
    """2; returns PyBullet's step and state read in a tight loop [us] (caches warm)."""
    from bare_sim import paper_world

    from smc_arm_controller.laws import make_law as make_arm
    from smc_arm_controller.reference import PaperReference
    from smc_arm_controller.rollout import simulate as sim_arm
    from smc_platform_controller.laws import make_law as make_pf
    from smc_platform_controller.reference import make_reference
    from smc_platform_controller.rollout import simulate as sim_pf

    print("\n2. offline simulators (simulated seconds per wall second)")
    d = 1.0 * SCALE
    t0 = time.perf_counter()
    sim_arm(make_arm("ntsm"), PaperReference(), duration=d, dt=1e-4)
    print(f"   arm simulate, RK4 dt 1e-4:            {d / (time.perf_counter() - t0):.2f}")
    t0 = time.perf_counter()
    sim_arm(make_arm("ntsm"), PaperReference(), duration=2 * d, dt=1e-3)
    print(f"   arm simulate, RK4 dt 1e-3:            {2 * d / (time.perf_counter() - t0):.2f}")
    from mm_bringup.scenario import IIWA_CENTRE
    from mm_description.robots import IIWA_ROBOT, urdf_path
    from smc_arm_controller.dynamics import PinocchioModel
    from smc_arm_controller.reference import Sine
    from smc_arm_controller.rollout import Plant

    iiwa = PinocchioModel(urdf_path(IIWA_ROBOT).read_text(), IIWA_ROBOT.arm_joints)
    t0 = time.perf_counter()
    sim_arm(make_arm("ntsm", iiwa, [300.0]), Sine(IIWA_CENTRE, [0.2], [0.2]),
            Plant(dynamics=iiwa), q0=IIWA_CENTRE, duration=2 * d, dt=1e-3)
    print(f"   arm simulate, 7-DOF iiwa (Pinocchio ABA), RK4 dt 1e-3: "
          f"{2 * d / (time.perf_counter() - t0):.2f}")
    t0 = time.perf_counter()
    sim_pf(make_pf("smc"), make_reference("circle", 0, -1, 0), (1, 0, 1), duration=10 * d)
    print(f"   platform simulate, dt 1e-3:           {10 * d / (time.perf_counter() - t0):.2f}")
    w = paper_world()
    n_steps, n_reads = sized(5000), sized(1000)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        w.step(np.zeros(3))
    dt_w = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(n_reads):
        w.reader.read(w.t, w.tau)
    st = (time.perf_counter() - t0) / n_reads
    w.close()
    print(f"   PyBullet robot stepping, dt 1e-3:     {n_steps * 1e-3 / dt_w:.2f}  "
          f"({n_steps / dt_w:.0f} steps/s; reading the state {st * 1e6:.0f} us)")
    return (dt_w / n_steps + st) * 1e6


def _exe(pkg: str, name: str) -> str:
    from mm_bringup.procs import executable

    return str(executable(pkg, name))


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench_pingpong(raw: bool, n: int = 3000) -> float:
    n = sized(n)
    """Round trips per second, JointState out and Float64MultiArray back, two processes; with
    ``raw`` both sides handle serialized bytes."""
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from smc_ros.run import make_executor

    ponger = subprocess.Popen([sys.executable, str(Path(__file__).parent / "ponger.py")]
                              + (["raw"] if raw else []))
    rclpy.init()
    node = rclpy.create_node("pinger")
    executor = make_executor()   # the suite's executor, in both processes: a fair floor
    executor.add_node(node)
    box = []
    node.create_subscription(Float64MultiArray, "/bench_pong", box.append, 10, raw=raw)
    pub = node.create_publisher(JointState, "/bench_ping", 10)
    deadline = time.monotonic() + 30
    while (node.count_subscribers("/bench_ping") < 1 or node.count_publishers("/bench_pong") < 1
           ) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    msg = JointState(name=["a", "b", "c"], position=[0.1, 0.2, 0.3], velocity=[0.0] * 3)
    if raw:
        msg = serialize_message(msg)
    for _ in range(50):   # warm-up (and matching)
        n0 = len(box)
        pub.publish(msg)
        t_end = time.monotonic() + 1.0
        while len(box) == n0 and time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.01)
    lat = []
    cpu0, own0 = _cpu_seconds(ponger.pid), time.process_time()
    for _ in range(n):
        n0 = len(box)
        t0 = time.perf_counter()
        pub.publish(msg)
        while len(box) == n0:
            executor.spin_once(timeout_sec=0.01)
        lat.append(time.perf_counter() - t0)
    cpu_pong = (_cpu_seconds(ponger.pid) - cpu0) / n
    cpu_ping = (time.process_time() - own0) / n
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    ponger.terminate()
    ponger.wait(10)
    lat_us = np.array(lat) * 1e6
    rate = 1e6 / float(np.mean(lat_us))
    kind = "serialized bytes" if raw else "message objects"
    print(f"   rclpy ping-pong, {kind} ({type(executor).__name__}): p50 "
          f"{np.percentile(lat_us, 50):.0f} us, p99 {np.percentile(lat_us, 99):.0f} us, "
          f"{rate:.0f} round trips/s; CPU per message taken and answered: echo "
          f"{cpu_pong * 1e6:.0f} us, pinger {cpu_ping * 1e6:.0f} us")
    return rate


def start_controllers(g, echo: bool, robot: str = "paper", suite_inputs: bool = False
                      ) -> dict:
    """The loop's two controllers in the process group ``g``, by name: the suite's for
    ``robot`` or, with ``echo``, the do-nothing ones of ``echo_controllers.py`` (both
    stamped, as the scenario's), with ``suite_inputs`` taking the suite's second inputs
    too."""
    from mm_bringup import scenario

    if echo:
        script = str(Path(__file__).parent / "echo_controllers.py")
        extra = ["--suite-inputs"] if suite_inputs else []
        return {f"echo_{k}": g.start_command([sys.executable, script, k, *extra], f"echo_{k}")
                for k in ("platform", "arm")}
    platform_params, arm_params, _ = scenario.ROBOTS[robot]
    pf, arm, _ = scenario.stamped(platform_params(), arm_params(), {})   # as the demo's
    return {"platform_controller": g.start("smc_platform_controller", "platform_controller",
                                           params=pf),
            "arm_controller": g.start("smc_arm_controller", "arm_controller", params=arm)}


def run_loop(mode: str, duration: float, echo: bool = False, robot: str = "paper",
             suite_inputs: bool = False, after: Callable[[], None] | None = None,
             **sim_extra: Any) -> tuple[str, dict[str, float]]:
    """Run the closed loop on ``robot`` (a demo robot; with ``echo``, against controllers that
    do no work: ``echo_controllers.py``, with ``suite_inputs`` taking the suite's second
    inputs too); returns the sim's output and each process's CPU seconds spent during the
    run (the sim's from its first step, as it reports it). ``after()`` runs once the sim
    has ended, the controllers still up."""
    from mm_bringup import scenario
    from mm_bringup.procs import ProcessGroup

    sim_params = scenario.ROBOTS[robot][2]
    with tempfile.TemporaryDirectory() as tmp:
        g = ProcessGroup(Path(tmp))
        ctrl = start_controllers(g, echo, robot, suite_inputs)
        time.sleep(0.0 if SMOKE else 3.0)   # benchmark warm-up (discovery); not a test
        cpu0 = {n: _cpu_seconds(p.pid) for n, p in ctrl.items()}
        sim = g.start("mm_sim_bridge", "sim",
                      params={**sim_params(duration, mode=mode, **sim_extra),
                              **scenario.STAMPED[2]})
        sim.wait(600)
        cpu = {n: _cpu_seconds(p.pid) - cpu0[n] for n, p in ctrl.items()}
        out = sim.output()
        m = re.search(r"CPU (\d+) us per step", out)   # the sim's own, from its first step
        steps = re.search(r"after (\d+) steps", out)
        if m and steps:
            cpu["sim"] = int(m.group(1)) * 1e-6 * int(steps.group(1))
        if after is not None:
            after()
        g.stop_all()
    return out, cpu


def _missed(out: str) -> tuple[int, int] | None:
    m = re.search(r"missed periods (\d+) of (\d+)", out)
    return (int(m.group(1)), int(m.group(2))) if m else None


def _rtf(out: str) -> float:
    """The real-time factor the sim's last line reports (NaN without one)."""
    m = re.search(r"real-time factor ([0-9.]+)", out)
    return float(m.group(1)) if m else float("nan")


def _per_period(cpu: dict[str, float], periods: float) -> str:
    """Each process's CPU seconds over ``periods`` control periods, in us."""
    return ", ".join(f"{n} {c / periods * 1e6:.0f} us" for n, c in cpu.items())


def _realtime_lines(out: str) -> tuple[str, str]:
    """The sim's latency summary and its overrun line of a realtime run."""
    lat = re.search(r"sim: command latency.*", out)
    over = re.search(r"sim: (\d+ overruns.*)", out)
    return (lat.group(0)[5:] if lat else "no latency line"), (over.group(1) if over else "")


def bench_loop(pingpong_rate: float, runs: int = 1 if SMOKE else 3) -> dict[str, float]:
    """3: the lockstep loop, its floors, the 7-DOF example; the figures part 6 needs."""
    print(f"\n3. closed loop over DDS: sim + platform_controller + arm_controller, lockstep, "
          f"1 kHz, 5 s; {runs} runs (this VM's speed drifts between runs)")
    steps = LOOP_S * 1e3
    rtfs = []
    for k in range(runs):
        out, cpu = run_loop("lockstep", LOOP_S)
        rtfs.append(_rtf(out))
        print(f"   run {k + 1}: real-time factor {rtfs[-1]:.2f}; CPU per control step: "
              + _per_period(cpu, steps)
              + f"; wall per step {1e3 / rtfs[-1]:.0f} us on {os.cpu_count()} cores")
    med = float(np.median(rtfs))
    bare: list[dict[str, float]] = []
    out, cpu = run_loop("lockstep", LOOP_S, echo=True, after=lambda: bare.append(bare_sim()))
    floor = _rtf(out)
    figures = {"rtf": med, "rtf_floor": floor,
               "sim_floor_us": cpu.get("sim", math.nan) / steps * 1e6}
    print(f"   the same loop with controllers that do no work (bench/echo_controllers.py): "
          f"real-time factor {floor:.2f}; CPU per step: " + _per_period(cpu, steps))
    out, cpu = run_loop("lockstep", LOOP_S, echo=True, suite_inputs=True)
    figures["rtf_flow"] = _rtf(out)
    print(f"   the same with the do-nothing controllers taking the suite's second inputs too "
          f"(the arm /odom, the platform /joint_states polled; --suite-inputs): real-time "
          f"factor {figures['rtf_flow']:.2f}; CPU per step: " + _per_period(cpu, steps))
    figures["bare_us"] = bare[0].get("executor", math.nan)
    figures["bare_physics_us"] = bare[0].get("physics", math.nan)
    print(f"   the sim's traffic alone (bench/bare_sim.py: the two states out, both answers in, "
          f"nothing else, against the do-nothing controllers): CPU per step "
          f"{figures['bare_us']:.0f} us waiting in the executor as the sim, "
          f"{bare[0].get('waitset', math.nan):.0f} us in a dedicated wait set; with PyBullet "
          f"stepping the paper robot in the same loop {figures['bare_physics_us']:.0f} us")
    print(f"   median real-time factor {med:.2f} (target >= 1.0, stretch 2.0): ratio to the "
          f"loop with idle controllers {med / floor:.2f}; the ping-pong floor allows "
          f"{pingpong_rate / 1000:.2f}: ratio {med / (pingpong_rate / 1000):.2f}")
    out, cpu = run_loop("lockstep", LOOP_S, robot="iiwa")
    rtf7 = _rtf(out)
    print(f"   the 7-DOF worked example (demo --robot iiwa: KUKA iiwa, model pinocchio, ntsm): "
          f"real-time factor {rtf7:.2f}, ratio to the paper robot's median {rtf7 / med:.2f}; "
          "CPU per step: " + _per_period(cpu, steps))
    return figures


def bench_realtime() -> dict[str, tuple | None]:
    """4: realtime mode at 1 kHz, 500 and 250 Hz, the suite's and the floor's; the missed
    1 kHz periods of each (part 6)."""
    print("\n4. realtime mode (the sim keeps wall-clock pace; the commands stamped, so their "
          "latency is matched to its state), 10 s at 1 kHz (the target) and at 500 and 250 Hz")
    rates = (1,) if SMOKE else (1, 2, 4)
    missed: dict[int, tuple] = {}
    for substeps in rates:
        out, _ = run_loop("realtime", RT_S, control_substeps=substeps)
        missed[substeps] = (_missed(out),)
        lat, over = _realtime_lines(out)
        print(f"   {1000 // substeps} Hz: {lat}")
        print(f"      {over}")
    print("   the floor: the same sim against two controllers that do no work "
          "(bench/echo_controllers.py: bytes in, a fixed answer out)")
    for substeps in rates:
        out, cpu = run_loop("realtime", RT_S, echo=True, control_substeps=substeps)
        missed[substeps] += (_missed(out),)
        lat, over = _realtime_lines(out)
        print(f"   {1000 // substeps} Hz, echo: {lat}")
        print(f"      {over}; CPU per period: " + _per_period(cpu, RT_S * 1e3 / substeps))
    print("   missed periods, suite / floor: " + ", ".join(
        f"{1000 // k} Hz {missed_ratio(*missed[k])}" for k in rates))
    print("   (targets at 1 kHz: p99 < 1 ms, < 0.1 % missed)")
    return {"missed": missed[1][0], "missed_floor": missed[1][1]}


def bare_sim(steps: int = 3000) -> dict[str, float]:
    """CPU us per step of ``bare_sim.py`` (the sim's DDS traffic and nothing else) against the
    do-nothing controllers running meanwhile, by way of waiting: ``executor`` (the suite's,
    as the sim waits) and ``waitset``; ``physics``: the executor's, PyBullet stepped too."""
    out = subprocess.run([sys.executable, str(Path(__file__).parent / "bare_sim.py"),
                          str(sized(steps))], capture_output=True, text=True, timeout=300)
    ways = {m.group(1): float(m.group(2))
            for m in re.finditer(r"^(executor|waitset|physics) (\d+) ", out.stdout, re.M)}
    if "executor" not in ways:
        print(f"   bare_sim.py failed: {out.stderr.strip()[-300:]}")
    return ways


def bench_breakdown() -> None:
    """5: one lockstep run of the suite and one of the floor under py-spy
    (``bench/profile.py``): each process's CPU per step, split into the parts of a step."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("mm_profile",
                                                  Path(__file__).parent / "profile.py")
    prof = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(prof)
    print("\n5. where a step's time goes (lockstep under py-spy, which slows the loop; "
          "parts by the innermost frame of each sample, us per step)")
    duration = 1.5 if SMOKE else LOOP_S   # py-spy samples a second at least
    for echo in (False,) if SMOKE else (False, True):   # the smoke test: one is enough
        with tempfile.TemporaryDirectory() as tmp:
            cpu, sim_out = prof.profiled_run(Path(tmp), "raw", duration, echo,
                                             warmup=1.5 if SMOKE else 3.0)
            n, rtf, procs = prof.per_step(Path(tmp), cpu, sim_out, duration)
        print(f"   {'the floor (do-nothing controllers)' if echo else 'the suite'}: {n} steps, "
              f"real-time factor {rtf} under the sampler")
        for name, (us, parts, _) in procs.items():
            print(f"      {name}: {prof.format_parts(us, parts)}")


def bench_own_work(steps: int = 3000) -> dict[str, float]:
    """5b: each controller's own work per step and the sim's codec (``own_work.py``: the
    paper scenario closed in one process, no middleware, no sampler); the means [us]."""
    out = subprocess.run([sys.executable, str(Path(__file__).parent / "own_work.py"),
                          str(sized(steps))], capture_output=True, text=True, timeout=300)
    figures = {m.group(1): (float(m.group(2)), float(m.group(3))) for m in re.finditer(
        r"^(\w+_controller|sim_codec) ([0-9.]+) ([0-9.]+)$", out.stdout, re.M)}
    print(f"\n5b. the controllers' own work per step (bench/own_work.py: the paper scenario "
          f"in lockstep in one process, {sized(steps)} steps; decode, law, encode and glue, "
          "without the middleware and without a sampler), and the sim's codec")
    if not figures:
        print(f"   own_work.py failed: {out.stderr.strip()[-300:]}")
    for name, (mean, median) in sorted(figures.items()):
        what = ("its two commands decoded and taken, its two states encoded"
                if name == "sim_codec" else "")
        print(f"   {name}: mean {mean:.0f} us, median {median:.0f} us"
              + (f" ({what})" if what else ""))
    iiwa = subprocess.run([sys.executable, str(Path(__file__).parent / "own_work.py"),
                           str(sized(steps)), "iiwa"], capture_output=True, text=True,
                          timeout=300)
    found = re.search(r"^platform_controller ([0-9.]+) ([0-9.]+)$", iiwa.stdout, re.M)
    if found:
        print(f"   platform_controller on the iiwa (7 joints, the base's motion within their "
              f"torque limits, S8): mean {float(found.group(1)):.0f} us, median "
              f"{float(found.group(2)):.0f} us (target: median 100)")
    else:
        print(f"   own_work.py iiwa failed: {iiwa.stderr.strip()[-300:]}")
    return {name: mean for name, (mean, _) in figures.items()}


def missed_ratio(missed: tuple[int, int] | None, floor: tuple[int, int] | None) -> str:
    """The suite's missed periods over the floor's, with both counts."""
    if not missed or not floor:
        return "n/a"
    return f"{missed[0] / max(floor[0], 1):.2f} ({missed[0]} vs {floor[0]} missed)"


def print_targets(f: dict) -> None:
    """The loop's targets against its floor, each from two figures measured in this run."""

    print("\n6. the loop against its floor, measured in this run")
    print(f"   lockstep real-time factor, suite / do-nothing controllers: "
          f"{f['rtf'] / f['rtf_floor']:.2f} (target >= 0.9); do-nothing controllers with the "
          f"suite's inputs / without: {f['rtf_flow'] / f['rtf_floor']:.2f} (the most any "
          "controllers taking what the suite's take can reach)")
    # The wall time of a step [us] (1 ms of sim time each): the suite's is at least the data
    # flow's plus the slower controller's own work (the sim waits for both answers, and a
    # controller answers after its work; the other runs meanwhile on the second core).
    floor_wall, flow_wall = 1e3 / f["rtf_floor"], 1e3 / f["rtf_flow"]
    own = max((us for n, us in f.get("own", {}).items() if n.endswith("_controller")),
              default=math.nan)
    print(f"   the most the suite can reach: {floor_wall / (flow_wall + own):.2f} of the floor "
          f"(a step of the data flow's loop, {flow_wall:.0f} us, + the slower controller's own "
          f"work, {own:.0f} us (5b.), in series at every step; the floor's step "
          f"{floor_wall:.0f} us)")
    codec = f.get("own", {}).get("sim_codec", math.nan)
    floor = f["bare_physics_us"] + codec
    print(f"   the sim's own CPU per step with do-nothing controllers: "
          f"{f['sim_floor_us']:.0f} us (target <= 250); its traffic alone "
          f"{f['bare_us']:.0f} us, with PyBullet's step in the same loop "
          f"{f['bare_physics_us']:.0f} us (the step alone in a tight loop "
          f"{f['physics_us']:.0f} us, part 2), + its codec {codec:.0f} us (5b.) = "
          f"{floor:.0f} us, the least a sim of this robot in rclpy spends per step here")
    print(f"   realtime 1 kHz missed periods, suite / floor: "
          f"{missed_ratio(f.get('missed'), f.get('missed_floor'))} (target <= 1.5)")


def main() -> int:
    print(f"bench on {platform.node()}: {os.cpu_count()} cores, {platform.processor() or ''} "
          f"Python {platform.python_version()}")
    bench_laws()
    physics_us = bench_offline()
    print("\n3a. DDS floor")
    bench_pingpong(raw=False)
    rate = bench_pingpong(raw=True)
    figures = bench_loop(rate)
    figures.update(bench_realtime(), physics_us=physics_us)
    bench_breakdown()
    figures["own"] = bench_own_work()
    print_targets(figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
